//! The interlock, end to end: a mission is never uploaded over one an armed vehicle may be flying.
//! The daemon holds the job (`held`, with the reason) until the simulated vehicle lands and
//! disarms, unless the mission says `in_flight: replace`; `antplan upload` refuses an armed
//! vehicle (exit 1) unless given `--in-flight`. Every wait is bounded.

use crate::daemon_support;

use std::process::Command;
use std::time::{Duration, Instant};

use daemon_support::*;
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};

/// The vehicle as `GET /vehicles` shows it.
fn vehicle(addr: std::net::SocketAddr) -> serde_json::Value {
    http(addr, "GET", "/vehicles", None).json()["vehicles"][0].clone()
}

#[test]
fn a_job_for_a_flying_vehicle_is_held_until_it_lands_unless_it_asks_to_replace() {
    let dir = tempfile::tempdir().unwrap();
    // Slow enough that the flight outlasts the checks below.
    let (sim, endpoint) = sim(&["--fly", "--speedup", "4"]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (_d, addr) = daemon(&cfg);

    let first = submit(addr, &mission("sim1", "paper-30x30"));
    let job = wait_job(addr, &first, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    let first_items = job["items"].as_array().unwrap().len();
    wait_stored(&sim, first_items);
    let a = http(addr, "POST", "/vehicles/sim1/start", Some(""));
    assert_eq!(a.status, 200, "{}", a.body);
    // The sim's heartbeat now says armed, AUTO, and the daemon shows it.
    let deadline = Instant::now() + WAIT;
    while vehicle(addr)["armed"] != true {
        assert!(Instant::now() < deadline, "never armed: {}", vehicle(addr));
        std::thread::sleep(Duration::from_millis(50));
    }
    let v = vehicle(addr);
    assert_eq!(v["mode"], "AUTO", "{v}");
    assert_eq!(v["in_auto"], true, "{v}");

    // The defect: this one was uploaded over the flight and marked done.
    let second = submit(addr, &mission("sim1", "paper-10x10"));
    let held = wait_job(addr, &second, |s| s != "queued" && s != "planning");
    assert_eq!(held["state"], "held", "{held}");
    let reason = held["reason"].as_str().unwrap();
    assert!(
        reason.contains("armed (AUTO)") && reason.contains("in_flight: replace"),
        "{reason}"
    );
    assert!(held["readback"].is_null());
    let listed = http(addr, "GET", "/missions", None).json();
    assert!(
        listed["jobs"]
            .as_array()
            .unwrap()
            .iter()
            .any(|j| j["id"] == second.as_str() && j["state"] == "held"),
        "{listed}"
    );

    // Asked for explicitly, a replacement goes up during the flight.
    let replace =
        mission("sim1", "paper-10x10").replace("name: t-sim1", "name: replace\nin_flight: replace");
    let third = submit(addr, &replace);
    let job = wait_job(addr, &third, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    // By the in-flight sequence: never a write in AUTO, every step in the record with its time.
    let steps: Vec<&str> = job["readback"]["in_flight_steps"]
        .as_array()
        .unwrap_or_else(|| panic!("{job}"))
        .iter()
        .map(|s| s["step"].as_str().unwrap())
        .collect();
    assert_eq!(
        steps,
        ["guided", "upload", "verify", "set_current", "auto"],
        "{job}"
    );
    assert!(
        job["readback"]["in_flight_steps"][0]["took_s"].is_f64(),
        "{job}"
    );
    let j: Vec<String> = sim
        .lines()
        .iter()
        .filter_map(|l| l.strip_prefix("flight: ").map(str::to_string))
        .collect();
    let found = antplan::link::sim::journal::writes_in_auto(j.iter().map(String::as_str));
    assert!(found.is_empty(), "{found:?}");
    let stored = |sim: &Proc| {
        sim.lines()
            .iter()
            .filter(|l| l.starts_with("mission stored"))
            .count()
    };
    let deadline = Instant::now() + WAIT;
    while stored(&sim) < 2 {
        assert!(Instant::now() < deadline, "{:?}", sim.lines());
        std::thread::sleep(Duration::from_millis(50));
    }

    // Until the vehicle disarms, the held job uploads nothing. The sim's lines are read before
    // the daemon's view: a vehicle still armed after the read was armed during it.
    let deadline = Instant::now() + WAIT;
    loop {
        let before = stored(&sim);
        let v = vehicle(addr);
        if v["armed"] == false {
            break;
        }
        assert_eq!(
            before,
            2,
            "a mission was uploaded to an armed vehicle: {:?}",
            sim.lines()
        );
        assert_eq!(
            http(addr, "GET", &format!("/missions/{second}"), None).json()["state"],
            "held"
        );
        assert!(Instant::now() < deadline, "the flight never ended: {v}");
        std::thread::sleep(Duration::from_millis(100));
    }
    // Landed and disarmed: the held job goes up.
    let job = wait_job(addr, &second, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    assert!(job["reason"].is_null(), "{job}");
    let deadline = Instant::now() + WAIT;
    while stored(&sim) < 3 {
        assert!(Instant::now() < deadline, "{:?}", sim.lines());
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_held_job_fails_after_the_held_timeout_and_uploads_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, endpoint) = sim(&["--fly"]);
    arm(&endpoint, true);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "held_timeout_s: 1\n");
    let (_d, addr) = daemon(&cfg);
    let id = submit(addr, &mission("sim1", "paper-10x10"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_eq!(job["state"], "failed", "{job}");
    let reason = job["reason"].as_str().unwrap();
    assert!(
        reason.contains("stayed armed (STABILIZE)") && reason.contains("nothing was uploaded"),
        "{reason}"
    );
    assert!(
        !sim.lines().iter().any(|l| l.starts_with("mission stored")),
        "{:?}",
        sim.lines()
    );
}

/// The jobs `GET /missions` lists, oldest first.
fn jobs(addr: std::net::SocketAddr) -> Vec<serde_json::Value> {
    http(addr, "GET", "/missions", None).json()["jobs"]
        .as_array()
        .unwrap()
        .clone()
}

/// Waits until the `n`-th job (0 = oldest) exists and `until` holds for it.
fn wait_nth(
    addr: std::net::SocketAddr,
    n: usize,
    until: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let deadline = Instant::now() + WAIT;
    loop {
        if let Some(j) = jobs(addr).get(n).filter(|j| until(j)) {
            return j.clone();
        }
        assert!(Instant::now() < deadline, "{:?}", jobs(addr));
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn armed_outside_auto_holds_the_job_and_a_watched_file_replaced_meanwhile_uploads_only_its_new_content(
) {
    let dir = tempfile::tempdir().unwrap();
    let (sim, endpoint) = sim(&["--fly"]);
    // Armed on the ground, in STABILIZE: not flying a mission, and still never written over.
    arm(&endpoint, true);
    let cfg = config(
        dir.path(),
        &[("sim1", &endpoint)],
        "watch_settle_s: 0.2
",
    );
    let (_d, addr) = daemon(&cfg);
    let watch = dir.path().join("watch");
    let survey = watch.join("survey.yaml");
    std::fs::write(&survey, mission("sim1", "paper-10x10")).unwrap();
    let old = wait_nth(addr, 0, |j| j["state"] == "held");
    let reason = old["reason"].as_str().unwrap();
    assert!(reason.contains("is armed (STABILIZE)"), "{reason}");

    // Replaced while its job is held: the new content is a second job, held too.
    let staged = dir.path().join("survey.yaml");
    std::fs::write(&staged, mission("sim1", "paper-30x30")).unwrap();
    std::fs::rename(&staged, &survey).unwrap();
    let new = wait_nth(addr, 1, |j| j["state"] == "held");
    assert_eq!(jobs(addr)[0]["state"], "held");

    // Disarmed: only the new content goes up; the old job is cancelled, saying why.
    arm(&endpoint, false);
    let new_id = new["id"].as_str().unwrap();
    let done = wait_job(addr, new_id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&done);
    let old = wait_job(addr, old["id"].as_str().unwrap(), |s| s != "held");
    assert_eq!(old["state"], "cancelled", "{old}");
    assert!(
        old["reason"].as_str().unwrap().contains("was replaced"),
        "{old}"
    );
    // The file's result is the new content's (written just after its job ends).
    let deadline = Instant::now() + WAIT;
    loop {
        let result = std::fs::read_to_string(watch.join("survey.yaml.result.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
        match result {
            Some(r) if r["id"] == new_id => break,
            r => assert!(Instant::now() < deadline, "{r:?}"),
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    // The old content never went up: its job has no readback (the new job's is verified above).
    assert!(old["readback"].is_null(), "{old}");
    drop(sim);
}

/// Arms (or disarms) the sim with COMMAND_LONG, as a pilot's ground station would.
fn arm(endpoint: &str, on: bool) {
    let param1 = if on { 1.0 } else { 0.0 };
    let result = command_ack(endpoint, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, param1);
    assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
}

#[test]
fn upload_refuses_an_armed_vehicle_unless_in_flight_is_given() {
    let (sim, endpoint) = sim(&["--fly"]);
    let mission = repo().join("missions/paper-10x10.yaml");
    let upload = |extra: &[&str]| {
        let mut args = vec!["upload", mission.to_str().unwrap(), "--to", &endpoint];
        args.extend_from_slice(extra);
        Command::new(BIN).args(&args).output().unwrap()
    };
    // Disarmed: an ordinary upload.
    let out = upload(&[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    arm(&endpoint, true);
    let out = upload(&[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("is armed (STABILIZE)")
            && err.contains("nothing was uploaded")
            && err.contains("--in-flight"),
        "{err}"
    );
    assert!(
        out.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // Another mission for the replacement, so that its verified readback cannot be the first
    // one still held (under load a vehicle may give up an upload and keep an identical mission).
    let other = repo().join("missions/paper-30x30.yaml");
    let out = Command::new(BIN)
        .args([
            "upload",
            other.to_str().unwrap(),
            "--to",
            &endpoint,
            "--in-flight",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    // Armed on the ground in STABILIZE: not flying its mission, so no mode change, but the
    // mission is read back and its current item set.
    assert!(
        err.contains("in flight (STABILIZE, not flying its mission)")
            && err.contains("in flight: set_current done in "),
        "{err}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let items: usize = stdout
        .split("uploaded ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    let stored = format!("mission stored: {items} items");
    let deadline = Instant::now() + WAIT;
    while !sim.lines().iter().any(|l| l.starts_with(&stored)) {
        assert!(Instant::now() < deadline, "{stored}: {:?}", sim.lines());
        std::thread::sleep(Duration::from_millis(50));
    }
}
