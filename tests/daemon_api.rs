//! The daemon binary end to end: simulated vehicles (`antplan sim`), a temporary configuration,
//! the HTTP API on 127.0.0.1, the watch folder, restarts and SIGTERM. Every wait is bounded.

use crate::daemon_support;

use std::process::Command;
use std::time::{Duration, Instant};

use antplan::daemon::client::request;
use daemon_support::*;
use serde_json::Value;

#[test]
fn a_mission_over_http_is_planned_uploaded_verified_and_kept_across_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let (vehicle, endpoint) = sim(&["--fly", "--speedup", "50"]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (d, addr) = daemon(&cfg);

    let health = http(addr, "GET", "/health", None);
    assert_eq!(health.status, 200);
    assert_eq!(health.json()["status"], "ok");

    let id = submit(addr, &mission("sim1", "paper-10x10"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    let items = job["items"].as_array().unwrap().len();
    // The vehicle itself stored exactly what the daemon reports.
    wait_stored(&vehicle, items);

    let list = http(addr, "GET", "/missions", None).json();
    assert!(list["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .any(|j| j["id"] == id.as_str()));

    // Start it: the sim flies and the daemon follows the items reached.
    let a = http(addr, "POST", "/vehicles/sim1/start", Some(""));
    assert_eq!(a.status, 200, "{}", a.body);
    let deadline = Instant::now() + WAIT;
    loop {
        let v = http(addr, "GET", "/vehicles", None).json();
        let v = &v["vehicles"][0];
        assert_eq!(v["link"], "connected", "{v}");
        let reached = v["items_reached"].as_array().unwrap();
        if reached.iter().any(|s| s.as_u64() == Some(items as u64 - 1)) {
            assert!(v["position"]["lat_deg"].is_number(), "{v}");
            assert!(v["current_item"].is_number(), "{v}");
            break;
        }
        assert!(Instant::now() < deadline, "the flight never ended: {v}");
        std::thread::sleep(Duration::from_millis(100));
    }

    assert!(d.terminate().success());
    let (d, addr) = daemon(&cfg);
    let again = http(addr, "GET", &format!("/missions/{id}"), None);
    assert_eq!(again.status, 200);
    assert_eq!(again.json()["state"], "done");
    assert_eq!(again.json()["items"], job["items"]);
    assert!(d.terminate().success());
}

#[test]
fn bad_requests_get_400_and_unknown_names_404() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (_d, addr) = daemon(&cfg);
    let a = http(addr, "POST", "/missions", Some("terrain: [unclosed"));
    assert_eq!(a.status, 400);
    assert!(
        a.json()["error"].as_str().unwrap().contains("mission"),
        "{}",
        a.body
    );
    let a = http(
        addr,
        "POST",
        "/missions",
        Some("terrain: paper-10x10\nbogus: 1\n"),
    );
    assert_eq!(a.status, 400, "{}", a.body);
    let a = http(
        addr,
        "POST",
        "/missions",
        Some(&mission("nobody", "paper-10x10")),
    );
    assert_eq!(a.status, 404, "{}", a.body);
    assert!(a.body.contains("nobody"));
    let a = http(
        addr,
        "POST",
        "/missions",
        Some(&mission("sim1", "no-such-terrain")),
    );
    assert_eq!(a.status, 400, "{}", a.body);
    let abs = mission("sim1", "paper-10x10").replace(
        "terrain: paper-10x10",
        &format!(
            "terrain: {}",
            repo().join("terrain/paper-10x10.yaml").display()
        ),
    );
    let a = http(addr, "POST", "/missions", Some(&abs));
    assert_eq!(a.status, 400, "{}", a.body);
    assert!(a.body.contains("absolute"), "{}", a.body);
    assert_eq!(http(addr, "GET", "/missions/nope", None).status, 404);
    assert_eq!(
        http(addr, "POST", "/vehicles/nobody/start", Some("")).status,
        404
    );
    // A JSON body works as well as YAML.
    let json = r#"{"terrain": "paper-10x10", "start": {"row": 0, "col": 0}, "goal": {"row": 9, "col": 9}, "planner": {"algorithm": "astar"}}"#;
    let a = http(addr, "POST", "/missions", Some(json));
    assert_eq!(a.status, 202, "{}", a.body);
}

#[test]
fn a_token_is_required_when_configured_and_a_public_bind_without_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), &[], "bearer_token: test-token-0123456789\n");
    let (_d, addr) = daemon(&cfg);
    let call = |token: Option<&str>| {
        request(addr, "GET", "/health", token, None, Duration::from_secs(10))
            .unwrap()
            .status
    };
    assert_eq!(call(None), 401);
    assert_eq!(call(Some("wrong-token-0123456789")), 401);
    assert_eq!(call(Some(TOKEN)), 200);

    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), &[], "");
    let text = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("listen: 127.0.0.1", "listen: 0.0.0.0");
    std::fs::write(&cfg, text).unwrap();
    let out = Command::new(BIN)
        .args(["daemon", "--config", cfg.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bearer_token") && err.contains("0.0.0.0"),
        "{err}"
    );
    assert!(out.stdout.is_empty(), "it must not have started");
}

#[test]
fn a_file_dropped_in_the_watch_folder_is_uploaded_once_with_its_result_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let (vehicle, endpoint) = sim(&[]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (_d, addr) = daemon(&cfg);
    let watch = dir.path().join("watch");
    // Written elsewhere and renamed in, as a careful producer does.
    let tmp = dir.path().join("drop.yaml");
    std::fs::write(&tmp, mission("sim1", "paper-30x30")).unwrap();
    std::fs::rename(&tmp, watch.join("drop.yaml")).unwrap();
    std::fs::write(watch.join("broken.yaml"), "start: nowhere\n").unwrap();
    let result = watch.join("drop.yaml.result.json");
    let deadline = Instant::now() + WAIT;
    let job = loop {
        if let Ok(text) = std::fs::read_to_string(&result) {
            break serde_json::from_str::<Value>(&text).unwrap();
        }
        assert!(Instant::now() < deadline, "no result file");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_done_and_verified(&job);
    wait_stored(&vehicle, job["items"].as_array().unwrap().len());
    let broken = watch.join("broken.yaml.result.json");
    while !broken.exists() {
        assert!(Instant::now() < deadline, "no result for the broken file");
        std::thread::sleep(Duration::from_millis(50));
    }
    let b: Value = serde_json::from_str(&std::fs::read_to_string(&broken).unwrap()).unwrap();
    assert_eq!(b["state"], "failed");
    // Once: one job for the file, however long it stays there.
    std::thread::sleep(Duration::from_millis(1500));
    let jobs = http(addr, "GET", "/missions", None).json();
    assert_eq!(jobs["jobs"].as_array().unwrap().len(), 1, "{jobs}");
}

#[test]
fn sigterm_mid_upload_cancels_the_job_and_never_reports_it_done() {
    let dir = tempfile::tempdir().unwrap();
    // The vehicle goes silent after 3 items: the upload hangs until SIGTERM.
    let (vehicle, endpoint) = sim(&["--freeze-after-items", "3"]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (d, addr) = daemon(&cfg);
    let id = submit(addr, &mission("sim1", "paper-30x30"));
    let job = wait_job(addr, &id, |s| s != "queued" && s != "planning");
    assert_eq!(job["state"], "uploading", "{job}");
    assert!(d.terminate().success(), "exit 0 after SIGTERM");
    let (_d, addr) = daemon(&cfg);
    let after = http(addr, "GET", &format!("/missions/{id}"), None).json();
    let state = after["state"].as_str().unwrap();
    assert!(state == "cancelled" || state == "interrupted", "{after}");
    assert!(after["readback"].is_null());
    assert!(!vehicle
        .lines()
        .iter()
        .any(|l| l.starts_with("mission stored")));
}

#[test]
fn two_vehicles_are_served_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let (va, ea) = sim(&[]);
    let (vb, eb) = sim(&["--sysid", "2"]);
    let cfg = config(dir.path(), &[("a", &ea), ("b", &eb)], "");
    let text = std::fs::read_to_string(&cfg).unwrap().replace(
        &format!("endpoint: '{eb}'}}"),
        &format!("endpoint: '{eb}', target_system: 2}}"),
    );
    std::fs::write(&cfg, text).unwrap();
    let (_d, addr) = daemon(&cfg);
    let ia = submit(addr, &mission("a", "paper-30x30"));
    let ib = submit(addr, &mission("b", "paper-10x10"));
    let ja = wait_job(addr, &ia, |s| s == "done" || s == "failed");
    let jb = wait_job(addr, &ib, |s| s == "done" || s == "failed");
    assert_done_and_verified(&ja);
    assert_done_and_verified(&jb);
    assert_eq!(ja["vehicle"], "a");
    assert_eq!(jb["vehicle"], "b");
    wait_stored(&va, ja["items"].as_array().unwrap().len());
    wait_stored(&vb, jb["items"].as_array().unwrap().len());
    let v = http(addr, "GET", "/vehicles", None).json();
    let v = v["vehicles"].as_array().unwrap();
    assert_eq!(v.len(), 2);
    assert!(v.iter().all(|v| v["link"] == "connected"), "{v:?}");
}

#[test]
fn a_silent_vehicle_is_reported_lost_and_recovers_when_it_comes_back() {
    let dir = tempfile::tempdir().unwrap();
    let (vehicle, endpoint) = sim(&[]);
    let cfg = config(
        dir.path(),
        &[("sim1", &endpoint)],
        "heartbeat_timeout_s: 1\n",
    );
    let (_d, addr) = daemon(&cfg);
    let v = wait_link(addr, "connected");
    assert!(
        v["autopilot"].as_str().unwrap().contains("ArduPilot"),
        "{v}"
    );
    assert!(v["last_heartbeat_s_ago"].is_number());
    drop(vehicle);
    let v = wait_link(addr, "lost");
    assert!(
        v["link_error"].as_str().unwrap().contains("no heartbeat"),
        "{v}"
    );
    // The same vehicle back on the same port: the link recovers without a daemon restart.
    let port = endpoint.rsplit(':').next().unwrap();
    let _back = Proc::spawn(&["sim", "--listen", &format!("udpin:127.0.0.1:{port}")]);
    wait_link(addr, "connected");
}

#[test]
fn a_signed_vehicle_is_served_with_the_key_file_of_the_config() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("sim.key");
    std::fs::write(&key, "correct horse battery staple\n").unwrap();
    let (vehicle, endpoint) = sim(&["--signing-key", key.to_str().unwrap()]);
    let cfg = config(dir.path(), &[], "");
    let text = std::fs::read_to_string(&cfg).unwrap().replace(
        "vehicles:\n",
        &format!("vehicles:\n  - {{name: s, endpoint: '{endpoint}', signing_key_file: sim.key}}\n"),
    );
    std::fs::write(&cfg, text).unwrap();
    let (_d, addr) = daemon(&cfg);
    let id = submit(addr, &mission("s", "paper-10x10"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    wait_stored(&vehicle, job["items"].as_array().unwrap().len());
}
