//! `antplan demo`: the whole chain in one process on free loopback ports. It starts the embedded
//! simulated vehicle (flying, sped up) and the daemon, submits a mission over the HTTP API, and
//! shows each step: the plan, the upload, the verified readback, and the flight's items reached.

use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use antplan::daemon::client::{request, Answer};
use antplan::daemon::{self, DaemonConfig, VehicleEntry};
use antplan::link::sim::{FlyConfig, Sim, SimConfig, VehicleConfig};
use antplan::link::Endpoint;
use anyhow::{bail, Context};
use serde_json::Value;
use tokio_util::sync::CancellationToken;

use super::JobFailed;

/// Run the whole chain in one process: simulated vehicle, daemon, HTTP submission, flight.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Starts a flying simulated ArduCopter and the daemon on free 127.0.0.1 ports, POSTs the mission to \
the daemon's API, follows the job (planning, upload, verified readback), starts the mission with \
MAV_CMD_MISSION_START and follows the flight until the last item is reached. Nothing is left \
behind: the daemon's state goes to a temporary folder that is removed at the end.

Exit status: 0 when the mission was uploaded, verified and flown; 1 when a step failed; 2 for bad \
input.")]
pub struct DemoArgs {
    /// The mission file to plan and fly (a relative path is taken from the current folder; its
    /// terrain is found beside it). Default: the built-in paper-30x30 mission and its terrain,
    /// part of the binary.
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    /// Simulated seconds per real second of the flight.
    #[arg(long, default_value_t = 10.0, value_name = "K")]
    pub speedup: f64,
    /// Give up on the flight after this many real seconds.
    #[arg(long, default_value_t = 60, value_name = "S")]
    pub timeout: u64,
}

const HTTP_TIMEOUT: Duration = Duration::from_secs(5);

fn say(line: impl AsRef<str>) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{}", line.as_ref());
    let _ = out.flush();
}

fn call(addr: SocketAddr, method: &str, path: &str, body: Option<&[u8]>) -> anyhow::Result<Answer> {
    request(
        addr,
        method,
        path,
        None,
        body.map(|b| ("application/yaml", b)),
        HTTP_TIMEOUT,
    )
    .with_context(|| format!("{method} {path}"))
}

/// The built-in mission and its terrain, as laid out in the repository (paths relative to a folder
/// that holds `missions/` and `terrain/`).
const BUILT_IN: [(&str, &str); 4] = [
    (
        "missions/paper-30x30.yaml",
        include_str!("../../missions/paper-30x30.yaml"),
    ),
    (
        "terrain/paper-30x30.yaml",
        include_str!("../../terrain/paper-30x30.yaml"),
    ),
    (
        "terrain/paper-30x30.heights.csv",
        include_str!("../../terrain/paper-30x30.heights.csv"),
    ),
    (
        "terrain/paper-30x30.obstacles.csv",
        include_str!("../../terrain/paper-30x30.obstacles.csv"),
    ),
];

/// Writes the built-in mission and terrain under `dir`; returns the mission file's path.
fn write_built_in(dir: &Path) -> anyhow::Result<PathBuf> {
    for (rel, text) in BUILT_IN {
        let path = dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create", parent.display()))?;
        }
        std::fs::write(&path, text).with_context(|| format!("{}: cannot write", path.display()))?;
    }
    Ok(dir.join(BUILT_IN[0].0))
}

fn show_plan(p: &Value) {
    say(format!(
        "  plan: {} (seed {}), {} cells, {:.1} m, {} turning points → {} items, lowest clearance {:.1} m, {:.0} ms",
        p["algorithm"].as_str().unwrap_or("?"),
        p["seed"],
        p["cells"],
        p["length_m"].as_f64().unwrap_or(f64::NAN),
        p["turning_points"],
        p["items"],
        p["lowest_clearance_m"].as_f64().unwrap_or(f64::NAN),
        p["planning_ms"].as_f64().unwrap_or(f64::NAN),
    ));
}

fn follow_job(addr: SocketAddr, id: &str, deadline: Instant) -> anyhow::Result<Value> {
    let mut last_state = String::new();
    let mut plan_shown = false;
    let mut last_progress = (String::new(), u64::MAX);
    loop {
        let a = call(addr, "GET", &format!("/missions/{id}"), None)?;
        let job = a.json();
        let state = job["state"].as_str().unwrap_or("?").to_string();
        if state != last_state {
            say(format!("  job {id}: {state}"));
            last_state = state.clone();
        }
        if !plan_shown && !job["plan"].is_null() {
            plan_shown = true;
            show_plan(&job["plan"]);
        }
        if let (Some(done), Some(total)) = (
            job["progress"]["done"].as_u64(),
            job["progress"]["total"].as_u64(),
        ) {
            // The last transfer phase seen (a fast link may finish between two polls).
            let phase = if state == "uploading" {
                "upload"
            } else {
                "readback"
            };
            if (phase, done) != (last_progress.0.as_str(), last_progress.1) {
                say(format!("    {phase}: {done}/{total} items"));
                last_progress = (phase.to_string(), done);
            }
        }
        match state.as_str() {
            "done" => return Ok(job),
            "failed" | "cancelled" | "interrupted" => {
                return Err(anyhow::Error::new(JobFailed(format!(
                    "job {id} {state}: {}",
                    job["reason"].as_str().unwrap_or("no reason given")
                ))))
            }
            _ => {}
        }
        if Instant::now() > deadline {
            return Err(anyhow::Error::new(JobFailed(format!(
                "job {id} still {state} after the timeout"
            ))));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn follow_flight(
    addr: SocketAddr,
    items: &[Value],
    last_seq: u16,
    deadline: Instant,
) -> anyhow::Result<()> {
    let mut shown = 0usize;
    loop {
        let a = call(addr, "GET", "/vehicles", None)?;
        let v = &a.json()["vehicles"][0];
        let reached: Vec<u16> = v["items_reached"]
            .as_array()
            .map(|r| {
                r.iter()
                    .filter_map(|x| x.as_u64().map(|n| n as u16))
                    .collect()
            })
            .unwrap_or_default();
        for seq in reached.iter().skip(shown) {
            let item = items.get(usize::from(*seq)).cloned().unwrap_or(Value::Null);
            let p = &v["position"];
            say(format!(
                "  reached item {seq}/{last_seq} {} ({:.6}, {:.6}); vehicle now at {:.1} m AMSL, {:.1} m above home",
                item["command_name"].as_str().unwrap_or("?"),
                item["lat_deg"].as_f64().unwrap_or(f64::NAN),
                item["lon_deg"].as_f64().unwrap_or(f64::NAN),
                p["alt_m"].as_f64().unwrap_or(f64::NAN),
                p["relative_alt_m"].as_f64().unwrap_or(f64::NAN),
            ));
        }
        shown = reached.len();
        if reached.contains(&last_seq) {
            return Ok(());
        }
        if Instant::now() > deadline {
            return Err(anyhow::Error::new(JobFailed(format!(
                "the flight did not reach item {last_seq} in time (reached {reached:?})"
            ))));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn steps(addr: SocketAddr, mission: &str, body: &[u8], timeout: Duration) -> anyhow::Result<()> {
    let deadline = Instant::now() + timeout;
    say(format!("1. submit {mission} → POST /missions"));
    let a = call(addr, "POST", "/missions", Some(body))?;
    if a.status != 202 {
        bail!("POST /missions answered {}: {}", a.status, a.body);
    }
    let id = a.json()["id"].as_str().unwrap_or_default().to_string();
    say(format!("  202 Accepted: job {id}"));
    say("2. plan, upload and verify");
    let job = follow_job(addr, &id, deadline)?;
    let rb = &job["readback"];
    say(format!(
        "  verified readback: {} items match ({}); {:.2} s upload + {:.2} s readback, {} retries",
        rb["items"],
        rb["rules"].as_str().unwrap_or("?"),
        rb["upload_s"].as_f64().unwrap_or(f64::NAN),
        rb["verify_s"].as_f64().unwrap_or(f64::NAN),
        rb["retries"],
    ));
    let items = job["items"].as_array().cloned().unwrap_or_default();
    let last_seq = items.len().saturating_sub(1) as u16;
    say("3. start the mission → POST /vehicles/sim/start");
    let a = call(addr, "POST", "/vehicles/sim/start", Some(b""))?;
    if a.status != 200 {
        return Err(anyhow::Error::new(JobFailed(format!(
            "MISSION_START: {} {}",
            a.status, a.body
        ))));
    }
    say(format!(
        "  MAV_CMD_MISSION_START {}",
        a.json()["result"].as_str().unwrap_or("?")
    ));
    say("4. fly");
    follow_flight(addr, &items, last_seq, deadline)?;
    say("  mission complete");
    Ok(())
}

/// Runs `antplan demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<ExitCode> {
    if !(args.speedup.is_finite() && args.speedup > 0.0 && args.speedup <= 1000.0) {
        bail!("--speedup {}: expected a factor in (0, 1000]", args.speedup);
    }
    let state = std::env::temp_dir().join(format!("antplan-demo-{}", std::process::id()));
    let result = demo(&args, &state);
    let _ = std::fs::remove_dir_all(&state);
    result?;
    say("antplan demo: done");
    Ok(ExitCode::SUCCESS)
}

fn demo(args: &DemoArgs, state: &Path) -> anyhow::Result<()> {
    let (mission, shown) = match &args.mission {
        Some(p) => (p.clone(), p.display().to_string()),
        None => (
            write_built_in(&state.join("built-in"))?,
            format!("the built-in {}", BUILT_IN[0].0),
        ),
    };
    let body = antplan::files::read_mission(&mission)?;
    let missions_dir = mission
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    let result = rt.block_on(async {
        let mut vehicle = VehicleConfig {
            fly: Some(FlyConfig {
                speedup: args.speedup,
                ..FlyConfig::default()
            }),
            ..VehicleConfig::default()
        };
        vehicle.heartbeat_period = Duration::from_millis(500);
        let sim = Sim::spawn(SimConfig {
            vehicle,
            ..SimConfig::new(Endpoint::new(
                antplan::link::Transport::UdpIn,
                "127.0.0.1",
                0,
            ))
        })
        .await
        .context("simulated vehicle")?;
        say(format!(
            "antplan demo: simulated ArduCopter on {} (flying at ×{} speed)",
            sim.endpoint(),
            args.speedup
        ));
        let mut cfg = DaemonConfig::empty(state.to_path_buf());
        // The daemon's API opens files under its folders only: the mission's terrain is one of
        // the daemon's configured terrains, under the name the mission gives it.
        if let Ok(m) = antplan::mission::MissionFile::from_yaml(&String::from_utf8_lossy(&body)) {
            cfg.terrains
                .insert(m.terrain.clone(), missions_dir.join(&m.terrain));
        }
        cfg.missions_dir = Some(missions_dir);
        cfg.vehicles.push(VehicleEntry {
            name: "sim".into(),
            endpoint: sim.gcs_endpoint().to_string(),
            target_system: 1,
            signing_key_file: None,
            stop_latency_s: antplan::mission::replan::StopModel::default().latency_s,
        });
        let token = CancellationToken::new();
        let d = daemon::start(cfg, token.clone()).await.context("daemon")?;
        let addr = d.addr();
        say(format!("antplan demo: daemon API on http://{addr}"));
        let timeout = Duration::from_secs(args.timeout);
        let outcome =
            tokio::task::spawn_blocking(move || steps(addr, &shown, &body, timeout)).await;
        token.cancel();
        d.wait().await.context("daemon")?;
        sim.shutdown().await;
        match outcome {
            Ok(r) => r,
            Err(e) => bail!("the demo's client crashed: {e}"),
        }
    });
    rt.shutdown_timeout(Duration::from_millis(500));
    result
}
