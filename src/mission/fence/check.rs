//! The path, the rally points and the return point against the fence.
//!
//! Rules (a position is inside the fence when it is inside every inclusion zone and outside every
//! exclusion zone, ArduPilot's default):
//!
//! * every leg (a straight segment between two positions; climbs and descents in place are points)
//!   lies inside every inclusion zone and outside every exclusion zone, at least the fence margin
//!   (ArduPilot FENCE_MARGIN) from each boundary, measured on ArduPilot's flat-earth plane
//!   ([`super::geometry`]);
//! * home (seq 0) is inside the fence by the margin (ArduPilot will not arm outside an enabled
//!   fence);
//! * the return point is inside the fence (AC_PolyFence_loader.cpp leaves this as a TODO; we check
//!   it);
//! * every rally point is inside the fence by the margin, on the terrain, and its altitude (home's
//!   ground + `alt_m`) is at least the mission's clearance above the highest terrain of its cell and
//!   the eight around it. That is what "reachable" means here: a vehicle that gets to a rally point
//!   at its altitude does not fly into the ground or out of the fence there; the route to it from
//!   an arbitrary position is not checked (RTL climbs to RTL_ALT first).

use serde::Serialize;

use super::geometry::{self, Projection, Xy};
use super::{FencePlan, FenceShape, FenceZone};
use crate::geo::LatLon;
use crate::mission::check::{ItemCheck, LegCheck};
use crate::terrain::{Cell, Grid};

/// Slack when comparing a distance with the margin, metres.
const MARGIN_TOLERANCE_M: f64 = 1e-6;

/// One leg of a path for the check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceLeg {
    /// Leg number, from 1.
    pub(crate) leg: usize,
    /// Item the leg leaves.
    pub(crate) from_seq: u16,
    /// Item the leg reaches.
    pub(crate) to_seq: u16,
    /// Where it starts.
    pub(crate) from: LatLon,
    /// Where it ends.
    pub(crate) to: LatLon,
}

/// The legs of a checked mission ([`crate::mission::check::check_items`]'s or a built mission's
/// items and legs) with their positions; legs whose ends have no position are left out.
pub fn legs_of(items: &[ItemCheck], legs: &[LegCheck]) -> Vec<FenceLeg> {
    let pos = |seq: u16| items.iter().find(|i| i.seq == seq).and_then(|i| i.position);
    legs.iter()
        .filter_map(|l| {
            Some(FenceLeg {
                leg: l.leg,
                from_seq: l.from_seq,
                to_seq: l.to_seq,
                from: pos(l.from_seq)?,
                to: pos(l.to_seq)?,
            })
        })
        .collect()
}

/// Something that is not where the fence wants it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FenceViolation {
    /// What: `leg 3 (seq 4 → seq 5)`, `home (seq 0)`, `rally point `field``, `return point`.
    subject: String,
    /// The zone concerned, when one is.
    pub(crate) zone: Option<String>,
    /// The distance to that zone's boundary, metres (0 when it crosses it), when it is about one.
    distance_m: Option<f64>,
    /// What is wrong.
    pub reason: String,
}

impl std::fmt::Display for FenceViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.subject, self.reason)
    }
}

/// The first five violations and how many more, in one line.
pub fn describe(v: &[FenceViolation]) -> String {
    let mut parts: Vec<String> = v.iter().take(5).map(|x| x.to_string()).collect();
    if v.len() > 5 {
        parts.push(format!("and {} more", v.len() - 5));
    }
    format!("fence conflict: {}", parts.join("; "))
}

/// The closest approach of the path to a fence boundary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(crate) struct PathApproach {
    /// The zone.
    pub(crate) zone: String,
    /// Whether it is an inclusion zone.
    pub(crate) inclusion: bool,
    /// The leg, from 1.
    pub(crate) leg: usize,
    /// Item the leg leaves.
    pub(crate) from_seq: u16,
    /// Item the leg reaches.
    pub(crate) to_seq: u16,
    /// The distance, metres (0 when the leg crosses the boundary).
    pub(crate) distance_m: f64,
}

/// What [`FencePlan::check_path`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FenceReport {
    /// The fence margin checked, metres.
    pub(crate) margin_m: f64,
    /// Fence polygons.
    polygons: usize,
    /// Their vertices.
    vertices: usize,
    /// Fence circles.
    circles: usize,
    /// Rally points.
    rally_points: usize,
    /// Whether there is a return point.
    pub(crate) return_point: bool,
    /// The closest approach of any leg to any zone's boundary.
    pub(crate) closest: Option<PathApproach>,
    /// Everything that conflicts (empty: the fence fits).
    pub violations: Vec<FenceViolation>,
}

/// A zone on the plane.
enum Plane {
    Polygon(Vec<Xy>),
    Circle(Xy, f64),
}

/// How a segment sits in a zone: whether it is on the wanted side, and its distance to the boundary.
fn sit(zone: &Plane, inclusion: bool, a: Xy, b: Xy) -> (bool, f64) {
    match zone {
        Plane::Polygon(poly) => {
            let d = geometry::segment_boundary(poly, a, b);
            let (ia, ib) = (geometry::inside(poly, a), geometry::inside(poly, b));
            let ok = d > 0.0 && if inclusion { ia && ib } else { !ia && !ib };
            (ok, if ok { d } else { 0.0 })
        }
        Plane::Circle(c, r) => {
            if inclusion {
                // A circle is convex: the farthest point of a segment from its centre is an end.
                let far = a.dist(*c).max(b.dist(*c));
                (far < *r, (r - far).max(0.0))
            } else {
                let near = geometry::point_segment(*c, a, b);
                (near > *r, (near - r).max(0.0))
            }
        }
    }
}

fn on_plane(pr: &Projection, z: &FenceZone) -> Plane {
    match &z.shape {
        FenceShape::Polygon { vertices } => {
            Plane::Polygon(vertices.iter().map(|p| pr.xy(*p)).collect())
        }
        FenceShape::Circle { center, radius_m } => Plane::Circle(pr.xy(*center), *radius_m),
    }
}

fn side(inclusion: bool) -> &'static str {
    if inclusion {
        "inclusion fence"
    } else {
        "exclusion zone"
    }
}

impl FencePlan {
    fn planes(&self) -> (Projection, Vec<Plane>) {
        let pr = self.projection();
        let planes = self.zones.iter().map(|z| on_plane(&pr, z)).collect();
        (pr, planes)
    }

    /// Violations of a segment `a`–`b` called `subject`; also returns the closest distance to any
    /// boundary and its zone index.
    fn segment_violations(
        &self,
        planes: &[Plane],
        subject: &str,
        a: Xy,
        b: Xy,
        out: &mut Vec<FenceViolation>,
    ) -> Option<(usize, f64)> {
        let mut closest: Option<(usize, f64)> = None;
        for (i, (z, plane)) in self.zones.iter().zip(planes).enumerate() {
            let (ok, d) = sit(plane, z.inclusion, a, b);
            if closest.is_none_or(|(_, c)| d < c) {
                closest = Some((i, d));
            }
            let reason = if !ok {
                Some(if z.inclusion {
                    format!("goes outside the inclusion fence `{}`", z.name)
                } else {
                    format!("enters exclusion zone `{}`", z.name)
                })
            } else if d < self.margin_m - MARGIN_TOLERANCE_M {
                Some(format!(
                    "comes within {:.2} m of the {} `{}`'s boundary, closer than the fence margin {} m",
                    (d * 100.0).floor() / 100.0,
                    side(z.inclusion),
                    z.name,
                    self.margin_m
                ))
            } else {
                None
            };
            if let Some(reason) = reason {
                out.push(FenceViolation {
                    subject: subject.to_string(),
                    zone: Some(z.name.clone()),
                    distance_m: Some(d),
                    reason,
                });
            }
        }
        closest
    }

    /// Checks what does not depend on the path: the return point inside the fence, and every rally
    /// point inside it by the margin and at least `clearance_m` above the terrain (its cell and the
    /// eight around it) at home's ground (`home_ground_m`, metres AMSL) + its `alt_m`.
    pub(crate) fn check_points(
        &self,
        grid: &Grid,
        home_ground_m: Option<f64>,
        clearance_m: f64,
    ) -> Vec<FenceViolation> {
        let (pr, planes) = self.planes();
        let mut out = Vec::new();
        if let Some(r) = self.return_point {
            let p = pr.xy(r);
            let mut v = Vec::new();
            self.segment_violations(&planes, "the return point", p, p, &mut v);
            // Inside is what matters for the return point; the margin is the path's.
            out.extend(v.into_iter().filter(|x| x.distance_m == Some(0.0)));
        }
        for r in &self.rally {
            let subject = format!("rally point `{}`", r.name);
            let p = pr.xy(r.position);
            self.segment_violations(&planes, &subject, p, p, &mut out);
            let Some(cell) = grid.cell_of(r.position) else {
                if grid.georef().is_some() {
                    out.push(FenceViolation {
                        subject,
                        zone: None,
                        distance_m: None,
                        reason: format!(
                            "at ({:.7}, {:.7}) is outside the terrain",
                            r.position.lat_deg, r.position.lon_deg
                        ),
                    });
                }
                continue;
            };
            let Some(home) = home_ground_m else { continue };
            let (high_cell, high_m) = highest_around(grid, cell);
            let alt = home + r.alt_m;
            if alt < high_m + clearance_m - MARGIN_TOLERANCE_M {
                out.push(FenceViolation {
                    subject,
                    zone: None,
                    distance_m: None,
                    reason: format!(
                        "at {} m above home ({:.1} m AMSL) is {:.1} m above the terrain of {high_cell} ({high_m:.1} m), less than the clearance {clearance_m} m: give it alt_m ≥ {:.1}",
                        r.alt_m,
                        alt,
                        alt - high_m,
                        (high_m + clearance_m - home) .max(0.0)
                    ),
                });
            }
        }
        out
    }

    /// `home` and every leg against the zones at `margin_m` from each boundary instead of the
    /// plan's margin (an autopilot's own margin, e.g. PX4's, see [`super::px4`]); at margin 0
    /// only what is outside an inclusion zone or inside an exclusion zone.
    pub(crate) fn home_and_legs_at(
        &self,
        home: Option<LatLon>,
        legs: &[FenceLeg],
        margin_m: f64,
    ) -> Vec<FenceViolation> {
        let at = FencePlan {
            margin_m,
            ..self.clone()
        };
        let (pr, planes) = at.planes();
        let mut out = Vec::new();
        if let Some(h) = home {
            let p = pr.xy(h);
            at.segment_violations(&planes, "home (seq 0)", p, p, &mut out);
        }
        for l in legs {
            let subject = format!("leg {} (seq {} → seq {})", l.leg, l.from_seq, l.to_seq);
            at.segment_violations(&planes, &subject, pr.xy(l.from), pr.xy(l.to), &mut out);
        }
        out
    }

    /// Checks `home` and every leg of a path against the fence (see the module's rules), and the
    /// points with `FencePlan::check_points`.
    pub fn check_path(
        &self,
        grid: &Grid,
        home: Option<(LatLon, f64)>,
        legs: &[FenceLeg],
        clearance_m: f64,
    ) -> FenceReport {
        let (pr, planes) = self.planes();
        let mut violations = Vec::new();
        if let Some((h, _)) = home {
            let p = pr.xy(h);
            self.segment_violations(&planes, "home (seq 0)", p, p, &mut violations);
        }
        let mut closest: Option<PathApproach> = None;
        for l in legs {
            let subject = format!("leg {} (seq {} → seq {})", l.leg, l.from_seq, l.to_seq);
            let c = self.segment_violations(
                &planes,
                &subject,
                pr.xy(l.from),
                pr.xy(l.to),
                &mut violations,
            );
            if let Some((i, d)) = c {
                if closest.as_ref().is_none_or(|c| d < c.distance_m) {
                    closest = Some(PathApproach {
                        zone: self.zones[i].name.clone(),
                        inclusion: self.zones[i].inclusion,
                        leg: l.leg,
                        from_seq: l.from_seq,
                        to_seq: l.to_seq,
                        distance_m: d,
                    });
                }
            }
        }
        violations.extend(self.check_points(grid, home.map(|h| h.1), clearance_m));
        FenceReport {
            margin_m: self.margin_m,
            polygons: self.polygon_count(),
            vertices: self.vertex_count(),
            circles: self.circle_count(),
            rally_points: self.rally.len(),
            return_point: self.return_point.is_some(),
            closest,
            violations,
        }
    }
}

/// The highest cell of `cell` and the eight around it (those on the grid).
fn highest_around(grid: &Grid, cell: Cell) -> (Cell, f64) {
    let mut best = (cell, grid.height_m(cell));
    for dr in -1i64..=1 {
        for dc in -1i64..=1 {
            let (r, c) = (cell.row as i64 + dr, cell.col as i64 + dc);
            if r < 0 || c < 0 {
                continue;
            }
            let n = Cell::new(r as usize, c as usize);
            if grid.contains(n) && grid.height_m(n) > best.1 {
                best = (n, grid.height_m(n));
            }
        }
    }
    best
}

impl FenceReport {
    /// One line for summaries: `fence 2 polygons (12 vertices), 1 circle, 2 rally points; closest
    /// approach 14.1 m to `school` on leg 3`.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "fence {} polygon(s) ({} vertices), {} circle(s), {} rally point(s)",
            self.polygons, self.vertices, self.circles, self.rally_points
        );
        if let Some(c) = &self.closest {
            s.push_str(&format!(
                "; closest approach {:.1} m to {} `{}` on leg {} (margin {} m)",
                (c.distance_m * 10.0).floor() / 10.0,
                side(c.inclusion),
                c.zone,
                c.leg,
                self.margin_m
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::grid;
    use super::*;

    fn plan(zones: Vec<FenceZone>) -> FencePlan {
        FencePlan {
            enable: false,
            margin_m: 2.0,
            zones,
            return_point: None,
            rally: Vec::new(),
        }
    }

    fn at(g: &Grid, r: f64, c: f64) -> LatLon {
        g.georef().unwrap().to_latlon(r, c)
    }

    fn leg(g: &Grid, a: (f64, f64), b: (f64, f64)) -> FenceLeg {
        FenceLeg {
            leg: 1,
            from_seq: 1,
            to_seq: 2,
            from: at(g, a.0, a.1),
            to: at(g, b.0, b.1),
        }
    }

    fn square(
        g: &Grid,
        name: &str,
        inclusion: bool,
        r0: f64,
        c0: f64,
        r1: f64,
        c1: f64,
    ) -> FenceZone {
        FenceZone {
            name: name.into(),
            inclusion,
            shape: FenceShape::Polygon {
                vertices: vec![at(g, r0, c0), at(g, r0, c1), at(g, r1, c1), at(g, r1, c0)],
            },
        }
    }

    #[test]
    fn a_leg_through_an_exclusion_zone_is_named_with_the_zone() {
        let g = grid();
        let p = plan(vec![
            square(&g, "all", true, 0.0, 0.0, 10.0, 10.0),
            square(&g, "school", false, 4.0, 4.0, 6.0, 6.0),
        ]);
        let r = p.check_path(&g, None, &[leg(&g, (5.0, 1.0), (5.0, 9.0))], 30.0);
        assert_eq!(r.violations.len(), 1, "{:?}", r.violations);
        assert_eq!(
            r.violations[0].to_string(),
            "leg 1 (seq 1 → seq 2) enters exclusion zone `school`"
        );
        // Passing 1.5 m (0.15 cells of 10 m) north of it is inside the margin.
        let r = p.check_path(&g, None, &[leg(&g, (3.85, 1.0), (3.85, 9.0))], 30.0);
        assert_eq!(r.violations.len(), 1);
        assert!(
            r.violations[0]
                .reason
                .starts_with("comes within 1.49 m of the exclusion zone `school`'s boundary")
                || r.violations[0]
                    .reason
                    .starts_with("comes within 1.50 m of the exclusion zone `school`'s boundary"),
            "{}",
            r.violations[0]
        );
        // 5 m away is fine, and is the closest approach.
        let r = p.check_path(&g, None, &[leg(&g, (3.5, 1.0), (3.5, 9.0))], 30.0);
        assert!(r.violations.is_empty(), "{:?}", r.violations);
        let c = r.closest.unwrap();
        assert_eq!(c.zone, "school");
        assert!((c.distance_m - 5.0).abs() < 0.05, "{}", c.distance_m);
    }

    #[test]
    fn leaving_the_inclusion_fence_is_refused() {
        let g = grid();
        let p = plan(vec![square(&g, "box", true, 1.0, 1.0, 9.0, 9.0)]);
        let r = p.check_path(&g, None, &[leg(&g, (5.0, 5.0), (5.0, 9.5))], 30.0);
        assert_eq!(
            r.violations[0].to_string(),
            "leg 1 (seq 1 → seq 2) goes outside the inclusion fence `box`"
        );
        let circle = plan(vec![FenceZone {
            name: "c".into(),
            inclusion: true,
            shape: FenceShape::Circle {
                center: at(&g, 5.0, 5.0),
                radius_m: 30.0,
            },
        }]);
        let ok = circle.check_path(&g, None, &[leg(&g, (5.0, 3.0), (5.0, 7.0))], 30.0);
        assert!(ok.violations.is_empty());
        // ArduPilot's sphere and the WGS84 tangent grid differ by a few tenths of a percent.
        assert!((ok.closest.unwrap().distance_m - 10.0).abs() < 0.1);
        let bad = circle.check_path(&g, None, &[leg(&g, (5.0, 3.0), (5.0, 8.5))], 30.0);
        assert_eq!(bad.violations.len(), 1);
    }

    proptest::proptest! {
        /// A leg at distance d (in cells of 10 m) inside an inclusion square, or outside an exclusion
        /// square, is refused exactly when d is under the margin, and the closest approach is d.
        #[test]
        fn the_margin_decides(d in 0.01f64..2.4, margin in 0.0f64..20.0, inclusion in proptest::bool::ANY) {
            let g = grid();
            let mut p = if inclusion {
                plan(vec![square(&g, "z", true, 2.0, 2.0, 8.0, 8.0)])
            } else {
                plan(vec![square(&g, "z", false, 2.0, 2.0, 8.0, 8.0)])
            };
            p.margin_m = margin;
            let row = if inclusion { 8.0 - d } else { 8.0 + d };
            let r = p.check_path(&g, None, &[leg(&g, (row, 4.5), (row, 5.5))], 30.0);
            let got = r.closest.unwrap().distance_m;
            // The sphere of ArduPilot and the WGS84 grid differ by a few tenths of a percent.
            proptest::prop_assert!((got - 10.0 * d).abs() < 0.005 * 10.0 * d + 1e-6, "{} vs {}", got, 10.0 * d);
            if got < margin - 1e-3 {
                proptest::prop_assert_eq!(r.violations.len(), 1);
            } else if got > margin + 1e-3 {
                proptest::prop_assert!(r.violations.is_empty(), "{:?}", r.violations);
            }
        }
    }

    #[test]
    fn rally_points_must_clear_the_terrain_and_sit_inside() {
        let g = grid();
        let mut p = plan(vec![
            square(&g, "all", true, 0.0, 0.0, 10.0, 10.0),
            square(&g, "school", false, 4.0, 4.0, 6.0, 6.0),
        ]);
        p.rally = vec![
            super::super::RallyPoint {
                name: "low".into(),
                position: at(&g, 2.5, 2.5),
                alt_m: 10.0,
            },
            super::super::RallyPoint {
                name: "in-school".into(),
                position: at(&g, 5.0, 5.0),
                alt_m: 50.0,
            },
            super::super::RallyPoint {
                name: "fine".into(),
                position: at(&g, 8.5, 8.5),
                alt_m: 30.0,
            },
        ];
        let v = p.check_points(&g, Some(100.0), 30.0);
        assert_eq!(v.len(), 2, "{v:?}");
        assert_eq!(v[0].to_string(), "rally point `low` at 10 m above home (110.0 m AMSL) is 10.0 m above the terrain of (row 2, col 2) (100.0 m), less than the clearance 30 m: give it alt_m ≥ 30.0");
        assert_eq!(
            v[1].to_string(),
            "rally point `in-school` enters exclusion zone `school`"
        );
    }
}
