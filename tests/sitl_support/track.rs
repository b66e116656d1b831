//! The flown track against the plan: item order, clearance over OUR terrain grid (SITL's own
//! ground is flat at home unless it loaded our terrain), obstacles and no-fly zones, cross-track
//! distance from the planned legs; and the track saved as CSV and GeoJSON.

use std::fmt::Write as _;
use std::path::Path;

use antplan::geo::{enu::geodetic_to_enu, LatLon};
use antplan::mission::{Command, MissionItem};
use antplan::terrain::Grid;

use super::flight::{Recorder, Sample};
use super::mission::Planned;

/// How far below `clearance_m` over our grid a cruising sample may be: ArduCopter's altitude
/// tracking error plus the grid's cell lookup at a leg's edge.
pub const CLEARANCE_TOLERANCE_M: f64 = 5.0;
/// How far from the planned legs (horizontally) a sample may be: ArduCopter's S-curves round
/// the corners at waypoints.
pub const CROSS_TRACK_TOLERANCE_M: f64 = 10.0;
/// Within this horizontal distance of the landing point the vehicle is descending, not cruising.
pub const DESCENT_RADIUS_M: f64 = 5.0;

/// A sample with what it is checked against.
#[derive(Debug, Clone, Copy)]
pub struct Checked {
    /// The sample.
    pub sample: Sample,
    /// Our grid's height under it (metres AMSL), `None` off the grid.
    pub terrain_m: Option<f64>,
    /// Whether the cell under it is an obstacle on our grid.
    pub over_obstacle: bool,
    /// Horizontal distance from the nearest planned leg, metres.
    pub cross_track_m: f64,
    /// Whether it is cruising (after the take-off, before the final descent).
    pub cruising: bool,
}

/// The result of [`check`].
#[derive(Debug)]
pub struct Summary {
    /// Every sample, checked.
    pub points: Vec<Checked>,
    /// The lowest clearance over our grid while cruising, metres.
    pub min_clearance_m: f64,
    /// The largest cross-track distance while cruising, metres.
    pub max_cross_track_m: f64,
    /// Cruising samples over obstacle cells.
    pub over_obstacles: usize,
    /// Cruising samples inside a no-fly zone.
    pub in_no_fly: usize,
    /// Simulated flight time from arming to disarm, seconds.
    pub flight_s: f64,
}

fn ll(lat_deg: f64, lon_deg: f64) -> LatLon {
    LatLon { lat_deg, lon_deg }
}

/// East/north metres of `lat`, `lon` from `origin`.
pub fn enu(origin: LatLon, lat: f64, lon: f64) -> (f64, f64) {
    let v = geodetic_to_enu(origin, ll(lat, lon), 0.0);
    (v.x, v.y)
}

/// Distance from `p` to the segment `a`-`b`, in the units of its arguments.
pub fn dist_to_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (cx, cy) = (a.0 + t * dx, a.1 + t * dy);
    ((p.0 - cx).powi(2) + (p.1 - cy).powi(2)).sqrt()
}

/// Whether `p` is inside `polygon` (even-odd rule on lat/lon, enough for small zones).
fn inside(polygon: &[LatLon], p: LatLon) -> bool {
    let mut odd = false;
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + n - 1) % n]);
        if (a.lat_deg > p.lat_deg) != (b.lat_deg > p.lat_deg) {
            let x = a.lon_deg
                + (p.lat_deg - a.lat_deg) / (b.lat_deg - a.lat_deg) * (b.lon_deg - a.lon_deg);
            if p.lon_deg < x {
                odd = !odd;
            }
        }
    }
    odd
}

/// The planned horizontal path: home, then every item with a position.
fn planned_path(items: &[MissionItem]) -> Vec<(f64, f64)> {
    let origin = ll(items[0].lat_deg, items[0].lon_deg);
    items
        .iter()
        .filter(|i| super::mission::is_nav(i.command) || i.seq == 0)
        .filter(|i| !(i.lat_deg == 0.0 && i.lon_deg == 0.0))
        .map(|i| enu(origin, i.lat_deg, i.lon_deg))
        .collect()
}

/// Where the vehicle lands: a final NAV_LAND's position, or home after a NAV_RETURN_TO_LAUNCH.
fn finish_point(items: &[MissionItem]) -> Option<(f64, f64)> {
    let last = items.last()?;
    match last.command {
        Command::NAV_LAND => Some((last.lat_deg, last.lon_deg)),
        Command::NAV_RETURN_TO_LAUNCH => Some((items[0].lat_deg, items[0].lon_deg)),
        _ => None,
    }
}

/// Checks every recorded sample against `plan` and its grid.
pub fn check(plan: &Planned, rec: &Recorder) -> Summary {
    let items = &plan.items;
    let origin = ll(items[0].lat_deg, items[0].lon_deg);
    let path = planned_path(items);
    let last = items.last().expect("a mission");
    let land = finish_point(items).map(|(lat, lon)| enu(origin, lat, lon));
    let takeoff_seq = items
        .iter()
        .find(|i| i.command == Command::NAV_TAKEOFF)
        .map_or(0, |i| i.seq);
    let mut points = Vec::with_capacity(rec.samples.len());
    for s in &rec.samples {
        let p = enu(origin, s.lat_deg, s.lon_deg);
        let cross_track_m = path
            .windows(2)
            .map(|w| dist_to_segment(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min);
        let descending = land.is_some_and(|l| {
            s.current_seq == last.seq
                && ((p.0 - l.0).powi(2) + (p.1 - l.1).powi(2)).sqrt() < DESCENT_RADIUS_M
        });
        let cell = plan.grid.cell_of(ll(s.lat_deg, s.lon_deg));
        points.push(Checked {
            sample: *s,
            terrain_m: cell.map(|c| plan.grid.height_m(c)),
            over_obstacle: cell.is_some_and(|c| plan.grid.is_blocked(c)),
            cross_track_m,
            cruising: s.current_seq > takeoff_seq && !descending && s.current_seq <= last.seq,
        });
    }
    let cruise = || points.iter().filter(|c| c.cruising);
    let min_clearance_m = cruise()
        .map(|c| c.sample.alt_amsl_m - c.terrain_m.unwrap_or(f64::NEG_INFINITY))
        .fold(f64::INFINITY, f64::min);
    let max_cross_track_m = cruise().map(|c| c.cross_track_m).fold(0.0, f64::max);
    let over_obstacles = cruise().filter(|c| c.over_obstacle).count();
    let in_no_fly = cruise()
        .filter(|c| {
            let p = ll(c.sample.lat_deg, c.sample.lon_deg);
            plan.file.no_fly.iter().any(|z| inside(&z.polygon, p))
        })
        .count();
    let flight_s = match (rec.samples.first(), rec.samples.last()) {
        (Some(a), Some(b)) => f64::from(b.time_boot_ms.saturating_sub(a.time_boot_ms)) / 1000.0,
        _ => 0.0,
    };
    Summary {
        points,
        min_clearance_m,
        max_cross_track_m,
        over_obstacles,
        in_no_fly,
        flight_s,
    }
}

/// Asserts the flight: every navigation item reached in order, landed and disarmed at the
/// landing point, clear of our terrain, obstacles and no-fly zones, near the planned legs.
pub fn assert_flight(plan: &Planned, rec: &Recorder, summary: &Summary) {
    let nav = plan.nav_seqs();
    let last = *nav.last().expect("navigation items");
    // MISSION_CURRENT while armed, up to the final item (ArduCopter resets to 1 on disarm).
    let upto = rec
        .currents
        .iter()
        .position(|&s| s == last)
        .unwrap_or_else(|| {
            panic!(
                "the final item {last} never became current: {:?}; {}",
                rec.currents,
                rec.said()
            )
        });
    let currents = &rec.currents[..=upto];
    assert!(
        currents.windows(2).all(|w| w[0] < w[1]),
        "items out of order: MISSION_CURRENT {currents:?}"
    );
    // Every navigation item either became current or was reported reached: ArduCopter skips
    // DO items in MISSION_CURRENT, sends no MISSION_ITEM_REACHED for a NAV_TAKEOFF followed by a
    // DO item, nor for the final NAV_LAND.
    for &seq in &nav {
        assert!(
            currents.contains(&seq) || rec.reached.contains(&seq),
            "item {seq} neither current nor reached: MISSION_CURRENT {currents:?}, REACHED {:?}",
            rec.reached
        );
    }
    assert!(
        rec.reached.windows(2).all(|w| w[0] < w[1]),
        "MISSION_ITEM_REACHED out of order: {:?}",
        rec.reached
    );
    for &seq in &nav[1..nav.len() - 1] {
        let item = &plan.items[usize::from(seq)];
        if item.command == Command::NAV_WAYPOINT {
            assert!(
                rec.reached.contains(&seq),
                "waypoint {seq} never reported reached: {:?}",
                rec.reached
            );
        }
    }
    assert!(
        rec.was_in_air && !rec.armed,
        "not landed and disarmed: {}",
        rec.said()
    );
    let clearance = plan.file.clearance_m;
    assert!(
        summary.min_clearance_m >= clearance - CLEARANCE_TOLERANCE_M,
        "flew {:.1} m above our terrain, below clearance_m {clearance} less {CLEARANCE_TOLERANCE_M} m",
        summary.min_clearance_m
    );
    assert!(
        summary.max_cross_track_m <= CROSS_TRACK_TOLERANCE_M,
        "{:.1} m from the planned legs (tolerance {CROSS_TRACK_TOLERANCE_M} m)",
        summary.max_cross_track_m
    );
    assert_eq!(
        summary.over_obstacles, 0,
        "cruising samples over obstacle cells"
    );
    assert_eq!(
        summary.in_no_fly, 0,
        "cruising samples inside a no-fly zone"
    );
    let end = summary.points.last().expect("samples").sample;
    if let Some((lat, lon)) = finish_point(&plan.items) {
        let (e, n) = enu(ll(lat, lon), end.lat_deg, end.lon_deg);
        let off = (e * e + n * n).sqrt();
        assert!(
            off < DESCENT_RADIUS_M,
            "landed {off:.1} m from the landing point"
        );
    }
}

/// Writes the track as `NAME-track.csv` and `NAME-track.geojson` in `dir`.
pub fn save(dir: &Path, name: &str, summary: &Summary) {
    let mut csv = String::from(
        "time_s,lat_deg,lon_deg,alt_amsl_m,rel_alt_m,current_seq,terrain_m,clearance_m,cross_track_m,cruising\n",
    );
    let t0 = summary.points.first().map_or(0, |c| c.sample.time_boot_ms);
    let mut coords = Vec::new();
    for c in &summary.points {
        let s = &c.sample;
        let terrain = c.terrain_m.map_or(String::new(), |t| format!("{t:.1}"));
        let clearance = c
            .terrain_m
            .map_or(String::new(), |t| format!("{:.1}", s.alt_amsl_m - t));
        let _ = writeln!(
            csv,
            "{:.2},{:.7},{:.7},{:.2},{:.2},{},{terrain},{clearance},{:.2},{}",
            f64::from(s.time_boot_ms - t0) / 1000.0,
            s.lat_deg,
            s.lon_deg,
            s.alt_amsl_m,
            s.rel_alt_m,
            s.current_seq,
            c.cross_track_m,
            c.cruising
        );
        coords.push(serde_json::json!([
            (s.lon_deg * 1e7).round() / 1e7,
            (s.lat_deg * 1e7).round() / 1e7,
            (s.alt_amsl_m * 100.0).round() / 100.0
        ]));
    }
    let geojson = serde_json::json!({
        "type": "FeatureCollection",
        "features": [{
            "type": "Feature",
            "properties": {
                "name": format!("{name} flown on ArduCopter SITL"),
                "min_clearance_m": summary.min_clearance_m,
                "max_cross_track_m": summary.max_cross_track_m,
                "flight_s": summary.flight_s,
            },
            "geometry": {"type": "LineString", "coordinates": coords},
        }],
    });
    std::fs::write(dir.join(format!("{name}-track.csv")), csv).expect("write the CSV track");
    std::fs::write(
        dir.join(format!("{name}-track.geojson")),
        serde_json::to_string_pretty(&geojson).expect("json"),
    )
    .expect("write the GeoJSON track");
}

/// The lowest and highest height of `grid` within `radius_m` of `p` (`None` off the grid).
pub fn heights_near(grid: &Grid, p: LatLon, radius_m: f64) -> Option<(f64, f64)> {
    let georef = grid.georef()?;
    let (r, c) = georef.to_cell_coords(p);
    let (cell_a, cell_b) = grid.cell_size_m()?;
    let n = (radius_m / cell_a.min(cell_b)).ceil() as i64;
    let (r, c) = (r.round() as i64, c.round() as i64);
    let mut range: Option<(f64, f64)> = None;
    for dr in -n..=n {
        for dc in -n..=n {
            let (rr, cc) = (r + dr, c + dc);
            if rr < 0 || cc < 0 || rr >= grid.rows() as i64 || cc >= grid.cols() as i64 {
                return None;
            }
            let h = grid.height_m(antplan::terrain::Cell::new(rr as usize, cc as usize));
            range = Some(range.map_or((h, h), |(lo, hi)| (lo.min(h), hi.max(h))));
        }
    }
    range
}

/// Asserts that the vehicle's TERRAIN_REPORT height at each TERRAIN_CHECK of `checks` lies
/// within `grid`'s heights 150 m around it, a metre of rounding either way: the vehicle
/// interpolates between its 100 m points.
pub fn assert_reported_terrain_near(
    grid: &Grid,
    reported: &std::collections::HashMap<(i32, i32), (u16, f32)>,
    checks: &[mavlink::dialects::ardupilotmega::MavMessage],
) {
    for check in checks {
        let mavlink::dialects::ardupilotmega::MavMessage::TERRAIN_CHECK(c) = check else {
            continue;
        };
        let (_, height) = reported[&(c.lat, c.lon)];
        let p = LatLon {
            lat_deg: f64::from(c.lat) * 1e-7,
            lon_deg: f64::from(c.lon) * 1e-7,
        };
        let (lo, hi) = heights_near(grid, p, 150.0).expect("on the grid");
        assert!(
            (lo - 1.0..=hi + 1.0).contains(&f64::from(height)),
            "the vehicle's terrain at {p:?} is {height} m; our grid has {lo}..{hi} m there"
        );
    }
}
