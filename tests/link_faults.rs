//! Faults end in clear errors, never in a hang: no vehicle, a vehicle that stops answering or
//! dies mid-upload, signing keys that do not match, malformed endpoints.

use crate::link_support;

use std::time::Duration;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::verify::CompareRules;
use antplan::link::{
    Endpoint, Link, LinkConfig, LinkError, SigningKey, TransferError, VehicleSelect,
};
use link_support::{connect, connect_to, fast_transfer, mission, sim_config, spawn};

fn options() -> UploadOptions {
    UploadOptions {
        transfer: fast_transfer(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: Some(CompareRules::exact()),
    }
}

#[tokio::test]
async fn no_vehicle_is_a_heartbeat_timeout() {
    // A bound socket that never answers stands for "nothing there".
    let silent = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = silent.local_addr().unwrap().port();
    let endpoint: Endpoint = format!("udpout:127.0.0.1:{port}").parse().unwrap();
    let mut link = Link::connect(&endpoint, LinkConfig::default())
        .await
        .unwrap();
    let err = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_millis(300))
        .await
        .unwrap_err();
    assert!(matches!(err, LinkError::NoHeartbeat { .. }));
    let text = err.to_string();
    assert!(text.contains("no autopilot heartbeat"), "{text}");
    assert!(text.contains("0.3 s"), "{text}");
}

#[tokio::test]
async fn a_vehicle_that_freezes_mid_upload_is_reported_with_the_progress() {
    let mut cfg = sim_config(0.0, 0);
    cfg.vehicle.freeze_after_items = Some(37);
    let sim = spawn(cfg).await;
    let (mut link, vehicle) = connect(&sim).await;
    let err = ops::upload(
        &mut link,
        &vehicle,
        &mission(200),
        &options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_err();
    match err.transfer_error() {
        Some(TransferError::VehicleSilent {
            delivered, total, ..
        }) => {
            // The 37th item was delivered (and accepted) before the vehicle froze.
            assert_eq!(*delivered, 37);
            assert_eq!(*total, 200);
        }
        _ => panic!("unexpected error: {err}"),
    }
    let text = err.to_string();
    assert!(text.contains("stopped answering mid-upload"), "{text}");
    // The frozen vehicle cannot say what it holds, and the error says so.
    assert!(
        text.contains("do not assume its previous mission is intact"),
        "{text}"
    );
    assert!(sim.snapshot().frozen);
    // As ArduPilot: truncated at MISSION_COUNT, then overwritten item by item.
    assert_eq!(sim.snapshot().mission.len(), 37, "a partial mission");
}

#[tokio::test]
async fn a_vehicle_killed_mid_upload_is_reported() {
    let mut sim = spawn(sim_config(0.0, 0)).await;
    let (mut link, vehicle) = connect(&sim).await;
    let mut killed_at = None;
    let err = ops::upload(
        &mut link,
        &vehicle,
        &mission(300),
        &options(),
        &mut |_, p| {
            // Pull the plug once 20 items are through: the vehicle's task and socket are gone.
            if p.done >= 20 && killed_at.is_none() {
                sim.kill();
                killed_at = Some(p.done);
            }
        },
    )
    .await
    .unwrap_err();
    assert!(killed_at.is_some());
    assert!(
        matches!(
            err.transfer_error(),
            Some(TransferError::VehicleSilent { total: 300, .. })
        ),
        "{err}"
    );
}

#[tokio::test]
async fn a_wrong_signing_key_looks_like_silence_and_says_so() {
    let mut cfg = sim_config(0.0, 0);
    cfg.signing = Some(SigningKey::from_passphrase("vehicle key"));
    let sim = spawn(cfg).await;
    let endpoint = sim.gcs_endpoint();
    let mut link = Link::connect(
        &endpoint,
        LinkConfig {
            signing: Some(SigningKey::from_passphrase("another key")),
            ..LinkConfig::default()
        },
    )
    .await
    .unwrap();
    let err = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_millis(1500))
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("no autopilot heartbeat"), "{err}");
    assert!(err.contains("signing-key"), "{err}");
    assert!(err.contains("wrong key"), "{err}");
    // The key itself is never printed.
    assert!(!err.contains("another key") && !err.contains("vehicle key"));
}

#[tokio::test]
async fn the_right_key_works_and_a_signed_vehicle_ignores_unsigned_messages() {
    let key = SigningKey::from_passphrase("correct horse battery staple");
    let mut cfg = sim_config(0.1, 4);
    cfg.signing = Some(key.clone());
    let sim = spawn(cfg).await;
    let (mut link, vehicle) = connect_to(&sim.gcs_endpoint(), Some(key)).await.unwrap();
    let items = mission(60);
    ops::upload(&mut link, &vehicle, &items, &options(), &mut |_, _| {})
        .await
        .unwrap();
    drop(link);

    // Without a key we still see the vehicle's (signed) heartbeats, since we verify nothing,
    // but the vehicle drops everything we send: MISSION_COUNT goes unanswered.
    let (mut link, vehicle) = connect(&sim).await;
    let err = ops::upload(&mut link, &vehicle, &mission(5), &options(), &mut |_, _| {})
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("no answer to MISSION_COUNT"), "{err}");
    assert!(err.contains("signing key"), "{err}");
    antplan::link::verify::compare(&items, &sim.snapshot().mission, &CompareRules::exact())
        .expect("the signed upload is still there");
}

#[test]
fn malformed_endpoints_are_refused_before_any_socket() {
    for bad in [
        "udp-in:1.2.3.4:5",
        "udpin:127.0.0.1",
        "tcpout::5760",
        "udpout:h:70000",
    ] {
        let err = bad.parse::<Endpoint>().unwrap_err();
        let err = LinkError::from(err);
        assert!(err.is_bad_input(), "{bad}");
        assert!(err.to_string().contains(bad), "{bad}: {err}");
    }
}

#[tokio::test]
async fn target_system_selects_the_vehicle_and_others_are_reported() {
    let mut cfg = sim_config(0.0, 0);
    cfg.vehicle.system = 42;
    let sim = spawn(cfg).await;
    let mut link = Link::connect(&sim.gcs_endpoint(), LinkConfig::default())
        .await
        .unwrap();
    let err = link
        .wait_for_vehicle(VehicleSelect::System(7), Duration::from_millis(1500))
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("no heartbeat from system 7"), "{err}");
    assert!(err.contains("heartbeats from other systems"), "{err}");
    let vehicle = link
        .wait_for_vehicle(VehicleSelect::System(42), Duration::from_secs(3))
        .await
        .unwrap();
    assert_eq!((vehicle.system, vehicle.component), (42, 1));
    assert!(vehicle.is_ardupilot());
    assert_eq!(vehicle.mav_type, 2, "a quadrotor");
}
