//! The commit point of an in-flight re-plan: where on the leg it flies the vehicle stops (in
//! GUIDED) while the new mission is planned, uploaded and read back.
//!
//! The point C lies on the current leg, the vehicle's stopping distance (plus a buffer) ahead of
//! it, so that ArduCopter's GUIDED reaches it without overshooting and the vehicle never leaves the
//! leg it was already flying (whose clearance holds). The straight segment from the vehicle to C
//! must stay clear of every new zone by the margin: when it does not, the zone is inside the
//! stopping distance and the only safe answer is to brake where the vehicle is
//! ([`Commit::Brake`]). When the leg ends before C would lie, there is no room on this leg
//! ([`Commit::NoRoom`]): the caller waits for the next leg.

use crate::geo::LatLon;
use crate::mission::fence::geometry::{inside, segment_boundary, Projection, Xy};
use crate::mission::NoFlyZone;

/// How a multicopter stops: `latency_s × v + v² / (2 × accel_m_s2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopModel {
    /// Deceleration, m/s². ArduCopter's WPNAV_ACCEL default is 250 cm/s².
    pub accel_m_s2: f64,
    /// Time from the decision to the vehicle braking (link, GCS and command handling), seconds.
    pub latency_s: f64,
    /// Room added beyond the stopping distance, metres.
    pub buffer_m: f64,
}

impl Default for StopModel {
    fn default() -> Self {
        StopModel {
            accel_m_s2: 2.5,
            latency_s: 1.0,
            buffer_m: 5.0,
        }
    }
}

impl StopModel {
    /// The latencies accepted from a user (`--stop-latency-s`, a daemon vehicle's
    /// `stop_latency_s`), seconds: a link slower than a minute is no link to re-plan over.
    const LATENCY_RANGE_S: std::ops::RangeInclusive<f64> = 0.0..=60.0;

    /// The default model with `latency_s` (seconds), or `None` outside `Self::LATENCY_RANGE_S`.
    pub fn with_latency(latency_s: f64) -> Option<StopModel> {
        (latency_s.is_finite() && Self::LATENCY_RANGE_S.contains(&latency_s)).then(|| StopModel {
            latency_s,
            ..StopModel::default()
        })
    }

    /// The distance the vehicle needs to stop from `speed_m_s`, metres.
    fn stopping_m(&self, speed_m_s: f64) -> f64 {
        let v = speed_m_s.max(0.0);
        self.latency_s * v + v * v / (2.0 * self.accel_m_s2)
    }
}

/// The leg the vehicle flies: from the previous position to the item it flies to, and the
/// mission's positions after it (up to its landing or return).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Leg {
    /// The item it flies to (MISSION_CURRENT).
    pub(crate) to_seq: u16,
    /// Where the leg starts.
    pub(crate) from: LatLon,
    /// Its altitude there, metres AMSL.
    pub(crate) from_alt_amsl_m: f64,
    /// Where the leg ends.
    pub(crate) to: LatLon,
    /// Its altitude there, metres AMSL.
    pub(crate) to_alt_amsl_m: f64,
    /// The positions and altitudes (metres AMSL) of the navigation items after it.
    pub(crate) then: Vec<(LatLon, f64)>,
}

/// The commit point C: where on the current leg the vehicle stops while the new mission is
/// planned, uploaded and read back (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommitPoint {
    /// Where.
    pub position: LatLon,
    /// The leg's altitude there, metres AMSL.
    pub alt_amsl_m: f64,
    /// Distance from the vehicle's projection on the leg, metres.
    pub ahead_m: f64,
    /// The stopping distance it is chosen for, metres.
    pub stopping_m: f64,
    /// The item the vehicle flew to when C was chosen.
    pub(crate) to_seq: u16,
}

/// Where the vehicle holds while the new mission is made.
#[derive(Debug, Clone, PartialEq)]
pub enum Commit {
    /// Fly (GUIDED) to this point on the leg.
    At(CommitPoint),
    /// A new zone is within the stopping distance on the way: brake where the vehicle is.
    Brake {
        /// The zone's label.
        zone: String,
        /// Distance from the vehicle's way to C to the zone, metres (0: it crosses it).
        distance_m: f64,
        /// The stopping distance, metres.
        stopping_m: f64,
    },
    /// The mission ends before C would lie (it is landing soon): nothing to commit to.
    NoRoom {
        /// Metres left on the mission's path.
        left_m: f64,
        /// Metres needed.
        needed_m: f64,
    },
}

/// A zone's label for messages: its `name`, or `no_fly[i]` (`i` counted in `zones`).
pub(crate) fn zone_label(zones: &[NoFlyZone], i: usize) -> String {
    zones[i]
        .name
        .clone()
        .unwrap_or_else(|| format!("new no_fly[{i}]"))
}

/// The closest any zone comes to the segment `a`–`b`: `(zone index, distance_m)`, the distance 0
/// when the segment enters or crosses the zone. `None` without zones.
pub fn closest_zone(zones: &[NoFlyZone], a: LatLon, b: LatLon) -> Option<(usize, f64)> {
    let pr = Projection::new(a);
    let (pa, pb) = (pr.xy(a), pr.xy(b));
    zones
        .iter()
        .enumerate()
        .map(|(i, z)| {
            let poly: Vec<Xy> = z.polygon.iter().map(|&p| pr.xy(p)).collect();
            let d = if inside(&poly, pa) || inside(&poly, pb) {
                0.0
            } else {
                segment_boundary(&poly, pa, pb)
            };
            (i, d)
        })
        .min_by(|x, y| x.1.total_cmp(&y.1))
}

/// Whether a segment `distance_m` from a zone keeps `margin_m`: the one rule for "clear of the
/// new zones by the margin" (commit point, new legs, the lost-link return).
pub(crate) fn keeps_margin(distance_m: f64, margin_m: f64) -> bool {
    distance_m >= margin_m
}

/// Chooses the commit point for a vehicle at `vehicle` flying `speed_m_s` along `leg`: the point
/// the stopping distance plus the buffer ahead along the mission's path from the vehicle's
/// projection on its leg (past a turn when the leg is shorter). The vehicle flies straight to it in
/// GUIDED: that straight way must keep `margin_m` from every zone (see the module documentation).
pub(crate) fn commit_point(
    leg: &Leg,
    vehicle: LatLon,
    speed_m_s: f64,
    zones: &[NoFlyZone],
    margin_m: f64,
    stop: &StopModel,
) -> Commit {
    let pr = Projection::new(leg.from);
    let (a, b, v) = (pr.xy(leg.from), pr.xy(leg.to), pr.xy(vehicle));
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len = (dx * dx + dy * dy).sqrt();
    let s0 = if len > 0.0 {
        (((v.x - a.x) * dx + (v.y - a.y) * dy) / len).clamp(0.0, len)
    } else {
        0.0
    };
    let stopping_m = stop.stopping_m(speed_m_s);
    let needed = stopping_m + stop.buffer_m;
    // The path ahead: the rest of this leg, then the items after it.
    let t0 = if len > 0.0 { s0 / len } else { 1.0 };
    let start = (
        Xy {
            x: a.x + t0 * dx,
            y: a.y + t0 * dy,
        },
        leg.from_alt_amsl_m + t0 * (leg.to_alt_amsl_m - leg.from_alt_amsl_m),
    );
    let path: Vec<(Xy, f64)> = std::iter::once(start)
        .chain(std::iter::once((b, leg.to_alt_amsl_m)))
        .chain(leg.then.iter().map(|&(p, alt)| (pr.xy(p), alt)))
        .collect();
    let mut left = needed;
    let mut found = None;
    let mut total = 0.0;
    for w in path.windows(2) {
        let ((p, pa), (q, qa)) = (w[0], w[1]);
        let d = p.dist(q);
        total += d;
        if d >= left && d > 0.0 {
            let t = left / d;
            found = Some((
                Xy {
                    x: p.x + t * (q.x - p.x),
                    y: p.y + t * (q.y - p.y),
                },
                pa + t * (qa - pa),
            ));
            break;
        }
        left -= d;
    }
    let end = path.last().map_or(b, |e| e.0);
    let c = pr.latlon(found.map_or(end, |f| f.0));
    // The way the vehicle goes whether C is reachable or not: to C, or to the path's end.
    if let Some((i, d)) = closest_zone(zones, vehicle, c) {
        if !keeps_margin(d, margin_m) {
            return Commit::Brake {
                zone: zone_label(zones, i),
                distance_m: d,
                stopping_m,
            };
        }
    }
    let Some((_, alt_amsl_m)) = found else {
        return Commit::NoRoom {
            left_m: total,
            needed_m: needed,
        };
    };
    Commit::At(CommitPoint {
        position: c,
        alt_amsl_m,
        ahead_m: needed,
        stopping_m,
        to_seq: leg.to_seq,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAT: f64 = 47.0;

    /// A point `east_m`, `north_m` from (47°, 8°).
    fn at(east_m: f64, north_m: f64) -> LatLon {
        Projection::new(LatLon {
            lat_deg: LAT,
            lon_deg: 8.0,
        })
        .latlon(Xy {
            x: east_m,
            y: north_m,
        })
    }

    /// A leg 500 m east, 100 m → 150 m AMSL.
    fn leg() -> Leg {
        Leg {
            to_seq: 4,
            from: at(0.0, 0.0),
            from_alt_amsl_m: 100.0,
            to: at(500.0, 0.0),
            to_alt_amsl_m: 150.0,
            then: Vec::new(),
        }
    }

    /// A 20 m square zone whose west edge is `west_m` east of the leg's start, across the leg.
    fn zone(west_m: f64) -> NoFlyZone {
        NoFlyZone {
            name: Some("box".into()),
            polygon: vec![
                at(west_m, -10.0),
                at(west_m + 20.0, -10.0),
                at(west_m + 20.0, 10.0),
                at(west_m, 10.0),
            ],
        }
    }

    fn east_of_start(p: LatLon) -> f64 {
        Projection::new(leg().from).xy(p).x
    }

    #[test]
    fn stopping_distance_is_latency_plus_braking() {
        let s = StopModel::default();
        assert!((s.stopping_m(10.0) - 30.0).abs() < 1e-9);
        assert_eq!(s.stopping_m(0.0), 0.0);
        assert_eq!(s.stopping_m(-3.0), 0.0);
    }

    #[test]
    fn the_point_lies_the_stopping_distance_ahead_on_the_leg_at_its_altitude() {
        let c = commit_point(
            &leg(),
            at(100.0, 3.0),
            10.0,
            &[],
            2.0,
            &StopModel::default(),
        );
        let Commit::At(c) = c else { panic!("{c:?}") };
        // Projection 100 m + 30 m stopping + 5 m buffer.
        assert!((east_of_start(c.position) - 135.0).abs() < 1e-6);
        assert!((c.alt_amsl_m - 113.5).abs() < 1e-6);
        assert!((c.ahead_m - 35.0).abs() < 1e-9);
    }

    #[test]
    fn a_zone_inside_the_stopping_distance_brakes_and_one_beyond_does_not() {
        let stop = StopModel::default();
        // C at 135 m: a zone from 137.001 m keeps the 2 m margin; from 136.99 m it does not.
        let ok = commit_point(&leg(), at(100.0, 0.0), 10.0, &[zone(137.001)], 2.0, &stop);
        assert!(matches!(ok, Commit::At(_)), "{ok:?}");
        let brake = commit_point(&leg(), at(100.0, 0.0), 10.0, &[zone(136.99)], 2.0, &stop);
        let Commit::Brake {
            zone: label,
            distance_m,
            ..
        } = brake
        else {
            panic!("{brake:?}")
        };
        assert_eq!(label, "box");
        assert!((distance_m - 1.99).abs() < 1e-6, "{distance_m}");
        // The vehicle already inside a zone brakes.
        let inside = commit_point(&leg(), at(100.0, 0.0), 10.0, &[zone(95.0)], 2.0, &stop);
        assert!(matches!(inside, Commit::Brake { distance_m, .. } if distance_m == 0.0));
    }

    #[test]
    fn a_short_leg_puts_the_point_past_the_turn() {
        let mut l = leg();
        // Then 100 m north at 200 m AMSL.
        l.then.push((at(500.0, 100.0), 200.0));
        let c = commit_point(&l, at(480.0, 0.0), 10.0, &[], 2.0, &StopModel::default());
        let Commit::At(c) = c else { panic!("{c:?}") };
        let p = Projection::new(l.from).xy(c.position);
        // 20 m to the turn, then 15 m north; altitude 150 + 15 % of 50.
        assert!(
            (p.x - 500.0).abs() < 1e-6 && (p.y - 15.0).abs() < 1e-6,
            "{p:?}"
        );
        assert!((c.alt_amsl_m - 157.5).abs() < 1e-6);
    }

    #[test]
    fn no_room_on_a_leg_that_ends_before_the_point() {
        let stop = StopModel::default();
        // 35 m needed: from 464.99 m there is room; from 465.01 m on, not.
        assert!(matches!(
            commit_point(&leg(), at(464.99, 0.0), 10.0, &[], 2.0, &stop),
            Commit::At(_)
        ));
        let c = commit_point(&leg(), at(465.01, 0.0), 10.0, &[], 2.0, &stop);
        let Commit::NoRoom { left_m, needed_m } = c else {
            panic!("{c:?}")
        };
        assert!((left_m - 34.99).abs() < 1e-6 && (needed_m - 35.0).abs() < 1e-9);
    }
}
