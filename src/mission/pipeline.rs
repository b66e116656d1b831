//! The one way from a mission file and its terrain to a mission: validate, add the mission's
//! obstacles (ceiling, no-fly zones), place start and goal, plan, build, validate the items.
//!
//! The CLI (`plan`, `export`, `upload`, `render`, `bench`), the daemon and the demo all go through
//! here, so each rule is made once: a start on an obstacle is explained the same way everywhere,
//! the planner's work bounds hold everywhere, and every built mission passes the same item
//! validation as a file uploaded as it is.
//!
//! Pure: takes a parsed [`MissionFile`] and an already-loaded [`Grid`] (reading files is the
//! caller's job). [`run`] is the whole chain in one call; [`prepare`] with
//! [`PreparedMission::problem`] and [`PreparedMission::build`] are its steps, for callers that plan
//! more than once over the same prepared grid.

use crate::mission::band::block_cliffs;
use crate::mission::fence::{self, FenceError, FencePlan, FenceReport};
use crate::mission::validate::{validate_items, ItemError};
use crate::mission::{self, BuiltMission, MissionConfigError, MissionError, MissionFile, Place};
use crate::planner::{astar, Budget, PlanError, PlanResult, PlannerConfig, Problem};
use crate::terrain::{rasterise_no_fly_within, Cell, Grid, TerrainError};

/// Why a mission file could not become a mission. The message of each says everything (no
/// `source()` chain to print as well), so that it can be shown as it is.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A value of the mission file out of range, a planner bound included (bad input).
    #[error("{0}")]
    Invalid(MissionConfigError),
    /// A no-fly zone that cannot be applied to the terrain.
    #[error("no-fly zone `{zone}`: {message}")]
    NoFly {
        /// The zone's `name`, or `no_fly[i]`.
        zone: String,
        /// What is wrong with it.
        message: String,
    },
    /// A start or goal that is not a free cell of the grid, and why.
    #[error("{what} {reason}")]
    Place {
        /// `start` or `goal`.
        what: &'static str,
        /// What is wrong, e.g. "(row 0, col 0) is on an obstacle".
        reason: String,
    },
    /// The planner found no path or refused its parameters.
    #[error("{0}")]
    Plan(PlanError),
    /// The planned path could not become a safe mission.
    #[error("{0}")]
    Build(MissionError),
    /// The fence cannot be built, or the path, a rally point or the return point conflicts with it.
    #[error("{0}")]
    Fence(FenceError),
    /// The built items fail the item validation (a bug: please report it).
    #[error("internal error: the built mission fails the item validation: {0}")]
    Items(ItemError),
}

/// A mission ready to plan: its grid with the ceiling's and the no-fly zones' obstacles added, and
/// its start and goal cells (both free).
#[derive(Debug, Clone)]
pub struct PreparedMission {
    /// The terrain with every obstacle of the mission applied.
    pub grid: Grid,
    /// The cell of the mission's `start`, not an obstacle.
    pub start: Cell,
    /// The cell of the mission's `goal`, not an obstacle.
    pub goal: Cell,
    /// Cells that became obstacles because of `max_altitude_m`.
    pub ceiling_obstacles: usize,
    /// Cells that became obstacles because of `max_agl_m` (feet of cliffs taller than the band).
    pub band_obstacles: usize,
    /// Per no-fly zone (its label), the cells it made obstacles.
    pub no_fly_obstacles: Vec<(String, usize)>,
    /// Per fence zone (its name), the cells kept out so that the path keeps `fence.margin_m`
    /// from it ([`crate::mission::fence::keep_out`]); the terrain's own extent, the fence when
    /// none is given, keeps its margin by the half-cell corridor and is not listed.
    pub fence_obstacles: Vec<(String, usize)>,
    /// The mission's fence and rally points (`fence:`, `rally:`), already checked against the
    /// terrain (rally points and return point); the path is checked in [`PreparedMission::build`].
    pub fence: Option<FencePlan>,
    /// Home's ground (the start cell's terrain), metres AMSL.
    home_ground_m: f64,
    /// The mission's `clearance_m`.
    pub(crate) clearance_m: f64,
}

/// A planned and built mission.
#[derive(Debug, Clone)]
pub struct PlannedMission {
    /// The prepared grid, start and goal.
    pub prepared: PreparedMission,
    /// The planner's result.
    pub(crate) plan: PlanResult,
    /// The mission built from it (items validated).
    pub built: BuiltMission,
    /// The fence and rally points, when the mission has them.
    pub(crate) fence: Option<FencePlan>,
}

/// Why a start or goal cell is an obstacle.
#[derive(Debug, Clone, PartialEq)]
enum Blocked {
    Free,
    Terrain,
    Ceiling,
    Band,
    Zone(String),
}

/// The cell a place names, if it is on the grid (obstacles are looked at later).
fn locate(grid: &Grid, place: Place, what: &'static str) -> Result<Cell, PipelineError> {
    let err = |reason: String| PipelineError::Place { what, reason };
    let cell = match place {
        Place::Cell(c) => Cell::from(c),
        Place::LatLon(p) => {
            if grid.georef().is_none() {
                return Err(err(
                    "is given in lat/lon but the terrain has no georeference".into(),
                ));
            }
            grid.cell_of(p).ok_or_else(|| {
                err(format!(
                    "({:.7}, {:.7}) is outside the terrain",
                    p.lat_deg, p.lon_deg
                ))
            })?
        }
    };
    if !grid.contains(cell) {
        return Err(err(format!(
            "{cell} is outside the {}×{} grid",
            grid.rows(),
            grid.cols()
        )));
    }
    Ok(cell)
}

fn refuse_blocked(
    grid: &Grid,
    file: &MissionFile,
    what: &'static str,
    cell: Cell,
    why: &Blocked,
) -> Result<(), PipelineError> {
    let reason = match why {
        Blocked::Free => return Ok(()),
        Blocked::Terrain => format!("{cell} is on an obstacle of the terrain"),
        Blocked::Ceiling => format!(
            "{cell} is on an obstacle: its terrain ({:.1} m) plus clearance_m ({:.1} m) is above max_altitude_m ({:.1} m)",
            grid.height_m(cell),
            file.clearance_m,
            file.max_altitude_m.unwrap_or(f64::NAN)
        ),
        Blocked::Band => format!(
            "{cell} is on an obstacle: a neighbour within half a cell is more than max_agl_m ({:.1} m) less clearance_m ({:.1} m) higher than its terrain ({:.1} m): no altitude above it is in the band",
            file.max_agl_m.unwrap_or(f64::NAN),
            file.clearance_m,
            grid.height_m(cell),
        ),
        Blocked::Zone(zone) => format!("{cell} is on an obstacle: it is inside no-fly zone `{zone}`"),
    };
    Err(PipelineError::Place { what, reason })
}

/// Validates `file` against `grid` (planner bounds included), applies its ceiling and no-fly zones
/// and places start and goal: everything before planning.
pub fn prepare(file: &MissionFile, grid: Grid) -> Result<PreparedMission, PipelineError> {
    prepare_within(file, grid, &Budget::unlimited())
}

/// [`prepare`] whose no-fly rasterising stops at `budget` with [`PlanError::Stopped`].
fn prepare_within(
    file: &MissionFile,
    mut grid: Grid,
    budget: &Budget,
) -> Result<PreparedMission, PipelineError> {
    file.validate().map_err(PipelineError::Invalid)?;
    file.planner
        .validate_for_grid(grid.len())
        .map_err(|e| PipelineError::Invalid(MissionConfigError::planner(e)))?;
    let start = locate(&grid, file.start, "start")?;
    let goal = locate(&grid, file.goal, "goal")?;
    let mut why = [start, goal].map(|c| {
        if grid.is_blocked(c) {
            Blocked::Terrain
        } else {
            Blocked::Free
        }
    });
    let mut ceiling_obstacles = 0;
    if let Some(ceiling) = file.max_altitude_m {
        ceiling_obstacles = grid.block_above_ceiling(ceiling, file.clearance_m);
        for (w, c) in why.iter_mut().zip([start, goal]) {
            if *w == Blocked::Free && grid.is_blocked(c) {
                *w = Blocked::Ceiling;
            }
        }
    }
    let mut band_obstacles = 0;
    if let Some(max_agl_m) = file.max_agl_m {
        band_obstacles = block_cliffs(&mut grid, file.clearance_m, max_agl_m);
        for (w, c) in why.iter_mut().zip([start, goal]) {
            if *w == Blocked::Free && grid.is_blocked(c) {
                *w = Blocked::Band;
            }
        }
    }
    let mut no_fly_obstacles = Vec::with_capacity(file.no_fly.len());
    for (i, zone) in file.no_fly.iter().enumerate() {
        let label = zone.name.clone().unwrap_or_else(|| format!("no_fly[{i}]"));
        let n = rasterise_no_fly_within(&mut grid, &zone.polygon, budget).map_err(
            |e: TerrainError| match e {
                TerrainError::Stopped(s) => PipelineError::Plan(PlanError::Stopped(s)),
                e => PipelineError::NoFly {
                    zone: label.clone(),
                    message: e.full_message(),
                },
            },
        )?;
        for (w, c) in why.iter_mut().zip([start, goal]) {
            if *w == Blocked::Free && grid.is_blocked(c) {
                *w = Blocked::Zone(label.clone());
            }
        }
        no_fly_obstacles.push((label, n));
    }
    refuse_blocked(&grid, file, "start", start, &why[0])?;
    refuse_blocked(&grid, file, "goal", goal, &why[1])?;
    let home_ground_m = grid.height_m(start);
    let fence = FencePlan::from_mission(file, &grid).map_err(PipelineError::Fence)?;
    let mut fence_obstacles = Vec::new();
    if let Some(f) = &fence {
        // Before any planning: what does not depend on the path.
        let v = f.check_points(&grid, Some(home_ground_m), file.clearance_m);
        if !v.is_empty() {
            return Err(PipelineError::Fence(FenceError::Conflicts(v)));
        }
        fence_obstacles = keep_fence_margin(&mut grid, file, f, [start, goal], budget)?;
    }
    Ok(PreparedMission {
        grid,
        start,
        goal,
        ceiling_obstacles,
        band_obstacles,
        no_fly_obstacles,
        fence_obstacles,
        fence,
        home_ground_m,
        clearance_m: file.clearance_m,
    })
}

/// Blocks the cells each zone of `fence` keeps out at its margin
/// ([`fence::keep_out::block_kept_out`]; the terrain's own extent, the fence when the file gives no
/// inclusion zone, keeps its margin by the half-cell corridor and is left out), so that the path
/// keeps the margin by construction; returns the cells per zone. A zone whose cells would wall the
/// goal off (a start or goal closer to its boundary than a cell) keeps none: the path then passes
/// it as without them, and the built legs are checked against the margin all the same
/// ([`PreparedMission::build`]).
fn keep_fence_margin(
    grid: &mut Grid,
    file: &MissionFile,
    fence: &FencePlan,
    [start, goal]: [Cell; 2],
    budget: &Budget,
) -> Result<Vec<(String, usize)>, PipelineError> {
    let given = file.fence.as_ref().is_some_and(|c| c.inclusion.is_some());
    let pr = fence.projection();
    let mut per_zone = Vec::new();
    for (i, zone) in fence.zones.iter().enumerate() {
        if i == 0 && zone.inclusion && !given {
            continue;
        }
        let cells = fence::keep_out::block_kept_out(
            grid,
            zone,
            fence.margin_m,
            &pr,
            &[start, goal],
            budget,
        )
        .map_err(|s| PipelineError::Plan(PlanError::Stopped(s)))?;
        if !cells.is_empty() && !astar::reachable(grid, start, goal) {
            tracing::info!(
                zone = %zone.name,
                cells = cells.len(),
                margin_m = fence.margin_m,
                "the cells this zone's margin keeps out wall the goal off; planning without them (the legs are still checked against the margin)"
            );
            for c in &cells {
                grid.set_blocked(*c, false);
            }
            per_zone.push((zone.name.clone(), 0));
        } else {
            per_zone.push((zone.name.clone(), cells.len()));
        }
    }
    Ok(per_zone)
}

impl PreparedMission {
    /// Plans from start to goal with `cfg` (the mission's planner block, or a variant of it), its
    /// seed giving the RNG; stops at `budget` (a deadline or a stop flag) with
    /// [`PlanError::Stopped`].
    fn plan_within(
        &self,
        cfg: &PlannerConfig,
        budget: &Budget,
    ) -> Result<PlanResult, PipelineError> {
        self.problem(cfg)?.plan(budget).map_err(plan_error)
    }

    /// The planning problem from start to goal with `cfg`, checked (a command that also compares
    /// with the optimum plans from it, so that A* runs once).
    pub fn problem(&self, cfg: &PlannerConfig) -> Result<Problem<'_>, PipelineError> {
        Problem::new(&self.grid, self.start, self.goal, cfg).map_err(plan_error)
    }

    /// Builds the mission of `file` for a planned path, and validates its items as an upload would.
    pub fn build(
        &self,
        plan: &PlanResult,
        file: &MissionFile,
    ) -> Result<BuiltMission, PipelineError> {
        let built = mission::build(&self.grid, &plan.cells, file).map_err(PipelineError::Build)?;
        validate_items(&built.items).map_err(PipelineError::Items)?;
        if let Some(r) = self.fence_report(&built) {
            if !r.violations.is_empty() {
                return Err(PipelineError::Fence(FenceError::Conflicts(r.violations)));
            }
        }
        Ok(built)
    }

    /// How a built mission's path sits in the fence, `None` without a fence: home and every leg
    /// inside the inclusion zones and outside the exclusion zones by the margin, and the rally
    /// points (see [`crate::mission::fence::check`]).
    pub fn fence_report(&self, built: &BuiltMission) -> Option<FenceReport> {
        let f = self.fence.as_ref()?;
        let legs = fence::check::legs_of(&built.info, &built.legs);
        Some(f.check_path(
            &self.grid,
            Some((built.home.0, self.home_ground_m)),
            &legs,
            self.clearance_m,
        ))
    }
}

/// A planner parameter is the mission file's error; the rest are the plan's.
fn plan_error(e: PlanError) -> PipelineError {
    match e {
        PlanError::Params(p) => PipelineError::Invalid(MissionConfigError::planner(p)),
        e => PipelineError::Plan(e),
    }
}

/// The whole chain: [`prepare`], plan with the mission's planner block, build.
pub fn run(file: &MissionFile, grid: Grid) -> Result<PlannedMission, PipelineError> {
    run_within(file, grid, &Budget::unlimited())
}

/// [`run`] whose no-fly rasterising and planning stop at `budget` (the daemon's time limit).
pub(crate) fn run_within(
    file: &MissionFile,
    grid: Grid,
    budget: &Budget,
) -> Result<PlannedMission, PipelineError> {
    let prepared = prepare_within(file, grid, budget)?;
    let plan = prepared.plan_within(&file.planner, budget)?;
    let built = prepared.build(&plan, file)?;
    Ok(PlannedMission {
        fence: prepared.fence.clone(),
        prepared,
        plan,
        built,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::{Georef, LatLon};

    /// 6×6 cells of 10 m, a 100 m hill at (2, 2); georeferenced.
    fn grid() -> Grid {
        let mut h = vec![0.0; 36];
        h[2 * 6 + 2] = 100.0;
        Grid::new(
            "t",
            6,
            6,
            h,
            vec![false; 36],
            Some(Georef::LocalTangent {
                origin: LatLon {
                    lat_deg: 47.0,
                    lon_deg: 8.0,
                },
                cell_size_m: 10.0,
            }),
        )
        .unwrap()
    }

    fn mission(extra: &str) -> MissionFile {
        MissionFile::from_yaml(&format!(
            "terrain: t\nstart: {{row: 0, col: 0}}\ngoal: {{row: 5, col: 5}}\nplanner: {{algorithm: astar}}\n{extra}"
        ))
        .unwrap()
    }

    /// A flat 12 × 12 grid of 10 m cells, start (0, 0), goal (11, 11), A*, an inclusion circle of
    /// 500 m and an exclusion circle of 10 m at the grid's centre, kept `margin_m` from.
    fn circle_mission(margin_m: f64) -> (MissionFile, Grid) {
        let g = Grid::new(
            "t",
            12,
            12,
            vec![0.0; 144],
            vec![false; 144],
            grid().georef().cloned(),
        )
        .unwrap();
        let c = g.georef().unwrap().to_latlon(6.0, 6.0);
        let f = MissionFile::from_yaml(&format!(
            "terrain: t\nstart: {{row: 0, col: 0}}\ngoal: {{row: 11, col: 11}}\nplanner: {{algorithm: astar}}\n\
             fence:\n  inclusion: {{circle: {{center: {{lat_deg: {lat}, lon_deg: {lon}}}, radius_m: 500}}}}\n\
             \x20 exclusion_circles:\n    - {{center: {{lat_deg: {lat}, lon_deg: {lon}}}, radius_m: 10}}\n  margin_m: {margin_m}\n",
            lat = c.lat_deg,
            lon = c.lon_deg
        ))
        .unwrap();
        (f, g)
    }

    #[test]
    fn the_path_keeps_the_fence_margin_by_construction() {
        // The diagonal passes through the circle; with 15 m kept out of it the path goes round.
        let (f, g) = circle_mission(15.0);
        let m = run(&f, g).unwrap();
        assert_eq!(m.prepared.fence_obstacles.len(), 2);
        assert_eq!(m.prepared.fence_obstacles[0], ("inclusion".to_string(), 0));
        assert!(m.prepared.fence_obstacles[1].1 > 0);
        let closest = m.prepared.fence_report(&m.built).unwrap().closest.unwrap();
        assert!(closest.distance_m >= 15.0, "{closest:?}");
    }

    #[test]
    fn a_zone_whose_margin_walls_the_goal_off_keeps_no_cells() {
        // 60 m kept out of the circle covers the grid's middle from edge to edge: the zone keeps
        // none, and the path, planned as without it, is refused by the fence check.
        let (f, g) = circle_mission(60.0);
        let p = prepare(&f, g.clone()).unwrap();
        assert_eq!(
            p.fence_obstacles,
            vec![
                ("inclusion".to_string(), 0),
                ("exclusion_circles[0]".to_string(), 0)
            ]
        );
        assert_eq!(p.grid.blocked_count(), g.blocked_count());
        assert!(matches!(run(&f, g), Err(PipelineError::Fence(_))));
    }

    #[test]
    fn plans_and_builds_valid_items() {
        let m = run(&mission(""), grid()).unwrap();
        assert_eq!(m.prepared.start, Cell::new(0, 0));
        assert!(m.built.items.len() >= 3);
        validate_items(&m.built.items).unwrap();
    }

    #[test]
    fn a_start_on_a_ceiling_obstacle_is_explained() {
        let f = MissionFile::from_yaml(
            "terrain: t\nstart: {row: 2, col: 2}\ngoal: {row: 5, col: 5}\nclearance_m: 30\nmax_altitude_m: 120\n",
        )
        .unwrap();
        let e = prepare(&f, grid()).unwrap_err().to_string();
        assert_eq!(e, "start (row 2, col 2) is on an obstacle: its terrain (100.0 m) plus clearance_m (30.0 m) is above max_altitude_m (120.0 m)");
    }

    #[test]
    fn a_goal_in_a_no_fly_zone_is_explained() {
        let g = grid();
        let c = g.georef().unwrap().to_latlon(5.5, 5.5);
        let d = 0.00003;
        let f = mission(&format!(
            "no_fly:\n  - name: school\n    polygon: [{{lat_deg: {}, lon_deg: {}}}, {{lat_deg: {}, lon_deg: {}}}, {{lat_deg: {}, lon_deg: {}}}]\n",
            c.lat_deg + d, c.lon_deg - d, c.lat_deg + d, c.lon_deg + d, c.lat_deg - d, c.lon_deg
        ));
        let e = prepare(&f, g).unwrap_err().to_string();
        assert_eq!(
            e,
            "goal (row 5, col 5) is on an obstacle: it is inside no-fly zone `school`"
        );
    }

    #[test]
    fn the_budget_stops_the_no_fly_zones_as_a_stopped_plan() {
        let g = grid();
        let c = g.georef().unwrap().to_latlon(3.5, 3.5);
        let d = 0.00003;
        let f = mission(&format!(
            "no_fly:\n  - polygon: [{{lat_deg: {}, lon_deg: {}}}, {{lat_deg: {}, lon_deg: {}}}, {{lat_deg: {}, lon_deg: {}}}]\n",
            c.lat_deg + d, c.lon_deg - d, c.lat_deg + d, c.lon_deg + d, c.lat_deg - d, c.lon_deg
        ));
        let budget = Budget::time_limit(std::time::Duration::ZERO);
        let e = run_within(&f, grid(), &budget).unwrap_err();
        assert!(
            matches!(e, PipelineError::Plan(PlanError::Stopped(_))),
            "{e}"
        );
        // Stopped in the zone's rasterising, not later by the planner.
        assert_eq!(
            e.to_string(),
            "stopped after 0 no-fly edge pairs: time limit 0 s",
            "{e}"
        );
        assert!(run_within(&f, grid(), &Budget::unlimited()).is_ok());
    }

    #[test]
    fn a_start_off_the_grid_is_refused() {
        let f = MissionFile::from_yaml(
            "terrain: t\nstart: {row: 50, col: 0}\ngoal: {row: 5, col: 5}\n",
        )
        .unwrap();
        let e = prepare(&f, grid()).unwrap_err().to_string();
        assert_eq!(e, "start (row 50, col 0) is outside the 6×6 grid");
    }

    #[test]
    fn planner_work_is_bounded_by_the_grid_size() {
        let f = MissionFile::from_yaml(
            "terrain: t\nstart: {row: 0, col: 0}\ngoal: {row: 5, col: 5}\nplanner: {ants: 1000, iterations: 1000}\n",
        )
        .unwrap();
        let big = Grid::flat(1000, 1000);
        let e = prepare(&f, big).unwrap_err();
        assert!(matches!(e, PipelineError::Invalid(_)), "{e}");
        assert!(e.to_string().starts_with("planner.ants"), "{e}");
    }
}
