//! Cell coordinates to WGS84 and back, for each kind of [`Georef`], and the approximate size of a cell.
//!
//! Cell coordinates are fractional (`row`, `col`) measured in cells from the outer north-west corner of
//! cell (0,0), rows growing south and columns east: the centre of cell (r, c) is (r + 0.5, c + 0.5).
//!
//! * [`Georef::LocalTangent`]: the point (east = col × size, north = −row × size, up = 0) of the
//!   east-north-up tangent plane touching the WGS84 ellipsoid at `origin` (height 0); its latitude and
//!   longitude are those of the ellipsoid normal through it (exact ECEF formulas, [`crate::geo::enu`]). The
//!   plane point's height above the ellipsoid (d²/2R: 31 m at 20 km) is dropped — altitudes come from the
//!   terrain. The inverse is exact: it finds the plane point on the normal through the position.
//! * [`Georef::Utm`]: easting = nw_easting + col × size, northing = nw_northing − row × size, through
//!   Krüger's series ([`crate::geo::utm`]).
//! * [`Georef::Geographic`]: lat = nw.lat − row × cell_lat, lon = nw.lon + col × cell_lon.

use crate::geo::enu::EnuFrame;
use crate::geo::wgs84::{meridional_radius_m, prime_vertical_radius_m};
use crate::geo::{utm, Georef, LatLon};

/// Wraps a longitude difference or value into [-180, 180) degrees.
pub(crate) fn wrap_lon_deg(lon: f64) -> f64 {
    let w = (lon + 180.0).rem_euclid(360.0) - 180.0;
    if w.is_finite() {
        w
    } else {
        lon
    }
}

impl Georef {
    /// The WGS84 position of fractional cell coordinates (`row`, `col`) measured in cells from the
    /// north-west corner of cell (0,0): the centre of cell (r, c) is (r + 0.5, c + 0.5).
    pub fn to_latlon(&self, row: f64, col: f64) -> LatLon {
        match *self {
            Georef::LocalTangent {
                origin,
                cell_size_m,
            } => {
                let frame = EnuFrame::new(origin, 0.0);
                let enu = nalgebra::Vector3::new(col * cell_size_m, -row * cell_size_m, 0.0);
                frame.enu_to_geodetic(&enu).0
            }
            Georef::Utm {
                zone,
                northern,
                nw_easting_m,
                nw_northing_m,
                cell_size_m,
            } => utm::from_utm(
                nw_easting_m + col * cell_size_m,
                nw_northing_m - row * cell_size_m,
                zone,
                northern,
            ),
            Georef::Geographic {
                nw_corner,
                cell_lat_deg,
                cell_lon_deg,
            } => LatLon {
                lat_deg: nw_corner.lat_deg - row * cell_lat_deg,
                lon_deg: wrap_lon_deg(nw_corner.lon_deg + col * cell_lon_deg),
            },
        }
    }

    /// The fractional cell coordinates (`row`, `col`) of a WGS84 position; inverse of [`Georef::to_latlon`].
    ///
    /// Returns NaNs for a position a local tangent plane cannot reach (a quarter of the Earth away from
    /// its origin); [`crate::terrain::Grid::cell_of`] treats those as off the grid. For geographic grids the
    /// longitude difference is taken in [-180, 180), so grids may straddle the antimeridian.
    pub fn to_cell_coords(&self, p: LatLon) -> (f64, f64) {
        match *self {
            Georef::LocalTangent {
                origin,
                cell_size_m,
            } => match EnuFrame::new(origin, 0.0).plane_point_below(p) {
                Some((e, n)) => (-n / cell_size_m, e / cell_size_m),
                None => (f64::NAN, f64::NAN),
            },
            Georef::Utm {
                zone,
                northern,
                nw_easting_m,
                nw_northing_m,
                cell_size_m,
            } => {
                let (e, n) = utm::to_utm(p, zone, northern);
                (
                    (nw_northing_m - n) / cell_size_m,
                    (e - nw_easting_m) / cell_size_m,
                )
            }
            Georef::Geographic {
                nw_corner,
                cell_lat_deg,
                cell_lon_deg,
            } => (
                (nw_corner.lat_deg - p.lat_deg) / cell_lat_deg,
                wrap_lon_deg(p.lon_deg - nw_corner.lon_deg) / cell_lon_deg,
            ),
        }
    }

    /// Approximate ground size of a cell as (east-west, north-south) metres.
    ///
    /// * Local tangent grids: exactly `cell_size_m` both ways on the plane.
    /// * UTM grids: `cell_size_m` divided by the UTM point scale factor at the grid's north-west corner
    ///   (0.9996 on the central meridian to about 1.001 at a zone edge), i.e. metres on the ground.
    /// * Geographic grids: the ellipsoid's arc lengths of one cell at the **north-west corner's latitude**
    ///   (the georeference does not know how many rows follow; [`crate::terrain::Grid::cell_size_m`]
    ///   evaluates it at the grid's middle row instead). East-west is `N(φ) cos φ · Δλ`, north-south
    ///   `M(φ) · Δφ`.
    #[cfg(test)]
    fn cell_size_m(&self) -> (f64, f64) {
        self.cell_size_at_m(0.0)
    }

    /// Like [`Georef::cell_size_m`], evaluated `row` cells south of the north-west corner (only geographic
    /// and UTM grids vary with it).
    pub(crate) fn cell_size_at_m(&self, row: f64) -> (f64, f64) {
        match *self {
            Georef::LocalTangent { cell_size_m, .. } => (cell_size_m, cell_size_m),
            Georef::Utm {
                zone,
                northern,
                nw_easting_m,
                nw_northing_m,
                cell_size_m,
            } => {
                // Point scale from two positions one cell apart on the grid.
                let n = nw_northing_m - row * cell_size_m;
                let a = utm::from_utm(nw_easting_m, n, zone, northern);
                let b = utm::from_utm(nw_easting_m + cell_size_m, n, zone, northern);
                let lat = a.lat_deg.to_radians();
                let de =
                    prime_vertical_radius_m(lat) * lat.cos() * (b.lon_deg - a.lon_deg).to_radians();
                let dn = meridional_radius_m(lat) * (b.lat_deg - a.lat_deg).to_radians();
                let ground = de.hypot(dn);
                let k = cell_size_m / ground;
                (cell_size_m / k, cell_size_m / k)
            }
            Georef::Geographic {
                nw_corner,
                cell_lat_deg,
                cell_lon_deg,
            } => {
                let lat = (nw_corner.lat_deg - row * cell_lat_deg).to_radians();
                (
                    prime_vertical_radius_m(lat) * lat.cos() * cell_lon_deg.to_radians(),
                    meridional_radius_m(lat) * cell_lat_deg.to_radians(),
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geographic_is_direct() {
        let g = Georef::Geographic {
            nw_corner: LatLon {
                lat_deg: 47.0,
                lon_deg: 8.0,
            },
            cell_lat_deg: 0.01,
            cell_lon_deg: 0.02,
        };
        let p = g.to_latlon(10.0, 5.0);
        assert!((p.lat_deg - 46.9).abs() < 1e-12 && (p.lon_deg - 8.1).abs() < 1e-12);
        let (r, c) = g.to_cell_coords(p);
        assert!((r - 10.0).abs() < 1e-9 && (c - 5.0).abs() < 1e-9);
        let (e, n) = g.cell_size_m();
        // 0.02° of longitude at 47° N ≈ 1 521 m (N cos φ Δλ), 0.01° of latitude ≈ 1 112 m.
        assert!(
            (e - 1521.12).abs() < 0.01 && (n - 1111.71).abs() < 0.01,
            "{e} {n}"
        );
    }

    #[test]
    fn geographic_across_the_antimeridian() {
        let g = Georef::Geographic {
            nw_corner: LatLon {
                lat_deg: -16.0,
                lon_deg: 179.5,
            },
            cell_lat_deg: 0.1,
            cell_lon_deg: 0.1,
        };
        let p = g.to_latlon(0.0, 10.0);
        assert!((p.lon_deg + 179.5).abs() < 1e-9, "{}", p.lon_deg);
        let (_, c) = g.to_cell_coords(p);
        assert!((c - 10.0).abs() < 1e-9);
    }

    #[test]
    fn local_tangent_axes() {
        let o = LatLon {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
        };
        let g = Georef::LocalTangent {
            origin: o,
            cell_size_m: 10.0,
        };
        assert_eq!(g.to_latlon(0.0, 0.0), o);
        let south = g.to_latlon(1.0, 0.0);
        let east = g.to_latlon(0.0, 1.0);
        assert!(south.lat_deg < o.lat_deg && (south.lon_deg - o.lon_deg).abs() < 1e-12);
        assert!(east.lon_deg > o.lon_deg);
        let (r, c) = g.to_cell_coords(g.to_latlon(29.5, 12.25));
        assert!((r - 29.5).abs() < 1e-9 && (c - 12.25).abs() < 1e-9);
        assert_eq!(g.cell_size_m(), (10.0, 10.0));
    }

    #[test]
    fn utm_cell_size_is_ground_metres() {
        // On the central meridian the scale is 0.9996: a 30 m grid cell is 30.012 m on the ground.
        let g = Georef::Utm {
            zone: 11,
            northern: true,
            nw_easting_m: 500_000.0,
            nw_northing_m: 3_800_000.0,
            cell_size_m: 30.0,
        };
        let (e, n) = g.cell_size_m();
        assert!(
            (e - 30.0 / 0.9996).abs() < 1e-4 && (n - e).abs() < 1e-12,
            "{e}"
        );
    }
}
