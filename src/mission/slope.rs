//! The steepest leg a vehicle flies: the one slope rule (`SlopeLimits::excess_m`) and the
//! look-ahead raise that makes a profile keep it (`raise_to_slopes`).
//!
//! An autopilot flies a leg at its cruise speed horizontally and limits the vertical speed on its
//! own (ArduCopter `WPNAV_SPEED_UP` / `WPNAV_SPEED_DN`, PX4 `MPC_Z_V_AUTO_UP` / `MPC_Z_V_AUTO_DN`).
//! A leg steeper than climb speed / cruise speed (descent speed / cruise speed) is not flown as a
//! straight line: ArduCopter slows down along it, PX4 SIH (measured, README: PX4) reaches the
//! waypoint's position above or below it, outside its vertical acceptance `NAV_MC_ALT_RAD` (0.8 m),
//! does not count it as reached and flies on. So no leg is planned steeper than that.
//!
//! The rule only ever raises altitudes: a climb too steep raises the waypoints before it (the
//! vehicle climbs earlier), a descent too steep raises the waypoints after it (it comes down
//! later). Raising both ends of a leg keeps every point of it at least as high as before, so the
//! clearance a profile kept is kept.

use serde::Serialize;

use crate::geo::LatLon;
use crate::mission::energy::Gradients;
use crate::mission::flight_time::horizontal_m;
use crate::mission::{Command, Frame, MissionItem};

/// Slack of the slope rule, metres of height over a leg: items hold altitudes rounded up to the
/// centimetre and positions rounded to 1e-7° (about 1 cm), so a leg planned at exactly the limit
/// may come out a centimetre steeper.
const SLOPE_TOLERANCE_M: f64 = 0.02;

/// The speeds that bound a leg's slope, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SlopeLimits {
    /// Horizontal (cruise) speed along a leg.
    pub(crate) horizontal_m_s: f64,
    /// Climb speed.
    pub(crate) climb_m_s: f64,
    /// Descent speed.
    pub(crate) descent_m_s: f64,
}

/// A leg steeper than the vehicle flies, with its figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SteepLeg {
    /// Item the leg leaves.
    pub(crate) from_seq: u16,
    /// Item the leg reaches.
    pub(crate) to_seq: u16,
    /// Horizontal length, metres.
    pub(crate) horizontal_m: f64,
    /// Height gained (negative: lost), metres.
    rise_m: f64,
    /// The vertical speed the leg needs at the cruise speed, m/s (negative: a descent).
    needs_m_s: f64,
    /// The vehicle's climb or descent speed it exceeds, m/s (negative for a descent).
    limit_m_s: f64,
}

impl std::fmt::Display for SteepLeg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "seq {} → seq {}: {:+.2} m over {:.1} m needs {:+.2} m/s at the cruise speed, the vehicle {} at {:.2} m/s",
            self.from_seq,
            self.to_seq,
            self.rise_m,
            self.horizontal_m,
            self.needs_m_s,
            if self.limit_m_s >= 0.0 { "climbs" } else { "descends" },
            self.limit_m_s.abs()
        )
    }
}

impl SlopeLimits {
    /// Height per metre of distance the vehicle climbs and descends at its cruise speed.
    pub(crate) fn gradients(&self) -> Gradients {
        Gradients {
            up: self.climb_m_s / self.horizontal_m_s,
            down: self.descent_m_s / self.horizontal_m_s,
        }
    }

    /// The slope rule, the one place it is decided: by how many metres a leg of `horizontal_m`
    /// that gains `rise_m` (negative: loses) is steeper than the vehicle climbs (descends) at its
    /// cruise speed, beyond [`SLOPE_TOLERANCE_M`]; `None` when it is not. A move in place
    /// (`horizontal_m` 0: a take-off, a band's step) is vertical, flown at the climb or descent
    /// speed without a cruise to keep up with: not a slope.
    fn excess_m(&self, horizontal_m: f64, rise_m: f64) -> Option<f64> {
        if horizontal_m <= 0.0 {
            return None;
        }
        let g = self.gradients();
        let allowed = if rise_m >= 0.0 { g.up } else { g.down } * horizontal_m;
        let excess = rise_m.abs() - allowed;
        (excess > SLOPE_TOLERANCE_M).then_some(excess)
    }

    /// The leg from `from_seq` to `to_seq` as a [`SteepLeg`] when it breaks the rule.
    pub(crate) fn steep_leg(
        &self,
        (from_seq, to_seq): (u16, u16),
        horizontal_m: f64,
        rise_m: f64,
    ) -> Option<SteepLeg> {
        self.excess_m(horizontal_m, rise_m)?;
        let limit_m_s = if rise_m >= 0.0 {
            self.climb_m_s
        } else {
            -self.descent_m_s
        };
        let needs_m_s = rise_m * self.horizontal_m_s / horizontal_m;
        Some(SteepLeg {
            from_seq,
            to_seq,
            horizontal_m,
            rise_m,
            needs_m_s,
            limit_m_s,
        })
    }
}

/// The legs of `items` (seq 0 = home, metres AMSL) that a vehicle with `vehicle`'s speeds does not
/// fly as planned ([`SlopeLimits::excess_m`]), without a terrain: for a file uploaded as it is. A
/// leg joins two consecutive positioned NAV items (not RETURN_TO_LAUNCH, not at 0°, 0°) in AMSL or
/// home-relative altitudes; a terrain-relative item (whose height needs the ground) ends the chain.
/// NAV_LAND flies to its position at the altitude it has (its descent is the landing's); the
/// horizontal speed is `vehicle`'s cruise until a DO_CHANGE_SPEED sets another.
pub(crate) fn steep_item_legs(items: &[MissionItem], vehicle: SlopeLimits) -> Vec<SteepLeg> {
    let home_m = items.first().map_or(0.0, |h| f64::from(h.alt_m));
    let mut limits = vehicle;
    let mut last: Option<(u16, LatLon, f64)> = None;
    let mut out = Vec::new();
    for it in items.iter().skip(1) {
        if it.command == Command::DO_CHANGE_SPEED && it.params[1] > 0.0 {
            limits.horizontal_m_s = f64::from(it.params[1]);
            continue;
        }
        let positioned = it.command.0 < 100
            && it.command != Command::NAV_RETURN_TO_LAUNCH
            && (it.lat_deg != 0.0 || it.lon_deg != 0.0);
        if !positioned {
            continue;
        }
        let alt_m = match it.frame.canonical() {
            Frame::GLOBAL => f64::from(it.alt_m),
            Frame::GLOBAL_RELATIVE_ALT => f64::from(it.alt_m) + home_m,
            _ => {
                last = None;
                continue;
            }
        };
        let here = LatLon {
            lat_deg: it.lat_deg,
            lon_deg: it.lon_deg,
        };
        let alt_m = match (it.command, last) {
            (Command::NAV_LAND, Some((_, _, before))) => before,
            _ => alt_m,
        };
        if let Some((seq, from, from_alt)) = last {
            let d = horizontal_m(from, here);
            out.extend(limits.steep_leg((seq, it.seq), d, alt_m - from_alt));
        }
        last = Some((it.seq, here, alt_m));
    }
    out
}

/// Raises `alt_m` (metres, one per point of a path whose legs are `horizontal_m` long, one fewer)
/// to the least altitudes at or above them whose every leg keeps `gradients`: backwards, each point
/// at least as high as the next less what the vehicle climbs over the leg between; then forwards,
/// each at least as high as the one before less what it descends. The second pass never makes a
/// climb steeper (it raises the low end of descents only), so both hold at the end.
pub(crate) fn raise_to_slopes(alt_m: &mut [f64], horizontal_m: &[f64], gradients: Gradients) {
    debug_assert_eq!(horizontal_m.len() + 1, alt_m.len().max(1));
    // A move in place is vertical, not a slope (see `SlopeLimits::excess_m`): it bounds nothing.
    for k in (0..horizontal_m.len()).rev() {
        if horizontal_m[k] > 0.0 {
            alt_m[k] = alt_m[k].max(alt_m[k + 1] - gradients.up * horizontal_m[k]);
        }
    }
    for k in 0..horizontal_m.len() {
        if horizontal_m[k] > 0.0 {
            alt_m[k + 1] = alt_m[k + 1].max(alt_m[k] - gradients.down * horizontal_m[k]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// ArduCopter's defaults at 8 m/s: climbs at most 0.3125 m/m, descends at most 0.1875 m/m.
    const LIMITS: SlopeLimits = SlopeLimits {
        horizontal_m_s: 8.0,
        climb_m_s: 2.5,
        descent_m_s: 1.5,
    };

    #[test]
    fn the_rule_at_its_boundary() {
        // 100 m at 8 m/s: 31.25 m of climb, 18.75 m of descent, each with 2 cm of slack.
        assert_eq!(LIMITS.excess_m(100.0, 31.25 + SLOPE_TOLERANCE_M), None);
        assert!(LIMITS
            .excess_m(100.0, 31.25 + SLOPE_TOLERANCE_M + 1e-3)
            .is_some());
        assert_eq!(LIMITS.excess_m(100.0, -18.75 - SLOPE_TOLERANCE_M), None);
        assert!(LIMITS
            .excess_m(100.0, -18.75 - SLOPE_TOLERANCE_M - 1e-3)
            .is_some());
        // A climb in place is vertical, not a slope.
        assert_eq!(LIMITS.excess_m(0.0, 50.0), None);
        assert!(LIMITS.excess_m(1e-3, 0.5).is_some());
    }

    #[test]
    fn a_steep_leg_names_its_figures() {
        let leg = LIMITS.steep_leg((17, 18), 10.0, -4.2).unwrap();
        assert!((leg.needs_m_s + 3.36).abs() < 1e-9, "{leg:?}");
        assert_eq!(leg.limit_m_s, -1.5);
        assert_eq!(
            leg.to_string(),
            "seq 17 → seq 18: -4.20 m over 10.0 m needs -3.36 m/s at the cruise speed, the vehicle descends at 1.50 m/s"
        );
        assert_eq!(LIMITS.steep_leg((1, 2), 10.0, 3.0), None);
    }

    #[test]
    fn a_steep_climb_raises_what_comes_before_and_a_steep_descent_what_comes_after() {
        // Level, a 10 m step up over 10 m, level, a 10 m step down over 10 m, level: the raise
        // runs back from the climb and on from the descent until the ground plan is met again.
        let mut alt = vec![100.0, 100.0, 100.0, 110.0, 110.0, 100.0, 100.0, 100.0];
        let legs = [40.0, 10.0, 10.0, 20.0, 10.0, 10.0, 100.0];
        raise_to_slopes(&mut alt, &legs, LIMITS.gradients());
        // The climb starts early enough: 3.125 m per 10 m, so 32 m before the step.
        let want = [100.0, 103.75, 106.875, 110.0, 110.0, 108.125, 106.25, 100.0];
        for (a, w) in alt.iter().zip(want) {
            assert!((a - w).abs() < 1e-9, "{alt:?}");
        }
    }

    #[test]
    fn the_legs_of_a_file_are_checked_at_the_speed_it_sets() {
        let at = |seq: u16, command: Command, north_m: f64, alt_m: f32| MissionItem {
            seq,
            frame: Frame::GLOBAL_RELATIVE_ALT,
            command,
            current: false,
            autocontinue: true,
            params: [0.0; 4],
            lat_deg: 47.0 + north_m / 111_195.0,
            lon_deg: 8.0,
            alt_m,
        };
        let mut home = at(0, Command::NAV_WAYPOINT, 0.0, 400.0);
        home.frame = Frame::GLOBAL;
        let mut speed = at(2, Command::DO_CHANGE_SPEED, 0.0, 0.0);
        (speed.lat_deg, speed.lon_deg, speed.params) = (0.0, 0.0, [1.0, 8.0, -1.0, 0.0]);
        let items = [
            home,
            at(1, Command::NAV_TAKEOFF, 0.0, 30.0),
            speed,
            // About 100 m at 8 m/s: 31.25 m of climb at most; then 18.75 m of descent.
            at(3, Command::NAV_WAYPOINT, 100.0, 61.0),
            at(4, Command::NAV_WAYPOINT, 200.0, 42.3),
            at(5, Command::NAV_LAND, 250.0, 0.0),
        ];
        let vehicle = SlopeLimits {
            horizontal_m_s: 10.0,
            ..LIMITS
        };
        assert!(steep_item_legs(&items, vehicle).is_empty());
        let mut steeper = items.clone();
        steeper[3].alt_m = 61.4;
        let steep = steep_item_legs(&steeper, vehicle);
        assert_eq!(steep.len(), 2, "{steep:?}");
        assert_eq!((steep[0].from_seq, steep[0].to_seq), (1, 3));
        assert_eq!((steep[1].from_seq, steep[1].to_seq), (3, 4));
        // Without the speed change, the vehicle's own 10 m/s allows 25 m up and 15 m down per 100 m.
        let mut slower = items.clone();
        slower[2].params[1] = 0.0;
        let steep = steep_item_legs(&slower, vehicle);
        assert_eq!(steep.len(), 2, "{steep:?}");
        assert!((steep[0].needs_m_s - 3.1).abs() < 0.01, "{steep:?}");
    }

    proptest! {
        /// Any profile comes out no lower anywhere, with every leg within the rule.
        #[test]
        fn raised_profiles_keep_the_rule_and_never_go_down(
            alt in proptest::collection::vec(0.0f64..500.0, 2..12),
            legs in proptest::collection::vec(0.0f64..200.0, 11),
        ) {
            let legs = &legs[..alt.len() - 1];
            let mut raised = alt.clone();
            raise_to_slopes(&mut raised, legs, LIMITS.gradients());
            for (r, a) in raised.iter().zip(&alt) {
                prop_assert!(r >= a);
            }
            for (k, d) in legs.iter().enumerate() {
                prop_assert_eq!(LIMITS.excess_m(*d, raised[k + 1] - raised[k]), None);
            }
        }
    }
}
