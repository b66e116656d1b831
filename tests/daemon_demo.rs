//! `antplan demo` end to end: sim, daemon, HTTP, upload, verified readback, flight; exit 0.

use std::process::Command;

#[test]
fn the_demo_flies_the_paper_mission_and_exits_0() {
    let out = Command::new(env!("CARGO_BIN_EXE_antplan"))
        .args(["demo", "--speedup", "50", "--timeout", "90"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for step in [
        "202 Accepted",
        "plan: ",
        "verified readback",
        "MISSION_START accepted",
        "mission complete",
    ] {
        assert!(stdout.contains(step), "missing `{step}`:\n{stdout}");
    }
    assert!(stdout.contains("NAV_LAND"), "{stdout}");
}
