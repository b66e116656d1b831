//! The QGC WPL 110 parser, tolerant of what other tools write.
//!
//! Accepted: a UTF-8 byte-order mark, `\r\n` or `\n` line ends, leading and trailing whitespace,
//! columns separated by tabs or spaces (Mission Planner and MAVProxy read both), blank lines and `#`
//! comment lines (MAVProxy writes them), `nan` parameters, and Mission Planner's home line with command
//! 0 (read as NAV_WAYPOINT, as MAVProxy does). Refused, with the line number: another header, a row
//! without exactly 12 columns, a field that is not a number of its column's type, indices that are not
//! 0, 1, 2, ... in order, and global positions out of range.

use super::ImportError;
use crate::escape::quote_input;
use crate::mission::validate::validate_item;
use crate::mission::{Command, Frame, MissionItem};

const COLUMNS: [&str; 12] = [
    "INDEX",
    "CURRENT_WP",
    "COORD_FRAME",
    "COMMAND",
    "PARAM1",
    "PARAM2",
    "PARAM3",
    "PARAM4",
    "LAT",
    "LON",
    "ALT",
    "AUTOCONTINUE",
];

fn field<T: std::str::FromStr>(fields: &[&str], k: usize, line: usize) -> Result<T, ImportError> {
    fields[k].parse::<T>().map_err(|_| ImportError::Wpl {
        line,
        reason: format!(
            "column {} ({}): `{}` is not a valid {}",
            k + 1,
            COLUMNS[k],
            quote_input(fields[k], 40),
            match k {
                0 | 3 => "unsigned integer",
                1 | 11 => "0 or 1",
                2 => "MAV_FRAME number",
                _ => "number",
            }
        ),
    })
}

fn flag(fields: &[&str], k: usize, line: usize) -> Result<bool, ImportError> {
    match field::<u8>(fields, k, line)? {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(ImportError::Wpl {
            line,
            reason: format!(
                "column {} ({}): `{}` must be 0 or 1",
                k + 1,
                COLUMNS[k],
                quote_input(fields[k], 40)
            ),
        }),
    }
}

/// Parses a QGC WPL 110 file into items (seq 0 = home).
pub fn parse_wpl(text: &str) -> Result<Vec<MissionItem>, ImportError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let header = lines.next().map(|(_, l)| l).unwrap_or("");
    if header != "QGC WPL 110" {
        let reason = if header.starts_with("QGC WPL") {
            format!(
                "`{}` is not supported: only QGC WPL 110 is read",
                quote_input(header, 40)
            )
        } else {
            format!(
                "expected the header `QGC WPL 110`, found `{}`",
                quote_input(header, 40)
            )
        };
        return Err(ImportError::Wpl { line: 1, reason });
    }
    let mut items: Vec<MissionItem> = Vec::new();
    for (line, text) in lines {
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = text.split_whitespace().collect();
        if fields.len() != COLUMNS.len() {
            return Err(ImportError::Wpl {
                line,
                reason: format!(
                    "expected 12 columns (INDEX CURRENT_WP COORD_FRAME COMMAND PARAM1..4 LAT LON ALT AUTOCONTINUE), found {}",
                    fields.len()
                ),
            });
        }
        let seq: u16 = field(&fields, 0, line)?;
        if usize::from(seq) != items.len() {
            return Err(ImportError::Wpl {
                line,
                reason: format!(
                    "index {seq} out of order: expected {} (items are numbered 0, 1, 2, ... from home)",
                    items.len()
                ),
            });
        }
        let current = flag(&fields, 1, line)?;
        let frame = Frame(field(&fields, 2, line)?);
        let mut command = Command(field(&fields, 3, line)?);
        if seq == 0 && command.0 == 0 {
            // Mission Planner writes home with command 0.
            command = Command::NAV_WAYPOINT;
        }
        let mut params = [0f32; 4];
        for (k, p) in params.iter_mut().enumerate() {
            *p = field(&fields, 4 + k, line)?;
        }
        let lat_deg: f64 = field(&fields, 8, line)?;
        let lon_deg: f64 = field(&fields, 9, line)?;
        let alt_m: f32 = field(&fields, 10, line)?;
        let autocontinue = flag(&fields, 11, line)?;
        let item = MissionItem {
            seq,
            frame,
            command,
            current,
            autocontinue,
            params,
            lat_deg,
            lon_deg,
            alt_m,
        };
        validate_item(&item).map_err(|problem| ImportError::Wpl {
            line,
            reason: problem.to_string(),
        })?;
        items.push(item);
    }
    if items.is_empty() {
        return Err(ImportError::Empty);
    }
    Ok(items)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const MP: &str = "QGC WPL 110\r\n\
        0\t1\t0\t0\t0\t0\t0\t0\t-35.363262\t149.165237\t584.090000\t1\r\n\
        1\t0\t3\t22\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t20.000000\t1 \r\n\
        2\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t-35.36 149.17\t100.000000\t1\r\n\
        \r\n";

    #[test]
    fn reads_mission_planner_files() {
        let items = parse_wpl(MP).unwrap();
        assert_eq!(items.len(), 3);
        assert_eq!(items[0].command, Command::NAV_WAYPOINT);
        assert!(items[0].current);
        assert_eq!(items[1].command, Command::NAV_TAKEOFF);
        assert_eq!(items[2].frame, Frame::GLOBAL_RELATIVE_ALT);
        assert_eq!(
            (items[2].lat_deg, items[2].lon_deg, items[2].alt_m),
            (-35.36, 149.17, 100.0)
        );
    }

    #[test]
    fn comments_bom_and_nan() {
        let t = "\u{feff}QGC WPL 110\n# home\n0 1 0 16 0 0 0 nan 1 2 3 1\n";
        let items = parse_wpl(t).unwrap();
        assert!(items[0].params[3].is_nan());
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\n").unwrap_err();
        assert_eq!(e.to_string(), "line 2: expected 12 columns (INDEX CURRENT_WP COORD_FRAME COMMAND PARAM1..4 LAT LON ALT AUTOCONTINUE), found 11");
        let e = parse_wpl("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3 1\n\n1 0 3 16 0 0 0 0 abc 2 3 1\n")
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 4: column 9 (LAT): `abc` is not a valid number"
        );
        let e = parse_wpl("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3 1\n2 0 3 16 0 0 0 0 1 2 3 1\n")
            .unwrap_err();
        assert!(
            e.to_string().starts_with("line 3: index 2 out of order"),
            "{e}"
        );
        let e = parse_wpl("QGC WPL 100\n").unwrap_err();
        assert!(e.to_string().contains("only QGC WPL 110"), "{e}");
        let e = parse_wpl("hello").unwrap_err();
        assert!(
            e.to_string().starts_with("line 1: expected the header"),
            "{e}"
        );
        let e = parse_wpl("QGC WPL 110\n0 1 0 16 0 0 0 0 91 2 3 1\n").unwrap_err();
        assert!(e.to_string().starts_with("line 2: latitude 91"), "{e}");
        let e = parse_wpl("QGC WPL 110\n0 2 0 16 0 0 0 0 1 2 3 1\n").unwrap_err();
        assert!(e.to_string().contains("must be 0 or 1"), "{e}");
        assert_eq!(parse_wpl("QGC WPL 110\r\n\r\n"), Err(ImportError::Empty));
        assert!(parse_wpl("").is_err());
    }

    proptest! {
        /// Any text: an error or items, never a panic.
        #[test]
        fn never_panics(s in "\\PC*") {
            let _ = parse_wpl(&s);
            let _ = parse_wpl(&format!("QGC WPL 110\n{s}"));
        }

        /// Lines of plausible tokens in random numbers.
        #[test]
        fn never_panics_on_row_soup(rows in proptest::collection::vec(
            proptest::collection::vec(prop_oneof![
                Just("0".to_string()), Just("1".to_string()), Just("-1".to_string()),
                Just("nan".to_string()), Just("65536".to_string()), Just("1e309".to_string()),
                Just("47.5".to_string()), Just("x".to_string())], 0..14), 0..6)) {
            let text = std::iter::once("QGC WPL 110".to_string())
                .chain(rows.iter().map(|r| r.join("\t")))
                .collect::<Vec<_>>()
                .join("\n");
            let _ = parse_wpl(&text);
        }
    }
}
