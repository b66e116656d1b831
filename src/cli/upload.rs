//! `antplan upload`: plan a mission file (or read a `.waypoints` / `.plan` file as it is), upload
//! it over MAVLink 2 and verify it by reading it back. Exit status 0 only for a verified upload
//! (or an acknowledged one with `--no-verify`), 1 for a transfer that failed or did not verify,
//! 2 for bad input.

use antplan::mission::area::items_area;
use antplan::mission::DEFAULT_TERRAIN_MARGIN_M;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use antplan::link::convert::check_encodable;
use antplan::link::fence_upload::{self, FenceToUpload, FenceUploadReport};
use antplan::link::inflight::{self, Hold, StepRecord};
use antplan::link::ops::{self, HomeItem, UploadOptions, UploadReport};
use antplan::link::{preflight, terrain_server, Endpoint, Vehicle};
use antplan::mission::check::check_items;
use antplan::mission::MissionItem;
use antplan::terrain::Grid;
use anyhow::{bail, Context};
use serde::Serialize;

use super::link_args::{failure, parse_endpoint, parse_home_item, runtime, Bar, LinkArgs};
use super::load::load_mission;
use super::plan::plan_and_build;
use super::planner_args::PlannerArgs;
use super::terrain_file::load_terrain_for;
use super::JobFailed;

/// Upload a mission to a vehicle over MAVLink 2 and verify it by reading it back.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
FILE is a mission file (.yaml: planned, then built into items at a safe altitude) or a mission \
to send as it is (.waypoints QGC WPL 110, or a QGroundControl .plan).

Endpoints: udpin:HOST:PORT (listen; the vehicle's address is learnt from its first packet), \
udpout:HOST:PORT (send to), tcpout:HOST:PORT (connect to), tcpin:HOST:PORT, \
serial:PATH:BAUD (a telemetry radio or a flight controller's USB port, e.g. \
serial:/dev/ttyUSB0:57600; add :rtscts for RTS/CTS flow control; `antplan ports` lists the ports). \
ArduPilot SITL started by sim_vehicle.py: udpin:127.0.0.1:14550 or :14551 (where its MAVProxy \
sends), or tcpout:127.0.0.1:5762 (SITL's second serial port; MAVProxy holds 5760; with \
--no-mavproxy use 5760). PX4 SITL: udpin:0.0.0.0:14550.

Seq 0 is home. ArduPilot expects it and replaces it with its own home, so the readback compares \
seq 0 by its command only; PX4 has no home item, so seq 0 is left out for it (--home-item).

A mission file with a `fence:` block or `rally:` points (or a .plan with a geoFence or \
rallyPoints) also uploads the fence (MAV_MISSION_TYPE_FENCE) and the rally points \
(MAV_MISSION_TYPE_RALLY) after the mission, each verified by reading it back; with \
`fence: {enable: true}` it then sets FENCE_ALT_MAX (the ceiling above home), FENCE_TYPE and \
FENCE_ENABLE, each confirmed by the vehicle's PARAM_VALUE echo. Nothing else changes a \
vehicle's parameters.

A vehicle whose heartbeat says armed may be flying its mission: the upload is refused (exit 1, \
nothing sent) unless --in-flight is given; then no mission item is written while the vehicle is in \
AUTO (GUIDED, upload, readback, current item, AUTO; each step on stderr with its time).

Exit status: 0 uploaded and verified, 1 the transfer failed, the readback differs or the vehicle \
is armed, 2 bad input.")]
pub struct UploadArgs {
    /// The mission: a mission file (.yaml), or a .waypoints / .plan file to upload as it is.
    pub file: PathBuf,
    /// Where the vehicle is (udpin:, udpout:, tcpout:, tcpin:HOST:PORT; serial:PATH:BAUD[:rtscts]).
    #[arg(long, value_parser = parse_endpoint, value_name = "ENDPOINT")]
    pub to: Endpoint,
    /// Do not read the mission back (the upload then succeeds on the vehicle's ACK alone).
    #[arg(long)]
    pub no_verify: bool,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub planner: PlannerArgs,
    /// Check a .waypoints / .plan file against this terrain first and refuse it if a leg flies
    /// lower than --clearance (a mission file is always built over its own terrain).
    #[arg(long, value_name = "TERRAIN")]
    pub terrain: Option<PathBuf>,
    /// Minimum clearance in metres for --terrain.
    #[arg(long, value_name = "M", default_value_t = super::check::DEFAULT_CLEARANCE_M, requires = "terrain")]
    pub clearance: f64,
    /// Replace the mission of an armed vehicle: an ArduCopter in AUTO is switched to GUIDED (a
    /// PX4 in AUTO.MISSION to Hold; it holds), the mission uploaded, read back, its first item
    /// after the take-off made current, then AUTO (AUTO.MISSION); no item is ever written while
    /// it flies its mission. Refused for other vehicles in AUTO.
    #[arg(long)]
    pub in_flight: bool,
    /// Send seq 0 (home): auto (to ArduPilot, not to PX4 and others), send, or strip.
    #[arg(long, default_value = "auto", value_parser = parse_home_item, value_name = "WHEN")]
    pub home_item: HomeItem,
    /// MAVLink options.
    #[command(flatten)]
    pub link: LinkArgs,
}

fn is_mission_file(path: &Path) -> bool {
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref(),
        Some("yaml" | "yml")
    )
}

/// What goes to the vehicle: the mission, and its fence and rally points when it has them.
struct ToUpload {
    items: Vec<MissionItem>,
    /// The terrain the vehicle's TERRAIN_REQUESTs are answered from while we are linked.
    terrain: Option<Grid>,
    /// The fence and rally points, and FENCE_ALT_MAX for `enable: true`.
    fence: Option<FenceToUpload>,
}

/// Plans and builds a mission file's items; warnings go to stderr.
fn items_from_mission(args: &UploadArgs) -> anyhow::Result<ToUpload> {
    if args.terrain.is_some() {
        bail!(
            "--terrain applies to .waypoints and .plan files; {} is a mission file, built over its own terrain",
            args.file.display()
        );
    }
    let m = load_mission(&args.file)?;
    let (_, built) = plan_and_build(&m, args.planner)?;
    for w in &built.warnings {
        eprintln!("warning: {}", antplan::escape::escape_control(w));
    }
    eprintln!(
        "{}: {} cells → {} turning points → {} waypoints → {} items",
        antplan::escape::escape_control(&m.name),
        built.counts.cells,
        built.counts.turning_points,
        built.counts.smoothed,
        built.items.len()
    );
    let fence = FenceToUpload::for_mission(
        m.prepared.fence.as_ref(),
        m.file.max_altitude_m,
        built.home.1,
    );
    Ok(ToUpload {
        items: built.items,
        terrain: Some(m.grid.clone()),
        fence,
    })
}

/// Reads a mission file as it is and, with `--terrain`, refuses it if it flies too low (and
/// answers the vehicle's TERRAIN_REQUESTs from that terrain). A `.plan`'s `geoFence` and
/// `rallyPoints` go up with its mission, as QGroundControl uploads them.
fn items_from_file(args: &UploadArgs) -> anyhow::Result<ToUpload> {
    if args.planner.is_given() {
        bail!("--algorithm and --seed apply to mission files (.yaml), not to .waypoints / .plan files");
    }
    let path = &args.file;
    let (items, fence) = super::load::read_mission_items_and_fence(path, DEFAULT_FENCE_MARGIN_M)?;
    let fence = fence.map(|plan| FenceToUpload {
        plan,
        alt_max_m: None,
    });
    let mut checked_over = None;
    if let Some(terrain) = &args.terrain {
        if !(args.clearance.is_finite() && args.clearance >= 0.0) {
            bail!(
                "--clearance {}: must be a finite number ≥ 0",
                args.clearance
            );
        }
        let area = items_area(&items, DEFAULT_TERRAIN_MARGIN_M);
        let grid = load_terrain_for(terrain, area.as_ref())
            .with_context(|| format!("{}: terrain", terrain.display()))?;
        let report = check_items(&grid, &items, args.clearance)
            .with_context(|| format!("{} over {}", path.display(), terrain.display()))?;
        if !report.passed() {
            let low: Vec<String> = report
                .too_low()
                .map(|l| {
                    format!(
                        "leg {} (items {} → {}) clears {:.1} m",
                        l.leg, l.from_seq, l.to_seq, l.min_clearance_m
                    )
                })
                .collect();
            let obstacles = report.over_obstacles().count();
            let mut why = Vec::new();
            if !low.is_empty() {
                why.push(format!(
                    "{} legs below {} m: {}",
                    low.len(),
                    args.clearance,
                    low.join(", ")
                ));
            }
            if obstacles > 0 {
                why.push(format!(
                    "{obstacles} legs within half a cell of an obstacle"
                ));
            }
            return Err(anyhow::Error::new(JobFailed(format!(
                "{} refused: it flies too low over {} ({}); nothing was uploaded",
                path.display(),
                terrain.display(),
                why.join("; ")
            ))));
        }
        if let Some(l) = report.lowest() {
            eprintln!(
                "terrain check: lowest clearance {:.1} m (leg {}), at least {} m asked",
                l.min_clearance_m, l.leg, args.clearance
            );
        }
        checked_over = Some(grid);
    }
    Ok(ToUpload {
        items,
        terrain: checked_over,
        fence,
    })
}

/// The margin a `.plan`'s fence is checked with (ArduPilot's FENCE_MARGIN default; a `.plan` does
/// not hold one).
const DEFAULT_FENCE_MARGIN_M: f64 = 2.0;

#[derive(Serialize)]
struct VehicleJson {
    system: u8,
    component: u8,
    autopilot: u8,
    mav_type: u8,
    description: String,
}

#[derive(Serialize)]
struct UploadJson {
    file: String,
    endpoint: String,
    vehicle: VehicleJson,
    items: usize,
    home_stripped: bool,
    acknowledged: bool,
    verified: bool,
    rules: Option<String>,
    /// The vehicle's mission checksum (MAVLink `opaque_id`, PX4's CRC32 of the list), reported
    /// the same at upload and readback (absent: the vehicle reports none, as ArduPilot).
    #[serde(skip_serializing_if = "Option::is_none")]
    mission_checksum: Option<u32>,
    /// Whole uploads made (1 when the vehicle never gave up and no restart was needed).
    attempts: u32,
    retries: u32,
    repeats_answered: u32,
    count_resends: u32,
    readback_retries: u32,
    upload_s: f64,
    verify_s: f64,
    seconds: f64,
    /// Fence items uploaded and verified (absent: the mission has no fence).
    #[serde(skip_serializing_if = "Option::is_none")]
    fence_items: Option<usize>,
    /// Rally points uploaded and verified (absent: the mission has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    rally_points: Option<usize>,
    /// FENCE_* parameters set (`fence: {enable: true}`), as the vehicle confirmed them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    params_set: Vec<antplan::link::params::ParamReport>,
    /// The in-flight sequence's steps with their times (`--in-flight` on an armed vehicle).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    in_flight_steps: Vec<StepRecord>,
}

fn vehicle_json(v: &Vehicle) -> VehicleJson {
    VehicleJson {
        system: v.system,
        component: v.component,
        autopilot: v.autopilot,
        mav_type: v.mav_type,
        description: v.describe(),
    }
}

fn total(r: &UploadReport) -> Duration {
    r.upload_time + r.verify_time
}

/// How many items of a fence report's list went up, `None` when the list was not uploaded.
fn fence_count(
    f: &Option<FenceUploadReport>,
    list: impl Fn(&FenceUploadReport) -> &Option<UploadReport>,
) -> Option<usize> {
    f.as_ref()
        .and_then(|f| list(f).as_ref())
        .map(|r| r.items.len())
}

/// Replaces the mission of an armed vehicle by the in-flight sequence (no item written while it
/// is in AUTO, see `antplan::link::inflight`); every step confirmed goes to stderr with its time.
async fn upload_in_flight(
    args: &UploadArgs,
    link: &mut antplan::link::Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    opts: &UploadOptions,
) -> anyhow::Result<UploadReport> {
    if !opts.verify {
        bail!("--no-verify with --in-flight: in flight the mission is always read back before the vehicle flies it");
    }
    let hold = match inflight::preconditions(&vehicle.flight) {
        Ok(Some(hold)) => hold,
        Ok(None) => bail!("the vehicle is not armed: no in-flight sequence to run"),
        Err(e) => return Err(anyhow::Error::new(JobFailed(e.to_string()))),
    };
    match hold {
        Hold::OffMission(autopilot) => eprintln!(
            "in flight ({}): {} (holding at the stopping point), upload, read back, set the \
             current item, {}; no item is written while the vehicle flies its mission",
            vehicle.flight.mode(),
            autopilot.hold_name(),
            autopilot.mission_name()
        ),
        Hold::Keep(_) => eprintln!(
            "in flight ({}, not flying its mission): upload, read back and set the current item; \
             its mode is left as it is (no AUTO)",
            vehicle.flight.mode()
        ),
    }
    // Steps, not a progress bar: each line says what the vehicle confirmed, and when.
    let mut printed = 0;
    let result = ops::replace_in_flight(link, vehicle, items, opts, hold, &mut |steps, _| {
        for s in steps.iter().skip(printed) {
            eprintln!(
                "in flight: {} done in {:.2} s: {}",
                s.step, s.took_s, s.note
            );
        }
        printed = printed.max(steps.len());
    })
    .await;
    let what = || {
        format!(
            "in-flight replacement on {} with {}",
            args.to,
            args.file.display()
        )
    };
    match result.map_err(failure).with_context(what)? {
        Ok(report) => Ok(report),
        Err(failed) => Err(anyhow::Error::new(JobFailed(format!(
            "{}: {failed} (steps done: {})",
            what(),
            inflight::describe_steps(&failed.steps)
        )))),
    }
}

/// After a mission upload: says loudly when the vehicle still holds a fence or rally points this
/// mission did not upload (`uploaded`: whether it sent the fence, the rally points). They stay
/// live with the new mission; the user decides (`antplan clear --list fence|rally`): a fence set
/// by someone else's tool is not ours to drop.
async fn warn_of_old_lists(
    link: &mut antplan::link::Link,
    vehicle: &antplan::link::Vehicle,
    uploaded: (bool, bool),
    opts: &UploadOptions,
) {
    use antplan::link::MissionList;
    for (list, sent) in [
        (MissionList::Fence, uploaded.0),
        (MissionList::Rally, uploaded.1),
    ] {
        if sent {
            continue;
        }
        match ops::download_list(link, vehicle, list, opts.transfer, &mut |_, _| {}).await {
            Ok(d) if d.items.is_empty() => {}
            Ok(d) => eprintln!(
                "WARNING: {} still holds {} {}(s) from an earlier upload, and this mission has none: \
                 they stay live with it (`antplan clear --to {} --list {}` removes them)",
                vehicle.describe(),
                d.items.len(),
                list.item_noun(),
                link.endpoint(),
                list
            ),
            Err(e) => eprintln!(
                "warning: whether {} still holds a {} from an earlier upload is unknown: {e}",
                vehicle.describe(),
                list.name()
            ),
        }
    }
}

/// Runs `antplan upload`.
/// What went up: the vehicle, the mission's upload report and the fence's.
struct Sent {
    vehicle: Vehicle,
    report: UploadReport,
    fence_report: Option<FenceUploadReport>,
}

/// Connects, refuses what the vehicle would not fly or use, uploads the mission (in flight only
/// with `--in-flight`), then its fence and rally points once the mission is stored.
async fn send(
    args: &UploadArgs,
    items: &[MissionItem],
    terrain: Option<Grid>,
    fence: Option<&FenceToUpload>,
    opts: &UploadOptions,
    signing: Option<antplan::link::SigningKey>,
) -> anyhow::Result<Sent> {
    let (mut link, vehicle) = args.link.connect(&args.to, signing).await?;
    if let Some(grid) = terrain {
        // An autopilot without terrain of its own (ArduPilot without an SD card, SITL) asks
        // the ground station: answer from the terrain the mission was built over.
        link.set_responder(Some(Box::new(move |msg| {
            terrain_server::answer(msg, &grid, terrain_server::OffGrid::Skip)
        })));
    }
    if !args.json {
        eprintln!("vehicle: {} on {}", vehicle.describe(), args.to);
    }
    // What this autopilot would refuse, not use, or fly other than planned (its own parameters).
    let fence_plan = fence.map(|f| &f.plan);
    for w in preflight::check(&mut link, &vehicle, items, fence_plan, opts.transfer).await? {
        eprintln!("warning: {w}");
    }
    let report = if vehicle.flight.armed {
        if !args.in_flight {
            return Err(anyhow::Error::new(JobFailed(format!(
                "{} is armed ({}): it may be flying its mission, which an upload would replace; \
                 nothing was uploaded (disarm it, or give --in-flight to replace the mission anyway)",
                vehicle.describe(),
                vehicle.flight.mode()
            ))));
        }
        upload_in_flight(args, &mut link, &vehicle, items, opts).await?
    } else {
        let mut bar = Bar::new();
        let result = ops::upload(&mut link, &vehicle, items, opts, &mut |phase, p| {
            bar.update(phase, p)
        })
        .await;
        bar.finish();
        result
            .map_err(failure)
            .with_context(|| format!("upload of {} to {}", args.file.display(), args.to))?
    };
    // Only after the mission is on the vehicle (verified, or acknowledged under --no-verify):
    // a fence without its mission would fence in a path the vehicle does not fly.
    let stored = report.verified.is_some() || report.outcome.acknowledged;
    let fence_report = match &fence {
        Some(fence) if stored => {
            let mut bar = Bar::new();
            let r = fence_upload::upload_fence_and_rally(
                &mut link,
                &vehicle,
                fence,
                opts,
                &mut |phase, p| bar.update(phase, p),
            )
            .await;
            bar.finish();
            Some(r.map_err(|e| anyhow::Error::new(JobFailed(e.to_string())))?)
        }
        _ => None,
    };
    let stored_lists = fence_report
        .as_ref()
        .map_or((false, false), |f| (f.fence.is_some(), f.rally.is_some()));
    if stored {
        warn_of_old_lists(&mut link, &vehicle, stored_lists, opts).await;
    }
    Ok(Sent {
        vehicle,
        report,
        fence_report,
    })
}

/// The `--json` document of an upload.
fn print_json(args: &UploadArgs, sent: &Sent) -> anyhow::Result<()> {
    let Sent {
        vehicle,
        report,
        fence_report,
    } = sent;
    let doc = UploadJson {
        file: args.file.display().to_string(),
        endpoint: args.to.to_string(),
        vehicle: vehicle_json(vehicle),
        items: report.items.len(),
        home_stripped: report.home_stripped,
        acknowledged: report.outcome.acknowledged,
        verified: report.verified.is_some(),
        rules: report.verified.as_ref().map(|v| v.rules.clone()),
        mission_checksum: report.verified.as_ref().and_then(|v| v.checksum),
        attempts: report.attempts,
        retries: report.retries(),
        repeats_answered: report.outcome.repeats,
        count_resends: report.outcome.count_resends,
        readback_retries: report.verify_retries,
        upload_s: report.upload_time.as_secs_f64(),
        verify_s: report.verify_time.as_secs_f64(),
        seconds: total(report).as_secs_f64(),
        fence_items: fence_count(fence_report, |f| &f.fence),
        rally_points: fence_count(fence_report, |f| &f.rally),
        params_set: fence_report
            .as_ref()
            .map(|f| f.params.clone())
            .unwrap_or_default(),
        in_flight_steps: report.in_flight.clone(),
    };
    println!("{}", serde_json::to_string_pretty(&doc)?);
    Ok(())
}

/// What an upload did, as lines on stdout.
fn print_text(sent: &Sent) {
    let Sent {
        vehicle,
        report,
        fence_report,
    } = sent;
    println!(
        "uploaded {} items{} to {}",
        report.items.len(),
        if report.home_stripped {
            " (home left out)"
        } else {
            ""
        },
        vehicle.describe()
    );
    match &report.verified {
        Some(v) => {
            let mut line = format!("verified: {} items read back match ({})", v.items, v.rules);
            if v.params_not_compared > 0 {
                line.push_str(&format!(
                    "; {} params of commands ArduPilot stores in its own format not compared",
                    v.params_not_compared
                ));
            }
            if let Some(id) = v.checksum {
                line.push_str(&format!(
                    "; the vehicle's mission checksum {id:#010x} the same at upload and readback"
                ));
            }
            println!("{line}");
            if !report.outcome.acknowledged {
                println!(
                    "note: the vehicle's final MISSION_ACK did not arrive; the readback shows the mission was stored"
                );
            }
        }
        None => println!(
            "not verified (--no-verify): {}",
            if report.outcome.acknowledged {
                "the vehicle acknowledged the mission"
            } else {
                "the vehicle did not acknowledge the mission"
            }
        ),
    }
    println!(
        "retries: {} ({} repeated requests answered, {} MISSION_COUNT resent, {} readback requests resent); {:.2} s upload + {:.2} s readback = {:.2} s",
        report.retries(),
        report.outcome.repeats,
        report.outcome.count_resends,
        report.verify_retries,
        report.upload_time.as_secs_f64(),
        report.verify_time.as_secs_f64(),
        total(report).as_secs_f64()
    );
    for line in fence_report.iter().flat_map(FenceUploadReport::lines) {
        println!("{line}");
    }
}

pub fn run(args: UploadArgs) -> anyhow::Result<ExitCode> {
    let ToUpload {
        items,
        terrain,
        fence,
    } = if is_mission_file(&args.file) {
        items_from_mission(&args)?
    } else {
        items_from_file(&args)?
    };
    check_encodable(&items).with_context(|| args.file.display().to_string())?;
    // Every list sized before the first byte goes: a mission must not go without its fence.
    antplan::mission::list_size::list_count("mission", items.len())
        .map(drop)
        .and_then(|()| fence.as_ref().map_or(Ok(()), FenceToUpload::check_sizes))
        .with_context(|| args.file.display().to_string())?;
    let signing = args.link.signing()?;
    let opts = UploadOptions {
        transfer: args.link.transfer(),
        verify: !args.no_verify,
        home_item: args.home_item,
        rules: None,
    };
    let sent = runtime()?.block_on(send(&args, &items, terrain, fence.as_ref(), &opts, signing))?;
    if args.json {
        print_json(&args, &sent)?;
    } else {
        print_text(&sent);
    }
    let Sent { report, .. } = sent;
    if report.verified.is_none() && !report.outcome.acknowledged {
        return Err(anyhow::Error::new(JobFailed(format!(
            "every item was delivered but the vehicle's MISSION_ACK never came, and --no-verify \
             was given: whether the vehicle stored the mission is unknown{} (run without --no-verify, \
             or `antplan download`)",
            if fence.is_some() {
                "; the fence and rally points were not sent"
            } else {
                ""
            }
        ))));
    }
    Ok(ExitCode::SUCCESS)
}
