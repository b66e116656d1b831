//! The local east-north-up (ENU) tangent frame of a point on the WGS84 ellipsoid, and conversions between
//! it, ECEF and geodetic coordinates.
//!
//! The frame's origin is a geodetic position; its axes are east, north and up (along the ellipsoid normal)
//! at that origin. All lengths are metres.

use nalgebra::{Matrix3, Vector3};

use crate::geo::ecef::{ecef_to_geodetic, geodetic_to_ecef};
use crate::geo::LatLon;

/// A local ENU tangent frame anchored at a geodetic origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuFrame {
    /// ECEF position of the origin, metres.
    origin_ecef: Vector3<f64>,
    /// Rows are the east, north and up unit vectors in ECEF: `enu = R · (ecef − origin)`.
    rotation: Matrix3<f64>,
}

/// The rotation matrix taking ECEF difference vectors to ENU at geodetic `lat_deg`, `lon_deg` (degrees):
/// its rows are the east, north and up unit vectors expressed in ECEF.
fn ecef_to_enu_rotation(lat_deg: f64, lon_deg: f64) -> Matrix3<f64> {
    let (sl, cl) = lat_deg.to_radians().sin_cos();
    let (so, co) = lon_deg.to_radians().sin_cos();
    Matrix3::new(
        -so,
        co,
        0.0, // east
        -sl * co,
        -sl * so,
        cl, // north
        cl * co,
        cl * so,
        sl, // up
    )
}

impl EnuFrame {
    /// The ENU frame at `origin`, `height_m` metres above the WGS84 ellipsoid.
    pub fn new(origin: LatLon, height_m: f64) -> Self {
        Self {
            origin_ecef: geodetic_to_ecef(origin.lat_deg, origin.lon_deg, height_m),
            rotation: ecef_to_enu_rotation(origin.lat_deg, origin.lon_deg),
        }
    }

    /// ENU coordinates (east, north, up; metres) of an ECEF point (metres).
    pub fn ecef_to_enu(&self, ecef: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * (ecef - self.origin_ecef)
    }

    /// ECEF point (metres) of ENU coordinates (east, north, up; metres).
    pub fn enu_to_ecef(&self, enu: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * enu + self.origin_ecef
    }

    /// ENU coordinates (metres) of a geodetic position `p` at `height_m` above the ellipsoid.
    fn geodetic_to_enu(&self, p: LatLon, height_m: f64) -> Vector3<f64> {
        self.ecef_to_enu(&geodetic_to_ecef(p.lat_deg, p.lon_deg, height_m))
    }

    /// Geodetic position and ellipsoidal height (metres) of ENU coordinates (metres).
    pub(crate) fn enu_to_geodetic(&self, enu: &Vector3<f64>) -> (LatLon, f64) {
        let (lat_deg, lon_deg, h) = ecef_to_geodetic(&self.enu_to_ecef(enu));
        (LatLon { lat_deg, lon_deg }, h)
    }

    /// The point of the tangent plane `up = 0` that lies on the ellipsoid normal through `p`, as
    /// (east, north) metres: the exact inverse of "take the plane point (e, n, 0) and report its geodetic
    /// latitude and longitude". `None` when that normal is parallel to the plane (`p` a quarter of the
    /// Earth away).
    pub(crate) fn plane_point_below(&self, p: LatLon) -> Option<(f64, f64)> {
        let foot = self.geodetic_to_enu(p, 0.0);
        let up_at_p = ecef_to_enu_rotation(p.lat_deg, p.lon_deg)
            .row(2)
            .transpose();
        let normal = self.rotation * up_at_p;
        if normal.z.abs() < 1e-9 {
            return None;
        }
        // Walk along p's normal from its footpoint until up = 0.
        let t = -foot.z / normal.z;
        Some((foot.x + t * normal.x, foot.y + t * normal.y))
    }
}

/// ENU coordinates (east, north, up; metres) of geodetic `p` at `height_m` above the ellipsoid, in the
/// frame at `origin` (height 0). One-off form of `EnuFrame::geodetic_to_enu`.
pub fn geodetic_to_enu(origin: LatLon, p: LatLon, height_m: f64) -> Vector3<f64> {
    EnuFrame::new(origin, 0.0).geodetic_to_enu(p, height_m)
}

/// Geodetic position and ellipsoidal height (metres) of ENU coordinates (metres) in the frame at
/// `origin` (height 0). One-off form of [`EnuFrame::enu_to_geodetic`].
#[cfg(test)]
pub(crate) fn enu_to_geodetic(origin: LatLon, enu: &Vector3<f64>) -> (LatLon, f64) {
    EnuFrame::new(origin, 0.0).enu_to_geodetic(enu)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ZURICH: LatLon = LatLon {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
    };

    #[test]
    fn rotation_is_orthonormal_and_up_is_normal() {
        let r = ecef_to_enu_rotation(47.3, 8.5);
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-15);
        assert!((r.determinant() - 1.0).abs() < 1e-15);
        let f = EnuFrame::new(ZURICH, 0.0);
        // Up at the origin: a point 100 m above it is (0, 0, 100).
        let above = f.geodetic_to_enu(ZURICH, 100.0);
        assert!((above - Vector3::new(0.0, 0.0, 100.0)).norm() < 1e-8);
    }

    #[test]
    fn axes_point_east_and_north() {
        let f = EnuFrame::new(ZURICH, 0.0);
        let north = f.geodetic_to_enu(
            LatLon {
                lat_deg: ZURICH.lat_deg + 0.001,
                lon_deg: ZURICH.lon_deg,
            },
            0.0,
        );
        assert!(north.y > 111.0 && north.y < 112.0 && north.x.abs() < 1e-6);
        let east = f.geodetic_to_enu(
            LatLon {
                lat_deg: ZURICH.lat_deg,
                lon_deg: ZURICH.lon_deg + 0.001,
            },
            0.0,
        );
        assert!(east.x > 75.0 && east.x < 76.0 && east.y.abs() < 0.01);
    }

    #[test]
    fn free_functions_round_trip() {
        let p = LatLon {
            lat_deg: 47.41,
            lon_deg: 8.53,
        };
        let enu = geodetic_to_enu(ZURICH, p, 250.0);
        let (q, h) = enu_to_geodetic(ZURICH, &enu);
        assert!((q.lat_deg - p.lat_deg).abs() < 1e-12 && (q.lon_deg - p.lon_deg).abs() < 1e-12);
        assert!((h - 250.0).abs() < 1e-6);
    }

    #[test]
    fn plane_point_below_inverts_the_plane_projection() {
        let f = EnuFrame::new(ZURICH, 0.0);
        for &(e, n) in &[
            (0.0, 0.0),
            (20_000.0, -20_000.0),
            (-5_000.0, 13_000.0),
            (1.0e5, 3.0e5),
        ] {
            let (p, _) = f.enu_to_geodetic(&Vector3::new(e, n, 0.0));
            let (e2, n2) = f.plane_point_below(p).unwrap();
            assert!(
                (e2 - e).abs() < 1e-6 && (n2 - n).abs() < 1e-6,
                "{e},{n} -> {e2},{n2}"
            );
        }
    }
}
