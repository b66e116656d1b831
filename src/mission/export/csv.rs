//! CSV: one row per item, with what it flies over.
//!
//! `seq,command,frame,lat_deg,lon_deg,alt_m,terrain_m,clearance_m`
//!
//! * `command` and `frame` are the MAV_CMD and MAV_FRAME numbers;
//! * `lat_deg`, `lon_deg` (8 decimals) and `alt_m` (in the item's frame) are those of the WPL export;
//! * `terrain_m` is the terrain elevation under the item, metres AMSL (to the millimetre);
//! * `clearance_m` is the lowest clearance of the leg that ends at the item (for the take-off, of its
//!   own spot), over every cell within half a cell of the leg, **rounded down** to the centimetre.
//!
//! Items without a position (DO_CHANGE_SPEED, RTL) leave the position, terrain and clearance empty.

use std::io::{self, Write};

use super::{mm, no_neg_zero};
use crate::mission::BuiltMission;

/// The header row.
pub const CSV_HEADER: &str = "seq,command,frame,lat_deg,lon_deg,alt_m,terrain_m,clearance_m";

/// Writes the mission as CSV.
pub fn write_csv<W: Write + ?Sized>(w: &mut W, m: &BuiltMission) -> io::Result<()> {
    let mut out = String::with_capacity(64 + m.items.len() * 64);
    out.push_str(CSV_HEADER);
    out.push('\n');
    for (it, info) in m.items.iter().zip(&m.info) {
        let (pos, alt, terrain) = match info.position {
            Some(_) => (
                format!("{:.8},{:.8}", it.lat_deg, it.lon_deg),
                format!("{}", no_neg_zero(it.alt_m)),
                info.terrain_m
                    .map(|t| format!("{}", mm(t)))
                    .unwrap_or_default(),
            ),
            None => (",".to_string(), String::new(), String::new()),
        };
        let clearance = info
            .clearance_m
            .map(|c| format!("{:.2}", (c * 100.0 + 1e-6).floor() / 100.0))
            .unwrap_or_default();
        out.push_str(&format!(
            "{},{},{},{pos},{alt},{terrain},{clearance}\n",
            it.seq, it.command.0, it.frame.0
        ));
    }
    w.write_all(out.as_bytes())
}
