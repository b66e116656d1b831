//! Loading a mission from disk: the mission file, its terrain, the obstacles it adds, start and goal.

use std::path::{Path, PathBuf};

use antplan::mission::import::parse_mission_file;
use antplan::mission::{MissionFile, MissionItem, Place};
use antplan::terrain::{rasterise_no_fly, Cell, Grid};
use anyhow::{bail, Context};

use super::terrain_file::load_terrain_file;

/// A mission ready to plan: the validated file, its grid with every obstacle applied, and the cells.
#[derive(Debug, Clone)]
pub struct LoadedMission {
    /// The mission file as written.
    pub file: MissionFile,
    /// Where the mission file is.
    pub path: PathBuf,
    /// Its name: `name:` or the file stem.
    pub name: String,
    /// The terrain, with the ceiling's and the no-fly zones' obstacles added.
    pub grid: Grid,
    /// The start cell.
    pub start: Cell,
    /// The goal cell.
    pub goal: Cell,
}

/// Reads a mission file and everything it names. Every error names the file it comes from.
pub fn load_mission(path: &Path) -> anyhow::Result<LoadedMission> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the mission file", path.display()))?;
    let file = MissionFile::from_yaml(&text).with_context(|| format!("{}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let terrain_path = dir.join(&file.terrain);
    let mut grid = load_terrain_file(&terrain_path)
        .with_context(|| format!("{}: terrain `{}`", path.display(), file.terrain))?;
    if let Some(ceiling) = file.max_altitude_m {
        let n = grid.block_above_ceiling(ceiling, file.clearance_m);
        tracing::info!(
            cells = n,
            ceiling_m = ceiling,
            "terrain above the ceiling became obstacles"
        );
    }
    for (i, zone) in file.no_fly.iter().enumerate() {
        let label = zone.name.clone().unwrap_or_else(|| format!("no_fly[{i}]"));
        let n = rasterise_no_fly(&mut grid, &zone.polygon)
            .with_context(|| format!("{}: no-fly zone `{label}`", path.display()))?;
        tracing::info!(zone = %label, cells = n, "no-fly zone rasterised");
    }
    let start =
        resolve(&grid, &file, file.start, "start").with_context(|| path.display().to_string())?;
    let goal =
        resolve(&grid, &file, file.goal, "goal").with_context(|| path.display().to_string())?;
    let name = file.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "mission".into())
    });
    Ok(LoadedMission {
        file,
        path: path.to_path_buf(),
        name,
        grid,
        start,
        goal,
    })
}

fn resolve(grid: &Grid, file: &MissionFile, place: Place, what: &str) -> anyhow::Result<Cell> {
    let cell = match place {
        Place::Cell(c) => Cell::from(c),
        Place::LatLon(p) => {
            if grid.georef().is_none() {
                bail!("{what} is given in lat/lon but the terrain has no georeference");
            }
            match grid.cell_of(p) {
                Some(c) => c,
                None => bail!(
                    "{what} ({:.7}, {:.7}) is outside the terrain",
                    p.lat_deg,
                    p.lon_deg
                ),
            }
        }
    };
    if !grid.contains(cell) {
        bail!(
            "{what} {cell} is outside the {}×{} grid",
            grid.rows(),
            grid.cols()
        );
    }
    if grid.is_blocked(cell) {
        if let Some(ceiling) = file.max_altitude_m {
            let h = grid.height_m(cell);
            if h + file.clearance_m > ceiling {
                bail!(
                    "{what} {cell} is on an obstacle: its terrain ({h:.1} m) plus clearance_m ({:.1} m) is above max_altitude_m ({ceiling:.1} m)",
                    file.clearance_m
                );
            }
        }
        bail!("{what} {cell} is on an obstacle");
    }
    Ok(cell)
}

/// Reads a `.waypoints` or `.plan` file (ours or another tool's) into mission items; errors name the
/// file and the line or key.
pub fn read_mission_items(path: &Path) -> anyhow::Result<Vec<MissionItem>> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| anyhow::anyhow!("{}: not a text file (not UTF-8)", path.display()))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    parse_mission_file(&name, &text).with_context(|| path.display().to_string())
}
