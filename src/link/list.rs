//! Which of a vehicle's three item lists a transfer is about: the mission, the geofence or the
//! rally points (MAVLink `MAV_MISSION_TYPE` 0, 1, 2). The mission protocol is the same for all
//! three; only the `mission_type` field of every message differs, and ArduPilot keeps a home
//! item at seq 0 of the mission only (`MissionItemProtocol_Fence` and `_Rally` have none).

use std::fmt;
use std::str::FromStr;

use mavlink::dialects::ardupilotmega::MavMissionType;

/// One of the vehicle's item lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MissionList {
    /// The mission (MAV_MISSION_TYPE_MISSION, 0); seq 0 is home on ArduPilot.
    #[default]
    Mission,
    /// The geofence (MAV_MISSION_TYPE_FENCE, 1): NAV_FENCE_* items.
    Fence,
    /// The rally points (MAV_MISSION_TYPE_RALLY, 2): NAV_RALLY_POINT items.
    Rally,
}

impl MissionList {
    /// The three lists, mission first.
    pub const ALL: [MissionList; 3] =
        [MissionList::Mission, MissionList::Fence, MissionList::Rally];

    /// The `mission_type` of this list's messages.
    pub(crate) fn mav_type(self) -> MavMissionType {
        match self {
            MissionList::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            MissionList::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            MissionList::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
        }
    }

    /// The `mission_type` number (0, 1, 2).
    pub(crate) fn number(self) -> u8 {
        match self {
            MissionList::Mission => 0,
            MissionList::Fence => 1,
            MissionList::Rally => 2,
        }
    }

    /// The list of a `mission_type` (`None` for MAV_MISSION_TYPE_ALL and unknown numbers).
    #[cfg(test)]
    fn from_mav_type(t: MavMissionType) -> Option<MissionList> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(MissionList::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(MissionList::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(MissionList::Rally),
            _ => None,
        }
    }

    /// Whether ArduPilot keeps a home item at seq 0 of this list (the mission only).
    pub(crate) fn has_home(self) -> bool {
        self == MissionList::Mission
    }

    /// The lowercase name (`mission`, `fence`, `rally`), as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            MissionList::Mission => "mission",
            MissionList::Fence => "fence",
            MissionList::Rally => "rally",
        }
    }

    /// What an item of this list is called in messages ("item", "fence item", "rally point").
    pub fn item_noun(self) -> &'static str {
        match self {
            MissionList::Mission => "item",
            MissionList::Fence => "fence item",
            MissionList::Rally => "rally point",
        }
    }
}

impl fmt::Display for MissionList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A list name that is not `mission`, `fence` or `rally`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown list {0:?}: expected mission, fence or rally")]
pub struct UnknownList(pub String);

impl FromStr for MissionList {
    type Err = UnknownList;

    fn from_str(s: &str) -> Result<MissionList, UnknownList> {
        match s.to_ascii_lowercase().as_str() {
            "mission" => Ok(MissionList::Mission),
            "fence" | "geofence" => Ok(MissionList::Fence),
            "rally" => Ok(MissionList::Rally),
            _ => Err(UnknownList(s.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_numbers_and_types_round_trip() {
        for list in MissionList::ALL {
            assert_eq!(MissionList::from_mav_type(list.mav_type()), Some(list));
            assert_eq!(list.name().parse::<MissionList>(), Ok(list));
            assert_eq!(list.mav_type() as u8, list.number());
        }
        assert_eq!(
            MissionList::from_mav_type(MavMissionType::MAV_MISSION_TYPE_ALL),
            None
        );
        assert!("waypoints".parse::<MissionList>().is_err());
        assert!(MissionList::Mission.has_home() && !MissionList::Fence.has_home());
    }
}
