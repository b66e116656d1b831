//! Which autopilot the simulated vehicle answers as: ArduCopter (the default, modelled on
//! ArduCopter 4.7 SITL and compared with it by `tests/sitl_sim_diff.rs`) or PX4 (modelled on the
//! PX4 SIH in `../shared/px4-sitl/`, compared with it by `tests/px4_sim_diff.rs`).
//!
//! What the PX4 personality changes, each where the sim decides it:
//!
//! * HEARTBEAT `autopilot` MAV_AUTOPILOT_PX4, so that ground stations treat it as PX4 (no home
//!   item at seq 0, PX4's frames and verification rules, one request at a time);
//! * the mission protocol ([`super::MissionServer`]): items requested with MISSION_REQUEST_INT;
//!   an item PX4 refuses by [`crate::mission::px4::refused`] (frames other than GLOBAL,
//!   GLOBAL_RELATIVE_ALT, MISSION; LOITER_TURNS, SPLINE_WAYPOINT, CONDITION_YAW, DO_SET_SERVO)
//!   ends the upload with UNSUPPORTED_FRAME or UNSUPPORTED; double-buffered storage (a failed
//!   upload keeps the whole old list); positioned items read back in the `_INT` frames (5, 6);
//!   a mission checksum (`opaque_id`) in the upload's ACCEPTED and the readback's MISSION_COUNT;
//!   at most [`crate::mission::fence::px4::MAX_FENCE_ITEMS`] fence items and
//!   [`crate::mission::fence::px4::MAX_RALLY_POINTS`] rally points (NO_SPACE);
//! * the parameters ([`super::params`]): PX4's names and defaults for what ground stations read
//!   before an upload (`MPC_XY_CRUISE`, `MPC_Z_V_AUTO_UP`, `MPC_Z_V_AUTO_DN`, `NAV_ACC_RAD`,
//!   `NAV_MC_ALT_RAD`, `GF_ACTION`), integers encoded bytewise as PX4 sends them.
//!
//! It does not fly: `antplan sim --autopilot px4 --fly` is refused (PX4's flight modes, its
//! acceptance and its Hold are flown on PX4 SIH by the PX4 tier).

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavParamType};

use super::params::Param;
use crate::mission::{Frame, MissionItem};

/// The autopilot the simulated vehicle answers as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Personality {
    /// ArduCopter 4.7 (SITL's answers).
    #[default]
    Ardupilot,
    /// PX4 (PX4 SIH's answers to the mission and parameter protocols).
    Px4,
}

impl std::str::FromStr for Personality {
    type Err = String;
    fn from_str(s: &str) -> Result<Personality, String> {
        match s {
            "ardupilot" => Ok(Personality::Ardupilot),
            "px4" => Ok(Personality::Px4),
            _ => Err(format!("`{s}`: the sim answers as ardupilot or px4")),
        }
    }
}

impl Personality {
    /// The HEARTBEAT's `autopilot`.
    pub(crate) fn autopilot(self) -> MavAutopilot {
        match self {
            Personality::Ardupilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            Personality::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
        }
    }

    /// The parameter table it starts with.
    pub(crate) fn params(self) -> Vec<Param> {
        match self {
            Personality::Ardupilot => super::params::ardu_copter_defaults(),
            Personality::Px4 => px4_defaults(),
        }
    }

    /// Whether integer parameters travel bytewise (their bits in `param_value`), as PX4 sends
    /// them; ArduPilot sends every value as a plain float.
    pub(crate) fn params_bytewise(self) -> bool {
        self == Personality::Px4
    }
}

/// PX4's defaults of the parameters ground stations read before an upload
/// ([`crate::mission::px4::defaults`]), and GF_ACTION 2 (Hold), its geofence action.
fn px4_defaults() -> Vec<Param> {
    use crate::mission::px4::defaults as d;
    use MavParamType::{MAV_PARAM_TYPE_INT32 as I32, MAV_PARAM_TYPE_REAL32 as F};
    let p = |name, param_type, value: f64| Param {
        name,
        param_type,
        value: value as f32,
    };
    vec![
        p("MPC_XY_CRUISE", F, d::MPC_XY_CRUISE_M_S),
        p("MPC_Z_V_AUTO_UP", F, d::MPC_Z_V_AUTO_UP_M_S),
        p("MPC_Z_V_AUTO_DN", F, d::MPC_Z_V_AUTO_DN_M_S),
        p("NAV_ACC_RAD", F, d::NAV_ACC_RAD_M),
        p("NAV_MC_ALT_RAD", F, d::NAV_MC_ALT_RAD_M),
        p("GF_ACTION", I32, 2.0),
    ]
}

/// How PX4 reports a stored item: a positioned one in the `_INT` twin of its frame (GLOBAL 0 →
/// 5, GLOBAL_RELATIVE_ALT 3 → 6), as PX4 SIH reads items back.
pub(crate) fn px4_reported(item: MissionItem) -> MissionItem {
    let frame = match item.frame {
        Frame::GLOBAL => Frame::GLOBAL_INT,
        Frame::GLOBAL_RELATIVE_ALT => Frame::GLOBAL_RELATIVE_ALT_INT,
        f => f,
    };
    MissionItem { frame, ..item }
}

/// A checksum of a stored list, as PX4 reports one in `opaque_id`: a CRC-32 over each item's
/// fields (PX4's own is a CRC-32 of its items too; ground stations only compare it between the
/// upload and the readback), never 0 (0 means "no checksum").
pub(super) fn checksum(items: &[MissionItem]) -> u32 {
    let mut crc = crc32fast::Hasher::new();
    for it in items {
        crc.update(&it.seq.to_le_bytes());
        crc.update(&[it.frame.0]);
        crc.update(&it.command.0.to_le_bytes());
        for p in it.params {
            crc.update(&p.to_bits().to_le_bytes());
        }
        crc.update(&it.lat_e7().to_le_bytes());
        crc.update(&it.lon_e7().to_le_bytes());
        crc.update(&it.alt_m.to_bits().to_le_bytes());
    }
    crc.finalize().max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checksum_changes_with_any_field_and_is_never_zero() {
        let a = MissionItem::home(47.39, 8.54, 400.0);
        let mut b = a.clone();
        b.alt_m = 400.01;
        assert_ne!(checksum(std::slice::from_ref(&a)), checksum(&[b]));
        let mut c = a.clone();
        c.params[1] = 2.0;
        assert_ne!(checksum(std::slice::from_ref(&a)), checksum(&[c]));
        assert_ne!(checksum(&[]), 0);
    }

    #[test]
    fn positioned_items_are_reported_in_the_int_frames() {
        let mut it = MissionItem::home(47.39, 8.54, 400.0);
        assert_eq!(px4_reported(it.clone()).frame, Frame::GLOBAL_INT);
        it.frame = Frame::GLOBAL_RELATIVE_ALT;
        assert_eq!(
            px4_reported(it.clone()).frame,
            Frame::GLOBAL_RELATIVE_ALT_INT
        );
        it.frame = Frame::MISSION;
        assert_eq!(px4_reported(it).frame, Frame::MISSION);
    }
}
