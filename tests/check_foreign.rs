//! `check` on files that other tools wrote: Mission Planner's `.waypoints` (CRLF, home with command 0,
//! take-off at 0, 0, relative altitudes) and QGroundControl's `.plan` (null params, relative frame),
//! against a georeferenced terrain with a ridge.

use antplan::geo::{Georef, LatLon};
use antplan::mission::check::check_items;
use antplan::mission::import::parse_mission_file;
use antplan::terrain::{Cell, Grid};

/// 20 × 20 cells of 20 m near Canberra, flat at 580 m with a north-south ridge of 700 m at column 10.
fn ridge() -> Grid {
    let mut h = vec![580.0; 400];
    for r in 0..20 {
        h[r * 20 + 10] = 700.0;
    }
    let g = Georef::LocalTangent {
        origin: LatLon {
            lat_deg: -35.36,
            lon_deg: 149.16,
        },
        cell_size_m: 20.0,
    };
    Grid::new("ridge", 20, 20, h, vec![false; 400], Some(g)).unwrap()
}

fn centre(g: &Grid, row: usize, col: usize) -> LatLon {
    g.cell_centre(Cell::new(row, col)).unwrap()
}

/// A Mission Planner file: home, take-off to `to_alt` m (relative), then two waypoints at `alt` m
/// relative, across the ridge, then RTL.
fn mission_planner(g: &Grid, to_alt: f64, alt: f64) -> String {
    let h = centre(g, 10, 2);
    let a = centre(g, 10, 5);
    let b = centre(g, 10, 15);
    format!(
        "QGC WPL 110\r\n\
         0\t1\t0\t0\t0\t0\t0\t0\t{:.6}\t{:.6}\t580.000000\t1\r\n\
         1\t0\t3\t22\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t{to_alt:.6}\t1\r\n\
         2\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t{:.8}\t{:.8}\t{alt:.6}\t1\r\n\
         3\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t{:.8}\t{:.8}\t{alt:.6}\t1\r\n\
         4\t0\t3\t20\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t1\r\n",
        h.lat_deg, h.lon_deg, a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg
    )
}

#[test]
fn a_mission_planner_file_that_clears_the_ridge_passes() {
    let g = ridge();
    let items = parse_mission_file("mp.waypoints", &mission_planner(&g, 160.0, 160.0)).unwrap();
    let r = check_items(&g, &items, 30.0).unwrap();
    // Legs: take-off spot → wp 2, wp 2 → wp 3 (over the ridge).
    assert_eq!(r.legs.len(), 2, "{:?}", r.legs);
    let ridge_leg = &r.legs[1];
    assert_eq!((ridge_leg.from_seq, ridge_leg.to_seq), (2, 3));
    // 580 + 160 = 740 m AMSL over a 700 m ridge.
    assert!(
        (ridge_leg.min_clearance_m - 40.0).abs() < 1e-6,
        "{ridge_leg:?}"
    );
    assert_eq!(ridge_leg.worst_cell.col, 10);
    assert!(r.passed());
    let rtl = r.rtl.as_ref().unwrap();
    assert_eq!(rtl.needed_above_home_m, 150.0); // back over the ridge: 700 + 30 − 580
}

#[test]
fn a_mission_planner_file_too_low_over_the_ridge_fails_on_that_leg() {
    let g = ridge();
    let items = parse_mission_file("mp.waypoints", &mission_planner(&g, 100.0, 100.0)).unwrap();
    let r = check_items(&g, &items, 30.0).unwrap();
    let low: Vec<_> = r.too_low().collect();
    assert_eq!(low.len(), 1);
    assert_eq!((low[0].from_seq, low[0].to_seq), (2, 3));
    assert!((low[0].min_clearance_m - (-20.0)).abs() < 1e-6);
    assert!(!r.passed());
    // With a lower demand the same legs pass: the threshold is honoured, not built in.
    let r = check_items(&g, &items, 0.0).unwrap();
    assert_eq!(r.too_low().count(), 1);
    let r = check_items(&g, &items, -25.0).unwrap();
    assert!(r.passed());
}

#[test]
fn a_climb_between_waypoints_is_linear_not_a_step() {
    // Waypoint 2 at 90 m, waypoint 3 at 170 m relative (670 and 750 m AMSL): both waypoints are high
    // above their own ground, and the far one is above the 700 m ridge, but the climb between them is
    // linear: where the vehicle comes within half a cell of the ridge (column 9.51 of a leg from
    // column 5.5 to 15.5, t = 0.401) it is only at 670 + 80 t = 702.08 m.
    let g = ridge();
    let text = mission_planner(&g, 90.0, 90.0);
    let text = text.replacen("90.000000\t1\r\n4\t", "170.000000\t1\r\n4\t", 1);
    let items = parse_mission_file("mp.waypoints", &text).unwrap();
    assert_eq!(items[3].alt_m, 170.0);
    let r = check_items(&g, &items, 30.0).unwrap();
    let leg = &r.legs[1];
    assert!((leg.min_clearance_m - 2.08).abs() < 1e-3, "{leg:?}");
    assert_eq!(leg.worst_cell.col, 10);
    assert!(!r.passed());
}

#[test]
fn a_qgroundcontrol_plan_is_checked_the_same_way() {
    let g = ridge();
    let (h, a, b) = (centre(&g, 4, 2), centre(&g, 4, 5), centre(&g, 4, 15));
    let plan = format!(
        r#"{{"fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
            "geoFence": {{"circles": [], "polygons": [], "version": 2}},
            "rallyPoints": {{"points": [], "version": 2}},
            "mission": {{"cruiseSpeed": 15, "firmwareType": 3, "hoverSpeed": 5, "vehicleType": 2, "version": 2,
              "globalPlanAltitudeMode": 1, "plannedHomePosition": [{}, {}, 580],
              "items": [
                {{"type": "SimpleItem", "command": 22, "frame": 3, "autoContinue": true, "doJumpId": 1,
                  "params": [0, 0, 0, null, {}, {}, 150], "Altitude": 150, "AltitudeMode": 1, "AMSLAltAboveTerrain": null}},
                {{"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": true, "doJumpId": 2,
                  "params": [0, 0, 0, null, {}, {}, 150], "Altitude": 150, "AltitudeMode": 1, "AMSLAltAboveTerrain": null}},
                {{"type": "SimpleItem", "command": 21, "frame": 3, "autoContinue": true, "doJumpId": 3,
                  "params": [0, 0, 0, null, {}, {}, 0], "Altitude": 0, "AltitudeMode": 1, "AMSLAltAboveTerrain": null}}
              ]}}}}"#,
        h.lat_deg, h.lon_deg, h.lat_deg, h.lon_deg, a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg
    );
    let items = parse_mission_file("qgc.plan", &plan).unwrap();
    assert_eq!(items.len(), 4);
    let r = check_items(&g, &items, 30.0).unwrap();
    // take-off → wp (seq 2), then the landing approach at 730 m over the ridge (seq 2 → seq 3).
    assert_eq!(r.legs.len(), 2);
    assert!(
        (r.legs[1].min_clearance_m - 30.0).abs() < 1e-6,
        "{:?}",
        r.legs[1]
    );
    assert!(r.passed());
    assert_eq!(
        r.items[3].alt_amsl_m,
        Some(730.0),
        "lands from the current altitude"
    );
}
