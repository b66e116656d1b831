//! `antplan replan` through the binary against the flying sim (`antplan sim --fly`, which behaves
//! as ArduCopter 4.7 in flight: a mission write in AUTO restarts the command flown). The copter
//! flies paper-30x30; a zone is declared across its path ahead; the journal (`flight: ` lines)
//! must show GUIDED before the first MISSION_COUNT, no write in AUTO, C made current before AUTO,
//! then C and every new item reached in order, the landing and the disarm; every leg of the new
//! mission stays outside the zone by the margin. A zone inside the stopping distance brakes; a
//! vehicle holding another mission is left alone. Every wait is bounded.

use crate::daemon_support;

use std::path::Path;
use std::process::Command;

use antplan::geo::LatLon;
use antplan::link::sim::journal::writes_in_auto;
use antplan::mission::import::parse_wpl;
use antplan::mission::replan::commit::closest_zone;
use antplan::mission::{MissionItem, NoFlyZone};
use daemon_support::*;
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};

fn mission() -> std::path::PathBuf {
    repo().join("missions/paper-30x30.yaml")
}

/// The bundled mission as planned (the same seed gives the same items).
fn planned(dir: &Path) -> Vec<MissionItem> {
    let out = dir.join("p.waypoints");
    let o = Command::new(BIN)
        .args([
            "export",
            mission().to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    parse_wpl(&std::fs::read_to_string(out).unwrap()).unwrap()
}

fn at(i: &MissionItem) -> LatLon {
    LatLon {
        lat_deg: i.lat_deg,
        lon_deg: i.lon_deg,
    }
}

/// A square zone of `half_deg` around the point `t` of the way from item `a` to item `b`.
fn zone(items: &[MissionItem], a: usize, b: usize, t: f64, half_deg: f64) -> NoFlyZone {
    let (p, q) = (at(&items[a]), at(&items[b]));
    let c = LatLon {
        lat_deg: p.lat_deg + t * (q.lat_deg - p.lat_deg),
        lon_deg: p.lon_deg + t * (q.lon_deg - p.lon_deg),
    };
    let v = |dlat: f64, dlon: f64| LatLon {
        lat_deg: c.lat_deg + dlat,
        lon_deg: c.lon_deg + dlon,
    };
    NoFlyZone {
        name: Some("fire".into()),
        polygon: vec![
            v(-half_deg, -half_deg),
            v(-half_deg, half_deg),
            v(half_deg, half_deg),
            v(half_deg, -half_deg),
        ],
    }
}

fn request(dir: &Path, zone: &NoFlyZone) -> std::path::PathBuf {
    request_with(
        dir,
        serde_json::json!({ "no_fly": [zone], "margin_m": 3.0 }),
    )
}

fn request_with(dir: &Path, body: serde_json::Value) -> std::path::PathBuf {
    let path = dir.join("request.yaml");
    std::fs::write(&path, serde_yaml::to_string(&body).unwrap()).unwrap();
    path
}

/// Runs the binary with `args`; it must succeed.
fn run_ok(args: &[&str]) {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Flies the bundled mission on a fresh sim (at `speedup`) until it heads for item `seq`.
fn flying_until(seq: u16, speedup: &str) -> (Proc, String) {
    let (sim, endpoint) = sim(&["--fly", "--speedup", speedup]);
    run_ok(&["upload", mission().to_str().unwrap(), "--to", &endpoint]);
    assert_eq!(
        command_ack(&endpoint, MavCmd::MAV_CMD_MISSION_START, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    wait_entry(&sim, &format!("at item {seq}"), |e| {
        e == format!("current {seq}")
    });
    (sim, endpoint)
}

fn replan(endpoint: &str, request: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<String> = vec![
        "replan".into(),
        mission().to_str().unwrap().to_string(),
        "--to".into(),
        endpoint.to_string(),
        "--request".into(),
        request.to_str().unwrap().to_string(),
        "--stop-latency-s".into(),
        "1".into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    Command::new(BIN).args(&args[..]).output().unwrap()
}

#[test]
fn a_zone_across_the_path_ahead_is_flown_around_without_a_write_in_auto() {
    let dir = tempfile::tempdir().unwrap();
    let items = planned(dir.path());
    // Across the path well ahead of item 4: on the long leg from item 12 to 13.
    let z = zone(&items, 12, 13, 0.6, 0.00008);
    let req = request(dir.path(), &z);
    let (sim, endpoint) = flying_until(4, "3");
    let new = dir.path().join("new.waypoints");
    let out = replan(&endpoint, &req, &["-o", new.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{err}\n{stdout}");
    for step in [
        "verify",
        "commit",
        "plan",
        "guided",
        "upload",
        "set_current",
        "auto",
        "resumed",
    ] {
        assert!(
            err.contains(&format!("replan: {step} done in ")),
            "{step}: {err}"
        );
    }
    assert!(
        stdout.contains("the vehicle flies the new mission"),
        "{stdout}"
    );

    // Lands at the end of the new mission and disarms (it booted disarmed: the second entry).
    let landed = wait_disarmed(&sim, 2, WAIT * 2);
    let j = journal(&sim);
    let violations = writes_in_auto(j.iter().map(String::as_str));
    assert!(violations.is_empty(), "{violations:?}\n{j:#?}");

    let new_items = parse_wpl(&std::fs::read_to_string(&new).unwrap()).unwrap();
    let auto = assert_replaced_out_of_auto(&j, new_items.len(), 1);
    let reached: Vec<usize> = reached_in(&j, auto, landed)
        .into_iter()
        .map(usize::from)
        .collect();
    assert_eq!(reached.first(), Some(&1), "{j:#?}");
    assert_eq!(reached.last(), Some(&(new_items.len() - 1)), "{j:#?}");
    assert!(reached.windows(2).all(|w| w[0] < w[1]), "{reached:?}");
    // The new mission: C first, no take-off, every leg outside the zone by the margin.
    assert!(new_items.iter().all(|i| i.command.0 != 22), "{new_items:?}");
    let points: Vec<LatLon> = new_items[1..]
        .iter()
        .filter(|i| i.lat_deg != 0.0)
        .map(at)
        .collect();
    for w in points.windows(2) {
        let (_, d) = closest_zone(std::slice::from_ref(&z), w[0], w[1]).unwrap();
        assert!(d >= 3.0, "a leg {d:.2} m from the zone: {new_items:?}");
    }
    // The old path crossed it.
    let old: Vec<LatLon> = items[3..]
        .iter()
        .filter(|i| i.lat_deg != 0.0)
        .map(at)
        .collect();
    assert!(old
        .windows(2)
        .any(|w| closest_zone(std::slice::from_ref(&z), w[0], w[1])
            .unwrap()
            .1
            == 0.0));
}

#[test]
fn a_zone_added_to_the_fence_is_uploaded_at_c_in_guided_before_the_new_mission() {
    let dir = tempfile::tempdir().unwrap();
    let items = planned(dir.path());
    let z = zone(&items, 12, 13, 0.6, 0.00008);
    let req = request_with(
        dir.path(),
        serde_json::json!({ "no_fly": [z], "margin_m": 3.0, "add_to_fence": true }),
    );
    let (sim, endpoint) = flying_until(4, "3");
    let before = journal(&sim).len();
    let out = replan(&endpoint, &req, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("replan: fence done in "), "{err}");
    assert!(
        err.contains("the new zones go to the vehicle's fence as exclusions"),
        "{err}"
    );
    // In the journal: GUIDED (to C), then the fence, then the mission, then AUTO.
    let j = journal(&sim)[before..].to_vec();
    let at = |p: &dyn Fn(&str) -> bool| j.iter().position(|e| p(e));
    let guided = at(&|e| e == "mode armed, GUIDED").unwrap_or_else(|| panic!("{j:#?}"));
    let fence = at(&|e| e.starts_with("fence count ")).unwrap_or_else(|| panic!("{j:#?}"));
    let mission = at(&|e| e.starts_with("mission count ")).unwrap_or_else(|| panic!("{j:#?}"));
    let auto = at(&|e| e == "mode armed, AUTO").unwrap_or_else(|| panic!("{j:#?}"));
    assert!(
        guided < fence && fence < mission && mission < auto,
        "{j:#?}"
    );
    // The vehicle's fence holds the zone's four vertices as an exclusion polygon.
    let json = dir.path().join("fence.json");
    run_ok(&[
        "download",
        "--list",
        "fence",
        "--from",
        &endpoint,
        "-o",
        json.to_str().unwrap(),
    ]);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let exclusion: Vec<&serde_json::Value> = doc["items"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["command"] == 5002)
        .collect();
    assert_eq!(exclusion.len(), 4, "{doc}");
    for p in &z.polygon {
        assert!(
            exclusion.iter().any(|v| {
                (v["lat_deg"].as_f64().unwrap() - p.lat_deg).abs() < 1e-6
                    && (v["lon_deg"].as_f64().unwrap() - p.lon_deg).abs() < 1e-6
            }),
            "{p:?} not in {doc}"
        );
    }
}

#[test]
fn a_zone_inside_the_stopping_distance_brakes() {
    let dir = tempfile::tempdir().unwrap();
    let items = planned(dir.path());
    // On the long leg (seq 8 → 9, 127 m) the vehicle flies, 38 m from its start: within the way
    // to C, with the rest of the mission (five legs) still ahead.
    let (sim, endpoint) = flying_until(9, "1");
    let z = zone(&items, 8, 9, 0.3, 0.00004);
    let req = request(dir.path(), &z);
    let out = replan(&endpoint, &req, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("within its stopping distance") && err.contains("braked"),
        "{err}"
    );
    assert!(err.contains("holds in BRAKE"), "{err}");
    let j = journal(&sim);
    assert!(j.contains(&"mode armed, BRAKE".to_string()), "{j:#?}");
    let last_count = j.iter().rposition(|e| e.starts_with("mission count "));
    let brake = j.iter().rposition(|e| e == "mode armed, BRAKE").unwrap();
    assert!(last_count.is_none_or(|c| c < brake), "{j:#?}");
}

#[test]
fn a_vehicle_holding_another_mission_is_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let items = planned(dir.path());
    let z = zone(&items, 12, 13, 0.6, 0.00008);
    let req = request(dir.path(), &z);
    let (sim, endpoint) = flying_until(4, "3");
    let before = journal(&sim).len();
    // What the re-plan expects differs from what the vehicle holds in one altitude.
    let mut other = items.clone();
    other[5].alt_m += 1.0;
    let expect = dir.path().join("other.waypoints");
    let mut text = Vec::new();
    antplan::mission::export::write_wpl(&mut text, &other).unwrap();
    std::fs::write(&expect, text).unwrap();
    let out = replan(&endpoint, &req, &["--expect", expect.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("holds another mission"), "{err}");
    assert!(err.contains("nothing was sent"), "{err}");
    let j = journal(&sim);
    assert!(
        !j[before..]
            .iter()
            .any(|e| e.starts_with("mode ") || e.starts_with("mission count")),
        "{j:#?}"
    );
}

#[test]
fn the_documented_request_sample_is_a_valid_request() {
    let page = std::fs::read_to_string(repo().join("docs/link.md")).unwrap();
    let section = page
        .split("## Re-planning in flight")
        .nth(1)
        .expect("docs/link.md's re-plan section");
    let block = section
        .split("```yaml\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("its request sample");
    let r = antplan::mission::replan::ReplanRequest::from_yaml(block).unwrap();
    assert_eq!(r.no_fly.len(), 1);
    assert_eq!(r.margin_m, Some(3.0));
}
