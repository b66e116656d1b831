//! SITL tier: fly bundled missions on ArduCopter SITL the way a ground station does and check the
//! flown track against the plan and OUR terrain grid (see `sitl_support::track` for the stated
//! tolerances). The tracks are saved in `target/tmp/sitl/` as CSV and GeoJSON.
//!
//! `bigtujunga-valley` flies as a crop of itself (every leg, then a landing at the goal instead
//! of its long return to launch).
//!
//! Runs when `ANTPLAN_SITL_BIN` is set (`.ci/run` does when `../shared/sitl/arducopter` exists);
//! `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::sitl_support;

use std::time::Duration;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::{terrain_server, TransferConfig};
use antplan::mission::{Command, MissionItem};
use sitl_support::flight::Gcs;
use sitl_support::mission::plan;
use sitl_support::track::{assert_flight, assert_reported_terrain_near, check, save};
use sitl_support::{out_dir, root, sitl_bin, Sitl, SitlOptions};

/// What SITL's simulated ground is during a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Ground {
    /// Flat at home, the start's terrain elevation: for missions that never fly below it.
    FlatAtStart,
    /// Flat at the grid's lowest elevation, with home there: for small grids (AP_Terrain's 100 m
    /// spacing does not fit them) whose missions fly below the start; SITL's ground then lies
    /// under all of our terrain, and the checks are against our grid as always.
    FlatAtLowest,
    /// Our DEM: antplan answers the vehicle's TERRAIN_REQUESTs from the mission's grid
    /// (`antplan::link::terrain_server`) and the flight waits until the vehicle reports terrain
    /// under every item; SITL's ground (SIM_TERRAIN, on by default) follows that database.
    Dem,
    /// Our DEM as `antplan export-terrain` writes it for the SD card, in SITL's `terrain/` folder
    /// before it starts; nobody answers TERRAIN_REQUESTs, and the flight waits until the vehicle
    /// reports terrain under every item with nothing pending, at the card's spacing and within our
    /// grid's heights around each.
    Dat,
}

/// How the planned mission is flown.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Crop {
    /// As planned.
    Whole,
    /// Every leg as planned, but a final return to launch replaced by a landing at the last
    /// waypoint: for a long mission whose return (and its descent of hundreds of metres at
    /// ArduCopter's 1.5 m/s) would take most of the flight.
    LandAtGoal,
}

/// Replaces a final NAV_RETURN_TO_LAUNCH by a NAV_LAND at the last waypoint's position.
fn land_at_goal(items: &mut [MissionItem]) {
    let goal = items
        .iter()
        .rev()
        .find(|i| i.command == Command::NAV_WAYPOINT)
        .map(|i| (i.lat_deg, i.lon_deg, i.frame))
        .expect("a waypoint");
    let last = items.last_mut().expect("items");
    assert_eq!(
        last.command,
        Command::NAV_RETURN_TO_LAUNCH,
        "the mission ends with a return to launch"
    );
    last.command = Command::NAV_LAND;
    (last.lat_deg, last.lon_deg, last.frame) = goal;
    last.alt_m = 0.0;
    last.params = [0.0; 4];
}

/// How far the flown time (arm to disarm, simulated) may be from the mission's estimate.
const FLIGHT_TIME_RATIO: std::ops::RangeInclusive<f64> = 0.9..=1.6;

/// Plans `name`, starts SITL at its start (speed-up `speedup`), uploads it (verified), flies it
/// and checks the track.
async fn fly(name: &str, speedup: u32, ground: Ground, timeout: Duration) {
    fly_cropped(name, Crop::Whole, speedup, ground, timeout).await
}

/// [`fly`], with the mission cropped as `crop` says.
async fn fly_cropped(name: &str, crop: Crop, speedup: u32, ground: Ground, timeout: Duration) {
    let serve_terrain = ground == Ground::Dem;
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    let mission = root().join(format!("missions/{name}.yaml"));
    let mut planned = plan(&mission, dir.path());
    if crop == Crop::LandAtGoal {
        land_at_goal(&mut planned.items);
    }
    let (lat, lon, mut alt) = planned.home();
    if ground == Ground::FlatAtLowest {
        alt = planned
            .grid
            .heights()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
    }
    let mut sitl_opts = SitlOptions::at(lat, lon, alt);
    sitl_opts.speedup = speedup;
    if ground == Ground::Dat {
        sitl_opts.terrain = Some(export_terrain(&mission, dir.path()));
    }
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &sitl_opts).await;
    if serve_terrain {
        let grid = planned.grid.clone();
        // Nearest-edge answers: ArduPilot asks for its current block first and would keep asking
        // for the sub-blocks off a grid whose start is near its edge (bigtujunga-200).
        link.set_responder(Some(Box::new(move |msg| {
            terrain_server::answer(msg, &grid, terrain_server::OffGrid::NearestEdge)
        })));
    }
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
    gcs.request_streams().await;
    if ground == Ground::Dat {
        let checks = terrain_server::checks_for(&planned.items);
        gcs.wait_for_terrain(&checks, Duration::from_secs(90)).await;
        gcs.wait_for_nothing_pending(&checks, Duration::from_secs(60))
            .await;
        // Fresh reports at every position, now that nothing is pending: the card's spacing, and
        // heights within our grid's around each.
        gcs.rec.terrain_at.clear();
        gcs.wait_for_terrain(&checks, Duration::from_secs(30)).await;
        for (spacing, _) in gcs.rec.terrain_at.values() {
            assert_eq!(*spacing, 100, "{:?}", gcs.rec.terrain_at);
        }
        assert_reported_terrain_near(&planned.grid, &gcs.rec.terrain_at, &checks);
        eprintln!(
            "{name}: terrain from the exported DAT files, nothing answered: {} TERRAIN_REQUESTs, report {:?}",
            gcs.rec.terrain_requests, gcs.rec.terrain_report
        );
    }
    if serve_terrain {
        let checks = terrain_server::checks_for(&planned.items);
        gcs.wait_for_terrain(&checks, Duration::from_secs(90)).await;
        let (lat, lon) = (planned.items[0].lat_e7(), planned.items[0].lon_e7());
        eprintln!(
            "{name}: terrain loaded from our grid: {} TERRAIN_REQUESTs, report {:?}, at home {:?} (home {alt:.1} m)",
            gcs.rec.terrain_requests,
            gcs.rec.terrain_report,
            gcs.rec.terrain_at.get(&(lat, lon))
        );
    }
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
    if crop == Crop::Whole {
        // The estimate has no acceleration, no corner slow-down and no landing detection delay:
        // ArduCopter is slower, most on missions of many short legs.
        let ratio = summary.flight_s / planned.estimate_s;
        eprintln!(
            "{name}: flown {:.0} s against the estimate {:.0} s: ratio {ratio:.2}",
            summary.flight_s, planned.estimate_s
        );
        assert!(
            FLIGHT_TIME_RATIO.contains(&ratio),
            "{name}: flown {:.0} s, estimated {:.0} s: ratio {ratio:.2} outside {FLIGHT_TIME_RATIO:?}",
            summary.flight_s,
            planned.estimate_s
        );
    }
    drop(sitl);
}

/// `antplan export-terrain MISSION -o DIR/terrain`: the DAT files of the mission's area (every block
/// written: none left out).
fn export_terrain(mission: &std::path::Path, dir: &std::path::Path) -> std::path::PathBuf {
    let terrain = dir.join("terrain");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
        .arg("export-terrain")
        .arg(mission)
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
    terrain
}

/// esteron-seam over its tile set (two SRTM3 tiles, across 7°E) with our terrain answers.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn esteron_seam_flies_over_its_tile_set_on_sitl() {
    fly("esteron-seam", 40, Ground::Dem, Duration::from_secs(300)).await;
}

/// esteron-seam again, with the terrain from the DAT files `antplan export-terrain` wrote (one per
/// tile, N43E006.DAT and N43E007.DAT) and no ground station answering for terrain.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn esteron_seam_flies_over_its_exported_dat_files_on_sitl() {
    fly("esteron-seam", 40, Ground::Dat, Duration::from_secs(300)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn paper_10x10_flies_on_sitl() {
    fly(
        "paper-10x10",
        30,
        Ground::FlatAtStart,
        Duration::from_secs(120),
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn paper_30x30_flies_on_sitl() {
    fly(
        "paper-30x30",
        30,
        Ground::FlatAtStart,
        Duration::from_secs(180),
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn trap_30x30_flies_on_sitl() {
    fly(
        "trap-30x30",
        30,
        Ground::FlatAtLowest,
        Duration::from_secs(180),
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn alps_valley_flies_over_its_dem_on_sitl() {
    fly("alps-valley", 40, Ground::Dem, Duration::from_secs(300)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn bigtujunga_200_flies_over_its_dem_on_sitl() {
    fly("bigtujunga-200", 40, Ground::Dem, Duration::from_secs(400)).await;
}

/// bigtujunga-valley (two legs of 10 km up the valley) over its DEM with its return to launch
/// replaced by a landing at the goal: the whole mission with its return took 4466 s of simulated
/// time (a 700 m descent at ArduCopter's 1.5 m/s among it).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn bigtujunga_valley_flies_over_its_dem_on_sitl_landing_at_its_goal() {
    fly_cropped(
        "bigtujunga-valley",
        Crop::LandAtGoal,
        40,
        Ground::Dem,
        Duration::from_secs(400),
    )
    .await;
}
