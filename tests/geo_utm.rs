//! UTM (Krüger series) against PROJ 9.5 reference values, and the UTM georeference of a grid.
//!
//! The reference values were computed once with pyproj 3.7.2 / PROJ 9.5.1 (`Transformer.from_crs(
//! "EPSG:4326", "EPSG:326zz"/"EPSG:327zz", always_xy=True)` and its inverse) and are printed to 0.1 mm
//! (forward) or 1e-10° ≈ 11 µm (inverse). PROJ's UTM is the Poder/Engsager extended transverse Mercator,
//! accurate to well below a millimetre inside a zone, like GeographicLib's `TransverseMercator`.

use antplan::geo::utm::{from_utm, to_utm, zone_of};
use antplan::geo::{Georef, LatLon};

/// (lat°, lon°, zone, northern, easting m, northing m)
const FORWARD: &[(f64, f64, u8, bool, f64, f64)] = &[
    (34.405306, -118.345733, 11, true, 376313.6761, 3807917.8268),
    (34.235038, -117.953114, 11, true, 412223.6505, 3788627.7812),
    (46.226098, -122.206457, 10, true, 561195.0324, 5119475.0358),
    (46.186042, -122.167771, 10, true, 564225.0089, 5115054.9618),
    (47.397742, 8.545594, 32, true, 465710.7586, 5249465.3638),
    (0.5, -123.0, 10, true, 500000.0000, 55265.0371),
    (60.0, -120.01, 10, true, 666737.4254, 6655180.2276),
    (34.0, -114.0, 11, true, 777091.2955, 3766214.7161),
    // 4.4° west of zone 11's meridian, outside the zone: still exact to the reference's rounding.
    (34.0, -124.4, 11, true, -184089.4120, 3786941.8255),
    (-33.92487, 18.42406, 34, false, 261877.8164, 6243185.5892),
    (-32.6533, -70.0108, 19, false, 405205.6368, 6386695.9960),
    (-0.001, 9.0, 32, false, 500000.0000, 9999889.4700),
    (80.0, 10.0, 32, true, 519384.8033, 8881752.4148),
    (-79.5, -63.0, 20, false, 500000.0000, 1174220.9670),
];

/// (easting m, northing m, zone, northern, lat°, lon°)
const INVERSE: &[(f64, f64, u8, bool, f64, f64)] = &[
    // Big Tujunga GeoTIFF outer corners (UL, LR).
    (
        376313.6554542635,
        3807917.8276283755,
        11,
        true,
        34.4053060047,
        -118.3457332247,
    ),
    (
        412223.6554542635,
        3788627.8276283755,
        11,
        true,
        34.2350384191,
        -117.9531139512,
    ),
    // Mount St. Helens ASCII grid outer corners (UL, LR).
    (
        561194.99850089,
        5119474.9888518,
        10,
        true,
        46.2260975809,
        -122.2064574463,
    ),
    (
        564224.99850089,
        5115054.9888518,
        10,
        true,
        46.1860422441,
        -122.1677711312,
    ),
    // Zone edges and beyond.
    (
        166021.4431,
        4000000.0,
        11,
        true,
        36.0872673472,
        -120.7089102753,
    ),
    (833978.5569, 0.0, 11, true, 0.0, -114.0000000002),
    (
        100000.0,
        6000000.0,
        19,
        false,
        -36.0623619980,
        -73.4402760676,
    ),
    (950000.0, 7000000.0, 32, true, 62.8506922765, 17.8596237023),
];

fn ground_error_m(a: LatLon, lat: f64, lon: f64) -> f64 {
    let dn = (a.lat_deg - lat) * 111_320.0;
    let de = (a.lon_deg - lon) * 111_320.0 * lat.to_radians().cos();
    dn.hypot(de)
}

#[test]
fn forward_matches_proj_to_a_tenth_of_a_millimetre() {
    for &(lat, lon, zone, north, e, n) in FORWARD {
        let (ge, gn) = to_utm(
            LatLon {
                lat_deg: lat,
                lon_deg: lon,
            },
            zone,
            north,
        );
        assert!(
            (ge - e).abs() < 1e-4 && (gn - n).abs() < 1e-4,
            "({lat}, {lon}) zone {zone}: got E {ge:.5} N {gn:.5}, PROJ E {e} N {n}"
        );
    }
}

#[test]
fn inverse_matches_proj_to_twenty_micrometres() {
    for &(e, n, zone, north, lat, lon) in INVERSE {
        let p = from_utm(e, n, zone, north);
        let err = ground_error_m(p, lat, lon);
        assert!(err < 2e-5, "E {e} N {n} zone {zone}: error {err} m");
    }
}

#[test]
fn zones_of_the_reference_points() {
    for &(lat, lon, zone, _, _, _) in FORWARD {
        if (lon - antplan::geo::utm::central_meridian_deg(zone)).abs() < 3.0 && lat.abs() < 84.0 {
            assert_eq!(zone_of(lon), zone, "({lat}, {lon})");
        }
    }
}

#[test]
fn utm_georef_cells() {
    // The Big Tujunga grid: 30 m cells, outer NW corner from its README.
    let g = Georef::Utm {
        zone: 11,
        northern: true,
        nw_easting_m: 376313.6554542635,
        nw_northing_m: 3807917.8276283755,
        cell_size_m: 30.0,
    };
    let ul = g.to_latlon(0.0, 0.0);
    assert!(ground_error_m(ul, 34.4053060047, -118.3457332247) < 1e-4);
    let lr = g.to_latlon(643.0, 1197.0);
    assert!(ground_error_m(lr, 34.2350384191, -117.9531139512) < 1e-4);
    let (r, c) = g.to_cell_coords(g.to_latlon(321.5, 598.5));
    assert!((r - 321.5).abs() < 1e-8 && (c - 598.5).abs() < 1e-8);
}
