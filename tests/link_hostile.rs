//! Broken and crowded-link vehicles (scripted test doubles on 127.0.0.1) end with the right
//! verdict in bounded time: a second ground station's DENIED is not ours, a companion computer
//! answering for the autopilot is heard, and a vehicle that makes no progress, asks past the
//! count or acknowledges early fails with what it did instead of hanging or starting again.

use std::time::{Duration, Instant};

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::verify::CompareRules;
use antplan::link::{TransferConfig, TransferError};
use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MavMissionType, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
};

use crate::link_support::double::{self, ack, request, upload_server};
use crate::link_support::{connect_to, mission, write_waypoints};

/// 0.1 s × 5: a window of 0.5 s.
fn transfer() -> TransferConfig {
    TransferConfig {
        timeout: Duration::from_millis(100),
        item_timeout: Duration::from_millis(20),
        min_item_timeout: Duration::from_millis(5),
        retries: 5,
        item_retries: 5,
        pipeline: 1,
    }
}

async fn upload_to(vehicle: &double::Double, verify: bool) -> Result<(), antplan::link::LinkError> {
    let (mut link, v) = connect_to(&vehicle.endpoint.parse().unwrap(), None).await?;
    let options = UploadOptions {
        transfer: transfer(),
        verify,
        home_item: HomeItem::Send,
        rules: Some(CompareRules::exact()),
    };
    ops::upload(&mut link, &v, &mission(20), &options, &mut |_, _| {})
        .await
        .map(|_| ())
}

/// A verified upload to `vehicle` that fails on the first attempt, without starting again, in
/// well under the 8 attempts' time: its transfer error.
async fn fails_at_once(vehicle: &double::Double) -> TransferError {
    let started = Instant::now();
    let err = upload_to(vehicle, true).await.unwrap_err();
    assert!(!err.to_string().contains("tried"), "started again: {err}");
    // The failure itself is immediate; what follows is reading what the vehicle holds, which
    // this one never answers (6 × 0.1 s).
    let took = started.elapsed();
    assert!(took < Duration::from_secs(3), "{took:?}");
    err.transfer_error().cloned().expect("a transfer error")
}

/// Runs `antplan ARGS` for at most `limit`: (exit code, stderr, time taken); killed at the limit.
fn antplan_within(args: &[&str], limit: Duration) -> (Option<i32>, String, Duration) {
    use std::io::Read;
    let started = Instant::now();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    let _ = child.stderr.take().unwrap().read_to_string(&mut err);
    (code, err, started.elapsed())
}

const CLI_FAST: &[&str] = &[
    "--timeout",
    "0.2",
    "--retries",
    "5",
    "--item-timeout",
    "0.05",
    "--heartbeat-timeout",
    "3",
];

#[tokio::test]
async fn a_denied_for_a_second_ground_station_at_255_0_is_not_ours() {
    // ArduPilot answers a pymavlink GCS (255/0) polling the mission mid-upload with DENIED.
    let vehicle = double::start(
        1,
        upload_server(|seq| {
            if seq == 1 {
                vec![ack(MavMissionResult::MAV_MISSION_DENIED, 255, 0)]
            } else {
                Vec::new()
            }
        }),
    );
    upload_to(&vehicle, false)
        .await
        .expect("the other GCS's DENIED ended our upload");
}

#[tokio::test]
async fn mission_replies_from_a_companion_component_are_the_vehicle_s() {
    // Heartbeats from the autopilot (1/1), the mission served by component 190 of system 1.
    let vehicle = double::start(190, upload_server(|_| Vec::new()));
    upload_to(&vehicle, false)
        .await
        .expect("a companion's mission replies were ignored");
}

#[tokio::test]
async fn a_request_beyond_the_count_fails_at_once_without_starting_again() {
    let vehicle = double::start(
        1,
        Box::new(|_, msg| match msg {
            MavMessage::MISSION_COUNT(_) => vec![request(0)],
            MavMessage::MISSION_ITEM_INT(i) => vec![request(i.seq + 30)],
            _ => Vec::new(),
        }),
    );
    let err = fails_at_once(&vehicle).await;
    assert_eq!(err, TransferError::BeyondCount { seq: 30, count: 20 });
}

#[tokio::test]
async fn an_accepted_before_the_last_item_fails_at_once_without_starting_again() {
    let vehicle = double::start(
        1,
        Box::new(|_, msg| match msg {
            MavMessage::MISSION_COUNT(_) => vec![request(0)],
            MavMessage::MISSION_ITEM_INT(i) if i.seq < 2 => vec![request(i.seq + 1)],
            MavMessage::MISSION_ITEM_INT(_) => {
                vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, 255, 190)]
            }
            _ => Vec::new(),
        }),
    );
    let err = fails_at_once(&vehicle).await;
    // ArduPilot's items go out ahead of its requests (8 at first): the vehicle has not been
    // sent items 8-19 and cannot hold them.
    assert_eq!(
        err,
        TransferError::EarlyAccept {
            delivered: 3,
            total: 20
        }
    );
}

#[test]
fn an_upload_whose_vehicle_asks_for_item_0_forever_ends_in_bounded_time() {
    let vehicle = double::start(
        1,
        Box::new(|_, msg| match msg {
            MavMessage::MISSION_COUNT(_) | MavMessage::MISSION_ITEM_INT(_) => vec![request(0)],
            _ => Vec::new(),
        }),
    );
    let dir = tempfile::tempdir().unwrap();
    let file = write_waypoints(dir.path(), "m.waypoints", &mission(6));
    let mut args = vec!["upload", file.to_str().unwrap(), "--to", &vehicle.endpoint];
    args.extend(CLI_FAST);
    let (code, err, took) = antplan_within(&args, Duration::from_secs(20));
    assert_eq!(code, Some(1), "{took:?}: {err}");
    assert!(
        err.contains("made no progress") && err.contains("last item 0"),
        "{err}"
    );
    assert!(!err.contains("signing"), "{err}");
    // The window (1 s), then reading back what it holds (6 × 0.2 s): no attempt after attempt.
    assert!(took < Duration::from_secs(6), "{took:?}");
}

#[test]
fn a_download_answered_with_item_0_forever_ends_in_bounded_time() {
    let vehicle = double::start(
        1,
        Box::new(|_, msg| match msg {
            MavMessage::MISSION_REQUEST_LIST(_) => {
                vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: 5,
                    target_system: 255,
                    target_component: 190,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                    opaque_id: 0,
                })]
            }
            MavMessage::MISSION_REQUEST_INT(_) => {
                vec![MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                    seq: 0,
                    target_system: 255,
                    target_component: 190,
                    x: 465_000_000,
                    y: 82_500_000,
                    z: 500.0,
                    ..Default::default()
                })]
            }
            _ => Vec::new(),
        }),
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("back.waypoints");
    let mut args = vec![
        "download",
        "--from",
        &vehicle.endpoint,
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend(CLI_FAST);
    let (code, err, took) = antplan_within(&args, Duration::from_secs(20));
    assert_eq!(code, Some(1), "{took:?}: {err}");
    assert!(
        err.contains("made no progress") && err.contains("not with item 1 of 5"),
        "{err}"
    );
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert!(!out.exists(), "a partial download was written");
}
