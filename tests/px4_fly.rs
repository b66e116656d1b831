//! PX4 tier: the bundled 30 x 30 missions (`paper-30x30`, `fenced-30x30`, `trap-30x30`) and
//! `paper-10x10` flown on PX4 SIH (in lockstep at [`SPEEDUP`] times the clock's pace) as a ground
//! station flies a mission in Mission mode: uploaded and verified through
//! the library (the test's own link holds PX4's udpin port), the position and landed-state streams
//! asked for, armed, MAV_CMD_MISSION_START (PX4 switches to AUTO.MISSION), then every navigation
//! item reached in order (MISSION_ITEM_REACHED), landed and disarmed within a bounded wait, never
//! out of AUTO.MISSION (no Hold, no failsafe mode) and no STATUSTEXT saying "failsafe".
//! `fenced-30x30` flies with its fence and rally points live: its home is 2.99 m inside the
//! inclusion fence, inside PX4's margin at its default NAV_ACC_RAD (2 x 10 m, which `antplan
//! upload` refuses, see `px4_fence`), so NAV_ACC_RAD is set to 1.4 m first (margin 2.8 m), as the
//! refusal tells a user; PX4's rules are then checked as the upload's preflight checks them, the
//! fence uploaded and reported live (no "Geofence invalid", no "RTL destination breaches
//! geofence"), and the flight must never leave AUTO.MISSION (GF_ACTION would Hold it).
//!
//! The flown track is checked as on ArduCopter (`sitl_support::track`): the lowest clearance over
//! our grid within 5 m of `clearance_m`, at most 10 m from the planned legs, never over an
//! obstacle cell or in a no-fly zone.
//!
//! Every flight prints PX4's limits read over the link and, per waypoint, how close PX4 came to it
//! (horizontally, and its height against the waypoint's there): the measurement the profile's
//! limits come from (README, PX4).
//!
//! Runs when `ANTPLAN_PX4_DIR` is set; `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use std::time::{Duration, Instant};

use antplan::link::fence_upload::{self, FenceToUpload};
use antplan::link::{ops, Link, TransferConfig, Vehicle};
use antplan::mission::fence::{px4 as px4_fence, FencePlan};
use antplan::mission::{Command, MissionItem};
use px4_support::flight::PX4_AUTO_MISSION;
use sitl_support::flight::{Gcs, Sample};
use sitl_support::mission::{plan, Planned};
use sitl_support::track;

/// Simulated seconds per second of the clock: the flights run in lockstep at three times the
/// clock's pace (the bounds below are the clock's, so each flight has three times the simulated
/// time they allow).
const SPEEDUP: u32 = 3;

/// The PX4 parameters the flight depends on (printed with every flight).
const LIMITS: [&str; 7] = [
    "MPC_XY_CRUISE",
    "MPC_XY_VEL_MAX",
    "MPC_Z_V_AUTO_UP",
    "MPC_Z_V_AUTO_DN",
    "NAV_ACC_RAD",
    "NAV_MC_ALT_RAD",
    "MPC_LAND_SPEED",
];

/// Metres between a recorded position and an item's (the library's distance, as the flight time
/// and the slope rule measure legs).
fn horizontal_m(s: &Sample, it: &MissionItem) -> f64 {
    let at = |lat_deg, lon_deg| antplan::geo::LatLon { lat_deg, lon_deg };
    antplan::mission::flight_time::horizontal_m(
        at(s.lat_deg, s.lon_deg),
        at(it.lat_deg, it.lon_deg),
    )
}

/// Per waypoint (file seq): the closest horizontal approach while PX4 flew to it, and PX4's height
/// against the waypoint's at that sample.
fn approaches(planned: &Planned, samples: &[Sample]) -> String {
    let mut out = String::new();
    for it in planned.items[1..]
        .iter()
        .filter(|i| i.command == Command::NAV_WAYPOINT)
    {
        let px4_seq = it.seq - 1;
        let closest = samples
            .iter()
            .filter(|s| s.current_seq == px4_seq)
            .min_by(|a, b| horizontal_m(a, it).total_cmp(&horizontal_m(b, it)));
        match closest {
            Some(s) => out.push_str(&format!(
                "\n  seq {:>2} ({:.2} m AMSL): closest {:.2} m, {:+.2} m vertically",
                it.seq,
                it.alt_m,
                horizontal_m(s, it),
                s.alt_amsl_m - f64::from(it.alt_m)
            )),
            None => out.push_str(&format!("\n  seq {:>2}: never flown to", it.seq)),
        }
    }
    out
}

/// Flies the bundled mission `name` on PX4 SIH and checks the flight (see the file's header).
async fn flies_to_its_end(name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(
        &sitl_support::root().join(format!("missions/{name}.yaml")),
        dir.path(),
    );
    let (px4, mut link, vehicle) =
        px4_support::start_linked_with(px4_support::sih_home(&planned), SPEEDUP).await;
    let limits = ops::read_params(&mut link, &vehicle, &LIMITS, TransferConfig::default())
        .await
        .unwrap_or_else(|e| panic!("PX4's limits: {e}"));
    let limits: Vec<String> = limits
        .iter()
        .map(|p| format!("{} {}", p.name, p.bytewise_value()))
        .collect();
    eprintln!("{name}: PX4 {}", limits.join(", "));
    // Our 2 m radius: PX4 follows the corners, and needs NAV_MC_ALT_RAD 8 m to reach them.
    px4_support::allow_small_radii(&mut link, &vehicle).await;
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
    upload_fence_live(&mut link, &vehicle, &planned, name).await;

    let mut gcs = Gcs::new(&mut link, vehicle);
    let modes_from = px4_support::flight::start_mission(&mut gcs).await;
    // Twice the estimate and a minute for take-off and landing: a missed item leaves PX4 flying
    // on along the leg (README, PX4), which this bounds.
    let wait = Duration::from_secs_f64(2.0 * planned.estimate_s + 60.0);
    let deadline = Instant::now() + wait;
    while (gcs.rec.armed || !gcs.rec.was_in_air) && Instant::now() < deadline {
        gcs.pump_until(Instant::now() + Duration::from_millis(500))
            .await;
    }
    let track = approaches(&planned, &gcs.rec.samples);
    eprintln!("{name}: per waypoint:{track}");
    assert!(
        !gcs.rec.armed,
        "{name}: not landed within {} s (estimate {:.0} s): PX4 flies to its item {}; \
         MISSION_ITEM_REACHED {:?}; {}; per waypoint:{track}",
        wait.as_secs(),
        planned.estimate_s,
        gcs.rec.current_seq,
        gcs.rec.reached,
        gcs.rec.said()
    );

    // PX4's seqs are the file's less one (no home item). PX4 sends no MISSION_ITEM_REACHED for
    // its take-off (measured: the first is the speed change's, item 1); the items after it show
    // that it was flown.
    let want: Vec<u16> = planned.nav_seqs()[1..].iter().map(|s| s - 1).collect();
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
        "{name}: navigation items {want:?} not all reached in order: MISSION_ITEM_REACHED \
         {reached:?}; {}",
        gcs.rec.said()
    );
    // Clearance over our grid and cross-track, by the ArduCopter tier's checks, with the samples'
    // seqs as the file counts them.
    let shifted = sitl_support::flight::Recorder {
        samples: gcs
            .rec
            .samples
            .iter()
            .map(|s| Sample {
                current_seq: s.current_seq + 1,
                ..*s
            })
            .collect(),
        ..Default::default()
    };
    let summary = track::check(&planned, &shifted);
    eprintln!(
        "{name}: lowest clearance {:.1} m over our grid (clearance_m {}), max cross-track {:.1} m, \
         {} samples over obstacles, {} in no-fly zones",
        summary.min_clearance_m,
        planned.file.clearance_m,
        summary.max_cross_track_m,
        summary.over_obstacles,
        summary.in_no_fly
    );
    assert!(
        summary.min_clearance_m >= planned.file.clearance_m - track::CLEARANCE_TOLERANCE_M,
        "{name}: flew {:.1} m above our terrain",
        summary.min_clearance_m
    );
    assert!(
        summary.max_cross_track_m <= track::CROSS_TRACK_TOLERANCE_M,
        "{name}: {:.1} m from the planned legs",
        summary.max_cross_track_m
    );
    assert_eq!(
        (summary.over_obstacles, summary.in_no_fly),
        (0, 0),
        "{name}: cruising samples over obstacles or in no-fly zones"
    );
    let modes = &gcs.rec.modes[modes_from..];
    assert!(
        modes.iter().all(|&m| m == PX4_AUTO_MISSION),
        "{name}: left AUTO.MISSION while armed (custom modes {modes:?}); {}",
        gcs.rec.said()
    );
    assert!(
        !gcs.rec
            .texts
            .iter()
            .any(|t| t.to_ascii_lowercase().contains("failsafe")),
        "{name}: a failsafe: {}",
        gcs.rec.said()
    );
    drop(px4);
}

/// NAV_ACC_RAD for which PX4's inclusion margin (2 x NAV_ACC_RAD, 2.8 m) leaves `fenced-30x30`'s
/// home (2.99 m inside) and legs inside it.
const FENCED_NAV_ACC_RAD_M: f32 = 1.4;

/// The mission's fence and rally points, when it has them: PX4's fence rules checked with
/// [`FENCED_NAV_ACC_RAD_M`] (set on the vehicle first) as `antplan upload`'s preflight checks
/// them, then uploaded and verified, and PX4's words asserted: the fence is used.
async fn upload_fence_live(link: &mut Link, vehicle: &Vehicle, planned: &Planned, name: &str) {
    let Some(plan) = FencePlan::from_mission(&planned.file, &planned.grid).unwrap() else {
        return;
    };
    ops::set_params(
        link,
        vehicle,
        &[("NAV_ACC_RAD", FENCED_NAV_ACC_RAD_M)],
        TransferConfig::default(),
    )
    .await
    .unwrap_or_else(|e| panic!("set NAV_ACC_RAD: {e}"));
    let home = antplan::geo::LatLon {
        lat_deg: planned.items[0].lat_deg,
        lon_deg: planned.items[0].lon_deg,
    };
    let legs = px4_fence::path_legs(&planned.items);
    let refusals = px4_fence::refusals(&plan, Some(home), &legs, f64::from(FENCED_NAV_ACC_RAD_M));
    assert!(
        refusals.is_empty(),
        "{name}: PX4 would refuse the fence: {refusals:?}"
    );
    // Home's ground: FENCE_ALT_MAX's reference (ArduPilot's; PX4 takes the fence as it is).
    let home_ground_m = planned.home().2;
    let fence = FenceToUpload::for_mission(Some(&plan), planned.file.max_altitude_m, home_ground_m)
        .unwrap();
    let report = fence_upload::upload_fence_and_rally(
        link,
        vehicle,
        &fence,
        &sitl_support::upload_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("{name}: the fence: {e}"));
    eprintln!("{name}: fence {}", report.lines().join("; "));
    assert!(report.fence.as_ref().is_some_and(|r| r.verified.is_some()));
    assert!(report.rally.as_ref().is_some_and(|r| r.verified.is_some()));
    assert!(
        !report.px4_said.iter().any(|t| {
            let t = t.to_ascii_lowercase();
            t.contains("breaches geofence") || t.contains("geofence invalid")
        }),
        "{name}: PX4 does not use the fence as planned: {:?}",
        report.px4_said
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn paper_10x10_flies_to_its_end_in_mission_mode_on_px4() {
    flies_to_its_end("paper-10x10").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn paper_30x30_flies_to_its_end_in_mission_mode_on_px4() {
    flies_to_its_end("paper-30x30").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn fenced_30x30_flies_to_its_end_in_mission_mode_on_px4() {
    flies_to_its_end("fenced-30x30").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn trap_30x30_flies_to_its_end_in_mission_mode_on_px4() {
    flies_to_its_end("trap-30x30").await;
}
