//! Turning a submitted mission into items: the daemon's twin of the CLI's `load_mission` + plan +
//! build, over an already-loaded grid (pure: no files, no sockets; it runs on `spawn_blocking`).

use serde::{Deserialize, Serialize};

use crate::mission::{self, MissionFile, MissionItem, Place};
use crate::planner::{self, Budget};
use crate::terrain::{rasterise_no_fly, Cell, Grid};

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
}

fn resolve(grid: &Grid, place: Place, what: &str) -> Result<Cell, String> {
    let cell = match place {
        Place::Cell(c) => Cell::from(c),
        Place::LatLon(p) => {
            if grid.georef().is_none() {
                return Err(format!(
                    "{what} is given in lat/lon but the terrain has no georeference"
                ));
            }
            grid.cell_of(p).ok_or_else(|| {
                format!(
                    "{what} ({:.7}, {:.7}) is outside the terrain",
                    p.lat_deg, p.lon_deg
                )
            })?
        }
    };
    if !grid.contains(cell) {
        return Err(format!(
            "{what} {cell} is outside the {}×{} grid",
            grid.rows(),
            grid.cols()
        ));
    }
    if grid.is_blocked(cell) {
        return Err(format!("{what} {cell} is on an obstacle"));
    }
    Ok(cell)
}

/// Applies the mission's ceiling and no-fly zones to `grid`, plans (within `budget`) and builds
/// the items.
pub fn prepare(file: &MissionFile, mut grid: Grid, budget: &Budget) -> Result<Prepared, String> {
    let terrain_obstacles = grid.obstacles().to_vec();
    if let Some(ceiling) = file.max_altitude_m {
        grid.block_above_ceiling(ceiling, file.clearance_m);
    }
    for (i, zone) in file.no_fly.iter().enumerate() {
        let label = zone.name.clone().unwrap_or_else(|| format!("no_fly[{i}]"));
        rasterise_no_fly(&mut grid, &zone.polygon)
            .map_err(|e| format!("no-fly zone `{label}`: {e}"))?;
    }
    let start = resolve(&grid, file.start, "start")?;
    let goal = resolve(&grid, file.goal, "goal")?;
    let plan = planner::plan_seeded_within(&grid, start, goal, &file.planner, budget)
        .map_err(|e| e.to_string())?;
    let built = mission::build(&grid, &plan.cells, file).map_err(|e| e.to_string())?;
    let summary = PlanSummary {
        algorithm: serde_json::to_value(plan.algorithm)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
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
        added_obstacles: super::page::added_obstacle_runs(&terrain_obstacles, grid.obstacles()),
    };
    Ok(Prepared {
        summary,
        items: built.items,
        planned,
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
}
