//! SITL tier: the flying sim against ArduCopter SITL in flight. One scenario, flown on
//! `antplan sim --fly` and on a fresh ArduCopter SITL through the same [`Gcs`] harness: GUIDED
//! with a position target, BRAKE, AUTO resuming at its item, a mission write in AUTO (the
//! command restarted), a mission uploaded out of AUTO and AUTO without a current item set
//! (restart at item 1), DO_SET_MISSION_CURRENT then AUTO (resume there), a shorter mission than
//! the current index written in AUTO, and DO_SET_MISSION_CURRENT once landed. Each probe is
//! reduced to what ArduCopter makes deterministic (mode, the item flown, whether it said "Auto
//! mission changed", whether it got there or stopped) and compared.
//!
//! The probes whose answers differ must be exactly the `flight_` names docs/sitl.md's "Known
//! differences of the sim" lists.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::sitl_support;

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use antplan::geo::{enu::geodetic_to_enu, LatLon};
use antplan::link::ops;
use antplan::link::{Endpoint, Link, LinkConfig, Vehicle, VehicleSelect};
use antplan::mission::{Command, Frame, MissionItem};
use mavlink::dialects::ardupilotmega::MavCmd;
use sitl_support::flight::{Gcs, AUTO, GUIDED};
use sitl_support::{known_sim_differences, sitl_bin, upload_options, Sitl, SitlOptions};

const HOME: (f64, f64, f64) = (47.397697, 8.54566, 418.9);
const SPEEDUP: u32 = 3;
/// ArduCopter's BRAKE and LAND.
const BRAKE: u32 = 17;
const LAND: u32 = 9;

/// A point `north_m`, `east_m` from home.
fn at(north_m: f64, east_m: f64) -> (f64, f64) {
    let lat = HOME.0 + north_m / 111_320.0;
    let lon = HOME.1 + east_m / (111_320.0 * HOME.0.to_radians().cos());
    (lat, lon)
}

fn item(seq: u16, command: Command, (lat, lon): (f64, f64), alt_m: f32) -> MissionItem {
    MissionItem {
        seq,
        frame: if seq == 0 {
            Frame::GLOBAL
        } else {
            Frame::GLOBAL_RELATIVE_ALT
        },
        command,
        current: seq == 0,
        autocontinue: true,
        params: [0.0; 4],
        lat_deg: lat,
        lon_deg: lon,
        alt_m,
    }
}

/// Home, take-off to 20 m, four waypoints on a 150 m square, a landing at home.
fn mission() -> Vec<MissionItem> {
    let mut items = vec![
        item(0, Command::NAV_WAYPOINT, (HOME.0, HOME.1), HOME.2 as f32),
        item(1, Command::NAV_TAKEOFF, (0.0, 0.0), 20.0),
    ];
    for (n, e) in [(150.0, 0.0), (150.0, 150.0), (0.0, 150.0), (-150.0, 150.0)] {
        let s = items.len() as u16;
        items.push(item(s, Command::NAV_WAYPOINT, at(n, e), 20.0));
    }
    let s = items.len() as u16;
    items.push(item(s, Command::NAV_LAND, (HOME.0, HOME.1), 0.0));
    items
}

/// The vehicle's horizontal distance from `p`, metres, at the last recorded position.
fn distance_to(gcs: &Gcs<'_>, p: (f64, f64)) -> f64 {
    let Some(s) = gcs.rec.samples.last() else {
        return f64::INFINITY;
    };
    let v = geodetic_to_enu(
        LatLon {
            lat_deg: p.0,
            lon_deg: p.1,
        },
        LatLon {
            lat_deg: s.lat_deg,
            lon_deg: s.lon_deg,
        },
        0.0,
    );
    v.x.hypot(v.y)
}

/// Horizontal speed over the last second of recorded positions, m/s.
fn speed(gcs: &Gcs<'_>) -> f64 {
    let s = &gcs.rec.samples;
    let Some(last) = s.last() else {
        return f64::INFINITY;
    };
    let Some(first) = s
        .iter()
        .rev()
        .find(|p| last.time_boot_ms - p.time_boot_ms >= 1000)
    else {
        return f64::INFINITY;
    };
    let v = geodetic_to_enu(
        LatLon {
            lat_deg: first.lat_deg,
            lon_deg: first.lon_deg,
        },
        LatLon {
            lat_deg: last.lat_deg,
            lon_deg: last.lon_deg,
        },
        0.0,
    );
    v.x.hypot(v.y) / (f64::from(last.time_boot_ms - first.time_boot_ms) / 1000.0)
}

/// Records until `done` holds (or `timeout_s` of wall time); whether it held.
async fn until(gcs: &mut Gcs<'_>, timeout_s: u64, done: impl Fn(&Gcs<'_>) -> bool) -> bool {
    let deadline = Instant::now() + Duration::from_secs(timeout_s);
    while !done(gcs) && Instant::now() < deadline {
        settle(gcs, Duration::from_millis(200)).await;
    }
    done(gcs)
}

/// Records until the vehicle is within `radius_m` of `p` (or `timeout_s`); whether it got there.
async fn approach(gcs: &mut Gcs<'_>, p: (f64, f64), radius_m: f64, timeout_s: u64) -> bool {
    until(gcs, timeout_s, |g| distance_to(g, p) <= radius_m).await
}

/// Recorded until `d` has passed (wall time).
async fn settle(gcs: &mut Gcs<'_>, d: Duration) {
    gcs.pump_until(Instant::now() + d).await;
}

/// Writes `items` in whatever mode the vehicle is (the raw upload a careless ground station does).
async fn write(gcs: &mut Gcs<'_>, items: &[MissionItem]) {
    let vehicle = gcs.vehicle;
    ops::upload(gcs.link, &vehicle, items, &upload_options(), &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("upload: {e}"));
}

async fn set_current(gcs: &mut Gcs<'_>, seq: u16) {
    gcs.accepted(
        "DO_SET_MISSION_CURRENT",
        MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
        [f32::from(seq), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
    .await;
}

/// The scenario; `prearm`: wait for the vehicle's own pre-arm checks (SITL reports them in
/// SYS_STATUS, the sim does not).
async fn fly(link: &mut Link, vehicle: Vehicle, prearm: bool) -> Vec<(&'static str, String)> {
    let items = mission();
    let mut gcs = Gcs::new(link, vehicle);
    write(&mut gcs, &items).await;
    gcs.request_streams().await;
    if prearm {
        gcs.arm_and_start().await;
    } else {
        gcs.set_mode(GUIDED).await;
        gcs.accepted(
            "arm",
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
        .await;
        gcs.accepted("mission start", MavCmd::MAV_CMD_MISSION_START, [0.0; 7])
            .await;
        gcs.wait_for("AUTO", Duration::from_secs(10), |r| r.mode == AUTO)
            .await;
    }
    let mut out = Vec::new();
    let long = Duration::from_secs(120);
    gcs.wait_for("item 3", long, |r| r.current_seq == 3).await;

    // GUIDED with a position target 40 m west of item 2's corner.
    gcs.set_mode(GUIDED).await;
    let target = at(150.0, -40.0);
    let peers = gcs.link.peers(&gcs.vehicle);
    let msg = antplan::link::commit::position_target(
        peers,
        LatLon {
            lat_deg: target.0,
            lon_deg: target.1,
        },
        HOME.2 + 20.0,
    );
    gcs.link.send(&msg).await.unwrap();
    let near = approach(&mut gcs, target, 3.0, 60).await;
    out.push((
        "flight_guided_target",
        format!("mode {}, within 3 m of the target: {}", gcs.rec.mode, near),
    ));

    // Back to AUTO: on to item 3 again, at once a write in AUTO that moves item 3.
    gcs.set_mode(AUTO).await;
    settle(&mut gcs, Duration::from_secs(1)).await;
    out.push((
        "flight_auto_resumes_its_item",
        format!("mode {}, item {}", gcs.rec.mode, gcs.rec.current_seq),
    ));
    let mut moved = items.clone();
    // 150 m north of where it was: the way there passes item 3's old place 117 m off.
    let (lat, lon) = at(300.0, 150.0);
    moved[3].lat_deg = lat;
    moved[3].lon_deg = lon;
    write(&mut gcs, &moved).await;
    // The STATUSTEXT comes while the upload reads the link: what shows is where it flies.
    let near = approach(&mut gcs, (lat, lon), 30.0, 40).await;
    out.push((
        "flight_write_in_auto",
        format!(
            "mode {}, item {}, within 30 m of the moved item 3: {}",
            gcs.rec.mode, gcs.rec.current_seq, near
        ),
    ));

    // BRAKE on the way there.
    gcs.set_mode(BRAKE).await;
    let stopped = until(&mut gcs, 20, |g| speed(g) <= 0.3).await;
    out.push((
        "flight_brake_stops",
        format!("mode {}, stopped: {stopped}", gcs.rec.mode),
    ));

    // In BRAKE: upload a changed mission, then AUTO without a current item set.
    write(&mut gcs, &items).await;
    let before = gcs.rec.current_seq;
    gcs.set_mode(AUTO).await;
    settle(&mut gcs, Duration::from_secs(2)).await;
    out.push((
        "flight_auto_after_an_upload",
        format!(
            "item {before} before, mode {}, item {}",
            gcs.rec.mode, gcs.rec.current_seq
        ),
    ));

    // In BRAKE: upload a mission shorter than the item it flew, then AUTO.
    gcs.set_mode(BRAKE).await;
    write(&mut gcs, &items[..3]).await;
    let before = gcs.rec.current_seq;
    gcs.set_mode(AUTO).await;
    settle(&mut gcs, Duration::from_secs(2)).await;
    out.push((
        "flight_auto_after_a_shorter_upload",
        format!(
            "item {before} before, mode {}, item {}",
            gcs.rec.mode, gcs.rec.current_seq
        ),
    ));
    gcs.set_mode(GUIDED).await;
    write(&mut gcs, &items).await;

    // GUIDED, DO_SET_MISSION_CURRENT 4, AUTO: it resumes at item 4.
    gcs.set_mode(GUIDED).await;
    set_current(&mut gcs, 4).await;
    settle(&mut gcs, Duration::from_secs(1)).await;
    let reported = gcs.rec.current_seq;
    gcs.set_mode(AUTO).await;
    settle(&mut gcs, Duration::from_secs(2)).await;
    out.push((
        "flight_set_current_then_auto",
        format!(
            "item {reported} reported in GUIDED, mode {}, item {}",
            gcs.rec.mode, gcs.rec.current_seq
        ),
    ));

    // A mission shorter than the current index, written in AUTO: it keeps its old target.
    write(&mut gcs, &items[..4]).await;
    let old4 = (items[4].lat_deg, items[4].lon_deg);
    let near = approach(&mut gcs, old4, 5.0, 40).await;
    out.push((
        "flight_shorter_mission_in_auto",
        format!(
            "mode {}, reached the deleted item 4: {}",
            gcs.rec.mode, near
        ),
    ));

    // LAND where it is; once landed and disarmed, DO_SET_MISSION_CURRENT 2.
    gcs.set_mode(LAND).await;
    gcs.wait_for("the disarm", Duration::from_secs(120), |r| !r.armed)
        .await;
    let result = gcs
        .command(
            MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
            [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
        .await;
    settle(&mut gcs, Duration::from_secs(1)).await;
    out.push((
        "flight_set_current_when_landed",
        format!("{result:?}, item {}", gcs.rec.current_seq),
    ));
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn the_sim_flies_the_in_flight_probes_as_arducopter_sitl_does() {
    let bin = sitl_bin();
    let speedup = SPEEDUP.to_string();
    let sim = sitl_support::SimProcess::start(&["--fly", "--speedup", &speedup]);
    let endpoint: Endpoint = sim.endpoint.parse().unwrap();
    // Both flights at once: the vehicles are independent and most of the time is waiting.
    let on_sim = async {
        let mut link = Link::connect(&endpoint, LinkConfig::default())
            .await
            .unwrap();
        let vehicle = link
            .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(10))
            .await
            .unwrap();
        fly(&mut link, vehicle, false).await
    };
    let on_sitl = async {
        let mut opts = SitlOptions::at(HOME.0, HOME.1, HOME.2);
        opts.speedup = SPEEDUP;
        let (sitl, mut link, vehicle) = Sitl::start(&bin, &opts).await;
        let answers = fly(&mut link, vehicle, true).await;
        (sitl, answers)
    };
    let (sim_answers, (sitl, sitl_answers)) = tokio::join!(on_sim, on_sitl);
    let mut differ = BTreeSet::new();
    for ((name, sim), (_, real)) in sim_answers.iter().zip(&sitl_answers) {
        let same = sim == real;
        eprintln!(
            "{} {name}\n    sitl: {real}\n    sim:  {sim}",
            if same { "  " } else { "≠ " }
        );
        if !same {
            differ.insert(name.to_string());
        }
    }
    assert_eq!(
        differ,
        known_sim_differences(true),
        "the flight probes whose answers differ (left) are not the `flight_` ones docs/sitl.md lists \
         under \"Known differences of the sim\" (right)\n{}",
        sitl.log_tail()
    );
}
