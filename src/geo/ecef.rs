//! Geodetic (latitude, longitude, ellipsoidal height) ↔ Earth-centred Earth-fixed (ECEF) coordinates on
//! the WGS84 ellipsoid, with the exact formulas (no spherical approximation).

use nalgebra::Vector3;

use crate::geo::wgs84::{prime_vertical_radius_m, A_M, B_M, E2, EP2};

/// ECEF position (x, y, z) in metres of the geodetic position `lat_deg`, `lon_deg` (degrees) at
/// `height_m` metres above the WGS84 ellipsoid.
///
/// x points to (0° N, 0° E), y to (0° N, 90° E), z to the north pole.
pub fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, height_m: f64) -> Vector3<f64> {
    let (sin_lat, cos_lat) = lat_deg.to_radians().sin_cos();
    let (sin_lon, cos_lon) = lon_deg.to_radians().sin_cos();
    let n = prime_vertical_radius_m(lat_deg.to_radians());
    Vector3::new(
        (n + height_m) * cos_lat * cos_lon,
        (n + height_m) * cos_lat * sin_lon,
        (n * (1.0 - E2) + height_m) * sin_lat,
    )
}

/// Geodetic position of an ECEF point (metres): `(lat_deg, lon_deg, height_m)` with the height above the
/// WGS84 ellipsoid in metres.
///
/// Starts from Bowring's parametric-latitude estimate and refines the geodetic latitude by fixed-point
/// iteration until it moves by less than 1e-14 rad (about 0.06 nm); three or four rounds suffice anywhere
/// from the Earth's centre region out to orbit. At the poles (`p = 0`) the longitude is reported as 0.
pub fn ecef_to_geodetic(ecef: &Vector3<f64>) -> (f64, f64, f64) {
    let (x, y, z) = (ecef.x, ecef.y, ecef.z);
    let p = x.hypot(y);
    let lon = y.atan2(x);
    if p < 1e-9 {
        // On the polar axis: latitude ±90°, height above the pole.
        let lat = if z >= 0.0 { 90.0 } else { -90.0 };
        return (lat, 0.0, z.abs() - B_M);
    }
    // Bowring (1976): a very good first guess through the parametric latitude.
    let beta = (A_M * z).atan2(B_M * p);
    let (sb, cb) = beta.sin_cos();
    let mut lat = (z + EP2 * B_M * sb * sb * sb).atan2(p - E2 * A_M * cb * cb * cb);
    for _ in 0..10 {
        let n = prime_vertical_radius_m(lat);
        let next = (z + E2 * n * lat.sin()).atan2(p);
        let done = (next - lat).abs() < 1e-14;
        lat = next;
        if done {
            break;
        }
    }
    let (sin_lat, cos_lat) = lat.sin_cos();
    let n = prime_vertical_radius_m(lat);
    // Whichever form is better conditioned at this latitude.
    let h = if cos_lat.abs() > 0.5 {
        p / cos_lat - n
    } else {
        z / sin_lat - n * (1.0 - E2)
    };
    (lat.to_degrees(), lon.to_degrees(), h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_points() {
        let p = geodetic_to_ecef(0.0, 0.0, 0.0);
        assert!((p - Vector3::new(A_M, 0.0, 0.0)).norm() < 1e-9);
        let p = geodetic_to_ecef(90.0, 0.0, 100.0);
        assert!((p - Vector3::new(0.0, 0.0, B_M + 100.0)).norm() < 1e-6);
        let p = geodetic_to_ecef(0.0, 90.0, 0.0);
        assert!((p - Vector3::new(0.0, A_M, 0.0)).norm() < 1e-6);
        // GeographicLib's CartConvert documentation example: 33.3 44.4 6000 →
        // 3816209.60 3737108.55 3485109.57.
        let p = geodetic_to_ecef(33.3, 44.4, 6000.0);
        assert!((p - Vector3::new(3_816_209.60, 3_737_108.55, 3_485_109.57)).norm() < 0.01);
    }

    #[test]
    fn round_trip() {
        for &(lat, lon, h) in &[
            (47.397742, 8.545594, 0.0),
            (-33.0, -71.0, 6_929.0),
            (89.999, 12.0, -50.0),
            (-89.9999, -179.9, 1_000.0),
            (0.0, 180.0, 0.0),
            (34.4, -118.3, 20_000_000.0),
        ] {
            let (lat2, lon2, h2) = ecef_to_geodetic(&geodetic_to_ecef(lat, lon, h));
            assert!((lat2 - lat).abs() < 1e-11, "{lat} {lat2}");
            assert!(
                (lon2 - lon).abs() < 1e-11 || (lon2 - lon).abs() > 359.0,
                "{lon} {lon2}"
            );
            assert!((h2 - h).abs() < 1e-6, "{h} {h2}");
        }
        let (lat, _, h) = ecef_to_geodetic(&Vector3::new(0.0, 0.0, -B_M - 5.0));
        assert_eq!(lat, -90.0);
        assert!((h - 5.0).abs() < 1e-6);
    }
}
