//! PX4 tier: an in-flight re-plan on PX4 SIH (`antplan::link::replan`), as the ArduCopter tier's
//! `sitl_replan` flies it on ArduCopter. PX4 flies paper-30x30 in AUTO.MISSION; a zone is declared
//! across its path ahead; the re-plan runs over PX4's onboard (API) link while the test flies and
//! records the flight over its ground-station link. PX4 is taken to the commit point C by
//! DO_REPOSITION (Hold there), the new mission uploaded and read back in Hold, its first item
//! made current in PX4's seqs (ours less one), AUTO.MISSION commanded; every step confirmed.
//! Every recorded position stays outside the zone by the margin, the track follows the way
//! through C, the new items are reached in order, PX4 lands and disarms, and its modes while
//! flying were AUTO.MISSION, Hold, AUTO.MISSION and nothing else.
//!
//! Runs when `ANTPLAN_PX4_DIR` is set; `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use std::time::Duration;

use antplan::link::inflight::Step;
use antplan::link::replan::{replan_in_flight, NewMission, ReplanInputs};
use antplan::mission::replan::commit::closest_zone;
use antplan::mission::replan::{replan, Origin, ReplanRequest, StopModel};
use antplan::planner::Budget;
use px4_support::flight::{self as px4_flight, PX4_AUTO_MISSION, PX4_HOLD};
use sitl_support::flight::Gcs;
use sitl_support::mission::plan;
use sitl_support::replan::{positions, zone_on};

/// Simulated seconds per second of the clock, as `px4_fly` flies.
const SPEEDUP: u32 = 3;
const MARGIN_M: f64 = 3.0;
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn a_zone_declared_mid_flight_is_flown_around_on_px4_holding_in_hold() {
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(
        &sitl_support::root().join("missions/paper-30x30.yaml"),
        dir.path(),
    );
    let (px4, mut link, vehicle) = px4_flight::with_mission(&planned, SPEEDUP).await;
    let (mut api, api_vehicle) = px4_flight::api_link(&px4).await;

    let zone = zone_on(&planned.items, 8, 9, 0.85, 0.00005);
    let request = ReplanRequest {
        no_fly: vec![zone.clone()],
        goal: None,
        margin_m: Some(MARGIN_M),
        add_to_fence: false,
    };
    let home = planned.items[0].clone();
    let inputs = ReplanInputs {
        expected: &planned.items,
        grid: &planned.grid,
        zones: &request.no_fly,
        margin_m: MARGIN_M,
        clearance_m: planned.file.clearance_m,
        ceiling_m: planned.file.max_altitude_m,
        stop: StopModel {
            latency_s: f64::from(SPEEDUP),
            ..StopModel::default()
        },
        wait_for_room: Duration::from_secs(30),
    };

    let mut gcs = Gcs::new(&mut link, vehicle);
    let modes_from = px4_flight::start_mission(&mut gcs).await;
    // Our item 6 is PX4's 5.
    gcs.wait_for("the trigger item", Duration::from_secs(120), |r| {
        r.current_seq >= 5
    })
    .await;

    let mut new_items = Vec::new();
    let mut plan_from = |at, c: &_| {
        let r = replan(
            Origin {
                file: &planned.file,
                home: &home,
                home_ground_m: f64::from(home.alt_m),
            },
            planned.grid.clone(),
            at,
            c,
            &request,
            &Budget::unlimited(),
        )?;
        new_items = r.items.clone();
        Ok(NewMission::of(&r, f64::from(home.alt_m)))
    };
    let mut seen = 0;
    let opts = sitl_support::upload_options();
    let mut observe = |steps: &[antplan::link::inflight::StepRecord]| {
        for s in steps.iter().skip(seen) {
            eprintln!("replan: {} done in {:.2} s: {}", s.step, s.took_s, s.note);
        }
        seen = seen.max(steps.len());
    };
    let replanning = replan_in_flight(
        &mut api,
        &api_vehicle,
        &inputs,
        &opts,
        &mut plan_from,
        &mut observe,
    );
    let landed = |r: &sitl_support::flight::Recorder| r.was_armed && r.was_in_air && !r.armed;
    let record = gcs.wait_for("the end of the flight", Duration::from_secs(300), landed);
    let (result, ()) = tokio::join!(replanning, record);
    let report = result.unwrap_or_else(|e| panic!("{e}\n{}", px4.log_text()));
    let rec = std::mem::take(&mut gcs.rec);
    eprintln!(
        "currents {:?}, reached {:?}, {} positions, modes {:?}",
        rec.currents,
        rec.reached,
        rec.samples.len(),
        rec.modes
    );

    // Per new waypoint (PX4's seq): the closest horizontal approach while PX4 flew to it.
    let enu = |lat: f64, lon: f64| sitl_support::track::enu(report.fix.position, lat, lon);
    for it in new_items.iter().skip(1) {
        let seq = it.seq - 1;
        let (x, y) = enu(it.lat_deg, it.lon_deg);
        let closest = rec
            .samples
            .iter()
            .filter(|s| s.current_seq == seq)
            .map(|s| {
                let (sx, sy) = enu(s.lat_deg, s.lon_deg);
                (sx - x).hypot(sy - y)
            })
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "  new item {} ({:?}) at ({x:.1}, {y:.1}) m from the fix: closest {closest:.2} m",
            it.seq, it.command
        );
    }
    let steps: Vec<Step> = report.steps.iter().map(|s| s.step).collect();
    assert_eq!(
        steps,
        [
            Step::Verify,
            Step::Commit,
            Step::Plan,
            Step::Hold,
            Step::Upload,
            Step::Verify,
            Step::SetCurrent,
            Step::Auto,
            Step::Resumed,
        ]
    );
    assert_eq!(report.attempts, 1);
    let z = std::slice::from_ref(&zone);
    assert!(
        positions(&planned.items)
            .windows(2)
            .any(|w| closest_zone(z, w[0], w[1]).unwrap().1 == 0.0),
        "the old path did not cross the zone"
    );
    sitl_support::replan::assert_track_outside(&rec, &zone, MARGIN_M);
    let worst = sitl_support::replan::assert_track_follows_in(
        &rec,
        (PX4_AUTO_MISSION, PX4_HOLD),
        &positions(&new_items)[..],
        sitl_support::replan::FOLLOW_TOLERANCE_M,
    );
    eprintln!(
        "the track kept within {:.2} m of the way through C (at PX4's item {})",
        worst.0, worst.1
    );
    // The new mission's items (PX4's seqs: ours less one) reached in order after the step back,
    // to the landing (PX4 reports reaching it, ArduCopter does not). PX4 repeats MISSION_ITEM_REACHED while it flies
    // on to the next item: once each.
    let mut reached = rec.reached.clone();
    reached.dedup();
    let from = (1..reached.len())
        .rev()
        .find(|&i| reached[i] < reached[i - 1])
        .unwrap_or(0);
    let after = &reached[from..];
    assert!(after.first().is_some_and(|&s| s <= 2), "{reached:?}");
    assert!(after.windows(2).all(|w| w[0] + 1 == w[1]), "{reached:?}");
    let landing = (new_items.len() - 2) as u16;
    assert_eq!(after.last(), Some(&landing), "{reached:?}");
    let modes = &rec.modes[modes_from..];
    assert_eq!(
        modes,
        [PX4_AUTO_MISSION, PX4_HOLD, PX4_AUTO_MISSION],
        "modes while flying; {}",
        rec.said()
    );
    assert!(
        !rec.texts
            .iter()
            .any(|t| t.to_ascii_lowercase().contains("failsafe")),
        "a failsafe: {}",
        rec.said()
    );
    drop(px4);
}
