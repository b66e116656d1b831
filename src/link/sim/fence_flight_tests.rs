//! The flying sim against a fence, end to end without sockets: the fence and the mission go up
//! through the ground station's own machines, FENCE_ENABLE through the parameter machine (with
//! losses), then the vehicle flies into each kind of breach and must report it and return.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{FenceBreach, MavCmd, MavMessage};

use super::fly::{FlyConfig, COPTER_RTL};
use super::virtual_link::{run_virtual, Direction};
use super::{SimVehicle, VehicleConfig};
use crate::link::list::MissionList;
use crate::link::machine::{Machine, TransferConfig};
use crate::link::params::{ParamOp, Params};
use crate::link::testutil::{fence, gcs_header, peers};
use crate::link::upload::Upload;
use crate::mission::{Command, Frame, MissionItem};

fn wp(seq: u16, command: Command, lat_deg: f64, lon_deg: f64, alt_m: f32) -> MissionItem {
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
        lat_deg,
        lon_deg,
        alt_m,
    }
}

fn run<M: Machine>(m: &mut M, v: &mut SimVehicle, t0: Instant) -> M::Output {
    let mut drop = |_: Direction, _: &MavMessage| false;
    run_virtual(m, gcs_header(), v, &mut drop, t0, Duration::from_secs(60))
        .outcome
        .expect("the machine finished")
        .expect("the transfer succeeded")
}

/// What the flight showed: breaches reported, the last FENCE_STATUS, whether the heartbeat said
/// RTL, and where the vehicle ended.
struct Flight {
    statustexts: Vec<String>,
    status: Option<(u8, FenceBreach, u16)>,
    rtl_seen: bool,
    landed_home: bool,
}

/// Uploads the test fence and a mission to `target` (`alt_m` above home), enables the fence
/// with `params`, and flies until the vehicle lands (at most 10 simulated minutes).
fn fly_to(target: (f64, f64), alt_m: f32, params: &[(&str, f32)]) -> Flight {
    let t0 = Instant::now();
    let mut v = SimVehicle::new(
        VehicleConfig {
            fly: Some(FlyConfig {
                speedup: 1.0,
                default_speed_m_s: 20.0,
                report_period: Duration::from_millis(200),
            }),
            ..VehicleConfig::default()
        },
        t0,
    );
    let cfg = TransferConfig::default();
    let mut up = Upload::of_list(MissionList::Fence, fence(), peers(), cfg, t0).unwrap();
    run(&mut up, &mut v, t0);
    let home = (46.5, 8.25);
    let mission = vec![
        wp(0, Command::NAV_WAYPOINT, home.0, home.1, 500.0),
        wp(1, Command::NAV_TAKEOFF, 0.0, 0.0, 30.0),
        wp(2, Command::NAV_WAYPOINT, target.0, target.1, alt_m),
        wp(3, Command::NAV_LAND, target.0, target.1, 0.0),
    ];
    let mut up = Upload::new(mission, peers(), cfg, t0).unwrap();
    run(&mut up, &mut v, t0);
    let ops = params
        .iter()
        .map(|(n, x)| ParamOp::Set(n.to_string(), *x))
        .collect();
    // The first PARAM_SET and the first echo are lost: the machine sends again.
    let mut p = Params::new(ops, peers(), cfg, t0).unwrap();
    let (mut lost_set, mut lost_echo) = (false, false);
    let mut drop = |d: Direction, m: &MavMessage| match (d, m) {
        (Direction::Up, MavMessage::PARAM_SET(_)) if !lost_set => {
            lost_set = true;
            true
        }
        (Direction::Down, MavMessage::PARAM_VALUE(_)) if !lost_echo => {
            lost_echo = true;
            true
        }
        _ => false,
    };
    let reports = run_virtual(
        &mut p,
        gcs_header(),
        &mut v,
        &mut drop,
        t0,
        Duration::from_secs(60),
    )
    .outcome
    .unwrap()
    .unwrap();
    assert_eq!(reports.len(), params.len());
    assert!(reports[0].attempts >= 2, "{reports:?}");
    let start = MavMessage::COMMAND_LONG(mavlink::dialects::ardupilotmega::COMMAND_LONG_DATA {
        target_system: 1,
        target_component: 1,
        command: MavCmd::MAV_CMD_MISSION_START,
        ..Default::default()
    });
    let mut now = t0 + Duration::from_secs(1);
    v.handle(&gcs_header(), &start, now);
    let mut flight = Flight {
        statustexts: Vec::new(),
        status: None,
        rtl_seen: false,
        landed_home: false,
    };
    let mut last_position = None;
    for _ in 0..3000 {
        now += Duration::from_millis(200);
        v.tick(now);
        while let Some(m) = v.poll_transmit() {
            match m {
                MavMessage::STATUSTEXT(t) => flight
                    .statustexts
                    .push(t.text.to_str().unwrap_or("").to_string()),
                MavMessage::FENCE_STATUS(s) => {
                    flight.status = Some((s.breach_status, s.breach_type, s.breach_count))
                }
                MavMessage::HEARTBEAT(h) if h.custom_mode == COPTER_RTL => flight.rtl_seen = true,
                MavMessage::GLOBAL_POSITION_INT(g) => last_position = Some((g.lat, g.lon, g.relative_alt)),
                MavMessage::MISSION_CURRENT(c)
                    if c.mission_state
                        == mavlink::dialects::ardupilotmega::MissionState::MISSION_STATE_COMPLETE =>
                {
                    let (lat, lon, rel) = last_position.unwrap_or_default();
                    flight.landed_home = (lat - 465_000_000).abs() < 10
                        && (lon - 82_500_000).abs() < 10
                        && rel.abs() < 500;
                    return flight;
                }
                _ => {}
            }
        }
    }
    flight
}

const ON: [(&str, f32); 3] = [
    ("FENCE_TYPE", 5.0),
    ("FENCE_ALT_MAX", 100.0),
    ("FENCE_ENABLE", 1.0),
];

fn assert_breached_and_returned(f: &Flight, kind: FenceBreach) {
    assert_eq!(f.statustexts, ["Fence Breached"], "one breach reported");
    let (_, reported, count) = f.status.expect("FENCE_STATUS while enabled");
    assert_eq!((reported, count), (kind, 1));
    assert!(f.rtl_seen, "the heartbeat shows RTL");
    assert!(f.landed_home, "the vehicle came home and landed");
}

#[test]
fn leaving_the_inclusion_polygon_is_a_breach_and_the_vehicle_returns() {
    let f = fly_to((46.515, 8.25), 40.0, &ON);
    assert_breached_and_returned(&f, FenceBreach::FENCE_BREACH_BOUNDARY);
}

#[test]
fn entering_an_exclusion_polygon_or_circle_is_a_breach() {
    let f = fly_to((46.5018, 8.252), 40.0, &ON);
    assert_breached_and_returned(&f, FenceBreach::FENCE_BREACH_BOUNDARY);
    let f = fly_to((46.496, 8.246), 40.0, &ON);
    assert_breached_and_returned(&f, FenceBreach::FENCE_BREACH_BOUNDARY);
}

#[test]
fn climbing_over_fence_alt_max_is_a_breach() {
    let f = fly_to((46.505, 8.245), 150.0, &ON);
    assert_breached_and_returned(&f, FenceBreach::FENCE_BREACH_MAXALT);
}

#[test]
fn a_disabled_fence_is_crossed_without_a_word() {
    let f = fly_to((46.515, 8.25), 40.0, &[("FENCE_ENABLE", 0.0)]);
    assert!(f.statustexts.is_empty());
    assert!(f.status.is_none());
    assert!(!f.rtl_seen);
    assert!(!f.landed_home, "it landed at the target, outside the fence");
}
