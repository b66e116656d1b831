//! PX4 tier: `paper-10x10` flown on PX4 SIH as a ground station flies a mission in Mission mode:
//! uploaded and verified through the library (the test's own link holds PX4's udpin port), the
//! position and landed-state streams asked for, armed, MAV_CMD_MISSION_START (PX4 switches to
//! AUTO.MISSION), then every navigation item reached in order (MISSION_ITEM_REACHED), landed and
//! disarmed, within a bounded wait. It fails today (PX4 misses item 4 and flies on; README, PX4):
//! `.ci/run` skips it; run by hand with `--include-ignored px4_fly`.
//!
//! Runs when `ANTPLAN_PX4_DIR` is set; `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use std::time::{Duration, Instant};

use antplan::link::ops;
use mavlink::dialects::ardupilotmega::MavCmd;
use sitl_support::flight::Gcs;
use sitl_support::mission::plan;

/// PX4's custom_mode for AUTO.MISSION: main mode AUTO (4) in bits 16-23, sub mode MISSION (4) in
/// bits 24-31.
const PX4_AUTO_MISSION: u32 = (4 << 16) | (4 << 24);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn paper_10x10_flies_to_its_end_in_mission_mode_on_px4() {
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(
        &sitl_support::root().join("missions/paper-10x10.yaml"),
        dir.path(),
    );
    let home = planned.home();
    let (px4, mut link, vehicle) = px4_support::start_linked(home).await;
    let report = ops::upload(
        &mut link,
        &vehicle,
        &planned.items,
        &sitl_support::upload_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("upload: {e}"));
    assert!(report.home_stripped && report.verified.is_some());

    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.request_streams().await;
    gcs.arm().await;
    gcs.accepted("mission start", MavCmd::MAV_CMD_MISSION_START, [0.0; 7])
        .await;
    gcs.wait_for("AUTO.MISSION", Duration::from_secs(10), |r| {
        r.mode == PX4_AUTO_MISSION
    })
    .await;
    // About 60 s of flight at 1x; a missed item leaves PX4 in the air for good (see the README).
    let deadline = Instant::now() + Duration::from_secs(150);
    while (gcs.rec.armed || !gcs.rec.was_in_air) && Instant::now() < deadline {
        gcs.pump_until(Instant::now() + Duration::from_millis(500))
            .await;
    }
    if gcs.rec.armed {
        // Where PX4 is against the item it is flying to (file seq = PX4's + 1, altitudes AMSL).
        let current = gcs.rec.current_seq;
        let target = &planned.items[usize::from(current) + 1];
        let last = gcs.rec.samples.last().expect("positions while armed");
        let north_m = (last.lat_deg - target.lat_deg) * 111_320.0;
        let east_m =
            (last.lon_deg - target.lon_deg) * 111_320.0 * target.lat_deg.to_radians().cos();
        panic!(
            "not landed within 150 s: PX4 flies to its item {current} (file seq {}, {:.7}, {:.7} at \
             {:.2} m AMSL) and is {:.1} m from it horizontally, {:+.2} m vertically \
             ({:.2} m AMSL); MISSION_ITEM_REACHED {:?}; {}",
            current + 1,
            target.lat_deg,
            target.lon_deg,
            target.alt_m,
            north_m.hypot(east_m),
            last.alt_amsl_m - f64::from(target.alt_m),
            last.alt_amsl_m,
            gcs.rec.reached,
            gcs.rec.said()
        );
    }

    // PX4's seqs are the file's less one (no home item).
    let want: Vec<u16> = planned.nav_seqs().iter().map(|s| s - 1).collect();
    let reached = gcs.rec.reached.clone();
    let in_order = want
        .iter()
        .try_fold(0usize, |from, s| {
            reached[from..]
                .iter()
                .position(|r| r == s)
                .map(|i| from + i + 1)
        })
        .is_some();
    assert!(
        in_order,
        "navigation items {want:?} not all reached in order: MISSION_ITEM_REACHED {reached:?}; {}",
        gcs.rec.said()
    );
    drop(px4);
}
