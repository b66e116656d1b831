//! `antplan export` as a user runs it: every format on the bundled missions (synthetic and real
//! terrain), standard output versus `-o`, the golden WPL file, and bad input (exit 2, one line).

use std::path::Path;
use std::process::Output;

use antplan::mission::import::{parse_plan, parse_wpl};

use crate::common::{antplan, root};

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// Exit status 2 and a single `error: ...` line on stderr that contains `needle`.
fn bad_input(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(lines[0].contains(needle), "`{needle}` not in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn every_format_on_every_bundled_mission() {
    let dir = tempfile::tempdir().unwrap();
    for mission in [
        "missions/paper-10x10.yaml",
        "missions/paper-30x30.yaml",
        "missions/trap-30x30.yaml",
        "missions/alps-valley.yaml",
        "missions/bigtujunga-valley.yaml",
        "missions/esteron-seam.yaml",
    ] {
        let stem = Path::new(mission).file_stem().unwrap().to_str().unwrap();
        let mut items = Vec::new();
        for ext in ["waypoints", "plan", "geojson", "csv"] {
            let file = dir.path().join(format!("{stem}.{ext}"));
            let out = antplan(&[
                "export",
                mission,
                "-o",
                file.to_str().unwrap(),
                "--algorithm",
                "astar",
            ]);
            ok(&out);
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                err.contains("turning points") && err.contains("lowest clearance"),
                "{err}"
            );
            let text = std::fs::read_to_string(&file).unwrap();
            match ext {
                "waypoints" => items.push(parse_wpl(&text).unwrap()),
                "plan" => items.push(parse_plan(&text).unwrap()),
                "geojson" => {
                    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                    assert_eq!(v["type"], "FeatureCollection");
                }
                _ => assert!(text.starts_with(
                    "seq,command,frame,lat_deg,lon_deg,alt_m,terrain_m,clearance_m,elapsed_s,distance_m,climbed_m,descended_m\n"
                )),
            }
        }
        assert_eq!(
            items[0], items[1],
            "{mission}: WPL and .plan hold the same items"
        );
        let n = items[0].len();
        assert!((5..80).contains(&n), "{mission}: {n} items");
    }
}

#[test]
fn standard_output_and_file_are_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    for format in ["wpl", "plan", "geojson", "csv"] {
        let file = dir.path().join(format!("out.{format}"));
        let stdout = ok(&antplan(&[
            "export",
            "missions/paper-30x30.yaml",
            "--format",
            format,
        ]));
        ok(&antplan(&[
            "export",
            "missions/paper-30x30.yaml",
            "--format",
            format,
            "-o",
            file.to_str().unwrap(),
        ]));
        assert_eq!(std::fs::read_to_string(&file).unwrap(), stdout, "{format}");
    }
}

#[test]
fn a_30x30_mission_has_tens_of_items() {
    let text = ok(&antplan(&[
        "export",
        "missions/paper-30x30.yaml",
        "-f",
        "wpl",
    ]));
    let items = parse_wpl(&text).unwrap();
    assert!(items.len() < 60, "{} items", items.len());
    let smoothed = antplan(&["export", "missions/alps-valley.yaml", "-f", "wpl"]);
    let err = String::from_utf8_lossy(&smoothed.stderr).to_string();
    ok(&smoothed);
    // "refined path of N cells → T turning points → S waypoints"
    let counts = &err[err.find("path of ").expect("a summary")..];
    let nums: Vec<usize> = counts
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|s| s.parse().ok())
        .collect();
    let (cells, turns, smooth) = (nums[0], nums[1], nums[2]);
    assert!(smooth < turns && turns < cells, "{err}");
}

/// No waypoint of a bundled mission lies within `MIN_CUT_GAP_M` (3 m) of the next: none inside
/// the one before it's acceptance radius, which the vehicle would take as a vertical step.
#[test]
fn no_bundled_mission_has_a_waypoint_metres_from_the_next() {
    use antplan::mission::band::MIN_CUT_GAP_M;
    use antplan::mission::Command as Cmd;
    for stem in [
        "paper-10x10",
        "paper-30x30",
        "trap-30x30",
        "fenced-30x30",
        "alps-valley",
        "bigtujunga-200",
        "bigtujunga-valley",
        "esteron-seam",
    ] {
        let mission = format!("missions/{stem}.yaml");
        let items = parse_wpl(&ok(&antplan(&["export", &mission, "-f", "wpl"]))).unwrap();
        // Seq 0 is home, at the take-off spot.
        let wps: Vec<_> = items
            .iter()
            .skip(1)
            .filter(|i| i.command == Cmd::NAV_WAYPOINT)
            .collect();
        assert!(wps.len() >= 2, "{stem}");
        for w in wps.windows(2) {
            let north_m = (w[1].lat_deg - w[0].lat_deg) * 111_320.0;
            let east_m =
                (w[1].lon_deg - w[0].lon_deg) * 111_320.0 * w[0].lat_deg.to_radians().cos();
            let d = north_m.hypot(east_m);
            assert!(
                d >= MIN_CUT_GAP_M,
                "{stem}: seq {} and {} are {d:.2} m apart",
                w[0].seq,
                w[1].seq
            );
        }
    }
}

/// `antplan export missions/paper-30x30.yaml --format wpl --seed 1` against the committed golden file;
/// `UPDATE_GOLDEN=1 cargo test --test export_cli` rewrites it.
#[test]
fn golden_paper_30x30_waypoints() {
    let golden = root().join("tests/golden/paper-30x30.waypoints");
    let text = ok(&antplan(&[
        "export",
        "missions/paper-30x30.yaml",
        "--format",
        "wpl",
        "--seed",
        "1",
    ]));
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(&golden, &text).unwrap();
    }
    let want = std::fs::read_to_string(&golden)
        .expect("tests/golden/paper-30x30.waypoints (UPDATE_GOLDEN=1 writes it)");
    assert_eq!(
        text, want,
        "the export changed: check it, then UPDATE_GOLDEN=1 cargo test --test export_cli"
    );
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    bad_input(
        &antplan(&["export", "missions/paper-30x30.yaml", "--format", "kml"]),
        "unknown format `kml`",
    );
    bad_input(
        &antplan(&["export", "missions/paper-30x30.yaml", "-o", "/tmp/x.kml"]),
        "cannot tell the format",
    );
    bad_input(
        &antplan(&["export", "missions/paper-30x30.yaml"]),
        "give --format",
    );
    bad_input(
        &antplan(&[
            "export",
            "missions/paper-30x30.yaml",
            "-o",
            "/nonexistent-dir/sub/x.waypoints",
        ]),
        "/nonexistent-dir/sub/x.waypoints: cannot write",
    );
    bad_input(
        &antplan(&["export", "missions/none.yaml", "-f", "wpl"]),
        "missions/none.yaml",
    );
}

#[test]
fn terrain_without_georeference_and_unmeetable_clearance() {
    let dir = tempfile::tempdir().unwrap();
    // A bare ESRI ASCII grid has no georeference: the planner can plan, the mission cannot be placed.
    std::fs::write(
        dir.path().join("flat.asc"),
        "ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n\
         1 1 1 1\n1 1 1 1\n1 1 1 1\n",
    )
    .unwrap();
    let m = dir.path().join("nogeo.yaml");
    std::fs::write(
        &m,
        "terrain: flat.asc\nstart: {row: 0, col: 0}\ngoal: {row: 2, col: 3}\n",
    )
    .unwrap();
    bad_input(
        &antplan(&["export", m.to_str().unwrap(), "-f", "wpl"]),
        "no georeference",
    );

    // A ceiling below the start's terrain plus clearance: the clearance cannot be met.
    let terrain = root().join("terrain/paper-30x30.yaml");
    let m = dir.path().join("ceiling.yaml");
    std::fs::write(
        &m,
        format!(
            "terrain: {}\nstart: {{row: 0, col: 0}}\ngoal: {{row: 29, col: 29}}\nclearance_m: 30\nmax_altitude_m: 300\n",
            terrain.display()
        ),
    )
    .unwrap();
    bad_input(
        &antplan(&["export", m.to_str().unwrap(), "-f", "wpl"]),
        "obstacle",
    );
}

#[test]
fn help_explains_the_formats() {
    let help = ok(&antplan(&["export", "--help"]));
    for word in [
        "wpl",
        "plan",
        "geojson",
        "csv",
        "--output",
        "--algorithm",
        "--seed",
        "NAV_TAKEOFF",
    ] {
        assert!(help.contains(word), "{word} missing from:\n{help}");
    }
}
