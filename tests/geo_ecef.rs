//! Geodetic ↔ ECEF against PROJ 9.5 (pyproj 3.7.2, EPSG:4979 → EPSG:4978, printed to 0.1 mm), and the
//! ENU frame built on it.

use antplan::geo::ecef::{ecef_to_geodetic, geodetic_to_ecef};
use antplan::geo::enu::EnuFrame;
use antplan::geo::LatLon;
use nalgebra::Vector3;

/// (lat°, lon°, h m, x m, y m, z m)
const REFERENCE: &[(f64, f64, f64, f64, f64, f64)] = &[
    (
        47.397742,
        8.545594,
        0.0,
        4277224.5065,
        642715.5904,
        4671809.4832,
    ),
    (
        34.3,
        -118.1,
        2000.0,
        -2485166.9388,
        -4654304.0858,
        3575113.0949,
    ),
    (
        -33.0,
        -71.0,
        6929.0,
        1745138.3993,
        -5068249.9223,
        -3457732.4451,
    ),
    (89.5, 170.0, -30.0, -54997.5785, 9697.5570, 6356478.6386),
    (0.0, 0.0, 0.0, 6378137.0000, 0.0000, 0.0000),
];

#[test]
fn geodetic_to_ecef_matches_proj() {
    for &(lat, lon, h, x, y, z) in REFERENCE {
        let p = geodetic_to_ecef(lat, lon, h);
        assert!(
            (p - Vector3::new(x, y, z)).norm() < 2e-4,
            "({lat}, {lon}, {h}): {p:?}"
        );
    }
}

#[test]
fn ecef_to_geodetic_matches_proj() {
    for &(lat, lon, h, x, y, z) in REFERENCE {
        let (la, lo, hh) = ecef_to_geodetic(&Vector3::new(x, y, z));
        assert!((la - lat).abs() * 111_000.0 < 2e-4, "{lat} {la}");
        assert!(
            (lo - lon).abs() * 111_000.0 * lat.to_radians().cos() < 2e-4,
            "{lon} {lo}"
        );
        assert!((hh - h).abs() < 2e-4, "{h} {hh}");
    }
}

#[test]
fn enu_of_a_reference_point() {
    // The vector between two PROJ points, rotated into the first one's ENU frame, keeps its length
    // (to the 0.1 mm rounding of the reference values).
    let (a, b) = (REFERENCE[0], REFERENCE[1]);
    let frame = EnuFrame::new(
        LatLon {
            lat_deg: a.0,
            lon_deg: a.1,
        },
        a.2,
    );
    let enu = frame.ecef_to_enu(&Vector3::new(b.3, b.4, b.5));
    let chord = (Vector3::new(b.3, b.4, b.5) - Vector3::new(a.3, a.4, a.5)).norm();
    assert!((enu.norm() - chord).abs() < 3e-4);
    // Southern California is west and far below the horizon of Zürich.
    assert!(enu.x < 0.0 && enu.z < -1.0e6);
    let back = frame.enu_to_ecef(&enu);
    assert!((back - Vector3::new(b.3, b.4, b.5)).norm() < 1e-6);
}
