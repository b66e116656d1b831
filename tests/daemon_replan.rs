//! `POST /vehicles/{name}/replan` through the daemon against the flying sim: a mission submitted
//! and started through the API, a zone declared across its path ahead mid-flight; the re-plan job
//! records every step and ends done, the sim's journal shows no mission write in AUTO and the new
//! mission flown to its landing. A re-plan with no mission verified, a bad body and an unknown
//! vehicle are refused. Every wait is bounded.

use crate::daemon_support;

use std::time::{Duration, Instant};

use antplan::link::sim::journal::writes_in_auto;
use daemon_support::*;
use serde_json::Value;

fn zone_body(items: &[Value], (a, b): (usize, usize)) -> String {
    let t = 0.6;
    let (la, lo) = (
        items[a]["lat_deg"].as_f64().unwrap(),
        items[a]["lon_deg"].as_f64().unwrap(),
    );
    let (lb, lob) = (
        items[b]["lat_deg"].as_f64().unwrap(),
        items[b]["lon_deg"].as_f64().unwrap(),
    );
    let (c, d) = (la + t * (lb - la), lo + t * (lob - lo));
    let h = 0.00006;
    format!(
        "no_fly:\n  - name: fire\n    polygon: [{{lat_deg: {}, lon_deg: {}}}, {{lat_deg: {}, lon_deg: {}}}, {{lat_deg: {}, lon_deg: {}}}, {{lat_deg: {}, lon_deg: {}}}]\nmargin_m: 3\n",
        c - h, d - h, c - h, d + h, c + h, d + h, c + h, d - h
    )
}

#[test]
fn a_zone_declared_through_the_api_mid_flight_is_flown_around() {
    let (sim, endpoint) = sim(&["--fly", "--speedup", "3"]);
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), &[("v", &endpoint)], "");
    let (_daemon, addr) = daemon(&cfg);
    wait_link(addr, "connected");
    let id = submit(addr, &mission("v", "paper-30x30"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    let items = job["items"].as_array().unwrap().clone();
    let leg = crate::link_support::longest_leg(&items);
    let start = http(addr, "POST", "/vehicles/v/start", Some("{}"));
    assert_eq!(start.status, 200, "{}", start.body);
    // Before the long leg: the re-plan waits for room on a leg if it must.
    let deadline = Instant::now() + WAIT;
    loop {
        let v = &http(addr, "GET", "/vehicles", None).json()["vehicles"][0];
        if v["current_item"]
            .as_u64()
            .is_some_and(|c| c as usize >= leg.0 - 1)
        {
            break;
        }
        assert!(Instant::now() < deadline, "never near the leg: {v}");
        std::thread::sleep(Duration::from_millis(50));
    }
    let a = http(
        addr,
        "POST",
        "/vehicles/v/replan",
        Some(&zone_body(&items, leg)),
    );
    assert_eq!(a.status, 202, "{}", a.body);
    let rid = a.json()["id"].as_str().unwrap().to_string();
    let done = wait_job(addr, &rid, |s| s == "done" || s == "failed");
    assert_eq!(done["state"], "done", "{done}");
    let steps: Vec<&str> = done["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["step"].as_str().unwrap())
        .collect();
    assert_eq!(steps, crate::link_support::REPLAN_STEPS, "{done}");
    // The job list (and the status page, which shows it) has the steps too.
    let list = http(addr, "GET", "/missions", None).json();
    let listed = list["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|j| j["id"] == rid.as_str())
        .unwrap()
        .clone();
    assert!(
        listed["steps"]
            .as_array()
            .is_some_and(|s| s.len() == 9 && s[8].as_str().unwrap().starts_with("resumed ")),
        "{listed}"
    );
    let n = done["items"].as_array().unwrap().len();
    assert_eq!(done["readback"]["items"].as_u64(), Some(n as u64), "{done}");
    assert!(done["items"]
        .as_array()
        .unwrap()
        .iter()
        .all(|i| i["command"] != 22));
    // The new plan is the job's: it starts at C (item 1), not at the mission's start, the
    // warnings say what the fence lacks, and its map shows the new zone's cells and the new path.
    let plan = &done["plan"];
    assert_ne!(plan["start"], job["plan"]["start"], "{plan}");
    assert_eq!(plan["items"].as_u64(), Some(n as u64), "{plan}");
    assert!(
        plan["warnings"]
            .as_array()
            .is_some_and(|w| w.iter().any(|w| w.as_str().unwrap().contains("new zones"))),
        "{plan}"
    );
    let runs = |j: &Value| j["map"]["added_obstacles"].as_array().map_or(0, Vec::len);
    assert!(runs(&done) > runs(&job), "{}", done["map"]);
    let svg = http(addr, "GET", &format!("/missions/{rid}/map.svg"), None);
    assert_eq!(svg.status, 200, "{}", svg.body);
    assert!(
        svg.body.starts_with("<svg") || svg.body.contains("<svg"),
        "{}",
        svg.body
    );

    // It lands at the end of the new mission (the second disarm: it booted disarmed).
    wait_disarmed(&sim, 2, WAIT * 2);
    let j = journal(&sim);
    let violations = writes_in_auto(j.iter().map(String::as_str));
    assert!(violations.is_empty(), "{violations:?}\n{j:#?}");
    let count = j
        .iter()
        .rposition(|e| e == &format!("mission count {n}"))
        .unwrap_or_else(|| panic!("{j:#?}"));
    let reached: Vec<usize> = reached_in(&j, count, j.len())
        .into_iter()
        .map(usize::from)
        .collect();
    assert_eq!(reached.first(), Some(&1), "{j:#?}");
    assert_eq!(reached.last(), Some(&(n - 1)), "{j:#?}");
    assert!(reached.windows(2).all(|w| w[0] < w[1]), "{reached:?}");
}

#[test]
fn a_replan_without_a_verified_mission_or_with_a_bad_body_is_refused() {
    let (_sim, endpoint) = sim(&["--fly"]);
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), &[("v", &endpoint)], "");
    let (_daemon, addr) = daemon(&cfg);
    wait_link(addr, "connected");
    let body = "goal: {row: 5, col: 5}\n";
    let a = http(addr, "POST", "/vehicles/nope/replan", Some(body));
    assert_eq!(a.status, 404, "{}", a.body);
    let a = http(addr, "POST", "/vehicles/v/replan", Some("{}"));
    assert_eq!(a.status, 400, "{}", a.body);
    assert!(a.body.contains("needs new no_fly zones"), "{}", a.body);
    let a = http(
        addr,
        "POST",
        "/vehicles/v/replan",
        Some("goal: {row: 1, col: 1}\nextra: 1\n"),
    );
    assert_eq!(a.status, 400, "{}", a.body);
    let a = http(addr, "POST", "/vehicles/v/replan", Some(body));
    assert_eq!(a.status, 202, "{}", a.body);
    let id = a.json()["id"].as_str().unwrap().to_string();
    let j = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_eq!(j["state"], "failed", "{j}");
    let reason = j["reason"].as_str().unwrap();
    assert!(reason.contains("no mission was verified"), "{reason}");
    assert!(reason.contains("nothing was sent"), "{reason}");
}
