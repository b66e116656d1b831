//! The daemon's status page (`GET /`), each job's map (`GET /missions/{id}/map.svg`) and elevation
//! profile (`GET /missions/{id}/profile.svg`, drawn from the [`ElevationProfile`] in the record).
//!
//! A job keeps a [`JobMap`] in its record once planned: the terrain it used (a configured name or
//! a file), the cells the mission's ceiling and no-fly zones made obstacles, the planned path and
//! the waypoints. The map is redrawn from it with [`crate::render::map_svg`], so it is the picture
//! `antplan render` draws for that mission and path, and it survives a restart of the daemon.
//!
//! The page is one HTML document with inline CSS and JS (no external assets: ground stations are
//! often offline). Its script fetches `/vehicles` and `/missions` every 2 s and the selected job's
//! map when the selection or the job's state changes. It goes through the same bearer-token check
//! as the rest of the API: there is no token in URLs (they end up in logs and browser history), so
//! with a token configured the browser must send `Authorization: Bearer TOKEN` itself (a
//! header-setting browser extension, or a reverse proxy that adds it); without a token, keep the
//! daemon on loopback (`listen: 127.0.0.1`) or behind such a proxy.

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use serde::{Deserialize, Serialize};

use super::jobs::JobRecord;
use super::terrains::load_within;
use super::Shared;
use crate::planner::Algorithm;
use crate::render::{
    map_svg, profile_svg, ElevationProfile, MapScene, PathLayer, Size, WaypointMark,
};
use crate::terrain::{Cell, Grid};

/// Width of the map SVG, pixels (the `antplan render` default).
const MAP_WIDTH_PX: u32 = 800;
/// Height of the map SVG, pixels (the `antplan render` default).
const MAP_HEIGHT_PX: u32 = 760;
/// Height of the profile SVG, pixels (the `antplan render --profile` default).
const PROFILE_HEIGHT_PX: u32 = 440;

/// The terrain a job was planned on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub(crate) enum TerrainRef {
    /// A terrain of the daemon's configuration, by name.
    Named {
        /// Its name.
        name: String,
    },
    /// A terrain file loaded for the job.
    File {
        /// Its path on the daemon's machine.
        path: String,
        /// The mission's area, for a tile set read for it ([`crate::mission::area`]).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        area: Option<crate::terrain::window::LatLonBox>,
    },
}

/// A numbered waypoint of a job's mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct WaypointCell {
    /// The mission item that flies to it.
    pub(crate) seq: u16,
    /// Its cell `[row, col]`.
    pub(crate) cell: [usize; 2],
}

/// The planned path and what the mission added to the terrain: all a map needs besides the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct PlannedPath {
    /// The planner that made the path.
    pub(crate) algorithm: Algorithm,
    /// The path's cells `[row, col]`, start first.
    pub(crate) path: Vec<[usize; 2]>,
    /// Length in cells (diagonal steps count √2).
    pub(crate) length_cells: f64,
    /// Length over the grid, metres.
    pub(crate) length_m: f64,
    /// Direction changes along the path.
    pub(crate) turns: usize,
    /// The mission's waypoints.
    pub(crate) waypoints: Vec<WaypointCell>,
    /// Cells the mission's ceiling and no-fly zones turned into obstacles, as runs
    /// `[first row-major index, count]` (compact for the large regions a ceiling makes).
    pub(crate) added_obstacles: Vec<[usize; 2]>,
    /// Runs past [`super::prepare::MAX_RECORDED_RUNS`], counted but not kept (nor drawn).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub(crate) added_obstacles_omitted: usize,
    /// The elevation profile (`GET /missions/{id}/profile.svg`); absent in older records.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) profile: Option<ElevationProfile>,
    /// The geofence and rally points, drawn on the map; absent without them (and in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) fence: Option<crate::render::FenceLayer>,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// What a job's record keeps to redraw its map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct JobMap {
    /// The terrain.
    pub(crate) terrain: TerrainRef,
    /// The path and the mission's obstacles.
    #[serde(flatten)]
    pub(crate) planned: PlannedPath,
}

/// Runs `[first index, count]` of the cells blocked in `after` but not in `before` (same length).
pub(crate) fn added_obstacle_runs(before: &[bool], after: &[bool]) -> Vec<[usize; 2]> {
    let mut runs: Vec<[usize; 2]> = Vec::new();
    for (i, (b, a)) in before.iter().zip(after).enumerate() {
        if *a && !*b {
            match runs.last_mut() {
                Some(r) if r[0] + r[1] == i => r[1] += 1,
                _ => runs.push([i, 1]),
            }
        }
    }
    runs
}

/// Why a job has no map.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
enum MapError {
    /// No such job.
    #[error("no job `{0}`")]
    UnknownJob(String),
    /// The job has not been planned (yet, or ever: its planning failed).
    #[error("job `{id}` is not planned yet (state: {state})")]
    NotPlanned {
        /// The job.
        id: String,
        /// Its state, in words.
        state: String,
    },
    /// Its terrain cannot be had any more.
    #[error("job `{id}`: terrain unavailable: {message}")]
    Terrain {
        /// The job.
        id: String,
        /// Why.
        message: String,
    },
    /// The renderer refused the scene (e.g. the terrain file changed size since the plan).
    #[error("job `{id}`: cannot draw the map: {message}")]
    Render {
        /// The job.
        id: String,
        /// Why.
        message: String,
    },
}

impl MapError {
    fn status(&self) -> StatusCode {
        match self {
            MapError::UnknownJob(_) => StatusCode::NOT_FOUND,
            MapError::NotPlanned { .. } => StatusCode::CONFLICT,
            MapError::Terrain { .. } | MapError::Render { .. } => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
}

fn cell(c: [usize; 2]) -> Cell {
    Cell {
        row: c[0],
        col: c[1],
    }
}

/// Draws a job's map over `grid` (the terrain as configured, before the mission's obstacles).
fn draw_job_map(record: &JobRecord, map: &JobMap, mut grid: Grid) -> Result<String, MapError> {
    let id = record.id.clone();
    let not_planned = || MapError::NotPlanned {
        id: id.clone(),
        state: serde_json::to_value(record.state)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
    };
    let plan = record.plan.as_ref().ok_or_else(not_planned)?;
    let p = &map.planned;
    for &[first, count] in &p.added_obstacles {
        let end = first.checked_add(count).filter(|&e| e <= grid.len());
        let Some(end) = end else {
            return Err(MapError::Render {
                id,
                message: format!(
                    "the terrain has {} cells now, fewer than when the job was planned",
                    grid.len()
                ),
            });
        };
        for i in first..end {
            let c = grid.cell_at(i);
            grid.set_blocked(c, true);
        }
    }
    let scene = MapScene {
        title: format!("{} (waypoints: {})", record.mission, p.algorithm.name()),
        grid: &grid,
        start: cell(plan.start),
        goal: cell(plan.goal),
        paths: vec![PathLayer {
            algorithm: p.algorithm,
            cells: p.path.iter().copied().map(cell).collect(),
            length_cells: p.length_cells,
            length_m: p.length_m,
            turns: p.turns,
        }],
        waypoints: p
            .waypoints
            .iter()
            .map(|w| WaypointMark {
                seq: w.seq,
                cell: cell(w.cell),
            })
            .collect(),
        track: None,
        fence: p.fence.clone(),
    };
    let size = Size::new(MAP_WIDTH_PX, MAP_HEIGHT_PX).map_err(|e| MapError::Render {
        id: id.clone(),
        message: e.to_string(),
    })?;
    map_svg(&scene, size).map_err(|e| MapError::Render {
        id,
        message: e.to_string(),
    })
}

/// A job's map as SVG: finds the record and its terrain (loading a file terrain: blocking).
fn job_map_svg(sh: &Shared, id: &str) -> Result<String, MapError> {
    let record = sh
        .jobs
        .get(id)
        .ok_or_else(|| MapError::UnknownJob(id.into()))?;
    let Some(map) = record.map.clone() else {
        return Err(not_planned(id, &record));
    };
    let grid = match &map.terrain {
        TerrainRef::Named { name } => match sh.terrains.get(name) {
            Some(g) => Grid::clone(&g),
            None => {
                return Err(MapError::Terrain {
                    id: id.into(),
                    message: format!("`{name}` is no longer a configured terrain"),
                })
            }
        },
        TerrainRef::File { path, area } => {
            load_within(std::path::Path::new(path), &sh.roots, area.as_ref()).map_err(|e| {
                MapError::Terrain {
                    id: id.into(),
                    message: e.to_string(),
                }
            })?
        }
    };
    draw_job_map(&record, &map, grid)
}

/// The refusal to draw job `id`, not (yet) planned: its state as the API names it.
fn not_planned(id: &str, record: &JobRecord) -> MapError {
    MapError::NotPlanned {
        id: id.into(),
        state: serde_json::to_value(record.state)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
    }
}

/// A job's elevation profile as SVG, drawn from its record alone.
fn job_profile_svg(sh: &Shared, id: &str) -> Result<String, MapError> {
    let record = sh
        .jobs
        .get(id)
        .ok_or_else(|| MapError::UnknownJob(id.into()))?;
    let Some(profile) = record.map.as_ref().and_then(|m| m.planned.profile.as_ref()) else {
        return Err(not_planned(id, &record));
    };
    let size = Size::new(MAP_WIDTH_PX, PROFILE_HEIGHT_PX).map_err(|e| MapError::Render {
        id: id.into(),
        message: e.to_string(),
    })?;
    profile_svg(&record.mission, profile, size).map_err(|e| MapError::Render {
        id: id.into(),
        message: e.to_string(),
    })
}

/// `GET /missions/{id}/map.svg`.
pub(crate) async fn map_handler(State(sh): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    svg_answer(tokio::task::spawn_blocking(move || job_map_svg(&sh, &id)).await)
}

/// `GET /missions/{id}/profile.svg`.
pub(crate) async fn profile_handler(
    State(sh): State<Arc<Shared>>,
    Path(id): Path<String>,
) -> Response {
    svg_answer(tokio::task::spawn_blocking(move || job_profile_svg(&sh, &id)).await)
}

fn svg_answer(answer: Result<Result<String, MapError>, tokio::task::JoinError>) -> Response {
    match answer {
        Ok(Ok(svg)) => (
            [
                (header::CONTENT_TYPE, "image/svg+xml; charset=utf-8"),
                (header::CACHE_CONTROL, "no-store"),
            ],
            svg,
        )
            .into_response(),
        Ok(Err(e)) => (
            e.status(),
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            e.to_string(),
        )
            .into_response(),
        Err(e) => (
            StatusCode::INTERNAL_SERVER_ERROR,
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            format!("drawing the map crashed: {e}"),
        )
            .into_response(),
    }
}

/// The status page's document.
const PAGE_HTML: &str = include_str!("page.html");

/// `GET /`.
pub(crate) async fn page_handler() -> Response {
    (
        [
            (header::CACHE_CONTROL, "no-store"),
            // Everything is inline and same-origin; nothing else may load or run.
            (
                header::CONTENT_SECURITY_POLICY,
                "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src 'self'; img-src 'self' data:",
            ),
        ],
        Html(PAGE_HTML),
    )
        .into_response()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::jobs::{JobSource, JobState};
    use crate::daemon::prepare::PlanSummary;

    #[test]
    fn runs_cover_exactly_the_added_cells() {
        let before = [false, true, false, false, false, true, false];
        let after = [true, true, true, true, false, true, true];
        assert_eq!(
            added_obstacle_runs(&before, &after),
            vec![[0, 1], [2, 2], [6, 1]]
        );
        assert!(added_obstacle_runs(&after, &after).is_empty());
    }

    fn record(plan: bool) -> JobRecord {
        JobRecord {
            id: "j1".into(),
            mission: "m<&>".into(),
            vehicle: "v".into(),
            source: JobSource::Api,
            state: JobState::Done,
            queue_position: None,
            reason: None,
            created_unix_s: 0.0,
            updated_unix_s: 0.0,
            plan: plan.then(|| PlanSummary {
                algorithm: "astar".into(),
                seed: 0,
                start: [0, 0],
                goal: [2, 2],
                cells: 3,
                length_m: 2.8,
                turning_points: 2,
                waypoints: 2,
                items: 3,
                lowest_clearance_m: None,
                planning_ms: 0.0,
                warnings: vec![],
                horizontal_m: None,
                climb_m: None,
                descent_m: None,
                flight_time_s: None,
                legs: vec![],
            }),
            items: vec![],
            progress: None,
            readback: None,
            map: None,
            steps: Vec::new(),
        }
    }

    fn map() -> JobMap {
        JobMap {
            terrain: TerrainRef::Named { name: "t".into() },
            planned: PlannedPath {
                algorithm: Algorithm::Astar,
                path: vec![[0, 0], [1, 1], [2, 2]],
                length_cells: 2.0 * std::f64::consts::SQRT_2,
                length_m: 2.8,
                turns: 0,
                waypoints: vec![
                    WaypointCell {
                        seq: 1,
                        cell: [0, 0],
                    },
                    WaypointCell {
                        seq: 2,
                        cell: [2, 2],
                    },
                ],
                added_obstacles: vec![[2, 1]],
                added_obstacles_omitted: 0,
                profile: None,
                fence: None,
            },
        }
    }

    #[test]
    fn draws_the_path_and_the_escaped_title() {
        let svg = draw_job_map(&record(true), &map(), Grid::flat(3, 3)).unwrap();
        assert_eq!(svg.matches("class=\"path\"").count(), 1, "{svg}");
        assert!(svg.contains("m&lt;&amp;&gt;"));
        assert!(!svg.contains("m<&>"));
    }

    #[test]
    fn a_smaller_terrain_or_no_plan_is_an_error_not_a_panic() {
        let e = draw_job_map(&record(true), &map(), Grid::flat(1, 2)).unwrap_err();
        assert!(matches!(e, MapError::Render { .. }), "{e}");
        let e = draw_job_map(&record(false), &map(), Grid::flat(3, 3)).unwrap_err();
        assert_eq!(e.status(), StatusCode::CONFLICT);
        assert!(e.to_string().contains("not planned yet"), "{e}");
    }

    #[test]
    fn records_saved_before_maps_existed_still_load() {
        let mut v = serde_json::to_value(record(true)).unwrap();
        v.as_object_mut().unwrap().remove("map");
        let r: JobRecord = serde_json::from_value(v).unwrap();
        assert_eq!(r.map, None);
        assert_eq!(r, record(true));
    }

    #[test]
    fn job_map_round_trips_through_json() {
        let m = map();
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<JobMap>(&text).unwrap(), m);
    }
}
