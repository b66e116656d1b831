//! Range checks of the physical values a terrain file holds, made where they are read: elevations
//! within the Earth's, georeferences valid for their coordinate system. A value outside them is a
//! corrupt or misread file, and planning over it would fail later with a far less helpful message
//! (or not fail at all).

use std::ops::RangeInclusive;

use crate::geo::Georef;
use crate::terrain::raster::Raster;
use crate::terrain::{Cell, TerrainError};

/// Elevations a terrain may hold, metres: from below the Dead Sea shore (−430 m) to above Everest
/// (8 849 m). Voids (NODATA) are not elevations and are handled by the void policy.
pub(crate) const ELEVATION_RANGE_M: RangeInclusive<f64> = -500.0..=9000.0;
/// UTM eastings a grid may span, metres (the false easting is 500 000 m; a zone is at most about
/// 670 km wide at the equator, and grids may reach a little past its edges).
pub(crate) const UTM_EASTING_RANGE_M: RangeInclusive<f64> = 0.0..=1_000_000.0;
/// UTM northings a grid may span, metres (0 at the equator in the north, 10 000 000 m at the
/// equator in the south).
pub(crate) const UTM_NORTHING_RANGE_M: RangeInclusive<f64> = 0.0..=10_000_000.0;
/// Largest cell edge, metres.
const MAX_CELL_SIZE_M: f64 = 100_000.0;

/// Refuses a raster holding an elevation (not a void) outside [`ELEVATION_RANGE_M`], naming the cell.
pub(crate) fn check_elevations(file: &str, raster: &Raster) -> Result<(), TerrainError> {
    let bad = raster
        .heights_m
        .iter()
        .position(|h| !h.is_nan() && !ELEVATION_RANGE_M.contains(h));
    match bad {
        None => Ok(()),
        Some(i) => Err(TerrainError::Elevation {
            file: file.to_string(),
            cell: Cell::new(i / raster.cols, i % raster.cols),
            value_m: raster.heights_m[i],
        }),
    }
}

/// What is wrong with a georeference of a `rows × cols` grid, if anything: the corners must be
/// valid coordinates of its CRS and the cells of a sane size.
fn georef_problem(georef: &Georef, rows: usize, cols: usize) -> Option<String> {
    let (r, c) = (rows as f64, cols as f64);
    let cell_ok = |s: f64| s.is_finite() && s > 0.0 && s <= MAX_CELL_SIZE_M;
    match *georef {
        Georef::LocalTangent {
            origin,
            cell_size_m,
        } => {
            if !(origin.lat_deg.abs() < 90.0 && origin.lon_deg.abs() <= 180.0) {
                return Some(format!(
                    "origin ({}, {}) is not a latitude within ±90° (exclusive) and a longitude within ±180°",
                    origin.lat_deg, origin.lon_deg
                ));
            }
            (!cell_ok(cell_size_m)).then(|| {
                format!("cell size {cell_size_m} m is not within 0 < size ≤ {MAX_CELL_SIZE_M} m")
            })
        }
        Georef::Utm {
            zone,
            nw_easting_m,
            nw_northing_m,
            cell_size_m,
            ..
        } => {
            if !(1..=60).contains(&zone) {
                return Some(format!("UTM zone {zone} is not 1..=60"));
            }
            if !cell_ok(cell_size_m) {
                return Some(format!(
                    "cell size {cell_size_m} m is not within 0 < size ≤ {MAX_CELL_SIZE_M} m"
                ));
            }
            let east = nw_easting_m + c * cell_size_m;
            let south = nw_northing_m - r * cell_size_m;
            for (what, v) in [("west", nw_easting_m), ("east", east)] {
                if !UTM_EASTING_RANGE_M.contains(&v) {
                    return Some(format!(
                        "the {what} edge's UTM easting {v} m is not within {} ..= {} m",
                        UTM_EASTING_RANGE_M.start(),
                        UTM_EASTING_RANGE_M.end()
                    ));
                }
            }
            for (what, v) in [("north", nw_northing_m), ("south", south)] {
                if !UTM_NORTHING_RANGE_M.contains(&v) {
                    return Some(format!(
                        "the {what} edge's UTM northing {v} m is not within {} ..= {} m",
                        UTM_NORTHING_RANGE_M.start(),
                        UTM_NORTHING_RANGE_M.end()
                    ));
                }
            }
            None
        }
        Georef::Geographic {
            nw_corner,
            cell_lat_deg,
            cell_lon_deg,
        } => {
            let size_ok = |s: f64| s.is_finite() && s > 0.0 && s <= 10.0;
            if !(size_ok(cell_lat_deg) && size_ok(cell_lon_deg)) {
                return Some(format!(
                    "cell size {cell_lat_deg}° × {cell_lon_deg}° is not within (0, 10]°"
                ));
            }
            let south = nw_corner.lat_deg - r * cell_lat_deg;
            if !(nw_corner.lat_deg <= 90.0 + 1e-9 && south >= -90.0 - 1e-9) {
                return Some(format!(
                    "its latitudes {south}..{} reach beyond ±90°",
                    nw_corner.lat_deg
                ));
            }
            let lon_ok = nw_corner.lon_deg.abs() <= 180.0 + 1e-9;
            (!lon_ok).then(|| format!("its west edge {}° is not within ±180°", nw_corner.lon_deg))
        }
    }
}

/// [`georef_problem`] as an error naming the file.
pub(crate) fn check_georef(
    file: &str,
    georef: &Georef,
    rows: usize,
    cols: usize,
) -> Result<(), TerrainError> {
    match georef_problem(georef, rows, cols) {
        None => Ok(()),
        Some(message) => Err(TerrainError::Georef {
            file: file.to_string(),
            message,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLon;

    #[test]
    fn elevations_outside_the_earths_are_refused_voids_are_not() {
        let r = Raster::new("h", 1, 3, vec![f64::NAN, 8848.9, -420.0], None).unwrap();
        check_elevations("h", &r).unwrap();
        for bad in [1e308, -1e300, 9000.1] {
            let r = Raster::new("h", 2, 2, vec![0.0, 0.0, 0.0, bad], None).unwrap();
            let e = check_elevations("h.asc", &r).unwrap_err().to_string();
            assert!(
                e.starts_with("h.asc: the elevation at (row 1, col 1)"),
                "{e}"
            );
        }
    }

    #[test]
    fn utm_coordinates_must_be_utm() {
        let utm = |e: f64, n: f64| Georef::Utm {
            zone: 10,
            northern: true,
            nw_easting_m: e,
            nw_northing_m: n,
            cell_size_m: 10.0,
        };
        assert_eq!(georef_problem(&utm(562_000.0, 5_121_000.0), 100, 100), None);
        let p = georef_problem(&utm(562_000.0, 1e15), 100, 100).unwrap();
        assert!(
            p.contains("north edge's UTM northing 1000000000000000"),
            "{p}"
        );
        assert!(georef_problem(&utm(999_500.0, 5e6), 100, 100)
            .unwrap()
            .contains("east edge"));
        assert!(georef_problem(&utm(5e5, 500.0), 100, 100)
            .unwrap()
            .contains("south edge"));
    }

    #[test]
    fn degree_grids_stay_on_the_globe() {
        let g = |lat: f64| Georef::Geographic {
            nw_corner: LatLon {
                lat_deg: lat,
                lon_deg: 8.0,
            },
            cell_lat_deg: 1.0,
            cell_lon_deg: 1.0,
        };
        assert_eq!(georef_problem(&g(47.0), 10, 10), None);
        assert!(georef_problem(&g(-85.0), 10, 10)
            .unwrap()
            .contains("beyond ±90°"));
        let lt = Georef::LocalTangent {
            origin: LatLon {
                lat_deg: 91.0,
                lon_deg: 0.0,
            },
            cell_size_m: 10.0,
        };
        assert!(georef_problem(&lt, 1, 1).unwrap().starts_with("origin"));
    }
}
