//! The terrain `antplan export-terrain` writes, on ArduCopter SITL with no ground station answering
//! its TERRAIN_REQUESTs: the DAT files go into SITL's `terrain/` folder before it starts, and the
//! vehicle then reports terrain (spacing set, nothing pending) at every position of the mission,
//! heights within our grid's around each.

use std::time::Duration;

use antplan::link::terrain_server;

use crate::sitl_support::flight::Gcs;
use crate::sitl_support::mission::{alps_wide_valley, plan};
use crate::sitl_support::track::assert_reported_terrain_near;
use crate::sitl_support::{sitl_bin, Sitl, SitlOptions};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn sitl_reads_the_exported_terrain_with_no_ground_station_answering() {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    // alps-valley over a wider crop of its SRTM tile, so that every block the vehicle reads
    // around the route (the default margin: 0.7 of a block) lies wholly on the grid.
    let mission = alps_wide_valley(dir.path());
    let planned = plan(&mission, dir.path());
    let terrain = dir.path().join("terrain");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
        .arg("export-terrain")
        .arg(&mission)
        .arg("-o")
        .arg(&terrain)
        .output()
        .expect("antplan export-terrain runs");
    let summary = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{summary}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(summary.contains("; 0 left out"), "{summary}");
    eprint!("{summary}");

    let (lat, lon, alt) = planned.home();
    let mut opts = SitlOptions::at(lat, lon, alt);
    opts.terrain = Some(terrain);
    let (_sitl, mut link, vehicle) = Sitl::start(&bin, &opts).await;
    let mut gcs = Gcs::new(&mut link, vehicle);
    // Streams on, as a ground station asks for them: the vehicle then also asks for the blocks
    // around itself, and sends TERRAIN_REQUESTs for whatever the card lacks. Nobody answers them.
    gcs.request_streams().await;
    let checks = terrain_server::checks_for(&planned.items);
    assert!(checks.len() >= 3, "{} positions", checks.len());
    gcs.wait_for_terrain(&checks, Duration::from_secs(90)).await;
    gcs.wait_for_nothing_pending(&checks, Duration::from_secs(60))
        .await;
    // Fresh reports at every position, now that nothing is pending.
    gcs.rec.terrain_at.clear();
    gcs.wait_for_terrain(&checks, Duration::from_secs(30)).await;
    for (spacing, _) in gcs.rec.terrain_at.values() {
        assert_eq!(*spacing, 100, "{:?}", gcs.rec.terrain_at);
    }
    assert_reported_terrain_near(&planned.grid, &gcs.rec.terrain_at, &checks);
    eprintln!(
        "SITL terrain from the DAT files: report {:?} (height, pending, loaded), {} TERRAIN_REQUESTs \
         unanswered, {} positions checked",
        gcs.rec.terrain_report,
        gcs.rec.terrain_requests,
        checks.len()
    );
}
