//! Who is on the other end: our identity as a ground station, and the vehicle picked from its
//! heartbeat.

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType, HEARTBEAT_DATA};
use num_traits::ToPrimitive;

use super::flight_state::FlightState;

/// Our MAVLink identity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// System id; 255 is the conventional ground station.
    pub system: u8,
    /// Component id; 190 is MAV_COMP_ID_MISSIONPLANNER.
    pub component: u8,
}

impl Default for Identity {
    fn default() -> Self {
        Identity {
            system: 255,
            component: 190,
        }
    }
}

/// MAV_COMP_ID_AUTOPILOT1: the component an autopilot speaks as (ArduPilot, PX4).
pub(crate) const AUTOPILOT_COMPONENT: u8 = 1;

/// Which vehicle to talk to. Only component `AUTOPILOT_COMPONENT` is taken for the vehicle
/// unless another is asked for: a gimbal, a camera or a companion computer of the same system
/// heartbeats too, and may be heard first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleSelect {
    /// The first autopilot whose heartbeat arrives.
    First,
    /// The autopilot with this system id.
    System(u8),
    /// This component (an autopilot that is not component 1) of this system, or of the first
    /// system heard.
    Component {
        /// The system id, or `None` for the first heard.
        system: Option<u8>,
        /// The component id.
        component: u8,
    },
}

impl VehicleSelect {
    /// The system asked for, if any.
    pub(crate) fn system(self) -> Option<u8> {
        match self {
            VehicleSelect::First => None,
            VehicleSelect::System(n) => Some(n),
            VehicleSelect::Component { system, .. } => system,
        }
    }

    /// The component taken for the vehicle.
    pub(crate) fn component(self) -> u8 {
        match self {
            VehicleSelect::Component { component, .. } => component,
            _ => AUTOPILOT_COMPONENT,
        }
    }

    /// The vehicle a heartbeat from `system`/`component` makes, if it is the one wanted: an
    /// autopilot's heartbeat ([`Vehicle::from_heartbeat`]) from the wanted component of the
    /// wanted system (for the first heard, any system but ours).
    pub(crate) fn pick(
        self,
        own_system: u8,
        system: u8,
        component: u8,
        hb: &HEARTBEAT_DATA,
    ) -> Option<Vehicle> {
        let system_ok = match self.system() {
            Some(n) => system == n,
            None => system != own_system,
        };
        if !system_ok || component != self.component() {
            return None;
        }
        Vehicle::from_heartbeat(system, component, hb)
    }
}

/// Whether a MAV_TYPE is a vehicle that flies, drives or swims a mission (not a ground station,
/// gimbal, camera, ADS-B receiver, antenna tracker, battery, radio or other peripheral). Types
/// unknown to the dialect are not vehicles.
fn is_vehicle_type(t: MavType) -> bool {
    use MavType::*;
    matches!(
        t,
        MAV_TYPE_GENERIC
            | MAV_TYPE_FIXED_WING
            | MAV_TYPE_QUADROTOR
            | MAV_TYPE_COAXIAL
            | MAV_TYPE_HELICOPTER
            | MAV_TYPE_AIRSHIP
            | MAV_TYPE_FREE_BALLOON
            | MAV_TYPE_ROCKET
            | MAV_TYPE_GROUND_ROVER
            | MAV_TYPE_SURFACE_BOAT
            | MAV_TYPE_SUBMARINE
            | MAV_TYPE_HEXAROTOR
            | MAV_TYPE_OCTOROTOR
            | MAV_TYPE_TRICOPTER
            | MAV_TYPE_FLAPPING_WING
            | MAV_TYPE_KITE
            | MAV_TYPE_VTOL_TAILSITTER_DUOROTOR
            | MAV_TYPE_VTOL_TAILSITTER_QUADROTOR
            | MAV_TYPE_VTOL_TILTROTOR
            | MAV_TYPE_VTOL_FIXEDROTOR
            | MAV_TYPE_VTOL_TAILSITTER
            | MAV_TYPE_VTOL_TILTWING
            | MAV_TYPE_VTOL_RESERVED5
            | MAV_TYPE_PARAFOIL
            | MAV_TYPE_DODECAROTOR
            | MAV_TYPE_DECAROTOR
            | MAV_TYPE_GENERIC_MULTIROTOR
            | MAV_TYPE_SPACECRAFT_ORBITER
            | MAV_TYPE_GROUND_QUADRUPED
            | MAV_TYPE_VTOL_GYRODYNE
    )
}

/// A vehicle, as its heartbeat describes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Vehicle {
    /// Its system id.
    pub system: u8,
    /// The component that sent the heartbeat (the autopilot, usually 1).
    pub component: u8,
    /// MAV_AUTOPILOT value (3 = ArduPilot, 12 = PX4).
    pub autopilot: u8,
    /// MAV_TYPE value (2 = quadrotor, 1 = fixed wing, ...).
    pub mav_type: u8,
    /// Armed state and flight mode from the same heartbeat.
    pub flight: FlightState,
}

impl Vehicle {
    /// The vehicle described by a heartbeat, if it is an autopilot's (not a ground station's,
    /// nor a peripheral's such as a gimbal, a camera or a companion computer: see
    /// `is_vehicle_type`).
    pub fn from_heartbeat(system: u8, component: u8, hb: &HEARTBEAT_DATA) -> Option<Vehicle> {
        if hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID || !is_vehicle_type(hb.mavtype) {
            return None;
        }
        Some(Vehicle {
            system,
            component,
            autopilot: hb.autopilot.to_u8().unwrap_or(0),
            mav_type: hb.mavtype.to_u8().unwrap_or(0),
            flight: FlightState::from_heartbeat(hb),
        })
    }

    /// Whether the autopilot is ArduPilot (MAV_AUTOPILOT_ARDUPILOTMEGA).
    pub fn is_ardupilot(&self) -> bool {
        self.autopilot == 3
    }

    /// Whether the autopilot is PX4 (MAV_AUTOPILOT_PX4).
    pub fn is_px4(&self) -> bool {
        self.autopilot == 12
    }

    /// A short description: "ArduPilot quadrotor (system 1, component 1)".
    pub fn describe(&self) -> String {
        let autopilot = match self.autopilot {
            3 => "ArduPilot".to_string(),
            12 => "PX4".to_string(),
            0 => "generic autopilot".to_string(),
            n => format!("autopilot {n}"),
        };
        let kind = match self.mav_type {
            1 => "fixed wing".to_string(),
            2 => "quadrotor".to_string(),
            10 => "ground rover".to_string(),
            13 => "hexarotor".to_string(),
            14 => "octorotor".to_string(),
            n => format!("type {n}"),
        };
        format!(
            "{autopilot} {kind} (system {}, component {})",
            self.system, self.component
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::testutil::heartbeat;

    const ARDUPILOT: MavAutopilot = MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;

    #[test]
    fn peripherals_are_never_the_vehicle() {
        for t in [
            MavType::MAV_TYPE_GIMBAL,
            MavType::MAV_TYPE_ADSB,
            MavType::MAV_TYPE_CAMERA,
            MavType::MAV_TYPE_GCS,
            MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            MavType::MAV_TYPE_ANTENNA_TRACKER,
            MavType::MAV_TYPE_BATTERY,
            MavType::MAV_TYPE_RADIO,
        ] {
            assert_eq!(
                Vehicle::from_heartbeat(1, 1, &heartbeat(ARDUPILOT, t, false, 0)),
                None,
                "{t:?}"
            );
        }
        let quad = heartbeat(ARDUPILOT, MavType::MAV_TYPE_QUADROTOR, false, 0);
        assert!(Vehicle::from_heartbeat(1, 1, &quad).is_some());
    }

    #[test]
    fn only_the_autopilot_component_is_picked_unless_another_is_asked_for() {
        let quad = heartbeat(ARDUPILOT, MavType::MAV_TYPE_QUADROTOR, false, 0);
        // A component of system 1 that is not its autopilot, claiming to be a quadrotor.
        assert_eq!(VehicleSelect::First.pick(255, 1, 154, &quad), None);
        assert_eq!(VehicleSelect::System(1).pick(255, 1, 154, &quad), None);
        assert_eq!(
            VehicleSelect::First
                .pick(255, 1, 1, &quad)
                .map(|v| v.component),
            Some(1)
        );
        let at_154 = VehicleSelect::Component {
            system: None,
            component: 154,
        };
        assert_eq!(
            at_154.pick(255, 1, 154, &quad).map(|v| v.component),
            Some(154)
        );
        assert_eq!(at_154.pick(255, 1, 1, &quad), None);
        let sys2 = VehicleSelect::Component {
            system: Some(2),
            component: 1,
        };
        assert_eq!(sys2.pick(255, 1, 1, &quad), None);
        assert!(sys2.pick(255, 2, 1, &quad).is_some());
        // Never ourselves, unless our own system id is asked for.
        assert_eq!(VehicleSelect::First.pick(1, 1, 1, &quad), None);
        assert!(VehicleSelect::System(1).pick(1, 1, 1, &quad).is_some());
    }
}
