//! Shared helpers of the link integration tests: missions, fast timeouts, a simulated vehicle on
//! 127.0.0.1 and a ground-station link to it.

#![allow(dead_code)]

pub mod double;
pub mod emulator;
pub mod pty;

use std::time::Duration;

use antplan::link::sim::{Sim, SimConfig, SimHandle};
use antplan::link::{
    Endpoint, Link, LinkConfig, SigningKey, TransferConfig, Vehicle, VehicleSelect,
};
use antplan::mission::{Command, Frame, MissionItem};

/// Loopback round trips take microseconds: timeouts of a few milliseconds keep lossy transfers
/// fast while leaving room for a loaded machine (a late answer only costs a duplicate). Retry
/// counts are high so that 30 % loss in both directions does not exhaust them (at 30 % a request
/// and its answer both arrive with probability 0.49; 40 attempts all fail with probability
/// 0.51⁴⁰ ≈ 2e-12).
pub fn fast_transfer() -> TransferConfig {
    TransferConfig {
        timeout: Duration::from_millis(50),
        item_timeout: Duration::from_millis(5),
        min_item_timeout: Duration::from_millis(2),
        retries: 20,
        item_retries: 40,
        pipeline: 1,
    }
}

/// A simulated vehicle on a free UDP port of 127.0.0.1 that re-requests every 5 ms.
pub fn sim_config(drop: f64, seed: u64) -> SimConfig {
    let mut cfg = SimConfig::new("udpin:127.0.0.1:0".parse().unwrap());
    cfg.drop_probability = drop;
    cfg.seed = seed;
    cfg.vehicle.mission.item_timeout = Duration::from_millis(5);
    cfg.vehicle.mission.retries = 40;
    cfg
}

/// Starts a simulated vehicle.
pub async fn spawn(cfg: SimConfig) -> SimHandle {
    Sim::spawn(cfg).await.expect("the simulated vehicle starts")
}

/// Opens a ground-station link to `endpoint` and waits for the vehicle (5 s at most).
pub async fn connect_to(
    endpoint: &Endpoint,
    signing: Option<SigningKey>,
) -> Result<(Link, Vehicle), antplan::link::LinkError> {
    let cfg = LinkConfig {
        signing,
        ..LinkConfig::default()
    };
    let mut link = Link::connect(endpoint, cfg).await?;
    let vehicle = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(5))
        .await?;
    Ok((link, vehicle))
}

/// Opens a link to a simulated vehicle.
pub async fn connect(sim: &SimHandle) -> (Link, Vehicle) {
    connect_to(&sim.gcs_endpoint(), None)
        .await
        .expect("the vehicle answers")
}

/// A mission of `n` items (n ≥ 4) shaped like the ones we plan: home, take-off, waypoints with
/// varied hold times, radii and yaw (NaN = unchanged), a speed change, a landing.
pub fn mission(n: usize) -> Vec<MissionItem> {
    assert!(n >= 4);
    let wp = |seq: usize| MissionItem {
        seq: seq as u16,
        frame: Frame::GLOBAL_RELATIVE_ALT,
        command: Command::NAV_WAYPOINT,
        current: false,
        autocontinue: true,
        params: [
            (seq % 4) as f32,
            2.5,
            0.0,
            if seq.is_multiple_of(3) {
                f32::NAN
            } else {
                seq as f32 % 360.0
            },
        ],
        lat_deg: 46.5 + seq as f64 * 1.234_567e-4,
        lon_deg: 8.25 - seq as f64 * 2.345_678e-4,
        alt_m: 60.0 + (seq % 17) as f32 * 1.25,
    };
    let mut items: Vec<MissionItem> = (0..n).map(wp).collect();
    items[0] = MissionItem {
        frame: Frame::GLOBAL,
        current: true,
        params: [0.0; 4],
        alt_m: 812.5,
        ..items[0].clone()
    };
    items[1].command = Command::NAV_TAKEOFF;
    items[1].params = [0.0, 0.0, 0.0, f32::NAN];
    items[2] = MissionItem {
        frame: Frame::MISSION,
        command: Command::DO_CHANGE_SPEED,
        params: [1.0, 8.0, -1.0, 0.0],
        lat_deg: 0.0,
        lon_deg: 0.0,
        alt_m: 0.0,
        ..items[2].clone()
    };
    let last = n - 1;
    items[last].command = Command::NAV_LAND;
    items[last].params = [0.0, 0.0, 0.0, f32::NAN];
    items[last].alt_m = 0.0;
    items
}

/// `antplan sim` running as a child process; killed when dropped.
pub struct SimProcess {
    child: std::process::Child,
    /// The `--to` endpoint ground stations use, as the sim printed it.
    pub endpoint: String,
    /// Lines the sim printed after the first one (read when it exits).
    stdout: Option<std::io::BufReader<std::process::ChildStdout>>,
}

impl SimProcess {
    /// Starts `antplan sim --listen udpin:127.0.0.1:0 ARGS...` and reads where it listens.
    pub fn start(args: &[&str]) -> SimProcess {
        SimProcess::start_on("udpin:127.0.0.1:0", args)
    }

    /// Starts `antplan sim --listen LISTEN ARGS...` and reads its first line.
    pub fn start_on(listen: &str, args: &[&str]) -> SimProcess {
        use std::io::BufRead;
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
            .args(["sim", "--listen", listen])
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("antplan sim starts");
        let mut stdout = std::io::BufReader::new(child.stdout.take().expect("piped"));
        let mut first = String::new();
        stdout
            .read_line(&mut first)
            .expect("the sim prints where it listens");
        let endpoint = first
            .split("--to ")
            .nth(1)
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|| panic!("unexpected first line: {first}"));
        SimProcess {
            child,
            endpoint,
            stdout: Some(stdout),
        }
    }

    /// Stops the sim with SIGTERM (it then prints its last events and a summary; SIGKILL after
    /// 5 s) and returns what it printed after its first line.
    pub fn stop(mut self) -> String {
        use std::io::Read;
        let _ = std::process::Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while self.child.try_wait().ok().flatten().is_none() {
            if std::time::Instant::now() > deadline {
                let _ = self.child.kill();
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.wait();
        let mut rest = String::new();
        if let Some(mut out) = self.stdout.take() {
            let _ = out.read_to_string(&mut rest);
        }
        rest
    }
}

impl Drop for SimProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs `antplan ARGS...` and returns (exit code, stdout, stderr).
pub fn antplan(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
        .args(args)
        .output()
        .expect("antplan runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Fast timeouts for the CLI, as flags.
pub const FAST: &[&str] = &[
    "--timeout",
    "0.05",
    "--item-timeout",
    "0.01",
    "--retries",
    "20",
    "--item-retries",
    "40",
    "--heartbeat-timeout",
    "5",
];

/// Fast re-requests for `antplan sim`, as flags.
pub const SIM_FAST: &[&str] = &["--item-timeout", "0.01", "--retries", "40"];

/// Writes `items` as a .waypoints file in `dir`.
pub fn write_waypoints(
    dir: &std::path::Path,
    name: &str,
    items: &[MissionItem],
) -> std::path::PathBuf {
    let path = dir.join(name);
    let mut text = Vec::new();
    antplan::mission::export::write_wpl(&mut text, items).unwrap();
    std::fs::write(&path, text).unwrap();
    path
}

/// The longest leg between NAV_WAYPOINTs from seq 5 on of a job record's `items` (JSON):
/// (from seq, to seq). Where a re-plan test declares its zone.
pub fn longest_leg(items: &[serde_json::Value]) -> (usize, usize) {
    let pos = |i: &serde_json::Value| {
        (
            i["lat_deg"].as_f64().unwrap(),
            i["lon_deg"].as_f64().unwrap(),
        )
    };
    let wps: Vec<usize> = (5..items.len())
        .filter(|&s| items[s]["command"] == 16)
        .collect();
    // Degrees of longitude shortened as at 47° N: only the order of the lengths matters.
    let len = |w: &[usize]| {
        let ((la, lo), (lb, lob)) = (pos(&items[w[0]]), pos(&items[w[1]]));
        (la - lb).hypot((lo - lob) * 0.68)
    };
    wps.windows(2)
        .max_by(|a, b| len(a).total_cmp(&len(b)))
        .map(|w| (w[0], w[1]))
        .expect("two waypoints from seq 5 on")
}

/// The steps of an in-flight re-plan that went through, in the order a job record lists them.
pub const REPLAN_STEPS: [&str; 9] = [
    "verify",
    "commit",
    "plan",
    "guided",
    "upload",
    "verify",
    "set_current",
    "auto",
    "resumed",
];

/// A fence or rally item: `command` with param 1 `p1` at a position, relative altitude.
pub fn fence_item(
    seq: u16,
    command: u16,
    p1: f32,
    lat_deg: f64,
    lon_deg: f64,
    alt_m: f32,
) -> MissionItem {
    MissionItem {
        seq,
        frame: Frame::GLOBAL_RELATIVE_ALT,
        command: Command(command),
        current: false,
        autocontinue: true,
        params: [p1, 0.0, 0.0, 0.0],
        lat_deg,
        lon_deg,
        alt_m,
    }
}

/// A fence around (`lat`, `lon`): an inclusion square of ±0.01°, an exclusion triangle north-east,
/// an exclusion circle of 30.5 m south-west and the return point at the centre.
pub fn fence_around(lat: f64, lon: f64) -> Vec<MissionItem> {
    let mut items = Vec::new();
    for (a, b) in [(-0.01, -0.01), (-0.01, 0.01), (0.01, 0.01), (0.01, -0.01)] {
        items.push(fence_item(0, 5001, 4.0, lat + a, lon + b, 0.0));
    }
    for (a, b) in [(0.001, 0.001), (0.001, 0.003), (0.003, 0.002)] {
        items.push(fence_item(0, 5002, 3.0, lat + a, lon + b, 0.0));
    }
    items.push(fence_item(0, 5004, 30.5, lat - 0.004, lon - 0.004, 0.0));
    items.push(fence_item(0, 5000, 0.0, lat, lon, 0.0));
    for (i, it) in items.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    items
}

/// Two rally points near (`lat`, `lon`), at 40 and 55.5 m.
pub fn rally_around(lat: f64, lon: f64) -> Vec<MissionItem> {
    vec![
        fence_item(0, 5100, 0.0, lat + 0.002, lon + 0.002, 40.0),
        fence_item(1, 5100, 0.0, lat - 0.002, lon - 0.003, 55.5),
    ]
}
