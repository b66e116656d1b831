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

/// Whether the ardupilotmega dialect defines a command (one it does not can still arrive in a
/// vehicle's mission, see `RawItem`).
pub fn command_in_dialect(command: Command) -> bool {
    MavCmd::from_u16(command.0).is_some()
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
pub(crate) fn item_to_mavlink(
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

/// The legacy MISSION_ITEM for `item` (float coordinates, about 1 m precision at f32), as
/// ArduPilot answers a legacy MISSION_REQUEST.
#[allow(deprecated)]
pub(crate) fn item_to_legacy(
    item: &MissionItem,
    target_system: u8,
    target_component: u8,
) -> Result<MISSION_ITEM_DATA, EncodeError> {
    let int = item_to_mavlink(item, target_system, target_component)?;
    Ok(MISSION_ITEM_DATA {
        param1: int.param1,
        param2: int.param2,
        param3: int.param3,
        param4: int.param4,
        x: item.lat_deg as f32,
        y: item.lon_deg as f32,
        z: int.z,
        seq: int.seq,
        command: int.command,
        target_system,
        target_component,
        frame: int.frame,
        current: int.current,
        autocontinue: int.autocontinue,
        mission_type: int.mission_type,
    })
}

/// A mission item decoded from the raw fields of a MISSION_ITEM_INT or MISSION_ITEM whose
/// command or frame the dialect does not define (the `mavlink` crate refuses to parse those):
/// the numbers are kept as they are, so such an item can be answered or reported rather than
/// dropped.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawItem {
    /// The item, command and frame as numbers.
    pub(crate) item: MissionItem,
    /// The system it is addressed to.
    pub(crate) target_system: u8,
    /// The component it is addressed to.
    pub(crate) target_component: u8,
    /// Its MAV_MISSION_TYPE number.
    pub(crate) mission_type: u8,
    /// Whether it came as MISSION_ITEM_INT (integer coordinates) rather than MISSION_ITEM.
    pub(crate) int: bool,
}

/// The MAVLink message ids of MISSION_ITEM and MISSION_ITEM_INT.
const MISSION_ITEM_ID: u32 = 39;
/// See [`MISSION_ITEM_ID`].
const MISSION_ITEM_INT_ID: u32 = 73;

/// Decodes a MISSION_ITEM (`msg_id` 39) or MISSION_ITEM_INT (73) payload field by field; `None`
/// for any other message. MAVLink 2 trims trailing zero bytes, so a short payload is read as if
/// zero-padded (to 38 bytes, the longest these messages are).
pub(crate) fn decode_raw_item(msg_id: u32, payload: &[u8]) -> Option<RawItem> {
    let int = match msg_id {
        MISSION_ITEM_INT_ID => true,
        MISSION_ITEM_ID => false,
        _ => return None,
    };
    let mut p = [0u8; 38];
    let n = payload.len().min(p.len());
    p[..n].copy_from_slice(&payload[..n]);
    let f32_at = |i: usize| f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
    let i32_at = |i: usize| i32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
    let u16_at = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
    let command = u16_at(30);
    let (lat_deg, lon_deg) = if int {
        let scale = scale_xy(command);
        (f64::from(i32_at(16)) / scale, f64::from(i32_at(20)) / scale)
    } else {
        (f64::from(f32_at(16)), f64::from(f32_at(20)))
    };
    Some(RawItem {
        item: MissionItem {
            seq: u16_at(28),
            frame: Frame(p[34]),
            command: Command(command),
            current: p[35] != 0,
            autocontinue: p[36] != 0,
            params: [f32_at(0), f32_at(4), f32_at(8), f32_at(12)],
            lat_deg,
            lon_deg,
            alt_m: f32_at(24),
        },
        target_system: p[32],
        target_component: p[33],
        mission_type: p[37],
        int,
    })
}

/// Checks that every item of a mission is valid (`crate::mission::validate::validate_items`) and
/// can be encoded, without building the messages.
pub fn check_encodable(items: &[MissionItem]) -> Result<(), EncodeError> {
    crate::mission::validate::validate_items(items)?;
    items
        .iter()
        .try_for_each(|item| item_to_mavlink(item, 0, 0).map(|_| ()))
}

/// Our item for a received MISSION_ITEM_INT.
pub(crate) fn item_from_mavlink(m: &MISSION_ITEM_INT_DATA) -> MissionItem {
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
pub(crate) fn item_from_legacy(m: &MISSION_ITEM_DATA) -> MissionItem {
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
pub(crate) fn is_mission_message(msg: &MavMessage) -> bool {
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
pub(crate) fn result_name(result: MavMissionResult) -> &'static str {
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
pub(crate) fn result_meaning(result: MavMissionResult) -> &'static str {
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

    #[test]
    fn items_outside_the_dialect_are_decoded_from_their_raw_fields() {
        use mavlink::{Message, MessageData};
        let a = item(7, 16, 3);
        let mut payload = vec![0u8; 64];
        let data = item_to_mavlink(&a, 255, 190).unwrap();
        let len = data.ser(mavlink::MavlinkVersion::V2, &mut payload);
        payload.truncate(len);
        // Command 65000 at bytes 30-31: the dialect (and so the mavlink crate) refuses it.
        payload[30..32].copy_from_slice(&65_000u16.to_le_bytes());
        assert!(
            MavMessage::parse(mavlink::MavlinkVersion::V2, MISSION_ITEM_INT_ID, &payload).is_err()
        );
        let raw = decode_raw_item(MISSION_ITEM_INT_ID, &payload).unwrap();
        assert_eq!(raw.item.command, Command(65_000));
        assert_eq!((raw.item.seq, raw.item.frame), (7, Frame(3)));
        assert_eq!(raw.item.lat_e7(), a.lat_e7());
        assert_eq!(raw.item.alt_m, a.alt_m);
        assert_eq!(
            (raw.target_system, raw.target_component, raw.mission_type),
            (255, 190, 0)
        );
        assert!(raw.int);
        assert!(decode_raw_item(0, &payload).is_none());
        assert_eq!(Command(65_000).name(), "unknown command 65000");
    }
}
