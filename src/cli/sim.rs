//! `antplan sim`: run the embedded simulated vehicle (an ArduCopter-like MAVLink 2 endpoint)
//! until Ctrl-C, SIGTERM or `--duration`. Its first stdout line says where it listens; then one
//! line per mission stored, upload cancelled or clear; a summary at the end.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use antplan::link::sim::{
    HomePosition, List, Personality, Sim, SimConfig, SimSnapshot, VehicleConfig,
};
use antplan::link::{Endpoint, FlowControl, SigningKey};
use antplan::mission::MissionItem;
use anyhow::{bail, Context};

use super::link_args::{parse_endpoint, parse_secs, runtime};

fn parse_probability(s: &str) -> anyhow::Result<f64> {
    let p: f64 = s
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("`{s}` is not a number"))?;
    if !(0.0..=1.0).contains(&p) {
        bail!("`{s}`: a probability is between 0 and 1");
    }
    Ok(p)
}

fn parse_home(s: &str) -> anyhow::Result<HomePosition> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [lat, lon, alt] = parts[..] else {
        bail!("`{s}`: expected LAT,LON,ALT_M (degrees, degrees, metres AMSL)");
    };
    let num = |t: &str, what: &str| -> anyhow::Result<f64> {
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| anyhow::anyhow!("`{s}`: {what} `{t}` is not a number"))
    };
    let (lat, lon, alt) = (
        num(lat, "latitude")?,
        num(lon, "longitude")?,
        num(alt, "altitude")?,
    );
    if lat.abs() > 90.0 || lon.abs() > 180.0 {
        bail!("`{s}`: latitude within ±90°, longitude within ±180°");
    }
    Ok(HomePosition {
        lat_deg: lat,
        lon_deg: lon,
        alt_m: alt as f32,
    })
}

/// Run the embedded simulated vehicle (an ArduCopter-like MAVLink endpoint).
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The vehicle heartbeats as an ArduPilot quadrotor and serves the vehicle side of mission upload, \
download and clear (mission, fence and rally points) as ArduPilot does: at MISSION_COUNT it \
truncates its mission to the new count and then overwrites it item by item, so an upload that \
fails half-way leaves a mix of new and old items (--keep-mission-on-failure keeps the whole old \
mission instead); it requests each item, re-requests after --item-timeout, gives up after \
--retries, answers NO_SPACE above --capacity, refuses items it cannot store with ArduCopter's \
MISSION_ACK, and keeps home at seq 0. Downloads report autocontinue 1 and mark only the current \
item current, as ArduPilot does. Every COMMAND_LONG is answered with a COMMAND_ACK.

With --autopilot px4 it answers as PX4 SIH does instead: it heartbeats as PX4 (ground stations send \
it no home item), requests items with MISSION_REQUEST_INT, refuses frames other than GLOBAL, \
GLOBAL_RELATIVE_ALT and MISSION (UNSUPPORTED_FRAME) and LOITER_TURNS, SPLINE_WAYPOINT, CONDITION_YAW \
and DO_SET_SERVO (UNSUPPORTED), keeps the whole old mission when an upload fails, reads items back \
in the _INT frames, reports a mission checksum (opaque_id), stores at most 64 fence items and 32 \
rally points, and serves PX4's parameters (MPC_XY_CRUISE 5, MPC_Z_V_AUTO_UP 3, MPC_Z_V_AUTO_DN 1.5, \
NAV_ACC_RAD 10, NAV_MC_ALT_RAD 0.8, GF_ACTION 2, integers bytewise). It does not fly (no --fly) and \
has no home item (no --home).

Example: antplan sim --listen udpin:127.0.0.1:14560 --drop 0.1 --seed 7, then \
antplan upload mission.yaml --to udpout:127.0.0.1:14560.

Runs until Ctrl-C, SIGTERM or --duration; exit status 2 for bad arguments or an address in use.")]
pub struct SimArgs {
    /// Where to listen (udpin:HOST:PORT, tcpin:HOST:PORT; port 0 picks a free one), whom to
    /// reach (udpout:, tcpout:, like a PX4 SITL sending to a ground station on 14550), or a
    /// serial port (serial:PATH:BAUD[:rtscts]).
    #[arg(long, value_parser = parse_endpoint, value_name = "ENDPOINT")]
    pub listen: Endpoint,
    /// Drop each mission message, in and out, with this probability (0 to 1).
    #[arg(long = "drop", default_value = "0", value_parser = parse_probability, value_name = "P")]
    pub drop_probability: f64,
    /// Seed of the loss RNG (the same seed drops the same messages of the same exchange).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub seed: u64,
    /// Most mission items stored, home included; an upload of more gets NO_SPACE.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub capacity: u16,
    /// The vehicle's system id.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub sysid: u8,
    /// The vehicle's component id (1 = the autopilot).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub compid: u8,
    /// Sign everything and ignore unsigned messages: a file of 32 raw bytes, or a passphrase
    /// (SHA-256). The key is never printed.
    #[arg(long, value_name = "FILE")]
    pub signing_key: Option<PathBuf>,
    /// Seconds before an upload item is requested again (the protocol's 250 ms by default).
    #[arg(long, default_value = "0.25", value_parser = parse_secs, value_name = "S")]
    pub item_timeout: Duration,
    /// Re-requests of one item before an upload is cancelled.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub retries: u32,
    /// Keep the whole previous mission until an upload completes (ArduPilot does not: it
    /// overwrites item by item, so a failed upload leaves a partial mission).
    #[arg(long)]
    pub keep_mission_on_failure: bool,
    /// Replace every upload's seq 0 with this home, as ArduPilot does with its own
    /// (LAT,LON,ALT_M; default: keep seq 0 as uploaded).
    #[arg(long, value_parser = parse_home, value_name = "LAT,LON,ALT")]
    pub home: Option<HomePosition>,
    /// Fault injection: stop answering anything after accepting N upload items (a vehicle that
    /// dies mid-upload).
    #[arg(long, value_name = "N")]
    pub freeze_after_items: Option<u64>,
    /// Fly the stored mission on MAV_CMD_MISSION_START (or arm + AUTO), reporting
    /// GLOBAL_POSITION_INT, MISSION_CURRENT and MISSION_ITEM_REACHED.
    #[arg(long)]
    pub fly: bool,
    /// With --fly: simulated seconds per real second.
    #[arg(long, default_value_t = 1.0, value_name = "K", requires = "fly")]
    pub speedup: f64,
    /// Stop after this many seconds (default: run until Ctrl-C or SIGTERM).
    #[arg(long, value_parser = parse_secs, value_name = "S")]
    pub duration: Option<Duration>,
    /// Answer as this autopilot: ardupilot (ArduCopter 4.7) or px4 (PX4's mission and parameter
    /// protocols; see below).
    #[arg(long, default_value = "ardupilot", value_name = "AUTOPILOT")]
    pub autopilot: Personality,
}

async fn terminated() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// Prints what changed between two snapshots.
fn report_changes(before: &SimSnapshot, now: &SimSnapshot, keep_old: bool) {
    let (b, n) = (&before.mission_stats, &now.mission_stats);
    let mut out = std::io::stdout().lock();
    let stored = n.uploads_completed > b.uploads_completed;
    // Two uploads may complete between snapshots (a fence, then its rally points): a list that
    // changed to a non-empty one in that time was stored too.
    let changed = |list: List, was: &[MissionItem], is: &[MissionItem]| {
        stored && (n.last_completed == Some(list) || (!is.is_empty() && was != is))
    };
    if changed(List::Fence, &before.fence, &now.fence) {
        let _ = writeln!(
            out,
            "fence stored: {} items (upload {})",
            now.fence.len(),
            n.uploads_completed
        );
    }
    if changed(List::Rally, &before.rally, &now.rally) {
        let _ = writeln!(
            out,
            "rally points stored: {} (upload {})",
            now.rally.len(),
            n.uploads_completed
        );
    }
    if !stored && !before.fence.is_empty() && now.fence.is_empty() {
        let _ = writeln!(out, "fence cleared");
    }
    if !stored && !before.rally.is_empty() && now.rally.is_empty() {
        let _ = writeln!(out, "rally points cleared");
    }
    for (name, value) in &now.params {
        if !before.params.is_empty() && !before.params.contains(&(name.clone(), *value)) {
            let _ = writeln!(out, "parameter set: {name} = {value}");
        }
    }
    if now.fence_breaches > before.fence_breaches {
        let _ = writeln!(out, "fence breached ({} so far)", now.fence_breaches);
    }
    if stored && matches!(n.last_completed, Some(List::Mission) | None) {
        let _ = writeln!(
            out,
            "mission stored: {} items, home included (upload {})",
            now.mission.len(),
            n.uploads_completed
        );
    } else if now.mission.len() < before.mission.len() {
        let _ = writeln!(
            out,
            "mission cleared ({} item left: home)",
            now.mission.len()
        );
    }
    if n.uploads_failed > b.uploads_failed {
        let _ = writeln!(
            out,
            "upload cancelled ({} so far): the vehicle now holds {} items, home included{}",
            n.uploads_failed,
            now.mission.len(),
            if keep_old {
                " (its previous mission)"
            } else {
                " (new items overwrite old ones one by one: possibly a mix)"
            }
        );
    }
    // The flying vehicle's journal, in order: mode changes, the item flown, items reached,
    // STATUSTEXTs, mission transfers begun (MISSION_COUNT) and ended (MISSION_ACK).
    for entry in now.journal.since(before.journal.total()) {
        let _ = writeln!(out, "flight: {entry}");
    }
    if now.frozen && !before.frozen {
        let _ = writeln!(
            out,
            "frozen after {} items (fault injection)",
            n.items_received
        );
    }
    let _ = out.flush();
}

/// Runs `antplan sim`.
pub fn run(args: SimArgs) -> anyhow::Result<ExitCode> {
    if !(args.speedup.is_finite() && args.speedup > 0.0 && args.speedup <= 1000.0) {
        bail!("--speedup {}: expected a factor in (0, 1000]", args.speedup);
    }
    if args.capacity == 0 {
        bail!("--capacity must be at least 1 (home)");
    }
    let px4 = args.autopilot == Personality::Px4;
    if px4 && args.fly {
        bail!("--autopilot px4 --fly: the PX4 personality answers the mission and parameter protocols but does not fly (fly on PX4 SIH: docs/sitl.md, PX4)");
    }
    if px4 && args.home.is_some() {
        bail!("--autopilot px4 --home: PX4 keeps no home item in its mission (ground stations send it none)");
    }
    let signing = args
        .signing_key
        .as_deref()
        .map(SigningKey::load)
        .transpose()?;
    let mut vehicle = VehicleConfig {
        system: args.sysid,
        component: args.compid,
        home: args.home,
        freeze_after_items: args.freeze_after_items,
        fly: args.fly.then_some(antplan::link::sim::FlyConfig {
            speedup: args.speedup,
            ..antplan::link::sim::FlyConfig::default()
        }),
        personality: args.autopilot,
        ..VehicleConfig::default()
    };
    vehicle.mission.capacity = args.capacity;
    vehicle.mission.item_timeout = args.item_timeout;
    vehicle.mission.retries = args.retries;
    vehicle.mission.keep_on_failure = args.keep_mission_on_failure;
    let cfg = SimConfig {
        listen: args.listen.clone(),
        vehicle,
        drop_probability: args.drop_probability,
        seed: args.seed,
        signing,
    };
    let rt = runtime()?;
    rt.block_on(async {
        let sim = Sim::spawn(cfg)
            .await
            .with_context(|| format!("simulated vehicle on {}", args.listen))?;
        {
            let mut out = std::io::stdout().lock();
            let reach = match sim.endpoint() {
                Endpoint::Serial(s) => format!(
                    "ground stations use --to serial:PATH:{}{} on the other end of the line",
                    s.baud,
                    if s.flow_control == FlowControl::RtsCts { ":rtscts" } else { "" }
                ),
                Endpoint::Net(_) => format!("ground stations use --to {}", sim.gcs_endpoint()),
            };
            writeln!(
                out,
                "antplan sim: {} quadrotor, system {} component {}, on {}; {reach}",
                if px4 { "PX4" } else { "ArduCopter" },
                args.sysid,
                args.compid,
                sim.endpoint(),
            )?;
            if args.drop_probability > 0.0 {
                writeln!(
                    out,
                    "dropping {:.0} % of mission messages each way (seed {})",
                    args.drop_probability * 100.0,
                    args.seed
                )?;
            }
            out.flush()?;
        }
        let stop = async {
            match args.duration {
                Some(d) => {
                    tokio::select! {
                        () = tokio::time::sleep(d) => {}
                        () = terminated() => {}
                    }
                }
                None => terminated().await,
            }
        };
        tokio::pin!(stop);
        let mut last = sim.snapshot();
        let mut poll = tokio::time::interval(Duration::from_millis(100));
        loop {
            tokio::select! {
                () = &mut stop => break,
                _ = poll.tick() => {
                    let now = sim.snapshot();
                    report_changes(&last, &now, args.keep_mission_on_failure);
                    last = now;
                }
            }
        }
        let end = sim.shutdown().await;
        report_changes(&last, &end, args.keep_mission_on_failure);
        let s = &end.mission_stats;
        println!(
            "stopped: {} uploads stored, {} cancelled, {} items received, {} re-requests, {} items served; dropped {} in, {} out",
            s.uploads_completed,
            s.uploads_failed,
            s.items_received,
            s.re_requests,
            s.items_sent,
            end.loss.dropped_in,
            end.loss.dropped_out
        );
        anyhow::Ok(())
    })?;
    Ok(ExitCode::SUCCESS)
}
