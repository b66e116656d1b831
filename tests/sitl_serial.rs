//! SITL tier: `antplan upload` over a serial line to ArduCopter SITL. SITL's SERIAL1 is a
//! pseudo-terminal (`--serial1 uart:/dev/pts/N:57600`), ours another, and a relay between them
//! throttles to a 57 600 baud radio (5 760 B/s each way) with 100 ms one-way latency. The upload
//! must verify over the line, and the vehicle must then hold exactly that mission (read over the
//! loss-free SERIAL0). SITL runs at speed-up 1, so ArduPilot's mission timers run in real time, as
//! on a vehicle behind a radio.
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::link_support;
use crate::sitl_support;

use std::time::Duration;

use antplan::link::ops;
use antplan::link::verify::compare;
use antplan::link::{CompareRules, TransferConfig};
use link_support::pty::{open_pty, LineConfig, Relay};
use link_support::{mission, write_waypoints};
use sitl_support::{sitl_bin, Sitl, SitlOptions};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn a_mission_uploads_and_verifies_over_a_throttled_serial_line() {
    let bin = sitl_bin();
    let (vehicle_end, gcs_end) = (open_pty(), open_pty());
    let items = mission(12);
    let home = &items[0];
    let mut opts = SitlOptions::at(home.lat_deg, home.lon_deg, f64::from(home.alt_m));
    opts.speedup = 1;
    opts.extra = vec![
        "--serial1".into(),
        format!("uart:{}:57600", vehicle_end.path),
    ];
    let port = format!("serial:{}:57600", gcs_end.path);
    let relay = Relay::start(
        vehicle_end,
        gcs_end,
        LineConfig {
            bytes_per_s: 5760.0,
            latency: Duration::from_millis(100),
        },
    );
    let (sitl, mut clean, vehicle) = Sitl::start(&bin, &opts).await;

    let dir = tempfile::tempdir().unwrap();
    let file = write_waypoints(dir.path(), "m.waypoints", &items);
    let args = vec![
        "upload".to_string(),
        file.to_str().unwrap().to_string(),
        "--to".into(),
        port,
        "--heartbeat-timeout".into(),
        "20".into(),
    ];
    let started = std::time::Instant::now();
    let out = tokio::task::spawn_blocking(move || {
        std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
            .args(&args)
            .output()
            .expect("antplan runs")
    })
    .await
    .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "stdout: {stdout}\nstderr: {stderr}\n{}",
        sitl.log_tail()
    );
    assert!(stdout.contains("verified:"), "{stdout}");
    let bytes: u64 = relay
        .delivered
        .iter()
        .map(|c| c.load(std::sync::atomic::Ordering::Relaxed))
        .sum();
    eprintln!(
        "upload + verify of {} items to SITL over the radio line: {:.1} s, {bytes} bytes relayed",
        items.len(),
        started.elapsed().as_secs_f64()
    );

    let held = ops::download(
        &mut clean,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("the SERIAL0 readback: {e}"));
    let rules = CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type);
    compare(&items, &held.items, &rules)
        .unwrap_or_else(|e| panic!("verified over serial, but SITL holds another mission: {e}"));
    drop(relay);
}
