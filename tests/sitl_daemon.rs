//! SITL tier: the daemon with an ArduCopter SITL vehicle (on SITL's SERIAL1; the test's own link
//! is SERIAL0):
//! - a mission submitted over HTTP is planned, uploaded and verified (the job ends `done` with
//!   its readback), and the vehicle then holds it;
//! - the interlock: while the vehicle is armed and flying a mission in AUTO, a job for it is
//!   `held` and nothing is uploaded (the mission downloaded meanwhile is the one it flies); once
//!   it has landed and disarmed the job goes on and ends `done`, verified;
//! - terrain answers: after a job for a DEM mission the daemon answers the vehicle's
//!   TERRAIN_REQUESTs from that terrain, and the vehicle reports terrain (none pending) at every
//!   item, its heights those of our grid.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::sitl_support;

use std::time::{Duration, Instant};

use antplan::link::ops;
use antplan::link::{terrain_server, CompareRules, TransferConfig};
use serde_json::Value;
use sitl_support::daemon::Daemon;
use sitl_support::flight::Gcs;
use sitl_support::mission::{alps_valley_over, alps_wide_valley, plan};
use sitl_support::track::assert_reported_terrain_near;
use sitl_support::{root, sitl_bin, upload_options, Sitl, SitlOptions};

/// A job for `sitl` on the paper-30x30 terrain, across it.
fn paper_job(name: &str) -> String {
    format!(
        "name: {name}\nterrain: paper-30x30\nstart: {{row: 0, col: 0}}\n\
         goal: {{row: 29, col: 29}}\ncruise_speed_m_s: 8\nvehicle: sitl\n"
    )
}

/// Asserts that `job` ended `done` with a readback of all its items; returns the item count.
fn assert_done_verified(job: &Value, sitl: &Sitl) -> usize {
    assert_eq!(job["state"], "done", "{job}\n{}", sitl.log_tail());
    let items = job["items"].as_array().expect("items").len();
    assert!(items >= 3, "{job}");
    assert_eq!(
        job["readback"]["items"].as_u64(),
        Some(items as u64),
        "{job}"
    );
    items
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_daemon_job_for_a_sitl_vehicle_ends_done_with_a_verified_readback() {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join("missions/paper-30x30.yaml"), dir.path());
    let (lat, lon, alt) = planned.home();
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &SitlOptions::at(lat, lon, alt)).await;
    let daemon = Daemon::start(
        dir.path(),
        ("sitl", &sitl.serial1().to_string(), 1),
        &[("paper-30x30", "terrain/paper-30x30.yaml")],
    );
    let id = daemon.submit(paper_job("sitl-job")).await;
    let job = daemon.wait_ended(&id, Duration::from_secs(60)).await;
    let items = assert_done_verified(&job, &sitl);
    // The vehicle holds what the job says, read over SERIAL0.
    let held = ops::download(
        &mut link,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(held.items.len(), items, "{job}");
    eprintln!("daemon job {id} on SITL: done, {items} items verified");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_job_for_an_armed_sitl_in_auto_is_held_until_it_lands_and_disarms() {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    // The shortest bundled flight; the job is another mission (paper-30x30), so that an upload
    // during the flight would show in the vehicle's mission.
    let flying = plan(&root().join("missions/paper-10x10.yaml"), dir.path());
    let (lat, lon, alt) = flying.home();
    let mut opts = SitlOptions::at(lat, lon, alt);
    opts.speedup = 30;
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &opts).await;
    let flown = ops::upload(
        &mut link,
        &vehicle,
        &flying.items,
        &upload_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("{e}\n{}", sitl.log_tail()))
    .items;
    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.request_streams().await;
    gcs.arm_and_start().await;
    // The daemon meets a vehicle already armed in AUTO.
    let daemon = Daemon::start(
        dir.path(),
        ("sitl", &sitl.serial1().to_string(), 1),
        &[("paper-30x30", "terrain/paper-30x30.yaml")],
    );
    let id = daemon.submit(paper_job("while-flying")).await;
    let rules = CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type);
    let mut states: Vec<String> = Vec::new();
    let mut checked_while_held = false;
    let deadline = Instant::now() + Duration::from_secs(180);
    // Until it has landed and disarmed: the job is never past `held`.
    while !gcs.rec.was_in_air || gcs.rec.armed {
        assert!(
            Instant::now() < deadline,
            "the flight did not end: {}",
            gcs.rec.said()
        );
        gcs.pump_until(Instant::now() + Duration::from_millis(300))
            .await;
        let job = daemon.get(&format!("/missions/{id}")).await;
        let state = job["state"].as_str().unwrap_or("").to_string();
        if states.last() != Some(&state) {
            states.push(state.clone());
        }
        if !gcs.rec.armed {
            continue;
        }
        assert!(
            matches!(state.as_str(), "planning" | "queued" | "held"),
            "job {state} while the vehicle is armed in mode {}: {job}",
            gcs.rec.mode
        );
        if state == "held" && !checked_while_held {
            let reason = job["reason"].as_str().unwrap_or("");
            assert!(reason.contains("armed"), "{job}");
            // Nothing was uploaded: the vehicle still holds the mission it flies.
            let held = ops::download(
                gcs.link,
                &vehicle,
                TransferConfig::default(),
                &mut |_, _| {},
            )
            .await
            .unwrap_or_else(|e| panic!("download during the flight: {e}"));
            if let Err(e) = antplan::link::verify::compare(&flown, &held.items, &rules) {
                panic!("the vehicle's mission changed while the job was held: {e}");
            }
            let view = daemon.get("/vehicles").await;
            assert_eq!(view["vehicles"][0]["armed"], true, "{view}");
            checked_while_held = true;
        }
    }
    assert!(
        checked_while_held,
        "the job was never seen held while armed: states {states:?}; {}",
        gcs.rec.said()
    );
    assert_eq!(gcs.rec.mode, sitl_support::flight::AUTO, "landed in AUTO");
    let job = daemon.wait_ended(&id, Duration::from_secs(60)).await;
    let items = assert_done_verified(&job, &sitl);
    let held = ops::download(
        gcs.link,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(held.items.len(), items, "{job}");
    eprintln!(
        "interlock on SITL: job states {states:?} while flying {} items; then done, {items} items verified",
        flown.len()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn the_daemon_answers_terrain_requests_from_its_last_mission() {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    // alps-valley over a wider crop of its SRTM tile: ArduPilot asks for the 3 × 3 blocks of
    // 2.8 × 3.2 km around itself; the daemon leaves sub-blocks off the grid unanswered, so over
    // the bundled crop they would stay pending.
    let mission = alps_wide_valley(dir.path());
    let planned = plan(&mission, dir.path());
    let (lat, lon, alt) = planned.home();
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &SitlOptions::at(lat, lon, alt)).await;
    let wide = dir.path().join("alps-wide.yaml");
    let daemon = Daemon::start(
        dir.path(),
        ("sitl", &sitl.serial1().to_string(), 1),
        &[("alps", wide.to_str().unwrap())],
    );
    // The same mission, over the daemon's named terrain.
    let body = alps_valley_over("alps") + "\nvehicle: sitl\n";
    let id = daemon.submit(body).await;
    let job = daemon.wait_ended(&id, Duration::from_secs(120)).await;
    assert_done_verified(&job, &sitl);
    // Our own link asks for no streams, so the vehicle's TERRAIN_REQUESTs go to the daemon's
    // link only; TERRAIN_CHECKs on ours are answered with TERRAIN_REPORTs.
    let checks = terrain_server::checks_for(&planned.items);
    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.wait_for_terrain(&checks, Duration::from_secs(90)).await;
    gcs.wait_for_nothing_pending(&checks, Duration::from_secs(120))
        .await;
    let vehicles = &daemon.get("/vehicles").await["vehicles"];
    assert_eq!(
        vehicles[0]["terrain_answers_from"],
        planned.grid.name(),
        "{vehicles}"
    );
    let sent = vehicles[0]["terrain_data_sent"].as_u64().unwrap_or(0);
    assert!(sent > 0, "{vehicles}");
    assert_reported_terrain_near(&planned.grid, &gcs.rec.terrain_at, &checks);
    let (lat_e7, lon_e7) = (planned.items[0].lat_e7(), planned.items[0].lon_e7());
    eprintln!(
        "daemon terrain answers on SITL: {sent} TERRAIN_DATA sent, report {:?}, at home {:?} (our grid {alt:.1} m)",
        gcs.rec.terrain_report,
        gcs.rec.terrain_at.get(&(lat_e7, lon_e7))
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_zone_declared_through_the_api_mid_flight_is_flown_around_on_sitl() {
    use antplan::geo::LatLon;
    use antplan::mission::NoFlyZone;

    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join("missions/paper-30x30.yaml"), dir.path());
    let (lat, lon, alt) = planned.home();
    let mut opts = SitlOptions::at(lat, lon, alt);
    opts.speedup = 3;
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &opts).await;
    let daemon = Daemon::start(
        dir.path(),
        ("sitl", &sitl.serial1().to_string(), 1),
        &[("paper-30x30", "terrain/paper-30x30.yaml")],
    );
    let id = daemon.submit(paper_job("to-replan")).await;
    let job = daemon.wait_ended(&id, Duration::from_secs(60)).await;
    assert_done_verified(&job, &sitl);
    let items = job["items"].as_array().unwrap().clone();
    let (a, b) = crate::link_support::longest_leg(&items);
    let at = |s: usize| LatLon {
        lat_deg: items[s]["lat_deg"].as_f64().unwrap(),
        lon_deg: items[s]["lon_deg"].as_f64().unwrap(),
    };
    let (p, q) = (at(a), at(b));
    let c = LatLon {
        lat_deg: p.lat_deg + 0.6 * (q.lat_deg - p.lat_deg),
        lon_deg: p.lon_deg + 0.6 * (q.lon_deg - p.lon_deg),
    };
    let h = 0.00005;
    let zone = NoFlyZone {
        name: Some("fire".into()),
        polygon: [(-h, -h), (-h, h), (h, h), (h, -h)]
            .iter()
            .map(|(dlat, dlon)| LatLon {
                lat_deg: c.lat_deg + dlat,
                lon_deg: c.lon_deg + dlon,
            })
            .collect(),
    };
    let body = serde_json::json!({ "no_fly": [zone], "margin_m": 3.0 }).to_string();

    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.request_streams().await;
    gcs.arm_and_start().await;
    gcs.wait_for(
        "the leg before the long one",
        Duration::from_secs(120),
        |r| usize::from(r.current_seq) + 1 >= a,
    )
    .await;
    let rid = daemon
        .post("/vehicles/sitl/replan", "application/json", body)
        .await;
    let landed = |r: &sitl_support::flight::Recorder| r.was_armed && r.was_in_air && !r.armed;
    let (replan, ()) = tokio::join!(daemon.wait_ended(&rid, Duration::from_secs(120)), async {
        gcs.wait_for("the landing", Duration::from_secs(240), landed)
            .await
    });
    assert_eq!(replan["state"], "done", "{replan}\n{}", sitl.log_tail());
    let steps: Vec<&str> = replan["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["step"].as_str().unwrap())
        .collect();
    assert_eq!(steps, crate::link_support::REPLAN_STEPS, "{replan}");
    let n = replan["items"].as_array().unwrap().len();
    assert_eq!(replan["readback"]["items"].as_u64(), Some(n as u64));
    let positions = sitl_support::replan::assert_track_outside(&gcs.rec, &zone, 3.0);
    // From C (item 1) on, the track follows the new path.
    let new_path: Vec<LatLon> = replan["items"].as_array().unwrap()[1..]
        .iter()
        .filter(|i| i["lat_deg"].as_f64() != Some(0.0))
        .map(|i| LatLon {
            lat_deg: i["lat_deg"].as_f64().unwrap(),
            lon_deg: i["lon_deg"].as_f64().unwrap(),
        })
        .collect();
    let worst = sitl_support::replan::assert_track_follows(&gcs.rec, &new_path);
    sitl_support::replan::assert_new_items_in_order(&gcs.rec, n);
    sitl_support::replan::assert_one_hold_in_guided(&gcs.rec);
    eprintln!(
        "daemon re-plan on SITL: {} steps, {n} items, {} positions outside the zone, within {:.2} m of the new path from C (at item {})",
        steps.len(),
        positions,
        worst.0,
        worst.1
    );
}
