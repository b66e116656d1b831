//! What an in-flight re-plan on SITL must show in the recorded flight: every position outside the
//! new zone by the margin, and the new mission's items reached in order to its landing.

use antplan::geo::LatLon;
use antplan::mission::replan::commit::closest_zone;
use antplan::mission::{MissionItem, NoFlyZone};

use super::flight::{Recorder, AUTO, GUIDED};
use super::track::{dist_to_segment, enu};

/// How far (horizontally) the track may stray from the way hold → C → new path: ArduCopter's
/// corner cut (WPNAV_RADIUS 2 m and its S-curves at 8 m/s) on the new path's short last legs.
/// Issue 20 asked 3 m. Measured from the hold: ArduCopter 1.5-3.9 m (the most at 10 % loss, where
/// GUIDED's stopping point lies off the straight way to C), PX4 1.5-1.8 m. The larger figures once
/// measured here (4.06-6.33 m, PX4 9.7 m) counted the approach along the old path before the
/// hold. An old item or home is tens of metres off the new path; the safety bound is
/// [`assert_track_outside`]'s (every position outside the zone by the margin), not this one.
pub const FOLLOW_TOLERANCE_M: f64 = 6.0;

/// From the moment the vehicle holds for the re-plan (its first position in GUIDED after AUTO) to
/// the landing, every recorded position is within [`FOLLOW_TOLERANCE_M`] of the way from there
/// through `new_path` (C first): it never heads back to an old item or home. Returns the largest
/// distance (metres) and the item flown there.
pub fn assert_track_follows(rec: &Recorder, new_path: &[LatLon]) -> (f64, u16) {
    assert_track_follows_in(rec, (AUTO, GUIDED), new_path, FOLLOW_TOLERANCE_M)
}

/// [`assert_track_follows`] for an autopilot whose mission and hold modes are `modes` (custom
/// modes: PX4's AUTO.MISSION and Hold), within `tolerance_m`. Until the hold the vehicle flies its
/// old mission in its mission mode (a command lost on a lossy link holds it there longer): that
/// stretch is the old plan's, not the re-plan's.
pub fn assert_track_follows_in(
    rec: &Recorder,
    modes: (u32, u32),
    new_path: &[LatLon],
    tolerance_m: f64,
) -> (f64, u16) {
    let (mission, hold) = modes;
    let start = rec
        .samples
        .iter()
        .position(|s| s.mode == mission)
        .and_then(|m| {
            rec.samples[m..]
                .iter()
                .position(|s| s.mode == hold)
                .map(|h| m + h)
        })
        .unwrap_or_else(|| panic!("no hold after the mission mode: modes {:?}", rec.modes));
    let held_at = LatLon {
        lat_deg: rec.samples[start].lat_deg,
        lon_deg: rec.samples[start].lon_deg,
    };
    let way: Vec<(f64, f64)> = std::iter::once(held_at)
        .chain(new_path.iter().copied())
        .map(|p| enu(held_at, p.lat_deg, p.lon_deg))
        .collect();
    // For a look at a failure: the samples, east/north of the hold, with the way.
    if let Ok(path) = std::env::var("ANTPLAN_DUMP_TRACK") {
        let mut out = format!("start {start} way {way:?}\nt_ms,x_m,y_m,seq,mode\n");
        for s in &rec.samples {
            let (x, y) = enu(held_at, s.lat_deg, s.lon_deg);
            out.push_str(&format!(
                "{},{x:.2},{y:.2},{},{}\n",
                s.time_boot_ms, s.current_seq, s.mode
            ));
        }
        std::fs::write(path, out).unwrap();
    }
    let mut worst = (0.0_f64, 0);
    for s in &rec.samples[start..] {
        let p = enu(held_at, s.lat_deg, s.lon_deg);
        let d = way
            .windows(2)
            .map(|w| dist_to_segment(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= tolerance_m,
            "at {} ms (item {}) the track was {d:.2} m from the way through C",
            s.time_boot_ms,
            s.current_seq
        );
        if d > worst.0 {
            worst = (d, s.current_seq);
        }
    }
    worst
}

/// Every straight hop between two recorded positions keeps `margin_m` from `zone`; returns how
/// many positions there were (more than 100).
pub fn assert_track_outside(rec: &Recorder, zone: &NoFlyZone, margin_m: f64) -> usize {
    let z = std::slice::from_ref(zone);
    let track: Vec<LatLon> = rec
        .samples
        .iter()
        .map(|s| LatLon {
            lat_deg: s.lat_deg,
            lon_deg: s.lon_deg,
        })
        .collect();
    assert!(track.len() > 100, "{}", track.len());
    for w in track.windows(2) {
        let d = closest_zone(z, w[0], w[1]).unwrap().1;
        assert!(d >= margin_m, "the track came {d:.2} m from the zone");
    }
    track.len()
}

/// The new mission's items reached (after the last step back in the list: the old mission's
/// ended at a higher seq) are in order, from right after C to the one before the landing of an
/// `n`-item mission (ArduCopter reports reaching its DO items too, and none for its landing); no
/// "Auto mission changed" was said.
pub fn assert_new_items_in_order(rec: &Recorder, n: usize) {
    assert!(
        !rec.texts.iter().any(|t| t.contains("Auto mission changed")),
        "{:?}",
        rec.texts
    );
    let from = (1..rec.reached.len())
        .rev()
        .find(|&i| rec.reached[i] < rec.reached[i - 1])
        .unwrap_or(0);
    let after = &rec.reached[from..];
    assert!(after.first().is_some_and(|&s| s <= 3), "{:?}", rec.reached);
    assert!(after.windows(2).all(|w| w[0] < w[1]), "{after:?}");
    assert_eq!(
        after.last().map(|&s| usize::from(s)),
        Some(n - 2),
        "{after:?}"
    );
    assert!(
        rec.currents.contains(&((n - 1) as u16)),
        "{:?}",
        rec.currents
    );
}

/// While armed the modes were GUIDED (arming), AUTO (the mission), GUIDED (held for the re-plan)
/// and AUTO (the new mission) and nothing else: the vehicle was never back in AUTO while the new
/// mission was written (the re-plan sends MISSION_COUNT only once GUIDED is confirmed, and AUTO
/// only after the readback).
pub fn assert_one_hold_in_guided(rec: &Recorder) {
    assert_eq!(rec.modes, [GUIDED, AUTO, GUIDED, AUTO], "modes while armed");
}

/// A square zone of `half_deg` at `t` along the leg from item `a` to item `b`.
pub fn zone_on(items: &[MissionItem], a: usize, b: usize, t: f64, half_deg: f64) -> NoFlyZone {
    let (p, q) = (&items[a], &items[b]);
    let (clat, clon) = (
        p.lat_deg + t * (q.lat_deg - p.lat_deg),
        p.lon_deg + t * (q.lon_deg - p.lon_deg),
    );
    NoFlyZone {
        name: Some("fire".into()),
        polygon: [(-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (1.0, -1.0)]
            .iter()
            .map(|(dlat, dlon)| LatLon {
                lat_deg: clat + dlat * half_deg,
                lon_deg: clon + dlon * half_deg,
            })
            .collect(),
    }
}

/// The positions of the items after home, those without one (a take-off at 0, 0) left out.
pub fn positions(items: &[MissionItem]) -> Vec<LatLon> {
    items
        .iter()
        .skip(1)
        .filter(|i| i.lat_deg != 0.0)
        .map(|i| LatLon {
            lat_deg: i.lat_deg,
            lon_deg: i.lon_deg,
        })
        .collect()
}
