//! The flight modes the in-flight sequences command, per autopilot, as DO_SET_MODE sets them and
//! HEARTBEAT reports them: where ArduCopter holds in GUIDED, stops in BRAKE and flies its mission
//! in AUTO, PX4 holds and stops in Hold (AUTO.LOITER) and flies its mission in AUTO.MISSION.
//!
//! ArduPilot's DO_SET_MODE takes the mode number in param2; PX4's takes `main_mode` in param2 and
//! `sub_mode` in param3 and reports them as `custom_mode` bits 16-23 and 24-31 (`px4_custom_mode`).
//! PX4 has no home item at seq 0: its mission seqs are ours less one.

use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage, COMMAND_LONG_DATA};

use super::flight_state::{Firmware, FlightState};
use super::machine::Peers;

/// DO_SET_MODE's param1: `custom_mode` applies (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED).
const CUSTOM_MODE_ENABLED: f32 = 1.0;
/// PX4's main mode AUTO and its sub modes LOITER (Hold) and MISSION.
const PX4_AUTO: u32 = 4;
const PX4_LOITER: u32 = 3;
const PX4_MISSION: u32 = 4;

/// A flight mode: the HEARTBEAT's `custom_mode`, and how DO_SET_MODE asks for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Mode {
    /// The HEARTBEAT's `custom_mode` in this mode.
    pub(crate) custom_mode: u32,
    /// DO_SET_MODE's param2 and param3.
    params: (f32, f32),
    /// The mode's name, for records.
    pub(crate) name: &'static str,
}

impl Mode {
    const fn ardupilot(number: u32, name: &'static str) -> Mode {
        Mode {
            custom_mode: number,
            params: (number as f32, 0.0),
            name,
        }
    }

    const fn px4(main: u32, sub: u32, name: &'static str) -> Mode {
        Mode {
            custom_mode: (main << 16) | (sub << 24),
            params: (main as f32, sub as f32),
            name,
        }
    }

    /// PX4's Position mode (a pilot's), for tests.
    #[cfg(test)]
    pub(crate) const fn px4_position() -> Mode {
        Mode::px4(3, 0, "POSCTL")
    }

    /// DO_SET_MODE to this mode, as COMMAND_LONG with `confirmation` (0 the first time).
    pub(crate) fn command(self, peers: Peers, confirmation: u8) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: peers.target_system,
            target_component: peers.target_component,
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            confirmation,
            param1: CUSTOM_MODE_ENABLED,
            param2: self.params.0,
            param3: self.params.1,
            ..Default::default()
        })
    }

    /// Whether a HEARTBEAT reports this mode.
    pub(crate) fn is(self, flight: &FlightState) -> bool {
        flight.custom_mode == self.custom_mode
    }
}

/// An autopilot the in-flight sequences know how to take off its mission and back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autopilot {
    /// ArduCopter: GUIDED, BRAKE, AUTO; home at seq 0.
    ArduCopter,
    /// PX4 (multicopter): Hold for both holding and stopping, AUTO.MISSION; no home item.
    Px4,
}

impl Autopilot {
    /// The autopilot of a HEARTBEAT, if it is one of these.
    pub(crate) fn of(flight: &FlightState) -> Option<Autopilot> {
        match flight.firmware {
            Firmware::Copter => Some(Autopilot::ArduCopter),
            Firmware::Px4 => Some(Autopilot::Px4),
            _ => None,
        }
    }

    /// Where the vehicle holds off its mission, at a point it is sent to or where it stops:
    /// ArduCopter's GUIDED, PX4's Hold.
    pub(crate) fn hold(self) -> Mode {
        match self {
            Autopilot::ArduCopter => Mode::ardupilot(4, "GUIDED"),
            Autopilot::Px4 => Mode::px4(PX4_AUTO, PX4_LOITER, "Hold"),
        }
    }

    /// Where the vehicle stops as fast as it can: ArduCopter's BRAKE, PX4's Hold (which brakes to
    /// its stopping point).
    pub(crate) fn brake(self) -> Mode {
        match self {
            Autopilot::ArduCopter => Mode::ardupilot(17, "BRAKE"),
            Autopilot::Px4 => self.hold(),
        }
    }

    /// Where the vehicle flies its mission: ArduCopter's AUTO, PX4's AUTO.MISSION.
    pub(crate) fn mission(self) -> Mode {
        match self {
            Autopilot::ArduCopter => Mode::ardupilot(3, "AUTO"),
            Autopilot::Px4 => Mode::px4(PX4_AUTO, PX4_MISSION, "AUTO.MISSION"),
        }
    }

    /// The hold mode's name ("GUIDED", "Hold").
    pub fn hold_name(self) -> &'static str {
        self.hold().name
    }

    /// The mission mode's name ("AUTO", "AUTO.MISSION").
    pub fn mission_name(self) -> &'static str {
        self.mission().name
    }

    /// Ours less the vehicle's mission seq: 1 for PX4 (no home item), 0 for ArduCopter.
    pub(crate) fn seq_offset(self) -> u16 {
        match self {
            Autopilot::ArduCopter => 0,
            Autopilot::Px4 => 1,
        }
    }
}

impl std::fmt::Display for Autopilot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Autopilot::ArduCopter => "ArduCopter",
            Autopilot::Px4 => "PX4",
        })
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    };

    use super::*;

    fn flight(autopilot: MavAutopilot, custom_mode: u32) -> FlightState {
        FlightState::from_heartbeat(&HEARTBEAT_DATA {
            custom_mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot,
            base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    #[test]
    fn px4_modes_are_its_main_and_sub_modes_and_name_as_heartbeats_do() {
        let px4 = Autopilot::Px4;
        assert_eq!(px4.hold().custom_mode, (4 << 16) | (3 << 24));
        assert_eq!(px4.mission().custom_mode, (4 << 16) | (4 << 24));
        let f = flight(MavAutopilot::MAV_AUTOPILOT_PX4, px4.mission().custom_mode);
        assert!(f.in_auto() && px4.mission().is(&f) && !px4.hold().is(&f));
        assert_eq!(f.mode(), "AUTO.MISSION");
        let f = flight(MavAutopilot::MAV_AUTOPILOT_PX4, px4.hold().custom_mode);
        assert_eq!(f.mode(), "AUTO.LOITER");
        let MavMessage::COMMAND_LONG(c) = px4.hold().command(crate::link::testutil::peers(), 0)
        else {
            panic!()
        };
        assert_eq!((c.param1, c.param2, c.param3), (1.0, 4.0, 3.0));
        assert_eq!(Autopilot::of(&f), Some(Autopilot::Px4));
        assert_eq!(px4.seq_offset(), 1);
    }

    #[test]
    fn ardupilot_modes_are_its_mode_numbers() {
        let ac = Autopilot::ArduCopter;
        assert_eq!(
            (
                ac.hold().custom_mode,
                ac.brake().custom_mode,
                ac.mission().custom_mode
            ),
            (4, 17, 3)
        );
        let f = flight(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA, 3);
        assert!(f.in_auto() && ac.mission().is(&f));
        let MavMessage::COMMAND_LONG(c) = ac.brake().command(crate::link::testutil::peers(), 2)
        else {
            panic!()
        };
        assert_eq!(
            (c.param1, c.param2, c.param3, c.confirmation),
            (1.0, 17.0, 0.0, 2)
        );
        assert_eq!(ac.seq_offset(), 0);
        assert_eq!(
            Autopilot::of(&flight(MavAutopilot::MAV_AUTOPILOT_GENERIC, 3)),
            None
        );
    }
}
