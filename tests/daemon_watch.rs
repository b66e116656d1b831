//! The watch folder's identity rule, end to end with the real binary: a file is known by its
//! content, so new content moved in with an older mtime is a new job, the same content is never
//! taken twice however often it is touched, and `x.yaml` and `x.json` each get their own job and
//! result (`FILE.result.json`, never taken as a mission). Every wait is bounded.

use crate::daemon_support;

use std::net::SocketAddr;
use std::path::Path;
use std::time::{Duration, SystemTime};

use daemon_support::*;

fn job_count(addr: SocketAddr) -> usize {
    http(addr, "GET", "/missions", None).json()["jobs"]
        .as_array()
        .unwrap()
        .len()
}

/// Sets `path`'s modification time.
fn set_mtime(path: &Path, t: SystemTime) {
    std::fs::File::options()
        .write(true)
        .open(path)
        .unwrap()
        .set_modified(t)
        .unwrap();
}

#[test]
fn new_content_moved_in_with_an_older_mtime_is_taken_and_the_same_content_never_twice() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "watch_settle_s: 0.2\n");
    let (_d, addr) = daemon(&cfg);
    let watch = dir.path().join("watch");
    let survey = watch.join("survey.yaml");
    let result = watch.join("survey.yaml.result.json");

    std::fs::write(&survey, mission("sim1", "paper-10x10")).unwrap();
    let first = wait_result(&result, |_| true);
    assert_done_and_verified(&first);
    let first_id = first["id"].as_str().unwrap().to_string();

    // The README's way: written elsewhere, then `mv` (which keeps the older mtime) over it.
    let staged = dir.path().join("survey.yaml");
    std::fs::write(&staged, mission("sim1", "paper-30x30")).unwrap();
    set_mtime(&staged, SystemTime::now() - Duration::from_secs(3600));
    std::fs::rename(&staged, &survey).unwrap();
    let second = wait_result(&result, |v| v["id"] != first_id.as_str());
    assert_done_and_verified(&second);
    assert_eq!(
        second["plan"]["goal"],
        serde_json::json!([29, 29]),
        "{second}"
    );
    assert_eq!(job_count(addr), 2);

    // Touched, and written again with the same bytes: the same content, no new job, over many
    // polls and settle times (the guard that takes a content once).
    set_mtime(&survey, SystemTime::now());
    std::thread::sleep(Duration::from_millis(1200));
    std::fs::write(&survey, mission("sim1", "paper-30x30")).unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    assert_eq!(job_count(addr), 2, "the same content was taken again");
    let still = wait_result(&result, |_| true);
    assert_eq!(still["id"], second["id"]);
}

#[test]
fn x_yaml_and_x_json_dropped_together_each_get_a_job_and_a_result() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "watch_settle_s: 0.2\n");
    let (_d, addr) = daemon(&cfg);
    let watch = dir.path().join("watch");
    let json = r#"{"name": "x-json", "terrain": "paper-10x10", "start": {"row": 0, "col": 0},
        "goal": {"row": 9, "col": 9}, "planner": {"algorithm": "astar"}, "vehicle": "sim1"}"#;
    std::fs::write(watch.join("x.json"), json).unwrap();
    std::fs::write(watch.join("x.yaml"), mission("sim1", "paper-30x30")).unwrap();
    let from_yaml = wait_result(&watch.join("x.yaml.result.json"), |_| true);
    let from_json = wait_result(&watch.join("x.json.result.json"), |_| true);
    assert_done_and_verified(&from_yaml);
    assert_done_and_verified(&from_json);
    assert_eq!(from_json["mission"], "x-json");
    assert_eq!(from_yaml["plan"]["goal"], serde_json::json!([29, 29]));
    assert!(from_yaml["source"]["path"]
        .as_str()
        .unwrap()
        .ends_with("x.yaml"));
    assert!(from_json["source"]["path"]
        .as_str()
        .unwrap()
        .ends_with("x.json"));
    // The results are JSON files in the folder, and never missions.
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(job_count(addr), 2);
    assert!(!watch.join("x.json.result.json.result.json").exists());
}
