//! Path planning over a terrain grid: the paper's improved ant colony algorithm, its baseline,
//! the product's refined colony and the A* optimum. Pure and synchronous; the RNG is passed in.
//!
//! Where each equation lives: moves and Eq. (1) in [`moves`]; Eqs. (2)-(4) and (12) in
//! [`heuristic`]; Eq. (5) in [`adaptive`]; Eq. (6) in [`transition`]; Eq. (7) in [`index`];
//! Eqs. (8)-(11) and the shrinking ρ in [`pheromone`]; the colony loop of Section 5.1 in [`colony`]
//! and one ant's walk (its Step 3) in [`ant`];
//! the product's additions in [`refined`], and at DEM scale in [`corridor`]; the optimum in [`astar`].

pub mod adaptive;
pub mod ant;
pub mod astar;
pub mod budget;
pub mod colony;
pub mod corridor;
mod error;
pub mod heuristic;
pub mod index;
pub mod moves;
mod params;
pub mod pheromone;
pub mod pockets;
pub mod refined;
mod result;
pub mod transition;
pub mod trials;
pub mod turn_astar;

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

pub use budget::{Budget, StopReason, Stopped};
pub use error::PlanError;
pub use params::{
    Algorithm, ParamError, PlannerConfig, StartPath, DEFAULT_STALL_ITERATIONS, MAX_ANTS,
    MAX_ITERATIONS, MAX_WALKS, MAX_WORK,
};
pub use result::{IterationStats, PlanResult};

use crate::terrain::{Cell, Grid};
use colony::{Colony, Distances, Features};

/// Checks everything that would make a plan impossible, before any ant walks.
pub fn check_problem(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    cfg: &PlannerConfig,
) -> Result<(), PlanError> {
    cfg.validate_for_grid(grid.len())?;
    for (what, cell) in [("start", start), ("goal", goal)] {
        if !grid.contains(cell) {
            return Err(PlanError::Outside {
                what,
                cell,
                rows: grid.rows(),
                cols: grid.cols(),
            });
        }
        if grid.is_blocked(cell) {
            return Err(PlanError::OnObstacle { what, cell });
        }
    }
    if !astar::reachable(grid, start, goal) {
        return Err(PlanError::Unreachable { start, goal });
    }
    Ok(())
}

/// Plans a path from `start` to `goal` with `cfg.algorithm`, drawing randomness from `rng`.
///
/// The same RNG state gives the same path. `cfg.seed` is only reported; see [`plan_seeded`].
pub fn plan<R: Rng + ?Sized>(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    cfg: &PlannerConfig,
    rng: &mut R,
) -> Result<PlanResult, PlanError> {
    plan_within(grid, start, goal, cfg, rng, &Budget::unlimited())
}

/// [`plan`] that stops with [`PlanError::Stopped`] once `budget` runs out (checked once per colony
/// iteration, every few ants and every few thousand A* expansions).
pub fn plan_within<R: Rng + ?Sized>(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    cfg: &PlannerConfig,
    rng: &mut R,
    budget: &Budget,
) -> Result<PlanResult, PlanError> {
    let t0 = Instant::now();
    check_problem(grid, start, goal, cfg)?;
    let (cells, best_iteration, dead_ends, convergence) = match cfg.algorithm {
        Algorithm::Astar => {
            let (path, _) = astar::shortest_path_within_budget(grid, start, goal, budget)?
                .ok_or(PlanError::Unreachable { start, goal })?;
            (path, 0, 0, Vec::new())
        }
        Algorithm::Refined if corridor::applies(grid) => {
            let out = corridor::plan(grid, start, goal, cfg, rng, budget)?;
            (out.best, out.best_iteration, out.dead_ends, out.convergence)
        }
        alg => {
            let (features, distances) = match alg {
                Algorithm::Improved => {
                    (Features::IMPROVED, Distances::euclidean(grid, start, goal))
                }
                Algorithm::Baseline => {
                    (Features::BASELINE, Distances::euclidean(grid, start, goal))
                }
                _ => (
                    Features::REFINED,
                    refined::geodesic_distances(grid, start, goal),
                ),
            };
            let mut colony = Colony::new(grid, start, goal, cfg, features, &distances);
            // Refined starts from the exact optimum of S without its height term, so that the
            // ants only ever improve on it (by σ_h, or by turns and length where σ_h pays for it).
            let least_turns =
                cfg.start_path.unwrap_or(StartPath::LeastTurns) == StartPath::LeastTurns;
            let known = if alg == Algorithm::Refined && least_turns {
                turn_astar::least_length_and_turns(
                    colony.neighbour_table(),
                    grid.index(start),
                    grid.index(goal),
                    cfg.x,
                    cfg.z,
                    &distances.to_goal,
                    budget,
                )?
            } else {
                None
            };
            let out = colony.run_from(known, rng, budget)?;
            (out.best, out.best_iteration, out.dead_ends, out.convergence)
        }
    };
    let s = index::score(grid, &cells, cfg.x, cfg.y, cfg.z);
    Ok(PlanResult {
        algorithm: cfg.algorithm,
        seed: cfg.seed,
        length_m: length_m(grid, &cells),
        length_cells: s.length_cells,
        height_sd_m: s.height_sd_m,
        turns: s.turns,
        index: s.index,
        best_iteration,
        dead_ends,
        elapsed: t0.elapsed(),
        convergence,
        cells,
    })
}

/// [`plan`] with a PCG-64 (MCG) RNG seeded from `cfg.seed`: reproducible on every platform and
/// thread count. The ants need a statistically good stream, not an unpredictable one, so the
/// planner takes PCG over a ChaCha cipher: one multiply per draw.
pub fn plan_seeded(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    cfg: &PlannerConfig,
) -> Result<PlanResult, PlanError> {
    plan_seeded_within(grid, start, goal, cfg, &Budget::unlimited())
}

/// [`plan_seeded`] within a [`Budget`] (see [`plan_within`]).
pub fn plan_seeded_within(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    cfg: &PlannerConfig,
    budget: &Budget,
) -> Result<PlanResult, PlanError> {
    let mut rng = Pcg64Mcg::seed_from_u64(cfg.seed);
    plan_within(grid, start, goal, cfg, &mut rng, budget)
}

/// Length of a path in metres over the grid's cells (1 m cells when the grid has no georeference).
pub fn length_m(grid: &Grid, cells: &[Cell]) -> f64 {
    let (east_m, north_m) = grid.cell_size_m().unwrap_or((1.0, 1.0));
    cells
        .windows(2)
        .map(|w| {
            let dc = (w[1].col as f64 - w[0].col as f64) * east_m;
            let dr = (w[1].row as f64 - w[0].row as f64) * north_m;
            dc.hypot(dr)
        })
        .sum()
}
