//! The local tangent plane georeference against GeographicLib's geodesics (`geographiclib-rs`).
//!
//! A grid on the east-north tangent plane is not a distance-preserving map: the plane point at distance d
//! from the origin lies on the ellipsoid normal through a point whose geodesic distance from the origin
//! is very nearly `R atan(d / R)`, R the normal-section radius of curvature in that azimuth (Euler). At
//! 20 km that is 6.6 cm shorter than d. The tests check the conversion against GeographicLib to 1 cm
//! with that known term modelled, and check that plain planar distances are within 1 cm of geodesics up
//! to 10 km from the origin and for cell-to-cell legs (≤ 500 m) anywhere within 20 km.

use antplan::geo::wgs84::{meridional_radius_m, prime_vertical_radius_m};
use antplan::geo::{Georef, LatLon};
use geographiclib_rs::{Geodesic, InverseGeodesic};

const ORIGINS: &[LatLon] = &[
    LatLon {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
    },
    LatLon {
        lat_deg: -33.0,
        lon_deg: -70.5,
    },
    LatLon {
        lat_deg: 0.0,
        lon_deg: 179.99,
    },
    LatLon {
        lat_deg: 71.0,
        lon_deg: -156.0,
    },
];

/// A 1 m grid at `origin`: row = −north, col = east.
fn metre_grid(origin: LatLon) -> Georef {
    Georef::LocalTangent {
        origin,
        cell_size_m: 1.0,
    }
}

fn euler_radius_m(lat_deg: f64, azimuth_rad: f64) -> f64 {
    let lat = lat_deg.to_radians();
    let (m, n) = (meridional_radius_m(lat), prime_vertical_radius_m(lat));
    1.0 / (azimuth_rad.cos().powi(2) / m + azimuth_rad.sin().powi(2) / n)
}

#[test]
fn distances_and_azimuths_from_the_origin_match_geographiclib() {
    let geod = Geodesic::wgs84();
    for &o in ORIGINS {
        let g = metre_grid(o);
        for az_step in 0..24 {
            let az = f64::from(az_step) * 15.0_f64.to_radians();
            for &d in &[10.0, 100.0, 1_000.0, 5_000.0, 10_000.0, 20_000.0] {
                let (e, n) = (d * az.sin(), d * az.cos());
                let p = g.to_latlon(-n, e);
                let (s, azi1, _, _): (f64, f64, f64, f64) =
                    geod.inverse(o.lat_deg, o.lon_deg, p.lat_deg, p.lon_deg);
                let r = euler_radius_m(o.lat_deg, az);
                let expected = r * (d / r).atan();
                assert!(
                    (s - expected).abs() < 0.01,
                    "origin {o:?} az {az_step}×15° d {d}: geodesic {s}, expected {expected}"
                );
                if d <= 10_000.0 {
                    assert!((s - d).abs() < 0.01, "origin {o:?} d {d}: geodesic {s}");
                }
                // Azimuth error as a lateral offset at the far end.
                let daz = (azi1.to_radians() - az).sin();
                assert!(
                    (daz * d).abs() < 0.01,
                    "origin {o:?} az {az_step}×15° d {d}: azimuth {azi1}"
                );
            }
        }
    }
}

#[test]
fn cell_to_cell_legs_match_geodesics_within_20_km() {
    let geod = Geodesic::wgs84();
    for &o in ORIGINS {
        let g = Georef::LocalTangent {
            origin: o,
            cell_size_m: 10.0,
        };
        // Cell centres up to 2000 cells (20 km) out, legs of 1 cell to 50 cells (500 m) in 8 directions.
        for &(r0, c0) in &[
            (0.5, 0.5),
            (1000.5, 0.5),
            (1414.5, 1414.5),
            (0.5, 1999.5),
            (1999.5, 1999.5),
        ] {
            let a = g.to_latlon(r0, c0);
            for &(dr, dc) in &[
                (1.0, 0.0),
                (0.0, 1.0),
                (1.0, 1.0),
                (-1.0, 1.0),
                (50.0, 0.0),
                (0.0, -50.0),
                (35.0, 35.0),
                (-35.0, -35.0),
            ] {
                let b = g.to_latlon(r0 + dr, c0 + dc);
                let s: f64 = geod.inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg);
                let planar = 10.0 * f64::hypot(dr, dc);
                assert!(
                    (s - planar).abs() < 0.01,
                    "origin {o:?} from ({r0},{c0}) by ({dr},{dc}): geodesic {s}, planar {planar}"
                );
            }
        }
    }
}

#[test]
fn round_trip_is_exact_to_a_micrometre_over_20_km() {
    for &o in ORIGINS {
        let g = metre_grid(o);
        for &(r, c) in &[
            (0.0, 0.0),
            (20_000.0, 20_000.0),
            (-20_000.0, 5.0),
            (12_345.6, -19_999.9),
        ] {
            let (r2, c2) = g.to_cell_coords(g.to_latlon(r, c));
            assert!(
                (r2 - r).abs() < 1e-6 && (c2 - c).abs() < 1e-6,
                "{o:?} ({r},{c}) -> ({r2},{c2})"
            );
        }
    }
}
