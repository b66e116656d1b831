//! Shared fixtures for the link layer's unit tests.

use mavlink::MavHeader;

use super::machine::Peers;
use crate::mission::{Command, Frame, MissionItem};

/// A ground station 255/190 talking to vehicle 1/1.
pub fn peers() -> Peers {
    Peers {
        own_system: 255,
        own_component: 190,
        target_system: 1,
        target_component: 1,
    }
}

/// The header of a message from vehicle 1/1.
pub fn vehicle_header() -> MavHeader {
    MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    }
}

/// The header of a message from the ground station 255/190.
pub fn gcs_header() -> MavHeader {
    MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    }
}

/// A mission of `n` items: home, then waypoints north-east of it.
pub fn mission(n: usize) -> Vec<MissionItem> {
    (0..n)
        .map(|i| MissionItem {
            seq: i as u16,
            frame: if i == 0 {
                Frame::GLOBAL
            } else {
                Frame::GLOBAL_RELATIVE_ALT
            },
            command: Command::NAV_WAYPOINT,
            current: i == 0,
            autocontinue: true,
            params: [0.0, 2.0, 0.0, f32::NAN],
            lat_deg: 46.5 + i as f64 * 1.0e-4,
            lon_deg: 8.25 + i as f64 * 2.0e-4,
            alt_m: 50.0 + i as f32 * 0.5,
        })
        .collect()
}
