//! The one validation of mission items: what `check`, `upload`, the daemon and the file parsers all
//! refuse, so that no path accepts an item another refuses.
//!
//! An item is valid when its frame is a MAV_FRAME and its command a MAV_CMD of the ardupilotmega
//! dialect; its latitude and longitude are within ±90° / ±180° (in a global frame or the mission
//! frame; in a local frame they must fit MAVLink's scaled 32-bit integers; the four commands whose
//! x/y travel raw must fit as they are); params 1-4 are numbers or NaN, never infinite; and a
//! command that flies to or points at a position has a finite altitude there (NaN only where
//! MAVLink gives it a meaning). See `nan_means_default` for where NaN params mean something.

use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame};
use num_traits::FromPrimitive;

use crate::mission::{Command, Frame, MissionItem};

/// A mission item that no vehicle should be sent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ItemError {
    /// An item whose fields do not make sense.
    #[error("seq {seq}: {reason}")]
    Invalid {
        /// The item's seq.
        seq: u16,
        /// What is wrong.
        reason: ItemProblem,
    },
    /// Items not numbered 0, 1, 2, ... in order.
    #[error(
        "the item at position {index} has seq {seq}: items must be numbered 0, 1, 2, ... in order"
    )]
    Sequence {
        /// Its position in the list, 0-based.
        index: usize,
        /// The seq it carries.
        seq: u16,
    },
    /// More items than MAVLink's 16-bit count can carry.
    #[error("{count} items: more than MAVLink's 65535")]
    TooMany {
        /// Items given.
        count: usize,
    },
}

/// Whether a frame's x/y are latitude/longitude (the non-INT and INT global frames).
pub(crate) fn is_global(frame: Frame) -> bool {
    matches!(
        frame.canonical(),
        Frame::GLOBAL | Frame::GLOBAL_RELATIVE_ALT | Frame::GLOBAL_TERRAIN_ALT
    )
}

/// The four commands whose x/y are not latitude/longitude and travel unscaled (`DO_DIGICAM_CONFIGURE`,
/// `DO_DIGICAM_CONTROL`, `DO_GIMBAL_MANAGER_PITCHYAW`, `NAV_ATTITUDE_TIME`), as ArduPilot and
/// MAVProxy treat them.
pub(crate) fn raw_xy(command: Command) -> bool {
    matches!(command.0, 202 | 203 | 1000 | 42703)
}

/// Commands whose params 5-7 are a position (MAVLink's `hasLocation`): the NAV commands that fly to
/// or around a point, the ROI commands, DO_REPOSITION and DO_SET_HOME.
pub(crate) fn has_location(command: Command) -> bool {
    // NAV_WAYPOINT, LOITER_UNLIM, LOITER_TURNS, LOITER_TIME, LAND, TAKEOFF, FOLLOW, LOITER_TO_ALT,
    // NAV_ROI, PATHPLANNING, SPLINE_WAYPOINT, VTOL_TAKEOFF, VTOL_LAND, PAYLOAD_PLACE, DO_SET_HOME,
    // DO_REPOSITION, DO_SET_ROI_LOCATION, DO_SET_ROI.
    matches!(
        command.0,
        16 | 17 | 18 | 19 | 21 | 22 | 25 | 31 | 80 | 81 | 82 | 84 | 85 | 94 | 179 | 192 | 195 | 201
    )
}

/// Whether MAVLink gives NaN a meaning in param `index` (1..=7) of `command`, so that a `.plan`'s
/// `null` there may become NaN:
///
/// * param 4 (yaw) of NAV_WAYPOINT, LOITER_UNLIM, LAND, TAKEOFF, VTOL_TAKEOFF, VTOL_LAND and
///   DO_REPOSITION: "NaN to use the current system yaw heading mode";
/// * param 4 (xtrack) of LOITER_TURNS, LOITER_TIME and LOITER_TO_ALT: the system's default exit;
/// * params 3 (approach altitude) and 7 (altitude) of NAV_VTOL_LAND: unspecified / system default.
pub(crate) fn nan_means_default(command: Command, index: usize) -> bool {
    match index {
        4 => matches!(command.0, 16 | 17 | 18 | 19 | 21 | 22 | 31 | 84 | 85 | 192),
        3 | 7 => command.0 == 85,
        _ => false,
    }
}

fn fits_i32(value: f64, scale: f64) -> bool {
    let scaled = (value * scale).round();
    scaled.is_finite() && scaled >= f64::from(i32::MIN) && scaled <= f64::from(i32::MAX)
}

/// The field of an item that a problem is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Field {
    /// The MAV_FRAME.
    Frame,
    /// The MAV_CMD.
    Command,
    /// Param 1..=7 (5 = latitude or x, 6 = longitude or y, 7 = altitude or z).
    Param(usize),
}

/// What is wrong with one item (the caller adds the seq, line or key); `ItemProblem::field` says
/// which field it is about.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ItemProblem {
    /// A frame number that is no MAV_FRAME.
    #[error("frame {0} is not a MAV_FRAME")]
    Frame(u8),
    /// A command number that is no MAV_CMD of the dialect.
    #[error("command {0} is not a MAV_CMD of the ardupilotmega dialect")]
    Command(u16),
    /// Param 1..=4 infinite.
    #[error("param {param} is {value}: not a number")]
    InfiniteParam {
        /// 1..=4.
        param: usize,
        /// Its value.
        value: f32,
    },
    /// The x or y (param 5 or 6) of a command whose x/y travel raw, beyond an `i32`.
    #[error("{} {value} does not fit a 32-bit integer", xy_name(*.param))]
    RawXy {
        /// 5 or 6.
        param: usize,
        /// Its value.
        value: f64,
    },
    /// A local frame's x or y (param 5 or 6) beyond MAVLink's scaled `i32`.
    #[error("{} {value} does not fit MAVLink's integer coordinate", xy_name(*.param))]
    LocalXy {
        /// 5 or 6.
        param: usize,
        /// Its value.
        value: f64,
    },
    /// A latitude beyond ±90° (or NaN), degrees.
    #[error("latitude {0} is not within ±90°")]
    Latitude(f64),
    /// A longitude beyond ±180° (or NaN), degrees.
    #[error("longitude {0} is not within ±180°")]
    Longitude(f64),
    /// An infinite altitude, metres.
    #[error("altitude {0} is not a number")]
    InfiniteAltitude(f32),
    /// NaN altitude on a command that needs one at its position.
    #[error("altitude NaN: {} needs an altitude at its position", .0.name())]
    NoAltitude(Command),
}

/// Param 5 or 6 as the messages name it.
fn xy_name(param: usize) -> &'static str {
    if param == 5 {
        "param 5 (x)"
    } else {
        "param 6 (y)"
    }
}

impl ItemProblem {
    /// The field the problem is about.
    pub(crate) fn field(&self) -> Field {
        match self {
            ItemProblem::Frame(_) => Field::Frame,
            ItemProblem::Command(_) => Field::Command,
            ItemProblem::InfiniteParam { param, .. }
            | ItemProblem::RawXy { param, .. }
            | ItemProblem::LocalXy { param, .. } => Field::Param(*param),
            ItemProblem::Latitude(_) => Field::Param(5),
            ItemProblem::Longitude(_) => Field::Param(6),
            ItemProblem::InfiniteAltitude(_) | ItemProblem::NoAltitude(_) => Field::Param(7),
        }
    }
}

/// Checks one item.
pub(crate) fn validate_item(item: &MissionItem) -> Result<(), ItemProblem> {
    if MavFrame::from_u8(item.frame.0).is_none() {
        return Err(ItemProblem::Frame(item.frame.0));
    }
    if MavCmd::from_u16(item.command.0).is_none() {
        return Err(ItemProblem::Command(item.command.0));
    }
    for (i, &value) in item.params.iter().enumerate() {
        if value.is_infinite() {
            return Err(ItemProblem::InfiniteParam {
                param: i + 1,
                value,
            });
        }
    }
    let (lat, lon) = (item.lat_deg, item.lon_deg);
    if raw_xy(item.command) {
        for (param, value) in [(5, lat), (6, lon)] {
            if !fits_i32(value, 1.0) {
                return Err(ItemProblem::RawXy { param, value });
            }
        }
    } else if is_global(item.frame) || item.frame == Frame::MISSION {
        if !(lat.is_finite() && lat.abs() <= 90.0) {
            return Err(ItemProblem::Latitude(lat));
        }
        if !(lon.is_finite() && lon.abs() <= 180.0) {
            return Err(ItemProblem::Longitude(lon));
        }
    } else {
        for (param, value) in [(5, lat), (6, lon)] {
            if !fits_i32(value, 1e7) {
                return Err(ItemProblem::LocalXy { param, value });
            }
        }
    }
    let alt = item.alt_m;
    if alt.is_infinite() {
        return Err(ItemProblem::InfiniteAltitude(alt));
    }
    let position = has_location(item.command) || item.seq == 0;
    if alt.is_nan() && position && is_global(item.frame) && !nan_means_default(item.command, 7) {
        return Err(ItemProblem::NoAltitude(item.command));
    }
    Ok(())
}

/// Checks a whole mission (seq 0 = home): the count, the numbering and every item.
pub(crate) fn validate_items(items: &[MissionItem]) -> Result<(), ItemError> {
    if items.len() > usize::from(u16::MAX) {
        return Err(ItemError::TooMany { count: items.len() });
    }
    for (index, item) in items.iter().enumerate() {
        if usize::from(item.seq) != index {
            return Err(ItemError::Sequence {
                index,
                seq: item.seq,
            });
        }
        validate_item(item).map_err(|reason| ItemError::Invalid {
            seq: item.seq,
            reason,
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(seq: u16, frame: u8, command: u16, lat: f64, lon: f64, alt: f32) -> MissionItem {
        MissionItem {
            seq,
            frame: Frame(frame),
            command: Command(command),
            current: false,
            autocontinue: true,
            params: [0.0; 4],
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt,
        }
    }

    fn reason(i: MissionItem) -> String {
        validate_item(&i).unwrap_err().to_string()
    }

    #[test]
    fn what_upload_refuses_is_refused_in_every_frame() {
        // DO_CHANGE_SPEED in the mission frame: its x/y are unused but must still be sendable.
        assert!(reason(item(2, 2, 178, f64::NAN, 0.0, 0.0)).starts_with("latitude NaN"));
        assert!(reason(item(2, 2, 178, 0.0, 400.0, 0.0)).starts_with("longitude 400"));
        assert_eq!(
            reason(item(2, 99, 178, 0.0, 0.0, 0.0)),
            "frame 99 is not a MAV_FRAME"
        );
        assert!(reason(item(2, 2, 65000, 0.0, 0.0, 0.0)).contains("not a MAV_CMD"));
        let mut i = item(1, 3, 16, 47.0, 8.0, 50.0);
        i.params[1] = f32::INFINITY;
        assert!(reason(i).starts_with("param 2 is inf"));
    }

    #[test]
    fn each_problem_names_its_field() {
        let field = |i: MissionItem| validate_item(&i).unwrap_err().field();
        assert_eq!(field(item(1, 99, 16, 0.0, 0.0, 0.0)), Field::Frame);
        assert_eq!(field(item(1, 3, 65000, 0.0, 0.0, 0.0)), Field::Command);
        let mut i = item(1, 3, 16, 47.0, 8.0, 50.0);
        i.params[2] = f32::NEG_INFINITY;
        assert_eq!(field(i), Field::Param(3));
        // Latitude at ±90° passes, just beyond fails; longitude likewise at ±180°.
        validate_item(&item(1, 3, 16, -90.0, 180.0, 50.0)).unwrap();
        assert_eq!(
            field(item(1, 3, 16, 90.000_001, 8.0, 50.0)),
            Field::Param(5)
        );
        assert_eq!(
            field(item(1, 3, 16, 47.0, -180.000_001, 50.0)),
            Field::Param(6)
        );
        assert_eq!(field(item(1, 2, 203, 0.0, 3e9, 0.0)), Field::Param(6));
        assert_eq!(field(item(1, 1, 16, 300.0, 0.0, 10.0)), Field::Param(5));
        assert_eq!(
            field(item(1, 3, 16, 47.0, 8.0, f32::INFINITY)),
            Field::Param(7)
        );
        assert_eq!(field(item(1, 3, 16, 47.0, 8.0, f32::NAN)), Field::Param(7));
    }

    #[test]
    fn nan_is_refused_where_it_has_no_meaning() {
        assert!(reason(item(1, 3, 16, 47.0, 8.0, f32::NAN)).contains("needs an altitude"));
        // VTOL_LAND: NaN altitude = the system's default landing altitude.
        validate_item(&item(1, 3, 85, 47.0, 8.0, f32::NAN)).unwrap();
        // Yaw NaN = keep the current heading mode.
        let mut i = item(1, 3, 16, 47.0, 8.0, 50.0);
        i.params[3] = f32::NAN;
        validate_item(&i).unwrap();
        assert!(nan_means_default(Command::NAV_WAYPOINT, 4));
        assert!(!nan_means_default(Command::NAV_WAYPOINT, 5));
        assert!(!nan_means_default(Command::DO_CHANGE_SPEED, 2));
    }

    #[test]
    fn raw_and_local_coordinates_must_fit_their_integers() {
        validate_item(&item(1, 2, 203, 1.0, 42.0, 0.0)).unwrap();
        assert!(reason(item(1, 2, 203, 3e9, 0.0, 0.0)).contains("32-bit"));
        validate_item(&item(1, 1, 16, 150.0, -150.0, 10.0)).unwrap();
        assert!(reason(item(1, 1, 16, 300.0, 0.0, 10.0)).contains("integer coordinate"));
    }

    #[test]
    fn a_mission_is_numbered_in_order() {
        let ok = [
            item(0, 0, 16, 47.0, 8.0, 400.0),
            item(1, 3, 22, 0.0, 0.0, 20.0),
        ];
        validate_items(&ok).unwrap();
        let bad = [
            item(0, 0, 16, 47.0, 8.0, 400.0),
            item(2, 3, 22, 0.0, 0.0, 20.0),
        ];
        assert_eq!(
            validate_items(&bad),
            Err(ItemError::Sequence { index: 1, seq: 2 })
        );
        let bad = [
            item(0, 0, 16, 47.0, 8.0, 400.0),
            item(1, 2, 178, 0.0, 400.0, 0.0),
        ];
        assert!(validate_items(&bad)
            .unwrap_err()
            .to_string()
            .starts_with("seq 1: longitude 400"));
    }
}
