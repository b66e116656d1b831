//! The daemon inherits the link's bounds: a broken vehicle (a scripted double that asks for
//! item 0 forever) never holds up the daemon's other vehicles or its API, and its job ends
//! failed, with what the vehicle did, in bounded time.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::MavMessage;

use crate::daemon_support::*;
use crate::link_support::double::{self, request};

#[test]
fn a_broken_vehicle_never_blocks_another_vehicle_or_the_api() {
    let dir = tempfile::tempdir().unwrap();
    let broken = double::start(
        1,
        Box::new(|_, msg| match msg {
            MavMessage::MISSION_COUNT(_) | MavMessage::MISSION_ITEM_INT(_) => vec![request(0)],
            _ => Vec::new(),
        }),
    );
    let (_sim, endpoint) = sim(&[]);
    let cfg = config(
        dir.path(),
        &[("broken", &broken.endpoint), ("sim1", &endpoint)],
        "",
    );
    let (_d, addr) = daemon(&cfg);
    let stuck = submit(addr, &mission("broken", "paper-10x10"));
    // The broken vehicle's upload is under way (it answers, so nothing times out on silence).
    wait_job(addr, &stuck, |s| s == "uploading");
    let id = submit(addr, &mission("sim1", "paper-10x10"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    let at_the_end = http(addr, "GET", &format!("/missions/{stuck}"), None).json();
    assert_eq!(
        at_the_end["state"], "uploading",
        "the other vehicle's job waited for the broken one: {at_the_end}"
    );
    let asked = Instant::now();
    assert_eq!(http(addr, "GET", "/health", None).status, 200);
    assert!(
        asked.elapsed() < Duration::from_secs(1),
        "{:?}",
        asked.elapsed()
    );
    let failed = wait_job(addr, &stuck, |s| s == "done" || s == "failed");
    assert_eq!(failed["state"], "failed", "{failed}");
    assert!(failed.to_string().contains("made no progress"), "{failed}");
}
