//! The daemon takes the same pipeline as the CLI: unbounded planner work is a 400 at POST time,
//! and a start on a ceiling obstacle fails its job with the CLI's explanation. In-process daemon
//! and simulated vehicle on 127.0.0.1; every wait is bounded.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use antplan::daemon::client::request;
use antplan::daemon::{self, DaemonConfig, VehicleEntry};
use antplan::link::sim::{Sim, SimConfig};
use antplan::link::{Endpoint, Transport};
use tokio_util::sync::CancellationToken;

const TIMEOUT: Duration = Duration::from_secs(5);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_daemon_validates_as_the_cli_does() {
    let state = tempfile::tempdir().unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let sim = Sim::spawn(SimConfig::new(Endpoint::new(
            Transport::UdpIn,
            "127.0.0.1",
            0,
        )))
        .await
        .unwrap();
        let mut cfg = DaemonConfig::empty(state.path().to_path_buf());
        cfg.missions_dir = Some(repo().join("missions"));
        cfg.terrains.insert(
            "paper-10x10".into(),
            repo().join("terrain/paper-10x10.yaml"),
        );
        cfg.terrains.insert(
            "bigtujunga-200".into(),
            repo().join("terrain/bigtujunga-200.yaml"),
        );
        cfg.vehicles.push(VehicleEntry {
            name: "sim".into(),
            endpoint: sim.gcs_endpoint().to_string(),
            target_system: 1,
            signing_key_file: None,
            stop_latency_s: 1.0,
        });
        let token = CancellationToken::new();
        let d = daemon::start(cfg, token.clone()).await.unwrap();
        let addr = d.addr();
        let outcome = tokio::task::spawn_blocking(move || {
            let post = |body: &str| {
                request(
                    addr,
                    "POST",
                    "/missions",
                    None,
                    Some(("application/yaml", body.as_bytes())),
                    TIMEOUT,
                )
                .unwrap()
            };
            let corners = "terrain: paper-10x10\nstart: {row: 0, col: 0}\ngoal: {row: 9, col: 9}\n";
            // One such POST aborted the whole daemon before (40 GB allocation).
            for (extra, key) in [
                ("planner: {iterations: 1000000000}\n", "planner.iterations"),
                ("planner: {ants: 1000000000}\n", "planner.ants"),
                ("clearance_m: 1e9\n", "clearance_m"),
            ] {
                let a = post(&format!("{corners}{extra}"));
                assert_eq!(a.status, 400, "{extra}: {}", a.body);
                assert!(a.body.contains(key), "{extra}: {}", a.body);
            }
            // The bound that needs the grid (ants × iterations × cells): a 400 too, for a
            // configured terrain, before any work is queued.
            let a = post(
                "terrain: bigtujunga-200\nstart: {row: 0, col: 0}\ngoal: {row: 199, col: 199}\nplanner: {ants: 1000, iterations: 1000}\n",
            );
            assert_eq!(a.status, 400, "{}", a.body);
            assert!(a.body.contains("ants × iterations × cells"), "{}", a.body);
            // The CLI's explanation of a start on a ceiling obstacle, in the job's reason.
            let a = post(&format!("{corners}clearance_m: 30\nmax_altitude_m: 0\n"));
            assert_eq!(a.status, 202, "{}", a.body);
            let id = a.json()["id"].as_str().unwrap().to_string();
            let deadline = Instant::now() + Duration::from_secs(30);
            loop {
                let job = request(addr, "GET", &format!("/missions/{id}"), None, None, TIMEOUT)
                    .unwrap()
                    .json();
                if job["state"] == "failed" {
                    let reason = job["reason"].as_str().unwrap_or_default().to_string();
                    assert!(
                        reason.contains("start (row 0, col 0) is on an obstacle: its terrain")
                            && reason.contains("is above max_altitude_m (0.0 m)"),
                        "{reason}"
                    );
                    break;
                }
                assert!(Instant::now() < deadline, "job still {}", job["state"]);
                std::thread::sleep(Duration::from_millis(20));
            }
        })
        .await;
        token.cancel();
        d.wait().await.unwrap();
        sim.shutdown().await;
        outcome.unwrap();
    });
}
