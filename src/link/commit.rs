//! Taking a vehicle off its mission to a commit point, or braking where it is, as a sans-IO state
//! machine: the first step of an in-flight re-plan (`crate::link::replan`). ArduCopter goes to
//! GUIDED with a position target, or BRAKE; PX4 gets DO_REPOSITION (which switches it to Hold
//! and flies it to the point, acknowledged by COMMAND_ACK), or Hold where it is (PX4's Hold
//! brakes to its stopping point).
//!
//! GUIDED stops the mission (`ModeAuto::exit` calls `mission.stop()`), so nothing the re-plan
//! writes afterwards restarts a command. The mode is confirmed by its COMMAND_ACK and by a
//! HEARTBEAT in it; then the target goes as SET_POSITION_TARGET_GLOBAL_INT (absolute altitude),
//! twice, since MAVLink acknowledges no position target. Should both be lost, ArduCopter's
//! GUIDED holds at its stopping point, which lies on the same leg before the target: the way
//! checked for the target holds for it too. Should the vehicle have flown past the target while
//! the mode change was confirmed (commands lost on a lossy link), the target is not sent
//! ([`still_ahead`]): it would fly the vehicle back over a line nobody checked; the vehicle holds
//! at its stopping point instead, and the re-plan starts from there.

use std::collections::VecDeque;
use std::time::Instant;

use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMessage, MavResult, PositionTargetTypemask, COMMAND_INT_DATA,
    SET_POSITION_TARGET_GLOBAL_INT_DATA,
};
use mavlink::MavHeader;

use super::error::TransferError;
use super::flight_state::FlightState;
use super::inflight::{InFlightConfig, InFlightError, Step, StepRecord};
use super::machine::{Input, Machine, Peers, Progress};
use super::modes::{Autopilot, Mode};
use crate::geo::LatLon;

/// DO_REPOSITION's param2 bit MAV_DO_REPOSITION_FLAGS_CHANGE_MODE: switch to the mode that holds
/// at the point (PX4's Hold).
const REPOSITION_CHANGE_MODE: f32 = 1.0;

/// Where to go: a point (GUIDED, PX4's DO_REPOSITION) or nowhere (BRAKE, PX4's Hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Target {
    /// GUIDED to this position, metres AMSL.
    Point(LatLon, f64),
    /// BRAKE where the vehicle is.
    Brake,
}

/// Below this speed (m/s) a vehicle hovers: a target ahead of it on its leg is ahead whatever its
/// drift.
const HOVER_M_S: f64 = 0.5;

/// Whether `c` still lies ahead of a vehicle at `at` moving at `velocity_ne` (north, east, m/s):
/// in front of the line across its motion through it. A hovering vehicle (under [`HOVER_M_S`])
/// has everything ahead.
pub(crate) fn still_ahead(at: LatLon, velocity_ne: (f64, f64), c: LatLon) -> bool {
    let (north, east) = velocity_ne;
    if north.hypot(east) < HOVER_M_S {
        return true;
    }
    let d = crate::mission::fence::geometry::Projection::new(at).xy(c);
    d.x * east + d.y * north > 0.0
}

/// A commit step confirmed.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Committed {
    /// The step, with what confirmed it.
    pub(crate) step: StepRecord,
    /// The vehicle had flown past the target when the mode was confirmed: no target was sent,
    /// it holds at its stopping point (ArduCopter's GUIDED).
    pub(crate) passed: bool,
}

/// Goes to a commit point, or brakes (see the module documentation).
#[derive(Debug)]
pub(crate) struct GoTo {
    peers: Peers,
    autopilot: Autopilot,
    cfg: InFlightConfig,
    target: Target,
    tries: u32,
    resend_at: Instant,
    acked: bool,
    started: Instant,
    outbox: VecDeque<MavMessage>,
    /// The autopilot's last GLOBAL_POSITION_INT: position and (north, east) velocity, m/s.
    last_position: Option<(LatLon, (f64, f64))>,
    outcome: Option<Result<Committed, InFlightError>>,
}

impl GoTo {
    /// Starts: sends the mode command (PX4 and a point: DO_REPOSITION).
    pub(crate) fn new(
        peers: Peers,
        autopilot: Autopilot,
        cfg: InFlightConfig,
        target: Target,
        now: Instant,
    ) -> GoTo {
        let mut m = GoTo {
            peers,
            autopilot,
            cfg,
            target,
            tries: 1,
            resend_at: now + cfg.command_timeout,
            acked: false,
            started: now,
            outbox: VecDeque::new(),
            last_position: None,
            outcome: None,
        };
        m.send_command(0);
        m
    }

    fn step(&self) -> Step {
        match self.target {
            Target::Point(..) => Step::Commit,
            Target::Brake => Step::Brake,
        }
    }

    fn mode(&self) -> Mode {
        match self.target {
            Target::Point(..) => self.autopilot.hold(),
            Target::Brake => self.autopilot.brake(),
        }
    }

    /// PX4 goes to a point by DO_REPOSITION alone; everything else is a mode change.
    fn repositions(&self) -> Option<(LatLon, f64)> {
        match (self.autopilot, self.target) {
            (Autopilot::Px4, Target::Point(p, alt)) => Some((p, alt)),
            _ => None,
        }
    }

    fn command_name(&self) -> &'static str {
        match (self.autopilot, self.target) {
            (Autopilot::Px4, Target::Point(..)) => "DO_REPOSITION",
            (Autopilot::Px4, Target::Brake) => "DO_SET_MODE Hold",
            (Autopilot::ArduCopter, Target::Point(..)) => "DO_SET_MODE GUIDED",
            (Autopilot::ArduCopter, Target::Brake) => "DO_SET_MODE BRAKE",
        }
    }

    fn expected_ack(&self) -> MavCmd {
        match self.repositions() {
            Some(_) => MavCmd::MAV_CMD_DO_REPOSITION,
            None => MavCmd::MAV_CMD_DO_SET_MODE,
        }
    }

    fn send_command(&mut self, confirmation: u8) {
        let msg = match self.repositions() {
            Some((p, alt)) => reposition(self.peers, p, alt),
            None => self.mode().command(self.peers, confirmation),
        };
        self.outbox.push_back(msg);
    }

    fn finish(&mut self, r: Result<Committed, InFlightError>) {
        if self.outcome.is_none() {
            self.outcome = Some(r);
        }
    }

    fn on_heartbeat(&mut self, flight: FlightState, now: Instant) {
        if self.autopilot.mission().is(&flight) || self.outcome.is_some() {
            // Still in the mission until the command takes effect.
            return;
        }
        if !self.mode().is(&flight) {
            return self.finish(Err(InFlightError::ModeChanged {
                step: self.step(),
                mode: flight.mode(),
            }));
        }
        if !self.acked {
            return;
        }
        let took_s = now.saturating_duration_since(self.started).as_secs_f64();
        let mut passed = false;
        let note = match self.target {
            Target::Point(p, alt) if self.repositions().is_some() => format!(
                "DO_REPOSITION to ({:.7}, {:.7}) at {alt:.1} m AMSL acknowledged, Hold reported by \
                 HEARTBEAT",
                p.lat_deg, p.lon_deg
            ),
            Target::Point(p, _)
                if self
                    .last_position
                    .is_some_and(|(at, v)| !still_ahead(at, v, p)) =>
            {
                passed = true;
                format!(
                    "GUIDED acknowledged and reported by HEARTBEAT {took_s:.2} s after it was \
                     asked for, when the vehicle had flown past the commit point ({:.7}, {:.7}): \
                     no position target sent (it would fly back over a line not checked); the \
                     vehicle holds at its stopping point",
                    p.lat_deg, p.lon_deg
                )
            }
            Target::Point(p, alt) => {
                // Twice: a position target is never acknowledged.
                for _ in 0..2 {
                    self.outbox.push_back(position_target(self.peers, p, alt));
                }
                format!(
                    "GUIDED acknowledged and reported by HEARTBEAT; position target ({:.7}, {:.7}) at \
                     {alt:.1} m AMSL sent",
                    p.lat_deg, p.lon_deg
                )
            }
            Target::Brake => format!(
                "{} acknowledged and reported by HEARTBEAT",
                self.mode().name
            ),
        };
        tracing::info!(step = %self.step(), took_s, %note, "in-flight step confirmed");
        self.finish(Ok(Committed {
            step: StepRecord {
                step: self.step(),
                took_s,
                note,
            },
            passed,
        }));
    }
}

/// DO_REPOSITION to `p` at `alt_amsl_m` (COMMAND_INT, MAV_FRAME_GLOBAL: AMSL), at the default
/// speed and heading, switching to the mode that holds there.
fn reposition(peers: Peers, p: LatLon, alt_amsl_m: f64) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        target_system: peers.target_system,
        target_component: peers.target_component,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        param1: -1.0,
        param2: REPOSITION_CHANGE_MODE,
        param4: f32::NAN,
        x: (p.lat_deg * 1e7).round() as i32,
        y: (p.lon_deg * 1e7).round() as i32,
        z: alt_amsl_m as f32,
        ..Default::default()
    })
}

/// SET_POSITION_TARGET_GLOBAL_INT to `p` at `alt_amsl_m`, position only.
#[allow(deprecated)] // MAV_FRAME_GLOBAL_INT: what ArduPilot 4.x takes for an absolute altitude.
pub fn position_target(peers: Peers, p: LatLon, alt_amsl_m: f64) -> MavMessage {
    use PositionTargetTypemask as T;
    MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
        target_system: peers.target_system,
        target_component: peers.target_component,
        coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_INT,
        type_mask: T::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | T::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | T::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | T::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | T::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | T::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | T::POSITION_TARGET_TYPEMASK_YAW_IGNORE
            | T::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
        lat_int: (p.lat_deg * 1e7).round() as i32,
        lon_int: (p.lon_deg * 1e7).round() as i32,
        alt: alt_amsl_m as f32,
        ..Default::default()
    })
}

impl Machine for GoTo {
    type Output = Result<Committed, InFlightError>;

    fn handle(&mut self, input: Input<'_>, now: Instant) {
        match input {
            Input::Message(from, MavMessage::GLOBAL_POSITION_INT(g))
                if is_autopilot(&self.peers, from) =>
            {
                let at = LatLon {
                    lat_deg: f64::from(g.lat) * 1e-7,
                    lon_deg: f64::from(g.lon) * 1e-7,
                };
                let velocity = (f64::from(g.vx) / 100.0, f64::from(g.vy) / 100.0);
                self.last_position = Some((at, velocity));
            }
            Input::Message(from, MavMessage::HEARTBEAT(hb)) if is_autopilot(&self.peers, from) => {
                self.on_heartbeat(FlightState::from_heartbeat(hb), now)
            }
            Input::Message(from, MavMessage::COMMAND_ACK(a))
                if self
                    .peers
                    .is_for_us(from, a.target_system, a.target_component)
                    && a.command == self.expected_ack() =>
            {
                match a.result {
                    MavResult::MAV_RESULT_ACCEPTED => self.acked = true,
                    MavResult::MAV_RESULT_IN_PROGRESS => {}
                    result => self.finish(Err(InFlightError::Refused {
                        step: self.step(),
                        command: self.command_name(),
                        result,
                    })),
                }
            }
            Input::Tick if self.outcome.is_none() && now >= self.resend_at => {
                if self.tries >= self.cfg.command_tries {
                    let step = self.step();
                    return self.finish(Err(InFlightError::NotConfirmed {
                        step,
                        tries: self.tries,
                        waited_for: "COMMAND_ACK and a HEARTBEAT in the mode",
                    }));
                }
                let confirmation = u8::try_from(self.tries).unwrap_or(u8::MAX);
                self.tries += 1;
                self.resend_at = now + self.cfg.command_timeout;
                self.send_command(confirmation);
            }
            _ => {}
        }
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        // Finished once the outcome is set and the targets are sent.
        (self.outcome.is_none() || !self.outbox.is_empty()).then_some(self.resend_at)
    }

    fn poll_outcome(&mut self) -> Option<Result<Self::Output, TransferError>> {
        if !self.outbox.is_empty() {
            return None;
        }
        self.outcome.take().map(Ok)
    }

    fn progress(&self) -> Progress {
        Progress::default()
    }
}

fn is_autopilot(peers: &Peers, from: &MavHeader) -> bool {
    from.system_id == u32::from(peers.target_system) && from.component_id == peers.target_component
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType, COMMAND_ACK_DATA};

    use super::*;
    use crate::link::testutil::{heartbeat, peers};

    fn vehicle() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        }
    }

    const COPTER_AUTO: u32 = 3;
    const COPTER_GUIDED: u32 = 4;
    const AC: Autopilot = Autopilot::ArduCopter;

    fn hb(mode: u32) -> MavMessage {
        MavMessage::HEARTBEAT(heartbeat(
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            MavType::MAV_TYPE_QUADROTOR,
            true,
            mode,
        ))
    }

    fn px4_hb(mode: Mode) -> MavMessage {
        MavMessage::HEARTBEAT(heartbeat(
            MavAutopilot::MAV_AUTOPILOT_PX4,
            MavType::MAV_TYPE_QUADROTOR,
            true,
            mode.custom_mode,
        ))
    }

    fn ack(result: MavResult) -> MavMessage {
        ack_of(MavCmd::MAV_CMD_DO_SET_MODE, result)
    }

    fn ack_of(command: MavCmd, result: MavResult) -> MavMessage {
        let p = peers();
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
            target_system: p.own_system,
            target_component: p.own_component,
            ..Default::default()
        })
    }

    fn drain(m: &mut GoTo) -> Vec<MavMessage> {
        std::iter::from_fn(|| m.poll_transmit()).collect()
    }

    const C: LatLon = LatLon {
        lat_deg: 47.1,
        lon_deg: 8.2,
    };

    #[test]
    fn guided_is_confirmed_by_ack_and_heartbeat_before_the_target_goes() {
        let t0 = Instant::now();
        let mut m = GoTo::new(
            peers(),
            AC,
            InFlightConfig::default(),
            Target::Point(C, 512.5),
            t0,
        );
        let sent = drain(&mut m);
        assert!(matches!(&sent[..], [MavMessage::COMMAND_LONG(c)] if c.param2 == 4.0));
        // A heartbeat in GUIDED before the ACK is not enough; still AUTO is not a change.
        m.handle(Input::Message(&vehicle(), &hb(COPTER_AUTO)), t0);
        m.handle(Input::Message(&vehicle(), &hb(COPTER_GUIDED)), t0);
        assert!(drain(&mut m).is_empty() && m.poll_outcome().is_none());
        m.handle(
            Input::Message(&vehicle(), &ack(MavResult::MAV_RESULT_ACCEPTED)),
            t0,
        );
        m.handle(Input::Message(&vehicle(), &hb(COPTER_GUIDED)), t0);
        let targets = drain(&mut m);
        assert_eq!(targets.len(), 2);
        let MavMessage::SET_POSITION_TARGET_GLOBAL_INT(t) = &targets[0] else {
            panic!("{targets:?}")
        };
        assert_eq!(
            (t.lat_int, t.lon_int, t.alt),
            (471_000_000, 82_000_000, 512.5)
        );
        let done = m.poll_outcome().unwrap().unwrap().unwrap();
        assert_eq!(done.step.step, Step::Commit);
        assert!(!done.passed);
    }

    fn position(at: LatLon, north_m_s: f64, east_m_s: f64) -> MavMessage {
        MavMessage::GLOBAL_POSITION_INT(
            mavlink::dialects::ardupilotmega::GLOBAL_POSITION_INT_DATA {
                lat: (at.lat_deg * 1e7).round() as i32,
                lon: (at.lon_deg * 1e7).round() as i32,
                vx: (north_m_s * 100.0) as i16,
                vy: (east_m_s * 100.0) as i16,
                ..Default::default()
            },
        )
    }

    /// `m` metres north of C.
    fn north_of_c(m: f64) -> LatLon {
        LatLon {
            lat_deg: C.lat_deg + m / 111_200.0,
            lon_deg: C.lon_deg,
        }
    }

    #[test]
    fn a_commit_point_is_ahead_until_the_vehicle_reaches_it() {
        // Flying south at 8 m/s: C ahead while north of it, behind once past.
        assert!(still_ahead(north_of_c(0.1), (-8.0, 0.0), C));
        assert!(!still_ahead(north_of_c(-0.1), (-8.0, 0.0), C));
        // Flying north from the same place: behind.
        assert!(!still_ahead(north_of_c(0.1), (8.0, 0.0), C));
        // Abeam (east of it, flying south): not ahead.
        let abeam = LatLon {
            lat_deg: C.lat_deg,
            lon_deg: C.lon_deg + 1e-4,
        };
        assert!(!still_ahead(abeam, (-8.0, 0.0), C));
        // Hovering: ahead, just under the hover speed; judged by the motion at it.
        assert!(still_ahead(north_of_c(-3.0), (0.49, 0.0), C));
        assert!(!still_ahead(north_of_c(-3.0), (-0.5, 0.0), C));
    }

    /// A GoTo to C whose GUIDED is confirmed when the vehicle, flying south at 8 m/s, is
    /// `north_m` north of C; what it sent after the confirmation.
    fn guided_confirmed_at(north_m: f64) -> (GoTo, Vec<MavMessage>) {
        let t0 = Instant::now();
        let mut m = GoTo::new(
            peers(),
            AC,
            InFlightConfig::default(),
            Target::Point(C, 512.5),
            t0,
        );
        drain(&mut m);
        let at = position(north_of_c(north_m), -8.0, 0.0);
        m.handle(Input::Message(&vehicle(), &at), t0);
        m.handle(
            Input::Message(&vehicle(), &ack(MavResult::MAV_RESULT_ACCEPTED)),
            t0,
        );
        m.handle(Input::Message(&vehicle(), &hb(COPTER_GUIDED)), t0);
        let sent = drain(&mut m);
        (m, sent)
    }

    #[test]
    fn guided_confirmed_after_the_vehicle_passed_c_sends_no_target() {
        // 2 m past C when GUIDED takes effect.
        let (mut m, sent) = guided_confirmed_at(-2.0);
        assert!(sent.is_empty(), "no position target");
        let done = m.poll_outcome().unwrap().unwrap().unwrap();
        assert!(done.passed, "{}", done.step.note);
        assert!(done.step.note.contains("flown past"), "{}", done.step.note);

        // 2 m before it: the target goes.
        let (mut m, sent) = guided_confirmed_at(2.0);
        assert_eq!(sent.len(), 2);
        assert!(!m.poll_outcome().unwrap().unwrap().unwrap().passed);
    }

    #[test]
    fn px4_repositions_to_the_point_confirmed_by_its_ack_and_hold_and_brakes_in_hold() {
        let t0 = Instant::now();
        let px4 = Autopilot::Px4;
        let mut m = GoTo::new(
            peers(),
            px4,
            InFlightConfig::default(),
            Target::Point(C, 512.5),
            t0,
        );
        let sent = drain(&mut m);
        let [MavMessage::COMMAND_INT(c)] = &sent[..] else {
            panic!("{sent:?}")
        };
        assert_eq!(c.command, MavCmd::MAV_CMD_DO_REPOSITION);
        assert_eq!((c.x, c.y, c.z), (471_000_000, 82_000_000, 512.5));
        assert_eq!((c.param1, c.param2), (-1.0, 1.0));
        assert_eq!(c.frame, MavFrame::MAV_FRAME_GLOBAL);
        // Still in AUTO.MISSION is no change; a mode ACK is not the reposition's.
        m.handle(Input::Message(&vehicle(), &px4_hb(px4.mission())), t0);
        m.handle(
            Input::Message(&vehicle(), &ack(MavResult::MAV_RESULT_ACCEPTED)),
            t0,
        );
        m.handle(Input::Message(&vehicle(), &px4_hb(px4.hold())), t0);
        assert!(m.poll_outcome().is_none());
        m.handle(
            Input::Message(
                &vehicle(),
                &ack_of(
                    MavCmd::MAV_CMD_DO_REPOSITION,
                    MavResult::MAV_RESULT_ACCEPTED,
                ),
            ),
            t0,
        );
        m.handle(Input::Message(&vehicle(), &px4_hb(px4.hold())), t0);
        assert!(drain(&mut m).is_empty(), "no position target for PX4");
        let done = m.poll_outcome().unwrap().unwrap().unwrap();
        assert_eq!(done.step.step, Step::Commit);
        assert!(
            done.step.note.contains("DO_REPOSITION"),
            "{}",
            done.step.note
        );

        let mut m = GoTo::new(peers(), px4, InFlightConfig::default(), Target::Brake, t0);
        let sent = drain(&mut m);
        assert!(
            matches!(&sent[..], [MavMessage::COMMAND_LONG(c)] if (c.param2, c.param3) == (4.0, 3.0)),
            "{sent:?}"
        );
        m.handle(
            Input::Message(&vehicle(), &ack(MavResult::MAV_RESULT_ACCEPTED)),
            t0,
        );
        // Position mode (a pilot) ends it.
        m.handle(
            Input::Message(&vehicle(), &px4_hb(Mode::px4_position())),
            t0,
        );
        assert!(matches!(
            m.poll_outcome().unwrap().unwrap(),
            Err(InFlightError::ModeChanged { .. })
        ));
    }

    #[test]
    fn a_pilot_mode_or_a_refusal_or_silence_ends_it_with_the_reason() {
        let t0 = Instant::now();
        let mut m = GoTo::new(peers(), AC, InFlightConfig::default(), Target::Brake, t0);
        drain(&mut m);
        m.handle(Input::Message(&vehicle(), &hb(5)), t0);
        let e = m.poll_outcome().unwrap().unwrap().unwrap_err();
        assert!(
            matches!(
                e,
                InFlightError::ModeChanged {
                    step: Step::Brake,
                    ..
                }
            ),
            "{e}"
        );

        let mut m = GoTo::new(peers(), AC, InFlightConfig::default(), Target::Brake, t0);
        drain(&mut m);
        m.handle(
            Input::Message(&vehicle(), &ack(MavResult::MAV_RESULT_DENIED)),
            t0,
        );
        assert!(matches!(
            m.poll_outcome().unwrap().unwrap(),
            Err(InFlightError::Refused { .. })
        ));

        let cfg = InFlightConfig::default();
        let mut m = GoTo::new(peers(), AC, cfg, Target::Brake, t0);
        let mut now = t0;
        let mut sends = drain(&mut m).len();
        for _ in 0..10 {
            now += cfg.command_timeout + Duration::from_millis(1);
            m.handle(Input::Tick, now);
            sends += drain(&mut m).len();
            if let Some(r) = m.poll_outcome() {
                assert!(matches!(
                    r.unwrap(),
                    Err(InFlightError::NotConfirmed { .. })
                ));
                assert_eq!(sends as u32, cfg.command_tries);
                return;
            }
        }
        panic!("never gave up");
    }
}
