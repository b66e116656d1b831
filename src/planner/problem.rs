//! One planning problem: a grid, a start and a goal cell and the planner's configuration, checked
//! once when it is made. Every algorithm plans from it, and the A* optimum is searched at most once
//! per problem: the A* plan, the corridor's guide and the comparison with the optimum share it.

use std::sync::OnceLock;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::planner::colony::{Colony, Distances, Features};
use crate::planner::{
    astar, corridor, index, length_m, refined, turn_astar, Algorithm, Budget, PlanError,
    PlanResult, PlannerConfig, StartPath,
};
use crate::terrain::{Cell, Grid};

/// A checked planning problem (see the module).
#[derive(Debug)]
pub struct Problem<'g> {
    grid: &'g Grid,
    start: Cell,
    goal: Cell,
    cfg: PlannerConfig,
    /// The shortest path and its length in cells, once searched.
    optimum: OnceLock<(Vec<Cell>, f64)>,
}

impl<'g> Problem<'g> {
    /// Checks everything that would make a plan impossible, before any ant walks: the parameters
    /// (for this grid's size), start and goal on the grid and free, the goal reachable.
    pub fn new(
        grid: &'g Grid,
        start: Cell,
        goal: Cell,
        cfg: &PlannerConfig,
    ) -> Result<Problem<'g>, PlanError> {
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
        Ok(Problem {
            grid,
            start,
            goal,
            cfg: cfg.clone(),
            optimum: OnceLock::new(),
        })
    }

    /// The same cells with `algorithm` and `seed` (the parameters checked again: their bounds
    /// depend on the algorithm). It searches its own optimum, so that a run's time is its own.
    pub(crate) fn variant(
        &self,
        algorithm: Algorithm,
        seed: u64,
    ) -> Result<Problem<'g>, PlanError> {
        let cfg = PlannerConfig {
            algorithm,
            seed,
            ..self.cfg.clone()
        };
        cfg.validate_for_grid(self.grid.len())?;
        Ok(Problem {
            cfg,
            optimum: OnceLock::new(),
            ..*self
        })
    }

    /// The grid.
    pub(crate) fn grid(&self) -> &'g Grid {
        self.grid
    }

    /// The start cell.
    pub(crate) fn start(&self) -> Cell {
        self.start
    }

    /// The goal cell.
    #[cfg(test)]
    pub(crate) fn goal(&self) -> Cell {
        self.goal
    }

    /// The configuration.
    pub(crate) fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// Plans with a PCG-64 (MCG) RNG seeded from the configuration's seed: reproducible on every
    /// platform and thread count. The ants need a statistically good stream, not an unpredictable
    /// one, so the planner takes PCG over a ChaCha cipher: one multiply per draw. Stops with
    /// [`PlanError::Stopped`] once `budget` runs out (checked once per colony iteration, every few
    /// ants and every few thousand A* expansions).
    pub fn plan(&self, budget: &Budget) -> Result<PlanResult, PlanError> {
        let mut rng = Pcg64Mcg::seed_from_u64(self.cfg.seed);
        self.plan_with_rng(&mut rng, budget)
    }

    /// [`Problem::plan`] drawing randomness from `rng` (the same RNG state gives the same path;
    /// the configuration's seed is then only reported).
    fn plan_with_rng<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        budget: &Budget,
    ) -> Result<PlanResult, PlanError> {
        let t0 = Instant::now();
        let (grid, cfg) = (self.grid, &self.cfg);
        let (cells, best_iteration, dead_ends, convergence) = match cfg.algorithm {
            Algorithm::Astar => (self.optimum(budget)?.0.to_vec(), 0, 0, Vec::new()),
            Algorithm::Refined if corridor::applies(grid) => {
                let out = corridor::plan(self, self.optimum(budget)?.0, rng, budget)?;
                (out.best, out.best_iteration, out.dead_ends, out.convergence)
            }
            alg => {
                let out = self.colony(alg, rng, budget)?;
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

    /// The paper's colonies (improved, baseline) and the refined colony over the whole grid.
    fn colony<R: Rng + ?Sized>(
        &self,
        alg: Algorithm,
        rng: &mut R,
        budget: &Budget,
    ) -> Result<crate::planner::colony::ColonyOutcome, PlanError> {
        let (grid, start, goal, cfg) = (self.grid, self.start, self.goal, &self.cfg);
        let (features, distances) = match alg {
            Algorithm::Improved => (Features::IMPROVED, Distances::euclidean(grid, start, goal)),
            Algorithm::Baseline => (Features::BASELINE, Distances::euclidean(grid, start, goal)),
            _ => (
                Features::REFINED,
                refined::geodesic_distances(grid, start, goal),
            ),
        };
        let mut colony = Colony::new(grid, start, goal, cfg, features, &distances);
        // Refined starts from the exact optimum of S without its height term, so that the
        // ants only ever improve on it (by σ_h, or by turns and length where σ_h pays for it).
        let least_turns = cfg.start_path.unwrap_or(StartPath::LeastTurns) == StartPath::LeastTurns;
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
        Ok(colony.run_from(known, rng, budget)?)
    }

    /// The shortest path (start and goal included) and its length in cells, searched by A* within
    /// `budget` the first time only.
    fn optimum(&self, budget: &Budget) -> Result<(&[Cell], f64), PlanError> {
        if let Some((path, len)) = self.optimum.get() {
            return Ok((path, *len));
        }
        let found = astar::shortest_path_within_budget(self.grid, self.start, self.goal, budget)?
            .ok_or(PlanError::Unreachable {
            start: self.start,
            goal: self.goal,
        })?;
        let (path, len) = self.optimum.get_or_init(|| found);
        Ok((path, *len))
    }

    /// The optimum's length in cells (`NaN` only if there were no path, which [`Problem::new`]
    /// rules out).
    pub fn optimal_length_cells(&self) -> f64 {
        self.optimum(&Budget::unlimited())
            .map_or(f64::NAN, |(_, len)| len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_a_star_plan_and_the_optimum_share_one_search() {
        let g = Grid::flat(6, 9);
        let cfg = PlannerConfig {
            algorithm: Algorithm::Astar,
            ..PlannerConfig::default()
        };
        let p = Problem::new(&g, Cell::new(0, 0), Cell::new(5, 8), &cfg).unwrap();
        assert!(p.optimum.get().is_none());
        let plan = p.plan(&Budget::unlimited()).unwrap();
        let searched = p.optimum.get().map(|(path, _)| path.as_ptr());
        assert_eq!(p.optimal_length_cells(), plan.length_cells);
        // Asking for the optimum again returns the same search, not a new one.
        assert_eq!(p.optimum.get().map(|(path, _)| path.as_ptr()), searched);
        assert_eq!(p.optimum(&Budget::unlimited()).unwrap().0, plan.cells);
    }

    #[test]
    fn a_variant_checks_its_parameters_and_keeps_the_cells() {
        let g = Grid::flat(4, 4);
        let p = Problem::new(
            &g,
            Cell::new(0, 0),
            Cell::new(3, 3),
            &PlannerConfig::default(),
        )
        .unwrap();
        let v = p.variant(Algorithm::Baseline, 7).unwrap();
        assert_eq!(
            (v.start(), v.goal(), v.config().seed),
            (p.start(), p.goal(), 7)
        );
        let bad = Problem {
            cfg: PlannerConfig {
                ants: 0,
                ..PlannerConfig::default()
            },
            optimum: OnceLock::new(),
            ..p
        };
        assert!(matches!(
            bad.variant(Algorithm::Improved, 1),
            Err(PlanError::Params(_))
        ));
    }
}
