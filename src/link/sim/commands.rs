//! Commands and mission-current requests of the simulated vehicle, answered as ArduPilot answers
//! them: every COMMAND_LONG gets a COMMAND_ACK (ACCEPTED, DENIED or UNSUPPORTED, never silence),
//! REQUEST_MESSAGE and REQUEST_AUTOPILOT_CAPABILITIES get AUTOPILOT_VERSION with the
//! capabilities the sim really has, and MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT get
//! MISSION_CURRENT. The flight commands (MISSION_START, arming, DO_SET_MODE) belong to the
//! [`super::fly::Flyer`] when the vehicle flies; without one they are UNSUPPORTED.

use mavlink::dialects::ardupilotmega::{
    MavCmd, MavMessage, MavProtocolCapability, MavResult, MissionState, AUTOPILOT_VERSION_DATA,
    COMMAND_ACK_DATA, MISSION_CURRENT_DATA,
};
use mavlink::MavHeader;

use super::personality::Personality;
use super::vehicle::{Component, Ctx};

/// The message ids REQUEST_MESSAGE can ask for.
const HEARTBEAT_ID: f32 = 0.0;
const AUTOPILOT_VERSION_ID: f32 = 148.0;
const MISSION_CURRENT_ID: f32 = 42.0;

/// What the sim can do, for AUTOPILOT_VERSION: mission items as floats and integers, MAVLink 2,
/// fences and rally points. Not COMMAND_INT or FTP, which it does not serve (its few parameters are
/// served as plain floats, see [`super::params`]).
fn capabilities() -> MavProtocolCapability {
    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
}

/// Queues the COMMAND_ACK of `command` for its sender `from`.
pub(super) fn command_ack(ctx: &mut Ctx<'_>, from: &MavHeader, command: MavCmd, result: MavResult) {
    ctx.send(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        target_system: u8::try_from(from.system_id).unwrap_or(0),
        target_component: from.component_id,
        ..Default::default()
    }));
}

/// The command component.
#[derive(Debug)]
pub(super) struct Commands {
    /// Whether a flight component answers the flight commands.
    flies: bool,
    /// A REQUEST_MESSAGE for HEARTBEAT arrived: the vehicle sends one now.
    heartbeat_wanted: bool,
    /// The autopilot it answers as (its AUTOPILOT_VERSION).
    personality: Personality,
}

impl Commands {
    /// Answers every command; the flight commands only if `flies` is false (UNSUPPORTED then).
    pub(super) fn new(flies: bool) -> Commands {
        Commands {
            flies,
            heartbeat_wanted: false,
            personality: Personality::Ardupilot,
        }
    }

    /// The same, reporting the version and capabilities of `personality`.
    pub(crate) fn answering_as(self, personality: Personality) -> Commands {
        Commands {
            personality,
            ..self
        }
    }

    /// Whether a heartbeat was asked for since the last call.
    pub(crate) fn take_heartbeat_request(&mut self) -> bool {
        std::mem::take(&mut self.heartbeat_wanted)
    }

    fn autopilot_version(&self, ctx: &mut Ctx<'_>) {
        let (capabilities, flight_sw_version) = match self.personality {
            // 4.7.0 official, as the SITL it imitates (major.minor.patch.type).
            Personality::Ardupilot => (capabilities(), (4 << 24) | (7 << 16) | 0xff),
            // PX4 SIH's own: 1.8.0 beta (the fork's tag), parameters bytewise.
            Personality::Px4 => (
                capabilities()
                    | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
                (1 << 24) | (8 << 16) | 0x80,
            ),
        };
        ctx.send(MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
            capabilities,
            flight_sw_version,
            uid: u64::from(ctx.system),
            ..Default::default()
        }));
    }

    fn mission_current(&self, ctx: &mut Ctx<'_>) {
        // ArduPilot's total leaves home out; PX4 keeps none.
        let home = usize::from(self.personality == Personality::Ardupilot);
        let total = ctx.store.len().saturating_sub(home);
        ctx.send(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: ctx.store.current().unwrap_or(0),
            total: u16::try_from(total).unwrap_or(u16::MAX),
            mission_state: if total == 0 {
                MissionState::MISSION_STATE_NO_MISSION
            } else {
                MissionState::MISSION_STATE_NOT_STARTED
            },
            ..Default::default()
        }));
    }

    #[allow(deprecated)] // REQUEST_AUTOPILOT_CAPABILITIES is superseded, but still sent.
    fn on_command(
        &mut self,
        ctx: &mut Ctx<'_>,
        from: &MavHeader,
        command: MavCmd,
        params: [f32; 2],
    ) {
        use MavCmd::*;
        let result = match command {
            MAV_CMD_MISSION_START | MAV_CMD_COMPONENT_ARM_DISARM | MAV_CMD_DO_SET_MODE
                if self.flies =>
            {
                return;
            }
            MAV_CMD_REQUEST_MESSAGE => {
                // ArduPilot acknowledges first and sends the message after
                // (GCS_MAVLINK::handle_command_request_message queues it); seen on SITL by
                // tests/sitl_sim_diff.rs.
                let id = params[0];
                let known = [AUTOPILOT_VERSION_ID, HEARTBEAT_ID, MISSION_CURRENT_ID].contains(&id);
                let result = if known {
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    MavResult::MAV_RESULT_UNSUPPORTED
                };
                command_ack(ctx, from, command, result);
                if id == AUTOPILOT_VERSION_ID {
                    self.autopilot_version(ctx);
                } else if id == HEARTBEAT_ID {
                    self.heartbeat_wanted = true;
                } else if id == MISSION_CURRENT_ID {
                    self.mission_current(ctx);
                }
                return;
            }
            // A flying sim streams its position and status at its own fixed period
            // (`FlyConfig::report_period`): the interval is acknowledged as ArduPilot does for
            // a message it sends, not honoured.
            MAV_CMD_SET_MESSAGE_INTERVAL if self.flies => MavResult::MAV_RESULT_ACCEPTED,
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                if params[0] == 1.0 {
                    self.autopilot_version(ctx);
                }
                MavResult::MAV_RESULT_ACCEPTED
            }
            MAV_CMD_DO_SET_MISSION_CURRENT => {
                let seq = params[0];
                let ok = seq.is_finite()
                    && seq >= 0.0
                    && seq <= f32::from(u16::MAX)
                    && ctx.store.set_current(seq as u16);
                if ok {
                    self.mission_current(ctx);
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    MavResult::MAV_RESULT_DENIED
                }
            }
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        };
        command_ack(ctx, from, command, result);
    }
}

impl Component for Commands {
    // MISSION_SET_CURRENT is deprecated in favour of DO_SET_MISSION_CURRENT, but ArduPilot and
    // ground stations still use it.
    #[allow(deprecated)]
    fn handle(&mut self, ctx: &mut Ctx<'_>, from: &MavHeader, msg: &MavMessage) {
        let (system, component) = (ctx.system, ctx.component);
        let ours = |ts: u8, tc: u8| (ts == 0 || ts == system) && (tc == 0 || tc == component);
        match msg {
            MavMessage::COMMAND_LONG(c) if ours(c.target_system, c.target_component) => {
                self.on_command(ctx, from, c.command, [c.param1, c.param2])
            }
            MavMessage::MISSION_SET_CURRENT(m) if ours(m.target_system, m.target_component) => {
                // ArduPilot answers with MISSION_CURRENT, the current item unchanged when the
                // seq does not exist.
                ctx.store.set_current(m.seq);
                self.mission_current(ctx);
            }
            _ => {}
        }
    }

    fn tick(&mut self, _ctx: &mut Ctx<'_>) {}

    fn deadline(&self) -> Option<std::time::Instant> {
        None
    }
}

#[cfg(test)]
#[allow(deprecated)] // MISSION_SET_CURRENT is probed on purpose.
mod tests {
    use std::time::{Duration, Instant};

    use mavlink::dialects::ardupilotmega::{COMMAND_LONG_DATA, MISSION_SET_CURRENT_DATA};

    use super::*;
    use crate::link::sim::{SimVehicle, VehicleConfig};
    use crate::link::testutil::gcs_header;

    fn command(command: MavCmd, param1: f32) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1,
            command,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    }

    fn answers(v: &mut SimVehicle, msg: MavMessage, now: Instant) -> Vec<MavMessage> {
        v.handle(&gcs_header(), &msg, now);
        std::iter::from_fn(|| v.poll_transmit())
            .filter(|m| !matches!(m, MavMessage::HEARTBEAT(_)))
            .collect()
    }

    fn result_of(out: &[MavMessage]) -> Option<MavResult> {
        out.iter().find_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
    }

    #[test]
    #[allow(deprecated)]
    fn every_command_is_answered_and_autopilot_version_is_honest() {
        let t0 = Instant::now();
        let mut v = SimVehicle::new(VehicleConfig::default(), t0);
        let out = answers(&mut v, command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0), t0);
        assert_eq!(result_of(&out), Some(MavResult::MAV_RESULT_ACCEPTED));
        let version = out
            .iter()
            .find_map(|m| match m {
                MavMessage::AUTOPILOT_VERSION(a) => Some(a.capabilities),
                _ => None,
            })
            .expect("AUTOPILOT_VERSION");
        assert!(version.contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT));
        assert!(!version.contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT));
        let out = answers(
            &mut v,
            command(MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1.0),
            t0,
        );
        assert!(out
            .iter()
            .any(|m| matches!(m, MavMessage::AUTOPILOT_VERSION(_))));
        assert_eq!(result_of(&out), Some(MavResult::MAV_RESULT_ACCEPTED));
        // Unknown commands, and flight commands on a vehicle that does not fly.
        for c in [MavCmd::MAV_CMD_DO_SET_SERVO, MavCmd::MAV_CMD_MISSION_START] {
            let out = answers(&mut v, command(c, 0.0), t0);
            assert_eq!(
                result_of(&out),
                Some(MavResult::MAV_RESULT_UNSUPPORTED),
                "{c:?}"
            );
        }
        // A heartbeat on request.
        v.handle(
            &gcs_header(),
            &command(MavCmd::MAV_CMD_REQUEST_MESSAGE, 0.0),
            t0,
        );
        let out: Vec<_> = std::iter::from_fn(|| v.poll_transmit()).collect();
        assert!(out.iter().any(|m| matches!(m, MavMessage::HEARTBEAT(_))));
    }

    #[test]
    #[allow(deprecated)]
    fn set_current_is_answered_with_mission_current() {
        let t0 = Instant::now();
        let mut v = SimVehicle::new(VehicleConfig::default(), t0);
        let set = |seq| {
            MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
            })
        };
        // Only home: seq 3 does not exist, the answer still comes.
        let out = answers(&mut v, set(3), t0);
        assert!(matches!(&out[..], [MavMessage::MISSION_CURRENT(c)] if c.seq == 0));
        let out = answers(&mut v, set(0), t0);
        assert!(matches!(&out[..], [MavMessage::MISSION_CURRENT(c)] if c.seq == 0));
        let out = answers(
            &mut v,
            command(MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT, 5.0),
            t0,
        );
        assert_eq!(result_of(&out), Some(MavResult::MAV_RESULT_DENIED));
        let out = answers(
            &mut v,
            command(MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT, 0.0),
            t0,
        );
        assert_eq!(result_of(&out), Some(MavResult::MAV_RESULT_ACCEPTED));
        assert!(out
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_CURRENT(_))));
        let _ = Duration::ZERO;
    }
}
