//! `antplan plan`: plan one mission and print the result.

use std::path::PathBuf;
use std::process::ExitCode;

use antplan::escape::escape_control;
use antplan::mission::fence::FenceReport;
use antplan::mission::BuiltMission;
use antplan::planner::{Algorithm, Budget, PlanResult, Problem};
use anyhow::Context;
use serde::Serialize;

use super::load::{load_mission, LoadedMission};
use super::planner_args::PlannerArgs;

/// Plan a path for a mission file and print a summary, or one JSON object with `--json`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The mission file (missions/*.yaml).
    pub mission: PathBuf,
    #[command(flatten)]
    pub planner: PlannerArgs,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// The JSON of `antplan plan --json`.
#[derive(Debug, Serialize)]
struct PlanJson<'a> {
    mission: &'a str,
    algorithm: Algorithm,
    seed: u64,
    start: [usize; 2],
    goal: [usize; 2],
    cells: Vec<[usize; 2]>,
    length_m: f64,
    length_cells: f64,
    height_sd_m: f64,
    turns: usize,
    index: f64,
    best_iteration: usize,
    dead_ends: usize,
    elapsed_ms: f64,
    optimal_length_cells: f64,
    /// With a `fence:` block or rally points: their counts and the path's closest approach.
    #[serde(skip_serializing_if = "Option::is_none")]
    fence: Option<FenceReport>,
    /// The built mission's flight (None on a terrain without georeference, which cannot be
    /// built).
    flight: Option<FlightJson>,
    convergence: Vec<ConvergenceJson>,
}

/// The flight of the built mission in `plan --json`.
#[derive(Debug, Serialize)]
struct FlightJson {
    waypoints: usize,
    horizontal_m: f64,
    climb_m: f64,
    descent_m: f64,
    time_s: f64,
    takeoff_m: f64,
    max_altitude_amsl_m: f64,
    speeds: antplan::mission::flight_time::FlightSpeeds,
    legs: Vec<antplan::mission::flight_time::FlightLeg>,
}

impl FlightJson {
    fn of(b: &BuiltMission) -> Self {
        let f = &b.flight;
        FlightJson {
            waypoints: b.waypoints.len(),
            horizontal_m: f.horizontal_m,
            climb_m: f.climb_m,
            descent_m: f.descent_m,
            time_s: f.total_s,
            takeoff_m: f.takeoff_m,
            max_altitude_amsl_m: b
                .waypoints
                .iter()
                .map(|w| w.alt_amsl_m)
                .fold(f64::NEG_INFINITY, f64::max),
            speeds: f.speeds,
            legs: f.legs.clone(),
        }
    }
}

/// Builds the mission of a plan for `plan`'s report: `None` on a terrain without georeference (no
/// positions to build), the build's error otherwise (a mission that `export` would refuse).
fn built_for_report(m: &LoadedMission, plan: &PlanResult) -> anyhow::Result<Option<BuiltMission>> {
    if m.grid.georef().is_none() {
        return Ok(None);
    }
    build_mission(m, plan).map(Some)
}

#[derive(Debug, Serialize)]
struct ConvergenceJson {
    iteration: usize,
    best_length_cells: f64,
    best_index: f64,
    best_height_sd_m: f64,
    best_turns: usize,
}

/// The problem of `m` with its planner block, overridden by `planner` where given.
fn problem_of(m: &LoadedMission, planner: PlannerArgs) -> anyhow::Result<Problem<'_>> {
    m.prepared
        .problem(&planner.applied_to(&m.file.planner))
        .with_context(|| format!("{}", m.path.display()))
}

/// Plans `problem` of `m` within [`PLAN_TIME_LIMIT`].
fn plan_problem(m: &LoadedMission, problem: &Problem<'_>) -> anyhow::Result<PlanResult> {
    problem
        .plan(&Budget::time_limit(PLAN_TIME_LIMIT))
        .with_context(|| format!("{}", m.path.display()))
}

/// Plans `m` with its planner block, overridden by `planner` where given.
pub fn plan_mission(m: &LoadedMission, planner: PlannerArgs) -> anyhow::Result<PlanResult> {
    plan_problem(m, &problem_of(m, planner)?)
}

/// How long one plan of the command line may take: the paper's colonies walk the whole grid, and
/// on a DEM tile they would run for hours; past this the command fails and says how far it got.
pub const PLAN_TIME_LIMIT: std::time::Duration = std::time::Duration::from_secs(600);

/// Builds the mission of `m` from a path planned for it (items validated as an upload would).
pub fn build_mission(m: &LoadedMission, plan: &PlanResult) -> anyhow::Result<BuiltMission> {
    m.prepared
        .build(plan, &m.file)
        .with_context(|| m.path.display().to_string())
}

/// Plans and builds `m`: what `export` and `upload` send.
pub fn plan_and_build(
    m: &LoadedMission,
    planner: PlannerArgs,
) -> anyhow::Result<(PlanResult, BuiltMission)> {
    let plan = plan_mission(m, planner)?;
    let built = build_mission(m, &plan)?;
    Ok((plan, built))
}

/// Runs `antplan plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<ExitCode> {
    let m = load_mission(&args.mission)?;
    let problem = problem_of(&m, args.planner)?;
    let r = plan_problem(&m, &problem)?;
    // The plan's own search when it ran A* (the A* plan, the corridor's guide), else one search.
    let optimal = problem.optimal_length_cells();
    let built = built_for_report(&m, &r)?;
    // The fence is checked against the built mission's legs (a conflict fails in the build, as in
    // export).
    let fence = built.as_ref().and_then(|b| m.prepared.fence_report(b));
    if args.json {
        let j = PlanJson {
            mission: &m.name,
            algorithm: r.algorithm,
            seed: r.seed,
            start: [m.start.row, m.start.col],
            goal: [m.goal.row, m.goal.col],
            cells: r.cells.iter().map(|c| [c.row, c.col]).collect(),
            length_m: r.length_m,
            length_cells: r.length_cells,
            height_sd_m: r.height_sd_m,
            turns: r.turns,
            index: r.index,
            best_iteration: r.best_iteration,
            dead_ends: r.dead_ends,
            elapsed_ms: r.elapsed.as_secs_f64() * 1e3,
            optimal_length_cells: optimal,
            fence,
            flight: built.as_ref().map(FlightJson::of),
            convergence: r
                .convergence
                .iter()
                .map(|s| ConvergenceJson {
                    iteration: s.iteration,
                    best_length_cells: s.best_length_cells,
                    best_index: s.best_index,
                    best_height_sd_m: s.best_height_sd_m,
                    best_turns: s.best_turns,
                })
                .collect(),
        };
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(ExitCode::SUCCESS);
    }
    let g = &m.grid;
    println!(
        "mission    {} ({}×{} cells, {} obstacles)",
        escape_control(&m.name),
        g.rows(),
        g.cols(),
        g.blocked_count()
    );
    println!("algorithm  {} (seed {})", r.algorithm, r.seed);
    println!("start      {}  goal {}", m.start, m.goal);
    println!(
        "length     {:.2} cells = {:.1} m (A* optimum {:.2} cells, {:+.2} %)",
        r.length_cells,
        r.length_m,
        optimal,
        ((r.length_cells / optimal - 1.0) * 100.0).max(0.0)
    );
    if let Some(b) = &built {
        println!("flight     {}", b.flight.summary());
    }
    println!("height SD  {:.3} m", r.height_sd_m);
    println!("turns      {}", r.turns);
    println!("index S    {:.3}", r.index);
    if r.algorithm != Algorithm::Astar {
        let run = r.convergence.len();
        let cfg = &m.file.planner;
        // Iteration 0 is the path refined starts from, before any ant walks.
        let start = if r.best_iteration == 0 {
            "the starting path; "
        } else {
            ""
        };
        if run < cfg.iterations {
            println!(
                "best at    iteration {} of {run} run ({start}stopped: no better path for {} iterations; {} configured)",
                r.best_iteration,
                run - r.best_iteration,
                cfg.iterations
            );
        } else if r.best_iteration == 0 {
            println!("best at    iteration 0 of {run} (the starting path)");
        } else {
            println!("best at    iteration {} of {run}", r.best_iteration);
        }
        println!("dead ends  {} (ants stepped back)", r.dead_ends);
    }
    println!("elapsed    {:.2} ms", r.elapsed.as_secs_f64() * 1e3);
    println!("cells      {}", r.cells.len());
    if let Some(f) = &fence {
        println!(
            "{}",
            escape_control(&f.summary().replacen("fence ", "fence      ", 1))
        );
    }
    Ok(ExitCode::SUCCESS)
}
