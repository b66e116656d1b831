//! The ant colony of Section 5.1: ants walk from the start to the goal choosing moves by Eq. (6),
//! the colony deposits pheromone by Eqs. (7)-(9), and the best path over all iterations wins.
//!
//! One loop serves every variant; `Features` switches the paper's improvements on and off.
//! The ants' walk itself (Step 3) is in `crate::planner::ant`; two ants of an iteration walk
//! interleaved.
//!
//! Dead ends: an ant whose every feasible neighbour is already on its tabu list steps back one cell
//! (keeping the dead-end cell tabu) and chooses again there. With the goal reachable, this
//! randomised depth-first walk always arrives, so no ant silently vanishes; each step back is counted.

use rand::Rng;

use crate::planner::adaptive::adaptive_factor;
use crate::planner::ant::{Frame, Lane, Pos, Ready, Tables};
use crate::planner::budget::{Budget, Stopped};
use crate::planner::heuristic::{euclid, CellHeuristic, Heading, HeuristicParams};
use crate::planner::index::PathScore;
use crate::planner::moves::{neighbour_table, Direction};
use crate::planner::pheromone::{next_rho, Bounds, Pheromone};
use crate::planner::pockets::on_simple_paths;
use crate::planner::refined::{reoptimise, shortcut, ShortcutScratch};
use crate::planner::transition::weight;
use crate::planner::{IterationStats, PlannerConfig, DEFAULT_STALL_ITERATIONS};
use crate::terrain::{Cell, Grid};

/// Which parts of the algorithm are on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Features {
    /// η includes 1/d(i, j) (Eq. 12); off for the baseline.
    inverse_distance: bool,
    /// The adaptive factor μ of Eq. (5) multiplies the weights of Eq. (6).
    pub(crate) adaptive_factor: bool,
    /// Pheromone stays within [τ_min, τ_max] (Eqs. 10-11).
    bounded_pheromone: bool,
    /// ρ shrinks by σ each iteration down to ρ_min.
    shrinking_evaporation: bool,
    /// Refined: every ant's path is tightened by [`shortcut`] before it is scored and deposited.
    shortcut_paths: bool,
    /// Refined: the best-so-far path deposits `cfg.elite` ants' worth each iteration.
    elite_deposit: bool,
    /// Refined: the best-so-far path is re-optimised window by window each iteration ([`reoptimise`]).
    window_reoptimise: bool,
    /// Refined: moves into cells on no simple start–goal path ([`crate::planner::pockets`]) are
    /// closed before any ant walks: the same paths, without the dead ends they lead into.
    prune_pockets: bool,
    /// Refined: the run stops once the best has not improved for `cfg.stall_iterations` iterations.
    stop_on_stall: bool,
}

impl Features {
    /// The paper's improved algorithm.
    pub(crate) const IMPROVED: Features = Features {
        inverse_distance: true,
        adaptive_factor: true,
        bounded_pheromone: true,
        shrinking_evaporation: true,
        shortcut_paths: false,
        elite_deposit: false,
        window_reoptimise: false,
        prune_pockets: false,
        stop_on_stall: false,
    };
    /// Li Li et al.'s multi-heuristic algorithm \[25\] as the paper describes it.
    pub(crate) const BASELINE: Features = Features {
        inverse_distance: false,
        adaptive_factor: false,
        bounded_pheromone: false,
        shrinking_evaporation: false,
        shortcut_paths: false,
        elite_deposit: false,
        window_reoptimise: false,
        prune_pockets: false,
        stop_on_stall: false,
    };
    /// The product's refined colony: the improved algorithm plus the shortcut and the elite deposit
    /// (and geodesic [`Distances`], chosen by the caller).
    pub(crate) const REFINED: Features = Features {
        shortcut_paths: true,
        elite_deposit: true,
        window_reoptimise: true,
        prune_pockets: true,
        stop_on_stall: true,
        ..Features::IMPROVED
    };
}

/// Distances the heuristics measure, in cells, per cell index.
#[derive(Debug, Clone)]
pub(crate) struct Distances {
    /// Distance from each cell to the goal (φ of Eq. 2, d_jE of Eq. 5).
    pub(crate) to_goal: Vec<f64>,
    /// Distance from the start to each cell (d_Aj of Eq. 5).
    pub(crate) from_start: Vec<f64>,
}

impl Distances {
    /// Straight-line distances between cell centres, as the paper uses.
    pub(crate) fn euclidean(grid: &Grid, start: Cell, goal: Cell) -> Self {
        let cells = (0..grid.len()).map(|i| grid.cell_at(i));
        Self {
            to_goal: cells.clone().map(|c| euclid(c, goal)).collect(),
            from_start: cells.map(|c| euclid(start, c)).collect(),
        }
    }
}

/// One ant's walk.
#[derive(Debug, Clone, Default)]
pub struct Walk {
    /// Cell indices, start first.
    pub path: Vec<u32>,
    /// The direction of each step (`path.len() − 1` of them).
    pub(crate) dirs: Vec<Direction>,
    /// Steps back out of dead ends.
    pub(crate) dead_ends: usize,
}

/// What a colony run found.
#[derive(Debug, Clone)]
pub(crate) struct ColonyOutcome {
    /// The best path over all iterations (lowest S), start first.
    pub(crate) best: Vec<Cell>,
    /// The 1-based iteration that first found it.
    pub(crate) best_iteration: usize,
    /// Steps back out of dead ends, summed over all ants.
    pub(crate) dead_ends: usize,
    /// Best-so-far per iteration run: `cfg.iterations` entries, fewer after a stop on a stall.
    pub(crate) convergence: Vec<IterationStats>,
}

/// A run's colony: the fixed parts of Eq. (6) per cell and direction ([`Direction::ALL`] order), the
/// pheromone, and the [`Tables`] the ants walk on.
pub(crate) struct Colony<'a> {
    grid: &'a Grid,
    cfg: &'a PlannerConfig,
    features: Features,
    /// η^β·μ of Eq. (6) for a turning move (on the start cell: with no heading); 0 when infeasible.
    turn: Vec<[f64; 8]>,
    /// η^β·μ for a move that keeps the previous direction; 0 when infeasible.
    straight: Vec<[f64; 8]>,
    /// The neighbour's index, or the grid's length (a slot nothing reads) when infeasible.
    next: Vec<[u32; 8]>,
    pheromone: Pheromone,
    /// What the ants read; its weights are τ^α times `turn` and `straight`, the full weights of
    /// Eq. (6), refreshed whenever the pheromone changes.
    tables: Tables,
}

/// The best walk so far and the running totals of [`Colony::run`].
#[derive(Debug, Default)]
struct Tally {
    best: Walk,
    score: Option<PathScore>,
    iteration: usize,
    /// Whether [`reoptimise`] has had `best` already: it is deterministic, so no second try.
    reoptimised: bool,
    dead_ends: usize,
    scratch: ShortcutScratch,
}

impl<'a> Colony<'a> {
    /// Prepares a colony; the caller has checked start, goal, reachability and parameters.
    pub(crate) fn new(
        grid: &'a Grid,
        start: Cell,
        goal: Cell,
        cfg: &'a PlannerConfig,
        features: Features,
        distances: &Distances,
    ) -> Self {
        let hp = HeuristicParams {
            gamma1: cfg.gamma1,
            g1: cfg.g1,
            gamma2: cfg.gamma2,
            g2: cfg.g2,
            u: cfg.u,
            theta: cfg.theta,
            with_inverse_distance: features.inverse_distance,
        };
        let mu = if features.adaptive_factor {
            distances
                .from_start
                .iter()
                .zip(&distances.to_goal)
                .map(|(a, e)| adaptive_factor(*a, *e, cfg.a, cfg.b))
                .collect()
        } else {
            vec![1.0; grid.len()]
        };
        let beta = cfg.beta();
        let (start, goal, n) = (grid.index(start), grid.index(goal), grid.len());
        let mut turn = vec![[0.0; 8]; n];
        let mut straight = vec![[0.0; 8]; n];
        let next = neighbour_table(grid);
        let mut goal_dir = vec![8u8; n];
        for i in 0..n {
            let cell = CellHeuristic::new(grid, i, &next[i], &distances.to_goal, &hp);
            for &(d, j, _) in cell.moves() {
                let k = d.index();
                let w = |h| weight(1.0, cell.eta(d, h), mu[j as usize], 1.0, beta);
                let turning = Heading::Moving(Direction::ALL[(k + 1) % 8]);
                turn[i][k] = w(if i == start {
                    Heading::AtStart
                } else {
                    turning
                });
                straight[i][k] = w(Heading::Moving(d));
                if j as usize == goal && turn[i][k] == f64::INFINITY {
                    goal_dir[i] = k as u8;
                }
            }
        }
        let frame = Frame::new(grid.cols());
        let useful = features
            .prune_pockets
            .then(|| on_simple_paths(&next, start, goal));
        let enterable = |j: u32| j < n as u32 && useful.as_ref().is_none_or(|u| u[j as usize]);
        let mut feasible = vec![0u8; frame.padded_len(grid.rows())];
        for (i, row) in next.iter().enumerate() {
            feasible[frame.pad(i)] = (0..8).fold(0, |m, k| m | u8::from(enterable(row[k])) << k);
        }
        let mut colony = Self {
            grid,
            cfg,
            features,
            turn,
            straight,
            next,
            pheromone: Pheromone::new(n, cfg.tau0, cfg.alpha()),
            tables: Tables {
                start,
                goal,
                goal_dir,
                ready: vec![Ready::default(); n],
                feasible,
                frame,
            },
        };
        colony.refresh_weights();
        colony
    }

    /// Recomputes `ready` from the pheromone (after every [`Pheromone::update`]).
    fn refresh_weights(&mut self) {
        let rows = self
            .tables
            .ready
            .iter_mut()
            .zip(self.turn.iter().zip(&self.straight));
        for (i, (r, (turn, straight))) in rows.enumerate() {
            let tau = self.pheromone.weighted_row(i);
            r.turn = std::array::from_fn(|k| tau[k] * turn[k]);
            r.straight = std::array::from_fn(|k| tau[k] * straight[k]);
        }
    }

    /// The grid's feasible moves ([`neighbour_table`]).
    pub(crate) fn neighbour_table(&self) -> &[[u32; 8]] {
        &self.next
    }

    /// One ant walks from the start to the goal (Step 3 of Section 5.1), reusing `walk`'s buffers.
    #[cfg(test)]
    pub(crate) fn walk<R: Rng + ?Sized>(&self, rng: &mut R, walk: &mut Walk) {
        let tables = &self.tables;
        let mut lane = Lane::default();
        std::mem::swap(&mut lane.walk, walk);
        let mut pos = tables.launch(&mut lane);
        while tables.step(&mut pos, &mut lane, rng) {}
        std::mem::swap(&mut lane.walk, walk);
    }

    /// Eq. (7) for a walk, straight from its cell indices and directions (no allocation: this runs
    /// once per ant). Agrees with [`crate::planner::index::score`].
    fn score(&self, walk: &Walk) -> PathScore {
        score_walk(self.grid, self.cfg, walk)
    }

    /// One iteration's ants (Step 3). [`LANES`] walk at once, taking one step each in turn: ants are
    /// independent given the pheromone, and one ant's steps each wait on the one before, so the
    /// other's fill the processor meanwhile. The turns are in a fixed order, so the seed fixes every
    /// draw. As each arrives, its path is tightened (refined), scored by Eq. (7), deposits Q/S
    /// (Eq. 8, applied by the update at the end of the iteration) and may become the best.
    fn iteration<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        lanes: &mut [Lane; LANES],
        tally: &mut Tally,
        t: usize,
        budget: &Budget,
    ) -> Result<(), Stopped> {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: this processor has AVX2, checked just above.
            return unsafe { self.iteration_avx2(rng, lanes, tally, t, budget) };
        }
        self.iteration_body(rng, lanes, tally, t, budget)
    }

    /// [`Colony::iteration`] compiled for AVX2: a step's eight weights fit two vector registers
    /// rather than four (the build targets baseline x86-64). Lane for lane the same IEEE operations
    /// (no fused multiply-add), so every seed gives the same path as without it.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn iteration_avx2<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        lanes: &mut [Lane; LANES],
        tally: &mut Tally,
        t: usize,
        budget: &Budget,
    ) -> Result<(), Stopped> {
        self.iteration_body(rng, lanes, tally, t, budget)
    }

    #[inline(always)]
    fn iteration_body<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        lanes: &mut [Lane; LANES],
        tally: &mut Tally,
        t: usize,
        budget: &Budget,
    ) -> Result<(), Stopped> {
        let tables = &self.tables;
        let (grid, cfg, next, shortcut_paths) = (
            self.grid,
            self.cfg,
            &self.next,
            self.features.shortcut_paths,
        );
        let pheromone = &mut self.pheromone;
        let mut arrive = |walk: &mut Walk| {
            tally.dead_ends += walk.dead_ends;
            if shortcut_paths {
                shortcut(next, walk, &mut tally.scratch);
            }
            let s = score_walk(grid, cfg, walk);
            pheromone.deposit(
                &walk.path,
                &walk.dirs,
                cfg.q / s.index.max(f64::MIN_POSITIVE),
            );
            if tally.score.is_none_or(|b| s.index < b.index) {
                tally.score = Some(s);
                tally.iteration = t;
                tally.reoptimised = false;
                std::mem::swap(&mut tally.best, walk);
            }
        };
        let mut left = cfg.ants;
        let mut stopped = None;
        let mut take = |lane: &mut Lane| {
            // A huge colony is stoppable within an iteration too.
            if left > 0 && (cfg.ants - left).is_multiple_of(ANTS_PER_CHECK) {
                if let Err(s) = budget.check(t - 1, "iterations") {
                    stopped = Some(s);
                    left = 0;
                }
            }
            (left > 0).then(|| {
                left -= 1;
                tables.launch(lane)
            })
        };
        let mut walking: [Option<Pos>; LANES] = [None; LANES];
        for (p, lane) in walking.iter_mut().zip(lanes.iter_mut()) {
            *p = take(lane);
        }
        let mut rounds = 0usize;
        while walking.iter().any(Option::is_some) {
            // One ant on a huge map can walk for long (up to twice the cells): stoppable mid-walk.
            rounds += 1;
            if rounds.is_multiple_of(STEPS_PER_CHECK) {
                budget.check(t - 1, "iterations")?;
            }
            for (p, lane) in walking.iter_mut().zip(lanes.iter_mut()) {
                if let Some(q) = p {
                    if !tables.step(q, lane, rng) {
                        arrive(&mut lane.walk);
                        *p = take(lane);
                    }
                }
            }
        }
        stopped.map_or(Ok(()), Err)
    }

    /// Runs `cfg.iterations` iterations of `cfg.ants` ants and returns the best path by S (Eq. 7),
    /// or [`Stopped`] once `budget` runs out (checked before each iteration and every
    /// [`ANTS_PER_CHECK`] ants). With [`Features::stop_on_stall`], the iterations end early once
    /// the best has not improved for `cfg.stall_iterations` of them (unset: 0, every iteration).
    #[cfg(test)]
    pub(crate) fn run<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        budget: &Budget,
    ) -> Result<ColonyOutcome, Stopped> {
        self.run_from(None, rng, budget)
    }

    /// [`Colony::run`] with `known` (a valid simple path from the start to the goal, if any) as the
    /// best-so-far before the first iteration (reported as iteration 0 while no ant beats it): with
    /// the elite deposit and the window re-optimisation on, the colony refines around it, and the
    /// result is never worse by S. An unset `cfg.stall_iterations` is then
    /// [`DEFAULT_STALL_ITERATIONS`].
    pub(crate) fn run_from<R: Rng + ?Sized>(
        &mut self,
        known: Option<Walk>,
        rng: &mut R,
        budget: &Budget,
    ) -> Result<ColonyOutcome, Stopped> {
        let cfg = self.cfg;
        let bounds = self.features.bounded_pheromone.then_some(Bounds {
            min: cfg.tau_min,
            max: cfg.tau_max,
        });
        let mut rho = cfg.rho;
        let mut lanes: [Lane; LANES] = Default::default();
        let mut tally = Tally::default();
        let stall = cfg.stall_iterations.unwrap_or(if known.is_some() {
            DEFAULT_STALL_ITERATIONS
        } else {
            0
        });
        if let Some(walk) = known {
            tally.score = Some(self.score(&walk));
            tally.best = walk;
        }
        // Grown as iterations run: an iteration count from the input must not allocate up front.
        let mut convergence = Vec::with_capacity(cfg.iterations.min(1024));
        for t in 1..=cfg.iterations {
            budget.check(t - 1, "iterations")?;
            self.iteration(rng, &mut lanes, &mut tally, t, budget)?;
            let mut bs = tally.score.expect("at least one ant walked");
            if self.features.window_reoptimise && !tally.reoptimised {
                tally.reoptimised = true;
                let better =
                    reoptimise(self.grid, &self.next, &tally.best, budget).map_err(|s| {
                        Stopped {
                            done: t - 1,
                            unit: "iterations",
                            ..s
                        }
                    })?;
                if let Some(better) = better {
                    let s = self.score(&better);
                    if s.index < bs.index {
                        tally.best = better;
                        bs = s;
                        tally.score = Some(s);
                        tally.iteration = t;
                        tally.reoptimised = false;
                    }
                }
            }
            if self.features.elite_deposit {
                let amount = cfg.elite * cfg.q / bs.index.max(f64::MIN_POSITIVE);
                let best = &tally.best;
                self.pheromone.deposit(&best.path, &best.dirs, amount);
            }
            self.pheromone.update(rho, bounds);
            self.refresh_weights();
            if self.features.shrinking_evaporation {
                rho = next_rho(rho, cfg.sigma, cfg.rho_min);
            }
            convergence.push(IterationStats {
                iteration: t,
                best_length_cells: bs.length_cells,
                best_index: bs.index,
                best_height_sd_m: bs.height_sd_m,
                best_turns: bs.turns,
            });
            if self.features.stop_on_stall && stall > 0 && t - tally.iteration >= stall {
                break;
            }
        }
        Ok(ColonyOutcome {
            best: tally
                .best
                .path
                .iter()
                .map(|i| self.grid.cell_at(*i as usize))
                .collect(),
            best_iteration: tally.iteration,
            dead_ends: tally.dead_ends,
            convergence,
        })
    }
}

/// Ants of one iteration that walk interleaved. Measured (criterion, trap-30x30 refined, same
/// machine and hour): two beat four, 7.2 ms against 7.9 ms.
const LANES: usize = 2;

/// Ants launched between two looks at the budget within an iteration.
const ANTS_PER_CHECK: usize = 256;
/// Rounds of steps (one step of each walking ant) between two looks at the budget mid-walk.
const STEPS_PER_CHECK: usize = 1 << 16;

/// [`Colony::score`], with the parts it needs.
fn score_walk(grid: &Grid, cfg: &PlannerConfig, walk: &Walk) -> PathScore {
    let diagonals = walk.dirs.iter().filter(|d| d.is_diagonal()).count();
    let length_cells =
        (walk.dirs.len() - diagonals) as f64 + diagonals as f64 * std::f64::consts::SQRT_2;
    let turns = walk.dirs.windows(2).filter(|w| w[0] != w[1]).count();
    let heights = grid.heights();
    let n = walk.path.len() as f64;
    let mean = walk.path.iter().map(|i| heights[*i as usize]).sum::<f64>() / n;
    let var = walk
        .path
        .iter()
        .map(|i| (heights[*i as usize] - mean).powi(2))
        .sum::<f64>()
        / n;
    let height_sd_m = var.sqrt();
    PathScore {
        length_cells,
        height_sd_m,
        turns,
        index: cfg.x * length_cells + cfg.y * height_sd_m + cfg.z * turns as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::index::score;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn walk_score_agrees_with_the_index_and_ants_arrive() {
        let mut grid = Grid::new(
            "g",
            6,
            6,
            (0..36).map(|i| (i * 7 % 11) as f64).collect(),
            vec![false; 36],
            None,
        )
        .unwrap();
        for r in 0..5 {
            grid.set_blocked(Cell::new(r, 3), true);
        }
        let cfg = PlannerConfig::default();
        let (start, goal) = (Cell::new(0, 0), Cell::new(0, 5));
        let d = Distances::euclidean(&grid, start, goal);
        let colony = Colony::new(&grid, start, goal, &cfg, Features::IMPROVED, &d);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut walk = Walk::default();
        for _ in 0..50 {
            colony.walk(&mut rng, &mut walk);
            let cells: Vec<Cell> = walk
                .path
                .iter()
                .map(|i| grid.cell_at(*i as usize))
                .collect();
            assert_eq!(cells.first(), Some(&start));
            assert_eq!(cells.last(), Some(&goal));
            assert!(crate::planner::moves::is_valid_path(&grid, &cells));
            let a = colony.score(&walk);
            let b = score(&grid, &cells, cfg.x, cfg.y, cfg.z);
            assert!((a.index - b.index).abs() < 1e-9 && a.turns == b.turns);
        }
    }

    #[test]
    fn refined_stops_on_a_stall_and_the_paper_colonies_never_do() {
        // A flat open grid: the first iteration's best is the optimum, nothing beats it after.
        let grid = Grid::flat(12, 12);
        let (start, goal) = (Cell::new(0, 0), Cell::new(11, 11));
        let run = |features: Features, stall: usize| {
            let cfg = PlannerConfig {
                iterations: 30,
                stall_iterations: Some(stall),
                ..PlannerConfig::default()
            };
            let d = crate::planner::refined::geodesic_distances(&grid, start, goal);
            let mut colony = Colony::new(&grid, start, goal, &cfg, features, &d);
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            colony.run(&mut rng, &Budget::unlimited()).unwrap()
        };
        let stopped = run(Features::REFINED, 5);
        assert_eq!(stopped.convergence.len(), stopped.best_iteration + 5);
        assert!(stopped.convergence.len() < 30);
        let full = run(Features::REFINED, 0);
        assert_eq!(full.convergence.len(), 30);
        assert_eq!(full.best_iteration, stopped.best_iteration);
        assert_eq!(
            full.best, stopped.best,
            "the best found before the stall is kept"
        );
        for paper in [Features::IMPROVED, Features::BASELINE] {
            assert_eq!(run(paper, 5).convergence.len(), 30);
        }
    }
}
