//! The corridor of a leg: every grid cell that a straight leg passes within half a cell of.
//!
//! Section 2 of the paper keeps the path half a grid cell away from obstacle cells. We apply the same
//! margin to terrain: a leg "flies over" every cell whose square comes within half a cell of the
//! segment, i.e. the cells that meet the segment widened by half a cell on each side (the Minkowski sum
//! of the segment and a disc of radius ½ cell, a "capsule"). For a planner step this is:
//!
//! * an orthogonal step: exactly the two cells it joins (its neighbours only touch the capsule's edge);
//! * a diagonal step: the two cells and the two orthogonal neighbours whose shared corner it crosses,
//!   the very cells the paper forbids to be obstacles (no corner cutting).
//!
//! Geometry is in fractional cell coordinates (`GridPoint`): `row` grows south, `col` east, the
//! outer north-west corner of cell (0,0) is (0, 0) and cell (r, c) is the square
//! `[r, r+1] × [c, c+1]`. Distances are in cells, so on grids whose cells are not square on the ground
//! (geographic grids away from the equator) the margin is half a cell in each direction.
//!
//! A cell that the capsule only grazes, within [`GRAZE_TOLERANCE_CELLS`] (1 % of a cell) of its edge, is
//! not counted: waypoints are written at MAVLink's 1e-7° resolution (up to 0.6 cm off the cell centre),
//! and without the tolerance a leg along a row of cell centres would pick up the whole neighbouring
//! rows after that rounding. 1 % covers the rounding for cells of 0.6 m and more.
//!
//! For each corridor cell we also give the parameter interval `[t_enter, t_exit]` (0 = start of the leg,
//! 1 = its end) during which the vehicle is within the margin of it. The vehicle's altitude is linear in
//! `t`, so checking a cell's clearance at the two ends of its interval checks the whole interval.

use crate::terrain::Cell;

/// Half the corridor's width, in cells: the paper's half-cell distance to obstacle cells.
pub const MARGIN_CELLS: f64 = 0.5;

/// Cells the widened leg reaches by less than this many cells are not part of the corridor.
pub const GRAZE_TOLERANCE_CELLS: f64 = 0.01;

/// The radius of the capsule actually used.
const RADIUS_CELLS: f64 = MARGIN_CELLS - GRAZE_TOLERANCE_CELLS;

/// A point in fractional cell coordinates (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GridPoint {
    /// Rows from the north edge of the grid (the centre of row r is r + 0.5).
    pub(crate) row: f64,
    /// Columns from the west edge of the grid (the centre of column c is c + 0.5).
    pub(crate) col: f64,
}

impl GridPoint {
    /// The centre of `cell`.
    pub(crate) fn centre(cell: Cell) -> Self {
        Self {
            row: cell.row as f64 + 0.5,
            col: cell.col as f64 + 0.5,
        }
    }

    /// Whether both coordinates are finite numbers.
    pub(crate) fn is_finite(self) -> bool {
        self.row.is_finite() && self.col.is_finite()
    }

    /// The point a fraction `t` of the way from `self` to `other`.
    pub(crate) fn lerp(self, other: GridPoint, t: f64) -> GridPoint {
        GridPoint {
            row: self.row + (other.row - self.row) * t,
            col: self.col + (other.col - self.col) * t,
        }
    }
}

/// A cell of a leg's corridor and when the vehicle is over it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CorridorCell {
    /// The cell.
    pub(crate) cell: Cell,
    /// First leg parameter (0..=1) at which the vehicle is within the margin of the cell.
    pub(crate) t_enter: f64,
    /// Last leg parameter (0..=1) at which the vehicle is within the margin of the cell.
    pub(crate) t_exit: f64,
}

/// The corridor of a leg on a `rows × cols` grid.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Corridor {
    /// The on-grid cells of the corridor, row by row, west to east.
    pub(crate) cells: Vec<CorridorCell>,
    /// Whether the corridor reaches beyond the grid (terrain unknown there).
    pub(crate) leaves_grid: bool,
}

/// The corridor of the straight leg from `a` to `b` on a grid of `rows × cols` cells.
///
/// A leg of zero length is a point: its corridor is the cells within the margin of it, each with the
/// interval `[0, 1]`. Non-finite points give an empty corridor that leaves the grid.
pub(crate) fn corridor(a: GridPoint, b: GridPoint, rows: usize, cols: usize) -> Corridor {
    corridor_with_radius(a, b, rows, cols, RADIUS_CELLS)
}

/// The cells that come within `radius_cells` of the straight leg from `a` to `b`, with the same
/// intervals as [`corridor`]. Radius 0 gives the cells directly under the leg (a leg along a cell
/// edge or through a corner is under every cell it touches).
pub(crate) fn corridor_with_radius(
    a: GridPoint,
    b: GridPoint,
    rows: usize,
    cols: usize,
    radius_cells: f64,
) -> Corridor {
    let mut out = Corridor::default();
    if !(a.is_finite() && b.is_finite()) {
        out.leaves_grid = true;
        return out;
    }
    let r = radius_cells.max(0.0);
    let row_lo = (a.row.min(b.row) - r).floor();
    let row_hi = (a.row.max(b.row) + r).floor();
    // A leg longer than the planet has no business here; refuse instead of looping for ever.
    if row_hi - row_lo > 1e7 || (a.col - b.col).abs() > 1e7 {
        out.leaves_grid = true;
        return out;
    }
    let mut row = row_lo;
    while row <= row_hi {
        // Where on the segment the point is within `r` of this row's strip, and which columns the
        // capsule can touch there; every candidate is then tested exactly.
        if let Some((t0, t1)) = clip_axis(a.row, b.row - a.row, row - r, row + 1.0 + r, (0.0, 1.0))
        {
            let c0 = a.col + (b.col - a.col) * t0;
            let c1 = a.col + (b.col - a.col) * t1;
            let col_lo = (c0.min(c1) - r).floor();
            let col_hi = (c0.max(c1) + r).floor();
            let mut col = col_lo;
            while col <= col_hi {
                if let Some((t_enter, t_exit)) = capsule_interval(a, b, row, col, r) {
                    if row >= 0.0 && col >= 0.0 && (row as usize) < rows && (col as usize) < cols {
                        out.cells.push(CorridorCell {
                            cell: Cell::new(row as usize, col as usize),
                            t_enter,
                            t_exit,
                        });
                    } else {
                        out.leaves_grid = true;
                    }
                }
                col += 1.0;
            }
        }
        row += 1.0;
    }
    out
}

/// The parameter interval within `[0, 1]` during which the point `a + t (b - a)` is within `r` of the
/// cell square `[row, row+1] × [col, col+1]`, or `None`.
///
/// The square widened by `r` is the union of two rectangles and four corner discs; it is convex, so
/// the segment meets it in one interval: the hull of the intervals in which it meets each piece.
fn capsule_interval(a: GridPoint, b: GridPoint, row: f64, col: f64, r: f64) -> Option<(f64, f64)> {
    let (y0, y1, x0, x1) = (row, row + 1.0, col, col + 1.0);
    let mut hull: Option<(f64, f64)> = None;
    let mut add = |iv: Option<(f64, f64)>| {
        if let Some((s, e)) = iv {
            hull = Some(match hull {
                None => (s, e),
                Some((hs, he)) => (hs.min(s), he.max(e)),
            });
        }
    };
    add(clip_box(a, b, y0, y1, x0 - r, x1 + r));
    add(clip_box(a, b, y0 - r, y1 + r, x0, x1));
    for (cy, cx) in [(y0, x0), (y0, x1), (y1, x0), (y1, x1)] {
        add(clip_disc(a, b, cy, cx, r));
    }
    hull
}

/// Liang–Barsky on one axis: narrows `range` to the parameters where `p + t d` lies in `[lo, hi]`.
fn clip_axis(p: f64, d: f64, lo: f64, hi: f64, range: (f64, f64)) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = range;
    if d == 0.0 {
        if p < lo || p > hi {
            return None;
        }
    } else {
        let (mut ta, mut tb) = ((lo - p) / d, (hi - p) / d);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
    }
    (t0 <= t1).then_some((t0, t1))
}

/// The parameters in `[0, 1]` where the segment lies in the box `[y0, y1] × [x0, x1]`.
fn clip_box(a: GridPoint, b: GridPoint, y0: f64, y1: f64, x0: f64, x1: f64) -> Option<(f64, f64)> {
    let iv = clip_axis(a.row, b.row - a.row, y0, y1, (0.0, 1.0))?;
    clip_axis(a.col, b.col - a.col, x0, x1, iv)
}

/// The parameters in `[0, 1]` where the segment lies within `r` of the point (`cy`, `cx`).
fn clip_disc(a: GridPoint, b: GridPoint, cy: f64, cx: f64, r: f64) -> Option<(f64, f64)> {
    let (dy, dx) = (b.row - a.row, b.col - a.col);
    let (fy, fx) = (a.row - cy, a.col - cx);
    let qa = dy * dy + dx * dx;
    let qc = fy * fy + fx * fx - r * r;
    if qa == 0.0 {
        return (qc <= 0.0).then_some((0.0, 1.0));
    }
    let qb = 2.0 * (dy * fy + dx * fx);
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let (t0, t1) = ((-qb - s) / (2.0 * qa), (-qb + s) / (2.0 * qa));
    let (t0, t1) = (t0.max(0.0), t1.min(1.0));
    (t0 <= t1).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cells(c: &Corridor) -> Vec<(usize, usize)> {
        let mut v: Vec<_> = c.cells.iter().map(|c| (c.cell.row, c.cell.col)).collect();
        v.sort();
        v
    }

    #[test]
    fn orthogonal_step_covers_exactly_its_two_cells() {
        let c = corridor(
            GridPoint::centre(Cell::new(3, 3)),
            GridPoint::centre(Cell::new(3, 4)),
            10,
            10,
        );
        assert_eq!(cells(&c), vec![(3, 3), (3, 4)]);
        assert!(!c.leaves_grid);
    }

    #[test]
    fn diagonal_step_covers_the_corner_neighbours() {
        let c = corridor(
            GridPoint::centre(Cell::new(3, 3)),
            GridPoint::centre(Cell::new(4, 4)),
            10,
            10,
        );
        assert_eq!(cells(&c), vec![(3, 3), (3, 4), (4, 3), (4, 4)]);
    }

    #[test]
    fn long_straight_leg_covers_its_row_and_nothing_else() {
        let c = corridor(
            GridPoint::centre(Cell::new(2, 0)),
            GridPoint::centre(Cell::new(2, 9)),
            5,
            10,
        );
        assert_eq!(cells(&c), (0..10).map(|k| (2, k)).collect::<Vec<_>>());
    }

    #[test]
    fn intervals_follow_the_leg() {
        let c = corridor(
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 4)),
            1,
            5,
        );
        // Cell k spans columns [k, k+1]; the leg runs from column 0.5 to 4.5 (t = (col - 0.5) / 4).
        for cc in &c.cells {
            let k = cc.cell.col as f64;
            let lo = ((k - RADIUS_CELLS - 0.5) / 4.0).max(0.0);
            let hi = ((k + 1.0 + RADIUS_CELLS - 0.5) / 4.0).min(1.0);
            assert!((cc.t_enter - lo).abs() < 1e-12, "{cc:?}");
            assert!((cc.t_exit - hi).abs() < 1e-12, "{cc:?}");
        }
    }

    #[test]
    fn a_point_covers_its_own_cell() {
        let p = GridPoint::centre(Cell::new(1, 1));
        let c = corridor(p, p, 3, 3);
        assert_eq!(cells(&c), vec![(1, 1)]);
        assert_eq!((c.cells[0].t_enter, c.cells[0].t_exit), (0.0, 1.0));
    }

    #[test]
    fn a_leg_off_the_grid_is_flagged() {
        let c = corridor(
            GridPoint { row: 0.2, col: 0.5 },
            GridPoint::centre(Cell::new(0, 2)),
            3,
            3,
        );
        assert!(c.leaves_grid);
        let c = corridor(
            GridPoint {
                row: f64::NAN,
                col: 0.5,
            },
            GridPoint::centre(Cell::new(0, 2)),
            3,
            3,
        );
        assert!(c.leaves_grid && c.cells.is_empty());
    }

    /// Distance from a point to the square of `cell`.
    fn dist_to_cell(p: GridPoint, cell: Cell) -> f64 {
        let (y0, x0) = (cell.row as f64, cell.col as f64);
        let dy = (y0 - p.row).max(p.row - (y0 + 1.0)).max(0.0);
        let dx = (x0 - p.col).max(p.col - (x0 + 1.0)).max(0.0);
        dy.hypot(dx)
    }

    #[test]
    fn radius_zero_is_the_cells_under_the_leg() {
        let c = corridor_with_radius(
            GridPoint { row: 0.5, col: 0.5 },
            GridPoint { row: 0.5, col: 2.5 },
            3,
            3,
            0.0,
        );
        assert_eq!(cells(&c), vec![(0, 0), (0, 1), (0, 2)]);
        // Cell 1 lies under the leg from column 1 to 2, t = 0.25 ..= 0.75.
        let mid = c.cells.iter().find(|c| c.cell == Cell::new(0, 1)).unwrap();
        assert!((mid.t_enter - 0.25).abs() < 1e-12 && (mid.t_exit - 0.75).abs() < 1e-12);
    }

    proptest! {
        /// Sampling the leg densely: every sample's nearby cells are in the corridor, with the sample's
        /// parameter inside their interval, and every corridor cell is near some sample.
        #[test]
        fn corridor_matches_dense_sampling(
            r0 in 0.5f64..19.5, c0 in 0.5f64..19.5, r1 in 0.5f64..19.5, c1 in 0.5f64..19.5,
        ) {
            let (a, b) = (GridPoint { row: r0, col: c0 }, GridPoint { row: r1, col: c1 });
            let cor = corridor(a, b, 20, 20);
            prop_assert!(!cor.leaves_grid);
            let n = 400;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let p = a.lerp(b, t);
                for row in 0..20 {
                    for col in 0..20 {
                        let d = dist_to_cell(p, Cell::new(row, col));
                        if d < RADIUS_CELLS - 1e-9 {
                            let cc = cor.cells.iter().find(|c| c.cell == Cell::new(row, col));
                            prop_assert!(cc.is_some(), "({row},{col}) missing at t={t}");
                            let cc = cc.unwrap();
                            prop_assert!(cc.t_enter <= t + 1e-9 && t <= cc.t_exit + 1e-9);
                        }
                    }
                }
            }
            for cc in &cor.cells {
                for t in [cc.t_enter, cc.t_exit] {
                    prop_assert!(dist_to_cell(a.lerp(b, t), cc.cell) <= RADIUS_CELLS + 1e-9);
                }
            }
        }
    }
}
