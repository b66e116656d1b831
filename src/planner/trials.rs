//! Repeated runs of a planner over seeds 1..=runs and their statistics, laid out like the paper's
//! Tables 2 and 3. Runs go in parallel (rayon); each run has its own seeded RNG, so the figures do
//! not depend on the thread count.

use rayon::prelude::*;
use serde::Serialize;

use crate::planner::result::best_after;
use crate::planner::{Algorithm, Budget, PlanError, PlanResult, Problem};

/// The statistics of one algorithm over all runs.
#[derive(Debug, Clone, Serialize)]
pub struct TrialSummary {
    /// The algorithm every run planned with.
    pub algorithm: Algorithm,
    /// Number of runs (seeds 1..=runs).
    pub(crate) runs: usize,
    /// The best run: shortest path, ties broken by the lower index S.
    pub best_seed: u64,
    /// Its path length in cells: orthogonal step 1, diagonal √2.
    pub best_length_cells: f64,
    /// Its height standard deviation F, metres.
    pub best_height_sd_m: f64,
    /// Its turns T.
    pub best_turns: usize,
    /// Its index S = X·L + Y·F + Z·T, Eq. (7) (lower is better).
    pub best_index: f64,
    /// The iteration at which that run found it.
    pub best_iteration: usize,
    /// Mean of the best length over the runs, cells.
    pub mean_length_cells: f64,
    /// Sample variance (n − 1) of the best length over the runs, cells².
    pub variance_length_cells: f64,
    /// Worst run's length, cells.
    pub worst_length_cells: f64,
    /// Mean iteration at which runs found their best.
    pub mean_best_iteration: f64,
    /// Mean dead-end steps back per run.
    pub mean_dead_ends: f64,
    /// The A* optimum, cells.
    pub optimal_length_cells: f64,
    /// mean_length_cells / optimal_length_cells.
    pub mean_over_optimal: f64,
    /// Mean wall-clock time per run, milliseconds.
    pub mean_ms: f64,
    /// Per iteration: mean, min and max over runs of the best-so-far length, height SD, turns and index.
    pub(crate) convergence: Vec<ConvergenceBand>,
}

/// Mean, minimum and maximum over runs of one best-so-far measure at one iteration.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub(crate) struct Band {
    /// Mean over runs.
    pub(crate) mean: f64,
    /// Minimum over runs.
    pub(crate) min: f64,
    /// Maximum over runs.
    pub(crate) max: f64,
}

/// The bands of the four measures at one iteration (the paper's Figures 6-9 and 11-14).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct ConvergenceBand {
    /// 1-based iteration.
    pub(crate) iteration: usize,
    /// Best-so-far length, cells.
    pub(crate) length_cells: Band,
    /// Best-so-far height SD, metres.
    pub(crate) height_sd_m: Band,
    /// Best-so-far turns.
    pub(crate) turns: Band,
    /// Best-so-far index S.
    pub(crate) index: Band,
}

impl Problem<'_> {
    /// Runs `algorithms` × seeds 1..=`runs` on this problem (its configuration the base of every
    /// run), each run planned within the [`Budget`] `budget()` returns as it starts (e.g. a time
    /// limit per run); the first run stopped stops the trials with its error. `progress` is called
    /// once per finished run (from any thread). Each summary compares with the A* optimum.
    pub fn trials(
        &self,
        algorithms: &[Algorithm],
        runs: usize,
        progress: &(dyn Fn() + Sync),
        budget: &(dyn Fn() -> Budget + Sync),
    ) -> Result<Vec<TrialSummary>, PlanError> {
        let optimal_length_cells = self.optimal_length_cells();
        let jobs: Vec<(Algorithm, u64)> = algorithms
            .iter()
            .flat_map(|a| (1..=runs as u64).map(move |s| (*a, s)))
            .collect();
        let results: Vec<PlanResult> = jobs
            .par_iter()
            .map(|&(algorithm, seed)| {
                let r = self
                    .variant(algorithm, seed)
                    .and_then(|run| run.plan(&budget()));
                progress();
                r
            })
            .collect::<Result<_, _>>()?;
        Ok(algorithms
            .iter()
            .map(|a| {
                let rs: Vec<&PlanResult> = results.iter().filter(|r| r.algorithm == *a).collect();
                summarise(*a, &rs, optimal_length_cells)
            })
            .collect())
    }
}

fn summarise(algorithm: Algorithm, rs: &[&PlanResult], optimal: f64) -> TrialSummary {
    let n = rs.len().max(1) as f64;
    let best = rs
        .iter()
        .min_by(|a, b| {
            a.length_cells
                .total_cmp(&b.length_cells)
                .then(a.index.total_cmp(&b.index))
        })
        .copied();
    let lengths: Vec<f64> = rs.iter().map(|r| r.length_cells).collect();
    let mean = lengths.iter().sum::<f64>() / n;
    let variance = if lengths.len() > 1 {
        lengths.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let iterations = rs.iter().map(|r| r.convergence.len()).max().unwrap_or(0);
    let at = |r: &PlanResult, i: usize| best_after(&r.convergence, i);
    let band = |f: &dyn Fn(&PlanResult, usize) -> Option<f64>, it: usize| {
        let v: Vec<f64> = rs.iter().filter_map(|r| f(r, it)).collect();
        let m = v.len().max(1) as f64;
        Band {
            mean: v.iter().sum::<f64>() / m,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    };
    let convergence = (0..iterations)
        .map(|it| ConvergenceBand {
            iteration: it + 1,
            length_cells: band(&|r, i| at(r, i).map(|s| s.best_length_cells), it),
            height_sd_m: band(&|r, i| at(r, i).map(|s| s.best_height_sd_m), it),
            turns: band(&|r, i| at(r, i).map(|s| s.best_turns as f64), it),
            index: band(&|r, i| at(r, i).map(|s| s.best_index), it),
        })
        .collect();
    TrialSummary {
        algorithm,
        runs: rs.len(),
        best_seed: best.map_or(0, |b| b.seed),
        best_length_cells: best.map_or(f64::NAN, |b| b.length_cells),
        best_height_sd_m: best.map_or(f64::NAN, |b| b.height_sd_m),
        best_turns: best.map_or(0, |b| b.turns),
        best_index: best.map_or(f64::NAN, |b| b.index),
        best_iteration: best.map_or(0, |b| b.best_iteration),
        mean_length_cells: mean,
        variance_length_cells: variance,
        worst_length_cells: lengths.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        mean_best_iteration: rs.iter().map(|r| r.best_iteration as f64).sum::<f64>() / n,
        mean_dead_ends: rs.iter().map(|r| r.dead_ends as f64).sum::<f64>() / n,
        optimal_length_cells: optimal,
        mean_over_optimal: mean / optimal,
        mean_ms: rs
            .iter()
            .map(|r| r.elapsed.as_secs_f64() * 1e3)
            .sum::<f64>()
            / n,
        convergence,
    }
}
