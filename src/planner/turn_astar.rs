//! The exact optimum of the additive part of the comprehensive index S (Eq. 7): the path that
//! minimises `x · length + z · turns` under the move rules (Steps 1-4), by A* (the `pathfinding`
//! crate) over (cell, direction of arrival) states. S also has `y · σ_h`, the standard deviation of
//! the heights along the path, which no per-step cost can express: the refined colony starts from
//! this path as its best-so-far and improves S from there (see `crate::planner::refined`).
//!
//! Equal-length 8-connected paths differ in how they order their straight and diagonal steps, and
//! so in their turns: on paper-30x30 the optimal length comes with 10 to 18 turns. Ants find the
//! fewer-turn orders late (iterations 20-29 on some seeds); this search finds the fewest at once.

use pathfinding::prelude::astar;

use crate::planner::budget::{Budget, Stopped};
use crate::planner::colony::Walk;
use crate::planner::moves::Direction;

/// A* expansions between two looks at the budget.
const EXPANSIONS_PER_CHECK: usize = 4096;
/// Fixed-point scale of the larger of `x` and `z`: integer costs keep A* exact up to a rounding of
/// 10⁻⁶ of a cell per step.
const SCALE: f64 = 1e6;
/// The "no direction yet" of the start state: the first step is never a turn.
const NO_DIRECTION: u8 = 8;

/// The path from cell index `start` to `goal` that minimises `x · length_cells + z · turns`, as a
/// [`Walk`] (no dead ends), or `None` when the goal cannot be reached. `next` is the grid's
/// [`crate::planner::moves::neighbour_table`]; `to_goal` is the shortest length in cells from each
/// cell to the goal ([`crate::planner::astar::distance_field`], any large value where the goal is
/// out of reach), the search's heuristic: exact for the length, so that only the turns are left to
/// search. `x` and `z` are the index weights of Eq. (7), finite and ≥ 0. Stops with [`Stopped`]
/// once `budget` runs out (checked every few thousand expansions). The path is simple: with `x` or
/// `z` above 0, a loop only adds length and turns.
pub fn least_length_and_turns(
    next: &[[u32; 8]],
    start: usize,
    goal: usize,
    x: f64,
    z: f64,
    to_goal: &[f64],
    budget: &Budget,
) -> Result<Option<Walk>, Stopped> {
    let top = x.max(z);
    if !(top > 0.0 && top.is_finite()) {
        return Ok(None);
    }
    // Scaled so that the larger weight is SCALE: sums stay far below u64::MAX on any grid.
    let per_cell = SCALE * x / top;
    let ortho = per_cell.round() as u64;
    let diag = (per_cell * std::f64::consts::SQRT_2).round() as u64;
    let turn = (SCALE * z / top).round() as u64;
    // One unit per cell below the exact length (more than a step's rounding), so that it never
    // overestimates; capped where the goal is out of reach (infinite or "far"): no sum overflows.
    let shaved = (per_cell - 1.0).max(0.0);
    let remaining = |&(i, _): &(u32, u8)| (to_goal[i as usize].min(1e12) * shaved) as u64;
    let expansions = std::cell::Cell::new(0usize);
    let stopped = std::cell::Cell::new(None);
    let found = astar(
        &(start as u32, NO_DIRECTION),
        |&(i, from)| {
            let n = expansions.get();
            expansions.set(n + 1);
            if stopped.get().is_none() && n.is_multiple_of(EXPANSIONS_PER_CHECK) {
                stopped.set(budget.check(n, "A* expansions").err());
            }
            let row = if stopped.get().is_some() {
                [u32::MAX; 8]
            } else {
                next[i as usize]
            };
            (0..8u8).filter_map(move |k| {
                let j = row[k as usize];
                ((j as usize) < next.len()).then(|| {
                    let step = if Direction::ALL[k as usize].is_diagonal() {
                        diag
                    } else {
                        ortho
                    };
                    let turning = from != NO_DIRECTION && from != k;
                    ((j, k), step + if turning { turn } else { 0 })
                })
            })
        },
        remaining,
        |&(i, _)| i as usize == goal,
    );
    if let Some(s) = stopped.get() {
        return Err(s);
    }
    Ok(found.map(|(states, _)| Walk {
        path: states.iter().map(|(i, _)| *i).collect(),
        dirs: states[1..]
            .iter()
            .map(|(_, k)| Direction::ALL[*k as usize])
            .collect(),
        dead_ends: 0,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::astar::{distance_field, shortest_path};
    use crate::planner::moves::{self, neighbour_table};
    use crate::terrain::{Cell, Grid};

    fn run(g: &Grid, a: Cell, b: Cell, x: f64, z: f64) -> Option<(Vec<Cell>, usize)> {
        let w = least_length_and_turns(
            &neighbour_table(g),
            g.index(a),
            g.index(b),
            x,
            z,
            &distance_field(g, b),
            &Budget::unlimited(),
        )
        .unwrap()?;
        let turns = w.dirs.windows(2).filter(|p| p[0] != p[1]).count();
        Some((
            w.path.iter().map(|i| g.cell_at(*i as usize)).collect(),
            turns,
        ))
    }

    #[test]
    fn an_open_grid_takes_one_turn_at_the_shortest_length() {
        let g = Grid::flat(9, 14);
        let (p, turns) = run(&g, Cell::new(0, 0), Cell::new(8, 13), 1.0, 0.1).unwrap();
        assert!(moves::is_valid_path(&g, &p));
        let (_, best) = shortest_path(&g, Cell::new(0, 0), Cell::new(8, 13)).unwrap();
        assert!((moves::path_length_cells(&p) - best).abs() < 1e-9);
        assert_eq!(turns, 1);
    }

    /// The least `x · length + z · turns` over every simple path, by depth-first enumeration.
    fn brute_force(g: &Grid, next: &[[u32; 8]], a: usize, b: usize, x: f64, z: f64) -> Option<f64> {
        // A test's depth-first search: its state is plainer as arguments than as a struct.
        #[allow(clippy::too_many_arguments)]
        fn go(
            next: &[[u32; 8]],
            at: usize,
            from: u8,
            goal: usize,
            cost: f64,
            seen: &mut Vec<bool>,
            w: (f64, f64),
            best: &mut Option<f64>,
        ) {
            if at == goal {
                *best = Some(best.map_or(cost, |b: f64| b.min(cost)));
                return;
            }
            for k in 0..8u8 {
                let j = next[at][k as usize] as usize;
                if j < next.len() && !seen[j] {
                    let step = if Direction::ALL[k as usize].is_diagonal() {
                        std::f64::consts::SQRT_2
                    } else {
                        1.0
                    };
                    let turn = f64::from(u8::from(from != NO_DIRECTION && from != k));
                    seen[j] = true;
                    go(
                        next,
                        j,
                        k,
                        goal,
                        cost + w.0 * step + w.1 * turn,
                        seen,
                        w,
                        best,
                    );
                    seen[j] = false;
                }
            }
        }
        let mut seen = vec![false; g.len()];
        seen[a] = true;
        let mut best = None;
        go(next, a, NO_DIRECTION, b, 0.0, &mut seen, (x, z), &mut best);
        best
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]

        /// On 4 × 4 grids with random obstacles, the search's cost is the least over every simple
        /// path (each x, z including 0), and its path is a valid simple walk of that cost.
        #[test]
        fn no_simple_path_costs_less(
            blocked in proptest::collection::vec(proptest::bool::weighted(0.3), 16),
            x in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0f64..3.0],
            z in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0f64..3.0],
        ) {
            proptest::prop_assume!(x + z > 0.0);
            let mut g = Grid::flat(4, 4);
            for (i, b) in blocked.iter().enumerate() {
                g.set_blocked(g.cell_at(i), *b && i != 0 && i != 15);
            }
            let next = neighbour_table(&g);
            let exact = brute_force(&g, &next, 0, 15, x, z);
            let found = run(&g, Cell::new(0, 0), Cell::new(3, 3), x, z);
            proptest::prop_assert_eq!(exact.is_some(), found.is_some());
            if let (Some(exact), Some((p, turns))) = (exact, found) {
                proptest::prop_assert!(moves::is_valid_path(&g, &p), "{:?}", p);
                let cost = x * moves::path_length_cells(&p) + z * turns as f64;
                proptest::prop_assert!((cost - exact).abs() < 1e-5, "{} against {}", cost, exact);
            }
        }
    }

    #[test]
    fn an_unreachable_goal_gives_none() {
        let mut g = Grid::flat(3, 3);
        for c in 0..3 {
            g.set_blocked(Cell::new(1, c), true);
        }
        assert!(run(&g, Cell::new(0, 0), Cell::new(2, 2), 1.0, 0.1).is_none());
    }
}
