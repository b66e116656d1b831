//! SITL tier: the daemon with an ArduCopter SITL vehicle: a mission submitted over HTTP is
//! planned, uploaded and verified (the job ends `done` with its readback), and the vehicle then
//! holds it, read independently over SITL's other serial port.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set; skipped with a message otherwise.

mod link_support;
mod sitl_support;

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use antplan::daemon::client::request;
use antplan::link::ops;
use antplan::link::TransferConfig;
use serde_json::Value;
use sitl_support::mission::plan;
use sitl_support::{root, sitl_bin_or_skip, Sitl, SitlOptions};

/// The daemon process, killed on drop.
struct Daemon(Child);

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn get(addr: SocketAddr, path: &str) -> Value {
    request(addr, "GET", path, None, None, Duration::from_secs(10))
        .unwrap()
        .json()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_daemon_job_for_a_sitl_vehicle_ends_done_with_a_verified_readback() {
    let Some(bin) =
        sitl_bin_or_skip("a_daemon_job_for_a_sitl_vehicle_ends_done_with_a_verified_readback")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(&root().join("missions/paper-30x30.yaml"), dir.path());
    let (lat, lon, alt) = planned.home();
    let (sitl, mut link, vehicle) = Sitl::start(&bin, &SitlOptions::at(lat, lon, alt)).await;
    let config = format!(
        "listen: 127.0.0.1\nport: 0\nstate_dir: state\nwatch_dir: watch\nmissions_dir: {}\n\
         terrains:\n  paper-30x30: {}\nvehicles:\n  - {{name: sitl, endpoint: '{}'}}\n",
        root().join("missions").display(),
        root().join("terrain/paper-30x30.yaml").display(),
        sitl.serial1()
    );
    let cfg = dir.path().join("daemon.yaml");
    std::fs::write(&cfg, config).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_antplan"))
        .args(["daemon", "--config", cfg.to_str().unwrap()])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the daemon starts");
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let _daemon = Daemon(child);
    let addr: SocketAddr = first
        .trim()
        .strip_prefix("antplan daemon: API on http://")
        .unwrap_or_else(|| panic!("the daemon's first line: {first:?}"))
        .parse()
        .unwrap();
    let body = "name: sitl-job\nterrain: paper-30x30\nstart: {row: 0, col: 0}\n\
                goal: {row: 29, col: 29}\ncruise_speed_m_s: 8\nvehicle: sitl\n";
    let answer = tokio::task::spawn_blocking(move || {
        request(
            addr,
            "POST",
            "/missions",
            None,
            Some(("application/yaml", body.as_bytes())),
            Duration::from_secs(10),
        )
        .unwrap()
    })
    .await
    .unwrap();
    assert_eq!(answer.status, 202, "{}", answer.body);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let deadline = Instant::now() + Duration::from_secs(60);
    let job = loop {
        let path = format!("/missions/{id}");
        let job = tokio::task::spawn_blocking(move || get(addr, &path))
            .await
            .unwrap();
        let state = job["state"].as_str().unwrap_or("").to_string();
        if matches!(
            state.as_str(),
            "done" | "failed" | "interrupted" | "cancelled"
        ) {
            break job;
        }
        assert!(Instant::now() < deadline, "job {id} stuck: {job}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    assert_eq!(job["state"], "done", "{job}\n{}", sitl.log_tail());
    let items = job["items"].as_array().expect("items").len();
    assert!(items >= 3, "{job}");
    assert_eq!(
        job["readback"]["items"].as_u64(),
        Some(items as u64),
        "{job}"
    );
    // The vehicle holds what the job says, read over SERIAL0.
    let held = ops::download(
        &mut link,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(held.items.len(), items, "{job}");
    eprintln!("daemon job {id} on SITL: done, {items} items verified");
}
