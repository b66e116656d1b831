//! `antplan bench`: many seeded runs of each algorithm on one mission, in the layout of the paper's
//! Tables 2 and 3, next to the A* optimum.

use std::path::PathBuf;
use std::process::ExitCode;

use antplan::planner::trials::TrialSummary;
use antplan::planner::{Algorithm, Budget};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::load::load_mission;
use super::plan::PLAN_TIME_LIMIT;

/// Run planners with seeds 1..=runs on all cores and compare them with the A* optimum.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// The mission file (missions/*.yaml).
    pub mission: PathBuf,
    /// Number of runs per algorithm (seeds 1..=runs).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub runs: u64,
    /// Comma-separated algorithms to compare (refined, improved, baseline, astar).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "refined,improved,baseline"
    )]
    pub algorithms: Vec<Algorithm>,
    /// Threads that run trials side by side (default: every core). Times are wall time per run, so
    /// with more than one thread each run shares the machine with the others: `--threads 1` gives
    /// one-core figures.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write the paper's convergence charts (Figures 6-9, 11-14) into DIR: length, height_sd,
    /// turns and index, each .png and .svg (mean over the runs, band from min to max).
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct BenchJson<'a> {
    mission: &'a str,
    runs: u64,
    ants: usize,
    iterations: usize,
    /// Trials run side by side; `mean_ms` is wall time per run under that load.
    threads: usize,
    optimal_length_cells: f64,
    algorithms: &'a [TrialSummary],
}

/// Runs `antplan bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let m = load_mission(&args.mission)?;
    let problem = m
        .prepared
        .problem(&m.file.planner)
        .with_context(|| format!("{}", args.mission.display()))?;
    let optimal = problem.optimal_length_cells();
    let total = args.runs * args.algorithms.len() as u64;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{spinner} {bar:40} {pos}/{len} runs  {elapsed} ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let threads = args
        .threads
        .map_or_else(rayon::current_num_threads, |t| t as usize);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the trial threads")?;
    // The first run to finish gives an estimate of the whole; said when it is long.
    let started = std::time::Instant::now();
    let first = std::sync::Once::new();
    let progress = || {
        first.call_once(|| {
            let each = started.elapsed().as_secs_f64();
            let all = each * total as f64 / threads.min(total as usize) as f64;
            if all > 10.0 {
                bar.suspend(|| {
                    eprintln!(
                        "the first run took {each:.1} s: all {total} runs will take about {all:.0} s \
                         on {threads} threads (each run stops at {} s)",
                        PLAN_TIME_LIMIT.as_secs()
                    )
                });
            }
        });
        bar.inc(1)
    };
    let summaries = pool
        .install(|| {
            problem.trials(&args.algorithms, args.runs as usize, &progress, &|| {
                Budget::time_limit(PLAN_TIME_LIMIT)
            })
        })
        .with_context(|| format!("{}", args.mission.display()))?;
    bar.finish_and_clear();
    if let Some(dir) = &args.plot {
        super::render::write_bench_plots(dir, &m.name, &summaries)?;
    }
    if args.json {
        let j = BenchJson {
            mission: &m.name,
            runs: args.runs,
            ants: m.file.planner.ants,
            iterations: m.file.planner.iterations,
            threads,
            optimal_length_cells: optimal,
            algorithms: &summaries,
        };
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(ExitCode::SUCCESS);
    }
    print!(
        "{}",
        antplan::escape::escape_lines(&table(&m.name, args.runs, threads, optimal, &summaries))
    );
    Ok(ExitCode::SUCCESS)
}

/// The table of Tables 2-3, one column per algorithm.
fn table(mission: &str, runs: u64, threads: usize, optimal: f64, s: &[TrialSummary]) -> String {
    let load = if threads == 1 {
        "one thread".to_string()
    } else {
        format!("{threads} runs side by side, each sharing the machine")
    };
    let mut out = format!(
        "{mission}: {runs} runs per algorithm (seeds 1..={runs}); A* optimum {optimal:.4} cells\n\
         times: wall time per run, {load}\n\n"
    );
    let names: Vec<String> = s
        .iter()
        .map(|t| format!("{:>12}", t.algorithm.name()))
        .collect();
    out += &format!("{:<34}{}\n", "Optimal path index", names.join(""));
    let row = |name: &str, f: &dyn Fn(&TrialSummary) -> String| {
        let cols: Vec<String> = s.iter().map(|t| format!("{:>12}", f(t))).collect();
        format!("{name:<34}{}\n", cols.join(""))
    };
    out += &row("Path length / cells", &|t| {
        format!("{:.4}", t.best_length_cells)
    });
    out += &row("Height mean square error / m", &|t| {
        format!("{:.3}", t.best_height_sd_m)
    });
    out += &row("Number of turns", &|t| t.best_turns.to_string());
    out += &row("Comprehensive index", &|t| format!("{:.2}", t.best_index));
    out += &row("Number of iterations of path length", &|t| {
        t.best_iteration.to_string()
    });
    out += &row("Optimal path length average", &|t| {
        format!("{:.4}", t.mean_length_cells)
    });
    out += &row("Optimal path length variance", &|t| {
        format!("{:.6}", t.variance_length_cells)
    });
    out += &row("Worst run length / cells", &|t| {
        format!("{:.4}", t.worst_length_cells)
    });
    out += &row("A* optimum / cells", &|t| {
        format!("{:.4}", t.optimal_length_cells)
    });
    out += &row("Mean / optimum", &|t| format!("{:.4}", t.mean_over_optimal));
    out += &row("Mean iterations to best", &|t| {
        format!("{:.1}", t.mean_best_iteration)
    });
    out += &row("Mean dead-end steps back", &|t| {
        format!("{:.1}", t.mean_dead_ends)
    });
    out += &row("Mean wall time per run / ms", &|t| {
        format!("{:.2}", t.mean_ms)
    });
    out
}
