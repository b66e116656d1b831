//! The optimum: the shortest 8-connected path under the same move rules (Steps 1-4), by A* from the
//! `pathfinding` crate, and the obstacle-aware distance field used by the refined colony.

use std::collections::BinaryHeap;

use pathfinding::prelude::astar;

use crate::planner::budget::{Budget, Stopped};
use crate::planner::moves;
use crate::terrain::{Cell, Grid};

/// Fixed-point scale for A* costs: integer costs keep A* exact; 10⁶ per cell leaves a rounding error
/// (< 10⁻⁶ cells per step) far below the smallest gap between two path lengths a + b√2.
const SCALE: f64 = 1e6;
const ORTHO: u64 = 1_000_000;
const DIAG: u64 = 1_414_214;

/// The shortest path from `start` to `goal` (both included) and its length in cells, or `None` when the
/// goal cannot be reached. The caller checks that start and goal are free cells of the grid.
pub fn shortest_path(grid: &Grid, start: Cell, goal: Cell) -> Option<(Vec<Cell>, f64)> {
    shortest_path_within(grid, start, goal, &|_| true)
}

/// [`shortest_path`] through cells for which `inside` holds only (start and goal must satisfy it).
pub(crate) fn shortest_path_within(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    inside: &dyn Fn(&Cell) -> bool,
) -> Option<(Vec<Cell>, f64)> {
    search(grid, start, goal, inside, &Budget::unlimited()).unwrap_or(None)
}

/// A* expansions between two looks at the budget (the clock is not free).
const EXPANSIONS_PER_CHECK: usize = 4096;

/// [`shortest_path`] that stops with [`Stopped`] once `budget` runs out.
pub(crate) fn shortest_path_within_budget(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    budget: &Budget,
) -> Result<Option<(Vec<Cell>, f64)>, Stopped> {
    search(grid, start, goal, &|_| true, budget)
}

fn search(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    inside: &dyn Fn(&Cell) -> bool,
    budget: &Budget,
) -> Result<Option<(Vec<Cell>, f64)>, Stopped> {
    // Once stopped, every expansion has no successors: the open set drains and A* returns.
    let expansions = std::cell::Cell::new(0usize);
    let stopped = std::cell::Cell::new(None);
    let octile = |c: &Cell| {
        let dr = c.row.abs_diff(goal.row) as u64;
        let dc = c.col.abs_diff(goal.col) as u64;
        let (lo, hi) = (dr.min(dc), dr.max(dc));
        lo * (DIAG - 1) + (hi - lo) * ORTHO
    };
    let found = astar(
        &start,
        |c| {
            // Checked before the first expansion and every EXPANSIONS_PER_CHECK after it.
            let n = expansions.get();
            expansions.set(n + 1);
            if stopped.get().is_none() && n.is_multiple_of(EXPANSIONS_PER_CHECK) {
                stopped.set(budget.check(n, "A* expansions").err());
            }
            if stopped.get().is_some() {
                return Vec::new();
            }
            moves::moves(grid, *c)
                .filter(|(n, _, _)| inside(n))
                .map(|(n, d, _)| (n, if d.is_diagonal() { DIAG } else { ORTHO }))
                .collect::<Vec<_>>()
        },
        octile,
        |c| *c == goal,
    );
    if let Some(s) = stopped.get() {
        return Err(s);
    }
    Ok(found.map(|(path, _)| {
        let len = moves::path_length_cells(&path);
        (path, len)
    }))
}

/// The length in cells of the shortest path from every cell to `target` under the move rules
/// (Dijkstra from `target`, moves reversed); `f64::INFINITY` where `target` cannot be reached.
///
/// The move rules are symmetric (a step and its reverse are both feasible or both not), so the
/// distance *to* the target equals the distance *from* it.
pub fn distance_field(grid: &Grid, target: Cell) -> Vec<f64> {
    let mut dist = vec![u64::MAX; grid.len()];
    let mut heap = BinaryHeap::new();
    let t = grid.index(target);
    dist[t] = 0;
    heap.push(std::cmp::Reverse((0u64, t)));
    while let Some(std::cmp::Reverse((d, i))) = heap.pop() {
        if d > dist[i] {
            continue;
        }
        for (n, dir, _) in moves::moves(grid, grid.cell_at(i)) {
            let j = grid.index(n);
            let nd = d + if dir.is_diagonal() { DIAG } else { ORTHO };
            if nd < dist[j] {
                dist[j] = nd;
                heap.push(std::cmp::Reverse((nd, j)));
            }
        }
    }
    dist.into_iter()
        .map(|d| {
            if d == u64::MAX {
                f64::INFINITY
            } else {
                d as f64 / SCALE
            }
        })
        .collect()
}

/// Whether `goal` can be reached from `start` (a flood fill over the move rules).
pub fn reachable(grid: &Grid, start: Cell, goal: Cell) -> bool {
    let mut seen = vec![false; grid.len()];
    seen[grid.index(start)] = true;
    let mut stack = vec![start];
    while let Some(c) = stack.pop() {
        if c == goal {
            return true;
        }
        for (n, _, _) in moves::moves(grid, c) {
            let j = grid.index(n);
            if !seen[j] {
                seen[j] = true;
                stack.push(n);
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn open_grid_takes_the_octile_distance() {
        let g = Grid::flat(5, 8);
        let (p, len) = shortest_path(&g, Cell::new(0, 0), Cell::new(4, 7)).unwrap();
        assert_relative_eq!(len, 4.0 * 2f64.sqrt() + 3.0);
        assert_eq!(p.first(), Some(&Cell::new(0, 0)));
        assert_eq!(p.last(), Some(&Cell::new(4, 7)));
        assert!(moves::is_valid_path(&g, &p));
    }

    #[test]
    fn a_wall_forces_a_detour_and_no_corner_cutting() {
        // Wall in column 1 except the bottom row.
        let mut g = Grid::flat(4, 3);
        for r in 0..3 {
            g.set_blocked(Cell::new(r, 1), true);
        }
        let (p, len) = shortest_path(&g, Cell::new(0, 0), Cell::new(0, 2)).unwrap();
        // Down to row 3 (3 steps), across (2), up (3): diagonals would cut the wall's corner.
        assert_relative_eq!(len, 8.0);
        assert!(moves::is_valid_path(&g, &p));
        let field = distance_field(&g, Cell::new(0, 2));
        assert_relative_eq!(field[g.index(Cell::new(0, 0))], 8.0, epsilon = 1e-5);
        assert!(field[g.index(Cell::new(1, 1))].is_infinite());
    }

    #[test]
    fn walled_off_goal_is_unreachable() {
        let mut g = Grid::flat(3, 3);
        for c in 0..3 {
            g.set_blocked(Cell::new(1, c), true);
        }
        assert!(!reachable(&g, Cell::new(0, 0), Cell::new(2, 2)));
        assert!(shortest_path(&g, Cell::new(0, 0), Cell::new(2, 2)).is_none());
        assert!(reachable(&g, Cell::new(0, 0), Cell::new(0, 2)));
    }
}
