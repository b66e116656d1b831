//! From planned cells to waypoints: turning points, and optional line-of-sight smoothing.
//!
//! The planner returns every cell it walks (hundreds on a large map). A vehicle only needs the cells
//! where the path turns: collinear runs merge into one leg.
//!
//! [`smooth_line_of_sight`] replaces stair-steps with straight legs between cells of the planned
//! path, greedily (`smoothing: line-of-sight` runs the any-angle pass of
//! [`any_angle`](crate::mission::any_angle), which keeps this result when it is no longer): from each
//! anchor it takes the farthest later path cell that a straight leg can reach while
//!
//! * keeping the paper's half-cell margin from obstacle cells (no obstacle in the leg's
//!   [`corridor`](crate::mission::corridor)) and staying on the grid, and
//! * keeping the terrain clearance the planned path had: the highest terrain under the straight leg
//!   is not higher than the highest terrain under the stretch of path it replaces, so smoothing never
//!   makes the vehicle climb higher than the planned path did.

use crate::mission::corridor::{corridor, GridPoint};
use crate::terrain::{Cell, Grid};

/// Removes consecutive duplicate cells.
pub(crate) fn dedup(cells: &[Cell]) -> Vec<Cell> {
    let mut out: Vec<Cell> = Vec::with_capacity(cells.len());
    for &c in cells {
        if out.last() != Some(&c) {
            out.push(c);
        }
    }
    out
}

/// The direction from `a` to `b` reduced by the greatest common divisor, so that collinear steps of
/// any length compare equal.
fn direction(a: Cell, b: Cell) -> (i64, i64) {
    let dr = b.row as i64 - a.row as i64;
    let dc = b.col as i64 - a.col as i64;
    let g = gcd(dr.unsigned_abs(), dc.unsigned_abs()).max(1) as i64;
    (dr / g, dc / g)
}

fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// The first cell, every cell where the direction changes, and the last cell.
pub(crate) fn turning_points(cells: &[Cell]) -> Vec<Cell> {
    let cells = dedup(cells);
    if cells.len() <= 2 {
        return cells;
    }
    let mut out = vec![cells[0]];
    for w in cells.windows(3) {
        if direction(w[0], w[1]) != direction(w[1], w[2]) {
            out.push(w[1]);
        }
    }
    out.extend(cells.last());
    out
}

/// What a straight leg between two cells flies over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegTerrain {
    /// Highest terrain within the leg's corridor, metres AMSL.
    pub(crate) highest_m: f64,
    /// The first obstacle cell within the corridor, if any.
    obstacle: Option<Cell>,
    /// Whether the corridor reaches beyond the grid.
    pub(crate) leaves_grid: bool,
}

/// The terrain and obstacles under the straight leg between the centres of `a` and `b`.
pub(crate) fn leg_terrain(grid: &Grid, a: Cell, b: Cell) -> LegTerrain {
    let cor = corridor(
        GridPoint::centre(a),
        GridPoint::centre(b),
        grid.rows(),
        grid.cols(),
    );
    let mut highest_m = f64::NEG_INFINITY;
    let mut obstacle = None;
    for cc in &cor.cells {
        highest_m = highest_m.max(grid.height_m(cc.cell));
        if obstacle.is_none() && grid.is_blocked(cc.cell) {
            obstacle = Some(cc.cell);
        }
    }
    LegTerrain {
        highest_m,
        obstacle,
        leaves_grid: cor.leaves_grid,
    }
}

/// Greedy line-of-sight smoothing of a path of cells (see the module documentation). The result
/// starts and ends like the input and is a subsequence of it. Cells must be on the grid.
pub fn smooth_line_of_sight(grid: &Grid, cells: &[Cell]) -> Vec<Cell> {
    let cells = dedup(cells);
    if cells.len() <= 2 {
        return cells;
    }
    // Highest terrain under each step of the planned path.
    let step_high: Vec<f64> = cells
        .windows(2)
        .map(|w| leg_terrain(grid, w[0], w[1]).highest_m)
        .collect();
    let last = cells.len() - 1;
    let mut out = vec![cells[0]];
    let mut anchor = 0;
    while anchor < last {
        // prefix_high[k] = highest terrain under the planned steps anchor..anchor+k+1.
        let mut prefix_high = Vec::with_capacity(last - anchor);
        let mut high = f64::NEG_INFINITY;
        for &h in &step_high[anchor..] {
            high = high.max(h);
            prefix_high.push(high);
        }
        let mut next = anchor + 1;
        for j in (anchor + 2..=last).rev() {
            let replaced_high = prefix_high[j - anchor - 1];
            if under_leg_fails(grid, cells[anchor], cells[j], replaced_high) {
                continue;
            }
            let lt = leg_terrain(grid, cells[anchor], cells[j]);
            if lt.obstacle.is_none() && !lt.leaves_grid && lt.highest_m <= replaced_high {
                next = j;
                break;
            }
        }
        out.push(cells[next]);
        anchor = next;
    }
    out
}

/// Whether a cell directly under the straight leg between the centres of `a` and `b` is an
/// obstacle or higher than `max_high_m`. Every cell under the leg is in its corridor, so a `true`
/// here is a leg that [`leg_terrain`] would refuse too, found in a fraction of its work: the leg is
/// sampled from `a` at most half a cell apart (a sample's cell is under the leg) and the first bad
/// cell ends it. Those long legs that the greedy pull tries first and that fail are most of them.
fn under_leg_fails(grid: &Grid, a: Cell, b: Cell, max_high_m: f64) -> bool {
    let (r0, c0) = (a.row as f64 + 0.5, a.col as f64 + 0.5);
    let (dr, dc) = (b.row as f64 - a.row as f64, b.col as f64 - a.col as f64);
    let steps = (2.0 * dr.abs().max(dc.abs())).ceil() as usize;
    if steps == 0 {
        return false;
    }
    (0..=steps).any(|k| {
        let t = k as f64 / steps as f64;
        // Between two cell centres of the grid, so non-negative: `as` truncates like floor.
        let cell = Cell::new((r0 + dr * t) as usize, (c0 + dc * t) as usize);
        grid.is_blocked(cell) || grid.height_m(cell) > max_high_m
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(row: usize, col: usize) -> Cell {
        Cell::new(row, col)
    }

    proptest::proptest! {
        /// The quick refusal is never wrong: a leg it refuses, the exact corridor refuses too.
        #[test]
        fn under_leg_refusals_are_corridor_refusals(
            blocked in proptest::collection::vec(proptest::bool::weighted(0.08), 144),
            heights in proptest::collection::vec(0.0f64..100.0, 144),
            (ar, ac, br, bc) in (0usize..12, 0usize..12, 0usize..12, 0usize..12),
            max_high_m in 0.0f64..110.0,
        ) {
            let g = Grid::new("random", 12, 12, heights, blocked, None).unwrap();
            let (a, b) = (c(ar, ac), c(br, bc));
            if under_leg_fails(&g, a, b, max_high_m) {
                let lt = leg_terrain(&g, a, b);
                proptest::prop_assert!(lt.obstacle.is_some() || lt.highest_m > max_high_m);
            }
        }
    }

    #[test]
    fn collinear_runs_merge() {
        let path = [
            c(0, 0),
            c(0, 1),
            c(0, 2),
            c(1, 3),
            c(2, 4),
            c(3, 4),
            c(4, 4),
        ];
        assert_eq!(
            turning_points(&path),
            vec![c(0, 0), c(0, 2), c(2, 4), c(4, 4)]
        );
    }

    #[test]
    fn short_paths_and_duplicates() {
        assert_eq!(turning_points(&[c(1, 1)]), vec![c(1, 1)]);
        assert_eq!(
            turning_points(&[c(1, 1), c(1, 1), c(1, 2)]),
            vec![c(1, 1), c(1, 2)]
        );
        assert!(turning_points(&[]).is_empty());
    }

    #[test]
    fn stair_steps_become_one_leg_on_open_ground() {
        let g = Grid::flat(10, 10);
        let path = [
            c(0, 0),
            c(0, 1),
            c(1, 2),
            c(1, 3),
            c(2, 4),
            c(2, 5),
            c(3, 6),
        ];
        assert_eq!(smooth_line_of_sight(&g, &path), vec![c(0, 0), c(3, 6)]);
    }

    #[test]
    fn smoothing_keeps_the_margin_from_obstacles() {
        // An obstacle at (1,1): the straight leg (0,0)→(2,2) would cut its corner.
        let mut g = Grid::flat(3, 3);
        g.set_blocked(c(1, 1), true);
        let path = [c(0, 0), c(0, 1), c(0, 2), c(1, 2), c(2, 2)];
        let s = smooth_line_of_sight(&g, &path);
        assert_eq!(s, vec![c(0, 0), c(0, 2), c(2, 2)]);
        for w in s.windows(2) {
            assert!(leg_terrain(&g, w[0], w[1]).obstacle.is_none());
        }
    }

    #[test]
    fn smoothing_does_not_cut_across_higher_terrain() {
        // A hill in the middle that the path walks around: the shortcut would fly over it.
        let mut h = vec![0.0; 25];
        h[2 * 5 + 2] = 100.0;
        let g = Grid::new("hill", 5, 5, h, vec![false; 25], None).unwrap();
        let path = [c(2, 0), c(3, 1), c(4, 2), c(3, 3), c(2, 4)];
        let s = smooth_line_of_sight(&g, &path);
        for w in s.windows(2) {
            assert!(leg_terrain(&g, w[0], w[1]).highest_m < 100.0, "{s:?}");
        }
        assert!(s.len() < path.len());
    }
}
