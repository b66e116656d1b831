//! The render layer's error.

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The requested size is outside `crate::render::Size::MIN`..=`crate::render::Size::MAX`.
    #[error("picture size {width_px}x{height_px} px is outside 240x200..=8192x8192 px")]
    Size {
        /// Requested width, pixels.
        width_px: u32,
        /// Requested height, pixels.
        height_px: u32,
    },
    /// A path or waypoint names a cell off the grid.
    #[error("{what} cell {cell} is off the {rows}x{cols} grid")]
    CellOffGrid {
        /// What the cell belongs to (`start`, `goal`, `path improved`, `waypoint 3`).
        what: String,
        /// The cell.
        cell: crate::terrain::Cell,
        /// Grid rows.
        rows: usize,
        /// Grid columns.
        cols: usize,
    },
    /// A chart had nothing to draw.
    #[error("no convergence data to plot for {metric}")]
    NoData {
        /// The metric's name.
        metric: &'static str,
    },
    /// The chart library failed.
    #[error("drawing the chart: {0}")]
    Chart(String),
    /// The SVG could not be parsed back for rasterising (a bug in the SVG writer).
    #[error("rasterising the SVG: {0}")]
    Svg(String),
    /// PNG encoding failed.
    #[error("encoding the PNG: {0}")]
    Png(String),
}
