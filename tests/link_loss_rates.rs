//! Measurement, not a check (ignored by default): 500-item uploads against the simulated vehicle
//! at its default retry policy (re-request every 250 ms, cancel after 5 re-requests) and the
//! ground station's default timeouts, over loopback UDP, 20 seeds at each loss rate, all seeds at
//! once. Prints the success rate, the attempts and the time per upload. Run with
//! `cargo test --release --test link_loss_rates -- --ignored --nocapture` (a few minutes).

use crate::link_support;

use std::time::Instant;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::sim::{Sim, SimConfig};
use antplan::link::verify::CompareRules;
use antplan::link::TransferConfig;
use link_support::{connect, mission};

async fn one(n: usize, drop: f64, seed: u64) -> (bool, u32, f64) {
    let mut cfg = SimConfig::new("udpin:127.0.0.1:0".parse().unwrap());
    cfg.drop_probability = drop;
    cfg.seed = seed;
    let sim = Sim::spawn(cfg).await.expect("the sim starts");
    let (mut link, vehicle) = connect(&sim).await;
    let opts = UploadOptions {
        transfer: TransferConfig::default(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: Some(CompareRules::ardupilot(false)),
    };
    let t0 = Instant::now();
    let r = ops::upload(&mut link, &vehicle, &mission(n), &opts, &mut |_, _| {}).await;
    let secs = t0.elapsed().as_secs_f64();
    match r {
        Ok(report) => (true, report.attempts, secs),
        Err(e) => {
            eprintln!("{n} items, drop {drop}, seed {seed}: {e}");
            (false, 0, secs)
        }
    }
}

#[tokio::test]
#[ignore = "a measurement of several minutes; run by hand"]
async fn success_rate_of_500_items_by_loss() {
    for drop in [0.1, 0.2, 0.3] {
        // The upload futures are not Send (progress callbacks): run them on one thread.
        let local = tokio::task::LocalSet::new();
        let handles: Vec<_> = (1..=20)
            .map(|seed| local.spawn_local(one(500, drop, seed)))
            .collect();
        local.await;
        let mut results = Vec::new();
        for h in handles {
            results.push(h.await.expect("the upload task ends"));
        }
        let ok: Vec<_> = results.iter().filter(|r| r.0).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        println!(
            "500 items at {:.0} % loss: {} of {} verified; attempts (verified) {:?}; mean {:.1} s, max {:.1} s",
            drop * 100.0,
            ok.len(),
            results.len(),
            ok.iter().map(|r| r.1).collect::<Vec<_>>(),
            mean(&results.iter().map(|r| r.2).collect::<Vec<_>>()),
            results.iter().map(|r| r.2).fold(0.0, f64::max),
        );
    }
}
