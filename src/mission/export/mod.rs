//! Writing a mission for a dry run or another tool: QGC WPL 110, QGroundControl `.plan`, GeoJSON, CSV.
//!
//! Every writer takes an `impl Write`; the CLI decides where the bytes go. Positions are written with
//! 8 decimals (WPL, CSV) or as exact JSON numbers, altitudes as the shortest decimal of their `f32`,
//! so that a file read back gives the very same items.

mod csv;
mod geojson;
mod plan;
mod wpl;

use std::io::{self, Write};

pub(crate) use csv::write_csv;
pub use csv::CSV_HEADER;
pub(crate) use geojson::{circle_vertices, write_geojson};
pub(crate) use plan::{write_plan, PlanOptions};
pub use wpl::write_wpl;

use crate::mission::fence::FencePlan;
use crate::mission::{BuiltMission, NoFlyZone};

/// What a mission has beside its items, for the formats that carry it.
#[derive(Debug, Clone, Copy, Default)]
pub struct Extras<'a> {
    /// The fence and rally points (`.plan` `geoFence`/`rallyPoints`, GeoJSON features).
    pub fence: Option<&'a FencePlan>,
    /// The no-fly zones (GeoJSON features).
    pub no_fly: &'a [NoFlyZone],
    /// The MAV_AUTOPILOT a `.plan` says it is for (`firmwareType`; `None`: 3, ArduPilot; 12 is
    /// PX4), so that QGroundControl opens it for that firmware.
    pub firmware_type: Option<u8>,
}

/// An export format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// QGC WPL 110 (`.waypoints`), read by Mission Planner, MAVProxy and QGroundControl.
    Wpl,
    /// QGroundControl's JSON `.plan`.
    Plan,
    /// A GeoJSON FeatureCollection: the flown 3-D path and a point per item.
    GeoJson,
    /// One row per item with terrain and clearance.
    Csv,
}

impl Format {
    /// Every format.
    pub(crate) const ALL: [Format; 4] = [Format::Wpl, Format::Plan, Format::GeoJson, Format::Csv];

    /// The name used on the command line.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Format::Wpl => "wpl",
            Format::Plan => "plan",
            Format::GeoJson => "geojson",
            Format::Csv => "csv",
        }
    }

    /// The usual file extension.
    #[cfg(test)]
    pub(crate) fn extension(self) -> &'static str {
        match self {
            Format::Wpl => "waypoints",
            Format::Plan => "plan",
            Format::GeoJson => "geojson",
            Format::Csv => "csv",
        }
    }

    /// The format a file extension (without the dot, any case) suggests.
    pub fn from_extension(ext: &str) -> Option<Format> {
        match ext.to_ascii_lowercase().as_str() {
            "waypoints" | "wpl" | "txt" | "mission" => Some(Format::Wpl),
            "plan" => Some(Format::Plan),
            "geojson" | "json" => Some(Format::GeoJson),
            "csv" => Some(Format::Csv),
            _ => None,
        }
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Format::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown format `{s}` (expected wpl, plan, geojson or csv)"))
    }
}

/// Writes `mission` in `format`, without fence, rally points or no-fly zones.
pub fn write(format: Format, mission: &BuiltMission, w: &mut dyn Write) -> io::Result<()> {
    write_with(format, mission, &Extras::default(), w)
}

/// Writes `mission` in `format` with what `extras` holds where the format carries it (`.plan`:
/// fence and rally points; GeoJSON: fence zones, no-fly zones and rally points; WPL has no room
/// for them: [`write_fence_wpl`] and [`write_rally_wpl`] write them as files of their own).
pub fn write_with(
    format: Format,
    mission: &BuiltMission,
    extras: &Extras<'_>,
    w: &mut dyn Write,
) -> io::Result<()> {
    match format {
        Format::Wpl => write_wpl(w, &mission.items),
        Format::Plan => {
            let defaults = PlanOptions::for_mission(mission);
            let opts = PlanOptions {
                fence: extras.fence.cloned(),
                firmware_type: extras.firmware_type.unwrap_or(defaults.firmware_type),
                ..defaults
            };
            write_plan(w, &mission.items, &opts)
        }
        Format::GeoJson => write_geojson(w, mission, extras),
        Format::Csv => write_csv(w, mission),
    }
}

/// The fence as QGC WPL 110 lines of MAV_MISSION_TYPE_FENCE items (seq from 0, no home): the file
/// MAVProxy's `fence load` reads today (pymavlink mavwp.py `MissionItemProtocol_Fence.load` takes
/// this format; its older "lat lon" per line format holds only one inclusion polygon and a return
/// point, no exclusions or circles).
pub fn write_fence_wpl<W: Write + ?Sized>(w: &mut W, fence: &FencePlan) -> io::Result<()> {
    write_wpl(w, &fence.fence_items().map_err(io::Error::other)?)
}

/// The rally points as QGC WPL 110 lines of MAV_MISSION_TYPE_RALLY items (seq from 0): what
/// MAVProxy's `rally load` reads (mavwp.py `MissionItemProtocol_Rally.load`).
pub fn write_rally_wpl<W: Write + ?Sized>(w: &mut W, fence: &FencePlan) -> io::Result<()> {
    write_wpl(w, &fence.rally_items().map_err(io::Error::other)?)
}

/// Metres for display, to the millimetre (altitudes are `f32` values widened to `f64`: without this a
/// file would show 1305.47998046875 for 1305.48).
fn mm(x: f64) -> f64 {
    no_neg_zero_f64((x * 1000.0).round() / 1000.0)
}

/// A clearance for display, rounded *down* to the millimetre so that it never looks better than it is.
fn mm_down(x: f64) -> f64 {
    no_neg_zero_f64((x * 1000.0 + 1e-6).floor() / 1000.0)
}

fn no_neg_zero_f64(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x
    }
}

/// `-0` prints as "-0": write zeros as zeros.
fn no_neg_zero(x: f32) -> f32 {
    if x == 0.0 {
        0.0
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_extensions() {
        for f in Format::ALL {
            assert_eq!(f.name().parse::<Format>().unwrap(), f);
            assert_eq!(Format::from_extension(f.extension()), Some(f));
        }
        assert!("kml".parse::<Format>().unwrap_err().contains("kml"));
        assert_eq!(Format::from_extension("WAYPOINTS"), Some(Format::Wpl));
    }
}
