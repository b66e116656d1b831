//! Conversions between our [`MissionItem`] and the ardupilotmega dialect's mission messages, and
//! readable names for `MAV_MISSION_RESULT` codes.
//!
//! Positions travel as degrees × 10⁷ in `x`/`y` for every command except the four that ArduPilot
//! passes through raw (`DO_DIGICAM_CONFIGURE`, `DO_DIGICAM_CONTROL`, `DO_GIMBAL_MANAGER_PITCHYAW`,
//! `NAV_ATTITUDE_TIME`), which is also what MAVProxy does when it turns a WPL file into
//! `MISSION_ITEM_INT`s; so a mission survives upload → download unchanged.

// MISSION_ITEM is deprecated, but vehicles may still answer with it.
#[allow(deprecated)]
use mavlink::dialects::ardupilotmega::MISSION_ITEM_DATA;
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMessage, MavMissionResult, MavMissionType, MISSION_ITEM_INT_DATA,
};
use num_traits::{FromPrimitive, ToPrimitive};

use crate::mission::{Command, Frame, MissionItem};

/// Why an item cannot be put on the wire.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// The command number is not in the ardupilotmega dialect, so the `mavlink` crate cannot
    /// encode it.
    #[error("item {seq}: command {command} is not a MAV_CMD of the ardupilotmega dialect")]
    UnknownCommand {
        /// The item.
        seq: u16,
        /// The command number.
        command: u16,
    },
    /// The frame number is not a MAV_FRAME.
    #[error("item {seq}: frame {frame} is not a MAV_FRAME")]
    UnknownFrame {
        /// The item.
        seq: u16,
        /// The frame number.
        frame: u8,
    },
    /// A coordinate is NaN/infinite or does not fit MAVLink's 32-bit integer field.
    #[error("item {seq}: {what} {value} cannot be sent as a MAVLink integer coordinate")]
    BadCoordinate {
        /// The item.
        seq: u16,
        /// "latitude" or "longitude" (param 5/6).
        what: &'static str,
        /// The value in degrees (or raw for pass-through commands).
        value: f64,
    },
    /// An item that fails the mission layer's validation (the one `check` and the daemon make too).
    #[error(transparent)]
    Invalid(#[from] crate::mission::validate::ItemError),
}

/// Commands whose `x`/`y` are not latitude/longitude and travel unscaled.
fn raw_xy(command: u16) -> bool {
    crate::mission::validate::raw_xy(Command(command))
}

fn scale_xy(command: u16) -> f64 {
    if raw_xy(command) {
        1.0
    } else {
        1e7
    }
}

fn to_i32(seq: u16, what: &'static str, value: f64, scale: f64) -> Result<i32, EncodeError> {
    let scaled = (value * scale).round();
    if !scaled.is_finite() || scaled < i32::MIN as f64 || scaled > i32::MAX as f64 {
        return Err(EncodeError::BadCoordinate { seq, what, value });
    }
    Ok(scaled as i32)
}

/// The MISSION_ITEM_INT for `item`, addressed to `target_system`/`target_component`.
pub fn item_to_mavlink(
    item: &MissionItem,
    target_system: u8,
    target_component: u8,
) -> Result<MISSION_ITEM_INT_DATA, EncodeError> {
    let command = MavCmd::from_u16(item.command.0).ok_or(EncodeError::UnknownCommand {
        seq: item.seq,
        command: item.command.0,
    })?;
    let frame = MavFrame::from_u8(item.frame.0).ok_or(EncodeError::UnknownFrame {
        seq: item.seq,
        frame: item.frame.0,
    })?;
    let scale = scale_xy(item.command.0);
    Ok(MISSION_ITEM_INT_DATA {
        param1: item.params[0],
        param2: item.params[1],
        param3: item.params[2],
        param4: item.params[3],
        x: to_i32(item.seq, "latitude", item.lat_deg, scale)?,
        y: to_i32(item.seq, "longitude", item.lon_deg, scale)?,
        z: item.alt_m,
        seq: item.seq,
        command,
        target_system,
        target_component,
        frame,
        current: u8::from(item.current),
        autocontinue: u8::from(item.autocontinue),
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

/// Checks that every item of a mission is valid ([`crate::mission::validate::validate_items`]) and
/// can be encoded, without building the messages.
pub fn check_encodable(items: &[MissionItem]) -> Result<(), EncodeError> {
    crate::mission::validate::validate_items(items)?;
    items
        .iter()
        .try_for_each(|item| item_to_mavlink(item, 0, 0).map(|_| ()))
}

/// Our item for a received MISSION_ITEM_INT.
pub fn item_from_mavlink(m: &MISSION_ITEM_INT_DATA) -> MissionItem {
    let command = m.command.to_u16().unwrap_or(0);
    let scale = scale_xy(command);
    MissionItem {
        seq: m.seq,
        frame: Frame(m.frame.to_u8().unwrap_or(0)),
        command: Command(command),
        current: m.current != 0,
        autocontinue: m.autocontinue != 0,
        params: [m.param1, m.param2, m.param3, m.param4],
        lat_deg: f64::from(m.x) / scale,
        lon_deg: f64::from(m.y) / scale,
        alt_m: m.z,
    }
}

/// Our item for a legacy MISSION_ITEM (float coordinates, ~1 m precision: only a fallback for
/// vehicles that answer MISSION_REQUEST_INT with it).
#[allow(deprecated)]
pub fn item_from_legacy(m: &MISSION_ITEM_DATA) -> MissionItem {
    MissionItem {
        seq: m.seq,
        frame: Frame(m.frame.to_u8().unwrap_or(0)),
        command: Command(m.command.to_u16().unwrap_or(0)),
        current: m.current != 0,
        autocontinue: m.autocontinue != 0,
        params: [m.param1, m.param2, m.param3, m.param4],
        lat_deg: f64::from(m.x),
        lon_deg: f64::from(m.y),
        alt_m: m.z,
    }
}

/// Whether a message belongs to the mission protocol.
#[allow(deprecated)] // MISSION_REQUEST and MISSION_ITEM still travel.
pub fn is_mission_message(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_ITEM(_)
            | MavMessage::MISSION_ACK(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_CLEAR_ALL(_)
    )
}

/// The MAVLink name of a mission result without its `MAV_MISSION_` prefix (`NO_SPACE`, ...).
pub fn result_name(result: MavMissionResult) -> &'static str {
    use MavMissionResult::*;
    match result {
        MAV_MISSION_ACCEPTED => "ACCEPTED",
        MAV_MISSION_ERROR => "ERROR",
        MAV_MISSION_UNSUPPORTED_FRAME => "UNSUPPORTED_FRAME",
        MAV_MISSION_UNSUPPORTED => "UNSUPPORTED",
        MAV_MISSION_NO_SPACE => "NO_SPACE",
        MAV_MISSION_INVALID => "INVALID",
        MAV_MISSION_INVALID_PARAM1 => "INVALID_PARAM1",
        MAV_MISSION_INVALID_PARAM2 => "INVALID_PARAM2",
        MAV_MISSION_INVALID_PARAM3 => "INVALID_PARAM3",
        MAV_MISSION_INVALID_PARAM4 => "INVALID_PARAM4",
        MAV_MISSION_INVALID_PARAM5_X => "INVALID_PARAM5_X",
        MAV_MISSION_INVALID_PARAM6_Y => "INVALID_PARAM6_Y",
        MAV_MISSION_INVALID_PARAM7 => "INVALID_PARAM7",
        MAV_MISSION_INVALID_SEQUENCE => "INVALID_SEQUENCE",
        MAV_MISSION_DENIED => "DENIED",
        MAV_MISSION_OPERATION_CANCELLED => "OPERATION_CANCELLED",
    }
}

/// What a mission result means, for error messages.
pub fn result_meaning(result: MavMissionResult) -> &'static str {
    use MavMissionResult::*;
    match result {
        MAV_MISSION_ACCEPTED => "accepted",
        MAV_MISSION_ERROR => "generic error",
        MAV_MISSION_UNSUPPORTED_FRAME => "the coordinate frame is not supported",
        MAV_MISSION_UNSUPPORTED => "the command is not supported",
        MAV_MISSION_NO_SPACE => "the mission has more items than the vehicle can store",
        MAV_MISSION_INVALID => "a parameter is invalid",
        MAV_MISSION_INVALID_PARAM1 => "param 1 is invalid",
        MAV_MISSION_INVALID_PARAM2 => "param 2 is invalid",
        MAV_MISSION_INVALID_PARAM3 => "param 3 is invalid",
        MAV_MISSION_INVALID_PARAM4 => "param 4 is invalid",
        MAV_MISSION_INVALID_PARAM5_X => "param 5 (latitude) is invalid",
        MAV_MISSION_INVALID_PARAM6_Y => "param 6 (longitude) is invalid",
        MAV_MISSION_INVALID_PARAM7 => "param 7 (altitude) is invalid",
        MAV_MISSION_INVALID_SEQUENCE => "an item arrived out of sequence",
        MAV_MISSION_DENIED => "the vehicle refused (busy with another transfer, or armed in AUTO)",
        MAV_MISSION_OPERATION_CANCELLED => "the vehicle cancelled the transfer (it timed out)",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(seq: u16, command: u16, frame: u8) -> MissionItem {
        MissionItem {
            seq,
            frame: Frame(frame),
            command: Command(command),
            current: seq == 0,
            autocontinue: true,
            params: [1.5, 2.0, f32::NAN, -3.25],
            lat_deg: 46.123_456_7,
            lon_deg: -8.765_432_1,
            alt_m: 1234.56,
        }
    }

    #[test]
    fn round_trips_through_mission_item_int() {
        for (cmd, frame) in [(16, 0), (22, 3), (21, 10), (178, 2), (20, 6)] {
            let a = item(3, cmd, frame);
            let m = item_to_mavlink(&a, 1, 1).unwrap();
            assert_eq!(m.x, 461_234_567);
            assert_eq!(m.y, -87_654_321);
            let b = item_from_mavlink(&m);
            assert_eq!(b.lat_e7(), a.lat_e7());
            assert_eq!(b.lon_e7(), a.lon_e7());
            assert_eq!(b.command, a.command);
            assert_eq!(b.frame, a.frame);
            assert_eq!(b.alt_m, a.alt_m);
            assert_eq!(b.params[..2], a.params[..2]);
            assert!(b.params[2].is_nan());
        }
    }

    #[test]
    fn raw_xy_commands_are_not_scaled() {
        let mut a = item(1, 203, 2);
        a.lat_deg = 1.0;
        a.lon_deg = 42.0;
        let m = item_to_mavlink(&a, 1, 1).unwrap();
        assert_eq!((m.x, m.y), (1, 42));
        assert_eq!(item_from_mavlink(&m).lon_deg, 42.0);
    }

    #[test]
    fn refuses_what_cannot_be_encoded() {
        let mut a = item(4, 16, 0);
        a.lat_deg = f64::NAN;
        assert!(matches!(
            item_to_mavlink(&a, 1, 1),
            Err(EncodeError::BadCoordinate { seq: 4, .. })
        ));
        a.lat_deg = 500.0;
        assert!(item_to_mavlink(&a, 1, 1).is_err());
        let b = item(5, 65_000, 0);
        let err = item_to_mavlink(&b, 1, 1).unwrap_err().to_string();
        assert!(err.contains("item 5") && err.contains("65000"), "{err}");
        let c = item(6, 16, 99);
        assert!(matches!(
            item_to_mavlink(&c, 1, 1),
            Err(EncodeError::UnknownFrame { seq: 6, frame: 99 })
        ));
    }
}
