//! `antplan export`: plan a mission and write it for a dry run (no network): QGC WPL 110, QGroundControl
//! `.plan`, GeoJSON or CSV, to a file or standard output. A summary and the warnings go to stderr.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use antplan::escape::escape_control;
use antplan::mission::export::{self, Extras, Format};
use antplan::mission::fence::FenceReport;
use antplan::mission::BuiltMission;
use antplan::planner::PlanResult;
use anyhow::{bail, Context};

use super::autopilot_args::AutopilotArgs;
use super::load::load_mission;
use super::plan::plan_and_build;
use super::planner_args::PlannerArgs;
use super::JobFailed;

/// Plan a mission and write its items for a dry run or another ground station.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Items: seq 0 home (the start), NAV_TAKEOFF, DO_CHANGE_SPEED (when cruise_speed_m_s is set), a NAV_WAYPOINT \
per turning point, then NAV_LAND at the goal or NAV_RETURN_TO_LAUNCH (finish: land | rtl). Every point of \
every leg is at least clearance_m above the highest terrain within half a cell of it.

With a `fence:` block or `rally:` points the .plan carries them (geoFence, rallyPoints), GeoJSON has a polygon per fence zone and no-fly zone and a point per rally point, and `--format wpl -o X.waypoints` also writes X.fence.txt and X.rally.txt (QGC WPL 110 fence and rally items, which MAVProxy's `fence load` and `rally load` read).

With --autopilot px4 the mission is checked by the rules `upload` applies to a PX4 (see `antplan \
check --help`), with PX4's default parameters or those of --param; what a PX4 would refuse, store but \
not use or fly other than planned fails the export (exit status 1), and nothing is written; a .plan \
written for PX4 says firmwareType 12 (MAV_AUTOPILOT_PX4), so that QGroundControl opens it for PX4.

Examples:
  antplan export missions/paper-30x30.yaml -o paper.waypoints
  antplan export missions/paper-30x30.yaml --autopilot px4 --param NAV_MC_ALT_RAD=8 -o paper.plan
  antplan export missions/paper-30x30.yaml --format geojson --algorithm astar > paper.geojson")]
pub struct ExportArgs {
    /// The mission file (missions/*.yaml).
    pub mission: PathBuf,
    /// Output format: wpl (QGC WPL 110 .waypoints: Mission Planner, MAVProxy, QGroundControl), plan
    /// (QGroundControl .plan), geojson (3-D path and items), csv (items with terrain and clearance).
    /// Default: from the extension of --output.
    #[arg(long, short = 'f', value_name = "FORMAT")]
    pub format: Option<String>,
    /// Write to FILE (replaced whole, never left half-written) instead of standard output.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub planner: PlannerArgs,
    /// Print no summary or warnings on standard error.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    #[command(flatten)]
    pub autopilot: AutopilotArgs,
}

fn choose_format(format: Option<&str>, output: Option<&Path>) -> anyhow::Result<Format> {
    if let Some(f) = format {
        return f.parse::<Format>().map_err(anyhow::Error::msg);
    }
    let ext = output.and_then(|p| p.extension()).and_then(|e| e.to_str());
    match (output, ext.and_then(Format::from_extension)) {
        (_, Some(f)) => Ok(f),
        (Some(p), None) => bail!(
            "{}: cannot tell the format from the extension: give --format wpl, plan, geojson or csv",
            p.display()
        ),
        (None, None) => bail!("give --format wpl, plan, geojson or csv (or --output FILE with one of their extensions)"),
    }
}

/// Writes `bytes` to `path` whole or not at all ([`antplan::files::write_atomic`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    antplan::files::write_atomic(path, bytes)
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// `X.waypoints` → `X.fence.txt` (`kind` = `fence` or `rally`).
pub fn side_file(path: &Path, kind: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mission".into());
    path.with_file_name(format!("{stem}.{kind}.txt"))
}

fn summary(
    name: &str,
    plan: &PlanResult,
    b: &BuiltMission,
    fence: Option<&FenceReport>,
    format: Format,
    dest: &str,
) -> String {
    // The height band (max_agl_m) cuts legs into more waypoints after smoothing: say so, or the
    // item count would not add up.
    let band = match (
        b.waypoints.len().saturating_sub(b.counts.smoothed),
        b.max_agl_m,
    ) {
        (0, _) => String::new(),
        (n, Some(_)) => format!(" (+{n} where the height band follows the terrain)"),
        (n, None) => format!(" (+{n} where the profile changes gradient inside a leg)"),
    };
    let mut s = format!(
        "{name}: {} path of {} cells → {} turning points → {} waypoints{band}; {} items",
        plan.algorithm,
        b.counts.cells,
        b.counts.turning_points,
        b.counts.smoothed,
        b.items.len()
    );
    if let Some(l) = b.lowest_leg() {
        s.push_str(&format!(
            "; lowest clearance {:.1} m on leg {} (seq {} → seq {}) over {} (terrain {:.1} m)",
            (l.min_clearance_m * 10.0 + 1e-6).floor() / 10.0,
            l.leg,
            l.from_seq,
            l.to_seq,
            l.worst_cell,
            l.worst_terrain_m
        ));
    }
    s.push_str(&format!("; flight {}", b.flight.summary()));
    if let Some(f) = fence {
        s.push_str(&format!("; {}", f.summary()));
    }
    s.push_str(&format!("; wrote {format} to {dest}"));
    s
}

/// Runs `antplan export`.
pub fn run(args: ExportArgs) -> anyhow::Result<ExitCode> {
    let format = choose_format(args.format.as_deref(), args.output.as_deref())?;
    args.autopilot.validate()?;
    let m = load_mission(&args.mission)?;
    let (plan, built) = plan_and_build(&m, args.planner)?;
    let autopilot = args
        .autopilot
        .check(&built.items, m.prepared.fence.as_ref())?;
    if let Some(a) = autopilot.as_ref().filter(|a| !a.refusals.is_empty()) {
        return Err(JobFailed(format!(
            "{}: {}; nothing was written",
            args.mission.display(),
            a.summary()
        ))
        .into());
    }
    let fence_report = m.prepared.fence_report(&built);
    let extras = Extras {
        fence: m.prepared.fence.as_ref(),
        no_fly: &m.file.no_fly,
        firmware_type: args.autopilot.firmware_type(),
    };
    let mut bytes = Vec::new();
    export::write_with(format, &built, &extras, &mut bytes).context("formatting the mission")?;
    let mut also = Vec::new();
    let dest = match &args.output {
        Some(path) => {
            write_atomically(path, &bytes)?;
            if let (Format::Wpl, Some(f)) = (format, &m.prepared.fence) {
                // WPL has no fence section: MAVProxy's fence and rally files beside it.
                if !f.zones.is_empty() || f.return_point.is_some() {
                    let mut b = Vec::new();
                    export::write_fence_wpl(&mut b, f).context("formatting the fence")?;
                    let p = side_file(path, "fence");
                    write_atomically(&p, &b)?;
                    also.push(format!("fence to {}", p.display()));
                }
                if !f.rally.is_empty() {
                    let mut b = Vec::new();
                    export::write_rally_wpl(&mut b, f).context("formatting the rally points")?;
                    let p = side_file(path, "rally");
                    write_atomically(&p, &b)?;
                    also.push(format!("rally points to {}", p.display()));
                }
            }
            path.display().to_string()
        }
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(&bytes)
                .and_then(|()| out.flush())
                .context("cannot write to standard output")?;
            "standard output".to_string()
        }
    };
    if !args.quiet {
        let mut line = summary(&m.name, &plan, &built, fence_report.as_ref(), format, &dest);
        if !also.is_empty() {
            line.push_str(&format!(", {}", also.join(", ")));
        }
        if let Some(a) = &autopilot {
            line.push_str(&format!("; {}", a.summary()));
        }
        if format == Format::Wpl && args.output.is_none() && m.prepared.fence.is_some() {
            line.push_str(" (the fence and rally files need --output)");
        }
        eprintln!("{}", escape_control(&line));
        for w in &built.warnings {
            eprintln!("warning: {}", escape_control(w));
        }
    }
    Ok(ExitCode::SUCCESS)
}
