//! PX4 tier: a mission replaced in flight on PX4 SIH by the in-flight sequence
//! (`antplan::link::inflight` with PX4's modes: Hold, upload, readback, DO_SET_MISSION_CURRENT in
//! PX4's seqs, AUTO.MISSION), as `sitl_inflight` replaces one on ArduCopter. PX4 flies
//! paper-30x30 in AUTO.MISSION; mid-flight its mission is replaced, over PX4's onboard (API) link,
//! by the same mission with every waypoint 11 m further north; the sequence must confirm its five
//! steps, and PX4 must then fly the new items in order from the first one after the take-off,
//! land and disarm, in AUTO.MISSION, Hold (confirmed by the sequence), AUTO.MISSION and no other
//! mode.
//!
//! Runs when `ANTPLAN_PX4_DIR` is set; `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use std::time::Duration;

use antplan::link::inflight::{Hold, Step};
use antplan::link::modes::Autopilot;
use antplan::link::ops;
use antplan::mission::Command;
use px4_support::flight::{self as px4_flight, PX4_AUTO_MISSION, PX4_HOLD};
use sitl_support::flight::Gcs;
use sitl_support::mission::plan;

const SPEEDUP: u32 = 3;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn a_mission_replaced_in_flight_on_px4_holds_in_hold_and_flies_the_new_items() {
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(
        &sitl_support::root().join("missions/paper-30x30.yaml"),
        dir.path(),
    );
    let (px4, mut link, vehicle) = px4_flight::with_mission(&planned, SPEEDUP).await;
    let (mut api, api_vehicle) = px4_flight::api_link(&px4).await;
    let opts = sitl_support::upload_options();

    let mut gcs = Gcs::new(&mut link, vehicle);
    let modes_from = px4_flight::start_mission(&mut gcs).await;
    // Our item 4 is PX4's 3.
    gcs.wait_for("item 4", Duration::from_secs(120), |r| r.current_seq >= 3)
        .await;
    let reached_before = gcs.rec.reached.len();

    let mut shifted = planned.items.clone();
    for item in shifted.iter_mut().skip(1) {
        if item.command == Command::NAV_WAYPOINT || item.command == Command::NAV_LAND {
            item.lat_deg += 1e-4;
        }
    }
    let mut quiet = |_: &[antplan::link::inflight::StepRecord], _| {};
    let replacing = ops::replace_in_flight(
        &mut api,
        &api_vehicle,
        &shifted,
        &opts,
        Hold::OffMission(Autopilot::Px4),
        &mut quiet,
    );
    // The steps take a second or two; the ground-station link keeps what PX4 sends meanwhile.
    let report = replacing
        .await
        .unwrap_or_else(|e| panic!("link: {e}"))
        .unwrap_or_else(|f| panic!("{f}\n{}", px4.log_text()));
    let landed = |r: &sitl_support::flight::Recorder| r.was_armed && r.was_in_air && !r.armed;
    gcs.wait_for("the end of the flight", Duration::from_secs(300), landed)
        .await;
    for s in &report.in_flight {
        eprintln!(
            "in flight: {} done in {:.2} s: {}",
            s.step, s.took_s, s.note
        );
    }
    let steps: Vec<Step> = report.in_flight.iter().map(|s| s.step).collect();
    assert_eq!(
        steps,
        [
            Step::Hold,
            Step::Upload,
            Step::Verify,
            Step::SetCurrent,
            Step::Auto
        ]
    );
    assert!(report.home_stripped);
    let rec = std::mem::take(&mut gcs.rec);
    // The first item to fly is ours after the take-off and the speed change (the first
    // navigation item): PX4's seq one less.
    let first = antplan::link::inflight::first_item_to_fly(&shifted).unwrap() - 1;
    let mut after: Vec<u16> = rec.reached[reached_before..].to_vec();
    after.dedup();
    let from = after.iter().position(|&s| s == first);
    eprintln!(
        "reached after the replacement {after:?}, modes {:?}",
        rec.modes
    );
    let Some(from) = from else {
        panic!("PX4's seq {first} never reached after the replacement: {after:?}");
    };
    let flown = &after[from..];
    assert!(flown.windows(2).all(|w| w[0] + 1 == w[1]), "{after:?}");
    // PX4 reports reaching its landing: the last item.
    assert_eq!(
        flown.last().map(|&s| usize::from(s)),
        Some(shifted.len() - 2),
        "{after:?}"
    );
    // The hold is confirmed by PX4's heartbeat on the API link (the `hold` step); it can last
    // less than the 1 s between heartbeats, so this link may not see it: AUTO.MISSION, perhaps
    // one Hold, AUTO.MISSION, and no other mode.
    let modes = &rec.modes[modes_from..];
    assert!(
        modes == [PX4_AUTO_MISSION] || modes == [PX4_AUTO_MISSION, PX4_HOLD, PX4_AUTO_MISSION],
        "modes while flying {modes:?}; {}",
        rec.said()
    );
    // The new waypoints, not the old ones, were flown: the closest approach to each new one
    // after the replacement is within 3 m (the old ones lie 11 m south).
    for it in shifted[usize::from(first) + 2..]
        .iter()
        .filter(|i| i.command == Command::NAV_WAYPOINT)
    {
        let closest = rec
            .samples
            .iter()
            .filter(|s| s.current_seq == it.seq - 1)
            .map(|s| {
                let (dx, dy) = sitl_support::track::enu(
                    antplan::geo::LatLon {
                        lat_deg: it.lat_deg,
                        lon_deg: it.lon_deg,
                    },
                    s.lat_deg,
                    s.lon_deg,
                );
                dx.hypot(dy)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(closest < 3.0, "new item {}: closest {closest:.2} m", it.seq);
    }
    drop(px4);
}
