//! Plane geometry for fences: a flat-earth projection around a reference point, point in polygon,
//! distances between segments, crossings and winding.
//!
//! ArduPilot itself checks fences on a flat plane: AC_PolyFence_loader.cpp projects every vertex
//! to north/east centimetres from the EKF origin (`scale_latlon_from_origin`, through Location's
//! `LATLON_TO_M` with the longitude scaled by the cosine of the latitude). [`Projection`] does the
//! same, so distances here are what the autopilot measures (to well under a metre over a few
//! kilometres; the error grows with the square of the distance from the reference).

use crate::geo::LatLon;

/// Metres per degree of latitude as ArduPilot's Location uses it (`LATLON_TO_M` = 0.011131884502145034
/// m per 1e-7°).
const METRES_PER_DEG: f64 = 111_318.845_021_450_34;

/// A point on the plane, metres east (`x`) and north (`y`) of the projection's reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Xy {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
}

impl Xy {
    fn sub(self, o: Xy) -> Xy {
        Xy {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
    fn dot(self, o: Xy) -> f64 {
        self.x * o.x + self.y * o.y
    }
    fn cross(self, o: Xy) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Distance to `o`, metres.
    pub fn dist(self, o: Xy) -> f64 {
        self.sub(o).dot(self.sub(o)).sqrt()
    }
}

/// The flat-earth projection around a reference position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    origin: LatLon,
    lon_scale: f64,
}

impl Projection {
    /// A projection whose reference is `origin`.
    pub fn new(origin: LatLon) -> Self {
        // ArduPilot's longitude_scale: cos(lat), kept above 0.01 near the poles.
        let lon_scale = origin.lat_deg.to_radians().cos().max(0.01);
        Self { origin, lon_scale }
    }

    /// `p` on the plane.
    pub fn xy(&self, p: LatLon) -> Xy {
        let mut dlon = p.lon_deg - self.origin.lon_deg;
        if dlon > 180.0 {
            dlon -= 360.0;
        } else if dlon < -180.0 {
            dlon += 360.0;
        }
        Xy {
            x: dlon * METRES_PER_DEG * self.lon_scale,
            y: (p.lat_deg - self.origin.lat_deg) * METRES_PER_DEG,
        }
    }

    /// The position of a plane point.
    pub(crate) fn latlon(&self, q: Xy) -> LatLon {
        LatLon {
            lat_deg: self.origin.lat_deg + q.y / METRES_PER_DEG,
            lon_deg: self.origin.lon_deg + q.x / (METRES_PER_DEG * self.lon_scale),
        }
    }
}

/// Whether `p` is inside the polygon `poly` (closed implicitly; either winding), by the crossing
/// number as ArduPilot's `Polygon_outside` counts it. Points on the boundary may go either way:
/// callers that care measure the distance to the boundary too.
pub(crate) fn inside(poly: &[Xy], p: Xy) -> bool {
    let n = poly.len();
    let mut odd = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                odd = !odd;
            }
        }
    }
    odd
}

/// Distance from `p` to the segment `a`–`b`, metres.
pub(crate) fn point_segment(p: Xy, a: Xy, b: Xy) -> f64 {
    let ab = b.sub(a);
    let len2 = ab.dot(ab);
    let t = if len2 > 0.0 {
        (p.sub(a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.dist(Xy {
        x: a.x + t * ab.x,
        y: a.y + t * ab.y,
    })
}

fn orient(a: Xy, b: Xy, c: Xy) -> f64 {
    b.sub(a).cross(c.sub(a))
}

/// Whether the closed segments `a`–`b` and `c`–`d` meet (touching counts).
fn segments_meet(a: Xy, b: Xy, c: Xy, d: Xy) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    // Collinear or touching cases: an end on the other segment.
    point_segment(a, c, d) == 0.0
        || point_segment(b, c, d) == 0.0
        || point_segment(c, a, b) == 0.0
        || point_segment(d, a, b) == 0.0
}

/// Distance between the segments `a`–`b` and `c`–`d`, metres (0 when they meet).
fn segment_segment(a: Xy, b: Xy, c: Xy, d: Xy) -> f64 {
    if segments_meet(a, b, c, d) {
        return 0.0;
    }
    point_segment(a, c, d)
        .min(point_segment(b, c, d))
        .min(point_segment(c, a, b))
        .min(point_segment(d, a, b))
}

/// Distance from the segment `a`–`b` to the boundary of `poly`, metres (0 when it crosses or
/// touches an edge).
pub(crate) fn segment_boundary(poly: &[Xy], a: Xy, b: Xy) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| segment_segment(a, b, poly[i], poly[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

/// Twice the signed area of `poly`: positive when its vertices run counter-clockwise (east → north).
pub(crate) fn signed_area2(poly: &[Xy]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].cross(poly[(i + 1) % n])).sum()
}

/// The first pair of edges (by index: edge `i` runs from vertex `i` to `i + 1`) of `poly` that
/// meet although they are not neighbours, or neighbours that overlap: the polygon crosses itself.
pub(crate) fn self_crossing(poly: &[Xy]) -> Option<(usize, usize)> {
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        for j in i + 1..n {
            let (c, d) = (poly[j], poly[(j + 1) % n]);
            let neighbours = j == i + 1 || (i == 0 && j == n - 1);
            if neighbours {
                // Neighbours share a vertex; they cross only when they fold back onto each other.
                let (shared, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                let folded = orient(shared, p, q) == 0.0 && p.sub(shared).dot(q.sub(shared)) > 0.0;
                if folded {
                    return Some((i, j));
                }
            } else if segments_meet(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn square(side: f64) -> Vec<Xy> {
        vec![
            Xy { x: 0.0, y: 0.0 },
            Xy { x: side, y: 0.0 },
            Xy { x: side, y: side },
            Xy { x: 0.0, y: side },
        ]
    }

    #[test]
    fn a_square_contains_its_middle_and_not_its_outside() {
        let s = square(10.0);
        assert!(inside(&s, Xy { x: 5.0, y: 5.0 }));
        assert!(!inside(&s, Xy { x: 15.0, y: 5.0 }));
        assert!(!inside(&s, Xy { x: -1.0, y: 5.0 }));
        let mut cw = s.clone();
        cw.reverse();
        assert!(inside(&cw, Xy { x: 5.0, y: 5.0 }));
        assert!(signed_area2(&s) > 0.0 && signed_area2(&cw) < 0.0);
        assert_eq!(signed_area2(&s), 200.0);
    }

    #[test]
    fn distances() {
        let s = square(10.0);
        let d = segment_boundary(&s, Xy { x: 2.0, y: 3.0 }, Xy { x: 8.0, y: 3.0 });
        assert!((d - 2.0).abs() < 1e-12, "{d}");
        assert_eq!(
            segment_boundary(&s, Xy { x: 5.0, y: 5.0 }, Xy { x: 15.0, y: 5.0 }),
            0.0
        );
        assert!(
            (point_segment(
                Xy { x: 0.0, y: 5.0 },
                Xy { x: 3.0, y: 0.0 },
                Xy { x: 3.0, y: 1.0 }
            ) - (9.0f64 + 16.0).sqrt())
            .abs()
                < 1e-12
        );
    }

    #[test]
    fn a_bow_tie_crosses_itself_and_a_square_does_not() {
        assert_eq!(self_crossing(&square(1.0)), None);
        let bow = vec![
            Xy { x: 0.0, y: 0.0 },
            Xy { x: 1.0, y: 1.0 },
            Xy { x: 1.0, y: 0.0 },
            Xy { x: 0.0, y: 1.0 },
        ];
        assert_eq!(self_crossing(&bow), Some((0, 2)));
        let spike = vec![
            Xy { x: 0.0, y: 0.0 },
            Xy { x: 2.0, y: 0.0 },
            Xy { x: 1.0, y: 0.0 },
            Xy { x: 0.0, y: 1.0 },
        ];
        assert!(self_crossing(&spike).is_some());
    }

    #[test]
    fn projection_round_trips_and_measures_like_ardupilot() {
        let o = LatLon {
            lat_deg: 47.0,
            lon_deg: 8.0,
        };
        let pr = Projection::new(o);
        let p = LatLon {
            lat_deg: 47.001,
            lon_deg: 8.002,
        };
        let q = pr.latlon(pr.xy(p));
        assert!((q.lat_deg - p.lat_deg).abs() < 1e-12 && (q.lon_deg - p.lon_deg).abs() < 1e-12);
        // 0.001° of latitude is 111.3 m.
        assert!((pr.xy(p).y - 111.318_845).abs() < 1e-3);
    }

    proptest! {
        /// A point inside a convex polygon (a regular n-gon) is inside whatever the winding, and
        /// its distance to the boundary is at most the inradius.
        #[test]
        fn regular_polygons(n in 3usize..40, r in 1.0f64..1000.0, fx in -1.0f64..1.0, fy in -1.0f64..1.0, cw in any::<bool>()) {
            let mut poly: Vec<Xy> = (0..n).map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                Xy { x: r * a.cos(), y: r * a.sin() }
            }).collect();
            if cw { poly.reverse(); }
            prop_assert_eq!(signed_area2(&poly) > 0.0, !cw);
            prop_assert!(self_crossing(&poly).is_none());
            let inradius = r * (std::f64::consts::PI / n as f64).cos();
            let p = Xy { x: fx * inradius * 0.7, y: fy * inradius * 0.7 };
            prop_assert!(inside(&poly, p));
            let d = segment_boundary(&poly, p, p);
            prop_assert!(d <= inradius + 1e-9 && d > 0.0);
            let far = Xy { x: 3.0 * r, y: fy * r };
            prop_assert!(!inside(&poly, far));
            // The segment from inside to far outside crosses the boundary.
            prop_assert_eq!(segment_boundary(&poly, p, far), 0.0);
        }

        /// The segment distance is symmetric and never more than the distance of any two ends.
        #[test]
        fn segment_distance_bounds(v in proptest::collection::vec(-100.0f64..100.0, 8)) {
            let [a, b, c, d] = [0, 2, 4, 6].map(|i| Xy { x: v[i], y: v[i + 1] });
            let s = segment_segment(a, b, c, d);
            prop_assert!((s - segment_segment(c, d, a, b)).abs() < 1e-9);
            prop_assert!(s <= a.dist(c) + 1e-9 && s <= b.dist(d) + 1e-9);
            prop_assert!(s >= 0.0);
        }
    }
}
