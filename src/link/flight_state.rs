//! What a vehicle's HEARTBEAT says about its flight: armed or not (`MAV_MODE_FLAG_SAFETY_ARMED`
//! in `base_mode`) and its flight mode (`custom_mode`, whose meaning depends on the firmware).
//! Pure: a heartbeat in, a [`FlightState`] out.
//!
//! Mode numbers: ArduPilot's `Mode::Number` enums (ArduCopter and ArduSub AUTO = 3, ArduPlane
//! and Rover AUTO = 10); PX4's `px4_custom_mode` union (`main_mode` in bits 16-23, `sub_mode` in
//! bits 24-31; main AUTO = 4, sub MISSION = 4). An unknown firmware or number is named by its
//! number and never counts as AUTO; the armed flag alone decides the interlock.

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavModeFlag, MavType, HEARTBEAT_DATA};

/// Which table `custom_mode` is read with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Firmware {
    /// ArduCopter (multirotors and helicopters).
    Copter,
    /// ArduPlane (fixed wing, VTOL).
    Plane,
    /// ArduRover (ground rovers and boats).
    Rover,
    /// ArduSub.
    Sub,
    /// PX4.
    Px4,
    /// Anything else: the mode is shown by number.
    #[default]
    Other,
}

/// A vehicle's armed state and flight mode, as its last HEARTBEAT reported them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlightState {
    /// `MAV_MODE_FLAG_SAFETY_ARMED`: the motors may run; the vehicle may be flying.
    pub armed: bool,
    /// The firmware family `custom_mode` belongs to.
    pub(crate) firmware: Firmware,
    /// The heartbeat's `custom_mode`.
    pub(crate) custom_mode: u32,
    /// Whether `MAV_MODE_FLAG_CUSTOM_MODE_ENABLED` was set (otherwise `custom_mode` means nothing).
    pub(crate) custom_mode_enabled: bool,
}

const COPTER: &[(u32, &str)] = &[
    (0, "STABILIZE"),
    (1, "ACRO"),
    (2, "ALT_HOLD"),
    (3, "AUTO"),
    (4, "GUIDED"),
    (5, "LOITER"),
    (6, "RTL"),
    (7, "CIRCLE"),
    (9, "LAND"),
    (11, "DRIFT"),
    (13, "SPORT"),
    (14, "FLIP"),
    (15, "AUTOTUNE"),
    (16, "POSHOLD"),
    (17, "BRAKE"),
    (18, "THROW"),
    (19, "AVOID_ADSB"),
    (20, "GUIDED_NOGPS"),
    (21, "SMART_RTL"),
    (22, "FLOWHOLD"),
    (23, "FOLLOW"),
    (24, "ZIGZAG"),
    (25, "SYSTEMID"),
    (26, "AUTOROTATE"),
    (27, "AUTO_RTL"),
];

const PLANE: &[(u32, &str)] = &[
    (0, "MANUAL"),
    (1, "CIRCLE"),
    (2, "STABILIZE"),
    (3, "TRAINING"),
    (4, "ACRO"),
    (5, "FBWA"),
    (6, "FBWB"),
    (7, "CRUISE"),
    (8, "AUTOTUNE"),
    (10, "AUTO"),
    (11, "RTL"),
    (12, "LOITER"),
    (13, "TAKEOFF"),
    (14, "AVOID_ADSB"),
    (15, "GUIDED"),
    (17, "QSTABILIZE"),
    (18, "QHOVER"),
    (19, "QLOITER"),
    (20, "QLAND"),
    (21, "QRTL"),
    (22, "QAUTOTUNE"),
    (23, "QACRO"),
    (24, "THERMAL"),
    (25, "LOITER_ALT_QLAND"),
];

const ROVER: &[(u32, &str)] = &[
    (0, "MANUAL"),
    (1, "ACRO"),
    (3, "STEERING"),
    (4, "HOLD"),
    (5, "LOITER"),
    (6, "FOLLOW"),
    (7, "SIMPLE"),
    (8, "DOCK"),
    (10, "AUTO"),
    (11, "RTL"),
    (12, "SMART_RTL"),
    (15, "GUIDED"),
    (16, "INITIALISING"),
];

const SUB: &[(u32, &str)] = &[
    (0, "STABILIZE"),
    (1, "ACRO"),
    (2, "ALT_HOLD"),
    (3, "AUTO"),
    (4, "GUIDED"),
    (7, "CIRCLE"),
    (9, "SURFACE"),
    (16, "POSHOLD"),
    (19, "MANUAL"),
];

const PX4_MAIN: &[(u32, &str)] = &[
    (1, "MANUAL"),
    (2, "ALTCTL"),
    (3, "POSCTL"),
    (4, "AUTO"),
    (5, "ACRO"),
    (6, "OFFBOARD"),
    (7, "STABILIZED"),
    (8, "RATTITUDE"),
];

const PX4_AUTO_SUB: &[(u32, &str)] = &[
    (1, "READY"),
    (2, "TAKEOFF"),
    (3, "LOITER"),
    (4, "MISSION"),
    (5, "RTL"),
    (6, "LAND"),
    (8, "FOLLOW_TARGET"),
    (9, "PRECLAND"),
    (10, "VTOL_TAKEOFF"),
];

/// PX4's main mode AUTO and its sub mode MISSION.
const PX4_AUTO: u32 = 4;
const PX4_MISSION: u32 = 4;

fn lookup(table: &[(u32, &'static str)], n: u32) -> Option<&'static str> {
    table.iter().find(|(k, _)| *k == n).map(|(_, name)| *name)
}

fn firmware_of(autopilot: MavAutopilot, mav_type: MavType) -> Firmware {
    use MavType::*;
    match autopilot {
        MavAutopilot::MAV_AUTOPILOT_PX4 => Firmware::Px4,
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => match mav_type {
            MAV_TYPE_FIXED_WING
            | MAV_TYPE_VTOL_TAILSITTER_DUOROTOR
            | MAV_TYPE_VTOL_TAILSITTER_QUADROTOR
            | MAV_TYPE_VTOL_TILTROTOR
            | MAV_TYPE_VTOL_FIXEDROTOR
            | MAV_TYPE_VTOL_TAILSITTER
            | MAV_TYPE_VTOL_TILTWING
            | MAV_TYPE_VTOL_RESERVED5 => Firmware::Plane,
            MAV_TYPE_GROUND_ROVER | MAV_TYPE_SURFACE_BOAT => Firmware::Rover,
            MAV_TYPE_SUBMARINE => Firmware::Sub,
            MAV_TYPE_QUADROTOR | MAV_TYPE_COAXIAL | MAV_TYPE_HELICOPTER | MAV_TYPE_HEXAROTOR
            | MAV_TYPE_OCTOROTOR | MAV_TYPE_TRICOPTER | MAV_TYPE_DODECAROTOR
            | MAV_TYPE_DECAROTOR => Firmware::Copter,
            _ => Firmware::Other,
        },
        _ => Firmware::Other,
    }
}

impl FlightState {
    /// The state a HEARTBEAT reports.
    pub(crate) fn from_heartbeat(hb: &HEARTBEAT_DATA) -> FlightState {
        FlightState {
            armed: hb
                .base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            firmware: firmware_of(hb.autopilot, hb.mavtype),
            custom_mode: hb.custom_mode,
            custom_mode_enabled: hb
                .base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
        }
    }

    /// PX4's main and sub mode.
    fn px4(&self) -> (u32, u32) {
        (
            (self.custom_mode >> 16) & 0xff,
            (self.custom_mode >> 24) & 0xff,
        )
    }

    /// The flight mode's name: "AUTO", "STABILIZE", "AUTO.MISSION" (PX4), or "mode 42" when the
    /// number is not one of the firmware's.
    pub fn mode(&self) -> String {
        if !self.custom_mode_enabled {
            return "no custom mode".into();
        }
        let named = match self.firmware {
            Firmware::Copter => lookup(COPTER, self.custom_mode).map(str::to_string),
            Firmware::Plane => lookup(PLANE, self.custom_mode).map(str::to_string),
            Firmware::Rover => lookup(ROVER, self.custom_mode).map(str::to_string),
            Firmware::Sub => lookup(SUB, self.custom_mode).map(str::to_string),
            Firmware::Px4 => {
                let (main, sub) = self.px4();
                lookup(PX4_MAIN, main).map(|m| match lookup(PX4_AUTO_SUB, sub) {
                    Some(s) if main == PX4_AUTO => format!("{m}.{s}"),
                    _ => m.to_string(),
                })
            }
            Firmware::Other => None,
        };
        named.unwrap_or_else(|| format!("mode {}", self.custom_mode))
    }

    /// Whether the vehicle is in its mission-flying mode (ArduPilot AUTO, PX4 AUTO.MISSION).
    pub(crate) fn in_auto(&self) -> bool {
        if !self.custom_mode_enabled {
            return false;
        }
        match self.firmware {
            Firmware::Copter | Firmware::Sub => self.custom_mode == 3,
            Firmware::Plane | Firmware::Rover => self.custom_mode == 10,
            Firmware::Px4 => self.px4() == (PX4_AUTO, PX4_MISSION),
            Firmware::Other => false,
        }
    }

    /// "armed, AUTO" / "disarmed, STABILIZE": for messages and logs.
    pub(crate) fn describe(&self) -> String {
        format!(
            "{}, {}",
            if self.armed { "armed" } else { "disarmed" },
            self.mode()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::link::testutil::heartbeat as hb;

    const AP: MavAutopilot = MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;

    #[test]
    fn ardupilot_modes_by_vehicle_type() {
        let s = FlightState::from_heartbeat(&hb(AP, MavType::MAV_TYPE_QUADROTOR, true, 3));
        assert!(s.armed && s.in_auto());
        assert_eq!(s.describe(), "armed, AUTO");
        let s = FlightState::from_heartbeat(&hb(AP, MavType::MAV_TYPE_QUADROTOR, false, 0));
        assert!(!s.armed && !s.in_auto());
        assert_eq!(s.mode(), "STABILIZE");
        // The same number means another mode on a plane: 3 is TRAINING, 10 is AUTO.
        let s = FlightState::from_heartbeat(&hb(AP, MavType::MAV_TYPE_FIXED_WING, true, 3));
        assert_eq!(s.mode(), "TRAINING");
        assert!(!s.in_auto());
        let s = FlightState::from_heartbeat(&hb(AP, MavType::MAV_TYPE_FIXED_WING, true, 10));
        assert!(s.in_auto());
        let s = FlightState::from_heartbeat(&hb(AP, MavType::MAV_TYPE_GROUND_ROVER, false, 10));
        assert_eq!(s.mode(), "AUTO");
        assert!(s.in_auto() && !s.armed);
        let s = FlightState::from_heartbeat(&hb(AP, MavType::MAV_TYPE_HEXAROTOR, true, 99));
        assert_eq!(s.mode(), "mode 99");
        assert!(!s.in_auto());
    }

    #[test]
    fn px4_main_and_sub_modes() {
        let px4 = MavAutopilot::MAV_AUTOPILOT_PX4;
        let mission = (4 << 16) | (4 << 24);
        let s = FlightState::from_heartbeat(&hb(px4, MavType::MAV_TYPE_QUADROTOR, true, mission));
        assert_eq!(s.mode(), "AUTO.MISSION");
        assert!(s.in_auto() && s.armed);
        let loiter = (4 << 16) | (3 << 24);
        let s = FlightState::from_heartbeat(&hb(px4, MavType::MAV_TYPE_QUADROTOR, true, loiter));
        assert_eq!(s.mode(), "AUTO.LOITER");
        assert!(!s.in_auto());
        let s = FlightState::from_heartbeat(&hb(px4, MavType::MAV_TYPE_QUADROTOR, false, 3 << 16));
        assert_eq!(s.mode(), "POSCTL");
    }

    #[test]
    fn the_armed_flag_is_read_without_a_custom_mode() {
        let mut h = hb(
            MavAutopilot::MAV_AUTOPILOT_GENERIC,
            MavType::MAV_TYPE_QUADROTOR,
            true,
            3,
        );
        h.base_mode = MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        let s = FlightState::from_heartbeat(&h);
        assert!(s.armed);
        assert!(!s.in_auto());
        assert_eq!(s.mode(), "no custom mode");
    }
}
