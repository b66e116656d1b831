//! The `antplan plan` and `antplan bench` binaries on the bundled missions and on bad input.

use std::path::{Path, PathBuf};
use std::process::Output;

use crate::common::antplan;

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

#[test]
fn plan_json_has_every_field_and_a_valid_path() {
    for mission in [
        "missions/paper-10x10.yaml",
        "missions/paper-30x30.yaml",
        "missions/trap-30x30.yaml",
    ] {
        for alg in ["refined", "improved", "baseline", "astar"] {
            let v = json(&antplan(&[
                "plan",
                mission,
                "--algorithm",
                alg,
                "--seed",
                "3",
                "--json",
            ]));
            for key in [
                "algorithm",
                "seed",
                "cells",
                "length_m",
                "length_cells",
                "height_sd_m",
                "turns",
                "index",
                "best_iteration",
                "dead_ends",
                "elapsed_ms",
                "optimal_length_cells",
                "convergence",
            ] {
                assert!(v.get(key).is_some(), "{mission} {alg}: no `{key}`");
            }
            assert_eq!(v["algorithm"], alg);
            assert_eq!(v["seed"], 3);
            let cells = v["cells"].as_array().unwrap();
            assert_eq!(cells.first().unwrap(), &serde_json::json!([0, 0]));
            let len = v["length_cells"].as_f64().unwrap();
            let opt = v["optimal_length_cells"].as_f64().unwrap();
            assert!(len >= opt - 1e-9, "{mission} {alg}: {len} < A* {opt}");
            // 10 m cells: metres are ten times the cell length.
            assert!((v["length_m"].as_f64().unwrap() - 10.0 * len).abs() < 1e-3 * len);
            let conv = v["convergence"].as_array().unwrap();
            if alg == "astar" {
                assert!((len - opt).abs() < 1e-9);
                assert!(conv.is_empty());
            } else {
                // Refined stops after `stall_iterations` without a better path; the paper's run all.
                let best = v["best_iteration"].as_u64().unwrap() as usize;
                if alg == "refined" {
                    assert!(
                        (best..=30).contains(&conv.len()),
                        "{mission}: {}",
                        conv.len()
                    );
                } else {
                    assert_eq!(conv.len(), 30);
                }
                assert!(conv[0].get("best_length_cells").is_some());
                assert!(conv[conv.len() - 1].get("best_index").is_some());
            }
        }
    }
}

#[test]
fn same_seed_same_path_through_the_binary() {
    let a = json(&antplan(&[
        "plan",
        "missions/paper-30x30.yaml",
        "--seed",
        "9",
        "--json",
    ]));
    let b = json(&antplan(&[
        "plan",
        "missions/paper-30x30.yaml",
        "--seed",
        "9",
        "--json",
    ]));
    assert_eq!(a["cells"], b["cells"]);
}

#[test]
fn summary_is_readable() {
    let out = antplan(&["plan", "missions/paper-10x10.yaml"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("A* optimum"), "{text}");
    assert!(text.contains("algorithm  refined"), "{text}");
}

#[test]
fn bench_json_reports_each_algorithm() {
    let v = json(&antplan(&[
        "bench",
        "missions/paper-10x10.yaml",
        "--runs",
        "4",
        "--algorithms",
        "improved,baseline",
        "--json",
    ]));
    let algs = v["algorithms"].as_array().unwrap();
    assert_eq!(algs.len(), 2);
    for a in algs {
        for key in [
            "best_length_cells",
            "mean_length_cells",
            "variance_length_cells",
            "optimal_length_cells",
            "mean_ms",
        ] {
            assert!(a[key].is_number(), "no `{key}` in {a}");
        }
        assert!(a["mean_length_cells"].as_f64() >= a["optimal_length_cells"].as_f64());
        assert_eq!(a["runs"], 4);
    }
    let table = antplan(&["bench", "missions/paper-10x10.yaml", "--runs", "2"]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("Optimal path length variance"), "{text}");
    // Times are wall time under the load of the other runs: the table says how many ran at once.
    assert!(text.contains("times: wall time per run,"), "{text}");
    assert!(text.contains("Mean wall time per run / ms"), "{text}");
}

#[test]
fn bench_with_one_thread_says_so() {
    let out = antplan(&[
        "bench",
        "missions/paper-10x10.yaml",
        "--runs",
        "2",
        "--threads",
        "1",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("times: wall time per run, one thread"),
        "{text}"
    );
    let v = json(&antplan(&[
        "bench",
        "missions/paper-10x10.yaml",
        "--runs",
        "2",
        "--threads",
        "1",
        "--json",
    ]));
    assert_eq!(v["threads"], 1);
}

/// Writes a mission and its terrain into a temporary folder.
struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    fn new(heights: &str, obstacles: Option<&str>, mission_extra: &str) -> Self {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("h.csv"), heights).unwrap();
        let mut terrain = String::from("name: t\norigin: {lat_deg: 47.0, lon_deg: 8.0}\ncell_size_m: 10.0\nheights_csv: h.csv\n");
        if let Some(o) = obstacles {
            std::fs::write(dir.path().join("o.csv"), o).unwrap();
            terrain += "obstacles_csv: o.csv\n";
        }
        std::fs::write(dir.path().join("t.yaml"), terrain).unwrap();
        let mission = format!("terrain: t.yaml\n{mission_extra}");
        std::fs::write(dir.path().join("m.yaml"), mission).unwrap();
        Self { dir }
    }
    fn mission(&self) -> PathBuf {
        self.dir.path().join("m.yaml")
    }
}

const OK_HEIGHTS: &str = "1,2,3\n4,5,6\n7,8,9\n";
const CORNERS: &str = "start: {row: 0, col: 0}\ngoal: {row: 2, col: 2}\n";

fn fails_with(mission: &Path, needles: &[&str]) {
    let out = antplan(&["plan", mission.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_good_case_plans() {
    let c = Case::new(OK_HEIGHTS, None, CORNERS);
    let out = antplan(&["plan", c.mission().to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn missing_mission_file() {
    fails_with(
        Path::new("missions/does-not-exist.yaml"),
        &["does-not-exist.yaml"],
    );
}

#[test]
fn malformed_yaml_names_line() {
    let c = Case::new(OK_HEIGHTS, None, "start: {row: 0, col: 0\ngoal: [\n");
    fails_with(&c.mission(), &["m.yaml", "line"]);
}

#[test]
fn unknown_key() {
    let c = Case::new(OK_HEIGHTS, None, &format!("{CORNERS}clearence_m: 5\n"));
    fails_with(&c.mission(), &["m.yaml", "clearence_m"]);
    let c = Case::new(
        OK_HEIGHTS,
        None,
        &format!("{CORNERS}planner: {{antz: 5}}\n"),
    );
    fails_with(&c.mission(), &["m.yaml", "antz"]);
}

#[test]
fn ragged_grid_names_the_line() {
    let c = Case::new("1,2,3\n4,5\n7,8,9\n", None, CORNERS);
    fails_with(&c.mission(), &["h.csv", "line 2"]);
}

#[test]
fn layers_that_disagree() {
    let c = Case::new(OK_HEIGHTS, Some("0,0\n0,0\n"), CORNERS);
    fails_with(&c.mission(), &["o.csv"]);
}

#[test]
fn nan_and_text_heights() {
    let c = Case::new("1,2,3\n4,NaN,6\n7,8,9\n", None, CORNERS);
    fails_with(&c.mission(), &["h.csv", "line 2"]);
    let c = Case::new("1,2,3\n4,5,6\n7,eight,9\n", None, CORNERS);
    fails_with(&c.mission(), &["h.csv", "line 3", "eight"]);
}

#[test]
fn start_or_goal_outside_or_on_an_obstacle() {
    let c = Case::new(
        OK_HEIGHTS,
        None,
        "start: {row: 0, col: 0}\ngoal: {row: 5, col: 2}\n",
    );
    fails_with(&c.mission(), &["m.yaml", "goal", "outside"]);
    let c = Case::new(OK_HEIGHTS, Some("1,0,0\n0,0,0\n0,0,0\n"), CORNERS);
    fails_with(&c.mission(), &["m.yaml", "start", "obstacle"]);
}

#[test]
fn unreachable_goal() {
    let c = Case::new(OK_HEIGHTS, Some("0,0,0\n1,1,1\n0,0,0\n"), CORNERS);
    fails_with(&c.mission(), &["m.yaml", "cannot be reached"]);
    // A diagonal gap is no gap: corners cannot be cut.
    let c = Case::new(OK_HEIGHTS, Some("0,1,0\n1,0,0\n0,0,0\n"), CORNERS);
    fails_with(&c.mission(), &["cannot be reached"]);
}

#[test]
fn zero_ants_or_iterations() {
    let c = Case::new(
        OK_HEIGHTS,
        None,
        &format!("{CORNERS}planner: {{ants: 0}}\n"),
    );
    fails_with(&c.mission(), &["m.yaml", "planner.ants"]);
    let c = Case::new(
        OK_HEIGHTS,
        None,
        &format!("{CORNERS}planner: {{iterations: 0}}\n"),
    );
    fails_with(&c.mission(), &["m.yaml", "planner.iterations"]);
}

#[test]
fn truncated_hgt() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("N46E008.hgt"), vec![0u8; 1000]).unwrap();
    std::fs::write(
        dir.path().join("m.yaml"),
        "terrain: N46E008.hgt\nstart: {row: 0, col: 0}\ngoal: {row: 1, col: 1}\n",
    )
    .unwrap();
    fails_with(&dir.path().join("m.yaml"), &["N46E008.hgt"]);
}

#[test]
fn logs_are_plain_text_when_stderr_is_not_a_terminal() {
    let out = antplan(&["--log-level", "info", "plan", "missions/paper-10x10.yaml"]);
    assert!(out.status.success(), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("INFO"), "no log lines to look at: {err}");
    assert!(
        !err.contains('\u{1b}'),
        "ANSI escape in piped logs: {err:?}"
    );
}
