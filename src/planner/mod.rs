//! Path planning over a terrain grid: the paper's improved ant colony algorithm, its baseline,
//! the product's refined colony and the A* optimum. Pure and synchronous; the RNG is passed in.
//!
//! Where each equation lives: moves and Eq. (1) in [`moves`]; Eqs. (2)-(4) and (12) in
//! `heuristic`; Eq. (5) in `adaptive`; Eq. (6) in `transition`; Eq. (7) in [`index`];
//! Eqs. (8)-(11) and the shrinking ρ in `pheromone`; the colony loop of Section 5.1 in [`colony`]
//! and one ant's walk (its Step 3) in `ant`;
//! the product's additions in `refined`, and at DEM scale in `corridor`; the optimum in [`astar`].
//! A [`Problem`] (grid, start, goal, configuration) is checked once and plans with any of them.

mod adaptive;
mod ant;
pub mod astar;
pub(crate) mod budget;
pub mod colony;
pub(crate) mod corridor;
mod error;
mod heuristic;
pub mod index;
pub mod moves;
mod params;
mod pheromone;
mod pockets;
mod problem;
mod refined;
mod result;
mod transition;
pub mod trials;
pub mod turn_astar;

pub use budget::Budget;
pub(crate) use budget::Meter;
pub use error::PlanError;
pub(crate) use params::DEFAULT_STALL_ITERATIONS;
pub use params::{Algorithm, ParamError, PlannerConfig, StartPath};
pub use problem::Problem;
pub use result::{IterationStats, PlanResult};

use crate::terrain::{Cell, Grid};
pub use budget::Stopped;

/// One plan: [`Problem::new`], then [`Problem::plan`] within `budget` (for a caller that neither
/// plans the problem again nor compares with the optimum).
pub fn plan(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    cfg: &PlannerConfig,
    budget: &Budget,
) -> Result<PlanResult, PlanError> {
    Problem::new(grid, start, goal, cfg)?.plan(budget)
}

/// Length of a path in metres over the grid's cells (1 m cells when the grid has no georeference).
pub(crate) fn length_m(grid: &Grid, cells: &[Cell]) -> f64 {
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
