//! `antplan replan`: re-plan the mission an ArduCopter flies around new no-fly zones (and/or to a
//! new goal), in flight, without one mission item written while it is in AUTO (see
//! `antplan::link::replan`). Exit status 0 once the vehicle flies the verified new mission, 1 when
//! a step failed or the vehicle braked, 2 for bad input.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use antplan::escape::escape_control;
use antplan::geo::LatLon;
use antplan::link::inflight::{describe_steps, StepRecord};
use antplan::link::ops::UploadOptions;
use antplan::link::replan::{replan_in_flight, NewMission, ReplanInputs, ReplanReport};
use antplan::link::{terrain_server, Endpoint};
use antplan::mission::export::write_wpl;
use antplan::mission::replan::{
    replan, CommitPoint, Origin, ReplanError, ReplanRequest, Replanned, StopModel, VehicleAt,
};
use antplan::mission::{pipeline, MissionFile, MissionItem};
use antplan::planner::Budget;
use antplan::terrain::Grid;
use anyhow::{bail, Context};

use super::link_args::{parse_endpoint, runtime, LinkArgs};
use super::load::{read_mission_file, read_mission_items, read_text};
use super::terrain_file::load_terrain_for;
use super::JobFailed;

/// Re-plan a flying ArduCopter's mission around new no-fly zones, in flight.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
MISSION is the mission file the vehicle flies (its terrain, clearance, ceiling, band, fence and \
speeds hold for the new mission). REQUEST is a YAML or JSON file with `no_fly:` (new zones, as in \
a mission file), `goal:` (a new goal) or both, and optionally `margin_m:`.

The steps, each checked before the next: the vehicle must be an armed ArduCopter flying the \
mission in AUTO with a healthy position (EKF, 3-D GPS fix, positions at 10 Hz asked for); it must \
hold the mission planned from MISSION (or --expect): downloaded and compared first. A commit \
point C on the current leg, the stopping distance ahead: GUIDED to C. The new mission is planned \
from C ([home, C, path, landing]), checked leg by leg for clearance and against the new zones, \
uploaded, read back and compared; its item 1 (C) made current; then AUTO. No mission item is \
written while the vehicle is in AUTO; AUTO only after a verified readback. A new zone within the \
stopping distance: BRAKE, and the pilot decides. A lost link: the vehicle holds at C in GUIDED, \
and the upload is redone when it is heard again.

Exit status: 0 the vehicle flies the new mission, 1 a step failed or the vehicle braked (the \
message says where the vehicle was left), 2 bad input.")]
pub struct ReplanArgs {
    /// The mission file the vehicle flies.
    pub mission: PathBuf,
    /// Where the vehicle is (udpin:, udpout:, tcpout:, tcpin:HOST:PORT).
    #[arg(long, value_parser = parse_endpoint, value_name = "ENDPOINT")]
    pub to: Endpoint,
    /// The re-plan request: new `no_fly` zones and/or a new `goal`.
    #[arg(long, value_name = "REQUEST")]
    pub request: PathBuf,
    /// What the vehicle holds, if not the mission planned from MISSION (a .waypoints or .plan,
    /// e.g. the `-o` of an earlier re-plan).
    #[arg(long, value_name = "FILE")]
    pub expect: Option<PathBuf>,
    /// Write the new mission (QGC WPL 110) here once verified: the --expect of a next re-plan.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// How long to wait for a leg with room for the commit point, seconds.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub wait_s: f64,
    /// The time from the decision to the vehicle braking, seconds, for the stopping distance
    /// (latency + v²/(2 × 2.5 m/s²), WPNAV_ACCEL's default). For SITL at a speed-up of N, give N
    /// times the real latency.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub stop_latency_s: f64,
    /// MAVLink options.
    #[command(flatten)]
    pub link: LinkArgs,
}

/// The mission the re-plan starts from, read and checked before the vehicle is contacted.
struct Start {
    file: MissionFile,
    request: ReplanRequest,
    grid: Grid,
    /// What the vehicle should hold (seq 0 = home).
    expected: Vec<MissionItem>,
    /// The ground at the expected mission's home, metres AMSL.
    home_ground_m: f64,
}

impl Start {
    fn load(args: &ReplanArgs) -> anyhow::Result<Start> {
        let file = read_mission_file(&args.mission)?;
        let request = ReplanRequest::from_yaml(&read_text(&args.request)?)
            .with_context(|| args.request.display().to_string())?;
        let dir = args.mission.parent().unwrap_or(std::path::Path::new("."));
        let area = antplan::mission::area::terrain_area(&file);
        let grid = load_terrain_for(&dir.join(&file.terrain), area.as_ref())
            .with_context(|| format!("{}: terrain `{}`", args.mission.display(), file.terrain))?;
        let expected = match &args.expect {
            Some(path) => read_mission_items(path)?,
            None => {
                pipeline::run(&file, grid.clone())
                    .with_context(|| args.mission.display().to_string())?
                    .built
                    .items
            }
        };
        let Some(home) = expected.first() else {
            bail!("the expected mission is empty");
        };
        let home_at = LatLon {
            lat_deg: home.lat_deg,
            lon_deg: home.lon_deg,
        };
        let Some(home_cell) = grid.cell_of(home_at) else {
            bail!(
                "the expected mission's home ({:.7}, {:.7}) is outside the terrain",
                home.lat_deg,
                home.lon_deg
            );
        };
        let home_ground_m = grid.height_m(home_cell);
        Ok(Start {
            file,
            request,
            grid,
            expected,
            home_ground_m,
        })
    }

    /// The new mission from C, its warnings and closest zone said on stderr.
    fn plan_from(&self, at: VehicleAt, c: &CommitPoint) -> Result<Replanned, ReplanError> {
        let origin = Origin {
            file: &self.file,
            home: &self.expected[0],
            home_ground_m: self.home_ground_m,
        };
        let r = replan(
            origin,
            self.grid.clone(),
            at,
            c,
            &self.request,
            &Budget::unlimited(),
        )?;
        for w in &r.warnings {
            eprintln!("warning: {}", escape_control(w));
        }
        if let Some((zone, d)) = &r.closest_zone {
            eprintln!(
                "replan: {} items from the commit point; closest to a new zone: {d:.1} m from `{}`",
                r.items.len(),
                escape_control(zone)
            );
        }
        Ok(r)
    }
}

/// The one line said when the vehicle flies the verified new mission.
fn print_report(report: &ReplanReport) {
    let c = &report.commit;
    println!(
        "re-planned in flight: commit point ({:.7}, {:.7}) at {:.1} m AMSL, {:.0} m ahead \
         (stopping distance {:.0} m at {:.1} m/s); {} items uploaded, verified: {} items \
         read back match; upload attempts {}; the vehicle flies the new mission",
        c.position.lat_deg,
        c.position.lon_deg,
        c.alt_amsl_m,
        c.ahead_m,
        c.stopping_m,
        report.fix.speed_m_s,
        report.upload.items.len(),
        report.upload.verified.as_ref().map_or(0, |v| v.items),
        report.attempts
    );
}

/// Runs `antplan replan`.
pub fn run(args: ReplanArgs) -> anyhow::Result<ExitCode> {
    if !(args.wait_s.is_finite() && (0.0..=3600.0).contains(&args.wait_s)) {
        bail!("--wait-s {}: must be within 0..=3600", args.wait_s);
    }
    let Some(stop) = StopModel::with_latency(args.stop_latency_s) else {
        bail!(
            "--stop-latency-s {}: must be within 0..=60",
            args.stop_latency_s
        );
    };
    let start = Start::load(&args)?;
    let signing = args.link.signing()?;
    let opts = UploadOptions {
        transfer: args.link.transfer(),
        verify: true,
        home_item: antplan::link::HomeItem::Auto,
        rules: None,
    };
    let inputs = ReplanInputs {
        expected: &start.expected,
        grid: &start.grid,
        zones: &start.request.no_fly,
        margin_m: start.request.margin_for(&start.file),
        clearance_m: start.file.clearance_m,
        ceiling_m: start.file.max_altitude_m,
        stop,
        wait_for_room: Duration::from_secs_f64(args.wait_s),
    };
    let mut new_mission = None;
    let result = runtime()?.block_on(async {
        let (mut link, vehicle) = args.link.connect(&args.to, signing).await?;
        let answers = start.grid.clone();
        link.set_responder(Some(Box::new(move |msg| {
            terrain_server::answer(msg, &answers, terrain_server::OffGrid::Skip)
        })));
        eprintln!("vehicle: {} on {}", vehicle.describe(), args.to);
        let mut plan = |at, c: &_| {
            let r = start.plan_from(at, c)?;
            new_mission = Some(r.items.clone());
            Ok(NewMission::of(&r, start.home_ground_m))
        };
        let mut printed = 0;
        let mut show = |steps: &[StepRecord]| {
            for s in steps.iter().skip(printed) {
                eprintln!("replan: {} done in {:.2} s: {}", s.step, s.took_s, s.note);
            }
            printed = printed.max(steps.len());
        };
        Ok::<_, anyhow::Error>(
            replan_in_flight(&mut link, &vehicle, &inputs, &opts, &mut plan, &mut show).await,
        )
    })?;
    match result {
        Ok(report) => {
            if let (Some(path), Some(items)) = (&args.output, &new_mission) {
                let mut out = Vec::new();
                write_wpl(&mut out, items).context("writing the new mission")?;
                std::fs::write(path, out).with_context(|| path.display().to_string())?;
            }
            print_report(&report);
            Ok(ExitCode::SUCCESS)
        }
        Err(failed) => Err(anyhow::Error::new(JobFailed(format!(
            "re-plan of {} on {}: {failed} (steps done: {})",
            args.mission.display(),
            args.to,
            describe_steps(&failed.steps)
        )))),
    }
}
