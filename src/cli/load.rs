//! Loading a mission from disk: the mission file and its terrain, then the library's one pipeline
//! ([`antplan::mission::pipeline::prepare`]) for the obstacles it adds, start and goal.

use std::path::{Path, PathBuf};

use antplan::files;
use antplan::mission::import::parse_mission_file;
use antplan::mission::pipeline::{self, PreparedMission};
use antplan::mission::{MissionFile, MissionItem};
use anyhow::Context;

use super::terrain_file::load_terrain_with_report;

/// A mission ready to plan: the validated file and its prepared grid, start and goal.
#[derive(Debug, Clone)]
pub struct LoadedMission {
    /// The mission file as written.
    pub file: MissionFile,
    /// Where the mission file is.
    pub path: PathBuf,
    /// Its name: `name:` or the file stem.
    pub name: String,
    /// The terrain with the ceiling's and the no-fly zones' obstacles added, start and goal.
    pub prepared: PreparedMission,
    /// Tiles read when the terrain is a tile set (read for the mission's area), else 0.
    pub tiles_read: usize,
}

impl std::ops::Deref for LoadedMission {
    type Target = PreparedMission;
    fn deref(&self) -> &PreparedMission {
        &self.prepared
    }
}

/// The UTF-8 text of a file read through [`files::read_mission`].
pub fn read_text(path: &Path) -> anyhow::Result<String> {
    let bytes = files::read_mission(path)?;
    String::from_utf8(bytes)
        .map_err(|_| anyhow::anyhow!("{}: not a text file (not UTF-8)", path.display()))
}

/// Reads and validates a mission file.
pub fn read_mission_file(path: &Path) -> anyhow::Result<MissionFile> {
    let text = read_text(path)?;
    MissionFile::from_yaml(&text).with_context(|| format!("{}", path.display()))
}

/// Reads a mission file and everything it names, and prepares it. Every error names the file it
/// comes from.
pub fn load_mission(path: &Path) -> anyhow::Result<LoadedMission> {
    let file = read_mission_file(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let area = antplan::mission::area::terrain_area(&file);
    let (grid, report) = load_terrain_with_report(&dir.join(&file.terrain), area.as_ref())
        .with_context(|| format!("{}: terrain `{}`", path.display(), file.terrain))?;
    let prepared = pipeline::prepare(&file, grid).with_context(|| path.display().to_string())?;
    if file.max_altitude_m.is_some() {
        tracing::info!(
            cells = prepared.ceiling_obstacles,
            ceiling_m = file.max_altitude_m,
            "terrain above the ceiling became obstacles"
        );
    }
    if prepared.band_obstacles > 0 {
        tracing::info!(
            cells = prepared.band_obstacles,
            "feet of cliffs taller than the band became obstacles"
        );
    }
    for (zone, cells) in &prepared.no_fly_obstacles {
        tracing::info!(zone = %zone, cells, "no-fly zone rasterised");
    }
    for (zone, cells) in &prepared.fence_obstacles {
        tracing::info!(zone = %zone, cells, "cells kept out by the fence margin");
    }
    let name = file.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "mission".into())
    });
    Ok(LoadedMission {
        file,
        path: path.to_path_buf(),
        name,
        prepared,
        tiles_read: report.tiles_read,
    })
}

/// The geofence and rally points of a `.plan` file (QGC's `geoFence` and `rallyPoints`), `None`
/// when it has neither; `margin_m` is the margin to check them with.
pub fn read_plan_fence(
    path: &Path,
    margin_m: f64,
) -> anyhow::Result<Option<antplan::mission::fence::FencePlan>> {
    let text = read_text(path)?;
    antplan::mission::import::parse_plan_fence(&text, margin_m)
        .with_context(|| path.display().to_string())
}

/// The geofence of a `--fence` file: a `.plan`'s `geoFence` and `rallyPoints`, or a QGC WPL 110
/// file of fence items (MAVProxy's `fence save`, our `X.fence.txt`); `None` when it holds none.
pub fn read_fence_file(
    path: &Path,
    margin_m: f64,
) -> anyhow::Result<Option<antplan::mission::fence::FencePlan>> {
    let text = read_text(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    use antplan::mission::import::FileKind;
    match FileKind::detect(&name, &text) {
        Some(FileKind::Wpl) => {
            let items = antplan::mission::import::parse_wpl(&text)
                .with_context(|| path.display().to_string())?;
            let plan = antplan::mission::fence::FencePlan::from_items(&items, &[], margin_m)
                .with_context(|| path.display().to_string())?;
            Ok((!plan.zones.is_empty() || plan.return_point.is_some()).then_some(plan))
        }
        _ => read_plan_fence(path, margin_m),
    }
}

/// Reads a `.waypoints` or `.plan` file (ours or another tool's) into mission items; errors name the
/// file and the line or key.
pub fn read_mission_items(path: &Path) -> anyhow::Result<Vec<MissionItem>> {
    let text = read_text(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    parse_mission_file(&name, &text).with_context(|| path.display().to_string())
}

/// Reads a `.waypoints` or `.plan` file once: its mission items and, for a `.plan`, its
/// `geoFence` and `rallyPoints` (`None` when it has neither, and for a `.waypoints` file), checked
/// with `margin_m`.
pub fn read_mission_items_and_fence(
    path: &Path,
    margin_m: f64,
) -> anyhow::Result<(Vec<MissionItem>, Option<antplan::mission::fence::FencePlan>)> {
    let text = read_text(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let items = parse_mission_file(&name, &text).with_context(|| path.display().to_string())?;
    use antplan::mission::import::FileKind;
    let fence = match FileKind::detect(&name, &text) {
        Some(FileKind::Plan) => antplan::mission::import::parse_plan_fence(&text, margin_m)
            .with_context(|| path.display().to_string())?,
        _ => None,
    };
    Ok((items, fence))
}
