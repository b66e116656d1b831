//! Upload, verify, download and clear against the embedded simulated vehicle over real UDP and
//! TCP sockets on 127.0.0.1, with loss injection in both directions.

use crate::link_support;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::sim::HomePosition;
use antplan::link::verify::{compare, CompareRules};
use antplan::link::Progress;
use link_support::{connect, fast_transfer, mission, sim_config, spawn};

fn exact_options() -> UploadOptions {
    UploadOptions {
        transfer: fast_transfer(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: Some(CompareRules::exact()),
    }
}

/// Uploads and verifies an `n`-item mission at loss `drop` for several seeds; checks that the
/// vehicle holds exactly what was sent and that the loss was real.
async fn upload_matrix(n: usize, drop: f64, seeds: &[u64]) {
    for &seed in seeds {
        let sim = spawn(sim_config(drop, seed)).await;
        let (mut link, vehicle) = connect(&sim).await;
        let items = mission(n);
        let report = ops::upload(
            &mut link,
            &vehicle,
            &items,
            &exact_options(),
            &mut |_, _| {},
        )
        .await
        .unwrap_or_else(|e| panic!("{n} items, {drop} loss, seed {seed}: {e}"));
        assert!(!report.home_stripped, "ArduPilot keeps home at seq 0");
        let verified = report.verified.clone().expect("verified");
        assert_eq!(verified.items, n);
        let snap = sim.snapshot();
        compare(&items, &snap.mission, &CompareRules::exact())
            .unwrap_or_else(|m| panic!("the vehicle stores something else: {m}"));
        if drop > 0.0 {
            assert!(
                snap.loss.dropped_in + snap.loss.dropped_out > 0,
                "seed {seed}: nothing was dropped"
            );
            assert!(report.retries() > 0, "losses must have cost retries");
        } else {
            // No retry count is asserted here: on a loaded machine a 250 ms re-request can fire
            // even without loss, and tests must not depend on timing.
            assert!(report.outcome.acknowledged);
        }
    }
}

#[tokio::test]
async fn upload_10_items_without_loss() {
    upload_matrix(10, 0.0, &[1]).await;
}

#[tokio::test]
async fn upload_10_items_at_10_percent_loss() {
    upload_matrix(10, 0.10, &[1, 2, 3, 4]).await;
}

#[tokio::test]
async fn upload_10_items_at_30_percent_loss() {
    upload_matrix(10, 0.30, &[1, 2, 3, 4]).await;
}

#[tokio::test]
async fn upload_500_items_without_loss() {
    upload_matrix(500, 0.0, &[1]).await;
}

#[tokio::test]
async fn upload_500_items_at_10_percent_loss() {
    upload_matrix(500, 0.10, &[11, 12, 13]).await;
}

#[tokio::test]
async fn upload_500_items_at_30_percent_loss() {
    upload_matrix(500, 0.30, &[21, 22, 23]).await;
}

#[tokio::test]
async fn progress_reaches_the_total_in_both_phases() {
    let sim = spawn(sim_config(0.1, 5)).await;
    let (mut link, vehicle) = connect(&sim).await;
    let items = mission(40);
    let mut last = std::collections::HashMap::new();
    let mut monotonic = true;
    ops::upload(
        &mut link,
        &vehicle,
        &items,
        &exact_options(),
        &mut |phase, p: Progress| {
            let prev: Progress = last.get(&phase).copied().unwrap_or_default();
            monotonic &= p.done >= prev.done && p.retries >= prev.retries;
            last.insert(phase, p);
        },
    )
    .await
    .unwrap();
    assert!(monotonic);
    assert_eq!(last[&ops::Phase::Upload].done, 40);
    assert_eq!(last[&ops::Phase::Verify].done, 40);
    assert_eq!(last[&ops::Phase::Verify].total, 40);
}

#[tokio::test]
async fn capacity_exceeded_is_no_space_and_the_old_mission_stays() {
    let mut cfg = sim_config(0.0, 0);
    cfg.vehicle.mission.capacity = 20;
    let sim = spawn(cfg).await;
    let (mut link, vehicle) = connect(&sim).await;
    let first = mission(12);
    ops::upload(
        &mut link,
        &vehicle,
        &first,
        &exact_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap();
    let err = ops::upload(
        &mut link,
        &vehicle,
        &mission(21),
        &exact_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_err()
    .to_string();
    assert!(err.contains("NO_SPACE"), "{err}");
    assert!(err.contains("MISSION_COUNT"), "{err}");
    compare(&first, &sim.snapshot().mission, &CompareRules::exact()).unwrap();
}

#[tokio::test]
async fn an_invalid_item_is_named() {
    let sim = spawn(sim_config(0.0, 0)).await;
    let (mut link, vehicle) = connect(&sim).await;
    let mut items = mission(8);
    items[5].lat_deg = 95.0;
    let err = ops::upload(
        &mut link,
        &vehicle,
        &items,
        &exact_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("INVALID_PARAM5_X") && err.contains("item 5 (NAV_WAYPOINT)"),
        "{err}"
    );
    // As ArduPilot: truncated at MISSION_COUNT, then overwritten up to the refused item; the
    // error says what the vehicle holds now.
    assert_eq!(sim.snapshot().mission.len(), 5, "items 0-4 stored");
    assert!(
        err.contains("the vehicle now holds only the first 5 of the 8 uploaded items"),
        "{err}"
    );
}

#[tokio::test]
async fn download_and_clear() {
    let sim = spawn(sim_config(0.2, 9)).await;
    let (mut link, vehicle) = connect(&sim).await;
    let items = mission(30);
    ops::upload(
        &mut link,
        &vehicle,
        &items,
        &exact_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap();
    let got = ops::download(&mut link, &vehicle, fast_transfer(), &mut |_, _| {})
        .await
        .unwrap();
    compare(&items, &got.items, &CompareRules::exact()).unwrap();
    ops::clear(&mut link, &vehicle, fast_transfer(), &mut |_, _| {})
        .await
        .unwrap();
    let after = ops::download(&mut link, &vehicle, fast_transfer(), &mut |_, _| {})
        .await
        .unwrap();
    // ArduPilot keeps home at seq 0 after a clear.
    assert_eq!(after.items.len(), 1);
    assert_eq!(after.items[0].lat_e7(), items[0].lat_e7());
}

#[tokio::test]
async fn a_vehicle_with_its_own_home_passes_the_ardupilot_rules_only() {
    let mut cfg = sim_config(0.0, 0);
    cfg.vehicle.home = Some(HomePosition {
        lat_deg: -35.363_261_9,
        lon_deg: 149.165_230_2,
        alt_m: 584.09,
    });
    let sim = spawn(cfg).await;
    let (mut link, vehicle) = connect(&sim).await;
    let items = mission(10);
    // Rules from the heartbeat: ArduPilot, home compared by command only.
    let auto = UploadOptions {
        rules: None,
        ..exact_options()
    };
    let report = ops::upload(&mut link, &vehicle, &items, &auto, &mut |_, _| {})
        .await
        .unwrap();
    assert!(report
        .verified
        .unwrap()
        .rules
        .contains("seq 0 (home) compared by command only"));
    assert!((sim.snapshot().mission[0].lat_deg + 35.363_261_9).abs() < 1e-9);
    // Exact rules catch the replaced home, naming item 0.
    let err = ops::upload(
        &mut link,
        &vehicle,
        &items,
        &exact_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_err()
    .to_string();
    assert!(err.contains("item 0 (NAV_WAYPOINT): latitude"), "{err}");
}

#[tokio::test]
async fn px4_style_home_stripping_is_applied_on_request() {
    let sim = spawn(sim_config(0.0, 0)).await;
    let (mut link, vehicle) = connect(&sim).await;
    let items = mission(6);
    let strip = UploadOptions {
        home_item: HomeItem::Strip,
        ..exact_options()
    };
    let report = ops::upload(&mut link, &vehicle, &items, &strip, &mut |_, _| {})
        .await
        .unwrap();
    assert!(report.home_stripped);
    let stored = sim.snapshot().mission;
    assert_eq!(stored.len(), 5);
    assert_eq!(stored[0].command, items[1].command);
    assert_eq!(stored[0].seq, 0);
}

#[tokio::test]
async fn upload_over_tcp() {
    let mut cfg = sim_config(0.0, 0);
    cfg.listen = "tcpin:127.0.0.1:0".parse().unwrap();
    let sim = spawn(cfg).await;
    assert_eq!(
        sim.gcs_endpoint().transport(),
        Some(antplan::link::Transport::TcpOut)
    );
    for round in 0..2 {
        // A second connection after the first closed: the vehicle accepts it and keeps its
        // mission.
        let (mut link, vehicle) = connect(&sim).await;
        let items = mission(50 + round);
        ops::upload(
            &mut link,
            &vehicle,
            &items,
            &exact_options(),
            &mut |_, _| {},
        )
        .await
        .unwrap();
        drop(link);
        compare(&items, &sim.snapshot().mission, &CompareRules::exact()).unwrap();
    }
    assert_eq!(sim.snapshot().connections, 2);
}

#[tokio::test]
async fn a_vehicle_that_sends_to_a_listening_ground_station() {
    // PX4 SITL's layout: the vehicle sends to the ground station's port (udpout), the ground
    // station listens (udpin) and learns the vehicle's address from its first packet.
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut cfg = sim_config(0.0, 0);
    cfg.listen = format!("udpout:127.0.0.1:{port}").parse().unwrap();
    let sim = spawn(cfg).await;
    let endpoint = sim.gcs_endpoint();
    assert_eq!(endpoint.to_string(), format!("udpin:127.0.0.1:{port}"));
    let (mut link, vehicle) = link_support::connect_to(&endpoint, None).await.unwrap();
    let items = mission(25);
    ops::upload(
        &mut link,
        &vehicle,
        &items,
        &exact_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap();
    compare(&items, &sim.snapshot().mission, &CompareRules::exact()).unwrap();
}
