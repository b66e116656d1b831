//! The terrain grid: elevations, obstacles and georeference of `rows × cols` cells.

use serde::{Deserialize, Serialize};

use crate::geo::Georef;
use crate::terrain::TerrainError;

/// A cell of a grid: row 0 is the north edge, column 0 the west edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    /// Row index, 0 = north edge.
    pub row: usize,
    /// Column index, 0 = west edge.
    pub col: usize,
}

impl Cell {
    /// The cell at `row`, `col`.
    pub const fn new(row: usize, col: usize) -> Self {
        Self { row, col }
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "(row {}, col {})", self.row, self.col)
    }
}

/// A rectangular terrain grid.
///
/// Invariants (checked by [`Grid::new`]): `rows ≥ 1`, `cols ≥ 1`, both layers hold `rows × cols` values
/// in row-major order, every height is finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    name: String,
    rows: usize,
    cols: usize,
    heights_m: Vec<f64>,
    blocked: Vec<bool>,
    georef: Option<Georef>,
}

impl Grid {
    /// Builds a grid from row-major layers; `heights_m` in metres above mean sea level.
    pub fn new(
        name: impl Into<String>,
        rows: usize,
        cols: usize,
        heights_m: Vec<f64>,
        blocked: Vec<bool>,
        georef: Option<Georef>,
    ) -> Result<Self, TerrainError> {
        if rows == 0 || cols == 0 {
            return Err(TerrainError::Empty);
        }
        let n = rows.checked_mul(cols).ok_or(TerrainError::Empty)?;
        if heights_m.len() != n {
            return Err(TerrainError::LayerSize {
                layer: "heights",
                expected: n,
                found: heights_m.len(),
            });
        }
        if blocked.len() != n {
            return Err(TerrainError::LayerSize {
                layer: "obstacles",
                expected: n,
                found: blocked.len(),
            });
        }
        if let Some(i) = heights_m.iter().position(|h| !h.is_finite()) {
            return Err(TerrainError::NonFiniteHeight {
                cell: Cell::new(i / cols, i % cols),
            });
        }
        Ok(Self {
            name: name.into(),
            rows,
            cols,
            heights_m,
            blocked,
            georef,
        })
    }

    /// A flat, obstacle-free grid without georeference (handy for tests).
    pub fn flat(rows: usize, cols: usize) -> Self {
        Self::new(
            "flat",
            rows,
            cols,
            vec![0.0; rows * cols],
            vec![false; rows * cols],
            None,
        )
        .expect("a flat grid of non-zero size is valid")
    }

    /// The grid's name (from its file, or the loader's choice).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Number of rows (north to south).
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Number of columns (west to east).
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.rows * self.cols
    }
    /// Always `false`: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// The georeference, if the source had one.
    pub fn georef(&self) -> Option<&Georef> {
        self.georef.as_ref()
    }
    /// Replaces the georeference.
    pub fn set_georef(&mut self, georef: Option<Georef>) {
        self.georef = georef;
    }
    /// Whether `cell` lies on the grid.
    pub fn contains(&self, cell: Cell) -> bool {
        cell.row < self.rows && cell.col < self.cols
    }
    /// The row-major index of `cell`; the caller guarantees `contains(cell)`.
    #[inline]
    pub fn index(&self, cell: Cell) -> usize {
        debug_assert!(self.contains(cell));
        cell.row * self.cols + cell.col
    }
    /// The cell of a row-major index.
    #[inline]
    pub fn cell_at(&self, index: usize) -> Cell {
        Cell::new(index / self.cols, index % self.cols)
    }
    /// Terrain elevation of `cell`, metres AMSL. Panics if the cell is off the grid.
    #[inline]
    pub fn height_m(&self, cell: Cell) -> f64 {
        self.heights_m[self.index(cell)]
    }
    /// Whether `cell` is an obstacle. Panics if the cell is off the grid.
    #[inline]
    pub fn is_blocked(&self, cell: Cell) -> bool {
        self.blocked[self.index(cell)]
    }
    /// Marks `cell` as an obstacle (or clears it). Panics if the cell is off the grid.
    pub fn set_blocked(&mut self, cell: Cell, blocked: bool) {
        let i = self.index(cell);
        self.blocked[i] = blocked;
    }
    /// Row-major elevations, metres AMSL.
    pub fn heights(&self) -> &[f64] {
        &self.heights_m
    }
    /// Row-major obstacle mask.
    pub fn obstacles(&self) -> &[bool] {
        &self.blocked
    }
    /// Number of obstacle cells.
    pub fn blocked_count(&self) -> usize {
        self.blocked.iter().filter(|b| **b).count()
    }
    /// The cell holding a WGS84 position, if the grid is georeferenced and the position is on it.
    pub fn cell_of(&self, p: crate::geo::LatLon) -> Option<Cell> {
        let (r, c) = self.georef.as_ref()?.to_cell_coords(p);
        if r >= 0.0 && c >= 0.0 && (r as usize) < self.rows && (c as usize) < self.cols {
            Some(Cell::new(r as usize, c as usize))
        } else {
            None
        }
    }
    /// The WGS84 position of a cell's centre, if the grid is georeferenced.
    pub fn cell_centre(&self, cell: Cell) -> Option<crate::geo::LatLon> {
        Some(
            self.georef
                .as_ref()?
                .to_latlon(cell.row as f64 + 0.5, cell.col as f64 + 0.5),
        )
    }
    /// Approximate ground size of a cell as (east-west, north-south) metres, evaluated at the grid's
    /// middle row, in metres on the ground (UTM grids: the cell size over the point scale factor;
    /// geographic grids: the ellipsoid's arc lengths at that row's latitude); `None` without a
    /// georeference.
    pub fn cell_size_m(&self) -> Option<(f64, f64)> {
        Some(self.georef.as_ref()?.cell_size_at_m(self.rows as f64 / 2.0))
    }
    /// Marks every cell whose elevation plus `clearance_m` is above `ceiling_m` as an obstacle:
    /// the aircraft could not overfly it under the ceiling. Returns how many cells became obstacles.
    pub fn block_above_ceiling(&mut self, ceiling_m: f64, clearance_m: f64) -> usize {
        let mut n = 0;
        for (h, b) in self.heights_m.iter().zip(self.blocked.iter_mut()) {
            if !*b && *h + clearance_m > ceiling_m {
                *b = true;
                n += 1;
            }
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_mismatched_layers_and_nan() {
        assert!(matches!(
            Grid::new("g", 2, 2, vec![0.0; 3], vec![false; 4], None),
            Err(TerrainError::LayerSize { .. })
        ));
        assert!(matches!(
            Grid::new("g", 2, 2, vec![0.0; 4], vec![false; 5], None),
            Err(TerrainError::LayerSize { .. })
        ));
        assert!(matches!(
            Grid::new("g", 1, 2, vec![0.0, f64::NAN], vec![false; 2], None),
            Err(TerrainError::NonFiniteHeight { cell }) if cell == Cell::new(0, 1)
        ));
        assert!(matches!(
            Grid::new("g", 0, 2, vec![], vec![], None),
            Err(TerrainError::Empty)
        ));
    }

    #[test]
    fn ceiling_blocks_high_cells_only() {
        let mut g = Grid::new("g", 1, 3, vec![10.0, 50.0, 90.0], vec![false; 3], None).unwrap();
        assert_eq!(g.block_above_ceiling(100.0, 20.0), 1);
        assert_eq!(g.obstacles(), &[false, false, true]);
    }
}
