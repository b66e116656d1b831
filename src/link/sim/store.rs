//! The simulated vehicle's storage: the mission (home at seq 0, as ArduPilot keeps it), the
//! geofence and the rally points, and which mission item is current.

use crate::mission::{Command, Frame, MissionItem};

/// A home position (WGS84, altitude in metres above mean sea level).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomePosition {
    /// Latitude in degrees.
    pub lat_deg: f64,
    /// Longitude in degrees.
    pub lon_deg: f64,
    /// Altitude in metres AMSL.
    pub alt_m: f32,
}

/// The home item ArduPilot reports at seq 0: a NAV_WAYPOINT in MAV_FRAME_GLOBAL.
pub fn home_item(home: HomePosition) -> MissionItem {
    MissionItem {
        seq: 0,
        frame: Frame::GLOBAL,
        command: Command::NAV_WAYPOINT,
        current: false,
        autocontinue: true,
        params: [0.0; 4],
        lat_deg: home.lat_deg,
        lon_deg: home.lon_deg,
        alt_m: home.alt_m,
    }
}

/// The mission in the vehicle's storage: seq 0 is home, as ArduPilot keeps it (never empty), or,
/// for a vehicle that keeps no home item (PX4: `MissionStore::without_home`), the first item.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionStore {
    items: Vec<MissionItem>,
    /// When set, every upload's seq 0 is replaced by this home, as ArduPilot does with its own.
    fixed_home: Option<HomePosition>,
    /// Incremented by every change, so observers copy the mission only when it changed.
    generation: u64,
    /// The fence items (MISSION_TYPE_FENCE), as uploaded.
    fence: Vec<MissionItem>,
    /// The rally points (MISSION_TYPE_RALLY), as uploaded.
    rally: Vec<MissionItem>,
    /// The current mission item, once one was set (ArduPilot reports none before).
    current: Option<u16>,
    /// Incremented by every change of the mission alone (not the fence or rally points): what
    /// the flying vehicle watches to restart its command as ArduCopter does.
    mission_changes: u64,
    /// Incremented by every [`MissionStore::set_current`] that succeeded.
    current_sets: u64,
    /// Whether seq 0 is home (kept by a clear and a truncation), as ArduPilot keeps it.
    keeps_home: bool,
}

/// Which of the vehicle's lists a transfer is about (MAV_MISSION_TYPE 0, 1, 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum List {
    /// The mission.
    Mission,
    /// The geofence.
    Fence,
    /// The rally points.
    Rally,
}

impl MissionStore {
    /// A store holding only home: `fixed_home` if given, else (0°, 0°, 0 m) as ArduPilot reports
    /// before it has a position.
    pub(crate) fn new(fixed_home: Option<HomePosition>) -> MissionStore {
        let home = fixed_home.unwrap_or(HomePosition {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        });
        MissionStore {
            items: vec![home_item(home)],
            fixed_home,
            generation: 0,
            fence: Vec::new(),
            rally: Vec::new(),
            current: None,
            mission_changes: 0,
            current_sets: 0,
            keeps_home: true,
        }
    }

    /// An empty store whose mission holds no home item, as PX4 keeps it (a clear leaves nothing).
    pub(crate) fn without_home() -> MissionStore {
        MissionStore {
            items: Vec::new(),
            keeps_home: false,
            ..MissionStore::new(None)
        }
    }

    /// The fewest items the mission keeps: home, or nothing.
    fn kept(&self) -> usize {
        usize::from(self.keeps_home)
    }

    /// The items of a list (the mission with home at seq 0).
    pub(crate) fn list(&self, list: List) -> &[MissionItem] {
        match list {
            List::Mission => &self.items,
            List::Fence => &self.fence,
            List::Rally => &self.rally,
        }
    }

    /// Replaces a whole list (a completed upload of it).
    pub(crate) fn replace_list(&mut self, list: List, items: Vec<MissionItem>) {
        match list {
            List::Mission => self.replace(items),
            List::Fence => self.fence = items,
            List::Rally => self.rally = items,
        }
        self.generation += 1;
    }

    /// Shortens a list to at most `len` items (ArduPilot at MISSION_COUNT; home stays).
    pub(crate) fn truncate(&mut self, list: List, len: usize) {
        match list {
            List::Mission => {
                self.items.truncate(len.max(self.kept()));
                self.mission_changes += 1;
            }
            List::Fence => self.fence.truncate(len),
            List::Rally => self.rally.truncate(len),
        }
        if self
            .current
            .is_some_and(|c| usize::from(c) >= self.items.len())
        {
            self.current = None;
        }
        self.generation += 1;
    }

    /// Writes item `seq` of a list in place: replaces it, or appends it when `seq` is the
    /// length. With a fixed home, the mission's seq 0 becomes that home. Returns false (and
    /// changes nothing) for a seq beyond the end.
    pub(crate) fn write(&mut self, list: List, mut item: MissionItem) -> bool {
        let seq = usize::from(item.seq);
        if list == List::Mission && seq == 0 {
            if let Some(home) = self.fixed_home {
                item = home_item(home);
            }
        }
        let items = match list {
            List::Mission => &mut self.items,
            List::Fence => &mut self.fence,
            List::Rally => &mut self.rally,
        };
        if seq < items.len() {
            items[seq] = item;
        } else if seq == items.len() {
            items.push(item);
        } else {
            return false;
        }
        if list == List::Mission {
            self.mission_changes += 1;
        }
        self.generation += 1;
        true
    }

    /// The current mission item, if one was set.
    pub(crate) fn current(&self) -> Option<u16> {
        self.current
    }

    /// Makes `seq` the current mission item; false (nothing changes) if there is no such item.
    pub(crate) fn set_current(&mut self, seq: u16) -> bool {
        if usize::from(seq) >= self.items.len() {
            return false;
        }
        self.current = Some(seq);
        self.current_sets += 1;
        true
    }

    /// A counter that changes whenever the mission (not the fence or rally points) does.
    pub(crate) fn mission_changes(&self) -> u64 {
        self.mission_changes
    }

    /// A counter that changes whenever the current item is set.
    pub(crate) fn current_sets(&self) -> u64 {
        self.current_sets
    }

    /// The items, seq 0 = home.
    pub(crate) fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// Number of items, home included.
    pub(crate) fn len(&self) -> usize {
        self.items.len()
    }

    /// Replaces the mission with a completed upload. With a fixed home, seq 0 becomes that home.
    /// An empty upload clears the mission (home stays).
    pub(crate) fn replace(&mut self, mut items: Vec<MissionItem>) {
        if items.is_empty() {
            self.clear();
            return;
        }
        if let Some(home) = self.fixed_home {
            items[0] = home_item(home);
        }
        self.items = items;
        self.mission_changes += 1;
        self.generation += 1;
    }

    /// Removes everything but home (everything, without home).
    fn clear(&mut self) {
        self.items.truncate(self.kept());
        self.current = None;
        self.mission_changes += 1;
        self.generation += 1;
    }

    /// Empties a list (the mission keeps home).
    pub(crate) fn clear_list(&mut self, list: List) {
        match list {
            List::Mission => self.clear(),
            List::Fence => self.fence.clear(),
            List::Rally => self.rally.clear(),
        }
        self.generation += 1;
    }

    /// A counter that changes whenever the mission does.
    pub(crate) fn generation(&self) -> u64 {
        self.generation
    }
}
