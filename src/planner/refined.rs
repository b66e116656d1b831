//! The product's default planner: the paper's improved colony plus five additions, each of which the
//! reproduction showed to be needed to land next to the optimum:
//!
//! 0. **A known best to start from.** Before any ant walks, the colony's best-so-far is the exact
//!    optimum of S without its height term, `x · length + z · turns`
//!    ([`crate::planner::turn_astar`]); the ants and the steps below only ever improve on it (by the
//!    heights' spread σ_h, Eq. 7), and the run stops once `stall_iterations` pass without a better
//!    best. At DEM scale ([`crate::planner::corridor`]) the A* guide's piece plays that part.
//! 1. **Geodesic distances.** φ (Eq. 2) and μ (Eq. 5) measure the distance to the goal and from the
//!    start along feasible moves (a Dijkstra distance field), not in a straight line, so concave
//!    obstacles facing the start no longer lure the ants into them.
//! 2. **Shortcut local search.** Every ant's path is tightened before it is scored: whenever a later
//!    cell of the path is a feasible move away, the loop in between is cut.
//! 3. **Elite deposit.** The best-so-far path deposits `elite` extra ants' worth of pheromone each
//!    iteration (the elitist ant system), so the colony keeps refining around it.
//! 4. **Window re-optimisation.** Each iteration, the best-so-far path is swept with overlapping
//!    windows of [`WINDOW_CELLS`] cells; a window whose ends an A* inside the window's bounding box
//!    (plus a margin) joins more cheaply is replaced. This memetic step is what lets the colony finish
//!    large real-terrain maps near the optimum with 50 ants × 30 iterations.

use crate::planner::astar::distance_field;
use crate::planner::budget::{Budget, Stopped};
use crate::planner::colony::{Distances, Walk};
use crate::planner::moves::{self, Direction};
use crate::terrain::{Cell, Grid};

/// Reusable buffers for [`shortcut`], which runs once per ant.
#[derive(Debug, Clone, Default)]
pub(crate) struct ShortcutScratch {
    /// 1 + the position on the path being cut of each cell index, 0 off the path (and left all 0).
    position: Vec<u32>,
    path: Vec<u32>,
    dirs: Vec<Direction>,
}

/// Cuts every detour of a walk: from each cell, jumps to the last later cell of the path that is a
/// feasible move away. The result is a valid path from the same start to the same goal, never longer.
/// `next` is the grid's [`moves::neighbour_table`]; the walk must not repeat a cell.
pub(crate) fn shortcut(next: &[[u32; 8]], walk: &mut Walk, scratch: &mut ShortcutScratch) {
    let path = &walk.path;
    if path.len() < 3 {
        return;
    }
    let ShortcutScratch {
        position,
        path: out,
        dirs,
    } = scratch;
    // One slot more than the grid: the index an infeasible move points at, never on a path.
    position.resize(next.len() + 1, 0);
    for (k, i) in path.iter().enumerate() {
        position[*i as usize] = k as u32 + 1;
    }
    out.clear();
    dirs.clear();
    let mut k = 0;
    out.push(path[0]);
    while k + 1 < path.len() {
        // The neighbour furthest along the path, at least the next cell: position and direction
        // packed into one key, so that the largest key wins without a branch. Only for the cells
        // the cut path lands on (often half the walk or less); the eight loads are independent.
        let row = &next[path[k] as usize];
        let key: [u32; 8] = std::array::from_fn(|d| position[row[d] as usize] << 3 | d as u32);
        let max = u32::max;
        let key = max(
            max(max(key[0], key[1]), max(key[2], key[3])),
            max(max(key[4], key[5]), max(key[6], key[7])),
        );
        debug_assert!(key >> 3 > k as u32 + 1, "the next cell is a neighbour");
        k = (key >> 3) as usize - 1;
        out.push(path[k]);
        dirs.push(Direction::ALL[(key & 7) as usize]);
    }
    for i in path {
        position[*i as usize] = 0;
    }
    std::mem::swap(&mut walk.path, out);
    std::mem::swap(&mut walk.dirs, dirs);
}

/// Cells per window of [`reoptimise`].
const WINDOW_CELLS: usize = 16;
/// Cells added around a window's bounding box in which [`reoptimise`] may reroute.
const WINDOW_MARGIN: usize = 3;

/// One sweep of window re-optimisation over a walk (cell indices). Returns the shorter walk, or
/// `None` when no window could be shortened. The result is a valid simple path with the same ends.
/// `next` is the grid's [`moves::neighbour_table`]. `budget` is checked once per window.
pub(crate) fn reoptimise(
    grid: &Grid,
    next: &[[u32; 8]],
    walk: &Walk,
    budget: &Budget,
) -> Result<Option<Walk>, Stopped> {
    let mut path: Vec<Cell> = walk
        .path
        .iter()
        .map(|i| grid.cell_at(*i as usize))
        .collect();
    let mut improved = false;
    let mut i = 0;
    while i + 2 < path.len() {
        budget.check(i / (WINDOW_CELLS / 2), "windows")?;
        let j = (i + WINDOW_CELLS).min(path.len() - 1);
        let (a, b) = (path[i], path[j]);
        let old = moves::path_length_cells(&path[i..=j]);
        let (r0, r1, c0, c1) = path[i..=j]
            .iter()
            .fold((usize::MAX, 0, usize::MAX, 0), |(r0, r1, c0, c1), c| {
                (r0.min(c.row), r1.max(c.row), c0.min(c.col), c1.max(c.col))
            });
        let (r0, c0) = (
            r0.saturating_sub(WINDOW_MARGIN),
            c0.saturating_sub(WINDOW_MARGIN),
        );
        let (r1, c1) = (r1 + WINDOW_MARGIN, c1 + WINDOW_MARGIN);
        let inside = |c: &Cell| (r0..=r1).contains(&c.row) && (c0..=c1).contains(&c.col);
        if let Some((sub, len)) = crate::planner::astar::shortest_path_within(grid, a, b, &inside) {
            if len < old - 1e-9 {
                path.splice(i..=j, sub);
                remove_loops(&mut path);
                improved = true;
            }
        }
        i += WINDOW_CELLS / 2;
    }
    if !improved {
        return Ok(None);
    }
    let mut out = Walk {
        path: path.iter().map(|c| grid.index(*c) as u32).collect(),
        dirs: path
            .windows(2)
            .map(|w| Direction::between(w[0], w[1]).expect("A* and loop removal keep 8-neighbours"))
            .collect(),
        dead_ends: walk.dead_ends,
    };
    shortcut(next, &mut out, &mut ShortcutScratch::default());
    Ok(Some(out))
}

/// Cuts every loop of a path: when a cell comes back, everything between its two visits goes.
pub(crate) fn remove_loops(path: &mut Vec<Cell>) {
    let mut seen = std::collections::HashMap::with_capacity(path.len());
    let mut out: Vec<Cell> = Vec::with_capacity(path.len());
    for c in path.iter() {
        if let Some(&k) = seen.get(c) {
            for gone in out.drain(k + 1..) {
                seen.remove(&gone);
            }
        } else {
            seen.insert(*c, out.len());
            out.push(*c);
        }
    }
    *path = out;
}

/// Geodesic distances for φ and μ: shortest feasible-move distances to the goal and from the start.
/// Cells that cannot reach the goal get a large finite distance, so that Eq. (2) stays finite.
pub(crate) fn geodesic_distances(grid: &Grid, start: Cell, goal: Cell) -> Distances {
    let cap = |mut v: Vec<f64>| {
        let far = 2.0 * grid.len() as f64;
        v.iter_mut()
            .filter(|d| !d.is_finite())
            .for_each(|d| *d = far);
        v
    };
    Distances {
        to_goal: cap(distance_field(grid, goal)),
        from_start: cap(distance_field(grid, start)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk_of(grid: &Grid, cells: &[Cell]) -> Walk {
        Walk {
            path: cells.iter().map(|c| grid.index(*c) as u32).collect(),
            dirs: cells
                .windows(2)
                .map(|w| Direction::between(w[0], w[1]).unwrap())
                .collect(),
            dead_ends: 0,
        }
    }

    #[test]
    fn shortcut_cuts_a_detour() {
        let g = Grid::flat(3, 3);
        // (0,0) -> (1,0) -> (1,1) -> (0,1) -> (0,2): (0,0) and (0,1) are neighbours.
        let p = [
            Cell::new(0, 0),
            Cell::new(1, 0),
            Cell::new(1, 1),
            Cell::new(0, 1),
            Cell::new(0, 2),
        ];
        let mut w = walk_of(&g, &p);
        shortcut(
            &moves::neighbour_table(&g),
            &mut w,
            &mut ShortcutScratch::default(),
        );
        let cells: Vec<Cell> = w.path.iter().map(|i| g.cell_at(*i as usize)).collect();
        assert!(moves::is_valid_path(&g, &cells));
        assert_eq!(cells.first(), Some(&Cell::new(0, 0)));
        assert_eq!(cells.last(), Some(&Cell::new(0, 2)));
        assert!(moves::path_length_cells(&cells) <= 2.0 + 1e-9, "{cells:?}");
    }

    #[test]
    fn loops_are_cut() {
        let mut p = vec![
            Cell::new(0, 0),
            Cell::new(0, 1),
            Cell::new(1, 1),
            Cell::new(0, 1),
            Cell::new(0, 2),
        ];
        remove_loops(&mut p);
        assert_eq!(p, vec![Cell::new(0, 0), Cell::new(0, 1), Cell::new(0, 2)]);
    }

    #[test]
    fn reoptimise_straightens_a_detour() {
        let g = Grid::flat(5, 8);
        // A detour along row 0 down to row 4 and back up, from (0,0) to (0,7).
        let mut cells: Vec<Cell> = (0..5).map(|r| Cell::new(r, 0)).collect();
        cells.extend((1..8).map(|c| Cell::new(4, c)));
        cells.extend((0..4).rev().map(|r| Cell::new(r, 7)));
        let w = walk_of(&g, &cells);
        let better = reoptimise(&g, &moves::neighbour_table(&g), &w, &Budget::unlimited())
            .unwrap()
            .expect("shorter");
        let out: Vec<Cell> = better.path.iter().map(|i| g.cell_at(*i as usize)).collect();
        assert!(moves::is_valid_path(&g, &out));
        assert_eq!(
            (out[0], *out.last().unwrap()),
            (Cell::new(0, 0), Cell::new(0, 7))
        );
        assert!(moves::path_length_cells(&out) < moves::path_length_cells(&cells));
        assert_eq!(
            reoptimise(
                &g,
                &moves::neighbour_table(&g),
                &walk_of(&g, &out),
                &Budget::unlimited()
            )
            .unwrap()
            .map(|w| w.path.len()),
            None
        );
    }

    #[test]
    fn shortcut_respects_corners() {
        let mut g = Grid::flat(3, 3);
        g.set_blocked(Cell::new(0, 1), true);
        // Around the obstacle: (0,0) (1,0) (1,1) (1,2) (0,2); (1,1)->(0,2) would cut its corner.
        let p = [
            Cell::new(0, 0),
            Cell::new(1, 0),
            Cell::new(1, 1),
            Cell::new(1, 2),
            Cell::new(0, 2),
        ];
        let mut w = walk_of(&g, &p);
        shortcut(
            &moves::neighbour_table(&g),
            &mut w,
            &mut ShortcutScratch::default(),
        );
        let cells: Vec<Cell> = w.path.iter().map(|i| g.cell_at(*i as usize)).collect();
        assert!(moves::is_valid_path(&g, &cells), "{cells:?}");
        assert_eq!(cells.len(), 5);
    }
}
