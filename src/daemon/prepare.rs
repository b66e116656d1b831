//! The daemon's adapter to the library's one pipeline ([`crate::mission::pipeline::run`]): a
//! submitted mission over an already-loaded grid → items, the summary the API shows and the job's
//! map (pure: no files, no sockets; it runs on `spawn_blocking`).

use serde::{Deserialize, Serialize};

use crate::mission::pipeline;
use crate::mission::{MissionFile, MissionItem};
use crate::planner::Budget;
use crate::terrain::Grid;

/// What the planner and the builder made of a mission, as the API shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// The planner that ran.
    pub algorithm: String,
    /// Its seed.
    pub seed: u64,
    /// Start cell `[row, col]`.
    pub start: [usize; 2],
    /// Goal cell `[row, col]`.
    pub goal: [usize; 2],
    /// Cells of the path.
    pub cells: usize,
    /// Path length over the terrain, metres.
    pub length_m: f64,
    /// Turning points, start and goal included.
    pub turning_points: usize,
    /// Waypoints after smoothing.
    pub waypoints: usize,
    /// Mission items, home included.
    pub items: usize,
    /// The lowest clearance over any leg, metres.
    pub lowest_clearance_m: Option<f64>,
    /// Planning time, milliseconds.
    pub planning_ms: f64,
    /// The builder's warnings.
    pub warnings: Vec<String>,
    /// Horizontal distance flown, metres (absent in older records).
    #[serde(default)]
    pub horizontal_m: Option<f64>,
    /// Total climb, take-off included, metres.
    #[serde(default)]
    pub climb_m: Option<f64>,
    /// Total descent, landing included, metres.
    #[serde(default)]
    pub descent_m: Option<f64>,
    /// Flight time from take-off to touch-down, seconds
    /// ([`crate::mission::flight_time`]).
    #[serde(default)]
    pub flight_time_s: Option<f64>,
    /// Per leg: distance, climb, descent, time.
    #[serde(default)]
    pub legs: Vec<crate::mission::flight_time::FlightLeg>,
}

/// A planned and built mission.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The summary.
    pub summary: PlanSummary,
    /// The items, seq 0 = home.
    pub items: Vec<MissionItem>,
    /// The path and the mission's obstacles, for the job's map.
    pub planned: super::page::PlannedPath,
    /// The terrain the mission was planned over (its heights answer the vehicle's terrain
    /// requests once the mission is uploaded).
    pub grid: std::sync::Arc<Grid>,
    /// The mission's fence and rally points, uploaded after it.
    pub fence: Option<crate::link::fence_upload::FenceToUpload>,
}

/// Runs the pipeline for `file` over `grid` within `budget` (ceiling, no-fly zones, start and goal, plan, build);
/// the error is the pipeline's message, the same the CLI prints.
pub fn prepare(file: &MissionFile, grid: Grid, budget: &Budget) -> Result<Prepared, String> {
    let terrain_obstacles = grid.obstacles().to_vec();
    let pipeline::PlannedMission {
        prepared,
        plan,
        built,
        fence,
        ..
    } = pipeline::run_within(file, grid, budget).map_err(|e| e.to_string())?;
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
    let planned = super::page::PlannedPath {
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
        added_obstacles: super::page::added_obstacle_runs(
            &terrain_obstacles,
            prepared.grid.obstacles(),
        ),
        profile: Some(crate::render::ElevationProfile::of(
            &prepared.grid,
            &built,
            file.max_altitude_m,
        )),
        fence: fence.as_ref().and_then(|f| {
            prepared
                .grid
                .georef()
                .map(|g| crate::render::FenceLayer::of_plan(f, g))
        }),
    };
    let fence = crate::link::fence_upload::FenceToUpload::for_mission(
        fence.as_ref(),
        file.max_altitude_m,
        built.home.1,
    );
    Ok(Prepared {
        summary,
        fence,
        items: built.items,
        planned,
        grid: std::sync::Arc::new(prepared.grid),
    })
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
        let p = prepare(&file, grid(), &Budget::unlimited()).unwrap();
        assert_eq!(p.items.len(), p.summary.items);
        assert!(p.items.len() >= 3);
        assert_eq!(p.summary.goal, [9, 9]);
        assert_eq!(p.summary.algorithm, "astar");
    }

    #[test]
    fn refuses_a_start_off_the_grid() {
        let file = MissionFile::from_yaml(
            "terrain: x\nstart: {row: 50, col: 0}\ngoal: {row: 9, col: 9}\n",
        )
        .unwrap();
        let err = prepare(&file, grid(), &Budget::unlimited()).unwrap_err();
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
        let err = prepare(&file, g, &Budget::unlimited()).unwrap_err();
        assert!(
            err.starts_with("start (row 0, col 0) is on an obstacle: its terrain"),
            "{err}"
        );
        assert!(err.contains("is above max_altitude_m"), "{err}");
    }
}
