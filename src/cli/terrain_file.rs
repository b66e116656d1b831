//! Reading terrain files from disk: the I/O edge of [`antplan::terrain::load`].

use std::path::Path;

use antplan::files;
use antplan::terrain::{load_with_report, Grid};

/// Loads a terrain YAML or DEM file, resolving the paths a YAML names against its folder. Every file
/// is read through [`files::read_terrain`]: regular files only, up to [`files::TERRAIN_MAX_BYTES`].
///
/// Logs (at info level) what the load did: source size, voids, and the obstacles they and the YAML's
/// mask and no-fly zones added.
pub fn load_terrain_file(path: &Path) -> anyhow::Result<Grid> {
    let bytes = files::read_terrain(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut fetch = files::terrain_fetch(dir);
    let name = path.display().to_string();
    let (grid, report) = load_with_report(&name, &bytes, &mut fetch)?;
    tracing::info!(
        terrain = %name,
        rows = grid.rows(),
        cols = grid.cols(),
        source_rows = report.source_size.0,
        source_cols = report.source_size.1,
        voids = report.voids,
        void_obstacles = report.void_obstacles,
        mask_obstacles = report.mask_obstacles,
        no_fly_obstacles = report.no_fly_obstacles,
        "terrain loaded"
    );
    Ok(grid)
}
