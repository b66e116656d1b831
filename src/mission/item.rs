//! Mission items as the MAVLink mission protocol carries them (MISSION_ITEM_INT), independent of any
//! transport or file format.

use serde::{Deserialize, Serialize};

/// A MAV_FRAME value (kept numeric so that items from other tools survive a round trip).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Frame(pub u8);

impl Frame {
    /// MAV_FRAME_GLOBAL: altitude in metres above mean sea level.
    pub const GLOBAL: Frame = Frame(0);
    /// MAV_FRAME_MISSION: for items that are not positions (DO_CHANGE_SPEED, ...).
    pub const MISSION: Frame = Frame(2);
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude in metres above home.
    pub const GLOBAL_RELATIVE_ALT: Frame = Frame(3);
    /// MAV_FRAME_GLOBAL_INT (deprecated twin of GLOBAL with integer coordinates).
    pub(crate) const GLOBAL_INT: Frame = Frame(5);
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT_INT.
    pub(crate) const GLOBAL_RELATIVE_ALT_INT: Frame = Frame(6);
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT: altitude in metres above the terrain.
    pub const GLOBAL_TERRAIN_ALT: Frame = Frame(10);
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT_INT.
    pub const GLOBAL_TERRAIN_ALT_INT: Frame = Frame(11);

    /// The non-INT twin of an INT frame (5→0, 6→3, 11→10); other frames are returned unchanged.
    /// ArduPilot reports the non-INT frames on download, so comparisons go through this.
    pub fn canonical(self) -> Frame {
        match self {
            Frame::GLOBAL_INT => Frame::GLOBAL,
            Frame::GLOBAL_RELATIVE_ALT_INT => Frame::GLOBAL_RELATIVE_ALT,
            Frame::GLOBAL_TERRAIN_ALT_INT => Frame::GLOBAL_TERRAIN_ALT,
            f => f,
        }
    }
}

/// A MAV_CMD value (numeric, so that commands we do not name still round-trip).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Command(pub u16);

impl Command {
    /// MAV_CMD_NAV_WAYPOINT: params hold time (s), acceptance radius (m), pass radius (m), yaw (deg).
    pub const NAV_WAYPOINT: Command = Command(16);
    /// MAV_CMD_NAV_RETURN_TO_LAUNCH.
    pub const NAV_RETURN_TO_LAUNCH: Command = Command(20);
    /// MAV_CMD_NAV_LAND.
    pub const NAV_LAND: Command = Command(21);
    /// MAV_CMD_NAV_TAKEOFF: param1 minimum pitch (planes), param4 yaw.
    pub const NAV_TAKEOFF: Command = Command(22);
    /// MAV_CMD_DO_CHANGE_SPEED: param1 speed type (1 = ground speed), param2 speed (m/s), param3 throttle (-1 = no change).
    pub const DO_CHANGE_SPEED: Command = Command(178);

    /// The command's name in the ardupilotmega MAVLink dialect without its `MAV_CMD_` prefix
    /// (`NAV_LOITER_TIME` for 19); `unknown command N` for a number the dialect does not define
    /// (a vehicle's mission may hold one).
    pub fn name(self) -> String {
        use mavlink::dialects::ardupilotmega::MavCmd;
        use num_traits::FromPrimitive;
        match MavCmd::from_u16(self.0) {
            Some(cmd) => {
                let full = format!("{cmd:?}");
                full.strip_prefix("MAV_CMD_").unwrap_or(&full).to_string()
            }
            None => format!("unknown command {}", self.0),
        }
    }
}

/// One mission item, the fields of MISSION_ITEM_INT with positions in degrees and metres.
///
/// `seq` 0 is the home position, as ArduPilot and the QGC WPL format expect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionItem {
    /// Position in the mission, 0-based, contiguous.
    pub seq: u16,
    /// Coordinate frame of `lat_deg`/`lon_deg`/`alt_m`.
    pub frame: Frame,
    /// The MAV_CMD the vehicle executes at this item (waypoint, take-off, land, ...).
    pub command: Command,
    /// Whether this is the current item (the WPL "current" column; true for home).
    pub current: bool,
    /// Whether to continue to the next item when this one completes.
    pub autocontinue: bool,
    /// Command parameters 1-4 (meaning per command).
    pub params: [f32; 4],
    /// Latitude in degrees (param 5), 0 when unused.
    pub lat_deg: f64,
    /// Longitude in degrees (param 6), 0 when unused.
    pub lon_deg: f64,
    /// Altitude in metres in `frame` (param 7).
    pub alt_m: f32,
}

impl MissionItem {
    /// Seq 0, the home position as ArduPilot and the QGC WPL format keep it: a NAV_WAYPOINT in
    /// MAV_FRAME_GLOBAL marked current, altitude in metres AMSL.
    pub(crate) fn home(lat_deg: f64, lon_deg: f64, alt_m: f32) -> Self {
        MissionItem {
            seq: 0,
            frame: Frame::GLOBAL,
            command: Command::NAV_WAYPOINT,
            current: true,
            autocontinue: true,
            params: [0.0; 4],
            lat_deg,
            lon_deg,
            alt_m,
        }
    }

    /// Latitude as MAVLink's integer degrees × 10⁷ (rounded).
    pub fn lat_e7(&self) -> i32 {
        (self.lat_deg * 1e7).round() as i32
    }
    /// Longitude as MAVLink's integer degrees × 10⁷ (rounded).
    pub fn lon_e7(&self) -> i32 {
        (self.lon_deg * 1e7).round() as i32
    }
}
