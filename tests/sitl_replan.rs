//! SITL tier: in-flight re-plans on ArduCopter SITL (`antplan::link::replan`). The copter flies
//! paper-30x30 in AUTO; a zone is declared across its path ahead; the re-plan runs over UDP through
//! the loss proxy (`--serial1`), while the test records the flight over the loss-free SERIAL0 the
//! whole time. The re-plan must confirm every step; ArduCopter must never say "Auto mission
//! changed"; every recorded position stays outside the zone by the margin; the new items are
//! reached in order; it lands and disarms. Variants: 10 % loss each way, the link cut for 12 s
//! after planning, and a zone inside the stopping distance (BRAKE, nothing uploaded). Without
//! loss, through the daemon's API: `tests/sitl_daemon.rs`.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::sitl_support;

use std::time::Duration;

use antplan::geo::LatLon;
use antplan::link::inflight::Step;
use antplan::link::ops::UploadOptions;
use antplan::link::replan::{
    replan_in_flight, NewMission, ReplanFailure, ReplanInputs, ReplanReport, ReplanStop,
};
use antplan::link::{Endpoint, Link, LinkConfig, TransferConfig, VehicleSelect};
use antplan::mission::replan::commit::closest_zone;
use antplan::mission::replan::{replan, Origin, ReplanRequest, StopModel};
use antplan::mission::{MissionItem, NoFlyZone};
use antplan::planner::Budget;
use sitl_support::flight::{Gcs, Recorder};
use sitl_support::mission::{plan, Planned};
use sitl_support::proxy::LossProxy;
use sitl_support::replan::{positions, zone_on};
use sitl_support::{root, sitl_bin, upload_options, Sitl, SitlOptions};

const SPEEDUP: u32 = 3;
const MARGIN_M: f64 = 3.0;
/// ArduCopter's BRAKE.
const BRAKE: u32 = 17;

/// Runs the re-plan over `link`; returns it and the new items.
async fn run_replan(
    link: &mut Link,
    planned: &Planned,
    request: &ReplanRequest,
    cut: Option<(&LossProxy, Duration)>,
) -> (Result<ReplanReport, ReplanFailure>, Vec<MissionItem>) {
    let vehicle = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(20))
        .await
        .expect("the vehicle through the proxy");
    let file = &planned.file;
    let home = planned.items[0].clone();
    let inputs = ReplanInputs {
        expected: &planned.items,
        grid: &planned.grid,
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
    let opts = UploadOptions {
        transfer: TransferConfig {
            retries: 20,
            item_retries: 40,
            ..TransferConfig::default()
        },
        ..upload_options()
    };
    let mut new_items = Vec::new();
    let mut plan_from = |at, c: &_| {
        let r = replan(
            Origin {
                file,
                home: &home,
                home_ground_m: f64::from(home.alt_m),
            },
            planned.grid.clone(),
            at,
            c,
            request,
            &Budget::unlimited(),
        )?;
        new_items = r.items.clone();
        Ok(NewMission::of(&r, f64::from(home.alt_m)))
    };
    let mut seen = 0;
    let mut cut = cut;
    let r = replan_in_flight(
        link,
        &vehicle,
        &inputs,
        &opts,
        &mut plan_from,
        &mut |steps| {
            for s in steps.iter().skip(seen) {
                eprintln!("replan: {} done in {:.2} s: {}", s.step, s.took_s, s.note);
            }
            seen = seen.max(steps.len());
            // Once planned, before the upload: the link goes for a while.
            if steps.last().is_some_and(|s| s.step == Step::Plan) {
                if let Some((proxy, d)) = cut.take() {
                    // The commit's position target is in the proxy's socket now: a loaded proxy
                    // thread could still drop it once cut (the vehicle would then hold at its
                    // stopping point, not at C). Blocking here holds the re-plan back too, so
                    // nothing of the upload passes before the cut.
                    std::thread::sleep(Duration::from_millis(500));
                    eprintln!("link cut for {} s", d.as_secs());
                    proxy.cut_for(d);
                }
            }
        },
    )
    .await;
    (r, new_items)
}

/// A flight with a re-plan, recorded.
struct Flown {
    planned: Planned,
    zone: NoFlyZone,
    result: Result<ReplanReport, ReplanFailure>,
    new_items: Vec<MissionItem>,
    rec: Recorder,
    /// The vehicle's fence list after the flight.
    fence: Vec<MissionItem>,
    sitl: Sitl,
}

impl Flown {
    /// The re-plan's report (the re-plan must have succeeded: else the failure and SITL's log).
    fn take_report(&mut self) -> ReplanReport {
        let none = Err(ReplanFailure {
            error: ReplanStop::NotResumed("taken".into()),
            steps: Vec::new(),
            left: String::new(),
        });
        std::mem::replace(&mut self.result, none)
            .unwrap_or_else(|e| panic!("{e}\n{}", self.sitl.log_tail()))
    }
}

/// Flies paper-30x30 on SITL, and once it heads for item `trigger`, re-plans around `zone` (and
/// adds it to the fence with `add_to_fence`) over the proxy (dropping `drop` each way) while
/// recording over SERIAL0 until it lands (or `until` holds).
async fn fly_and_replan(
    drop: f64,
    cut: Option<Duration>,
    trigger: u16,
    zone: impl Fn(&[MissionItem]) -> NoFlyZone,
    add_to_fence: bool,
    until: impl Fn(&Recorder) -> bool,
) -> Flown {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join("missions/paper-30x30.yaml"), dir.path());
    let proxy = LossProxy::start(drop, 7);
    let (lat, lon, alt) = planned.home();
    let mut sitl_opts = SitlOptions::at(lat, lon, alt);
    sitl_opts.speedup = SPEEDUP;
    sitl_opts.extra = vec![
        "--serial1".into(),
        format!("udpclient:127.0.0.1:{}", proxy.vehicle_port),
    ];
    let (sitl, mut clean, vehicle) = Sitl::start(&bin, &sitl_opts).await;
    antplan::link::ops::upload(
        &mut clean,
        &vehicle,
        &planned.items,
        &upload_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("{e}\n{}", sitl.log_tail()));
    let zone = zone(&planned.items);
    let request = ReplanRequest {
        no_fly: vec![zone.clone()],
        goal: None,
        margin_m: Some(MARGIN_M),
        add_to_fence,
    };
    let endpoint: Endpoint = format!("udpout:127.0.0.1:{}", proxy.gcs_port)
        .parse()
        .unwrap();
    let mut lossy = Link::connect(&endpoint, LinkConfig::default())
        .await
        .unwrap();

    let mut gcs = Gcs::new(&mut clean, vehicle);
    gcs.request_streams().await;
    gcs.arm_and_start().await;
    gcs.wait_for("the trigger item", Duration::from_secs(120), |r| {
        r.current_seq >= trigger
    })
    .await;
    let record = async {
        gcs.wait_for("the end of the flight", Duration::from_secs(240), &until)
            .await;
    };
    let ((result, new_items), ()) = tokio::join!(
        run_replan(&mut lossy, &planned, &request, cut.map(|d| (&proxy, d))),
        record
    );
    let rec = std::mem::take(&mut gcs.rec);
    eprintln!(
        "currents {:?}, reached {:?}, {} positions; dropped {} datagrams",
        rec.currents,
        rec.reached,
        rec.samples.len(),
        proxy
            .counters
            .dropped
            .load(std::sync::atomic::Ordering::Relaxed)
    );
    let fence = antplan::link::ops::download_list(
        gcs.link,
        &gcs.vehicle,
        antplan::link::list::MissionList::Fence,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("the fence list: {e}"))
    .items;
    Flown {
        planned,
        zone,
        result,
        new_items,
        rec,
        fence,
        sitl,
    }
}

fn landed(r: &Recorder) -> bool {
    r.was_armed && r.was_in_air && !r.armed
}

/// The checks of a re-plan flown to its landing (with the new zone added to the fence when the
/// steps say so).
fn assert_flown_around(f: &Flown, report: &ReplanReport) {
    let Flown {
        planned,
        zone,
        new_items,
        rec,
        ..
    } = f;
    let steps: Vec<Step> = report
        .steps
        .iter()
        .map(|s| s.step)
        .filter(|&s| s != Step::Retry)
        .collect();
    let fenced = steps.contains(&Step::Fence);
    let mut expected = vec![Step::Verify, Step::Commit, Step::Plan];
    if fenced {
        expected.push(Step::Fence);
    }
    expected.extend([
        Step::Guided,
        Step::Upload,
        Step::Verify,
        Step::SetCurrent,
        Step::Auto,
        Step::Resumed,
    ]);
    assert_eq!(steps, expected);
    // The vehicle's fence: the zone's four vertices as an exclusion polygon, or none at all
    // (paper-30x30 has no fence).
    let exclusion: Vec<&MissionItem> = f
        .fence
        .iter()
        .filter(|i| i.command == antplan::mission::fence::FENCE_POLYGON_VERTEX_EXCLUSION)
        .collect();
    if fenced {
        assert_eq!(exclusion.len(), zone.polygon.len(), "{:?}", f.fence);
        for p in &zone.polygon {
            assert!(
                exclusion
                    .iter()
                    .any(|v| (v.lat_deg - p.lat_deg).abs() < 1e-6
                        && (v.lon_deg - p.lon_deg).abs() < 1e-6),
                "{p:?} not in {exclusion:?}"
            );
        }
    } else {
        assert!(f.fence.is_empty(), "{:?}", f.fence);
    }
    let z = std::slice::from_ref(zone);
    assert!(
        positions(&planned.items)
            .windows(2)
            .any(|w| closest_zone(z, w[0], w[1]).unwrap().1 == 0.0),
        "the old path did not cross the zone"
    );
    sitl_support::replan::assert_track_outside(rec, zone, MARGIN_M);
    let worst = sitl_support::replan::assert_track_follows(rec, &positions(new_items)[..]);
    eprintln!(
        "the track kept within {:.2} m of the way through C (at item {})",
        worst.0, worst.1
    );
    sitl_support::replan::assert_new_items_in_order(rec, new_items.len());
    sitl_support::replan::assert_one_hold_in_guided(rec);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_replan_through_ten_percent_loss_on_sitl_is_flown_around() {
    // With the zone added to the vehicle's fence too.
    let mut f = fly_and_replan(
        0.1,
        None,
        6,
        |items| zone_on(items, 8, 9, 0.85, 0.00005),
        true,
        landed,
    )
    .await;
    let report = f.take_report();
    assert_flown_around(&f, &report);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_zone_inside_the_stopping_distance_on_sitl_brakes() {
    // Flying the long leg 8 → 9 (127 m), a zone 44 m along it: inside the way to any C.
    let Flown {
        result,
        new_items,
        rec,
        sitl,
        ..
    } = fly_and_replan(
        0.0,
        None,
        9,
        |items| zone_on(items, 8, 9, 0.35, 0.00004),
        false,
        |r| r.mode == BRAKE || landed(r),
    )
    .await;
    let failed = match result {
        Err(f) => f,
        Ok(_) => panic!("the re-plan went ahead\n{}", sitl.log_tail()),
    };
    assert!(
        matches!(failed.error, ReplanStop::Braked { .. }),
        "{failed}"
    );
    assert_eq!(
        failed.steps.last().map(|s| s.step),
        Some(Step::Brake),
        "{failed}"
    );
    assert!(new_items.is_empty(), "nothing was planned");
    assert_eq!(rec.mode, BRAKE);
    assert!(
        !rec.texts.iter().any(|t| t.contains("Auto mission changed")),
        "{:?}",
        rec.texts
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_link_cut_for_12_s_before_the_upload_holds_at_c_then_resumes() {
    let mut f = fly_and_replan(
        0.0,
        Some(Duration::from_secs(12)),
        6,
        |items| zone_on(items, 8, 9, 0.85, 0.00005),
        false,
        landed,
    )
    .await;
    let report = f.take_report();
    // The first attempt did not get GUIDED confirmed through the outage; the second went through.
    assert!(report.attempts >= 2, "{}", report.attempts);
    assert!(
        report.steps.iter().any(|s| s.step == Step::Retry),
        "{:?}",
        report.steps
    );
    // Held in GUIDED from the commit through the outage until AUTO: at least the cut's 12 s of
    // wall time (the vehicle's own clock runs slower than 3 × on a loaded machine), at C (within
    // 3 m) from its arrival on, and at C when AUTO resumed.
    let pr = antplan::mission::fence::geometry::Projection::new(report.commit.position);
    let from_c = |s: &sitl_support::flight::Sample| {
        pr.xy(LatLon {
            lat_deg: s.lat_deg,
            lon_deg: s.lon_deg,
        })
        .dist(antplan::mission::fence::geometry::Xy { x: 0.0, y: 0.0 })
    };
    let hold: Vec<&sitl_support::flight::Sample> = f
        .rec
        .samples
        .iter()
        .skip_while(|s| s.mode != sitl_support::flight::AUTO)
        .skip_while(|s| s.mode == sitl_support::flight::AUTO)
        .take_while(|s| s.mode == sitl_support::flight::GUIDED)
        .collect();
    let (Some(first), Some(last)) = (hold.first(), hold.last()) else {
        panic!("no position in GUIDED after AUTO: modes {:?}", f.rec.modes);
    };
    let held = last.at - first.at;
    assert!(held >= Duration::from_secs(12), "GUIDED for {held:?} only");
    let at_c: Vec<f64> = hold
        .iter()
        .map(|s| from_c(s))
        .skip_while(|&d| d >= 3.0)
        .collect();
    let worst = at_c.iter().copied().fold(f64::NAN, f64::max);
    eprintln!(
        "GUIDED for {held:?}; at C for {} of {} positions, at most {worst:.2} m from it",
        at_c.len(),
        hold.len()
    );
    let closest = hold.iter().map(|s| from_c(s)).fold(f64::INFINITY, f64::min);
    assert!(
        !at_c.is_empty(),
        "never within 3 m of C in GUIDED (at best {closest:.1} m)"
    );
    assert!(worst < 3.0, "{worst:.2} m from C after reaching it");
    assert_flown_around(&f, &report);
}
