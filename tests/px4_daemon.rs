//! PX4 tier: the daemon with a PX4 SIH vehicle inherits the upload's PX4 checks
//! (`antplan::link::preflight`): a job whose 2 m waypoints PX4 would miss (its default
//! `NAV_MC_ALT_RAD`, 0.8 m) fails with the reason and nothing uploaded; once `NAV_MC_ALT_RAD` is
//! 4 m, the same job ends `done` with a verified readback.
//!
//! Runs when `ANTPLAN_PX4_DIR` is set; `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use std::time::Duration;

use sitl_support::daemon::Daemon;
use sitl_support::mission::plan;
use sitl_support::root;

/// A job for the PX4 on the paper-10x10 terrain, across it.
fn paper_job(name: &str) -> String {
    format!(
        "name: {name}\nterrain: paper-10x10\nstart: {{row: 0, col: 0}}\n\
         goal: {{row: 9, col: 9}}\ncruise_speed_m_s: 8\nvehicle: px4\n"
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn a_daemon_job_for_a_px4_is_refused_what_it_would_miss_and_done_once_it_can_reach_it() {
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join("missions/paper-10x10.yaml"), dir.path());
    let home = planned.home();
    let px4 = tokio::task::spawn_blocking(move || px4_support::start(home))
        .await
        .unwrap();
    let terrains = [("paper-10x10", "terrain/paper-10x10.yaml")];
    // PX4 SIH instance N is MAVLink system N + 1.
    let system = u8::try_from(px4.instance + 1).expect("a system id");

    let daemon = Daemon::start(dir.path(), ("px4", &px4.endpoint, system), &terrains);
    let id = daemon.submit(paper_job("px4-refused")).await;
    let job = daemon.wait_ended(&id, Duration::from_secs(60)).await;
    assert_eq!(job["state"], "failed", "{job}");
    let text = job.to_string();
    assert!(
        text.contains("have an acceptance radius of 2 m")
            && text.contains("NAV_MC_ALT_RAD 0.8 m")
            && text.contains("nothing was uploaded"),
        "{job}"
    );
    // The daemon holds PX4's udpin port: stopped, the test's link sets the parameter.
    drop(daemon);
    let px4 = tokio::task::spawn_blocking(move || {
        px4_support::allow_small_radii_on(&px4);
        px4
    })
    .await
    .unwrap();

    let daemon = Daemon::start(dir.path(), ("px4", &px4.endpoint, system), &terrains);
    let id = daemon.submit(paper_job("px4-done")).await;
    let job = daemon.wait_ended(&id, Duration::from_secs(60)).await;
    assert_eq!(job["state"], "done", "{job}");
    let items = job["items"].as_array().expect("items").len();
    // PX4 keeps no home item: the readback is the mission after seq 0.
    assert_eq!(
        job["readback"]["items"].as_u64(),
        Some(items as u64 - 1),
        "{job}"
    );
    eprintln!("daemon job {id} on PX4: done, {items} items verified");
}
