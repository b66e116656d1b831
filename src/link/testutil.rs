//! Shared fixtures for the link layer's unit tests.

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use mavlink::MavHeader;

use super::machine::Peers;
use crate::mission::{Command, Frame, MissionItem};

/// A ground station 255/190 talking to vehicle 1/1.
pub(super) fn peers() -> Peers {
    Peers {
        own_system: 255,
        own_component: 190,
        target_system: 1,
        target_component: 1,
    }
}

/// The header of a message from vehicle 1/1.
pub(crate) fn vehicle_header() -> MavHeader {
    MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    }
}

/// The header of a message from the ground station 255/190.
pub(crate) fn gcs_header() -> MavHeader {
    MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    }
}

/// A mission of `n` items: home, then waypoints north-east of it.
pub(super) fn mission(n: usize) -> Vec<MissionItem> {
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

/// A fence item (seq set by the caller's order) in MAV_FRAME_GLOBAL.
fn fence_item(seq: u16, command: u16, param1: f32, lat_deg: f64, lon_deg: f64) -> MissionItem {
    MissionItem {
        seq,
        frame: Frame::GLOBAL,
        command: Command(command),
        current: false,
        autocontinue: true,
        params: [param1, 0.0, 0.0, 0.0],
        lat_deg,
        lon_deg,
        alt_m: 0.0,
    }
}

/// A geofence as ArduPilot stores it: a 4-vertex inclusion polygon around (46.5, 8.25), a
/// 3-vertex exclusion polygon inside it, an exclusion circle of 30 m, and a return point.
pub(super) fn fence() -> Vec<MissionItem> {
    let (lat, lon) = (46.5, 8.25);
    let d = 0.01;
    let mut items = Vec::new();
    for (a, b) in [(-d, -d), (-d, d), (d, d), (d, -d)] {
        items.push(fence_item(0, 5001, 4.0, lat + a, lon + b));
    }
    for (a, b) in [(0.001, 0.001), (0.001, 0.003), (0.003, 0.002)] {
        items.push(fence_item(0, 5002, 3.0, lat + a, lon + b));
    }
    items.push(fence_item(0, 5004, 30.0, lat - 0.004, lon - 0.004));
    items.push(fence_item(0, 5000, 0.0, lat, lon));
    for (i, item) in items.iter_mut().enumerate() {
        item.seq = i as u16;
    }
    items
}

/// Two rally points 40 m and 55 m above home, in MAV_FRAME_GLOBAL_RELATIVE_ALT.
pub(super) fn rally() -> Vec<MissionItem> {
    [(46.502, 8.252, 40.0), (46.498, 8.247, 55.0)]
        .into_iter()
        .enumerate()
        .map(|(i, (lat_deg, lon_deg, alt_m))| MissionItem {
            seq: i as u16,
            frame: Frame::GLOBAL_RELATIVE_ALT,
            command: Command(5100),
            current: false,
            autocontinue: true,
            params: [0.0; 4],
            lat_deg,
            lon_deg,
            alt_m,
        })
        .collect()
}

/// `msg` with its `mission_type` set to `t` (for mission protocol messages).
pub(crate) fn typed(
    msg: mavlink::dialects::ardupilotmega::MavMessage,
    t: mavlink::dialects::ardupilotmega::MavMissionType,
) -> mavlink::dialects::ardupilotmega::MavMessage {
    use mavlink::dialects::ardupilotmega::MavMessage as M;
    match msg {
        M::MISSION_COUNT(mut m) => {
            m.mission_type = t;
            M::MISSION_COUNT(m)
        }
        M::MISSION_REQUEST_INT(mut m) => {
            m.mission_type = t;
            M::MISSION_REQUEST_INT(m)
        }
        #[allow(deprecated)]
        M::MISSION_REQUEST(mut m) => {
            m.mission_type = t;
            M::MISSION_REQUEST(m)
        }
        M::MISSION_ITEM_INT(mut m) => {
            m.mission_type = t;
            M::MISSION_ITEM_INT(m)
        }
        M::MISSION_ACK(mut m) => {
            m.mission_type = t;
            M::MISSION_ACK(m)
        }
        M::MISSION_REQUEST_LIST(mut m) => {
            m.mission_type = t;
            M::MISSION_REQUEST_LIST(m)
        }
        M::MISSION_CLEAR_ALL(mut m) => {
            m.mission_type = t;
            M::MISSION_CLEAR_ALL(m)
        }
        other => other,
    }
}

/// A HEARTBEAT of `autopilot`'s vehicle of type `t`, armed or not, in flight mode `custom_mode`
/// (`MAV_MODE_FLAG_CUSTOM_MODE_ENABLED` set).
pub(super) fn heartbeat(
    autopilot: MavAutopilot,
    t: MavType,
    armed: bool,
    custom_mode: u32,
) -> HEARTBEAT_DATA {
    let mut base_mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if armed {
        base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    HEARTBEAT_DATA {
        custom_mode,
        mavtype: t,
        autopilot,
        base_mode,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    }
}
