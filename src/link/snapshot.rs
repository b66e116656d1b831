//! What a vehicle in flight says about itself, gathered from its messages (sans-IO): mode and
//! armed state, the item it flies, its position, whether that position is real.
//!
//! ArduPilot re-sends its last position with a fresh timestamp when it has lost its navigation,
//! so a position alone proves nothing: `Snapshot::fix` wants a recent GLOBAL_POSITION_INT
//! stream (two reports at most `MAX_POSITION_GAP` apart, the last at most `MAX_POSITION_AGE`
//! old), an EKF_STATUS_REPORT (PX4: ESTIMATOR_STATUS, the same flags) with attitude, horizontal
//! velocity and absolute horizontal position and not in constant-position mode, and a GPS_RAW_INT
//! with a 3-D fix or better.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{EkfStatusFlags, GpsFixType, MavMessage, MissionState};
use mavlink::MavHeader;

use super::flight_state::FlightState;
use super::machine::Peers;
use crate::geo::LatLon;

/// Longest gap between the last two position reports.
const MAX_POSITION_GAP: Duration = Duration::from_millis(500);
/// Oldest the last position report may be.
const MAX_POSITION_AGE: Duration = Duration::from_millis(600);

/// One position report and when it came.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Report {
    at: Instant,
    boot_ms: u32,
    position: LatLon,
    alt_amsl_m: f64,
    /// From GLOBAL_POSITION_INT vx/vy, m/s.
    speed_m_s: f64,
}

/// The vehicle's state as far as its messages told it.
#[derive(Debug, Clone, Default)]
pub(crate) struct Snapshot {
    flight: Option<FlightState>,
    current: Option<(u16, MissionState)>,
    last: Option<Report>,
    before: Option<Report>,
    ekf: Option<EkfStatusFlags>,
    gps: Option<GpsFixType>,
}

/// A usable fix of a vehicle flying its mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Armed state and mode.
    pub(crate) flight: FlightState,
    /// The item it flies (MISSION_CURRENT).
    pub(crate) current: u16,
    /// Where it is.
    pub position: LatLon,
    /// Its altitude, metres AMSL.
    pub(crate) alt_amsl_m: f64,
    /// Its ground speed, m/s: the larger of the reported velocity and the last two positions'.
    pub speed_m_s: f64,
}

/// Why there is no usable fix (yet).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub(crate) struct NoFix(pub String);

impl Snapshot {
    /// Takes in one message (others' messages are ignored).
    pub(crate) fn observe(
        &mut self,
        peers: &Peers,
        from: &MavHeader,
        msg: &MavMessage,
        now: Instant,
    ) {
        if from.system_id != u32::from(peers.target_system)
            || from.component_id != peers.target_component
        {
            return;
        }
        match msg {
            MavMessage::HEARTBEAT(hb) => self.flight = Some(FlightState::from_heartbeat(hb)),
            MavMessage::MISSION_CURRENT(c) => self.current = Some((c.seq, c.mission_state)),
            MavMessage::EKF_STATUS_REPORT(e) => self.ekf = Some(e.flags),
            // PX4's estimator report: the same flags, bit for bit.
            MavMessage::ESTIMATOR_STATUS(e) => {
                self.ekf = Some(EkfStatusFlags::from_bits_truncate(e.flags.bits()))
            }
            MavMessage::GPS_RAW_INT(g) => self.gps = Some(g.fix_type),
            MavMessage::GLOBAL_POSITION_INT(p) => {
                let r = Report {
                    at: now,
                    boot_ms: p.time_boot_ms,
                    position: LatLon {
                        lat_deg: f64::from(p.lat) * 1e-7,
                        lon_deg: f64::from(p.lon) * 1e-7,
                    },
                    alt_amsl_m: f64::from(p.alt) * 1e-3,
                    speed_m_s: f64::from(p.vx).hypot(f64::from(p.vy)) / 100.0,
                };
                self.before = self.last.replace(r);
            }
            _ => {}
        }
    }

    /// The fix, or why there is none (see the module documentation). `now` is the caller's clock.
    pub(crate) fn fix(&self, now: Instant) -> Result<Fix, NoFix> {
        self.fix_of(now, true)
    }

    /// [`Snapshot::fix`] of a vehicle held off its mission (ArduCopter in GUIDED reports its
    /// stopped mission as not started): everything but the mission running.
    pub(crate) fn fix_held(&self, now: Instant) -> Result<Fix, NoFix> {
        self.fix_of(now, false)
    }

    fn fix_of(&self, now: Instant, mission_running: bool) -> Result<Fix, NoFix> {
        let no = |s: &str| Err(NoFix(s.to_string()));
        let Some(flight) = self.flight else {
            return no("no HEARTBEAT from the vehicle");
        };
        let Some((current, state)) = self.current else {
            return no("no MISSION_CURRENT: which item the vehicle flies is unknown");
        };
        if mission_running
            && matches!(
                state,
                MissionState::MISSION_STATE_COMPLETE | MissionState::MISSION_STATE_NOT_STARTED
            )
        {
            return Err(NoFix(format!(
                "the mission is not running (MISSION_CURRENT says {state:?})"
            )));
        }
        let (Some(last), Some(before)) = (self.last, self.before) else {
            return no("fewer than two GLOBAL_POSITION_INT reports");
        };
        if now.saturating_duration_since(last.at) > MAX_POSITION_AGE {
            return Err(NoFix(format!(
                "the last position is {:.1} s old",
                now.saturating_duration_since(last.at).as_secs_f64()
            )));
        }
        let gap = last.at.saturating_duration_since(before.at);
        if gap > MAX_POSITION_GAP {
            return Err(NoFix(format!(
                "positions come {:.2} s apart, more than {:.1} s",
                gap.as_secs_f64(),
                MAX_POSITION_GAP.as_secs_f64()
            )));
        }
        let need = EkfStatusFlags::EKF_ATTITUDE
            | EkfStatusFlags::EKF_VELOCITY_HORIZ
            | EkfStatusFlags::EKF_POS_HORIZ_ABS;
        match self.ekf {
            None => {
                return no(
                    "no EKF_STATUS_REPORT or ESTIMATOR_STATUS: whether the position is real \
                     cannot be told",
                )
            }
            Some(f) if !f.contains(need) || f.contains(EkfStatusFlags::EKF_CONST_POS_MODE) => {
                return Err(NoFix(format!(
                    "the EKF does not report a usable position (flags {:#x})",
                    f.bits()
                )))
            }
            Some(_) => {}
        }
        match self.gps {
            None => return no("no GPS_RAW_INT: the GPS fix is unknown"),
            Some(
                GpsFixType::GPS_FIX_TYPE_3D_FIX
                | GpsFixType::GPS_FIX_TYPE_DGPS
                | GpsFixType::GPS_FIX_TYPE_RTK_FLOAT
                | GpsFixType::GPS_FIX_TYPE_RTK_FIXED,
            ) => {}
            Some(f) => return Err(NoFix(format!("the GPS has no 3-D fix ({f:?})"))),
        }
        let dt_s = f64::from(last.boot_ms.wrapping_sub(before.boot_ms)) / 1000.0;
        let moved = if dt_s > 0.0 && dt_s < 5.0 {
            crate::mission::fence::geometry::Projection::new(before.position)
                .xy(last.position)
                .dist(crate::mission::fence::geometry::Xy { x: 0.0, y: 0.0 })
                / dt_s
        } else {
            0.0
        };
        Ok(Fix {
            flight,
            current,
            position: last.position,
            alt_amsl_m: last.alt_amsl_m,
            speed_m_s: last.speed_m_s.max(moved),
        })
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavType, EKF_STATUS_REPORT_DATA, GLOBAL_POSITION_INT_DATA, GPS_RAW_INT_DATA,
        MISSION_CURRENT_DATA,
    };

    use super::*;
    use crate::link::testutil::{heartbeat, peers};

    fn from() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        }
    }

    fn pos(boot_ms: u32, lat: i32) -> MavMessage {
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: boot_ms,
            lat,
            lon: 80_000_000,
            alt: 512_000,
            vx: 300,
            vy: 400,
            ..Default::default()
        })
    }

    fn good(t0: Instant) -> Snapshot {
        let mut s = Snapshot::default();
        let p = peers();
        let f = from();
        for m in [
            MavMessage::HEARTBEAT(heartbeat(
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                MavType::MAV_TYPE_QUADROTOR,
                true,
                3,
            )),
            MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: 4,
                mission_state: MissionState::MISSION_STATE_ACTIVE,
                ..Default::default()
            }),
            MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
                flags: EkfStatusFlags::EKF_ATTITUDE
                    | EkfStatusFlags::EKF_VELOCITY_HORIZ
                    | EkfStatusFlags::EKF_POS_HORIZ_ABS,
                ..Default::default()
            }),
            MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                ..Default::default()
            }),
        ] {
            s.observe(&p, &f, &m, t0);
        }
        s.observe(&p, &f, &pos(1000, 470_000_000), t0);
        s.observe(&p, &f, &pos(1100, 470_000_000), t0 + MAX_POSITION_GAP);
        s
    }

    #[test]
    fn a_fresh_stream_with_ekf_and_gps_is_a_fix() {
        let t0 = Instant::now();
        let s = good(t0);
        let fix = s.fix(t0 + MAX_POSITION_GAP + MAX_POSITION_AGE).unwrap();
        assert_eq!(fix.current, 4);
        assert!((fix.speed_m_s - 5.0).abs() < 1e-9);
        assert!((fix.alt_amsl_m - 512.0).abs() < 1e-9);
        // A millisecond older and it is stale.
        let e = s
            .fix(t0 + MAX_POSITION_GAP + MAX_POSITION_AGE + Duration::from_millis(1))
            .unwrap_err();
        assert!(e.0.contains("old"), "{e}");
    }

    #[test]
    fn a_stopped_mission_is_no_fix_in_flight_but_a_fix_of_a_held_vehicle() {
        let t0 = Instant::now();
        let mut s = good(t0);
        s.observe(
            &peers(),
            &from(),
            &MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: 4,
                mission_state: MissionState::MISSION_STATE_NOT_STARTED,
                ..Default::default()
            }),
            t0,
        );
        let now = t0 + MAX_POSITION_GAP;
        assert!(s.fix(now).unwrap_err().0.contains("not running"));
        assert_eq!(s.fix_held(now).unwrap().current, 4);
        // ESTIMATOR_STATUS (PX4) stands for EKF_STATUS_REPORT: a bad one is no fix either.
        s.observe(
            &peers(),
            &from(),
            &MavMessage::ESTIMATOR_STATUS(
                mavlink::dialects::ardupilotmega::ESTIMATOR_STATUS_DATA {
                    flags:
                        mavlink::dialects::ardupilotmega::EstimatorStatusFlags::ESTIMATOR_ATTITUDE,
                    ..Default::default()
                },
            ),
            t0,
        );
        assert!(s.fix_held(now).unwrap_err().0.contains("EKF"));
    }

    #[test]
    fn sparse_positions_a_bad_ekf_or_no_gps_fix_are_no_fix() {
        let t0 = Instant::now();
        let (p, f) = (peers(), from());
        let mut s = good(t0);
        s.observe(
            &p,
            &f,
            &pos(1200, 470_000_000),
            t0 + MAX_POSITION_GAP * 2 + Duration::from_millis(1),
        );
        assert!(s
            .fix(t0 + MAX_POSITION_GAP * 2)
            .unwrap_err()
            .0
            .contains("apart"));

        let mut s = good(t0);
        s.observe(
            &p,
            &f,
            &MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
                flags: EkfStatusFlags::EKF_ATTITUDE
                    | EkfStatusFlags::EKF_VELOCITY_HORIZ
                    | EkfStatusFlags::EKF_POS_HORIZ_ABS
                    | EkfStatusFlags::EKF_CONST_POS_MODE,
                ..Default::default()
            }),
            t0,
        );
        assert!(s.fix(t0 + MAX_POSITION_GAP).unwrap_err().0.contains("EKF"));

        let mut s = good(t0);
        s.observe(
            &p,
            &f,
            &MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                fix_type: GpsFixType::GPS_FIX_TYPE_2D_FIX,
                ..Default::default()
            }),
            t0,
        );
        assert!(s.fix(t0 + MAX_POSITION_GAP).unwrap_err().0.contains("3-D"));
    }

    #[test]
    fn speed_is_the_larger_of_reported_and_moved() {
        let t0 = Instant::now();
        let (p, f) = (peers(), from());
        let mut s = good(t0);
        // 1e-5° of latitude (1.11 m) in 0.1 s: 11.1 m/s, more than the 5 m/s reported.
        s.observe(&p, &f, &pos(1200, 470_000_100), t0 + MAX_POSITION_GAP * 2);
        let fix = s.fix(t0 + MAX_POSITION_GAP * 2).unwrap();
        assert!((fix.speed_m_s - 11.13).abs() < 0.01, "{}", fix.speed_m_s);
    }
}
