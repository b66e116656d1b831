//! SITL tier: a mission replaced in flight on ArduCopter SITL by the in-flight sequence
//! (`antplan::link::inflight`: GUIDED, upload, readback, DO_SET_MISSION_CURRENT, AUTO). The
//! copter flies paper-30x30 in AUTO; mid-flight its mission is replaced by the same mission with
//! every waypoint 11 m further north; the sequence must confirm its five steps, ArduCopter must
//! not say "Auto mission changed" before or after it (during it, its messages go to the sequence,
//! which checks the mode by HEARTBEAT), and after AUTO the copter reaches the new items in order from
//! the first one after the take-off, lands and disarms. The mode checks are the sequence's own:
//! it confirms GUIDED by HEARTBEAT before the first MISSION_COUNT and aborts on any other mode.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::sitl_support;

use std::time::Duration;

use antplan::link::inflight::{Hold, Step};
use antplan::link::ops;
use antplan::mission::Command;
use sitl_support::flight::Gcs;
use sitl_support::mission::plan;
use sitl_support::{root, sitl_bin, upload_options, Sitl, SitlOptions};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_mission_replaced_in_flight_on_sitl_is_never_written_in_auto() {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join("missions/paper-30x30.yaml"), dir.path());
    let (lat, lon, alt) = planned.home();
    let mut sitl_opts = SitlOptions::at(lat, lon, alt);
    sitl_opts.speedup = 10;
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &sitl_opts).await;
    let opts = upload_options();
    ops::upload(&mut link, &vehicle, &planned.items, &opts, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", sitl.log_tail()));
    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.request_streams().await;
    gcs.arm_and_start().await;
    gcs.wait_for("item 4", Duration::from_secs(120), |r| r.current_seq >= 4)
        .await;
    let before = std::mem::take(&mut gcs.rec);
    drop(gcs);

    let mut shifted = planned.items.clone();
    for item in shifted.iter_mut().skip(1) {
        if item.command == Command::NAV_WAYPOINT || item.command == Command::NAV_LAND {
            item.lat_deg += 1e-4;
        }
    }
    let mut seen = Vec::new();
    let result = ops::replace_in_flight(
        &mut link,
        &vehicle,
        &shifted,
        &opts,
        Hold::OffMission(antplan::link::modes::Autopilot::ArduCopter),
        &mut |steps, _| {
            for s in steps.iter().skip(seen.len()) {
                eprintln!(
                    "in flight: {} done in {:.2} s: {}",
                    s.step, s.took_s, s.note
                );
                seen.push(s.step);
            }
        },
    )
    .await
    .unwrap_or_else(|e| panic!("link: {e}\n{}", sitl.log_tail()));
    let report = result.unwrap_or_else(|f| panic!("{f}\n{}", sitl.log_tail()));
    let steps: Vec<Step> = report.in_flight.iter().map(|s| s.step).collect();
    assert_eq!(
        steps,
        [
            Step::Guided,
            Step::Upload,
            Step::Verify,
            Step::SetCurrent,
            Step::Auto
        ]
    );
    let first = antplan::link::inflight::first_item_to_fly(&report.items).unwrap();

    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.record_until_disarmed(Duration::from_secs(240)).await;
    let rec = gcs.rec;
    eprintln!(
        "before: currents {:?}, reached {:?}; after: currents {:?}, reached {:?}; texts {:?}",
        before.currents, before.reached, rec.currents, rec.reached, rec.texts
    );
    assert!(
        !before
            .texts
            .iter()
            .chain(rec.texts.iter())
            .any(|t| t.contains("Auto mission changed")),
        "{:?} {:?}",
        before.texts,
        rec.texts
    );
    assert_eq!(rec.reached.first(), Some(&first), "{:?}", rec.reached);
    // ArduCopter reports no MISSION_ITEM_REACHED for its landing: the landing is the item it
    // flew last before it disarmed.
    assert_eq!(
        rec.reached.last().map(|&s| usize::from(s)),
        Some(shifted.len() - 2),
        "{:?}",
        rec.reached
    );
    assert!(
        rec.currents.contains(&((shifted.len() - 1) as u16)),
        "{:?}",
        rec.currents
    );
    assert!(
        rec.reached.windows(2).all(|w| w[0] < w[1]),
        "{:?}",
        rec.reached
    );
    drop(sitl);
}
