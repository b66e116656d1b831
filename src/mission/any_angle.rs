//! Any-angle smoothing (`smoothing: line-of-sight`): flown legs that are not tied to the planned
//! grid path.
//!
//! Joining only cells of the planned path (the greedy string pull of
//! [`smooth_line_of_sight`]) keeps the stair-steps'
//! detours wherever the path hugs an obstacle at an angle. This pass searches again around the
//! planned path, any angle between cell centres:
//!
//! 1. **Theta\*** (Nash, Daniel, Koenig & Felner 2007) over the cells within `BAND_CELLS` of the
//!    planned path: a cell's parent may be any earlier cell it sees, so legs take any direction.
//! 2. **Tightening**: each interior waypoint moves to the cell centre nearby (within
//!    `NUDGE_CELLS`) that shortens its two legs most, and drops out when its neighbours see each
//!    other, until nothing changes (at most `NUDGE_ROUNDS` sweeps).
//! 3. The shorter of that and the greedy string pull of the planned path is kept, so the pass is
//!    never worse than joining the planned cells.
//!
//! A leg *sees* from one cell centre to another when no cell it comes within
//! `SEE_RADIUS_CELLS` of is
//!
//! * an obstacle (the paper's half-cell margin, the rule of [`corridor`](crate::mission::corridor),
//!   with a little to spare so that the positions' rounding to 1e-7° never brings a leg inside it), or
//! * higher than the highest terrain the planned path flies over: the smoothed path never makes the
//!   vehicle climb above what the planned path needed.
//!
//! Legs between cell centres never leave the grid (a centre is half a cell inside it). Lengths are
//! ground metres (the grid's cell size east and north; cells need not be square), so the pass
//! minimises what is flown. Work is bounded by the band: O(band cells × 8) sight tests, each
//! proportional to the leg's length.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::mission::corridor::{GRAZE_TOLERANCE_CELLS, MARGIN_CELLS};
use crate::mission::waypoints::{dedup, leg_terrain, smooth_line_of_sight};
use crate::terrain::{Cell, Grid};

/// Cells (Chebyshev distance) around the planned path in which the search may route.
const BAND_CELLS: usize = 12;
/// How far (cells, Chebyshev) tightening may move a waypoint in one step.
const NUDGE_CELLS: usize = 2;
/// Most sweeps of tightening.
const NUDGE_ROUNDS: usize = 16;
/// A leg must stay this far (cells) from every cell it may not fly over: the corridor's radius
/// (half a cell less its graze tolerance) plus 0.002 cells for the rounding of the positions.
const SEE_RADIUS_CELLS: f64 = MARGIN_CELLS - GRAZE_TOLERANCE_CELLS + 0.002;

/// Any-angle smoothing of a planned path of cells (see the module documentation). The result
/// starts and ends like the input; every leg between consecutive cells sees. Cells must be on the
/// grid and consecutive cells must be feasible planner moves.
pub fn smooth_any_angle(grid: &Grid, cells: &[Cell]) -> Vec<Cell> {
    let cells = dedup(cells);
    let greedy = smooth_line_of_sight(grid, &cells);
    if cells.len() <= 2 {
        return greedy;
    }
    let sight = Sight::new(grid, &cells);
    let Some(theta) = theta_star(&sight, &cells) else {
        return greedy;
    };
    let tight = tighten(&sight, theta);
    if sight.path_m(&tight) < sight.path_m(&greedy) - 1e-9 {
        tight
    } else {
        greedy
    }
}

/// What a leg may not come near, and the metric.
struct Sight {
    rows: usize,
    cols: usize,
    /// Per cell: an obstacle, or higher than the planned path's highest terrain.
    bad: Vec<bool>,
    /// Per cell: some cell of its 3 × 3 neighbourhood is bad.
    near: Vec<bool>,
    /// Ground metres of one cell east-west and north-south.
    east_m: f64,
    north_m: f64,
}

impl Sight {
    fn new(grid: &Grid, path: &[Cell]) -> Self {
        let highest = path
            .windows(2)
            .map(|w| leg_terrain(grid, w[0], w[1]).highest_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let (rows, cols) = (grid.rows(), grid.cols());
        let bad: Vec<bool> = grid
            .obstacles()
            .iter()
            .zip(grid.heights())
            .map(|(b, h)| *b || *h > highest)
            .collect();
        let mut near = vec![false; bad.len()];
        for (i, _) in bad.iter().enumerate().filter(|(_, b)| **b) {
            let (r, c) = (i / cols, i % cols);
            for rr in r.saturating_sub(1)..=(r + 1).min(rows - 1) {
                for cc in c.saturating_sub(1)..=(c + 1).min(cols - 1) {
                    near[rr * cols + cc] = true;
                }
            }
        }
        let (east_m, north_m) = grid.cell_size_m().unwrap_or((1.0, 1.0));
        Self {
            rows,
            cols,
            bad,
            near,
            east_m,
            north_m,
        }
    }

    /// Ground metres between two cell centres.
    fn dist_m(&self, a: Cell, b: Cell) -> f64 {
        let dr = (b.row as f64 - a.row as f64) * self.north_m;
        let dc = (b.col as f64 - a.col as f64) * self.east_m;
        dr.hypot(dc)
    }

    fn path_m(&self, path: &[Cell]) -> f64 {
        path.windows(2).map(|w| self.dist_m(w[0], w[1])).sum()
    }

    /// Whether the straight leg between the centres of `a` and `b` stays [`SEE_RADIUS_CELLS`] from
    /// every bad cell. Samples the leg at most a quarter cell apart along its longer axis; every
    /// cell within the radius of the leg is then in the 3 × 3 neighbourhood of a sample's cell
    /// (a sample is within 0.18 cells of every point of the leg, 0.49 + 0.18 < 1), and those that
    /// are bad are tested exactly.
    fn sees(&self, a: Cell, b: Cell) -> bool {
        let (ay, ax) = (a.row as f64 + 0.5, a.col as f64 + 0.5);
        let (by, bx) = (b.row as f64 + 0.5, b.col as f64 + 0.5);
        let (dy, dx) = (by - ay, bx - ax);
        let n = ((dy.abs().max(dx.abs()) * 4.0).ceil() as usize).max(1);
        let mut last = usize::MAX;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            // Between two centres on the grid every sample is on it, so non-negative: `as`
            // truncates like floor (which, without SSE4.1, is a call into libm).
            let (r, c) = (
                ((ay + dy * t) as usize).min(self.rows - 1),
                ((ax + dx * t) as usize).min(self.cols - 1),
            );
            let i = r * self.cols + c;
            if i == last || !self.near[i] {
                continue;
            }
            last = i;
            for rr in r.saturating_sub(1)..=(r + 1).min(self.rows - 1) {
                for cc in c.saturating_sub(1)..=(c + 1).min(self.cols - 1) {
                    if self.bad[rr * self.cols + cc]
                        && segment_square_distance((ay, ax), (by, bx), rr as f64, cc as f64)
                            <= SEE_RADIUS_CELLS
                    {
                        return false;
                    }
                }
            }
        }
        true
    }
}

/// Distance (cells) from the segment `p`–`q` (row, col) to the unit square of the cell at
/// (`row`, `col`): 0 when they meet, else the least of the ends' distances to the square and the
/// square's corners' distances to the segment (for a segment and a convex polygon apart, the
/// closest pair always has one of those).
fn segment_square_distance(p: (f64, f64), q: (f64, f64), row: f64, col: f64) -> f64 {
    let (y0, y1, x0, x1) = (row, row + 1.0, col, col + 1.0);
    if segment_meets_box(p, q, y0, y1, x0, x1) {
        return 0.0;
    }
    let point_box = |(y, x): (f64, f64)| {
        let dy = (y0 - y).max(y - y1).max(0.0);
        let dx = (x0 - x).max(x - x1).max(0.0);
        dy.hypot(dx)
    };
    let (dy, dx) = (q.0 - p.0, q.1 - p.1);
    let len2 = dy * dy + dx * dx;
    let point_seg = |(y, x): (f64, f64)| {
        let t = if len2 == 0.0 {
            0.0
        } else {
            (((y - p.0) * dy + (x - p.1) * dx) / len2).clamp(0.0, 1.0)
        };
        (y - (p.0 + t * dy)).hypot(x - (p.1 + t * dx))
    };
    [(y0, x0), (y0, x1), (y1, x0), (y1, x1)]
        .into_iter()
        .map(point_seg)
        .fold(point_box(p).min(point_box(q)), f64::min)
}

/// Liang–Barsky: whether the segment `p`–`q` meets the closed box.
fn segment_meets_box(p: (f64, f64), q: (f64, f64), y0: f64, y1: f64, x0: f64, x1: f64) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (s, d, lo, hi) in [(p.0, q.0 - p.0, y0, y1), (p.1, q.1 - p.1, x0, x1)] {
        if d == 0.0 {
            if s < lo || s > hi {
                return false;
            }
        } else {
            let (a, b) = ((lo - s) / d, (hi - s) / d);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    t0 <= t1
}

/// Theta\* from the path's first cell to its last over the band around it. `None` only if the goal
/// is not reached, which the planned path (inside the band, every step seeing) rules out.
fn theta_star(sight: &Sight, path: &[Cell]) -> Option<Vec<Cell>> {
    let (rows, cols) = (sight.rows, sight.cols);
    let idx = |c: Cell| c.row * cols + c.col;
    let at = |i: usize| Cell::new(i / cols, i % cols);
    let mut band = vec![false; rows * cols];
    for c in path {
        for r in c.row.saturating_sub(BAND_CELLS)..=(c.row + BAND_CELLS).min(rows - 1) {
            let row = &mut band[r * cols..(r + 1) * cols];
            let lo = c.col.saturating_sub(BAND_CELLS);
            row[lo..=(c.col + BAND_CELLS).min(cols - 1)].fill(true);
        }
    }
    let (start, goal) = (path[0], *path.last()?);
    let mut g = vec![f64::INFINITY; rows * cols];
    let mut parent = vec![u32::MAX; rows * cols];
    let mut closed = vec![false; rows * cols];
    let h = |c: Cell| sight.dist_m(c, goal);
    // f64 keys as ordered bits: lengths are finite and non-negative.
    let mut open = BinaryHeap::new();
    g[idx(start)] = 0.0;
    parent[idx(start)] = idx(start) as u32;
    open.push(Reverse((h(start).to_bits(), idx(start) as u32)));
    while let Some(Reverse((_, s))) = open.pop() {
        let s = s as usize;
        if closed[s] {
            continue;
        }
        closed[s] = true;
        if s == idx(goal) {
            break;
        }
        let sc = at(s);
        let p = parent[s] as usize;
        let pc = at(p);
        for dr in -1isize..=1 {
            for dc in -1isize..=1 {
                let (Some(r), Some(c)) =
                    (sc.row.checked_add_signed(dr), sc.col.checked_add_signed(dc))
                else {
                    continue;
                };
                if (dr, dc) == (0, 0) || r >= rows || c >= cols {
                    continue;
                }
                let n = r * cols + c;
                if closed[n] || !band[n] || sight.bad[n] {
                    continue;
                }
                let nc = at(n);
                if !sight.sees(sc, nc) {
                    continue;
                }
                let (par, cand) = if p != s && sight.sees(pc, nc) {
                    (p, g[p] + sight.dist_m(pc, nc))
                } else {
                    (s, g[s] + sight.dist_m(sc, nc))
                };
                if cand < g[n] {
                    g[n] = cand;
                    parent[n] = par as u32;
                    open.push(Reverse(((cand + h(nc)).to_bits(), n as u32)));
                }
            }
        }
    }
    if !closed[idx(goal)] {
        return None;
    }
    let mut out = vec![goal];
    let mut i = idx(goal);
    // Parents are strictly earlier in the search: the chain ends at the start.
    while i != idx(start) {
        i = parent[i] as usize;
        out.push(at(i));
        if out.len() > rows * cols {
            return None;
        }
    }
    out.reverse();
    Some(out)
}

/// Moves and drops interior waypoints while that shortens the path and every leg still sees.
fn tighten(sight: &Sight, mut path: Vec<Cell>) -> Vec<Cell> {
    for _ in 0..NUDGE_ROUNDS {
        let mut changed = false;
        let mut i = 1;
        while i + 1 < path.len() {
            let (prev, next) = (path[i - 1], path[i + 1]);
            if sight.sees(prev, next) {
                path.remove(i);
                changed = true;
                continue;
            }
            let mut best = (
                sight.dist_m(prev, path[i]) + sight.dist_m(path[i], next),
                path[i],
            );
            let here = path[i];
            for r in here.row.saturating_sub(NUDGE_CELLS)..=(here.row + NUDGE_CELLS) {
                for c in here.col.saturating_sub(NUDGE_CELLS)..=(here.col + NUDGE_CELLS) {
                    if r >= sight.rows || c >= sight.cols || sight.bad[r * sight.cols + c] {
                        continue;
                    }
                    let cand = Cell::new(r, c);
                    let len = sight.dist_m(prev, cand) + sight.dist_m(cand, next);
                    if len < best.0 - 1e-9 && sight.sees(prev, cand) && sight.sees(cand, next) {
                        best = (len, cand);
                    }
                }
            }
            if best.1 != here {
                path[i] = best.1;
                changed = true;
            }
            i += 1;
        }
        if !changed {
            break;
        }
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::corridor::{corridor, GridPoint};
    use crate::planner::{Algorithm, Budget, PlannerConfig, Problem};
    use proptest::prelude::*;

    fn c(row: usize, col: usize) -> Cell {
        Cell::new(row, col)
    }

    /// The rule every smoothed leg must pass: the corridor of `corridor` holds no obstacle.
    fn legs_keep_margin(g: &Grid, path: &[Cell]) -> bool {
        path.windows(2).all(|w| {
            let cor = corridor(
                GridPoint::centre(w[0]),
                GridPoint::centre(w[1]),
                g.rows(),
                g.cols(),
            );
            !cor.leaves_grid && cor.cells.iter().all(|cc| !g.is_blocked(cc.cell))
        })
    }

    #[test]
    fn open_ground_is_one_leg() {
        let g = Grid::flat(10, 10);
        let path: Vec<Cell> = (0..7).map(|k| c(k.min(3), k)).collect();
        assert_eq!(smooth_any_angle(&g, &path), vec![c(0, 0), c(3, 6)]);
    }

    #[test]
    fn leaves_the_planned_cells_to_cut_a_corner() {
        // A wall from (4,0) to (4,6); the path goes along row 0, down column 7 and back along
        // row 8: joining its cells keeps the corners (0,7) and (8,7).
        let mut g = Grid::flat(12, 12);
        for col in 0..7 {
            g.set_blocked(c(4, col), true);
        }
        let mut path: Vec<Cell> = (0..=7).map(|k| c(0, k)).collect();
        path.extend((1..=8).map(|r| c(r, 7)));
        path.extend((0..7).rev().map(|k| c(8, k)));
        let greedy = smooth_line_of_sight(&g, &path);
        let any = smooth_any_angle(&g, &path);
        assert_eq!((any[0], *any.last().unwrap()), (c(0, 0), c(8, 0)));
        assert!(legs_keep_margin(&g, &any), "{any:?}");
        let s = Sight::new(&g, &path);
        assert!(
            s.path_m(&any) < s.path_m(&greedy) - 0.5,
            "{any:?} vs {greedy:?}"
        );
        // Around the wall's end in a few legs: down column 7 past it, the only gap.
        assert!(any.len() <= 4, "{any:?}");
    }

    #[test]
    fn does_not_fly_over_higher_ground_than_the_plan() {
        let mut h = vec![0.0; 25];
        h[2 * 5 + 2] = 100.0;
        let g = Grid::new("hill", 5, 5, h, vec![false; 25], None).unwrap();
        let path = [c(2, 0), c(3, 1), c(4, 2), c(3, 3), c(2, 4)];
        let s = smooth_any_angle(&g, &path);
        for w in s.windows(2) {
            assert!(leg_terrain(&g, w[0], w[1]).highest_m < 100.0, "{s:?}");
        }
    }

    #[test]
    fn distance_to_a_square() {
        let d = segment_square_distance((0.5, 0.5), (0.5, 3.5), 1.0, 1.0);
        assert!((d - 0.5).abs() < 1e-12);
        assert_eq!(
            segment_square_distance((0.5, 0.5), (2.5, 2.5), 1.0, 1.0),
            0.0
        );
        // The anti-diagonal row + col = 3 passes the corner (2,2) of cell (2,2) at 1/√2.
        let d = segment_square_distance((0.0, 3.0), (3.0, 0.0), 2.0, 2.0);
        assert!((d - 0.5f64.sqrt()).abs() < 1e-12, "{d}");
    }

    proptest! {
        /// On random obstacle fields, the pass keeps the ends, the margin of every leg, and is never
        /// longer than the greedy string pull of the planned path.
        #[test]
        fn keeps_the_margin_and_never_lengthens(seed in 0u64..200, density in 0.0f64..0.3) {
            let (rows, cols) = (20, 20);
            let mut g = Grid::flat(rows, cols);
            let mut x = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            for i in 0..rows * cols {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if ((x >> 33) as f64 / (1u64 << 31) as f64) < density {
                    g.set_blocked(g.cell_at(i), true);
                }
            }
            let (s, t) = (c(0, 0), c(rows - 1, cols - 1));
            g.set_blocked(s, false);
            g.set_blocked(t, false);
            let cfg = PlannerConfig { algorithm: Algorithm::Astar, ..PlannerConfig::default() };
            let Ok(plan) = Problem::new(&g, s, t, &cfg).and_then(|p| p.plan(&Budget::unlimited())) else { return Ok(()) };
            let any = smooth_any_angle(&g, &plan.cells);
            prop_assert_eq!((any[0], *any.last().unwrap()), (s, t));
            prop_assert!(legs_keep_margin(&g, &any), "{:?}", any);
            let sight = Sight::new(&g, &plan.cells);
            let greedy = smooth_line_of_sight(&g, &plan.cells);
            prop_assert!(sight.path_m(&any) <= sight.path_m(&greedy) + 1e-9);
        }
    }
}
