//! Property tests: cell → lat/lon → cell round trips for every kind of georeference, and ECEF round trips.

use antplan::geo::ecef::{ecef_to_geodetic, geodetic_to_ecef};
use antplan::geo::utm::zone_of;
use antplan::geo::{Georef, LatLon};
use proptest::prelude::*;

proptest! {
    #[test]
    fn local_tangent_round_trip(
        lat in -80.0f64..80.0, lon in -180.0f64..180.0, size in 0.5f64..100.0,
        row in -50.0f64..2000.0, col in -50.0f64..2000.0,
    ) {
        // At most 200 km from the origin.
        let g = Georef::LocalTangent { origin: LatLon { lat_deg: lat, lon_deg: lon }, cell_size_m: size };
        let (r, c) = g.to_cell_coords(g.to_latlon(row, col));
        prop_assert!((r - row).abs() * size < 1e-6 && (c - col).abs() * size < 1e-6, "{r} {c}");
    }

    #[test]
    fn utm_round_trip(
        lat in -79.0f64..83.0, lon in -179.0f64..179.0, size in 1.0f64..100.0,
        row in 0.0f64..3000.0, col in 0.0f64..3000.0,
    ) {
        let zone = zone_of(lon);
        let northern = lat >= 0.0;
        let (e, n) = antplan::geo::utm::to_utm(LatLon { lat_deg: lat, lon_deg: lon }, zone, northern);
        let g = Georef::Utm { zone, northern, nw_easting_m: e, nw_northing_m: n, cell_size_m: size };
        let (r, c) = g.to_cell_coords(g.to_latlon(row, col));
        prop_assert!((r - row).abs() * size < 1e-6 && (c - col).abs() * size < 1e-6, "{r} {c}");
    }

    #[test]
    fn geographic_round_trip(
        lat in -60.0f64..60.0, lon in -180.0f64..180.0, dlat in 1e-5f64..0.01, dlon in 1e-5f64..0.01,
        row in 0.0f64..3601.0, col in 0.0f64..3601.0,
    ) {
        let g = Georef::Geographic {
            nw_corner: LatLon { lat_deg: lat, lon_deg: lon }, cell_lat_deg: dlat, cell_lon_deg: dlon,
        };
        let p = g.to_latlon(row, col);
        prop_assert!((-180.0..180.0).contains(&p.lon_deg));
        let (r, c) = g.to_cell_coords(p);
        prop_assert!((r - row).abs() < 1e-6 && (c - col).abs() < 1e-6, "{r} {c}");
    }

    #[test]
    fn ecef_round_trip(lat in -90.0f64..=90.0, lon in -180.0f64..180.0, h in -500.0f64..50_000.0) {
        let (la, lo, hh) = ecef_to_geodetic(&geodetic_to_ecef(lat, lon, h));
        prop_assert!((la - lat).abs() < 1e-10 && (hh - h).abs() < 1e-5);
        if lat.abs() < 89.999 {
            prop_assert!((lo - lon).abs() < 1e-9 || ((lo - lon).abs() - 360.0).abs() < 1e-9);
        }
    }
}
