//! Moves on the grid, Section 2 of the paper: the eight neighbours of Figure 1 and the feasibility
//! test of Steps 1-4 behind `dis(i, j)` of Eq. (1).
//!
//! ```text
//!   1 2 3      NW N NE
//!   8 · 4      W  ·  E
//!   7 6 5      SW S SE
//! ```
//! Even directions are orthogonal (step 1), odd ones diagonal (step √2). A step is infeasible
//! (`dis = ∞`) when the neighbour is an obstacle (Step 1) or off the grid (Step 2), or, for a diagonal,
//! when either orthogonal cell beside it is an obstacle (Step 4): the aircraft keeps half a cell from
//! obstacles, so it may not cut their corners.

use std::f64::consts::SQRT_2;

use crate::terrain::{Cell, Grid};

/// One of the eight directions of Figure 1; the discriminant is the paper's number minus one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Direction {
    /// 1: north-west.
    NorthWest = 0,
    /// 2: north.
    North = 1,
    /// 3: north-east.
    NorthEast = 2,
    /// 4: east.
    East = 3,
    /// 5: south-east.
    SouthEast = 4,
    /// 6: south.
    South = 5,
    /// 7: south-west.
    SouthWest = 6,
    /// 8: west.
    West = 7,
}

impl Direction {
    /// All directions in the paper's order 1..=8.
    pub(crate) const ALL: [Direction; 8] = [
        Direction::NorthWest,
        Direction::North,
        Direction::NorthEast,
        Direction::East,
        Direction::SouthEast,
        Direction::South,
        Direction::SouthWest,
        Direction::West,
    ];

    /// The paper's number of the direction, 1..=8 (Figure 1).
    #[cfg(test)]
    pub(crate) fn number(self) -> u8 {
        self as u8 + 1
    }

    /// The index 0..8 used for per-direction tables.
    #[inline]
    pub(crate) fn index(self) -> usize {
        self as usize
    }

    /// (row, col) offset of the neighbour in this direction.
    #[inline]
    pub(crate) fn offset(self) -> (isize, isize) {
        // A table rather than a match: setup calls this for every move of the grid with directions
        // in turn, and a jump table mispredicts nearly every time.
        const OFFSETS: [(isize, isize); 8] = [
            (-1, -1),
            (-1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
            (1, 0),
            (1, -1),
            (0, -1),
        ];
        OFFSETS[self as usize]
    }

    /// Whether the direction is diagonal (odd in the paper's numbering).
    #[inline]
    pub(crate) fn is_diagonal(self) -> bool {
        (self as u8).is_multiple_of(2)
    }

    /// Step length in cells: 1 orthogonally, √2 diagonally (Eq. 1 for a feasible step).
    #[inline]
    pub(crate) fn step_cells(self) -> f64 {
        if self.is_diagonal() {
            SQRT_2
        } else {
            1.0
        }
    }

    /// The direction of the step from `from` to its neighbour `to`, if they are 8-neighbours.
    pub(crate) fn between(from: Cell, to: Cell) -> Option<Direction> {
        let dr = to.row as isize - from.row as isize;
        let dc = to.col as isize - from.col as isize;
        Direction::ALL.into_iter().find(|d| d.offset() == (dr, dc))
    }

    /// For a diagonal, the two orthogonal directions beside it (Step 4); `None` for orthogonal ones.
    fn flanks(self) -> Option<(Direction, Direction)> {
        use Direction::*;
        // A table for the same reason as in [`Direction::offset`].
        const FLANKS: [Option<(Direction, Direction)>; 8] = [
            Some((North, West)),
            None,
            Some((North, East)),
            None,
            Some((South, East)),
            None,
            Some((South, West)),
            None,
        ];
        FLANKS[self as usize]
    }
}

/// The neighbour of `cell` in direction `d`, if it is on the grid (Step 2).
#[inline]
fn neighbour(grid: &Grid, cell: Cell, d: Direction) -> Option<Cell> {
    let (dr, dc) = d.offset();
    let r = cell.row.checked_add_signed(dr)?;
    let c = cell.col.checked_add_signed(dc)?;
    (r < grid.rows() && c < grid.cols()).then_some(Cell::new(r, c))
}

/// `dis(i, j)` of Eq. (1) after Steps 1-4: the step length in cells, or `None` for ∞ (infeasible).
#[inline]
fn dis(grid: &Grid, cell: Cell, d: Direction) -> Option<f64> {
    let next = neighbour(grid, cell, d)?;
    if grid.is_blocked(next) {
        return None;
    }
    if let Some((a, b)) = d.flanks() {
        // Both flanking cells are on the grid whenever the diagonal neighbour is.
        let blocked = |f| neighbour(grid, cell, f).is_none_or(|c| grid.is_blocked(c));
        if blocked(a) || blocked(b) {
            return None;
        }
    }
    Some(d.step_cells())
}

/// The feasible moves from `cell`: (neighbour, direction, step length in cells).
pub fn moves(grid: &Grid, cell: Cell) -> impl Iterator<Item = (Cell, Direction, f64)> + '_ {
    Direction::ALL.into_iter().filter_map(move |d| {
        let len = dis(grid, cell, d)?;
        Some((neighbour(grid, cell, d)?, d, len))
    })
}

/// Every cell's feasible moves as a table, one row per cell index in `Direction::ALL` order: the
/// neighbour's index, or `grid.len()` where the move is infeasible (and on every row of an obstacle).
/// The planner's hot loops look moves up here instead of re-checking Steps 1-4.
pub fn neighbour_table(grid: &Grid) -> Vec<[u32; 8]> {
    let n = grid.len();
    (0..n)
        .map(|i| {
            let mut row = [n as u32; 8];
            let cell = grid.cell_at(i);
            if !grid.is_blocked(cell) {
                for (next, d, _) in moves(grid, cell) {
                    row[d.index()] = grid.index(next) as u32;
                }
            }
            row
        })
        .collect()
}

/// Whether a path is a valid walk, decided from the rule as the paper states it rather than
/// through `dis` or the move table (so that a test can catch them): not empty, every cell on the
/// grid and free, no cell twice, consecutive cells a king's move apart, and a diagonal move only
/// where both cells it passes between (the one in its start's row and the one in its start's
/// column) are free.
pub fn is_valid_path(grid: &Grid, path: &[Cell]) -> bool {
    let free = |row: usize, col: usize| {
        row < grid.rows() && col < grid.cols() && !grid.is_blocked(Cell::new(row, col))
    };
    let mut seen = std::collections::HashSet::with_capacity(path.len());
    !path.is_empty()
        && path.iter().all(|c| free(c.row, c.col) && seen.insert(*c))
        && path.windows(2).all(|w| {
            let (a, b) = (w[0], w[1]);
            match (a.row.abs_diff(b.row), a.col.abs_diff(b.col)) {
                (0, 1) | (1, 0) => true,
                (1, 1) => free(a.row, b.col) && free(b.row, a.col),
                _ => false,
            }
        })
}

/// Length of a path in cells (orthogonal 1, diagonal √2). Non-adjacent pairs count their Euclidean distance.
pub(crate) fn path_length_cells(path: &[Cell]) -> f64 {
    path.windows(2)
        .map(|w| {
            let dr = w[1].row as f64 - w[0].row as f64;
            let dc = w[1].col as f64 - w[0].col as f64;
            dr.hypot(dc)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_with(rows: usize, cols: usize, blocked: &[(usize, usize)]) -> Grid {
        let mut g = Grid::flat(rows, cols);
        for &(r, c) in blocked {
            g.set_blocked(Cell::new(r, c), true);
        }
        g
    }

    #[test]
    fn numbering_matches_figure_1() {
        assert_eq!(Direction::NorthWest.number(), 1);
        assert_eq!(Direction::East.number(), 4);
        assert_eq!(Direction::West.number(), 8);
        for d in Direction::ALL {
            assert_eq!(d.is_diagonal(), d.number() % 2 == 1);
        }
    }

    #[test]
    fn step1_obstacle_is_infinite() {
        let g = grid_with(3, 3, &[(0, 0)]);
        assert_eq!(dis(&g, Cell::new(1, 1), Direction::NorthWest), None);
    }

    #[test]
    fn step2_out_of_bounds_is_infinite() {
        let g = Grid::flat(3, 3);
        let corner = Cell::new(0, 0);
        for d in [
            Direction::NorthWest,
            Direction::North,
            Direction::NorthEast,
            Direction::SouthWest,
            Direction::West,
        ] {
            assert_eq!(dis(&g, corner, d), None, "{d:?}");
        }
        assert_eq!(moves(&g, corner).count(), 3);
    }

    #[test]
    fn step3_even_direction_is_one() {
        let g = Grid::flat(3, 3);
        for d in [
            Direction::North,
            Direction::East,
            Direction::South,
            Direction::West,
        ] {
            assert_eq!(dis(&g, Cell::new(1, 1), d), Some(1.0));
        }
    }

    #[test]
    fn step4_diagonal_needs_both_flanks_free() {
        let free = Grid::flat(3, 3);
        assert_eq!(
            dis(&free, Cell::new(1, 1), Direction::NorthWest),
            Some(SQRT_2)
        );
        // One flank blocked: north of the centre.
        let one = grid_with(3, 3, &[(0, 1)]);
        assert_eq!(dis(&one, Cell::new(1, 1), Direction::NorthWest), None);
        assert_eq!(dis(&one, Cell::new(1, 1), Direction::NorthEast), None);
        assert_eq!(
            dis(&one, Cell::new(1, 1), Direction::SouthWest),
            Some(SQRT_2)
        );
        // The other flank: west of the centre.
        let other = grid_with(3, 3, &[(1, 0)]);
        assert_eq!(dis(&other, Cell::new(1, 1), Direction::NorthWest), None);
        assert_eq!(dis(&other, Cell::new(1, 1), Direction::SouthWest), None);
        assert_eq!(
            dis(&other, Cell::new(1, 1), Direction::NorthEast),
            Some(SQRT_2)
        );
    }

    proptest::proptest! {
        /// The move rule (Steps 1-4, [`dis`]) and the test oracle, written apart, agree on every
        /// move from every free cell of random 5 × 5 grids.
        #[test]
        fn dis_agrees_with_the_oracle(mask in proptest::collection::vec(proptest::bool::weighted(0.35), 25)) {
            let blocked: Vec<(usize, usize)> =
                (0..25).filter(|i| mask[*i]).map(|i| (i / 5, i % 5)).collect();
            let g = grid_with(5, 5, &blocked);
            for i in 0..25 {
                let cell = Cell::new(i / 5, i % 5);
                if g.is_blocked(cell) {
                    continue;
                }
                for d in Direction::ALL {
                    let Some(next) = neighbour(&g, cell, d) else { continue };
                    proptest::prop_assert_eq!(
                        dis(&g, cell, d).is_some(),
                        is_valid_path(&g, &[cell, next]),
                        "{:?} {:?}", cell, d
                    );
                }
            }
        }
    }

    #[test]
    fn path_validity() {
        let g = grid_with(3, 3, &[(0, 1)]);
        let ok = [
            Cell::new(0, 0),
            Cell::new(1, 0),
            Cell::new(1, 1),
            Cell::new(0, 2),
        ];
        assert!(
            !is_valid_path(&g, &ok),
            "(1,1)->(0,2) cuts the corner of (0,1)"
        );
        let ok = [
            Cell::new(0, 0),
            Cell::new(1, 0),
            Cell::new(1, 1),
            Cell::new(1, 2),
            Cell::new(0, 2),
        ];
        assert!(is_valid_path(&g, &ok));
        assert!((path_length_cells(&ok) - 4.0).abs() < 1e-12);
        let jump = [Cell::new(0, 0), Cell::new(2, 0)];
        assert!(!is_valid_path(&g, &jump));
    }

    #[test]
    fn neighbour_table_agrees_with_dis() {
        let g = grid_with(4, 5, &[(1, 1), (2, 3), (0, 4)]);
        let table = neighbour_table(&g);
        for (i, row) in table.iter().enumerate() {
            let cell = g.cell_at(i);
            for d in Direction::ALL {
                let expect = if g.is_blocked(cell) {
                    None
                } else {
                    dis(&g, cell, d).map(|_| g.index(neighbour(&g, cell, d).unwrap()))
                };
                let got = row[d.index()] as usize;
                assert_eq!((got < g.len()).then_some(got), expect, "{cell:?} {d:?}");
            }
        }
    }
}
