//! What an in-flight re-plan on SITL must show in the recorded flight: every position outside the
//! new zone by the margin, and the new mission's items reached in order to its landing.

use antplan::geo::LatLon;
use antplan::mission::replan::commit::closest_zone;
use antplan::mission::NoFlyZone;

use super::flight::Recorder;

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
