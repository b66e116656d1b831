//! Upload + verify of a 500-item mission to the embedded simulated vehicle over UDP on
//! 127.0.0.1, with the protocol's default timeouts on both sides (the vehicle re-requests after
//! 250 ms for up to 8 s as ArduPilot does, the ground station's readback adapts its re-request
//! wait between 20 and 250 ms).
//!
//! * `upload_verify_500/lossless` — target < 0.5 s.
//! * `upload_verify_500/loss_10pct` — each mission message dropped with probability 0.1 in each
//!   direction (seeded); target < 40 s. MAVSDK-based ground stations fail outright here.
//!
//! Run with `cargo bench --bench upload` (the lossy case takes a few minutes: criterion's
//! minimum of 10 samples).

use std::time::Duration;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::sim::{Sim, SimConfig, SimHandle};
use antplan::link::verify::CompareRules;
use antplan::link::{Link, LinkConfig, TransferConfig, Vehicle, VehicleSelect};
use antplan::mission::{Command, Frame, MissionItem};
use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};

fn mission(n: usize) -> Vec<MissionItem> {
    (0..n)
        .map(|i| MissionItem {
            seq: i as u16,
            frame: if i == 0 {
                Frame::GLOBAL
            } else {
                Frame::GLOBAL_RELATIVE_ALT
            },
            command: Command::NAV_WAYPOINT,
            current: i == 0,
            autocontinue: true,
            params: [0.0, 2.0, 0.0, 0.0],
            lat_deg: 46.5 + i as f64 * 1.234_567e-4,
            lon_deg: 8.25 + i as f64 * 2.345_678e-4,
            alt_m: 60.0 + (i % 17) as f32,
        })
        .collect()
}

async fn setup(drop: f64) -> (SimHandle, Link, Vehicle) {
    let mut cfg = SimConfig::new("udpin:127.0.0.1:0".parse().expect("endpoint"));
    cfg.drop_probability = drop;
    cfg.seed = 1;
    // Re-request every 250 ms (the default) for up to 8 s, as ArduPilot keeps an upload alive
    // for 8 s without items (its `upload_timeout_ms`); the spec's 5 retries would cancel about
    // one 500-item upload in 40 at 10 % loss, which says nothing about the ground station.
    cfg.vehicle.mission.retries = 32;
    let sim = Sim::spawn(cfg).await.expect("sim");
    let mut link = Link::connect(&sim.gcs_endpoint(), LinkConfig::default())
        .await
        .expect("link");
    let vehicle = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(5))
        .await
        .expect("vehicle");
    (sim, link, vehicle)
}

fn bench(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let items = mission(500);
    let opts = UploadOptions {
        transfer: TransferConfig::default(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: Some(CompareRules::exact()),
    };
    let mut group = c.benchmark_group("upload_verify_500");
    group.sample_size(10);
    // The lossy case takes ~30 s an iteration: one iteration per sample (flat sampling), ten
    // samples, about five minutes.
    for (name, drop, budget, mode) in [
        ("lossless", 0.0, 5, SamplingMode::Auto),
        ("loss_10pct", 0.1, 60, SamplingMode::Flat),
    ] {
        let (sim, mut link, vehicle) = rt.block_on(setup(drop));
        group.measurement_time(Duration::from_secs(budget));
        group.sampling_mode(mode);
        group.warm_up_time(Duration::from_millis(100));
        group.bench_function(name, |b| {
            b.iter(|| {
                let report = rt
                    .block_on(ops::upload(
                        &mut link,
                        &vehicle,
                        &items,
                        &opts,
                        &mut |_, _| {},
                    ))
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(report.verified.as_ref().map(|v| v.items), Some(500));
                report.retries()
            })
        });
        let snap = sim.snapshot();
        eprintln!(
            "{name}: vehicle dropped {} in / {} out, re-requested {} times",
            snap.loss.dropped_in, snap.loss.dropped_out, snap.mission_stats.re_requests
        );
        drop_all(sim, link);
    }
    group.finish();
}

fn drop_all(sim: SimHandle, link: Link) {
    drop(link);
    drop(sim);
}

criterion_group!(benches, bench);
criterion_main!(benches);
