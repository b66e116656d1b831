//! Seq 0 of a mission downloaded from a vehicle that keeps no home item (PX4): a QGC WPL file
//! always starts with home, so the ground station makes that row from the vehicle's
//! HOME_POSITION (asked for with MAV_CMD_REQUEST_MESSAGE), else from the first item with a
//! position; and the frames a WPL file uses (the `_INT` frames a vehicle reads back as their
//! float twins). The choice is pure (`home_row`); [`request_home_position`] asks the vehicle.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage, COMMAND_LONG_DATA, HOME_POSITION_DATA};

use super::driver::Link;
use super::error::LinkError;
use super::vehicle::Vehicle;
use crate::mission::{Frame, MissionItem};

/// A vehicle's home as HOME_POSITION reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomePosition {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude, metres AMSL.
    pub alt_m: f32,
}

impl HomePosition {
    /// From the message's fields (degrees × 1e7, millimetres AMSL).
    fn from_message(m: &HOME_POSITION_DATA) -> HomePosition {
        HomePosition {
            lat_deg: f64::from(m.latitude) * 1e-7,
            lon_deg: f64::from(m.longitude) * 1e-7,
            alt_m: m.altitude as f32 / 1000.0,
        }
    }
}

/// Where a downloaded file's home row (seq 0) came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HomeRowSource {
    /// The vehicle's own seq 0 (ArduPilot keeps its home there).
    Vehicle,
    /// The vehicle's HOME_POSITION.
    HomePosition,
    /// The position of this item (seq in the file): the vehicle sent no HOME_POSITION.
    FirstItem(u16),
    /// Nothing had a position (an empty mission, no HOME_POSITION): 0°, 0°, 0 m.
    Unknown,
}

impl HomeRowSource {
    /// In words, for the download's report.
    pub fn describe(self) -> String {
        match self {
            HomeRowSource::Vehicle => "the vehicle's own home item".into(),
            HomeRowSource::HomePosition => "the vehicle's HOME_POSITION".into(),
            HomeRowSource::FirstItem(seq) => format!(
                "item {seq}'s position (the vehicle sent no HOME_POSITION; its altitude is not \
                 the ground's)"
            ),
            HomeRowSource::Unknown => {
                "0°, 0°, 0 m (no HOME_POSITION and no item with a position)".into()
            }
        }
    }
}

/// Whether `item` holds a position a home row can take (a global frame, not 0°, 0°).
fn has_position(item: &MissionItem) -> bool {
    let global = matches!(
        item.frame.canonical(),
        Frame::GLOBAL | Frame::GLOBAL_RELATIVE_ALT | Frame::GLOBAL_TERRAIN_ALT
    );
    global && (item.lat_deg != 0.0 || item.lon_deg != 0.0)
}

/// The home row for `items` (the vehicle's list, without home; seqs are the file's, from 1):
/// `home` when the vehicle reported it, else the first item with a position (its altitude only
/// when it is absolute, AMSL; 0 otherwise), else 0°, 0°, 0 m.
pub(crate) fn home_row(
    home: Option<HomePosition>,
    items: &[MissionItem],
) -> (MissionItem, HomeRowSource) {
    let row = MissionItem::home;
    if let Some(h) = home {
        return (
            row(h.lat_deg, h.lon_deg, h.alt_m),
            HomeRowSource::HomePosition,
        );
    }
    match items.iter().zip(1u16..).find(|(i, _)| has_position(i)) {
        Some((i, seq)) => {
            let alt = if i.frame.canonical() == Frame::GLOBAL {
                i.alt_m
            } else {
                0.0
            };
            (
                row(i.lat_deg, i.lon_deg, alt),
                HomeRowSource::FirstItem(seq),
            )
        }
        None => (row(0.0, 0.0, 0.0), HomeRowSource::Unknown),
    }
}

/// The frames a QGC WPL file uses: each `_INT` frame as its float twin (5 -> 0, 6 -> 3, 11 -> 10).
pub(crate) fn wpl_frames(items: &mut [MissionItem]) {
    for item in items {
        item.frame = item.frame.canonical();
    }
}

/// Asks `vehicle` for HOME_POSITION (MAV_CMD_REQUEST_MESSAGE, param 1 = 242) and waits `wait` at
/// most for it; `None` when none came (no GPS fix yet, or a vehicle that does not answer).
pub async fn request_home_position(
    link: &mut Link,
    vehicle: &Vehicle,
    wait: Duration,
) -> Result<Option<HomePosition>, LinkError> {
    let peers = link.peers(vehicle);
    link.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: peers.target_system,
        target_component: peers.target_component,
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: 242.0,
        ..Default::default()
    }))
    .await?;
    let deadline = Instant::now() + wait;
    while let Some((header, msg)) = link.recv_until(deadline).await? {
        if let MavMessage::HOME_POSITION(h) = msg {
            if header.system_id == u32::from(vehicle.system) {
                return Ok(Some(HomePosition::from_message(&h)));
            }
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::Command;

    fn item(frame: Frame, lat_deg: f64, alt_m: f32) -> MissionItem {
        MissionItem {
            seq: 0,
            frame,
            command: Command::NAV_WAYPOINT,
            current: false,
            autocontinue: true,
            params: [0.0; 4],
            lat_deg,
            lon_deg: 8.5,
            alt_m,
        }
    }

    #[test]
    fn the_home_row_comes_from_home_position_first() {
        let items = [item(Frame::GLOBAL_INT, 47.0, 450.0)];
        let home = HomePosition {
            lat_deg: 46.9,
            lon_deg: 8.4,
            alt_m: 418.9,
        };
        let (row, from) = home_row(Some(home), &items);
        assert_eq!(from, HomeRowSource::HomePosition);
        assert_eq!((row.lat_deg, row.lon_deg, row.alt_m), (46.9, 8.4, 418.9));
        assert_eq!((row.seq, row.frame, row.current), (0, Frame::GLOBAL, true));
    }

    #[test]
    fn without_home_position_the_first_item_with_a_position_is_home() {
        // A DO_ command (frame MISSION, 0°, 0°) first: skipped.
        let items = [
            item(Frame::MISSION, 0.0, 0.0),
            item(Frame::GLOBAL_RELATIVE_ALT_INT, 47.0, 30.0),
            item(Frame::GLOBAL, 47.1, 450.0),
        ];
        let (row, from) = home_row(None, &items);
        assert_eq!(from, HomeRowSource::FirstItem(2));
        // A relative altitude is not AMSL: 0.
        assert_eq!((row.lat_deg, row.alt_m), (47.0, 0.0));
        let (row, from) = home_row(None, &items[2..]);
        assert_eq!((from, row.alt_m), (HomeRowSource::FirstItem(1), 450.0));
        let (row, from) = home_row(None, &items[..1]);
        assert_eq!((from, row.lat_deg), (HomeRowSource::Unknown, 0.0));
    }

    #[test]
    fn int_frames_become_the_frames_of_a_wpl_file() {
        let mut items = [
            item(Frame::GLOBAL_INT, 47.0, 1.0),
            item(Frame::GLOBAL_RELATIVE_ALT_INT, 47.0, 1.0),
            item(Frame::GLOBAL_TERRAIN_ALT_INT, 47.0, 1.0),
            item(Frame::MISSION, 0.0, 0.0),
        ];
        wpl_frames(&mut items);
        let frames: Vec<u8> = items.iter().map(|i| i.frame.0).collect();
        assert_eq!(frames, [0, 3, 10, 2]);
    }
}
