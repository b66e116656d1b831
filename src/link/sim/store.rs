//! The simulated vehicle's stored mission: home at seq 0, as ArduPilot keeps it.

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

/// The mission in the vehicle's storage. Never empty: seq 0 is home.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionStore {
    items: Vec<MissionItem>,
    /// When set, every upload's seq 0 is replaced by this home, as ArduPilot does with its own.
    fixed_home: Option<HomePosition>,
    /// Incremented by every change, so observers copy the mission only when it changed.
    generation: u64,
}

impl MissionStore {
    /// A store holding only home: `fixed_home` if given, else (0°, 0°, 0 m) as ArduPilot reports
    /// before it has a position.
    pub fn new(fixed_home: Option<HomePosition>) -> MissionStore {
        let home = fixed_home.unwrap_or(HomePosition {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        });
        MissionStore {
            items: vec![home_item(home)],
            fixed_home,
            generation: 0,
        }
    }

    /// The items, seq 0 = home.
    pub fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// Number of items, home included.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Always false: home is always there.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Item `seq`.
    pub fn get(&self, seq: u16) -> Option<&MissionItem> {
        self.items.get(usize::from(seq))
    }

    /// Replaces the mission with a completed upload. With a fixed home, seq 0 becomes that home.
    /// An empty upload clears the mission (home stays).
    pub fn replace(&mut self, mut items: Vec<MissionItem>) {
        if items.is_empty() {
            self.clear();
            return;
        }
        if let Some(home) = self.fixed_home {
            items[0] = home_item(home);
        }
        self.items = items;
        self.generation += 1;
    }

    /// Removes everything but home.
    pub fn clear(&mut self) {
        self.items.truncate(1);
        self.generation += 1;
    }

    /// A counter that changes whenever the mission does.
    pub fn generation(&self) -> u64 {
        self.generation
    }
}
