//! `antplan check`: the clearance of a `.waypoints` or `.plan` file, ours or another tool's, over a
//! terrain, leg by leg. Exit status 1 when a leg is too low or passes an obstacle, 2 for bad input.

use antplan::mission::area::items_area;
use antplan::mission::DEFAULT_TERRAIN_MARGIN_M;
use std::path::PathBuf;
use std::process::ExitCode;

use antplan::escape::{escape_control, escape_lines};
use antplan::mission::check::{check_items, CheckReport, LegCheck};
use antplan::mission::fence::{check::describe, FencePlan, FenceReport};
use antplan::mission::import::{home_of, FileKind};
use antplan::mission::MissionItem;
use antplan::mission::{MAX_CLEARANCE_M, MAX_FENCE_MARGIN_M};
use antplan::terrain::Grid;
use anyhow::{bail, Context};
use serde::Serialize;

use super::autopilot_args::{AutopilotArgs, AutopilotFindings};
use super::terrain_file::load_terrain_for;
use super::JobFailed;

/// The default of `--clearance`: the mission files' default `clearance_m`.
pub const DEFAULT_CLEARANCE_M: f64 = 30.0;

/// Check a .waypoints (QGC WPL 110) or .plan file's clearance over every leg against a terrain.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Each leg is sampled over every terrain cell within half a cell of it, with the altitude changing linearly \
between its ends. Seq 0 is home; relative altitudes are resolved against the terrain at home, \
terrain-relative ones against the terrain at the item. NAV_LAND flies to its spot at the current altitude; \
for NAV_RETURN_TO_LAUNCH the altitude a straight return needs is reported.

Items are validated as `upload` validates them (frames, commands, coordinates): what cannot be \
uploaded is not checked.

Fence: with --fence FENCE.plan, or when FILE is a .plan with a geoFence or rallyPoints of its own, home \
and every leg must be inside every inclusion zone and outside every exclusion zone by --fence-margin \
(ArduPilot FENCE_MARGIN), and every rally point inside the fence by the margin, on the terrain and at \
least --clearance above its cell and the eight around it (its altitude is above home).

With --autopilot px4: also what a PX4 would refuse (terrain-relative frames, LOITER_TURNS, \
SPLINE_WAYPOINT, CONDITION_YAW, DO_SET_SERVO), store but not use (a fence that does not contain home, \
more than 64 fence items or 32 rally points, home or a leg within 2 × NAV_ACC_RAD of an inclusion \
edge) or fly other than planned (legs steeper than MPC_Z_V_AUTO_UP/DN at MPC_XY_CRUISE or the file's \
DO_CHANGE_SPEED, waypoints of a radius below 10 m with NAV_MC_ALT_RAD below 4 m), with PX4's default \
parameters or those given, e.g. --param NAV_MC_ALT_RAD=8: `upload` applies the same rules with the \
parameters it reads from the vehicle.

Exit status: 0 all legs clear, 1 a leg below --clearance, above --max-agl, within half a cell of an \
obstacle, in conflict with the fence or refused by --autopilot, 2 bad input.")]
pub struct CheckArgs {
    /// The mission to check: a QGC WPL 110 .waypoints or a QGroundControl .plan file, from any tool.
    pub file: PathBuf,
    /// The terrain to check against: a terrain YAML or a DEM file (.asc, .hgt, .tif).
    #[arg(long, value_name = "TERRAIN")]
    pub terrain: PathBuf,
    /// Minimum clearance in metres above the highest terrain within half a cell of every leg.
    #[arg(long, value_name = "M", default_value_t = DEFAULT_CLEARANCE_M)]
    pub clearance: f64,
    /// Also fail (exit 1) when any point of a leg is more than M metres above the ground directly
    /// below it (e.g. 120 for the EU open category, 121.9 for the FAA's 400 ft).
    #[arg(long, value_name = "M")]
    pub max_agl: Option<f64>,
    /// Check against the geofence and rally points of this QGroundControl .plan (its geoFence and
    /// rallyPoints), or the fence items of this QGC WPL 110 fence file (MAVProxy's `fence save`,
    /// antplan's X.fence.txt), instead of FILE's own.
    #[arg(long, value_name = "FENCE.plan")]
    pub fence: Option<PathBuf>,
    /// The fence margin in metres (ArduPilot FENCE_MARGIN; a .plan does not hold it).
    #[arg(long, value_name = "M", default_value_t = 2.0)]
    pub fence_margin: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub autopilot: AutopilotArgs,
}

#[derive(Serialize)]
struct CheckJson<'a> {
    file: String,
    terrain: String,
    passed: bool,
    legs_too_low: usize,
    legs_over_obstacles: usize,
    legs_too_high: usize,
    lowest_clearance_m: Option<f64>,
    highest_agl_m: Option<f64>,
    fence_violations: usize,
    fence: Option<&'a FenceReport>,
    /// `--autopilot`: what it would do with the file (a line), and each refusal.
    #[serde(skip_serializing_if = "Option::is_none")]
    autopilot: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    autopilot_refusals: Option<Vec<String>>,
    report: &'a CheckReport,
}

/// A clearance for display, rounded down to the decimetre so that it never looks better than it is.
fn down(x: f64) -> f64 {
    let d = (x * 10.0 + 1e-6).floor() / 10.0;
    if d == 0.0 {
        0.0
    } else {
        d
    }
}

/// A height above ground for display, rounded up to the decimetre (never looks lower than it is).
fn up(x: f64) -> f64 {
    -down(-x)
}

fn table(r: &CheckReport, max_agl: Option<f64>) -> String {
    let mut s = String::from(
        "leg   from → to     alt from → to (m AMSL)   lowest clearance  over cell         terrain (m)  highest AGL\n",
    );
    for l in &r.legs {
        let flag = if l.is_too_low(r.clearance_m) {
            "  TOO LOW"
        } else if !l.obstacle_cells.is_empty() {
            "  OBSTACLE"
        } else if max_agl.is_some_and(|m| l.is_too_high(m)) {
            "  TOO HIGH"
        } else {
            ""
        };
        s.push_str(&format!(
            "{:>3}  {:>5} → {:<5}  {:>9.1} → {:<9.1}      {:>9.1} m      {:<16}  {:>9.1}  {:>9.1} m{flag}\n",
            l.leg,
            l.from_seq,
            l.to_seq,
            l.from_alt_amsl_m,
            l.to_alt_amsl_m,
            down(l.min_clearance_m),
            format!("{}", l.worst_cell),
            l.worst_terrain_m,
            up(l.max_agl_m)
        ));
    }
    s
}

/// The first five of `legs` with a figure in metres each, and how many more.
fn leg_list(legs: &[&LegCheck], metres: impl Fn(&LegCheck) -> f64) -> String {
    let mut parts: Vec<String> = legs
        .iter()
        .take(5)
        .map(|l| {
            format!(
                "leg {} (seq {} → seq {}) {:.1} m",
                l.leg,
                l.from_seq,
                l.to_seq,
                metres(l)
            )
        })
        .collect();
    if legs.len() > 5 {
        parts.push(format!("and {} more", legs.len() - 5));
    }
    parts.join(", ")
}

/// The flag ranges `antplan check` takes.
fn check_flags(args: &CheckArgs) -> anyhow::Result<()> {
    if !(args.clearance >= 0.0 && args.clearance <= MAX_CLEARANCE_M) {
        bail!(
            "--clearance {}: must be within 0 ..= {MAX_CLEARANCE_M} m",
            args.clearance
        );
    }
    if let Some(m) = args.max_agl {
        if !(m > 0.0 && m <= 10_000.0) {
            bail!("--max-agl {m}: must be within 0 < M ≤ 10000 m");
        }
    }
    if !(args.fence_margin >= 0.0 && args.fence_margin <= MAX_FENCE_MARGIN_M) {
        bail!(
            "--fence-margin {}: must be within 0 ..= {MAX_FENCE_MARGIN_M} m",
            args.fence_margin
        );
    }
    args.autopilot.validate()
}

/// The fence to check against: `--fence`, else the file's own when it is a `.plan`.
fn fence_to_check(args: &CheckArgs) -> anyhow::Result<Option<FencePlan>> {
    let path = &args.file;
    if let Some(f) = &args.fence {
        let fence = super::load::read_fence_file(f, args.fence_margin)?.with_context(|| {
            format!(
                "{}: --fence: the file has no geoFence or rallyPoints",
                f.display()
            )
        })?;
        return Ok(Some(fence));
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let head = std::fs::read(path).unwrap_or_default();
    let head = String::from_utf8_lossy(&head[..head.len().min(64)]).into_owned();
    if FileKind::detect(&name.unwrap_or_default(), &head) == Some(FileKind::Plan) {
        Ok(super::load::read_plan_fence(path, args.fence_margin)?)
    } else {
        Ok(None)
    }
}

/// Home and every leg against the fence (rally altitudes left out when home's ground is unknown).
fn check_fence(
    fence: &FencePlan,
    grid: &Grid,
    items: &[MissionItem],
    report: &CheckReport,
    clearance_m: f64,
) -> FenceReport {
    let home = home_of(items).map(|h| {
        let ground = report.items.first().and_then(|i| i.terrain_m);
        (h, ground)
    });
    let legs = antplan::mission::fence::check::legs_of(&report.items, &report.legs);
    let mut r = fence.check_path(
        grid,
        home.map(|(h, g)| (h, g.unwrap_or(f64::NAN))),
        &legs,
        clearance_m,
    );
    if home.is_some_and(|(_, g)| g.is_none()) {
        // Without home's ground the rally altitudes cannot be resolved: leave them out.
        r.violations.retain(|v| !v.reason.contains("above home"));
    }
    r
}

/// What the check found, leg by leg.
struct Findings<'r> {
    report: &'r CheckReport,
    fence: Option<FenceReport>,
    autopilot: Option<AutopilotFindings>,
    too_low: Vec<&'r LegCheck>,
    obstacles: Vec<&'r LegCheck>,
    too_high: Vec<&'r LegCheck>,
}

impl<'r> Findings<'r> {
    fn new(
        report: &'r CheckReport,
        fence: Option<FenceReport>,
        autopilot: Option<AutopilotFindings>,
        max_agl: Option<f64>,
    ) -> Self {
        Findings {
            report,
            fence,
            autopilot,
            too_low: report.too_low().collect(),
            obstacles: report.over_obstacles().collect(),
            too_high: max_agl
                .map(|m| report.too_high(m).collect())
                .unwrap_or_default(),
        }
    }

    fn fence_violations(&self) -> usize {
        self.fence.as_ref().map_or(0, |r| r.violations.len())
    }

    fn passed(&self) -> bool {
        self.too_low.is_empty()
            && self.obstacles.is_empty()
            && self.too_high.is_empty()
            && self.fence_violations() == 0
            && self.autopilot_refusals() == 0
    }

    fn autopilot_refusals(&self) -> usize {
        self.autopilot.as_ref().map_or(0, |a| a.refusals.len())
    }

    /// The JSON document of `--json`.
    fn json(&self, args: &CheckArgs) -> CheckJson<'_> {
        CheckJson {
            file: args.file.display().to_string(),
            terrain: args.terrain.display().to_string(),
            passed: self.report.passed()
                && self.fence_violations() == 0
                && self.autopilot_refusals() == 0,
            legs_too_low: self.too_low.len(),
            legs_over_obstacles: self.obstacles.len(),
            legs_too_high: self.too_high.len(),
            lowest_clearance_m: self.report.lowest().map(|l| l.min_clearance_m),
            highest_agl_m: self.report.highest().map(|l| l.max_agl_m),
            fence_violations: self.fence_violations(),
            fence: self.fence.as_ref(),
            autopilot: self.autopilot.as_ref().map(AutopilotFindings::summary),
            autopilot_refusals: self
                .autopilot
                .as_ref()
                .map(|a| a.refusals.iter().map(ToString::to_string).collect()),
            report: self.report,
        }
    }

    /// The table and its summary lines.
    fn print(&self, args: &CheckArgs, items: usize, grid: &Grid) {
        let report = self.report;
        println!(
            "{}: {} items over {} ({}×{} cells), clearance {} m",
            escape_control(&args.file.display().to_string()),
            items,
            escape_control(&args.terrain.display().to_string()),
            grid.rows(),
            grid.cols(),
            args.clearance
        );
        if report.legs.is_empty() {
            println!("no legs: the mission never flies from one position to another");
        } else {
            print!("{}", escape_lines(&table(report, args.max_agl)));
        }
        if let Some(l) = report.lowest() {
            println!(
                "lowest clearance {:.1} m on leg {} (seq {} → seq {}) over {}; {} of {} legs below {} m",
                down(l.min_clearance_m),
                l.leg,
                l.from_seq,
                l.to_seq,
                l.worst_cell,
                self.too_low.len(),
                report.legs.len(),
                args.clearance
            );
        }
        if let Some(h) = report.highest() {
            println!(
                "highest above ground {:.1} m on leg {} (seq {} → seq {}) over {}{}",
                up(h.max_agl_m),
                h.leg,
                h.from_seq,
                h.to_seq,
                h.max_agl_cell,
                args.max_agl.map_or(String::new(), |m| format!(
                    "; {} of {} legs above {m} m",
                    self.too_high.len(),
                    report.legs.len()
                ))
            );
        }
        if let Some(f) = &self.fence {
            println!("{}", escape_control(&f.summary()));
            for v in &f.violations {
                println!("FENCE: {}", escape_control(&v.to_string()));
            }
        }
        if let Some(a) = &self.autopilot {
            println!("{}", escape_control(&a.summary()));
        }
        for n in &report.notes {
            println!("note: {}", escape_control(n));
        }
    }

    /// Why the check failed, each kind of finding with its first legs.
    fn failure(&self, args: &CheckArgs) -> String {
        let mut parts = Vec::new();
        if !self.too_low.is_empty() {
            parts.push(format!(
                "{} leg(s) below {} m clearance: {}",
                self.too_low.len(),
                args.clearance,
                leg_list(&self.too_low, |l| down(l.min_clearance_m))
            ));
        }
        if !self.obstacles.is_empty() {
            let o = self
                .obstacles
                .iter()
                .take(5)
                .map(|l| format!("leg {} (seq {} → seq {})", l.leg, l.from_seq, l.to_seq))
                .collect::<Vec<_>>()
                .join(", ");
            parts.push(format!(
                "{} leg(s) within half a cell of an obstacle: {o}",
                self.obstacles.len()
            ));
        }
        if let (false, Some(m)) = (self.too_high.is_empty(), args.max_agl) {
            let o = leg_list(&self.too_high, |l| up(l.max_agl_m));
            parts.push(format!(
                "{} leg(s) above {m} m over the ground: {o}",
                self.too_high.len()
            ));
        }
        if let Some(f) = self.fence.as_ref().filter(|f| !f.violations.is_empty()) {
            parts.push(describe(&f.violations));
        }
        if let Some(a) = self.autopilot.as_ref().filter(|a| !a.refusals.is_empty()) {
            parts.push(a.summary());
        }
        format!("{}: {}", args.file.display(), parts.join("; "))
    }
}

/// Runs `antplan check`.
pub fn run(args: CheckArgs) -> anyhow::Result<ExitCode> {
    check_flags(&args)?;
    let path = &args.file;
    let items = super::load::read_mission_items(path)?;
    let fence = fence_to_check(&args)?;
    // A tile set is read around the file's positions.
    let area = items_area(&items, DEFAULT_TERRAIN_MARGIN_M);
    let grid = load_terrain_for(&args.terrain, area.as_ref())
        .with_context(|| format!("{}: terrain", args.terrain.display()))?;
    let report = check_items(&grid, &items, args.clearance)
        .with_context(|| format!("{} over {}", path.display(), args.terrain.display()))?;
    let fence_report = fence
        .as_ref()
        .map(|f| check_fence(f, &grid, &items, &report, args.clearance));
    let autopilot = args.autopilot.check(&items, fence.as_ref())?;
    let findings = Findings::new(&report, fence_report, autopilot, args.max_agl);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&findings.json(&args))?);
    } else {
        findings.print(&args, items.len(), &grid);
    }
    if !findings.passed() {
        return Err(JobFailed(findings.failure(&args)).into());
    }
    Ok(ExitCode::SUCCESS)
}
