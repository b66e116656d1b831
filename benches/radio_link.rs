//! Upload + readback of a 100-item mission over an emulated SiK telemetry radio, side by side
//! with MAVSDK and MAVProxy: 5 760 B/s each way with a 4 KiB queue, 300 ms one way with 20 ms of
//! jitter (the link emulator of `tests/link_support/emulator.rs`), to the embedded simulated
//! ArduCopter (it answers as ArduPilot does, re-requesting upload items after 1 s).
//!
//! Target (issue 23): antplan's upload + verify in at most 0.8 × the fastest peer's time.
//!
//! Run with `cargo bench --bench radio_link` (about 2 minutes: each tool runs once; antplan
//! takes about 10 s, MAVProxy about 80 s). The peers run when their Python packages are installed
//! (`pip install mavsdk==4.1.0 pyserial` and `pip install --no-deps MAVProxy==1.8.75`, which
//! `.ci/run` does not install: this is a measurement, not a test) and are reported as skipped
//! otherwise; `RADIO_RUNS=N` repeats each tool N times, `RADIO_ITEMS=N` changes the size,
//! `RADIO_TOOLS=antplan,mavsdk,mavproxy` picks the tools, `RADIO_BURSTS=1` adds Gilbert-Elliott
//! burst loss each way (about 4 % of datagrams, in bursts of 4 on average), `RADIO_VERBOSE=1`
//! shows the peers' own logs.

#[path = "../tests/link_support/emulator.rs"]
#[allow(dead_code)]
mod emulator;

use std::path::{Path, PathBuf};
use std::process::Command as Process;
use std::time::{Duration, Instant};

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::sim::{Sim, SimConfig, SimHandle};
use antplan::link::verify::CompareRules;
use antplan::link::{Endpoint, Link, LinkConfig, TransferConfig, VehicleSelect};
use antplan::mission::{Command, Frame, MissionItem};
use emulator::{Conditions, Emulator, GilbertElliott, VehicleSide};

/// Home, a take-off, waypoints with whole-second holds (as ArduPilot stores them), a landing.
fn mission(n: usize) -> Vec<MissionItem> {
    let mut items: Vec<MissionItem> = (0..n)
        .map(|i| MissionItem {
            seq: i as u16,
            frame: Frame::GLOBAL_RELATIVE_ALT,
            command: Command::NAV_WAYPOINT,
            current: false,
            autocontinue: true,
            params: [(i % 3) as f32, 2.0, 0.0, 0.0],
            lat_deg: 47.397_7 + i as f64 * 1.234_567e-5,
            lon_deg: 8.545_6 + i as f64 * 2.345_678e-5,
            alt_m: 30.0 + (i % 31) as f32,
        })
        .collect();
    items[0].frame = Frame::GLOBAL;
    items[0].current = true;
    items[0].params = [0.0; 4];
    items[0].alt_m = 418.9;
    items[1].command = Command::NAV_TAKEOFF;
    items[1].params = [0.0; 4];
    let last = n - 1;
    items[last].command = Command::NAV_LAND;
    items[last].params = [0.0, 0.0, 0.0, 1.0];
    items[last].alt_m = 0.0;
    items
}

/// One tool's run.
struct Run {
    tool: String,
    upload_s: f64,
    readback_s: f64,
    verified: bool,
    detail: String,
}

impl Run {
    fn total_s(&self) -> f64 {
        self.upload_s + self.readback_s
    }
}

async fn vehicle() -> SimHandle {
    let mut cfg = SimConfig::new("udpin:127.0.0.1:0".parse().expect("endpoint"));
    // ArduPilot asks again for an upload item after 1 s (MissionItemProtocol::update) and gives
    // up after 8 s without one.
    cfg.vehicle.mission.item_timeout = Duration::from_secs(1);
    cfg.vehicle.mission.retries = 8;
    Sim::spawn(cfg).await.expect("the simulated vehicle starts")
}

/// Burst loss of a radio at the edge of its range: about 4 % of datagrams, in bursts.
const BURSTS: GilbertElliott = GilbertElliott {
    p_good_to_bad: 0.02,
    p_bad_to_good: 0.25,
    loss_good: 0.005,
    loss_bad: 0.5,
};

fn radio(sim: &SimHandle, seed: u64, bursts: bool) -> Emulator {
    let link = Conditions {
        loss: bursts.then_some(BURSTS),
        ..Conditions::radio(Duration::from_millis(300))
    };
    let at = sim.address().expect("the sim is bound");
    Emulator::start(VehicleSide::At(at), link.clone(), link, seed)
}

async fn antplan_run(emu: &Emulator, items: &[MissionItem]) -> Run {
    let endpoint: Endpoint = emu.gcs_endpoint().parse().expect("endpoint");
    let mut link = Link::connect(&endpoint, LinkConfig::default())
        .await
        .expect("link");
    let vehicle = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(10))
        .await
        .expect("the vehicle answers through the radio");
    // As the peers do, let the connection's start-up traffic pass.
    tokio::time::sleep(Duration::from_secs(1)).await;
    let opts = UploadOptions {
        transfer: TransferConfig::default(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: Some(CompareRules::ardupilot(false)),
    };
    match ops::upload(&mut link, &vehicle, items, &opts, &mut |_, _| {}).await {
        Ok(report) => Run {
            tool: format!("antplan {}", env!("CARGO_PKG_VERSION")),
            upload_s: report.upload_time.as_secs_f64(),
            readback_s: report.verify_time.as_secs_f64(),
            verified: report.verified.is_some(),
            detail: format!(
                "{} retries ({} item repeats, {} readback)",
                report.retries(),
                report.outcome.repeats,
                report.verify_retries
            ),
        },
        Err(e) => Run {
            tool: "antplan".into(),
            upload_s: f64::NAN,
            readback_s: f64::NAN,
            verified: false,
            detail: e.to_string(),
        },
    }
}

/// Runs `tests/python/peer_<tool>.py` against the radio; `None` when the tool is missing.
fn peer_run(tool: &str, emu: &Emulator, file: &Path) -> Option<Run> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/python/peer_{tool}.py"));
    let out = Process::new("python3")
        .arg(&script)
        .args(["--endpoint", &emu.gcs_endpoint(), "--timeout", "400"])
        .arg("--waypoints")
        .arg(file)
        .args(std::env::var_os("RADIO_VERBOSE").map(|_| "--verbose"))
        .stderr(std::process::Stdio::inherit())
        .output()
        .expect("python3 runs");
    let line = String::from_utf8_lossy(&out.stdout)
        .lines()
        .last()
        .unwrap_or_default()
        .to_string();
    let json: serde_json::Value = serde_json::from_str(&line).unwrap_or_default();
    if out.status.code() == Some(2) {
        eprintln!(
            "{tool}: skipped ({})",
            json["detail"]
                .as_str()
                .unwrap_or("the tool is not installed")
        );
        return None;
    }
    Some(Run {
        tool: format!("{tool} {}", json["version"].as_str().unwrap_or("?")),
        upload_s: json["upload_s"].as_f64().unwrap_or(f64::NAN),
        readback_s: json["readback_s"].as_f64().unwrap_or(f64::NAN),
        verified: json["matched"].as_bool().unwrap_or(false),
        detail: json["detail"].as_str().unwrap_or(&line).to_string(),
    })
}

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` passes nothing: build only then.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let runs = env_or("RADIO_RUNS", 1);
    let n = env_or("RADIO_ITEMS", 100);
    let tools = std::env::var("RADIO_TOOLS").unwrap_or_else(|_| "antplan,mavproxy,mavsdk".into());
    let bursts = env_or("RADIO_BURSTS", 0) == 1;
    let items = mission(n);
    let dir = tempfile::tempdir().expect("temp dir");
    let file: PathBuf = dir.path().join("radio.waypoints");
    let mut f = std::fs::File::create(&file).expect("create");
    antplan::mission::export::write_wpl(&mut f, &items).expect("write");
    drop(f);
    let rt = tokio::runtime::Runtime::new().expect("runtime");
    let mut results: Vec<Run> = Vec::new();
    println!(
        "{n} items, radio 5760 B/s each way, 300 ms one way (+0-20 ms), 4 KiB queue{}, {runs} run(s) per tool",
        if bursts {
            format!(", burst loss {:.1} %", 100.0 * BURSTS.mean_loss())
        } else {
            String::new()
        }
    );
    for run in 0..runs {
        for tool in tools.split(',') {
            let started = Instant::now();
            let result = rt.block_on(async {
                let sim = vehicle().await;
                let emu = radio(&sim, 1 + run as u64, bursts);
                let r = match tool {
                    "antplan" => Some(antplan_run(&emu, &items).await),
                    peer => tokio::task::block_in_place(|| peer_run(peer, &emu, &file)),
                };
                sim.shutdown().await;
                r
            });
            if let Some(r) = result {
                println!(
                    "{:<20} upload {:>6.1} s  readback {:>6.1} s  total {:>6.1} s  verified {}  ({}; {:.0} s wall)",
                    r.tool,
                    r.upload_s,
                    r.readback_s,
                    r.total_s(),
                    r.verified,
                    r.detail,
                    started.elapsed().as_secs_f64()
                );
                results.push(r);
            }
        }
    }
    let best = |prefix: &str| {
        results
            .iter()
            .filter(|r| r.tool.starts_with(prefix) && r.verified)
            .map(Run::total_s)
            .fold(f64::NAN, f64::min)
    };
    let ours = best("antplan");
    let peers = best("mavproxy").min(best("mavsdk"));
    if peers.is_finite() && ours.is_finite() {
        println!(
            "antplan {ours:.1} s = {:.2} x the fastest peer ({peers:.1} s); target <= 0.80",
            ours / peers
        );
    }
}
