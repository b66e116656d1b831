//! What a planner run reports.

use std::time::Duration;

use serde::Serialize;

use crate::planner::Algorithm;
use crate::terrain::Cell;

/// The best-so-far path after one iteration (the paper's Figures 6-9 and 11-14).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IterationStats {
    /// 1-based iteration number.
    pub iteration: usize,
    /// Length of the best-so-far path, in cells (orthogonal step 1, diagonal √2).
    pub best_length_cells: f64,
    /// Comprehensive index S of the best-so-far path, Eq. (7).
    pub best_index: f64,
    /// Height standard deviation F of the best-so-far path, metres.
    pub best_height_sd_m: f64,
    /// Number of turns T of the best-so-far path.
    pub best_turns: usize,
}

/// The best-so-far after the 0-based iteration `i` of a run's `convergence`: a run that stopped on a
/// stall (`stall_iterations`) keeps its final best over the iterations it did not run. `None` only
/// for a run without iterations (A*).
pub(crate) fn best_after(convergence: &[IterationStats], i: usize) -> Option<IterationStats> {
    convergence.get(i).or(convergence.last()).copied()
}

/// A planned path and how it was found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanResult {
    /// The algorithm that ran.
    pub algorithm: Algorithm,
    /// The RNG seed (irrelevant for A*, reported anyway).
    pub seed: u64,
    /// The path, start first, goal last; consecutive cells are 8-neighbours.
    pub cells: Vec<Cell>,
    /// Length in cells: orthogonal step 1, diagonal √2.
    pub length_cells: f64,
    /// Length in metres over the grid's cell size (cells × cell size; 1 m cells without georeference).
    pub length_m: f64,
    /// F: standard deviation of the elevations of the cells walked, metres.
    pub height_sd_m: f64,
    /// T: number of direction changes along the path.
    pub turns: usize,
    /// S = X·L + Y·F + Z·T, Eq. (7), with L in cells.
    pub index: f64,
    /// The iteration (1-based) at which the best path was first found; 0 for A*.
    pub best_iteration: usize,
    /// How many times an ant stood in a dead end and had to backtrack.
    pub dead_ends: usize,
    /// Wall-clock time of the run.
    #[serde(serialize_with = "serialize_ms")]
    pub elapsed: Duration,
    /// Best-so-far statistics per iteration run (empty for A*); refined may stop before
    /// `iterations` on a stall (`stall_iterations`).
    pub convergence: Vec<IterationStats>,
}

fn serialize_ms<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64() * 1e3)
}
