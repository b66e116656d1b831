//! The daemon's preflight warnings in the job record: what the vehicle's own parameters say it
//! will fly other than planned (legs steeper than ArduPilot's WPNAV_SPEED_UP/DN allow at the
//! cruise speed, which it flies slower), read right before the upload, kept with the readback.

use crate::daemon_support;

use daemon_support::*;

#[test]
fn steeper_legs_than_the_vehicle_flies_are_recorded_with_the_job() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let cfg = config(dir.path(), &[("sim1", &endpoint)], "");
    let (d, addr) = daemon(&cfg);

    // Planned for a vehicle that climbs and descends at 6 m/s: the sim's ArduCopter parameters
    // (WPNAV_SPEED_UP 2.5, WPNAV_SPEED_DN 1.5 m/s) fly some legs slower.
    let steep = format!(
        "{}speeds: {{climb_m_s: 6, descent_m_s: 6, leg_vertical_m_s: 6}}\n",
        mission("sim1", "paper-30x30")
    );
    let id = submit(addr, &steep);
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    let warnings = job["readback"]["vehicle_warnings"]
        .as_array()
        .unwrap_or_else(|| panic!("no vehicle_warnings: {job}"));
    assert_eq!(warnings.len(), 1, "{job}");
    let w = warnings[0].as_str().unwrap();
    assert!(
        w.contains("leg(s) steeper than ArduPilot quadrotor")
            && w.contains("WPNAV_SPEED_UP 2.5, WPNAV_SPEED_DN 1.5 m/s")
            && w.contains("it slows down along them"),
        "{w}"
    );
    // ArduPilot reports no mission checksum.
    assert!(job["readback"].get("mission_checksum").is_none(), "{job}");

    // Planned within those speeds (the default 1 m/s legs): nothing to say.
    let id = submit(addr, &mission("sim1", "paper-30x30"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    assert!(job["readback"].get("vehicle_warnings").is_none(), "{job}");
    assert!(d.terminate().success());
}
