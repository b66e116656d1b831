//! `antplan check`: the clearance of a `.waypoints` or `.plan` file, ours or another tool's, over a
//! terrain, leg by leg. Exit status 1 when a leg is too low or passes an obstacle, 2 for bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use antplan::mission::check::{check_items, CheckReport};
use antplan::mission::MAX_CLEARANCE_M;
use anyhow::{bail, Context};
use serde::Serialize;

use super::terrain_file::load_terrain_file;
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

Exit status: 0 all legs clear, 1 a leg below --clearance or within half a cell of an obstacle, 2 bad input.")]
pub struct CheckArgs {
    /// The mission to check: a QGC WPL 110 .waypoints or a QGroundControl .plan file, from any tool.
    pub file: PathBuf,
    /// The terrain to check against: a terrain YAML or a DEM file (.asc, .hgt, .tif).
    #[arg(long, value_name = "TERRAIN")]
    pub terrain: PathBuf,
    /// Minimum clearance in metres above the highest terrain within half a cell of every leg.
    #[arg(long, value_name = "M", default_value_t = DEFAULT_CLEARANCE_M)]
    pub clearance: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct CheckJson<'a> {
    file: String,
    terrain: String,
    passed: bool,
    legs_too_low: usize,
    legs_over_obstacles: usize,
    lowest_clearance_m: Option<f64>,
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

fn table(r: &CheckReport) -> String {
    let mut s = String::from(
        "leg   from → to     alt from → to (m AMSL)   lowest clearance  over cell         terrain (m)\n",
    );
    for l in &r.legs {
        let flag =
            if l.min_clearance_m < r.clearance_m - antplan::mission::check::CLEARANCE_TOLERANCE_M {
                "  TOO LOW"
            } else if !l.obstacle_cells.is_empty() {
                "  OBSTACLE"
            } else {
                ""
            };
        s.push_str(&format!(
            "{:>3}  {:>5} → {:<5}  {:>9.1} → {:<9.1}      {:>9.1} m      {:<16}  {:>9.1}{flag}\n",
            l.leg,
            l.from_seq,
            l.to_seq,
            l.from_alt_amsl_m,
            l.to_alt_amsl_m,
            down(l.min_clearance_m),
            format!("{}", l.worst_cell),
            l.worst_terrain_m
        ));
    }
    s
}

/// Runs `antplan check`.
pub fn run(args: CheckArgs) -> anyhow::Result<ExitCode> {
    if !(args.clearance >= 0.0 && args.clearance <= MAX_CLEARANCE_M) {
        bail!(
            "--clearance {}: must be within 0 ..= {MAX_CLEARANCE_M} m",
            args.clearance
        );
    }
    let path = &args.file;
    let items = super::load::read_mission_items(path)?;
    let grid = load_terrain_file(&args.terrain)
        .with_context(|| format!("{}: terrain", args.terrain.display()))?;
    let report = check_items(&grid, &items, args.clearance)
        .with_context(|| format!("{} over {}", path.display(), args.terrain.display()))?;

    let too_low: Vec<_> = report.too_low().collect();
    let obstacles: Vec<_> = report.over_obstacles().collect();
    let lowest = report.lowest();
    if args.json {
        let doc = CheckJson {
            file: path.display().to_string(),
            terrain: args.terrain.display().to_string(),
            passed: report.passed(),
            legs_too_low: too_low.len(),
            legs_over_obstacles: obstacles.len(),
            lowest_clearance_m: lowest.map(|l| l.min_clearance_m),
            report: &report,
        };
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "{}: {} items over {} ({}×{} cells), clearance {} m",
            path.display(),
            items.len(),
            args.terrain.display(),
            grid.rows(),
            grid.cols(),
            args.clearance
        );
        if report.legs.is_empty() {
            println!("no legs: the mission never flies from one position to another");
        } else {
            print!("{}", table(&report));
        }
        if let Some(l) = lowest {
            println!(
                "lowest clearance {:.1} m on leg {} (seq {} → seq {}) over {}; {} of {} legs below {} m",
                down(l.min_clearance_m),
                l.leg,
                l.from_seq,
                l.to_seq,
                l.worst_cell,
                too_low.len(),
                report.legs.len(),
                args.clearance
            );
        }
        for n in &report.notes {
            println!("note: {n}");
        }
    }
    if !too_low.is_empty() || !obstacles.is_empty() {
        let mut parts: Vec<String> = too_low
            .iter()
            .take(5)
            .map(|l| {
                format!(
                    "leg {} (seq {} → seq {}) {:.1} m",
                    l.leg,
                    l.from_seq,
                    l.to_seq,
                    down(l.min_clearance_m)
                )
            })
            .collect();
        if too_low.len() > 5 {
            parts.push(format!("and {} more", too_low.len() - 5));
        }
        let mut msg = String::new();
        if !too_low.is_empty() {
            msg = format!(
                "{} leg(s) below {} m clearance: {}",
                too_low.len(),
                args.clearance,
                parts.join(", ")
            );
        }
        if !obstacles.is_empty() {
            let o = obstacles
                .iter()
                .take(5)
                .map(|l| format!("leg {} (seq {} → seq {})", l.leg, l.from_seq, l.to_seq))
                .collect::<Vec<_>>()
                .join(", ");
            if !msg.is_empty() {
                msg.push_str("; ");
            }
            msg.push_str(&format!(
                "{} leg(s) within half a cell of an obstacle: {o}",
                obstacles.len()
            ));
        }
        return Err(JobFailed(format!("{}: {msg}", path.display())).into());
    }
    Ok(ExitCode::SUCCESS)
}
