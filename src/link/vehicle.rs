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

/// Which vehicle to talk to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleSelect {
    /// The first autopilot whose heartbeat arrives.
    First,
    /// The autopilot with this system id.
    System(u8),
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
    /// The vehicle described by a heartbeat, if it is an autopilot (not a ground station, not a
    /// component without an autopilot such as a gimbal or a companion computer).
    pub fn from_heartbeat(system: u8, component: u8, hb: &HEARTBEAT_DATA) -> Option<Vehicle> {
        if hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
            || matches!(
                hb.mavtype,
                MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER
            )
        {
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
