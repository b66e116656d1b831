//! The ant colony of Section 5.1: ants walk from the start to the goal choosing moves by Eq. (6),
//! the colony deposits pheromone by Eqs. (7)-(9), and the best path over all iterations wins.
//!
//! One loop serves every variant; [`Features`] switches the paper's improvements on and off.
//!
//! Dead ends: an ant whose every feasible neighbour is already on its tabu list steps back one cell
//! (keeping the dead-end cell tabu) and chooses again there. With the goal reachable, this
//! randomised depth-first walk always arrives, so no ant silently vanishes; each step back is counted.

use rand::Rng;

use crate::planner::adaptive::adaptive_factor;
use crate::planner::heuristic::{euclid, Heading, HeuristicParams, HeuristicTable};
use crate::planner::index::PathScore;
use crate::planner::moves::Direction;
use crate::planner::pheromone::{next_rho, Bounds, Pheromone};
use crate::planner::refined::{reoptimise, shortcut};
use crate::planner::transition::{roulette_with_sum, weight};
use crate::planner::{IterationStats, PlannerConfig};
use crate::terrain::{Cell, Grid};

/// Marks an infeasible move in the colony's neighbour table.
const NO_MOVE: u32 = u32::MAX;

/// Which parts of the algorithm are on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Features {
    /// η includes 1/d(i, j) (Eq. 12); off for the baseline.
    pub inverse_distance: bool,
    /// The adaptive factor μ of Eq. (5) multiplies the weights of Eq. (6).
    pub adaptive_factor: bool,
    /// Pheromone stays within [τ_min, τ_max] (Eqs. 10-11).
    pub bounded_pheromone: bool,
    /// ρ shrinks by σ each iteration down to ρ_min.
    pub shrinking_evaporation: bool,
    /// Refined: every ant's path is tightened by [`shortcut`] before it is scored and deposited.
    pub shortcut_paths: bool,
    /// Refined: the best-so-far path deposits `cfg.elite` ants' worth each iteration.
    pub elite_deposit: bool,
    /// Refined: the best-so-far path is re-optimised window by window each iteration ([`reoptimise`]).
    pub window_reoptimise: bool,
}

impl Features {
    /// The paper's improved algorithm.
    pub const IMPROVED: Features = Features {
        inverse_distance: true,
        adaptive_factor: true,
        bounded_pheromone: true,
        shrinking_evaporation: true,
        shortcut_paths: false,
        elite_deposit: false,
        window_reoptimise: false,
    };
    /// Li Li et al.'s multi-heuristic algorithm [25] as the paper describes it.
    pub const BASELINE: Features = Features {
        inverse_distance: false,
        adaptive_factor: false,
        bounded_pheromone: false,
        shrinking_evaporation: false,
        shortcut_paths: false,
        elite_deposit: false,
        window_reoptimise: false,
    };
    /// The product's refined colony: the improved algorithm plus the shortcut and the elite deposit
    /// (and geodesic [`Distances`], chosen by the caller).
    pub const REFINED: Features = Features {
        shortcut_paths: true,
        elite_deposit: true,
        window_reoptimise: true,
        ..Features::IMPROVED
    };
}

/// Distances the heuristics measure, in cells, per cell index.
#[derive(Debug, Clone)]
pub struct Distances {
    /// Distance from each cell to the goal (φ of Eq. 2, d_jE of Eq. 5).
    pub to_goal: Vec<f64>,
    /// Distance from the start to each cell (d_Aj of Eq. 5).
    pub from_start: Vec<f64>,
}

impl Distances {
    /// Straight-line distances between cell centres, as the paper uses.
    pub fn euclidean(grid: &Grid, start: Cell, goal: Cell) -> Self {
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
    pub dirs: Vec<Direction>,
    /// Steps back out of dead ends.
    pub dead_ends: usize,
}

/// What a colony run found.
#[derive(Debug, Clone)]
pub struct ColonyOutcome {
    /// The best path over all iterations (lowest S), start first.
    pub best: Vec<Cell>,
    /// Its measures.
    pub score: PathScore,
    /// The 1-based iteration that first found it.
    pub best_iteration: usize,
    /// Steps back out of dead ends, summed over all ants.
    pub dead_ends: usize,
    /// Best-so-far per iteration.
    pub convergence: Vec<IterationStats>,
}

/// Everything an ant needs to choose its moves, fixed for a run.
pub struct Colony<'a> {
    grid: &'a Grid,
    start: usize,
    goal: usize,
    cfg: &'a PlannerConfig,
    features: Features,
    /// Per cell and direction, [η^β·μ straight on, turning, at the start]: the part of Eq. (6) that
    /// does not change during a run, so that an ant's step only multiplies it by τ^α.
    fixed: Vec<[[f64; 3]; 8]>,
    /// Per cell and direction, the neighbour's index when the move is feasible, else [`NO_MOVE`].
    next: Vec<[u32; 8]>,
    pheromone: Pheromone,
    visited: Vec<u32>,
    stamp: u32,
}

impl<'a> Colony<'a> {
    /// Prepares a colony; the caller has checked start, goal, reachability and parameters.
    pub fn new(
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
        let table = HeuristicTable::new(grid, &distances.to_goal, &hp);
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
        let fixed = (0..grid.len())
            .map(|i| {
                let mut f = [[0.0; 3]; 8];
                for &(d, j, _) in table.moves(i) {
                    let m = mu[j as usize];
                    let prev_other = Direction::ALL[(d.index() + 1) % 8];
                    f[d.index()] = [
                        weight(1.0, table.eta(i, d, Heading::Moving(d)), m, 1.0, beta),
                        weight(
                            1.0,
                            table.eta(i, d, Heading::Moving(prev_other)),
                            m,
                            1.0,
                            beta,
                        ),
                        weight(1.0, table.eta(i, d, Heading::AtStart), m, 1.0, beta),
                    ];
                }
                f
            })
            .collect();
        let next = (0..grid.len())
            .map(|i| {
                let mut n = [NO_MOVE; 8];
                for &(d, j, _) in table.moves(i) {
                    n[d.index()] = j;
                }
                n
            })
            .collect();
        Self {
            grid,
            start: grid.index(start),
            goal: grid.index(goal),
            cfg,
            features,
            fixed,
            next,
            pheromone: Pheromone::new(grid.len(), cfg.tau0, cfg.alpha()),
            visited: vec![0; grid.len()],
            stamp: 0,
        }
    }

    /// The pheromone field (for tests and diagnostics).
    pub fn pheromone(&self) -> &Pheromone {
        &self.pheromone
    }

    /// Mutable pheromone, for variants that deposit extra trails.
    pub fn pheromone_mut(&mut self) -> &mut Pheromone {
        &mut self.pheromone
    }

    /// One ant walks from the start to the goal (Step 3 of Section 5.1), reusing `walk`'s buffers.
    pub fn walk<R: Rng + ?Sized>(&mut self, rng: &mut R, walk: &mut Walk) {
        walk.path.clear();
        walk.dirs.clear();
        walk.dead_ends = 0;
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.visited.fill(0);
            self.stamp = 1;
        }
        let stamp = self.stamp;
        // Disjoint borrows, so that the compiler sees the tables do not change during the walk.
        let Self {
            visited,
            next,
            fixed,
            pheromone,
            start,
            goal,
            ..
        } = self;
        walk.path.push(*start as u32);
        visited[*start] = stamp;
        let mut weights = [0.0f64; 8];
        let mut choice = [0u8; 8];
        while let Some(&cur) = walk.path.last() {
            let cur = cur as usize;
            if cur == *goal {
                return;
            }
            let case = match walk.dirs.last() {
                Some(_) => 1,
                None => 2,
            };
            let prev = walk.dirs.last().map_or(8, |d| d.index());
            let (nb, fx, tau) = (&next[cur], &fixed[cur], pheromone.weighted_row(cur));
            let mut n = 0;
            let mut sum = 0.0;
            let mut certain = None;
            for k in 0..8 {
                let j = nb[k];
                if j == NO_MOVE || visited[j as usize] == stamp {
                    continue;
                }
                let w = tau[k] * fx[k][if k == prev { 0 } else { case }];
                if w == f64::INFINITY {
                    // μ is infinite on the goal (Eq. 5): it takes all the probability.
                    certain = Some(k);
                    break;
                }
                weights[n] = w;
                sum += w;
                choice[n] = k as u8;
                n += 1;
            }
            let k = match certain {
                Some(k) => k,
                None if n == 0 => {
                    // Dead end: step back, leaving this cell tabu.
                    walk.dead_ends += 1;
                    walk.path.pop();
                    walk.dirs.pop();
                    continue;
                }
                None => choice[roulette_with_sum(&weights[..n], sum, rng)] as usize,
            };
            let j = nb[k];
            visited[j as usize] = stamp;
            walk.path.push(j);
            walk.dirs.push(Direction::ALL[k]);
        }
        // Only reachable when the goal is walled off, which the caller rules out first.
        debug_assert!(false, "an ant backtracked past the start: goal unreachable");
    }

    /// Eq. (7) for a walk, straight from its cell indices and directions (no allocation: this runs
    /// once per ant). Agrees with [`crate::planner::index::score`].
    pub fn score(&self, walk: &Walk) -> PathScore {
        let diagonals = walk.dirs.iter().filter(|d| d.is_diagonal()).count();
        let length_cells =
            (walk.dirs.len() - diagonals) as f64 + diagonals as f64 * std::f64::consts::SQRT_2;
        let turns = walk.dirs.windows(2).filter(|w| w[0] != w[1]).count();
        let heights = self.grid.heights();
        let n = walk.path.len() as f64;
        let mean = walk.path.iter().map(|i| heights[*i as usize]).sum::<f64>() / n;
        let var = walk
            .path
            .iter()
            .map(|i| (heights[*i as usize] - mean).powi(2))
            .sum::<f64>()
            / n;
        let height_sd_m = var.sqrt();
        let cfg = self.cfg;
        PathScore {
            length_cells,
            height_sd_m,
            turns,
            index: cfg.x * length_cells + cfg.y * height_sd_m + cfg.z * turns as f64,
        }
    }

    /// Runs `cfg.iterations` iterations of `cfg.ants` ants and returns the best path by S (Eq. 7).
    pub fn run<R: Rng + ?Sized>(&mut self, rng: &mut R) -> ColonyOutcome {
        let cfg = self.cfg;
        let bounds = self.features.bounded_pheromone.then_some(Bounds {
            min: cfg.tau_min,
            max: cfg.tau_max,
        });
        let mut rho = cfg.rho;
        let mut walk = Walk::default();
        let mut best = Walk::default();
        let mut best_score: Option<PathScore> = None;
        let mut best_iteration = 0;
        let mut dead_ends = 0;
        let mut convergence = Vec::with_capacity(cfg.iterations);
        let mut position = Vec::new();
        for t in 1..=cfg.iterations {
            for _ in 0..cfg.ants {
                self.walk(rng, &mut walk);
                dead_ends += walk.dead_ends;
                if self.features.shortcut_paths {
                    shortcut(self.grid, &mut walk, &mut position);
                }
                let s = self.score(&walk);
                self.pheromone.deposit(
                    &walk.path,
                    &walk.dirs,
                    cfg.q / s.index.max(f64::MIN_POSITIVE),
                );
                if best_score.is_none_or(|b| s.index < b.index) {
                    best_score = Some(s);
                    best_iteration = t;
                    std::mem::swap(&mut best, &mut walk);
                }
            }
            let mut bs = best_score.expect("at least one ant walked");
            if self.features.window_reoptimise {
                if let Some(better) = reoptimise(self.grid, &best) {
                    let s = self.score(&better);
                    if s.index < bs.index {
                        best = better;
                        bs = s;
                        best_score = Some(s);
                        best_iteration = t;
                    }
                }
            }
            if self.features.elite_deposit {
                let amount = cfg.elite * cfg.q / bs.index.max(f64::MIN_POSITIVE);
                self.pheromone.deposit(&best.path, &best.dirs, amount);
            }
            self.pheromone.update(rho, bounds);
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
        }
        ColonyOutcome {
            best: best
                .path
                .iter()
                .map(|i| self.grid.cell_at(*i as usize))
                .collect(),
            score: best_score.expect("at least one iteration ran"),
            best_iteration,
            dead_ends,
            convergence,
        }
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
        let mut colony = Colony::new(&grid, start, goal, &cfg, Features::IMPROVED, &d);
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
}
