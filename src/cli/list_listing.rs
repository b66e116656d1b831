//! Fence and rally lists as `antplan download --list fence|rally` prints them: a readable listing
//! (one line per item) or a JSON document. The mission itself is written as QGC WPL 110.

use std::fmt::Write as _;

use antplan::link::MissionList;
use antplan::mission::MissionItem;
use serde::Serialize;

/// One item of the JSON document.
#[derive(Serialize)]
struct JsonItem<'a> {
    seq: u16,
    command: u16,
    command_name: String,
    frame: u8,
    params: [f32; 4],
    lat_deg: f64,
    lon_deg: f64,
    alt_m: f32,
    #[serde(skip_serializing_if = "Option::is_none")]
    what: Option<&'a str>,
}

/// The JSON document: `{"list": "fence", "items": [...]}`.
#[derive(Serialize)]
struct JsonList<'a> {
    list: MissionList,
    items: Vec<JsonItem<'a>>,
}

fn what(command: u16) -> Option<&'static str> {
    Some(match command {
        5000 => "return point",
        5001 => "inclusion polygon vertex",
        5002 => "exclusion polygon vertex",
        5003 => "inclusion circle",
        5004 => "exclusion circle",
        5100 => "rally point",
        _ => return None,
    })
}

/// The list as pretty JSON (NaN params, which JSON cannot carry, become null).
pub fn to_json(list: MissionList, items: &[MissionItem]) -> serde_json::Result<String> {
    let doc = JsonList {
        list,
        items: items
            .iter()
            .map(|i| JsonItem {
                seq: i.seq,
                command: i.command.0,
                command_name: i.command.name(),
                frame: i.frame.0,
                params: i.params,
                lat_deg: i.lat_deg,
                lon_deg: i.lon_deg,
                alt_m: i.alt_m,
                what: what(i.command.0),
            })
            .collect(),
    };
    serde_json::to_string_pretty(&doc)
}

fn frame_name(frame: u8) -> &'static str {
    match frame {
        0 | 5 => "AMSL",
        3 | 6 => "above home",
        10 | 11 => "above terrain",
        _ => "frame",
    }
}

/// One line per item: seq, what it is, its number (vertex count, radius), position, altitude
/// for rally points.
pub fn listing(list: MissionList, items: &[MissionItem]) -> String {
    let mut out = format!("{list}: {} items\n", items.len());
    for i in items {
        let kind = what(i.command.0)
            .map(str::to_string)
            .unwrap_or_else(|| i.command.name());
        let detail = match i.command.0 {
            5001 | 5002 => format!("{} vertices", i.params[0]),
            5003 | 5004 => format!("radius {} m", i.params[0]),
            5100 => format!("{:.1} m {}", i.alt_m, frame_name(i.frame.0)),
            _ => String::new(),
        };
        let line = format!(
            "{:>4}  {:<24}  {:>12.7} {:>12.7}  {detail}",
            i.seq, kind, i.lat_deg, i.lon_deg
        );
        let _ = writeln!(out, "{}", line.trim_end());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use antplan::mission::{Command, Frame};

    fn item(seq: u16, command: u16, p1: f32, alt_m: f32) -> MissionItem {
        MissionItem {
            seq,
            frame: Frame::GLOBAL_RELATIVE_ALT,
            command: Command(command),
            current: false,
            autocontinue: true,
            params: [p1, 0.0, 0.0, f32::NAN],
            lat_deg: 46.5,
            lon_deg: 8.25,
            alt_m,
        }
    }

    #[test]
    fn listings_and_json_name_each_item() {
        let fence = [item(0, 5004, 30.0, 0.0), item(1, 5001, 3.0, 0.0)];
        let text = listing(MissionList::Fence, &fence);
        assert!(text.starts_with("fence: 2 items\n"), "{text}");
        assert!(
            text.contains("exclusion circle") && text.contains("radius 30 m"),
            "{text}"
        );
        assert!(text.contains("3 vertices"), "{text}");
        let rally = [item(0, 5100, 0.0, 40.0)];
        assert!(listing(MissionList::Rally, &rally).contains("40.0 m above home"));
        let json: serde_json::Value =
            serde_json::from_str(&to_json(MissionList::Rally, &rally).unwrap()).unwrap();
        assert_eq!(json["list"], "rally");
        assert_eq!(json["items"][0]["command_name"], "NAV_RALLY_POINT");
        assert!(json["items"][0]["params"][3].is_null());
    }
}
