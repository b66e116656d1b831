//! SITL tier: an in-flight re-plan on ArduCopter SITL (`antplan::link::replan`). The copter flies
//! paper-30x30 in AUTO; a zone is declared across its path ahead; the re-plan must confirm every
//! step (the vehicle holds the mission, commit, plan, GUIDED, upload, verify, current item, AUTO,
//! resumed), ArduCopter must never say "Auto mission changed", and after AUTO every recorded
//! position stays outside the zone by the margin, the new items are reached in order from C, it
//! lands and disarms.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::sitl_support;

use std::time::Duration;

use antplan::geo::LatLon;
use antplan::link::inflight::Step;
use antplan::link::replan::{replan_in_flight, ReplanInputs};
use antplan::mission::replan::commit::closest_zone;
use antplan::mission::replan::{replan, Origin, ReplanRequest, StopModel};
use antplan::mission::NoFlyZone;
use antplan::planner::Budget;
use sitl_support::flight::Gcs;
use sitl_support::mission::plan;
use sitl_support::{root, sitl_bin, upload_options, Sitl, SitlOptions};

const SPEEDUP: u32 = 3;
const MARGIN_M: f64 = 3.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_zone_declared_mid_flight_on_sitl_is_flown_around() {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join("missions/paper-30x30.yaml"), dir.path());
    let (lat, lon, alt) = planned.home();
    let mut sitl_opts = SitlOptions::at(lat, lon, alt);
    sitl_opts.speedup = SPEEDUP;
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &sitl_opts).await;
    let opts = upload_options();
    antplan::link::ops::upload(&mut link, &vehicle, &planned.items, &opts, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", sitl.log_tail()));

    // A zone on the long leg from item 12 to 13, 85 % along.
    let (a, b) = (&planned.items[12], &planned.items[13]);
    let t = 0.85;
    let (clat, clon) = (
        a.lat_deg + t * (b.lat_deg - a.lat_deg),
        a.lon_deg + t * (b.lon_deg - a.lon_deg),
    );
    let h = 0.00005;
    let zone = NoFlyZone {
        name: Some("fire".into()),
        polygon: [(-h, -h), (-h, h), (h, h), (h, -h)]
            .iter()
            .map(|(dlat, dlon)| LatLon {
                lat_deg: clat + dlat,
                lon_deg: clon + dlon,
            })
            .collect(),
    };
    let request = ReplanRequest {
        no_fly: vec![zone.clone()],
        goal: None,
        margin_m: Some(MARGIN_M),
    };

    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.request_streams().await;
    gcs.arm_and_start().await;
    gcs.wait_for("item 10", Duration::from_secs(120), |r| r.current_seq >= 10)
        .await;
    let before = std::mem::take(&mut gcs.rec);
    drop(gcs);

    let file = planned.file.clone();
    let grid = planned.grid.clone();
    let home = planned.items[0].clone();
    let home_ground_m = f64::from(home.alt_m);
    let inputs = ReplanInputs {
        expected: &planned.items,
        grid: &grid,
        zones: &request.no_fly,
        margin_m: MARGIN_M,
        clearance_m: file.clearance_m,
        ceiling_m: file.max_altitude_m,
        stop: StopModel {
            latency_s: f64::from(SPEEDUP),
            ..StopModel::default()
        },
        wait_for_room: Duration::from_secs(30),
    };
    let mut new_items = Vec::new();
    let mut plan_from = |at, c: &_| {
        let r = replan(
            Origin {
                file: &file,
                home: &home,
                home_ground_m,
            },
            grid.clone(),
            at,
            c,
            &request,
            &Budget::unlimited(),
        )?;
        new_items = r.items.clone();
        Ok(r.items)
    };
    let mut seen = 0;
    let report = replan_in_flight(
        &mut link,
        &vehicle,
        &inputs,
        &opts,
        &mut plan_from,
        &mut |steps| {
            for s in steps.iter().skip(seen) {
                eprintln!("replan: {} done in {:.2} s: {}", s.step, s.took_s, s.note);
            }
            seen = seen.max(steps.len());
        },
    )
    .await
    .unwrap_or_else(|f| panic!("{f}\n{}", sitl.log_tail()));
    let steps: Vec<Step> = report.steps.iter().map(|s| s.step).collect();
    assert_eq!(
        steps,
        [
            Step::Verify,
            Step::Commit,
            Step::Plan,
            Step::Guided,
            Step::Upload,
            Step::Verify,
            Step::SetCurrent,
            Step::Auto,
            Step::Resumed
        ]
    );
    // The old path crossed the zone, the new one keeps the margin.
    let pts = |items: &[antplan::mission::MissionItem]| -> Vec<LatLon> {
        items
            .iter()
            .skip(1)
            .filter(|i| i.lat_deg != 0.0)
            .map(|i| LatLon {
                lat_deg: i.lat_deg,
                lon_deg: i.lon_deg,
            })
            .collect()
    };
    let z = std::slice::from_ref(&zone);
    assert!(pts(&planned.items)
        .windows(2)
        .any(|w| closest_zone(z, w[0], w[1]).unwrap().1 == 0.0));

    let mut gcs = Gcs::new(&mut link, vehicle);
    gcs.record_until_disarmed(Duration::from_secs(240)).await;
    let rec = gcs.rec;
    eprintln!(
        "before: currents {:?}; after: currents {:?}, reached {:?}; {} positions",
        before.currents,
        rec.currents,
        rec.reached,
        rec.samples.len()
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
    // Every position after the resume, as straight hops between samples, keeps the margin.
    let track: Vec<LatLon> = rec
        .samples
        .iter()
        .map(|s| LatLon {
            lat_deg: s.lat_deg,
            lon_deg: s.lon_deg,
        })
        .collect();
    assert!(track.len() > 10, "{}", track.len());
    for w in track.windows(2) {
        let d = closest_zone(z, w[0], w[1]).unwrap().1;
        assert!(d >= MARGIN_M, "the track came {d:.2} m from the zone");
    }
    // The new items from C (1) on, in order, up to the one before the landing.
    assert!(
        rec.reached.windows(2).all(|w| w[0] < w[1]),
        "{:?}",
        rec.reached
    );
    assert_eq!(
        rec.reached.last().map(|&s| usize::from(s)),
        Some(new_items.len() - 2),
        "{:?}",
        rec.reached
    );
    assert!(
        rec.currents.contains(&((new_items.len() - 1) as u16)),
        "{:?}",
        rec.currents
    );
    drop(sitl);
}
