//! Whether a PX4 reaches the mission's waypoints: the one rule (`px4_would_miss`) that
//! `antplan upload` applies before a mission goes to a PX4.
//!
//! PX4 counts a waypoint reached only when it is within the item's acceptance radius (NAV_WAYPOINT
//! param 2; 0: `NAV_ACC_RAD`, 10 m) horizontally and within `NAV_MC_ALT_RAD` (0.8 m) vertically at
//! the same time. A waypoint it misses is not flown again: it goes on along the leg's extension in
//! Mission mode (one run on PX4 SIH ended 1.6 km away; PX4 issue 27730). Measured on PX4 SIH at
//! 8 m/s with legs at most 1 m/s up or down: with its own 10 m radius it settles its altitude in
//! time, and reaches every waypoint, but turns 10 m early, cutting corners by up to
//! 10 m × sin(turn / 2) over whatever the planned corner passes beside (7 m at a right angle: the
//! bundled 30 × 30 missions crossed obstacle cells); with a 2 m radius it follows the corners
//! (1.7-2.0 m from the legs) but passes the waypoint 0.5-3.5 m off its altitude, and with
//! `NAV_MC_ALT_RAD` 0.8 m misses it. With `NAV_MC_ALT_RAD` 4 m it reached every waypoint.

use crate::mission::{Command, MissionItem};

/// The smallest acceptance radius within which PX4 settles its altitude to its default
/// `NAV_MC_ALT_RAD`, metres (measured: 10 m reached, 5 m and 2 m missed).
const PX4_SETTLING_RADIUS_M: f64 = 10.0;
/// The `NAV_MC_ALT_RAD` a PX4 needs to reach waypoints of a smaller radius, metres. Measured on
/// PX4 SIH at a 2 m radius: with 4 m, paper-10x10, paper-30x30 and fenced-30x30 reached every
/// waypoint (0.5-3.5 m off the altitude at the closest approach, once 5.1 m), but trap-30x30
/// (waypoints 10 m apart, descending 1-1.25 m each) lagged up to 5.2 m above a descending
/// waypoint, missed seq 12 and flew on 830 m; with 8 m all four reached every waypoint in order
/// (trap-30x30 up to 4.2 m off).
pub const PX4_ALT_RAD_FOR_SMALL_RADII_M: f64 = 8.0;

/// The acceptance parameters a PX4 reports, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Px4Acceptance {
    /// `NAV_ACC_RAD`: the horizontal radius of an item whose param 2 is 0.
    pub(crate) nav_acc_rad_m: f64,
    /// `NAV_MC_ALT_RAD`: the vertical acceptance of a multicopter.
    pub(crate) nav_mc_alt_rad_m: f64,
}

/// Waypoints a PX4 would miss, with the figures that say why.
#[derive(Debug, Clone, PartialEq)]
pub struct MissedWaypoints {
    /// The NAV_WAYPOINT items (file seqs) whose radius is below [`PX4_SETTLING_RADIUS_M`].
    seqs: Vec<u16>,
    /// The smallest of their radii, metres.
    smallest_radius_m: f64,
    /// The vehicle's `NAV_MC_ALT_RAD`, metres.
    pub(crate) nav_mc_alt_rad_m: f64,
}

/// Metres to the centimetre, without trailing zeros (PX4's parameters are f32: 0.8 reads back as
/// 0.800000011920929).
fn metres(x: f64) -> String {
    let s = format!("{x:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

impl std::fmt::Display for MissedWaypoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let shown: Vec<String> = self.seqs.iter().take(8).map(u16::to_string).collect();
        write!(
            f,
            "{} waypoint(s) (seq {}{}) have an acceptance radius of {} m, below the {} m within which \
             PX4 settles its altitude to NAV_MC_ALT_RAD {} m: PX4 would pass them off their \
             altitude, miss them and fly on; set NAV_MC_ALT_RAD to at least {} m (QGroundControl: \
             Vehicle Setup, Parameters; or `param set NAV_MC_ALT_RAD {}` in the PX4 shell), or plan \
             with acceptance_radius_m: 0 (PX4's NAV_ACC_RAD, which cuts each corner by up to \
             NAV_ACC_RAD × sin(turn / 2))",
            self.seqs.len(),
            shown.join(", "),
            if self.seqs.len() > shown.len() { ", ..." } else { "" },
            metres(self.smallest_radius_m),
            PX4_SETTLING_RADIUS_M,
            metres(self.nav_mc_alt_rad_m),
            PX4_ALT_RAD_FOR_SMALL_RADII_M,
            PX4_ALT_RAD_FOR_SMALL_RADII_M
        )
    }
}

/// The rule, the one place it is decided: the NAV_WAYPOINT items of `items` (seq 0 = home is not
/// flown to) that a PX4 with `px4`'s parameters would miss, or `None` when it reaches them all. A
/// waypoint's radius is its param 2, or `NAV_ACC_RAD` when that is 0 (or not a number); below
/// [`PX4_SETTLING_RADIUS_M`] it needs `NAV_MC_ALT_RAD` of at least
/// [`PX4_ALT_RAD_FOR_SMALL_RADII_M`].
pub(crate) fn px4_would_miss(items: &[MissionItem], px4: Px4Acceptance) -> Option<MissedWaypoints> {
    if px4.nav_mc_alt_rad_m >= PX4_ALT_RAD_FOR_SMALL_RADII_M {
        return None;
    }
    let mut seqs = Vec::new();
    let mut smallest_radius_m = f64::INFINITY;
    for it in items.iter().skip(1) {
        if it.command != Command::NAV_WAYPOINT {
            continue;
        }
        let param = f64::from(it.params[1]);
        let radius_m = if param > 0.0 {
            param
        } else {
            px4.nav_acc_rad_m
        };
        if radius_m < PX4_SETTLING_RADIUS_M {
            seqs.push(it.seq);
            smallest_radius_m = smallest_radius_m.min(radius_m);
        }
    }
    (!seqs.is_empty()).then_some(MissedWaypoints {
        seqs,
        smallest_radius_m,
        nav_mc_alt_rad_m: px4.nav_mc_alt_rad_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::Frame;

    fn waypoint(seq: u16, radius_m: f32) -> MissionItem {
        MissionItem {
            seq,
            frame: Frame::GLOBAL,
            command: Command::NAV_WAYPOINT,
            current: false,
            autocontinue: true,
            params: [0.0, radius_m, 0.0, 0.0],
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_m: 500.0,
        }
    }

    const DEFAULTS: Px4Acceptance = Px4Acceptance {
        nav_acc_rad_m: 10.0,
        nav_mc_alt_rad_m: 0.8,
    };

    #[test]
    fn the_radius_at_its_boundary() {
        let at = |r: f32| px4_would_miss(&[waypoint(0, 0.0), waypoint(1, r)], DEFAULTS);
        assert_eq!(at(10.0), None);
        let missed = at(9.99).expect("below 10 m");
        assert_eq!(missed.seqs, vec![1]);
        assert!((missed.smallest_radius_m - 9.99).abs() < 1e-6);
        // 0: NAV_ACC_RAD, whatever the vehicle has.
        assert_eq!(at(0.0), None);
        let small = Px4Acceptance {
            nav_acc_rad_m: 5.0,
            ..DEFAULTS
        };
        assert!(px4_would_miss(&[waypoint(0, 0.0), waypoint(1, 0.0)], small).is_some());
    }

    #[test]
    fn the_vertical_acceptance_at_its_boundary() {
        let items = [waypoint(0, 0.0), waypoint(1, 2.0), waypoint(2, 2.0)];
        let with = |a: f64| {
            px4_would_miss(
                &items,
                Px4Acceptance {
                    nav_mc_alt_rad_m: a,
                    ..DEFAULTS
                },
            )
        };
        assert_eq!(with(8.0), None);
        assert!(with(0.800000011920929)
            .unwrap()
            .to_string()
            .contains("NAV_MC_ALT_RAD 0.8 m:"));
        let missed = with(7.99).expect("below 8 m");
        assert_eq!(missed.seqs, vec![1, 2]);
        let text = missed.to_string();
        assert!(
            text.starts_with("2 waypoint(s) (seq 1, 2) have an acceptance radius of 2 m")
                && text.contains("NAV_MC_ALT_RAD 7.99 m")
                && text.contains("param set NAV_MC_ALT_RAD 8"),
            "{text}"
        );
    }

    #[test]
    fn only_waypoints_count_and_home_is_not_flown_to() {
        let mut land = waypoint(2, 0.0);
        land.command = Command::NAV_LAND;
        let items = [waypoint(0, 1.0), waypoint(1, 10.0), land];
        assert_eq!(px4_would_miss(&items, DEFAULTS), None);
    }
}
