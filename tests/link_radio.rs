//! Transfers through the link emulator (tests/link_support/emulator.rs) under a telemetry
//! radio's conditions: a byte-rate cap with its queue and a round trip longer than the
//! protocol's 250 ms item timeout, burst loss, duplication, reordering and an outage. Each ends
//! verified and in bounded time; the radio's own timing is measured side by side with MAVSDK and
//! MAVProxy in `benches/radio_link.rs`.

use crate::link_support;

use std::time::Duration;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::sim::{SimConfig, SimHandle};
use antplan::link::verify::{compare, CompareRules};
use antplan::link::{Endpoint, TransferConfig};
use link_support::emulator::{Conditions, Emulator, GilbertElliott, VehicleSide};
use link_support::{connect_to, mission, spawn};

/// A simulated ArduCopter listening on 127.0.0.1, re-requesting upload items after `item_s`.
async fn vehicle(item_s: f64) -> SimHandle {
    let mut cfg = SimConfig::new("udpin:127.0.0.1:0".parse().unwrap());
    cfg.vehicle.mission.item_timeout = Duration::from_secs_f64(item_s);
    cfg.vehicle.mission.retries = 40;
    spawn(cfg).await
}

fn options(transfer: TransferConfig) -> UploadOptions {
    UploadOptions {
        transfer,
        verify: true,
        home_item: HomeItem::Auto,
        rules: Some(CompareRules::exact()),
    }
}

/// Uploads and verifies `n` items through `emu` to `sim`; returns the report.
async fn upload_through(
    emu: &Emulator,
    sim: &SimHandle,
    n: usize,
    transfer: TransferConfig,
) -> ops::UploadReport {
    let endpoint: Endpoint = emu.gcs_endpoint().parse().unwrap();
    let (mut link, vehicle) = connect_to(&endpoint, None).await.expect("the vehicle");
    let items = mission(n);
    let report = ops::upload(
        &mut link,
        &vehicle,
        &items,
        &options(transfer),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| {
        panic!(
            "{e}\nup: {}\ndown: {}",
            emu.up.summary(),
            emu.down.summary()
        )
    });
    assert_eq!(report.verified.as_ref().expect("verified").items, n);
    compare(&items, &sim.snapshot().mission, &CompareRules::exact())
        .unwrap_or_else(|m| panic!("the vehicle stores something else: {m}"));
    report
}

#[tokio::test]
async fn a_radio_with_a_round_trip_past_250_ms_is_read_back_without_asking_twice() {
    // 300 ms one way, 20 ms jitter, 5 760 B/s each way: a round trip of 0.6-0.7 s, over the
    // protocol's 250 ms item timeout (which, as a ceiling, asked for every item three times).
    let sim = vehicle(1.0).await;
    let addr = sim.address().expect("bound");
    let radio = Conditions::radio(Duration::from_millis(300));
    let emu = Emulator::start(VehicleSide::At(addr), radio.clone(), radio, 7);
    let report = upload_through(&emu, &sim, 100, TransferConfig::default()).await;
    // Streamed: no item sent twice.
    assert_eq!(report.outcome.items_sent, 100, "{:?}", report.outcome);
    assert_eq!(
        report.verify_retries,
        0,
        "{:?} {:?}, down: {}",
        report.outcome,
        report.verify_time,
        emu.down.summary()
    );
    assert_eq!(
        emu.up.overflowed.load(std::sync::atomic::Ordering::Relaxed),
        0
    );
}

#[tokio::test]
async fn burst_loss_duplicates_and_reordering_end_verified() {
    let sim = vehicle(0.2).await;
    let addr = sim.address().expect("bound");
    let rough = Conditions {
        latency: Duration::from_millis(20),
        jitter: Duration::from_millis(10),
        // Bursts of 4 datagrams on average, 10 % loss in the long run.
        loss: Some(GilbertElliott {
            p_good_to_bad: 0.03,
            p_bad_to_good: 0.25,
            loss_good: 0.01,
            loss_bad: 0.8,
        }),
        duplicate: 0.05,
        reorder: 0.05,
        ..Conditions::clean()
    };
    assert!((rough.loss.unwrap().mean_loss() - 0.095).abs() < 0.01);
    for seed in [1, 2] {
        let emu = Emulator::start(VehicleSide::At(addr), rough.clone(), rough.clone(), seed);
        let transfer = TransferConfig {
            retries: 10,
            item_retries: 20,
            ..TransferConfig::default()
        };
        let report = upload_through(&emu, &sim, 60, transfer).await;
        let lost = emu.up.lost.load(std::sync::atomic::Ordering::Relaxed)
            + emu.down.lost.load(std::sync::atomic::Ordering::Relaxed);
        let dup = emu
            .down
            .duplicated
            .load(std::sync::atomic::Ordering::Relaxed);
        assert!(lost > 0 && dup > 0, "seed {seed}: nothing happened");
        assert!(
            report.retries() > 0,
            "seed {seed}: losses must cost retries"
        );
    }
}

#[tokio::test]
async fn an_outage_shorter_than_the_silence_window_is_ridden_out() {
    let sim = vehicle(0.2).await;
    let addr = sim.address().expect("bound");
    // 3 s without a datagram either way, from 1.5 s after the start (the heartbeat wait and
    // the upload's first items are before it, the rest of the upload after).
    // 500 items at a radio's byte rate take over 4 s to stream.
    let cut = Conditions {
        outages: vec![(Duration::from_millis(1500), Duration::from_secs(3))],
        ..Conditions::radio(Duration::from_millis(30))
    };
    let emu = Emulator::start(VehicleSide::At(addr), cut.clone(), cut, 3);
    let report = upload_through(&emu, &sim, 500, TransferConfig::default()).await;
    assert!(report.retries() > 0);
    assert!(emu.up.lost.load(std::sync::atomic::Ordering::Relaxed) > 0);
}

/// The emulator itself: the rate cap spaces datagrams at the byte rate, and the queue drops
/// what overflows it.
#[test]
fn the_emulator_caps_the_byte_rate_and_bounds_its_queue() {
    use std::net::UdpSocket;
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    sink.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
    let cond = Conditions {
        latency: Duration::from_millis(50),
        bytes_per_s: Some(10_000.0),
        queue_bytes: 2_000,
        ..Conditions::clean()
    };
    let emu = Emulator::start(
        VehicleSide::At(sink.local_addr().unwrap()),
        cond,
        Conditions::clean(),
        1,
    );
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = std::time::Instant::now();
    for _ in 0..30 {
        gcs.send_to(&[0u8; 100], ("127.0.0.1", emu.gcs_port))
            .unwrap();
    }
    let mut buf = [0u8; 200];
    let mut got = 0;
    let mut last = start;
    while got < 20 {
        if sink.recv_from(&mut buf).is_err() {
            break;
        }
        got += 1;
        last = std::time::Instant::now();
    }
    // 2 000 B of queue at 100 B each: 20 datagrams pass, the other 10 overflow; the 20th
    // leaves the cap after 20 × 10 ms, then 50 ms of latency.
    assert_eq!(got, 20);
    let overflowed = emu.up.overflowed.load(std::sync::atomic::Ordering::Relaxed);
    assert_eq!(overflowed, 10);
    let took = last - start;
    assert!(took >= Duration::from_millis(245), "{took:?}");
}
