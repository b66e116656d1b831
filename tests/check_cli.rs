//! `antplan check` as a user runs it: our exports pass at their own clearance and fail above it
//! (exit 1, naming the legs); every altitude mode resolves back to the same profile; bad input exits 2.

use std::path::PathBuf;

use crate::common::{antplan, export_paper_30x30, stderr};

/// Exports a copy of the paper 30×30 mission at 40 m clearance with `extra` keys.
fn export(dir: &std::path::Path, name: &str, extra: &str, ext: &str) -> PathBuf {
    export_paper_30x30(dir, name, &format!("clearance_m: 40\n{extra}"), ext)
}

fn check_json(
    file: &std::path::Path,
    terrain: &str,
    clearance: &str,
) -> (Option<i32>, serde_json::Value) {
    let out = antplan(&[
        "check",
        file.to_str().unwrap(),
        "--terrain",
        terrain,
        "--clearance",
        clearance,
        "--json",
    ]);
    let v = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", stderr(&out)));
    (out.status.code(), v)
}

#[test]
fn our_exports_pass_at_their_clearance_in_every_mode_and_format() {
    let dir = tempfile::tempdir().unwrap();
    let mut lowest = Vec::new();
    for (name, extra) in [
        ("amsl", ""),
        ("relative", "altitude: {mode: relative}\n"),
        ("terrain", "altitude: {mode: terrain}\n"),
        ("smooth", "smoothing: line-of-sight\nfinish: rtl\n"),
    ] {
        for ext in ["waypoints", "plan"] {
            let file = export(dir.path(), name, extra, ext);
            let (code, v) = check_json(&file, "terrain/paper-30x30.yaml", "40");
            assert_eq!(code, Some(0), "{name}.{ext}: {v}");
            assert_eq!(v["passed"], true);
            let low = v["lowest_clearance_m"].as_f64().unwrap();
            assert!(low >= 40.0 - 1e-6, "{name}.{ext}: {low}");
            if name != "smooth" {
                lowest.push(low);
            }
        }
    }
    // The three altitude modes are the same profile written three ways.
    for l in &lowest {
        assert!((l - lowest[0]).abs() < 0.02, "{lowest:?}");
    }
}

#[test]
fn a_higher_clearance_fails_with_exit_1_naming_the_legs() {
    let dir = tempfile::tempdir().unwrap();
    let file = export(dir.path(), "m", "", "waypoints");
    let out = antplan(&[
        "check",
        file.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
        "--clearance",
        "45",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.starts_with("error: ") && err.contains("below 45 m clearance: leg "),
        "{err}"
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("TOO LOW"), "{table}");
    assert!(table.contains("lowest clearance"), "{table}");
}

#[test]
fn a_mission_planner_file_over_real_terrain() {
    // A Mission Planner style file (CRLF, home command 0, take-off at 0, 0, relative altitudes) over the
    // Big Tujunga terrain: home at 34.2423 N 118.3343 W (about 446 m), one leg north-east.
    let dir = tempfile::tempdir().unwrap();
    let wp = |alt: f64| {
        format!(
            "QGC WPL 110\r\n\
             0\t1\t0\t0\t0\t0\t0\t0\t34.242303\t-118.334338\t446.000000\t1\r\n\
             1\t0\t3\t22\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t{alt:.6}\t1\r\n\
             2\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t34.280557\t-118.246948\t{alt:.6}\t1\r\n\
             3\t0\t3\t20\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t1\r\n"
        )
    };
    let high = dir.path().join("high.waypoints");
    std::fs::write(&high, wp(2500.0)).unwrap();
    let (code, v) = check_json(&high, "terrain/bigtujunga.yaml", "30");
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["report"]["legs"].as_array().unwrap().len(), 1);
    assert!(v["report"]["rtl"]["needed_above_home_m"].as_f64().unwrap() > 0.0);

    let low = dir.path().join("low.waypoints");
    std::fs::write(&low, wp(100.0)).unwrap();
    let (code, v) = check_json(&low, "terrain/bigtujunga.yaml", "30");
    assert_eq!(code, Some(1), "{v}");
    assert_eq!(v["passed"], false);
    assert_eq!(v["legs_too_low"], 1);
    assert!(v["lowest_clearance_m"].as_f64().unwrap() < 0.0, "{v}");
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(String, &str)> = vec![
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.3\t8.5\t400\n".into(), "line 2: expected 12 columns"),
        ("QGC WPL 110\r\n0 1 0 16 0 0 0 0 47.3 8.5 400 1\r\n1 0 3 16 0 0 0 0 47.3 eight 400 1\r\n".into(), "line 3: column 10 (LON)"),
        ("{\"fileType\": \"Plan\", \"mission\": {\"plannedHomePosition\": [47, 8, 0]}}".into(), "mission.items: missing"),
        ("hello".into(), "cannot tell the file's format"),
        // A position outside the terrain.
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t10\t10\t0\t1\n".into(), "outside the terrain"),
    ];
    for (k, (text, needle)) in cases.iter().enumerate() {
        let ext = if text.starts_with('{') {
            "plan"
        } else if *needle == "cannot tell the file's format" {
            "dat"
        } else {
            "waypoints"
        };
        let f = dir.path().join(format!("bad{k}.{ext}"));
        std::fs::write(&f, text).unwrap();
        let out = antplan(&[
            "check",
            f.to_str().unwrap(),
            "--terrain",
            "terrain/paper-30x30.yaml",
        ]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{needle}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
    let f = dir.path().join("bad0.waypoints");
    let out = antplan(&[
        "check",
        f.to_str().unwrap(),
        "--terrain",
        "terrain/none.yaml",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = antplan(&[
        "check",
        "missing.waypoints",
        "--terrain",
        "terrain/paper-30x30.yaml",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("missing.waypoints: cannot read"),
        "{}",
        stderr(&out)
    );
    let out = antplan(&[
        "check",
        f.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
        "--clearance",
        "-3",
    ]);
    assert_eq!(out.status.code(), Some(2));
}
