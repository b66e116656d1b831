//! A daemon job for a mission with a geofence and rally points: the vehicle task uploads the
//! mission, then the fence and the rally points, each verified by readback, and with
//! `fence: {enable: true}` sets the FENCE_* parameters; the job record says what went up.

use crate::daemon_support;

use daemon_support::*;

#[test]
fn a_fenced_job_uploads_mission_fence_and_rally_and_records_them() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&["--drop", "0.1", "--seed", "5"]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (d, addr) = daemon(&cfg);

    let text = std::fs::read_to_string(repo().join("missions/fenced-30x30.yaml"))
        .unwrap()
        .replace(
            "terrain: ../terrain/paper-30x30.yaml",
            "terrain: paper-30x30",
        )
        .replace("enable: false", "enable: true")
        .replace(
            "clearance_m: 30",
            "clearance_m: 30\nmax_altitude_m: 1400\nvehicle: sim1",
        );
    let id = submit(addr, &text);
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    let rb = &job["readback"];
    assert_eq!(rb["fence_items"], 15, "{job}");
    assert_eq!(rb["rally_points"], 2, "{job}");
    let params: Vec<&str> = rb["fence_params"]
        .as_array()
        .unwrap_or_else(|| panic!("no fence_params: {job}"))
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert_eq!(params.len(), 3, "{params:?}");
    assert!(params[0].starts_with("FENCE_ALT_MAX="), "{params:?}");
    assert_eq!(&params[1..], ["FENCE_TYPE=5", "FENCE_ENABLE=1"]);

    // The job's map draws the fence and the rally points.
    let map = http(addr, "GET", &format!("/missions/{id}/map.svg"), None);
    assert_eq!(map.status, 200);
    assert_eq!(map.body.matches(r#"class="fence-inclusion""#).count(), 1);
    assert_eq!(map.body.matches(r#"class="fence-exclusion""#).count(), 3);
    assert_eq!(map.body.matches(r#"class="rally""#).count(), 2);

    // Without a fence nothing of the kind is recorded.
    let id = submit(addr, &mission("sim1", "paper-10x10"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    assert!(job["readback"].get("fence_items").is_none(), "{job}");
    assert!(d.terminate().success());
}
