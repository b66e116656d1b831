//! Terrain grids: elevations in metres AMSL, obstacle masks and georeference, loaded from bytes.

mod error;
mod grid;

pub use error::TerrainError;
pub use grid::{Cell, Grid};
mod nofly;
pub use nofly::rasterise_no_fly;
