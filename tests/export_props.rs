//! Property: on random terrains, every point of every leg of a built mission clears the terrain within
//! half a cell by `clearance_m`, checked here by dense sampling that shares no code with the mission
//! module's corridor and profile.

use antplan::geo::{Georef, LatLon};
use antplan::mission::{build, Command, Frame, MissionFile, MissionItem};
use antplan::planner::astar;
use antplan::terrain::{Cell, Grid};
use proptest::prelude::*;

const ROWS: usize = 14;
const COLS: usize = 14;

fn georef() -> Georef {
    Georef::LocalTangent {
        origin: LatLon {
            lat_deg: 46.9,
            lon_deg: 8.1,
        },
        cell_size_m: 25.0,
    }
}

/// Distance in cells from a point (row, col) to the square of a cell.
fn dist_to_cell(row: f64, col: f64, cell: Cell) -> f64 {
    let (r0, c0) = (cell.row as f64, cell.col as f64);
    let dr = (r0 - row).max(row - (r0 + 1.0)).max(0.0);
    let dc = (c0 - col).max(col - (c0 + 1.0)).max(0.0);
    dr.hypot(dc)
}

/// The AMSL altitude of a positional item, resolved by hand.
fn amsl(grid: &Grid, it: &MissionItem, home_terrain: f64) -> f64 {
    let p = LatLon {
        lat_deg: it.lat_deg,
        lon_deg: it.lon_deg,
    };
    let alt = f64::from(it.alt_m);
    match it.frame {
        Frame::GLOBAL => alt,
        Frame::GLOBAL_RELATIVE_ALT => alt + home_terrain,
        Frame::GLOBAL_TERRAIN_ALT => alt + grid.height_m(grid.cell_of(p).unwrap()),
        f => panic!("unexpected frame {f:?}"),
    }
}

/// The lowest clearance over densely sampled points of every leg, counting every cell within 0.48 of
/// a cell of the sample (the mission keeps 0.5 minus a 0.01 graze tolerance).
fn sampled_lowest_clearance(grid: &Grid, items: &[MissionItem]) -> f64 {
    let g = grid.georef().unwrap();
    let home_terrain = grid.height_m(
        grid.cell_of(LatLon {
            lat_deg: items[0].lat_deg,
            lon_deg: items[0].lon_deg,
        })
        .unwrap(),
    );
    // Positions and altitudes of the take-off and the waypoints, in flying order.
    let pts: Vec<((f64, f64), f64)> = items
        .iter()
        .filter(|i| {
            i.command == Command::NAV_TAKEOFF || (i.command == Command::NAV_WAYPOINT && i.seq > 0)
        })
        .map(|i| {
            let rc = g.to_cell_coords(LatLon {
                lat_deg: i.lat_deg,
                lon_deg: i.lon_deg,
            });
            (rc, amsl(grid, i, home_terrain))
        })
        .collect();
    let mut low = f64::INFINITY;
    for w in pts.windows(2) {
        let (((r0, c0), a0), ((r1, c1), a1)) = (w[0], w[1]);
        let n = 300;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (r, c) = (r0 + (r1 - r0) * t, c0 + (c1 - c0) * t);
            let alt = a0 + (a1 - a0) * t;
            for row in 0..grid.rows() {
                for col in 0..grid.cols() {
                    let cell = Cell::new(row, col);
                    if dist_to_cell(r, c, cell) < 0.48 {
                        low = low.min(alt - grid.height_m(cell));
                    }
                }
            }
        }
    }
    low
}

fn terrain() -> impl Strategy<Value = (Vec<f64>, Vec<bool>)> {
    (
        proptest::collection::vec(0.0f64..2500.0, ROWS * COLS),
        proptest::collection::vec(proptest::bool::weighted(0.15), ROWS * COLS),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn every_point_of_every_leg_clears_the_terrain(
        (heights, mut blocked) in terrain(),
        clearance in 5.0f64..120.0,
        mode in prop_oneof![Just("amsl"), Just("relative"), Just("terrain")],
        smoothing in prop_oneof![Just("none"), Just("line-of-sight")],
    ) {
        let (start, goal) = (Cell::new(0, 0), Cell::new(ROWS - 1, COLS - 1));
        blocked[0] = false;
        blocked[ROWS * COLS - 1] = false;
        let grid = Grid::new("random", ROWS, COLS, heights, blocked, Some(georef())).unwrap();
        let Some((path, _)) = astar::shortest_path(&grid, start, goal) else {
            return Ok(()); // walled off: nothing to fly
        };
        let m = MissionFile::from_yaml(&format!(
            "terrain: t.yaml\nstart: {{row: 0, col: 0}}\ngoal: {{row: {}, col: {}}}\nclearance_m: {clearance}\n\
             altitude: {{mode: {mode}}}\nsmoothing: {smoothing}\n",
            ROWS - 1, COLS - 1
        )).unwrap();
        let b = build(&grid, &path, &m).unwrap();
        let low = sampled_lowest_clearance(&grid, &b.items);
        prop_assert!(low >= clearance - 1e-6, "lowest sampled clearance {low} < {clearance}");
        // The mission's own figure is the exact minimum: never above what sampling finds.
        let exact = b.lowest_leg().unwrap().min_clearance_m;
        prop_assert!(exact <= low + 1e-6 && exact >= clearance - 1e-6, "{exact} vs {low}");
    }

    #[test]
    fn a_ceiling_is_never_exceeded(
        (heights, _) in terrain(),
        extra in 0.0f64..300.0,
    ) {
        let grid = Grid::new("random", ROWS, COLS, heights, vec![false; ROWS * COLS], Some(georef())).unwrap();
        let mut grid = grid;
        let ceiling = 2000.0 + extra;
        grid.block_above_ceiling(ceiling, 30.0);
        let (start, goal) = (Cell::new(0, 0), Cell::new(ROWS - 1, COLS - 1));
        if grid.is_blocked(start) || grid.is_blocked(goal) {
            return Ok(());
        }
        let Some((path, _)) = astar::shortest_path(&grid, start, goal) else { return Ok(()) };
        let m = MissionFile::from_yaml(&format!(
            "terrain: t.yaml\nstart: {{row: 0, col: 0}}\ngoal: {{row: {}, col: {}}}\nmax_altitude_m: {ceiling}\n",
            ROWS - 1, COLS - 1
        )).unwrap();
        let b = build(&grid, &path, &m).unwrap();
        for w in &b.waypoints {
            prop_assert!(w.alt_amsl_m <= ceiling + 0.011, "{} > {ceiling}", w.alt_amsl_m);
        }
        prop_assert!(sampled_lowest_clearance(&grid, &b.items) >= 30.0 - 1e-6);
    }
}
