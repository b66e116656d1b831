//! What PX4 stores but does not use, or refuses, of a fence and rally points: checked before
//! upload, each rule in one function.
//!
//! From PX4's navigator (`geofence.cpp`, `rtl.cpp`, dataman sizes) as the SIH in
//! `../shared/px4-sitl/` behaves:
//!
//! * an inclusion fence that does not contain home is acknowledged and read back intact, then
//!   dropped ("Geofence invalid, doesn't contain Home position"): `home_outside_inclusion`;
//! * at most 64 fence items and 32 rally points (its dataman slots): `fence_items_fit`,
//!   `rally_points_fit`;
//! * a multicopter is kept 2 × NAV_ACC_RAD inside an inclusion fence (20 m by default; a return
//!   home that would leave it is flown "directly", breaching it): home and every leg must be at
//!   least that far inside (`inclusion_margin_m`, `inside_margin`).

use super::check::{FenceLeg, FenceViolation};
use super::FencePlan;
use crate::geo::LatLon;
use crate::mission::{Command, Frame, MissionItem};

/// The fence items PX4 stores (its dataman's fence slots).
pub(crate) const MAX_FENCE_ITEMS: usize = 64;
/// The rally points PX4 stores (its dataman's safe-point slots).
pub(crate) const MAX_RALLY_POINTS: usize = 32;
/// PX4's NAV_ACC_RAD default, metres: the margin is twice this where it cannot be read.
pub(crate) const DEFAULT_NAV_ACC_RAD_M: f64 = 10.0;

/// Why PX4 would not use (or would refuse) a fence or its rally points.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Px4FenceRefusal {
    /// More fence items than PX4 stores.
    #[error("{items} fence items: PX4 stores at most {MAX_FENCE_ITEMS}")]
    TooManyFenceItems {
        /// The fence's items.
        items: usize,
    },
    /// More rally points than PX4 stores.
    #[error("{points} rally points: PX4 stores at most {MAX_RALLY_POINTS}")]
    TooManyRallyPoints {
        /// The rally points.
        points: usize,
    },
    /// Home outside an inclusion zone: PX4 would drop the whole fence.
    #[error("home is outside the inclusion fence (PX4 would store the fence and not use it: \"Geofence invalid, doesn't contain Home position\"): {}", super::check::describe(.0))]
    HomeOutsideInclusion(Vec<FenceViolation>),
    /// Home or a leg closer to a boundary than PX4 keeps a multicopter.
    #[error("closer to the fence than PX4 keeps a multicopter ({margin_m} m = 2 × NAV_ACC_RAD {nav_acc_rad_m} m): {}", super::check::describe(.violations))]
    InsideMargin {
        /// PX4's margin, metres.
        margin_m: f64,
        /// NAV_ACC_RAD it was made from, metres.
        nav_acc_rad_m: f64,
        /// What is too close, with the distances.
        violations: Vec<FenceViolation>,
    },
}

/// PX4 keeps `items` fence items (at most [`MAX_FENCE_ITEMS`]).
fn fence_items_fit(items: usize) -> Result<(), Px4FenceRefusal> {
    if items > MAX_FENCE_ITEMS {
        return Err(Px4FenceRefusal::TooManyFenceItems { items });
    }
    Ok(())
}

/// PX4 keeps `points` rally points (at most [`MAX_RALLY_POINTS`]).
fn rally_points_fit(points: usize) -> Result<(), Px4FenceRefusal> {
    if points > MAX_RALLY_POINTS {
        return Err(Px4FenceRefusal::TooManyRallyPoints { points });
    }
    Ok(())
}

/// How far inside an inclusion fence PX4 keeps a multicopter, metres: 2 × NAV_ACC_RAD.
fn inclusion_margin_m(nav_acc_rad_m: f64) -> f64 {
    2.0 * nav_acc_rad_m
}

/// Home inside every inclusion zone (on the boundary counts as inside, as for the path).
fn home_outside_inclusion(plan: &FencePlan, home: LatLon) -> Result<(), Px4FenceRefusal> {
    let outside: Vec<FenceViolation> = plan
        .home_and_legs_at(Some(home), &[], 0.0)
        .into_iter()
        .filter(|v| {
            plan.zones
                .iter()
                .any(|z| z.inclusion && v.zone.as_deref() == Some(z.name.as_str()))
        })
        .collect();
    if outside.is_empty() {
        Ok(())
    } else {
        Err(Px4FenceRefusal::HomeOutsideInclusion(outside))
    }
}

/// Home and every leg at least [`inclusion_margin_m`] from every boundary (PX4's margin, or the
/// mission's when that is larger).
fn inside_margin(
    plan: &FencePlan,
    home: Option<LatLon>,
    legs: &[FenceLeg],
    nav_acc_rad_m: f64,
) -> Result<(), Px4FenceRefusal> {
    let margin_m = inclusion_margin_m(nav_acc_rad_m).max(plan.margin_m);
    let violations = plan.home_and_legs_at(home, legs, margin_m);
    if violations.is_empty() {
        Ok(())
    } else {
        Err(Px4FenceRefusal::InsideMargin {
            margin_m,
            nav_acc_rad_m,
            violations,
        })
    }
}

/// The horizontal path of a mission's items (seq 0 = home) for the fence rules: a leg between each
/// two consecutive items with a position (a NAV command below 100 other than RETURN_TO_LAUNCH, in
/// a global frame, not at 0°, 0°, which means "here"); an item at the same place as the one before
/// (a climb in place) adds no leg.
pub fn path_legs(items: &[MissionItem]) -> Vec<FenceLeg> {
    let positioned = items.iter().filter(|i| {
        let nav = i.command.0 < 100 && i.command != Command::NAV_RETURN_TO_LAUNCH;
        let global = matches!(
            i.frame.canonical(),
            Frame::GLOBAL | Frame::GLOBAL_RELATIVE_ALT | Frame::GLOBAL_TERRAIN_ALT
        );
        nav && global && (i.lat_deg != 0.0 || i.lon_deg != 0.0)
    });
    let mut legs = Vec::new();
    let mut last: Option<(u16, LatLon)> = None;
    for i in positioned {
        let here = LatLon {
            lat_deg: i.lat_deg,
            lon_deg: i.lon_deg,
        };
        if let Some((seq, from)) = last {
            if from != here {
                legs.push(FenceLeg {
                    leg: legs.len() + 1,
                    from_seq: seq,
                    to_seq: i.seq,
                    from,
                    to: here,
                });
            }
        }
        last = Some((i.seq, here));
    }
    legs
}

/// Every rule above for `plan` with `home` (seq 0) and the path's `legs`; empty when PX4 would
/// use the fence as uploaded. An empty fence (rally points only) has no zone to check.
pub fn refusals(
    plan: &FencePlan,
    home: Option<LatLon>,
    legs: &[FenceLeg],
    nav_acc_rad_m: f64,
) -> Vec<Px4FenceRefusal> {
    let mut out = Vec::new();
    out.extend(fence_items_fit(plan.fence_item_count()).err());
    out.extend(rally_points_fit(plan.rally.len()).err());
    if let Some(h) = home {
        out.extend(home_outside_inclusion(plan, h).err());
    }
    // Home outside is said above; the margin then speaks of the legs and of home's exclusions.
    if out
        .iter()
        .all(|r| !matches!(r, Px4FenceRefusal::HomeOutsideInclusion(_)))
    {
        out.extend(inside_margin(plan, home, legs, nav_acc_rad_m).err());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::geometry::{Projection, Xy};
    use super::super::{FenceShape, FenceZone, RallyPoint};
    use super::*;

    const ORIGIN: LatLon = LatLon {
        lat_deg: 47.397697,
        lon_deg: 8.545660,
    };

    /// A point `x` m east and `y` m north of the square's first vertex, on the fence's plane.
    fn at(x: f64, y: f64) -> LatLon {
        Projection::new(ORIGIN).latlon(Xy { x, y })
    }

    /// An inclusion square of 200 m from ORIGIN to the north-east.
    fn square() -> FencePlan {
        FencePlan {
            enable: false,
            margin_m: 2.0,
            zones: vec![FenceZone {
                name: "inclusion".into(),
                inclusion: true,
                shape: FenceShape::Polygon {
                    vertices: vec![
                        at(0.0, 0.0),
                        at(200.0, 0.0),
                        at(200.0, 200.0),
                        at(0.0, 200.0),
                    ],
                },
            }],
            return_point: None,
            rally: Vec::new(),
        }
    }

    #[test]
    fn px4_stores_64_fence_items_and_32_rally_points() {
        assert!(fence_items_fit(64).is_ok());
        assert_eq!(
            fence_items_fit(65),
            Err(Px4FenceRefusal::TooManyFenceItems { items: 65 })
        );
        assert!(rally_points_fit(32).is_ok());
        let e = rally_points_fit(33).unwrap_err();
        assert_eq!(e.to_string(), "33 rally points: PX4 stores at most 32");
    }

    #[test]
    fn the_margin_is_twice_nav_acc_rad() {
        assert_eq!(inclusion_margin_m(DEFAULT_NAV_ACC_RAD_M), 20.0);
        assert_eq!(inclusion_margin_m(2.5), 5.0);
    }

    #[test]
    fn home_must_be_inside_the_inclusion_fence() {
        let plan = square();
        // A centimetre inside passes, a centimetre outside fails.
        assert!(home_outside_inclusion(&plan, at(100.0, 0.01)).is_ok());
        let e = home_outside_inclusion(&plan, at(100.0, -0.01)).unwrap_err();
        assert!(
            e.to_string().contains("doesn't contain Home position"),
            "{e}"
        );
        assert!(e.to_string().contains("home (seq 0)"), "{e}");
    }

    #[test]
    fn home_and_legs_keep_px4s_margin_at_least() {
        let plan = square();
        // 20 m inside (NAV_ACC_RAD 10 m): passes; a centimetre less fails.
        assert!(inside_margin(&plan, Some(at(100.0, 20.0)), &[], 10.0).is_ok());
        let e = inside_margin(&plan, Some(at(100.0, 19.99)), &[], 10.0).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("20 m = 2 × NAV_ACC_RAD 10 m"), "{text}");
        assert!(
            text.contains("within 19.98 m") || text.contains("within 19.99 m"),
            "{text}"
        );
        let leg = |x: f64| FenceLeg {
            leg: 3,
            from_seq: 4,
            to_seq: 5,
            from: at(x, 50.0),
            to: at(x, 150.0),
        };
        let home = Some(at(100.0, 100.0));
        assert!(inside_margin(&plan, home, &[leg(180.0)], 10.0).is_ok());
        let e = inside_margin(&plan, home, &[leg(180.01)], 10.0).unwrap_err();
        assert!(e.to_string().contains("leg 3 (seq 4 → seq 5)"), "{e}");
        // A NAV_ACC_RAD read over the link moves the boundary.
        assert!(inside_margin(&plan, home, &[leg(185.0)], 7.5).is_ok());
        assert!(inside_margin(&plan, home, &[leg(185.01)], 7.5).is_err());
    }

    #[test]
    fn the_path_runs_through_the_items_with_a_position() {
        let item = |seq: u16, command: u16, p: LatLon| MissionItem {
            seq,
            frame: Frame::GLOBAL_RELATIVE_ALT,
            command: Command(command),
            current: false,
            autocontinue: true,
            params: [0.0; 4],
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            alt_m: 30.0,
        };
        let zero = LatLon {
            lat_deg: 0.0,
            lon_deg: 0.0,
        };
        let items = [
            item(0, 16, at(0.0, 0.0)),
            item(1, 22, at(0.0, 0.0)),
            item(2, 178, zero),
            item(3, 16, at(50.0, 0.0)),
            item(4, 20, zero),
            item(5, 21, at(50.0, 50.0)),
        ];
        let legs = path_legs(&items);
        let ends: Vec<(usize, u16, u16)> =
            legs.iter().map(|l| (l.leg, l.from_seq, l.to_seq)).collect();
        assert_eq!(ends, [(1, 1, 3), (2, 3, 5)]);
    }

    #[test]
    fn refusals_name_each_rule_once() {
        let mut plan = square();
        plan.rally = (0..33)
            .map(|i| RallyPoint {
                name: format!("r{i}"),
                position: at(100.0, 100.0),
                alt_m: 30.0,
            })
            .collect();
        let r = refusals(&plan, Some(at(100.0, -5.0)), &[], 10.0);
        assert_eq!(r.len(), 2, "{r:?}");
        assert!(matches!(
            r[0],
            Px4FenceRefusal::TooManyRallyPoints { points: 33 }
        ));
        assert!(matches!(r[1], Px4FenceRefusal::HomeOutsideInclusion(_)));
        plan.rally.clear();
        assert!(refusals(&plan, Some(at(100.0, 100.0)), &[], 10.0).is_empty());
    }
}
