//! SITL tier: fly bundled missions on ArduCopter SITL the way a ground station does and check the
//! flown track against the plan and OUR terrain grid (see `sitl_support::track` for the stated
//! tolerances). The tracks are saved in `target/tmp/sitl/` as CSV and GeoJSON.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set (`.ci/run` does when `../shared/sitl/arducopter` exists);
//! skipped with a message otherwise.

mod link_support;
mod sitl_support;

use std::time::Duration;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::TransferConfig;
use sitl_support::flight::Gcs;
use sitl_support::mission::plan;
use sitl_support::track::{assert_flight, check, save};
use sitl_support::{out_dir, root, sitl_bin_or_skip, Sitl, SitlOptions};

/// Plans `name`, starts SITL at its start, uploads it (verified), flies it and checks the track.
async fn fly(name: &str, timeout: Duration) {
    let Some(bin) = sitl_bin_or_skip(&format!("flight of {name}")) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join(format!("missions/{name}.yaml")), dir.path());
    let (lat, lon, alt) = planned.home();
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &SitlOptions::at(lat, lon, alt)).await;
    let opts = UploadOptions {
        transfer: TransferConfig::default(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: None,
    };
    ops::upload(&mut link, &vehicle, &planned.items, &opts, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", sitl.log_tail()));
    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.arm_and_start().await;
    gcs.record_until_disarmed(timeout).await;
    let rec = gcs.rec;
    let summary = check(&planned, &rec);
    save(&out_dir(), name, &summary);
    eprintln!(
        "{name}: {} samples, {:.0} s flown (simulated), MISSION_CURRENT {:?}, REACHED {:?}, \
         lowest clearance {:.1} m over our grid (clearance_m {}), max cross-track {:.1} m",
        summary.points.len(),
        summary.flight_s,
        rec.currents,
        rec.reached,
        summary.min_clearance_m,
        planned.file.clearance_m,
        summary.max_cross_track_m
    );
    assert_flight(&planned, &rec, &summary);
    drop(sitl);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn paper_10x10_flies_on_sitl() {
    fly("paper-10x10", Duration::from_secs(120)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn paper_30x30_flies_on_sitl() {
    fly("paper-30x30", Duration::from_secs(180)).await;
}
