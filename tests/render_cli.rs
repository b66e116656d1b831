//! `antplan render` and `antplan bench --plot` through the real binary: every shipped mission gives a
//! PNG of the requested size and an SVG with one tagged path per algorithm; bad requests exit 2.

use std::path::Path;

use crate::common::antplan;

/// Decodes a PNG fully and returns its size and colour type.
fn decode_png(path: &Path) -> (u32, u32, png::ColorType, Vec<u8>) {
    let file = std::fs::File::open(path).expect("the PNG was written");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG image data");
    buf.truncate(info.buffer_size());
    (info.width, info.height, info.color_type, buf)
}

const MISSIONS: [&str; 6] = [
    "missions/paper-10x10.yaml",
    "missions/paper-30x30.yaml",
    "missions/trap-30x30.yaml",
    "missions/bigtujunga-valley.yaml",
    "missions/bigtujunga-200.yaml",
    "missions/alps-valley.yaml",
];

#[test]
fn every_mission_renders_a_png_of_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    for (i, mission) in MISSIONS.iter().enumerate() {
        // A different size per mission, so that a renderer ignoring the request cannot pass.
        let (w, h) = (500 + 37 * i as u32, 420 + 23 * i as u32);
        let out = dir.path().join(format!("m{i}.png"));
        let o = antplan(&[
            "render",
            mission,
            "-o",
            out.to_str().unwrap(),
            "--width",
            &w.to_string(),
            "--height",
            &h.to_string(),
        ]);
        assert!(
            o.status.success(),
            "{mission}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let (pw, ph, colour, px) = decode_png(&out);
        assert_eq!((pw, ph), (w, h), "{mission}");
        assert_eq!(colour, png::ColorType::Rgb, "{mission}");
        // Not a blank canvas: terrain, paths and text put many colours on it.
        let mut colours: Vec<[u8; 3]> = px.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
        colours.sort_unstable();
        colours.dedup();
        assert!(
            colours.len() > 50,
            "{mission}: only {} colours",
            colours.len()
        );
    }
}

#[test]
fn the_svg_holds_one_tagged_path_per_algorithm() {
    let dir = tempfile::tempdir().unwrap();
    for (algorithms, n) in [
        ("improved,baseline,astar", 3),
        ("astar", 1),
        ("refined,astar", 2),
    ] {
        let out = dir.path().join("map.svg");
        let o = antplan(&[
            "render",
            "missions/paper-30x30.yaml",
            "-o",
            out.to_str().unwrap(),
            "--algorithms",
            algorithms,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let svg = std::fs::read_to_string(&out).unwrap();
        assert!(svg.starts_with("<svg "), "an SVG document");
        assert!(
            svg.contains(r#"width="800" height="760""#),
            "the default size"
        );
        assert_eq!(svg.matches(r#"class="path""#).count(), n, "{algorithms}");
        for a in algorithms.split(',') {
            assert!(svg.contains(&format!(r#"data-algorithm="{a}""#)), "{a}");
            assert!(svg.contains(&format!(">{a}: ")), "legend entry for {a}");
        }
        assert!(
            svg.matches(r#"class="waypoint""#).count() >= 2,
            "start and goal at least"
        );
        assert!(svg.contains(r#"class="colour-bar""#) && svg.contains(r#"class="scale-bar""#));
    }
}

#[test]
fn the_default_draws_the_missions_algorithm_and_astar() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("map.svg");
    let o = antplan(&[
        "render",
        "missions/paper-10x10.yaml",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(&out).unwrap();
    assert_eq!(svg.matches(r#"class="path""#).count(), 2);
    assert!(svg.contains(r#"data-algorithm="refined""#));
    assert!(svg.contains(r#"data-algorithm="astar""#));
}

#[test]
fn a_fenced_mission_draws_its_fence_and_rally_points_and_others_none() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("map.svg");
    for (mission, zones) in [
        ("fenced-30x30", (1, 3, 2, 1)),
        ("paper-30x30", (0, 0, 0, 0)),
    ] {
        let o = antplan(&[
            "render",
            &format!("missions/{mission}.yaml"),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let svg = std::fs::read_to_string(&out).unwrap();
        let count = |class: &str| svg.matches(&format!(r#"class="{class}""#)).count();
        // One inclusion polygon; two no-fly polygons and a circle excluded; two rally points;
        // the return point.
        assert_eq!(
            (
                count("fence-inclusion"),
                count("fence-exclusion"),
                count("rally"),
                count("return-point")
            ),
            zones,
            "{mission}"
        );
        assert_eq!(
            svg.contains(">rally (2)<"),
            zones.2 == 2,
            "{mission}: legend"
        );
    }
}

#[test]
fn bad_requests_exit_2_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let jpg = dir.path().join("map.jpg");
    let png = dir.path().join("map.png");
    let cases: [(Vec<&str>, &str); 3] = [
        (
            vec![
                "render",
                "missions/paper-10x10.yaml",
                "-o",
                jpg.to_str().unwrap(),
            ],
            "use a .png or .svg",
        ),
        (
            vec![
                "render",
                "missions/paper-10x10.yaml",
                "-o",
                png.to_str().unwrap(),
                "--width",
                "10",
            ],
            "outside 240x200",
        ),
        (
            vec![
                "render",
                "missions/no-such.yaml",
                "-o",
                png.to_str().unwrap(),
            ],
            "no-such.yaml",
        ),
    ];
    for (args, why) in cases {
        let o = antplan(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(why), "{args:?}: {err}");
    }
    assert!(!jpg.exists() && !png.exists(), "nothing written on error");
}

#[test]
fn bench_plot_writes_the_four_convergence_charts() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let o = antplan(&[
        "bench",
        "missions/paper-10x10.yaml",
        "--runs",
        "3",
        "--algorithms",
        "improved,baseline,astar",
        "--plot",
        plots.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("Path length / cells"),
        "the table still prints"
    );
    for stem in ["length", "height_sd", "turns", "index"] {
        let (w, h, _, _) = decode_png(&plots.join(format!("{stem}.png")));
        assert_eq!((w, h), (800, 500), "{stem}");
        let svg = std::fs::read_to_string(plots.join(format!("{stem}.svg"))).unwrap();
        // One min-max band per colony algorithm; A* has no iterations.
        assert_eq!(svg.matches("<polygon").count(), 2, "{stem}");
        assert!(
            svg.contains("improved: mean") && svg.contains("baseline: mean"),
            "{stem}"
        );
    }
}
