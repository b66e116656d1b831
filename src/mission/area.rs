//! The area a mission needs of its terrain: the box around its start and goal (where given by
//! latitude/longitude), no-fly zones, fence and rally points, grown by `terrain_margin_m`. A tile-set
//! terrain without a `crop` of its own is read for this box ([`crate::terrain::load_for_area`]).

use crate::geo::LatLon;
use crate::mission::config::DEFAULT_TERRAIN_MARGIN_M;
use crate::mission::validate::{has_location, is_global};
use crate::mission::{MissionFile, MissionItem, Place};
use crate::terrain::window::LatLonBox;

/// The box, degrees, holding every position the mission names, grown by its `terrain_margin_m`
/// (default [`DEFAULT_TERRAIN_MARGIN_M`]) on every side; `None` when it names none (start and goal
/// by row and column, no zones, no fence).
pub fn terrain_area(file: &MissionFile) -> Option<LatLonBox> {
    let mut points: Vec<(LatLon, f64)> = Vec::new();
    for place in [file.start, file.goal] {
        if let Place::LatLon(p) = place {
            points.push((p, 0.0));
        }
    }
    for zone in &file.no_fly {
        points.extend(zone.polygon.iter().map(|p| (*p, 0.0)));
    }
    if let Some(fence) = &file.fence {
        if let Some(inc) = &fence.inclusion {
            points.extend(inc.polygon.iter().flatten().map(|p| (*p, 0.0)));
            points.extend(inc.circle.iter().map(|c| (c.center, c.radius_m)));
        }
        points.extend(
            fence
                .exclusion_circles
                .iter()
                .map(|c| (c.center, c.radius_m)),
        );
        points.extend(fence.return_point.map(|p| (p, 0.0)));
    }
    points.extend(file.rally.iter().map(|r| {
        (
            LatLon {
                lat_deg: r.lat_deg,
                lon_deg: r.lon_deg,
            },
            0.0,
        )
    }));
    grown(
        points,
        file.terrain_margin_m.unwrap_or(DEFAULT_TERRAIN_MARGIN_M),
    )
}

/// The box around the positions of `items` (global frames, commands with a location, not the
/// (0, 0) of an unset home), grown by `margin_m`: the area a foreign mission is checked over.
pub fn items_area(items: &[MissionItem], margin_m: f64) -> Option<LatLonBox> {
    let points = items
        .iter()
        .filter(|i| is_global(i.frame) && has_location(i.command))
        .filter(|i| (i.lat_deg, i.lon_deg) != (0.0, 0.0))
        .map(|i| {
            (
                LatLon {
                    lat_deg: i.lat_deg,
                    lon_deg: i.lon_deg,
                },
                0.0,
            )
        });
    grown(points, margin_m)
}

/// The box holding every point's circle (centre, radius in metres) grown by `margin_m`.
fn grown(points: impl IntoIterator<Item = (LatLon, f64)>, margin_m: f64) -> Option<LatLonBox> {
    points
        .into_iter()
        .filter_map(|(p, radius_m)| Some(LatLonBox::around([p])?.grown(radius_m + margin_m)))
        .reduce(LatLonBox::union)
}

#[cfg(test)]
mod tests {
    use super::*;
    use geographiclib_rs::{DirectGeodesic, Geodesic};

    fn file(extra: &str) -> MissionFile {
        MissionFile::from_yaml(&format!("terrain: t.yaml\n{extra}")).unwrap()
    }

    #[test]
    fn cells_alone_name_no_area() {
        assert_eq!(
            terrain_area(&file("start: {row: 0, col: 0}\ngoal: {row: 3, col: 4}\n")),
            None
        );
    }

    #[test]
    fn the_box_holds_every_place_and_the_margin_geodesically() {
        let f = file(
            "start: {lat_deg: 43.70, lon_deg: 6.98}\ngoal: {lat_deg: 43.74, lon_deg: 7.03}\n\
             terrain_margin_m: 500\n\
             rally: [{lat_deg: 43.60, lon_deg: 7.00, alt_m: 30}]\n",
        );
        let a = terrain_area(&f).unwrap();
        let g = Geodesic::wgs84();
        // 500 m north of the goal, south of the rally point, west of the start, east of the goal:
        // each inside the box, and within a centimetre of its edge.
        let cases = [
            ((43.74, 7.03), 0.0, a.north_lat_deg, true),
            ((43.60, 7.00), 180.0, a.south_lat_deg, true),
            ((43.70, 6.98), 270.0, a.west_lon_deg, false),
            ((43.74, 7.03), 90.0, a.east_lon_deg, false),
        ];
        for ((lat, lon), azimuth, edge, is_lat) in cases {
            let (lat2, lon2): (f64, f64) = g.direct(lat, lon, azimuth, 500.0);
            let v = if is_lat { lat2 } else { lon2 };
            let metres_per_deg = if is_lat { 111_000.0 } else { 80_000.0 };
            let inside_by_m = if azimuth == 0.0 || azimuth == 90.0 {
                edge - v
            } else {
                v - edge
            } * metres_per_deg;
            assert!(
                (-0.01..0.5).contains(&inside_by_m),
                "{azimuth}°: {inside_by_m} m inside"
            );
        }
    }

    #[test]
    fn zones_fence_circles_and_the_default_margin_widen_it() {
        let f = file(
            "start: {lat_deg: 43.70, lon_deg: 7.00}\ngoal: {lat_deg: 43.70, lon_deg: 7.01}\n\
             fence: {exclusion_circles: [{center: {lat_deg: 43.80, lon_deg: 7.0}, radius_m: 1000}]}\n",
        );
        let a = terrain_area(&f).unwrap();
        // The circle's north edge (1000 m) plus the default margin (1000 m): 2 km north of 43.80.
        let want = 43.80 + 2000.0 / 111_120.0;
        assert!((a.north_lat_deg - want).abs() < 0.001, "{a:?}");
        assert!(a.south_lat_deg < 43.70 - 0.008, "{a:?}");
    }
}
