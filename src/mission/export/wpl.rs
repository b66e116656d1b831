//! QGC WPL 110, the `.waypoints` text format of Mission Planner, MAVProxy and QGroundControl.
//!
//! ```text
//! QGC WPL 110   (columns are separated by tabs, shown here as spaces)
//! 0  1  0  16  0  0  0  0  47.39769700  8.54565990  412.3  1
//! <INDEX> <CURRENT_WP> <COORD_FRAME> <COMMAND> <PARAM1> <PARAM2> <PARAM3> <PARAM4> <LAT> <LON> <ALT> <AUTOCONTINUE>
//! ```
//!
//! Twelve tab-separated columns, one item per line, line 2 being home (seq 0). QGroundControl splits on
//! tabs and wants exactly 12 fields; Mission Planner and MAVProxy split on any whitespace. Latitude and
//! longitude get 8 decimals (the format needs at least 7 for MAVLink's 1e-7°); parameters and
//! altitude the shortest decimal that reads back as the same `f32`; line ends are `\n`.

use std::io::{self, Write};

use super::no_neg_zero;
use crate::mission::MissionItem;

/// Writes `items` (seq 0 = home) as QGC WPL 110.
pub fn write_wpl<W: Write + ?Sized>(w: &mut W, items: &[MissionItem]) -> io::Result<()> {
    let mut out = String::with_capacity(64 + items.len() * 80);
    out.push_str("QGC WPL 110\n");
    for it in items {
        let p = it.params.map(no_neg_zero);
        out.push_str(&format!(
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.8}\t{:.8}\t{}\t{}\n",
            it.seq,
            u8::from(it.current),
            it.frame.0,
            it.command.0,
            p[0],
            p[1],
            p[2],
            p[3],
            it.lat_deg,
            it.lon_deg,
            no_neg_zero(it.alt_m),
            u8::from(it.autocontinue),
        ));
    }
    w.write_all(out.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::{Command, Frame};

    #[test]
    fn twelve_tab_separated_columns() {
        let items = vec![MissionItem {
            seq: 0,
            frame: Frame::GLOBAL,
            command: Command::NAV_WAYPOINT,
            current: true,
            autocontinue: true,
            params: [0.0, -0.0, 2.5, 0.0],
            lat_deg: 47.3977,
            lon_deg: -8.5,
            alt_m: 412.3,
        }];
        let mut buf = Vec::new();
        write_wpl(&mut buf, &items).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert_eq!(
            text,
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t2.5\t0\t47.39770000\t-8.50000000\t412.3\t1\n"
        );
    }
}
