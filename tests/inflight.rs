//! In-flight replacement through the binary against the flying sim (`antplan sim --fly`), which
//! behaves as ArduCopter 4.7 in flight: a mission write in AUTO restarts the command flown. The
//! sim's journal (its `flight: ` lines) says, in order, every mode, MISSION_COUNT, MISSION_ACK,
//! STATUSTEXT, current item and item reached; the test asserts from it that no item was written
//! while the vehicle flew AUTO, that the current item was set before AUTO, and that the new
//! mission's items were then reached in order. Every wait is bounded.

use crate::daemon_support;

use std::process::Command;

use antplan::link::sim::journal::writes_in_auto;
use daemon_support::*;
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};

/// Sends MAV_CMD_MISSION_START, as a pilot's ground station would.
fn start_mission(endpoint: &str) {
    let result = command_ack(endpoint, MavCmd::MAV_CMD_MISSION_START, 0.0);
    assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
}

fn upload(endpoint: &str, mission: &str, extra: &[&str]) -> std::process::Output {
    let file = repo().join("missions").join(mission);
    let mut args = vec!["upload", file.to_str().unwrap(), "--to", endpoint];
    args.extend_from_slice(extra);
    Command::new(BIN).args(&args).output().unwrap()
}

#[test]
fn a_mission_replaced_in_flight_is_never_written_in_auto_and_is_flown_in_order() {
    let (sim, endpoint) = sim(&["--fly", "--speedup", "4"]);
    let out = upload(&endpoint, "paper-30x30.yaml", &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    start_mission(&endpoint);
    // Well into the flight: past the take-off, on a leg.
    wait_entry(&sim, "at item 4", |e| e == "current 4");

    let out = upload(&endpoint, "paper-10x10.yaml", &["--in-flight"]);
    let err = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{err}\n{stdout}");
    // The vehicle lands at the end of the new mission and disarms (it booted disarmed: the
    // second such entry).
    let landed = wait_disarmed(&sim, 2, WAIT);
    let j = journal(&sim);
    let violations = writes_in_auto(j.iter().map(String::as_str));
    assert!(violations.is_empty(), "{violations:?}\n{j:#?}");
    for step in ["guided", "upload", "verify", "set_current", "auto"] {
        assert!(
            err.contains(&format!("in flight: {step} done in ")),
            "{step}: {err}"
        );
    }
    // The readback equals the plan: the binary compared what it sent with what it read.
    let items: usize = stdout
        .split("uploaded ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(
        stdout.contains(&format!("verified: {items} items read back match")),
        "{stdout}"
    );
    let first: u16 = err
        .split("set_current done in ")
        .nth(1)
        .and_then(|r| r.split("item ").nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));

    // From the replacement's MISSION_COUNT on: GUIDED, the transfer, the current item, AUTO.
    let auto = assert_replaced_out_of_auto(&j, items, first);
    // Then every new item is reached, in order, up to the last one.
    let reached = reached_in(&j, auto, landed);
    assert_eq!(reached.first(), Some(&first), "{j:#?}");
    assert_eq!(
        reached.last().map(|&s| usize::from(s)),
        Some(items - 1),
        "{j:#?}"
    );
    assert!(reached.windows(2).all(|w| w[0] < w[1]), "{reached:?}");
}
