//! Flight time, distance, climb and descent of a built mission, per leg and in total.
//!
//! The model is ArduCopter's AUTO mode with its default speeds (AC_WPNav.cpp: `WPNAV_SPEED`
//! 1000 cm/s, `WPNAV_SPEED_UP` 250 cm/s, `WPNAV_SPEED_DN` 150 cm/s; LAND: `WPNAV_SPEED_DN` down to
//! `LAND_ALT_LOW` 10 m, then `LAND_SPEED` 50 cm/s), each overridable by the mission's `speeds:` and
//! `cruise_speed_m_s`:
//!
//! * take-off: straight up from home's ground to the first waypoint at the climb speed;
//! * a leg: the larger of horizontal distance / horizontal speed and climb / climb speed (or
//!   descent / descent speed): the position controller limits each axis, and the slower one sets
//!   the leg's time; plus the waypoint's `hold_s`;
//! * landing (`finish: land`): straight down over the goal at the descent speed, the last
//!   `LAND_ALT_LOW` at the landing speed;
//! * `finish: rtl`: up to the altitude the straight return needs (when higher), back home at the
//!   horizontal speed, then the landing over home.
//!
//! Acceleration (`WPNAV_ACCEL`, 250 cm/s²: 4 s and 20 m to reach 10 m/s) and the corner cutting
//! at waypoints are not modelled: the figures are what the speeds allow, a lower bound by a few
//! seconds per waypoint, the numbers a planner compares and a `max_flight_time_s` checks.

use serde::{Deserialize, Serialize};

use crate::geo::enu::geodetic_to_enu;
use crate::geo::LatLon;
use crate::mission::LAND_ALT_LOW_M;

/// The speeds the flight time assumes, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightSpeeds {
    /// Horizontal speed between waypoints.
    pub horizontal_m_s: f64,
    /// Climb speed (take-off too).
    pub climb_m_s: f64,
    /// Descent speed (landing above `LAND_ALT_LOW`).
    pub descent_m_s: f64,
    /// Landing speed over the last `LAND_ALT_LOW` metres.
    pub(crate) land_m_s: f64,
}

/// One leg of the flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightLeg {
    /// Leg number from 1 (leg 1 leaves the take-off point).
    pub leg: usize,
    /// Item the leg leaves.
    pub from_seq: u16,
    /// Item the leg reaches.
    pub to_seq: u16,
    /// Horizontal distance, metres.
    pub horizontal_m: f64,
    /// Height gained, metres (0 on a descending leg).
    pub(crate) climb_m: f64,
    /// Height lost, metres (0 on a climbing leg).
    pub(crate) descent_m: f64,
    /// Time of the leg, seconds, the hold at its end included.
    time_s: f64,
    /// Time from the start of the take-off to the end of this leg, seconds.
    pub(crate) elapsed_s: f64,
}

/// What the whole flight takes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightTime {
    /// The speeds assumed.
    pub speeds: FlightSpeeds,
    /// Vertical take-off: height, metres, and time, seconds.
    pub takeoff_m: f64,
    /// Take-off time, seconds.
    pub(crate) takeoff_s: f64,
    /// The legs between waypoints.
    pub legs: Vec<FlightLeg>,
    /// The finish: the return's horizontal distance (0 for a landing at the goal), metres.
    finish_horizontal_m: f64,
    /// The finish's climb (an RTL to a higher altitude), metres.
    finish_climb_m: f64,
    /// The final descent to the ground, metres.
    finish_descent_m: f64,
    /// The finish's time (return and landing), seconds.
    finish_s: f64,
    /// Total horizontal distance, metres.
    pub horizontal_m: f64,
    /// Total climb, take-off included, metres.
    pub climb_m: f64,
    /// Total descent, landing included, metres.
    pub descent_m: f64,
    /// Total time from take-off to touch-down, seconds.
    pub total_s: f64,
}

/// A leg's time at the given speeds, seconds (no hold).
fn leg_time_s(horizontal_m: f64, dz_m: f64, s: &FlightSpeeds) -> f64 {
    let vertical = if dz_m >= 0.0 {
        dz_m / s.climb_m_s
    } else {
        -dz_m / s.descent_m_s
    };
    (horizontal_m / s.horizontal_m_s).max(vertical)
}

/// Time of a vertical landing from `height_m` above the ground, seconds.
fn landing_time_s(height_m: f64, s: &FlightSpeeds) -> f64 {
    let h = height_m.max(0.0);
    let low = h.min(LAND_ALT_LOW_M);
    (h - low) / s.descent_m_s + low / s.land_m_s
}

/// Horizontal distance between two positions, metres (local tangent plane at the first).
pub fn horizontal_m(a: LatLon, b: LatLon) -> f64 {
    let e = geodetic_to_enu(a, b, 0.0);
    e.x.hypot(e.y)
}

/// How the flight ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum FlightEnd {
    /// Lands at the last waypoint on ground `terrain_m` metres AMSL.
    Land {
        /// Ground under the goal, metres AMSL.
        terrain_m: f64,
    },
    /// Returns to `home` (ground `terrain_m` metres AMSL) at `rtl_amsl_m` at least, and lands.
    Rtl {
        /// Home's position.
        home: LatLon,
        /// Ground at home, metres AMSL.
        terrain_m: f64,
        /// Altitude the return needs, metres AMSL.
        rtl_amsl_m: f64,
    },
}

/// The flight of a mission: take-off from `home_ground_m` (metres AMSL) to the first of `waypoints`
/// (item seq, position, metres AMSL), the legs between them with `hold_s` at each waypoint after
/// the first, and `end`. See the module documentation.
pub(crate) fn flight_time(
    home_ground_m: f64,
    waypoints: &[(u16, LatLon, f64)],
    hold_s: f64,
    end: FlightEnd,
    speeds: FlightSpeeds,
) -> FlightTime {
    let Some(first) = waypoints.first() else {
        return FlightTime {
            speeds,
            takeoff_m: 0.0,
            takeoff_s: 0.0,
            legs: Vec::new(),
            finish_horizontal_m: 0.0,
            finish_climb_m: 0.0,
            finish_descent_m: 0.0,
            finish_s: 0.0,
            horizontal_m: 0.0,
            climb_m: 0.0,
            descent_m: 0.0,
            total_s: 0.0,
        };
    };
    let takeoff_m = (first.2 - home_ground_m).max(0.0);
    let takeoff_s = takeoff_m / speeds.climb_m_s;
    let mut elapsed = takeoff_s;
    let (mut dist, mut up, mut down) = (0.0, takeoff_m, 0.0);
    let mut legs = Vec::with_capacity(waypoints.len().saturating_sub(1));
    for (i, w) in waypoints.windows(2).enumerate() {
        let h = horizontal_m(w[0].1, w[1].1);
        let dz = w[1].2 - w[0].2;
        let time_s = leg_time_s(h, dz, &speeds) + hold_s;
        elapsed += time_s;
        dist += h;
        up += dz.max(0.0);
        down += (-dz).max(0.0);
        legs.push(FlightLeg {
            leg: i + 1,
            from_seq: w[0].0,
            to_seq: w[1].0,
            horizontal_m: h,
            climb_m: dz.max(0.0),
            descent_m: (-dz).max(0.0),
            time_s,
            elapsed_s: elapsed,
        });
    }
    let last = waypoints.last().unwrap_or(first);
    let (finish_horizontal_m, finish_climb_m, finish_descent_m, finish_s) = match end {
        FlightEnd::Land { terrain_m } => {
            let d = (last.2 - terrain_m).max(0.0);
            (0.0, 0.0, d, landing_time_s(d, &speeds))
        }
        FlightEnd::Rtl {
            home,
            terrain_m,
            rtl_amsl_m,
        } => {
            let climb = (rtl_amsl_m - last.2).max(0.0);
            let alt = last.2.max(rtl_amsl_m);
            let h = horizontal_m(last.1, home);
            let d = (alt - terrain_m).max(0.0);
            let t =
                climb / speeds.climb_m_s + h / speeds.horizontal_m_s + landing_time_s(d, &speeds);
            (h, climb, d, t)
        }
    };
    FlightTime {
        speeds,
        takeoff_m,
        takeoff_s,
        legs,
        finish_horizontal_m,
        finish_climb_m,
        finish_descent_m,
        finish_s,
        horizontal_m: dist + finish_horizontal_m,
        climb_m: up + finish_climb_m,
        descent_m: down + finish_descent_m,
        total_s: elapsed + finish_s,
    }
}

impl FlightTime {
    /// One line for a person, e.g. `2940 m, climb 80 m, descent 80 m, 10 min 27 s (627 s at 8 m/s,
    /// climb 2.5 m/s, descent 1.5 m/s)`.
    pub fn summary(&self) -> String {
        format!(
            "{:.0} m, climb {:.0} m, descent {:.0} m, {} ({:.0} s at {} m/s, climb {} m/s, descent {} m/s)",
            self.horizontal_m,
            self.climb_m,
            self.descent_m,
            format_duration(self.total_s),
            self.total_s,
            self.speeds.horizontal_m_s,
            self.speeds.climb_m_s,
            self.speeds.descent_m_s,
        )
    }
}

/// `1234.5` s as `20 min 34 s`.
pub fn format_duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match (s / 3600, (s / 60) % 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, m, sec) => format!("{m} min {sec:02} s"),
        (h, m, sec) => format!("{h} h {m:02} min {sec:02} s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: FlightSpeeds = FlightSpeeds {
        horizontal_m_s: 10.0,
        climb_m_s: 2.5,
        descent_m_s: 1.5,
        land_m_s: 0.5,
    };

    fn p(north_m: f64) -> LatLon {
        LatLon {
            lat_deg: 47.0 + north_m / 111_200.0,
            lon_deg: 8.0,
        }
    }

    #[test]
    fn the_slower_axis_sets_a_legs_time() {
        assert_eq!(leg_time_s(1000.0, 100.0, &S), 100.0);
        assert_eq!(leg_time_s(1000.0, 300.0, &S), 120.0);
        assert_eq!(leg_time_s(100.0, -30.0, &S), 20.0);
    }

    #[test]
    fn landing_slows_down_for_the_last_ten_metres() {
        assert_eq!(landing_time_s(40.0, &S), 30.0 / 1.5 + 10.0 / 0.5);
        assert_eq!(landing_time_s(4.0, &S), 8.0);
        assert_eq!(landing_time_s(-1.0, &S), 0.0);
    }

    #[test]
    fn a_whole_flight_adds_up() {
        let wps = [
            (1, p(0.0), 150.0),
            (3, p(1000.0), 200.0),
            (4, p(2000.0), 170.0),
        ];
        let f = flight_time(100.0, &wps, 2.0, FlightEnd::Land { terrain_m: 130.0 }, S);
        assert_eq!(f.takeoff_s, 20.0);
        assert_eq!(f.legs.len(), 2);
        assert!((f.legs[0].horizontal_m - 1000.0).abs() < 2.0, "{f:?}");
        assert!((f.horizontal_m - 2000.0).abs() < 4.0);
        assert_eq!((f.climb_m, f.descent_m), (50.0 + 50.0, 30.0 + 40.0));
        let legs: f64 = f.legs.iter().map(|l| l.time_s).sum();
        assert!((f.total_s - (20.0 + legs + 30.0 / 1.5 + 10.0 / 0.5)).abs() < 1e-9);
        assert_eq!(f.legs[1].elapsed_s, f.total_s - f.finish_s);
        assert!((f.legs[0].time_s - 102.0).abs() < 0.3, "{f:?}");
    }

    #[test]
    fn rtl_climbs_flies_home_and_lands() {
        let wps = [(1, p(0.0), 150.0), (2, p(1000.0), 150.0)];
        let end = FlightEnd::Rtl {
            home: p(0.0),
            terrain_m: 100.0,
            rtl_amsl_m: 200.0,
        };
        let f = flight_time(100.0, &wps, 0.0, end, S);
        assert_eq!(f.finish_climb_m, 50.0);
        assert!((f.finish_horizontal_m - 1000.0).abs() < 2.0);
        assert_eq!(f.finish_descent_m, 100.0);
        assert!(
            (f.finish_s - (20.0 + 100.0 + 90.0 / 1.5 + 20.0)).abs() < 0.3,
            "{f:?}"
        );
    }

    #[test]
    fn durations_read_as_minutes() {
        assert_eq!(format_duration(59.4), "59 s");
        assert_eq!(format_duration(1234.5), "20 min 35 s");
        assert_eq!(format_duration(3725.0), "1 h 02 min 05 s");
    }
}
