//! Reading terrain files from disk: the I/O edge of [`antplan::terrain::load`].

use std::path::Path;

use antplan::files;
use antplan::terrain::window::LatLonBox;
use antplan::terrain::{load_for_area, Grid, LoadReport};

/// Loads a terrain YAML or DEM file, resolving the paths a YAML names against its folder. Every file
/// is read through [`files::TerrainDir`]: regular files only, up to [`files::TERRAIN_MAX_BYTES`].
/// A tile set without a `crop` is read for `area` (a mission's, [`antplan::mission::area`]).
///
/// Logs (at info level) what the load did: source size, voids, and the obstacles they and the YAML's
/// mask and no-fly zones added; for a tile set, the tiles and seams.
pub fn load_terrain_for(path: &Path, area: Option<&LatLonBox>) -> anyhow::Result<Grid> {
    load_terrain_with_report(path, area).map(|(grid, _)| grid)
}

/// [`load_terrain_for`], also returning what the load did.
pub fn load_terrain_with_report(
    path: &Path,
    area: Option<&LatLonBox>,
) -> anyhow::Result<(Grid, LoadReport)> {
    let bytes = files::read_terrain(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut fetch = files::TerrainDir::new(dir);
    let name = path.display().to_string();
    let (grid, report) = load_for_area(&name, &bytes, &mut fetch, area)?;
    if report.tiles_read > 0 {
        tracing::info!(
            terrain = %name,
            tiles = report.tiles_read,
            seam_samples = report.seam_compared,
            seam_differing = report.seam_differing,
            "tile set read (seams: the higher value kept)"
        );
    }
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
    Ok((grid, report))
}
