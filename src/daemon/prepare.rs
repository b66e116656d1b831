//! The daemon's adapter to the library's one pipeline ([`crate::mission::pipeline::run`]): a
//! submitted mission over an already-loaded grid → items, the summary the API shows and the job's
//! map (pure: no files, no sockets; it runs on `spawn_blocking`).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::mission::pipeline::{self, PipelineError};
use crate::mission::{MissionFile, MissionItem};
use crate::planner::Budget;
use crate::terrain::Grid;

/// What the planner and the builder made of a mission, as the API shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct PlanSummary {
    /// The planner that ran.
    pub(crate) algorithm: String,
    /// Its seed.
    pub(crate) seed: u64,
    /// Start cell `[row, col]`.
    pub(crate) start: [usize; 2],
    /// Goal cell `[row, col]`.
    pub(crate) goal: [usize; 2],
    /// Cells of the path.
    pub(crate) cells: usize,
    /// Path length over the terrain, metres.
    pub(crate) length_m: f64,
    /// Turning points, start and goal included.
    pub(crate) turning_points: usize,
    /// Waypoints after smoothing.
    pub(crate) waypoints: usize,
    /// Mission items, home included.
    pub(crate) items: usize,
    /// The lowest clearance over any leg, metres.
    pub(crate) lowest_clearance_m: Option<f64>,
    /// Planning time, milliseconds.
    pub(crate) planning_ms: f64,
    /// The builder's warnings.
    pub(crate) warnings: Vec<String>,
    /// Horizontal distance flown, metres (absent in older records).
    #[serde(default)]
    pub(crate) horizontal_m: Option<f64>,
    /// Total climb, take-off included, metres.
    #[serde(default)]
    pub(crate) climb_m: Option<f64>,
    /// Total descent, landing included, metres.
    #[serde(default)]
    pub(crate) descent_m: Option<f64>,
    /// Flight time from take-off to touch-down, seconds
    /// ([`crate::mission::flight_time`]).
    #[serde(default)]
    pub(crate) flight_time_s: Option<f64>,
    /// Per leg: distance, climb, descent, time.
    #[serde(default)]
    pub(crate) legs: Vec<crate::mission::flight_time::FlightLeg>,
}

/// A planned and built mission.
#[derive(Debug, Clone)]
pub(crate) struct Prepared {
    /// The summary.
    pub(crate) summary: PlanSummary,
    /// The items, seq 0 = home.
    pub(crate) items: Vec<MissionItem>,
    /// The path and the mission's obstacles, for the job's map.
    pub(crate) planned: super::page::PlannedPath,
    /// The terrain the mission was planned over (its heights answer the vehicle's terrain
    /// requests once the mission is uploaded).
    pub(crate) grid: Arc<Grid>,
    /// The mission's fence and rally points, uploaded after it.
    pub(crate) fence: Option<crate::link::fence_upload::FenceToUpload>,
    /// The terrain as loaded, without the mission's obstacles (an in-flight re-plan starts from it).
    pub(crate) terrain: Arc<Grid>,
}

/// The most runs of added obstacles a job record keeps for its map: a striped terrain under a
/// ceiling adds a run per stripe and row (500 000 on 1000 x 1000 cells, 22 MB of record), so the
/// runs past these 4096 (64 KiB) are counted in `added_obstacles_omitted`, not kept.
const MAX_RECORDED_RUNS: usize = 4096;

/// The runs of cells blocked in `after` but not in `before`, the first [`MAX_RECORDED_RUNS`] of
/// them, and how many more there are.
fn recorded_runs(before: &[bool], after: &[bool]) -> (Vec<[usize; 2]>, usize) {
    let mut runs = super::page::added_obstacle_runs(before, after);
    let omitted = runs.len().saturating_sub(MAX_RECORDED_RUNS);
    runs.truncate(MAX_RECORDED_RUNS);
    runs.shrink_to_fit();
    (runs, omitted)
}

/// Runs the pipeline for `file` over `terrain` within `budget` (ceiling, no-fly zones, start and
/// goal, plan, build); the error is the pipeline's, the message the CLI prints. The job
/// plans over its own copy (the mission adds its obstacles to it) and keeps the shared grid when
/// the mission added none.
pub(crate) fn prepare(
    file: &MissionFile,
    terrain: Arc<Grid>,
    budget: &Budget,
) -> Result<Prepared, PipelineError> {
    let planned = pipeline::run_within(file, Grid::clone(&terrain), budget)?;
    let (summary, path) = describe(file, &planned, &terrain);
    let pipeline::PlannedMission {
        prepared,
        built,
        fence,
        ..
    } = planned;
    let fence = crate::link::fence_upload::FenceToUpload::for_mission(
        fence.as_ref(),
        file.max_altitude_m,
        built.home.1,
    );
    Ok(Prepared {
        summary,
        fence,
        items: built.items,
        planned: path,
        grid: if prepared.grid.obstacles() == terrain.obstacles() {
            terrain.clone()
        } else {
            Arc::new(prepared.grid)
        },
        terrain,
    })
}

/// What the API shows of a planned mission (`file` over `terrain`, the grid before the mission's
/// obstacles): its summary and what its map is redrawn from. A re-plan is shown the same way.
pub(crate) fn describe(
    file: &MissionFile,
    planned: &pipeline::PlannedMission,
    terrain: &Grid,
) -> (PlanSummary, super::page::PlannedPath) {
    let pipeline::PlannedMission {
        prepared,
        plan,
        built,
        fence,
        ..
    } = planned;
    let (added_obstacles, added_obstacles_omitted) =
        recorded_runs(terrain.obstacles(), prepared.grid.obstacles());
    let (start, goal) = (prepared.start, prepared.goal);
    let summary = PlanSummary {
        algorithm: plan.algorithm.name().to_string(),
        seed: plan.seed,
        start: [start.row, start.col],
        goal: [goal.row, goal.col],
        cells: built.counts.cells,
        length_m: plan.length_m,
        turning_points: built.counts.turning_points,
        waypoints: built.counts.smoothed,
        items: built.items.len(),
        lowest_clearance_m: built.lowest_leg().map(|l| l.min_clearance_m),
        planning_ms: plan.elapsed.as_secs_f64() * 1000.0,
        warnings: built.warnings.clone(),
        horizontal_m: Some(built.flight.horizontal_m),
        climb_m: Some(built.flight.climb_m),
        descent_m: Some(built.flight.descent_m),
        flight_time_s: Some(built.flight.total_s),
        legs: built.flight.legs.clone(),
    };
    let path = super::page::PlannedPath {
        algorithm: plan.algorithm,
        path: plan.cells.iter().map(|c| [c.row, c.col]).collect(),
        length_cells: plan.length_cells,
        length_m: plan.length_m,
        turns: plan.turns,
        waypoints: built
            .waypoints
            .iter()
            .map(|w| super::page::WaypointCell {
                seq: w.seq,
                cell: [w.cell.row, w.cell.col],
            })
            .collect(),
        added_obstacles,
        added_obstacles_omitted,
        profile: Some(crate::render::ElevationProfile::of(
            &prepared.grid,
            built,
            file.max_altitude_m,
        )),
        fence: fence.as_ref().and_then(|f| {
            prepared
                .grid
                .georef()
                .map(|g| crate::render::FenceLayer::of_plan(f, g))
        }),
    };
    (summary, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain");
        super::super::terrains::load_terrain_file(&dir.join("paper-10x10.yaml")).unwrap()
    }

    #[test]
    fn plans_and_builds_a_mission() {
        let file = MissionFile::from_yaml(
            "terrain: x\nstart: {row: 0, col: 0}\ngoal: {row: 9, col: 9}\nplanner: {algorithm: astar}\n",
        )
        .unwrap();
        let p = prepare(&file, Arc::new(grid()), &Budget::unlimited()).unwrap();
        assert_eq!(p.items.len(), p.summary.items);
        assert!(p.items.len() >= 3);
        assert_eq!(p.summary.goal, [9, 9]);
        assert_eq!(p.summary.algorithm, "astar");
    }

    /// A grid of 10 m cells near 47° N, 8° E.
    fn georeferenced(name: &str, rows: usize, cols: usize, heights: Vec<f64>) -> Grid {
        let georef = crate::geo::Georef::LocalTangent {
            origin: crate::geo::LatLon {
                lat_deg: 47.0,
                lon_deg: 8.0,
            },
            cell_size_m: 10.0,
        };
        Grid::new(
            name,
            rows,
            cols,
            heights,
            vec![false; rows * cols],
            Some(georef),
        )
        .unwrap()
    }

    #[test]
    fn a_mission_adding_no_obstacle_keeps_the_shared_grid_and_one_adding_some_its_own() {
        // 10 x 10 cells at 0 m, a 1000 m hill at (5, 5).
        let mut heights = vec![0.0; 100];
        heights[55] = 1000.0;
        let g = Arc::new(georeferenced("hill", 10, 10, heights));
        let file = |extra: &str| {
            MissionFile::from_yaml(&format!(
                "terrain: x\nstart: {{row: 0, col: 0}}\ngoal: {{row: 9, col: 9}}\nplanner: {{algorithm: astar}}\n{extra}"
            ))
            .unwrap()
        };
        let p = prepare(&file(""), g.clone(), &Budget::unlimited()).unwrap();
        assert!(Arc::ptr_eq(&p.grid, &g), "no copy kept");
        let p = prepare(
            &file("max_altitude_m: 500\n"),
            g.clone(),
            &Budget::unlimited(),
        )
        .unwrap();
        assert!(!Arc::ptr_eq(&p.grid, &g));
        assert_eq!(p.planned.added_obstacles, [[55, 1]]);
        let hill = crate::terrain::Cell::new(5, 5);
        assert!(p.grid.is_blocked(hill));
        assert!(!g.is_blocked(hill), "the shared grid unchanged");
    }

    #[test]
    fn a_record_keeps_at_most_the_cap_of_obstacle_runs_and_counts_the_rest() {
        // Every other cell blocked: one run per blocked cell.
        let n = 2 * (MAX_RECORDED_RUNS + 10);
        let before = vec![false; n];
        let after: Vec<bool> = (0..n).map(|i| i % 2 == 0).collect();
        let (runs, omitted) = recorded_runs(&before, &after);
        assert_eq!(runs.len(), MAX_RECORDED_RUNS);
        assert_eq!(omitted, 10);
        assert_eq!(runs[1], [2, 1]);
        // At the cap: all kept, none omitted.
        let (runs, omitted) = recorded_runs(
            &before[..2 * MAX_RECORDED_RUNS],
            &after[..2 * MAX_RECORDED_RUNS],
        );
        assert_eq!((runs.len(), omitted), (MAX_RECORDED_RUNS, 0));
    }

    #[test]
    fn a_striped_terrain_under_a_ceiling_makes_a_bounded_record() {
        // 200 x 200 cells, every other column a 1000 m wall: 20 000 runs under a ceiling.
        let (rows, cols) = (200, 200);
        let heights = (0..rows * cols)
            .map(|i| if (i % cols) % 2 == 1 { 1000.0 } else { 0.0 })
            .collect();
        let g = georeferenced("striped", rows, cols, heights);
        let file = MissionFile::from_yaml(
            "terrain: x\nstart: {row: 0, col: 0}\ngoal: {row: 199, col: 0}\nplanner: {algorithm: astar}\nmax_altitude_m: 500\nclearance_m: 30\n",
        )
        .unwrap();
        let p = prepare(&file, Arc::new(g), &Budget::unlimited()).unwrap();
        assert_eq!(p.planned.added_obstacles.len(), MAX_RECORDED_RUNS);
        assert_eq!(
            p.planned.added_obstacles_omitted,
            rows * cols / 2 - MAX_RECORDED_RUNS
        );
        let bytes = serde_json::to_vec_pretty(&p.planned).unwrap().len();
        assert!(bytes < 400_000, "{bytes} bytes");
    }

    #[test]
    fn refuses_a_start_off_the_grid() {
        let file = MissionFile::from_yaml(
            "terrain: x\nstart: {row: 50, col: 0}\ngoal: {row: 9, col: 9}\n",
        )
        .unwrap();
        let err = prepare(&file, Arc::new(grid()), &Budget::unlimited())
            .unwrap_err()
            .to_string();
        assert!(err.contains("outside"), "{err}");
    }

    #[test]
    fn explains_a_start_on_a_ceiling_obstacle_as_the_cli_does() {
        let g = grid();
        let h = g.height_m(crate::terrain::Cell::new(0, 0));
        let file = MissionFile::from_yaml(&format!(
            "terrain: x\nstart: {{row: 0, col: 0}}\ngoal: {{row: 9, col: 9}}\nclearance_m: 30\nmax_altitude_m: {}\n",
            h + 10.0
        ))
        .unwrap();
        let err = prepare(&file, Arc::new(g), &Budget::unlimited())
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("start (row 0, col 0) is on an obstacle: its terrain"),
            "{err}"
        );
        assert!(err.contains("is above max_altitude_m"), "{err}");
    }
}
