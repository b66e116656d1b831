//! Reading terrain files from disk (being written).
use std::path::Path;
/// Loads a terrain YAML or DEM file, resolving relative paths against its folder.
pub fn load_terrain_file(path: &Path) -> anyhow::Result<antplan::terrain::Grid> {
    anyhow::bail!("{}: terrain loading is not built yet", path.display())
}
