//! The daemon against hostile or careless input, end to end with the real binary: the watch
//! folder takes whole files only, the API opens nothing outside its folders, the bearer scheme is
//! case-insensitive, and a planner past its time limit fails its job while the daemon serves the
//! next one. Every wait is bounded.

use crate::daemon_support;

use std::io::Write;
use std::net::SocketAddr;
use std::time::Duration;

use daemon_support::*;

#[test]
fn the_watch_folder_plans_the_finished_file_never_its_first_half() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (_d, addr) = daemon(&cfg);
    let watch = dir.path().join("watch");

    // Written in two parts 1.6 s apart, as a slow producer (or a copy over a network) does. The
    // first half parses on its own: default 30 m clearance, no ceiling.
    let path = watch.join("split.yaml");
    let first = mission("sim1", "paper-30x30");
    std::fs::write(&path, &first).unwrap();
    std::thread::sleep(Duration::from_millis(1600));
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .unwrap();
    f.write_all(b"clearance_m: 80\nmax_altitude_m: 2000\n")
        .unwrap();
    drop(f);
    let job = wait_result(&watch.join("split.yaml.result.json"), |_| true);
    assert_done_and_verified(&job);
    let lowest = job["plan"]["lowest_clearance_m"].as_f64().unwrap();
    assert!(lowest >= 80.0 - 0.01, "planned from the first half: {job}");
    let jobs = http(addr, "GET", "/missions", None).json();
    assert_eq!(jobs["jobs"].as_array().unwrap().len(), 1, "{jobs}");
    // Changed after its result was written: a new job, and the result is replaced.
    let id = job["id"].as_str().unwrap().to_string();
    std::fs::write(&path, mission("sim1", "paper-10x10")).unwrap();
    let again = wait_result(&watch.join("split.yaml.result.json"), |v| {
        v["id"] != id.as_str()
    });
    assert_done_and_verified(&again);
    assert_eq!(again["plan"]["goal"], serde_json::json!([9, 9]), "{again}");

    // A file that does not parse fails; once fixed it is taken again and its result replaced.
    let broken = watch.join("fixed.yaml");
    std::fs::write(&broken, "start: nowhere\n").unwrap();
    let r = wait_result(&watch.join("fixed.yaml.result.json"), |_| true);
    assert_eq!(r["state"], "failed", "{r}");
    // A partial file and a dotfile are never read, however long they stay.
    std::fs::write(watch.join("next.yaml.part"), "start: nowhere\n").unwrap();
    std::fs::write(watch.join(".hidden.yaml"), "start: nowhere\n").unwrap();
    std::fs::write(&broken, mission("sim1", "paper-10x10")).unwrap();
    let r = wait_result(&watch.join("fixed.yaml.result.json"), |v| {
        v["state"] != "failed"
    });
    assert_done_and_verified(&r);
    // The atomic rename: the whole file appears at once.
    std::fs::rename(watch.join("next.yaml.part"), watch.join("next.yaml")).unwrap();
    let r = wait_result(&watch.join("next.yaml.result.json"), |_| true);
    assert_eq!(r["state"], "failed");
    assert!(!watch.join(".hidden.yaml.result.json").exists());
    assert!(!watch.join("next.yaml.part.result.json").exists());
}

/// A POST whose terrain is `terrain`: its status and error.
fn post_terrain(addr: SocketAddr, terrain: &str) -> (u16, String) {
    let body = mission("sim1", "paper-10x10")
        .replace("terrain: paper-10x10", &format!("terrain: '{terrain}'"));
    let a = http(addr, "POST", "/missions", Some(&body));
    (
        a.status,
        a.json()["error"].as_str().unwrap_or("").to_string(),
    )
}

#[test]
fn the_api_opens_nothing_outside_its_folders_and_says_the_same_for_missing_and_forbidden() {
    let dir = tempfile::tempdir().unwrap();
    let (missions, terrain, secret) = (
        dir.path().join("missions"),
        dir.path().join("terrain"),
        dir.path().join("secret"),
    );
    for d in [&missions, &terrain, &secret] {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(secret.join("s.csv"), "31337.5,1\n2,3\n").unwrap();
    // A terrain in an allowed folder whose YAML points outside it.
    std::fs::write(
        terrain.join("sneaky.yaml"),
        "name: sneaky\nheights_csv: ../secret/s.csv\n",
    )
    .unwrap();
    std::os::unix::fs::symlink(secret.join("s.csv"), missions.join("link.csv")).unwrap();
    std::fs::copy(
        repo().join("terrain/paper-10x10.heights.csv"),
        terrain.join("hills.csv"),
    )
    .unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let cfg = dir.path().join("daemon.yaml");
    std::fs::write(
        &cfg,
        format!(
            "port: 0\nstate_dir: state\nmissions_dir: missions\nterrains:\n  paper-10x10: {}\n  sneaky-ok: terrain/hills.csv\n\
             vehicles:\n  - {{name: sim1, endpoint: '{endpoint}'}}\n",
            repo().join("terrain/paper-10x10.yaml").display()
        ),
    )
    .unwrap();
    let (_d, addr) = daemon(&cfg);

    let (status, missing) = post_terrain(addr, "../secret/nothing.csv");
    assert_eq!(status, 400, "{missing}");
    for forbidden in [
        "../secret/s.csv",
        "../../../../../../../../../../etc/passwd",
        "link.csv",
    ] {
        let (status, err) = post_terrain(addr, forbidden);
        assert_eq!(status, 400, "{forbidden}: {err}");
        // Word for word the answer for a missing file: it tells nothing about what exists.
        assert_eq!(
            err.replace(forbidden, "X"),
            missing.replace("../secret/nothing.csv", "X"),
            "{forbidden}"
        );
        assert!(!err.contains("31337"), "{err}");
    }
    // Allowed folders: the folder of a configured terrain, relative to the missions folder (as
    // the bundled missions say `../terrain/...`). A YAML there that names a file outside them
    // fails its job without reading the file.
    let (status, err) = post_terrain(addr, "../terrain/hills.csv");
    assert_eq!(status, 202, "{err}");
    let body = mission("sim1", "paper-10x10")
        .replace("terrain: paper-10x10", "terrain: ../terrain/sneaky.yaml");
    let id = submit(addr, &body);
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_eq!(job["state"], "failed", "{job}");
    let reason = job["reason"].as_str().unwrap();
    // The same words whether the file is missing or forbidden.
    assert!(reason.contains("cannot read `../secret/s.csv`"), "{reason}");
    assert!(!reason.contains("31337"), "{reason}");

    // `terrain_files: false`: configured names only.
    let text = std::fs::read_to_string(&cfg).unwrap().replace(
        "state_dir: state\n",
        "state_dir: state2\nterrain_files: false\n",
    );
    let names_only = dir.path().join("names-only.yaml");
    std::fs::write(&names_only, text).unwrap();
    let (_d, addr) = daemon(&names_only);
    let (status, err) = post_terrain(addr, "../terrain/hills.csv");
    assert_eq!(status, 400, "{err}");
    assert!(err.contains("configured terrain names only"), "{err}");
    let (status, err) = post_terrain(addr, "paper-10x10");
    assert_eq!(status, 202, "{err}");
}

/// A GET with a raw `Authorization` header: its status.
fn get_with_authorization(addr: SocketAddr, value: &str) -> u16 {
    let (head, _) = get_raw(addr, "/health", &format!("Authorization: {value}\r\n"));
    head.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn the_bearer_scheme_is_case_insensitive() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), &[], &format!("bearer_token: {TOKEN}\n"));
    let (_d, addr) = daemon(&cfg);
    for scheme in ["Bearer", "bearer", "BEARER"] {
        assert_eq!(
            get_with_authorization(addr, &format!("{scheme} {TOKEN}")),
            200,
            "{scheme}"
        );
    }
    assert_eq!(get_with_authorization(addr, &format!("Basic {TOKEN}")), 401);
    assert_eq!(
        get_with_authorization(addr, "bearer wrong-token-0123456789"),
        401
    );
}

#[test]
fn a_planner_past_its_time_limit_fails_its_job_and_the_daemon_serves_the_next() {
    let dir = tempfile::tempdir().unwrap();
    let (vehicle, endpoint) = sim(&[]);
    let cfg = config(
        dir.path(),
        &[("sim1", &endpoint)],
        "plan_time_limit_s: 0.5\n",
    );
    let (d, addr) = daemon(&cfg);
    // Legal parameters, but far more work than half a second.
    let slow = mission("sim1", "paper-30x30").replace(
        "planner: {algorithm: astar}",
        "planner: {algorithm: refined, ants: 1000, iterations: 1000, stall_iterations: 0}",
    );
    let id = submit(addr, &slow);
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_eq!(job["state"], "failed", "{job}");
    let reason = job["reason"].as_str().unwrap();
    assert!(reason.starts_with("planning: stopped after "), "{reason}");
    assert!(
        reason.ends_with(" iterations: time limit 0.5 s"),
        "{reason}"
    );
    assert!(job["items"].as_array().unwrap().is_empty());
    // The daemon is still there and takes the next job.
    assert_eq!(http(addr, "GET", "/health", None).json()["status"], "ok");
    let next = submit(addr, &mission("sim1", "paper-10x10"));
    let job = wait_job(addr, &next, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    wait_stored(&vehicle, job["items"].as_array().unwrap().len());
    assert!(d.terminate().success());
}

#[test]
fn sigterm_right_after_the_daemon_says_it_is_up_still_shuts_it_down_cleanly() {
    // The signal handlers are installed before the first line: a supervisor that stops the daemon
    // at once gets the clean shutdown (exit 0), not a process killed by the default action.
    for _ in 0..3 {
        let dir = tempfile::tempdir().unwrap();
        let cfg = config(dir.path(), &[], "");
        let (d, _addr) = daemon(&cfg);
        let status = d.terminate();
        assert!(status.success(), "{status:?}");
    }
}
