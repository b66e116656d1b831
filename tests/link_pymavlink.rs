//! Interoperability with pymavlink, an independent MAVLink implementation: our uploader against a
//! pymavlink vehicle, and a pymavlink ground station against our simulated vehicle.
//!
//! `#[ignore]`d, since they need python3 with pymavlink (`.ci/requirements.txt` pins it); `.ci/run`
//! runs them, and asked for without pymavlink they fail with what to install.

use crate::link_support;

use std::io::BufRead;
use std::path::Path;
use std::process::{Command, Stdio};

use antplan::link::verify::{compare, CompareRules};
use antplan::mission::{Command as Cmd, Frame, MissionItem};
use link_support::{antplan, mission, write_waypoints, SimProcess, SIM_FAST};

fn python_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python"))
}

/// Fails the test with what to install when python3 cannot import pymavlink. The tests are
/// `#[ignore]`d (a plain `cargo test` lists them as ignored); asked for, they must run.
fn require_pymavlink() {
    let ok = Command::new("python3")
        .args(["-c", "import pymavlink"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok,
        "python3 cannot import pymavlink (pip install -r .ci/requirements.txt)"
    );
}

/// The pymavlink vehicle script as a child process; killed when dropped.
struct PyVehicle {
    child: std::process::Child,
    port: u16,
}

impl PyVehicle {
    fn start(out: &Path, extra: &[&str]) -> PyVehicle {
        let mut child = Command::new("python3")
            .arg(python_dir().join("vehicle_pymavlink.py"))
            .args(["--out", out.to_str().unwrap(), "--duration", "120"])
            .args(extra)
            .env("MAVLINK20", "1")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("python3 runs");
        let mut first = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        let port = first
            .trim()
            .rsplit(':')
            .next()
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("unexpected first line from the vehicle script: {first:?}"));
        PyVehicle { child, port }
    }
}

impl Drop for PyVehicle {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The mission the pymavlink vehicle stored, from its JSON.
fn stored_by_script(path: &Path) -> Vec<MissionItem> {
    let text = std::fs::read_to_string(path).expect("the vehicle wrote its mission");
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc.as_array()
        .unwrap()
        .iter()
        .map(|i| {
            let p = |k: usize| i["params"][k].as_f64().map_or(f32::NAN, |v| v as f32);
            MissionItem {
                seq: i["seq"].as_u64().unwrap() as u16,
                frame: Frame(i["frame"].as_u64().unwrap() as u8),
                command: Cmd(i["command"].as_u64().unwrap() as u16),
                current: i["current"].as_u64().unwrap() != 0,
                autocontinue: i["autocontinue"].as_u64().unwrap() != 0,
                params: [p(0), p(1), p(2), p(3)],
                lat_deg: i["x"].as_i64().unwrap() as f64 / 1e7,
                lon_deg: i["y"].as_i64().unwrap() as f64 / 1e7,
                alt_m: i["z"].as_f64().unwrap() as f32,
            }
        })
        .collect()
}

#[test]
#[ignore = "needs python3 with pymavlink (pip install -r .ci/requirements.txt)"]
fn our_uploader_against_a_pymavlink_vehicle() {
    require_pymavlink();
    let dir = tempfile::tempdir().unwrap();
    let stored = dir.path().join("stored.json");
    let vehicle = PyVehicle::start(&stored, &[]);
    let items = mission(40);
    let file = write_waypoints(dir.path(), "m.waypoints", &items);
    let to = format!("udpout:127.0.0.1:{}", vehicle.port);
    // The script re-requests after 250 ms: the silence window (retries × timeout) must be longer.
    let (code, out, err) = antplan(&[
        "upload",
        file.to_str().unwrap(),
        "--to",
        &to,
        "--timeout",
        "0.5",
        "--item-timeout",
        "0.05",
        "--retries",
        "10",
        "--item-retries",
        "20",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("verified: 40 items"), "{out}");
    // What the independent vehicle stored, field by field.
    compare(&items, &stored_by_script(&stored), &CompareRules::exact())
        .unwrap_or_else(|m| panic!("the pymavlink vehicle stored something else: {m}"));
}

#[test]
#[ignore = "needs python3 with pymavlink (pip install -r .ci/requirements.txt)"]
fn no_verify_without_the_missions_ack_sends_no_fence() {
    require_pymavlink();
    let dir = tempfile::tempdir().unwrap();
    let (stored, log) = (
        dir.path().join("stored.json"),
        dir.path().join("counts.txt"),
    );
    let vehicle = PyVehicle::start(&stored, &["--no-final-ack", "--log", log.to_str().unwrap()]);
    let to = format!("udpout:127.0.0.1:{}", vehicle.port);
    let mission = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/fenced-30x30.yaml");
    let (code, out, err) = antplan(&[
        "upload",
        mission,
        "--to",
        &to,
        "--no-verify",
        "--timeout",
        "0.5",
        "--item-timeout",
        "0.05",
        "--retries",
        "4",
        "--item-retries",
        "20",
    ]);
    assert_eq!(code, 1, "{out}\n{err}");
    assert!(
        err.contains("MISSION_ACK never came")
            && err.contains("fence and rally points were not sent"),
        "{err}"
    );
    // Every mission item reached the vehicle, and nothing of the fence or rally types was offered.
    assert!(stored.exists(), "the vehicle stored the mission");
    let counts = std::fs::read_to_string(&log).unwrap();
    assert!(counts.lines().count() >= 1, "{counts}");
    assert!(
        counts.lines().all(|l| l.starts_with("COUNT type=0 ")),
        "a fence or rally MISSION_COUNT was sent: {counts}"
    );
}

#[test]
#[ignore = "needs python3 with pymavlink (pip install -r .ci/requirements.txt)"]
fn a_pymavlink_ground_station_against_our_sim() {
    require_pymavlink();
    for (drop, items) in [("0", "60"), ("0.1", "40")] {
        let args: Vec<&str> = SIM_FAST
            .iter()
            .copied()
            .chain(["--drop", drop, "--seed", "3"])
            .collect();
        let sim = SimProcess::start(&args);
        let out = Command::new("python3")
            .arg(python_dir().join("gcs_pymavlink.py"))
            .args(["--to", &sim.endpoint, "--items", items, "--timeout", "60"])
            .env("MAVLINK20", "1")
            .output()
            .expect("python3 runs");
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        assert!(out.status.success(), "drop {drop}: {stdout}\n{stderr}");
        assert!(stdout.contains(&format!("OK: {items} items")), "{stdout}");
    }
}
