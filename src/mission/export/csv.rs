//! CSV: one row per item, with what it flies over.
//!
//! `seq,command,frame,lat_deg,lon_deg,alt_m,terrain_m,clearance_m,elapsed_s,distance_m,climbed_m,descended_m`
//!
//! * `command` and `frame` are the MAV_CMD and MAV_FRAME numbers;
//! * `lat_deg`, `lon_deg` (8 decimals) and `alt_m` (in the item's frame) are those of the WPL export;
//! * `terrain_m` is the terrain elevation under the item, metres AMSL (to the millimetre);
//! * `clearance_m` is the lowest clearance of the leg that ends at the item (for the take-off, of its
//!   own spot), over every cell within half a cell of the leg, **rounded down** to the centimetre.
//!
//! * `elapsed_s`, `distance_m`, `climbed_m`, `descended_m`: from the start of the take-off to the
//!   moment the item is reached (for NAV_LAND and NAV_RETURN_TO_LAUNCH: touch-down), the flight
//!   time in seconds (one decimal), horizontal distance, total climb and total descent in metres
//!   (two decimals), as [`crate::mission::flight_time`] models them.
//!
//! Items without a position (DO_CHANGE_SPEED, RTL) leave the position, terrain and clearance empty;
//! DO_CHANGE_SPEED leaves the flight columns empty too.

use std::io::{self, Write};

use super::{mm, no_neg_zero};
use crate::mission::BuiltMission;

/// The header row.
pub const CSV_HEADER: &str = "seq,command,frame,lat_deg,lon_deg,alt_m,terrain_m,clearance_m,elapsed_s,distance_m,climbed_m,descended_m";

/// Per item, the flight so far when it is reached: (elapsed s, distance m, climbed m, descended m).
fn progress(m: &BuiltMission) -> Vec<Option<[f64; 4]>> {
    let f = &m.flight;
    let mut out = vec![None; m.items.len()];
    if let Some(first) = out.first_mut() {
        *first = Some([0.0; 4]);
    }
    let mut at = [f.takeoff_s, 0.0, f.takeoff_m, 0.0];
    if let Some(w) = m.waypoints.first() {
        if let Some(o) = out.get_mut(usize::from(w.seq)) {
            *o = Some(at);
        }
    }
    for l in &f.legs {
        at = [
            l.elapsed_s,
            at[1] + l.horizontal_m,
            at[2] + l.climb_m,
            at[3] + l.descent_m,
        ];
        if let Some(o) = out.get_mut(usize::from(l.to_seq)) {
            *o = Some(at);
        }
    }
    if let Some(last) = out.last_mut().filter(|_| m.items.len() > 1) {
        *last = Some([f.total_s, f.horizontal_m, f.climb_m, f.descent_m]);
    }
    out
}

/// Writes the mission as CSV.
pub(crate) fn write_csv<W: Write + ?Sized>(w: &mut W, m: &BuiltMission) -> io::Result<()> {
    let mut out = String::with_capacity(64 + m.items.len() * 64);
    out.push_str(CSV_HEADER);
    out.push('\n');
    let progress = progress(m);
    for ((it, info), done) in m.items.iter().zip(&m.info).zip(progress) {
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
        let flight = done
            .map(|[t, d, c, e]| format!("{t:.1},{d:.2},{c:.2},{e:.2}"))
            .unwrap_or_else(|| ",,,".into());
        out.push_str(&format!(
            "{},{},{},{pos},{alt},{terrain},{clearance},{flight}\n",
            it.seq, it.command.0, it.frame.0
        ));
    }
    w.write_all(out.as_bytes())
}
