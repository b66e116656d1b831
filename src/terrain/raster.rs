//! [`Raster`]: a decoded elevation raster before it becomes a [`crate::terrain::Grid`] — values may be
//! voids (NaN) and the size is whatever the source file holds.

use crate::geo::Georef;
use crate::terrain::TerrainError;

/// Most cells a raster may hold (a 1-arc-second SRTM tile has 3601² ≈ 13 M): guards the allocation
/// against a header that declares an absurd size.
pub(crate) const MAX_CELLS: usize = 40_000_000;

/// A decoded elevation raster: `rows × cols` row-major heights in metres (row 0 = north, column 0 =
/// west), NaN where the source has no data (a void).
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Rows, north to south.
    pub rows: usize,
    /// Columns, west to east.
    pub cols: usize,
    /// Row-major heights in metres; NaN marks a void.
    pub(crate) heights_m: Vec<f64>,
    /// Where the raster lies on the Earth, if the source says.
    pub georef: Option<Georef>,
}

impl Raster {
    /// A raster from parts; checks the size.
    pub(crate) fn new(
        file: &str,
        rows: usize,
        cols: usize,
        heights_m: Vec<f64>,
        georef: Option<Georef>,
    ) -> Result<Self, TerrainError> {
        check_size(file, rows, cols)?;
        if heights_m.len() != rows * cols {
            return Err(TerrainError::LayerSize {
                layer: "heights",
                expected: rows * cols,
                found: heights_m.len(),
            });
        }
        Ok(Self {
            rows,
            cols,
            heights_m,
            georef,
        })
    }

    /// Height of row `r`, column `c` (NaN for a void); `None` off the raster.
    pub fn get(&self, r: usize, c: usize) -> Option<f64> {
        if r < self.rows && c < self.cols {
            self.heights_m.get(r * self.cols + c).copied()
        } else {
            None
        }
    }
}

/// Rejects empty rasters and rasters over [`MAX_CELLS`].
pub(crate) fn check_size(file: &str, rows: usize, cols: usize) -> Result<(), TerrainError> {
    if rows == 0 || cols == 0 {
        return Err(TerrainError::Empty);
    }
    match rows.checked_mul(cols) {
        Some(n) if n <= MAX_CELLS => Ok(()),
        _ => Err(TerrainError::TooLarge {
            file: file.to_string(),
            rows,
            cols,
            limit: MAX_CELLS,
        }),
    }
}
