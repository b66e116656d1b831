//! Reading missions written by us or by other ground stations: QGC WPL 110 and QGroundControl `.plan`.
//!
//! Both parsers return the items in MAVLink order with seq 0 = home, ArduPilot's layout (a `.plan`'s
//! `plannedHomePosition` becomes item 0 and its items follow from seq 1), so the same mission gives the
//! same items whichever file it came in. Errors say which line (WPL) or which item and key (`.plan`).
//! Every item passes `crate::mission::validate::validate_item`, the same check `upload` makes.

mod error;
mod plan;
mod plan_fence;
mod wpl;

pub use error::ImportError;
pub use plan::parse_plan;
pub use plan_fence::parse_plan_fence;
pub use wpl::parse_wpl;

use crate::geo::LatLon;
use crate::mission::MissionItem;

/// A mission file format that we read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// QGC WPL 110.
    Wpl,
    /// QGroundControl `.plan`.
    Plan,
}

impl FileKind {
    /// Tells the format from the file name's extension, else from the first bytes of the text.
    pub fn detect(file_name: &str, text: &str) -> Option<FileKind> {
        let ext = file_name
            .rsplit_once('.')
            .map(|(_, e)| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("waypoints" | "wpl" | "txt" | "mission") => return Some(FileKind::Wpl),
            Some("plan") => return Some(FileKind::Plan),
            _ => {}
        }
        let head = text.trim_start_matches('\u{feff}').trim_start();
        if head.starts_with("QGC WPL") {
            Some(FileKind::Wpl)
        } else if head.starts_with('{') {
            Some(FileKind::Plan)
        } else {
            None
        }
    }
}

/// Parses a mission file of either kind; `file_name` (or the text itself) tells which.
pub fn parse_mission_file(file_name: &str, text: &str) -> Result<Vec<MissionItem>, ImportError> {
    match FileKind::detect(file_name, text) {
        Some(FileKind::Wpl) => parse_wpl(text),
        Some(FileKind::Plan) => parse_plan(text),
        None => Err(ImportError::UnknownFormat),
    }
}

/// Home's position: item 0's, unless it is 0, 0.
pub fn home_of(items: &[MissionItem]) -> Option<LatLon> {
    let h = items.first()?;
    (h.lat_deg != 0.0 || h.lon_deg != 0.0).then_some(LatLon {
        lat_deg: h.lat_deg,
        lon_deg: h.lon_deg,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_by_name_then_content() {
        assert_eq!(FileKind::detect("a.waypoints", "{"), Some(FileKind::Wpl));
        assert_eq!(FileKind::detect("a.PLAN", ""), Some(FileKind::Plan));
        assert_eq!(
            FileKind::detect("a", "\u{feff}QGC WPL 110\n"),
            Some(FileKind::Wpl)
        );
        assert_eq!(
            FileKind::detect("a.dat", "  {\"fileType\""),
            Some(FileKind::Plan)
        );
        assert_eq!(FileKind::detect("a.dat", "hello"), None);
        assert_eq!(
            parse_mission_file("x.kml", "<kml/>"),
            Err(ImportError::UnknownFormat)
        );
    }
}
