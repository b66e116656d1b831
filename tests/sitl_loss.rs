//! SITL tier: uploads to ArduCopter SITL over UDP through a loss-injecting proxy (10 % and 30 %
//! of datagrams dropped each way). Every upload must either verify, with the vehicle then holding
//! exactly the mission sent (read independently over the loss-free SERIAL0), or fail with an
//! error: never a wrong mission reported as verified.
//!
//! SITL runs at speed-up 5 here. ArduPilot's own mission-protocol timers run on simulated time, so
//! its re-requests and its give-up come 5 times sooner in wall time than on a real vehicle, while
//! ours keep their wall-clock defaults: a harder test than a real link, and a faster one.
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::link_support;
use crate::sitl_support;

use std::time::Duration;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::verify::compare;
use antplan::link::{CompareRules, Endpoint, Link, LinkConfig, TransferConfig, VehicleSelect};
use link_support::mission;
use sitl_support::proxy::LossProxy;
use sitl_support::{sitl_bin, Sitl, SitlOptions};

async fn uploads_through_loss(drop: f64, seed: u64) {
    let bin = sitl_bin();
    let proxy = LossProxy::start(drop, seed);
    let missions = [mission(12), mission(40)];
    let home = &missions[0][0];
    let mut opts = SitlOptions::at(home.lat_deg, home.lon_deg, f64::from(home.alt_m));
    opts.speedup = 5;
    opts.extra = vec![
        "--serial1".into(),
        format!("udpclient:127.0.0.1:{}", proxy.vehicle_port),
    ];
    let (sitl, mut clean, vehicle) = Sitl::start(&bin, &opts).await;
    let endpoint: Endpoint = format!("udpout:127.0.0.1:{}", proxy.gcs_port)
        .parse()
        .unwrap();
    let mut lossy = Link::connect(&endpoint, LinkConfig::default())
        .await
        .expect("a UDP link");
    let lossy_vehicle = lossy
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(20))
        .await
        .unwrap_or_else(|e| panic!("no heartbeat through the proxy: {e}\n{}", sitl.log_tail()));
    assert_eq!(lossy_vehicle.system, vehicle.system);
    let upload = UploadOptions {
        // More retries than the defaults: a 30 % link loses a request or its answer half the time.
        transfer: TransferConfig {
            retries: 20,
            item_retries: 40,
            ..TransferConfig::default()
        },
        verify: true,
        home_item: HomeItem::Auto,
        rules: None,
    };
    let rules = CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type);
    let (mut verified, mut failed) = (0, 0);
    for round in 0..2 {
        for items in &missions {
            let result =
                ops::upload(&mut lossy, &lossy_vehicle, items, &upload, &mut |_, _| {}).await;
            // What the vehicle holds, read over the loss-free TCP port.
            let held = ops::download(
                &mut clean,
                &vehicle,
                TransferConfig::default(),
                &mut |_, _| {},
            )
            .await
            .unwrap_or_else(|e| panic!("the loss-free readback: {e}"));
            match result {
                Ok(report) => {
                    assert!(
                        report.verified.is_some(),
                        "an upload with verify came back unverified"
                    );
                    if let Err(e) = compare(items, &held.items, &rules) {
                        panic!("reported verified, but the vehicle holds another mission: {e}");
                    }
                    verified += 1;
                    eprintln!(
                        "{:.0} % loss, round {round}, {} items: verified, {} retries, {:.2} s + {:.2} s",
                        drop * 100.0,
                        items.len(),
                        report.retries(),
                        report.upload_time.as_secs_f64(),
                        report.verify_time.as_secs_f64()
                    );
                }
                Err(e) => {
                    failed += 1;
                    eprintln!(
                        "{:.0} % loss, round {round}, {} items: failed cleanly: {e} (the vehicle \
                         holds {} items)",
                        drop * 100.0,
                        items.len(),
                        held.items.len()
                    );
                }
            }
        }
    }
    eprintln!(
        "{:.0} % loss (measured {:.1} %): {verified} verified, {failed} failed cleanly",
        drop * 100.0,
        proxy.drop_rate() * 100.0
    );
    // At 10 % a working retry scheme gets every upload through.
    if drop <= 0.1 {
        assert_eq!(failed, 0, "uploads failed at {:.0} % loss", drop * 100.0);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn uploads_through_10_percent_loss_verify() {
    uploads_through_loss(0.10, 10).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn uploads_through_30_percent_loss_verify_or_fail_cleanly() {
    uploads_through_loss(0.30, 30).await;
}
