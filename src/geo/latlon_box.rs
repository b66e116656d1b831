//! Latitude/longitude boxes: the one type for an area in degrees (a terrain's crop, the area a
//! mission needs of its terrain, the area `export-terrain` writes), and the one way to grow one by
//! a distance in metres ([`LatLonBox::grown`]).

use super::wgs84::{meridional_radius_m, prime_vertical_radius_m};
use super::LatLon;

/// The latitude to which a box's longitude margin is computed: beyond it a margin in degrees of
/// longitude grows without bound (and no SRTM tile lies there).
const MAX_LAT_DEG: f64 = 89.0;

/// A latitude/longitude box, degrees (not across the antimeridian: east ≥ west).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatLonBox {
    /// Northern edge, degrees.
    pub north_lat_deg: f64,
    /// Southern edge, degrees.
    pub south_lat_deg: f64,
    /// Western edge, degrees.
    pub west_lon_deg: f64,
    /// Eastern edge, degrees.
    pub east_lon_deg: f64,
}

impl LatLonBox {
    /// The box around `points`; `None` for no points.
    pub fn around(points: impl IntoIterator<Item = LatLon>) -> Option<LatLonBox> {
        points
            .into_iter()
            .map(|p| LatLonBox {
                north_lat_deg: p.lat_deg,
                south_lat_deg: p.lat_deg,
                west_lon_deg: p.lon_deg,
                east_lon_deg: p.lon_deg,
            })
            .reduce(LatLonBox::union)
    }

    /// The smallest box holding both.
    pub fn union(self, other: LatLonBox) -> LatLonBox {
        LatLonBox {
            north_lat_deg: self.north_lat_deg.max(other.north_lat_deg),
            south_lat_deg: self.south_lat_deg.min(other.south_lat_deg),
            west_lon_deg: self.west_lon_deg.min(other.west_lon_deg),
            east_lon_deg: self.east_lon_deg.max(other.east_lon_deg),
        }
    }

    /// The box grown by at least `margin_m` metres on every side on the WGS84 ellipsoid, within
    /// ±90° and ±180°: the latitude margin by the meridional radius a margin beyond the box's
    /// latitude nearest the equator (where a degree is shortest), the longitude margin at the
    /// edge nearer a pole (up to 89°), so that the margin is never short anywhere along an edge.
    pub fn grown(&self, margin_m: f64) -> LatLonBox {
        // A degree of latitude is shortest nearest the equator: the radius is taken there, a
        // margin's width beyond the box's latitude nearest the equator.
        let nearest_equator = if self.south_lat_deg <= 0.0 && self.north_lat_deg >= 0.0 {
            0.0
        } else {
            self.south_lat_deg.abs().min(self.north_lat_deg.abs())
        };
        let radius_at = |lat_deg: f64| meridional_radius_m(lat_deg.max(0.0).to_radians());
        let first = (margin_m / radius_at(nearest_equator)).to_degrees();
        let dlat = (margin_m / radius_at(nearest_equator - first)).to_degrees();
        let pole_most = self.south_lat_deg.abs().max(self.north_lat_deg.abs());
        let edge = (pole_most + dlat).min(MAX_LAT_DEG).to_radians();
        let dlon = (margin_m / (prime_vertical_radius_m(edge) * edge.cos())).to_degrees();
        LatLonBox {
            north_lat_deg: (self.north_lat_deg + dlat).min(90.0),
            south_lat_deg: (self.south_lat_deg - dlat).max(-90.0),
            west_lon_deg: (self.west_lon_deg - dlon).max(-180.0),
            east_lon_deg: (self.east_lon_deg + dlon).min(180.0),
        }
    }
}

impl std::fmt::Display for LatLonBox {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ns = |v: f64| if v < 0.0 { 'S' } else { 'N' };
        let ew = |v: f64| if v < 0.0 { 'W' } else { 'E' };
        write!(
            f,
            "{:.4}°{}..{:.4}°{} {:.4}°{}..{:.4}°{}",
            self.south_lat_deg.abs(),
            ns(self.south_lat_deg),
            self.north_lat_deg.abs(),
            ns(self.north_lat_deg),
            self.west_lon_deg.abs(),
            ew(self.west_lon_deg),
            self.east_lon_deg.abs(),
            ew(self.east_lon_deg)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geographiclib_rs::{Geodesic, InverseGeodesic};

    fn at(lat_deg: f64, lon_deg: f64) -> LatLon {
        LatLon { lat_deg, lon_deg }
    }

    fn metres(a: LatLon, b: LatLon) -> f64 {
        let d: f64 = Geodesic::wgs84().inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg);
        d
    }

    #[test]
    fn around_and_union_hold_every_point() {
        assert_eq!(LatLonBox::around([]), None);
        let b = LatLonBox::around([at(43.5, 7.2), at(43.1, 6.9), at(43.3, 7.0)]).unwrap();
        assert_eq!(
            b,
            LatLonBox {
                north_lat_deg: 43.5,
                south_lat_deg: 43.1,
                west_lon_deg: 6.9,
                east_lon_deg: 7.2
            }
        );
        assert_eq!(b.to_string(), "43.1000°N..43.5000°N 6.9000°E..7.2000°E");
    }

    #[test]
    fn the_margin_is_never_short_by_geographiclib_and_not_much_more() {
        for (s, n, w, e) in [
            (43.1, 43.5, 6.9, 7.2),
            (-0.2, 0.3, 10.0, 10.1),
            (-60.5, -60.0, -70.0, -69.0),
            (88.0, 88.5, 0.0, 1.0),
        ] {
            let b = LatLonBox {
                north_lat_deg: n,
                south_lat_deg: s,
                west_lon_deg: w,
                east_lon_deg: e,
            };
            let g = b.grown(1000.0);
            // North and south at both corners; east and west along the whole edge.
            for lon in [w, e] {
                assert!(metres(at(n, lon), at(g.north_lat_deg, lon)) >= 1000.0 - 1e-6);
                let d = metres(at(s, lon), at(g.south_lat_deg, lon));
                assert!(d >= 1000.0 - 1e-6, "{b}: {d}");
                assert!(metres(at(n, lon), at(g.north_lat_deg, lon)) <= 1001.0);
            }
            for lat in [s, n, (s + n) / 2.0] {
                assert!(
                    metres(at(lat, e), at(lat, g.east_lon_deg)) >= 1000.0 - 1e-6,
                    "{b}"
                );
                assert!(
                    metres(at(lat, w), at(lat, g.west_lon_deg)) >= 1000.0 - 1e-6,
                    "{b}"
                );
            }
        }
    }

    #[test]
    fn growing_stops_at_the_poles_and_the_antimeridian() {
        let b = LatLonBox::around([at(89.99, 179.99)])
            .unwrap()
            .grown(5000.0);
        assert_eq!((b.north_lat_deg, b.east_lon_deg), (90.0, 180.0));
        let b = LatLonBox::around([at(-89.99, -179.99)])
            .unwrap()
            .grown(5000.0);
        assert_eq!((b.south_lat_deg, b.west_lon_deg), (-90.0, -180.0));
    }
}
