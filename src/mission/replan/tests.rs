use super::*;
use crate::geo::Georef;
use crate::mission::fence::geometry::Projection;

const ORIGIN: LatLon = LatLon {
    lat_deg: 47.0,
    lon_deg: 8.0,
};

/// 20 × 20 cells of 20 m, flat at 100 m.
fn grid() -> Grid {
    Grid::new(
        "flat",
        20,
        20,
        vec![100.0; 400],
        vec![false; 400],
        Some(Georef::LocalTangent {
            origin: ORIGIN,
            cell_size_m: 20.0,
        }),
    )
    .unwrap()
}

/// Along the top row, west to east.
fn mission(extra: &str) -> MissionFile {
    MissionFile::from_yaml(&format!(
        "terrain: t\nstart: {{row: 1, col: 0}}\ngoal: {{row: 1, col: 19}}\nplanner: {{algorithm: astar}}\nclearance_m: 30\n{extra}"
    ))
    .unwrap()
}

fn centre(row: f64, col: f64) -> LatLon {
    grid().georef().unwrap().to_latlon(row + 0.5, col + 0.5)
}

/// A square zone of `half_m` around the centre of cell (row, col).
fn zone(row: f64, col: f64, half_m: f64) -> NoFlyZone {
    let pr = Projection::new(centre(row, col));
    let p = |x, y| pr.latlon(crate::mission::fence::geometry::Xy { x, y });
    NoFlyZone {
        name: Some("fire".into()),
        polygon: vec![
            p(-half_m, -half_m),
            p(half_m, -half_m),
            p(half_m, half_m),
            p(-half_m, half_m),
        ],
    }
}

/// The original mission, the leg to its first waypoint after the take-off, and the commit point
/// for a vehicle at (1, 3) flying 5 m/s.
fn setup(extra: &str) -> (MissionFile, PlannedMission, CommitPoint) {
    let file = mission(extra);
    let planned = pipeline::run(&file, grid()).unwrap();
    let current = planned
        .built
        .items
        .iter()
        .position(|i| i.command == Command::NAV_WAYPOINT && i.seq > 0)
        .unwrap() as u16;
    let leg = current_leg(&grid(), &planned.built.items, current).unwrap();
    let Commit::At(c) = commit_point(&leg, centre(1.0, 3.0), 5.0, &[], 2.0, &StopModel::default())
    else {
        panic!()
    };
    (file, planned, c)
}

/// [`replan`] of `file` from `c`, home's ground `shift_m` off the original's.
fn replan_from(
    file: &MissionFile,
    planned: &PlannedMission,
    shift_m: f64,
    v: VehicleAt,
    c: &CommitPoint,
    req: &ReplanRequest,
) -> Result<Replanned, ReplanError> {
    let origin = Origin {
        file,
        home: &planned.built.items[0],
        home_ground_m: planned.built.home.1 + shift_m,
    };
    replan(origin, grid(), v, c, req, &Budget::unlimited())
}

fn request(zones: Vec<NoFlyZone>) -> ReplanRequest {
    ReplanRequest {
        no_fly: zones,
        goal: None,
        margin_m: None,
        add_to_fence: false,
    }
}

/// One of the re-plan's warnings contains `text`.
fn assert_warns(r: &Replanned, text: &str) {
    assert!(
        r.warnings.iter().any(|w| w.contains(text)),
        "no warning with {text:?}: {:?}",
        r.warnings
    );
}

fn vehicle(c: &CommitPoint) -> VehicleAt {
    VehicleAt {
        position: centre(1.0, 3.0),
        alt_amsl_m: c.alt_amsl_m,
    }
}

#[test]
fn the_new_mission_starts_at_c_has_no_take_off_and_avoids_the_zone() {
    let (file, planned, c) = setup("");
    let req = request(vec![zone(1.0, 10.0, 15.0)]);
    let r = replan_from(&file, &planned, 0.0, vehicle(&c), &c, &req).unwrap();
    let cmds: Vec<Command> = r.items.iter().map(|i| i.command).collect();
    assert!(!cmds.contains(&Command::NAV_TAKEOFF), "{cmds:?}");
    assert_eq!(cmds.last(), Some(&Command::NAV_LAND));
    assert_eq!(r.items[0], planned.built.items[0]);
    assert!((r.items[1].lat_deg - c.position.lat_deg).abs() < 1e-7);
    assert!((r.items[1].lon_deg - c.position.lon_deg).abs() < 1e-7);
    assert!(r
        .items
        .iter()
        .enumerate()
        .all(|(s, i)| usize::from(i.seq) == s));
    let (zone, d) = r.closest_zone.clone().unwrap();
    assert_eq!(zone, "fire");
    assert!(d >= DEFAULT_MARGIN_M, "{d}");
    // The straight path along row 1 went through the zone; the new one does not.
    assert!(r.items.len() > 4, "{:?}", r.items);
    assert_warns(&r, "not by a fence");
}

#[test]
fn relative_altitudes_stay_measured_from_the_original_home() {
    let (file, planned, c) = setup("altitude: {mode: relative}\n");
    let req = request(vec![zone(1.0, 10.0, 15.0)]);
    // The terrain is flat: every relative altitude over it is its AMSL altitude less 100 m.
    let r = replan_from(&file, &planned, 0.0, vehicle(&c), &c, &req).unwrap();
    let wp = r
        .items
        .iter()
        .skip(2)
        .find(|i| i.command == Command::NAV_WAYPOINT)
        .unwrap();
    assert_eq!(wp.frame.canonical(), Frame::GLOBAL_RELATIVE_ALT);
    assert!((f64::from(wp.alt_m) - 30.0).abs() < 0.05, "{wp:?}");
    // Had the home ground been taken 10 m lower, every relative altitude would be 10 m higher.
    let shifted = replan_from(&file, &planned, -10.0, vehicle(&c), &c, &req).unwrap();
    let wp2 = shifted.items.iter().find(|i| i.seq == wp.seq).unwrap();
    assert!((f64::from(wp2.alt_m) - f64::from(wp.alt_m) - 10.0).abs() < 0.05);
}

#[test]
fn a_vehicle_way_below_the_clearance_is_refused() {
    let (file, planned, c) = setup("");
    let mut low = vehicle(&c);
    // 29.9 m above the flat ground: the leg from it to C is under the 30 m clearance.
    low.alt_amsl_m = 129.9;
    let mut at_c = c;
    at_c.alt_amsl_m = 129.9;
    let e = replan_from(
        &file,
        &planned,
        0.0,
        low,
        &at_c,
        &request(vec![zone(1.0, 10.0, 15.0)]),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("less than the clearance 30 m"), "{e}");
    // At 130 m it passes.
    low.alt_amsl_m = 130.0;
    at_c.alt_amsl_m = 130.0;
    replan_from(
        &file,
        &planned,
        0.0,
        low,
        &at_c,
        &request(vec![zone(1.0, 10.0, 15.0)]),
    )
    .unwrap();
}

#[test]
fn a_lost_link_return_through_a_new_zone_is_warned() {
    let mut file = mission("");
    file.goal = Place::Cell(crate::mission::CellRef { row: 18, col: 1 });
    let planned = pipeline::run(&file, grid()).unwrap();
    let leg = current_leg(&grid(), &planned.built.items, 3).unwrap();
    let Commit::At(c) = commit_point(&leg, leg.from, 0.0, &[], 2.0, &StopModel::default()) else {
        panic!()
    };
    // A zone between home (1, 0) and the south: a return from the goal crosses it.
    let req = request(vec![zone(10.0, 0.6, 12.0)]);
    let r = replan_from(
        &file,
        &planned,
        0.0,
        VehicleAt {
            position: leg.from,
            alt_amsl_m: c.alt_amsl_m,
        },
        &c,
        &req,
    )
    .unwrap();
    assert_warns(&r, "lost-link return");
}

#[test]
fn the_leg_is_refused_on_take_off_and_landing() {
    let planned = pipeline::run(&mission(""), grid()).unwrap();
    let items = &planned.built.items;
    let takeoff = items
        .iter()
        .position(|i| i.command == Command::NAV_TAKEOFF)
        .unwrap() as u16;
    let land = (items.len() - 1) as u16;
    for seq in [takeoff, land, 200] {
        let e = current_leg(&grid(), items, seq).unwrap_err();
        assert!(matches!(e, ReplanError::NotOnLeg(_)), "{e}");
    }
}

#[test]
fn a_request_must_ask_for_something_and_keep_its_bounds() {
    assert!(ReplanRequest::from_yaml("{}").is_err());
    assert!(ReplanRequest::from_yaml("goal: {row: 1, col: 2}\nmargin_m: -1\n").is_err());
    assert!(ReplanRequest::from_yaml("goal: {row: 1, col: 2}\nbogus: 1\n").is_err());
    let r = ReplanRequest::from_yaml("goal: {row: 1, col: 2}\nmargin_m: 0\n").unwrap();
    assert_eq!(r.margin_for(&mission("")), 0.0);
    let r = ReplanRequest::from_yaml("goal: {row: 1, col: 2}\n").unwrap();
    assert_eq!(r.margin_for(&mission("")), DEFAULT_MARGIN_M);
}

#[test]
fn the_way_to_c_is_refused_over_an_obstacle_or_below_the_clearance() {
    let (_, planned, c) = setup("");
    let home = &planned.built.items[0];
    let v = vehicle(&c);
    assert!(way_to_commit(&grid(), home, v, &c, 30.0, None).is_ok());
    // An obstacle on the way.
    let mut blocked = vec![false; 400];
    blocked[20 + 4] = true;
    let g = Grid::new(
        "flat",
        20,
        20,
        vec![100.0; 400],
        blocked,
        grid().georef().cloned(),
    )
    .unwrap();
    let e = way_to_commit(&g, home, v, &c, 30.0, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("obstacle"), "{e}");
    // C 0.1 m short of the clearance: raised, and the way then keeps it.
    let mut high = v;
    high.alt_amsl_m = 130.0;
    let mut at_c = c;
    at_c.alt_amsl_m = 129.9;
    let raised = way_to_commit(&grid(), home, high, &at_c, 30.0, None).unwrap();
    assert!(raised.alt_amsl_m > 129.9, "{raised:?}");
    // Not above the ceiling.
    let e = way_to_commit(&grid(), home, high, &at_c, 30.0, Some(129.95)).unwrap_err();
    assert!(e.to_string().contains("cannot be raised"), "{e}");
    // The vehicle itself too low: no raise of C helps.
    let mut low = v;
    low.alt_amsl_m = 129.9;
    assert!(way_to_commit(&grid(), home, low, &at_c, 30.0, None).is_err());
}

fn exclusion_names(fence: &FencePlan) -> Vec<&str> {
    fence
        .zones
        .iter()
        .filter(|z| !z.inclusion)
        .map(|z| z.name.as_str())
        .collect()
}

#[test]
fn add_to_fence_puts_the_new_zones_among_the_fence_exclusions() {
    let (file, planned, c) = setup("");
    let mut req = request(vec![zone(1.0, 10.0, 15.0)]);
    // Not asked: no fence, and the warning says how to ask.
    let r = replan_from(&file, &planned, 0.0, vehicle(&c), &c, &req).unwrap();
    assert!(r.fence.is_none());
    assert_warns(&r, "add_to_fence: true");
    // Asked, no `fence:` in the mission: the default fence (the terrain's inclusion), not
    // enabled, with the new zone as an exclusion.
    req.add_to_fence = true;
    let r = replan_from(&file, &planned, 0.0, vehicle(&c), &c, &req).unwrap();
    let fence = r.fence.clone().expect("a fence to upload");
    assert!(!fence.enable);
    let exclusions = exclusion_names(&fence);
    assert_eq!(exclusions, ["fire"]);
    assert!(fence.zones[0].inclusion);
    assert_warns(&r, "does not enable the fence");
    // A mission whose fence left its no-fly zones out: they (and the new zone) are in now, and
    // its `enable` is kept.
    let (file, planned, c) = setup(
        "no_fly: [{name: old, polygon: [{lat_deg: 46.9976, lon_deg: 8.0013}, {lat_deg: 46.9976, lon_deg: 8.0016}, {lat_deg: 46.9974, lon_deg: 8.0016}]}]\nfence: {enable: true, exclude_no_fly: false}\n",
    );
    let r = replan_from(&file, &planned, 0.0, vehicle(&c), &c, &req).unwrap();
    let fence = r.fence.expect("a fence to upload");
    assert!(fence.enable);
    let exclusions = exclusion_names(&fence);
    assert_eq!(exclusions, ["old", "fire"]);
    // A goal-only request has no zone to add.
    let goal_only = ReplanRequest {
        no_fly: Vec::new(),
        goal: Some(Place::Cell(crate::mission::CellRef { row: 3, col: 19 })),
        margin_m: None,
        add_to_fence: true,
    };
    let r = replan_from(&file, &planned, 0.0, vehicle(&c), &c, &goal_only).unwrap();
    assert!(r.fence.is_none());
}
