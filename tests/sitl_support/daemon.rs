//! `antplan daemon` as a process for the SITL and PX4 tiers: one vehicle, jobs submitted and
//! polled over its HTTP API.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use antplan::daemon::client::request;
use serde_json::Value;

use super::root;

/// The daemon process, killed on drop.
pub struct Daemon {
    child: Child,
    addr: SocketAddr,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Daemon {
    /// Starts `antplan daemon` in `dir` with one vehicle, `name` on `endpoint` (a SITL's
    /// SERIAL1, a PX4's udpin port) with MAVLink system id `system`, and the named `terrains`
    /// (name, path).
    pub fn start(
        dir: &Path,
        (name, endpoint, system): (&str, &str, u8),
        terrains: &[(&str, &str)],
    ) -> Daemon {
        let mut config = format!(
            "listen: 127.0.0.1\nport: 0\nstate_dir: state\nwatch_dir: watch\nmissions_dir: {}\nterrains:\n",
            root().join("missions").display()
        );
        for (name, path) in terrains {
            config += &format!("  {name}: {}\n", root().join(path).display());
        }
        config += &format!(
            "vehicles:\n  - {{name: {name}, endpoint: '{endpoint}', target_system: {system}}}\n"
        );
        let cfg = dir.join("daemon.yaml");
        std::fs::write(&cfg, config).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_antplan"))
            .args(["daemon", "--config", cfg.to_str().unwrap()])
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the daemon starts");
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        let addr = first
            .trim()
            .strip_prefix("antplan daemon: API on http://")
            .unwrap_or_else(|| panic!("the daemon's first line: {first:?}"))
            .parse()
            .unwrap();
        Daemon { child, addr }
    }

    /// GET `path` (off the runtime's threads).
    pub async fn get(&self, path: &str) -> Value {
        let (addr, path) = (self.addr, path.to_string());
        tokio::task::spawn_blocking(move || {
            request(addr, "GET", &path, None, None, Duration::from_secs(10))
                .unwrap()
                .json()
        })
        .await
        .unwrap()
    }

    /// Submits a mission (YAML) and returns the job's id.
    pub async fn submit(&self, body: String) -> String {
        self.post("/missions", "application/yaml", body).await
    }

    /// POSTs `body` as `content_type` to `path`, expects 202 Accepted, and returns the job's id.
    pub async fn post(&self, path: &str, content_type: &'static str, body: String) -> String {
        let (addr, path) = (self.addr, path.to_string());
        let answer = tokio::task::spawn_blocking(move || {
            request(
                addr,
                "POST",
                &path,
                None,
                Some((content_type, body.as_bytes())),
                Duration::from_secs(10),
            )
            .unwrap()
        })
        .await
        .unwrap();
        assert_eq!(answer.status, 202, "{}", answer.body);
        answer.json()["id"].as_str().unwrap().to_string()
    }

    /// Polls job `id` until it has ended (`timeout` at most).
    pub async fn wait_ended(&self, id: &str, timeout: Duration) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            let job = self.get(&format!("/missions/{id}")).await;
            if ended(&job) {
                return job;
            }
            assert!(Instant::now() < deadline, "job {id} stuck: {job}");
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }
}

/// Whether a job record says the job has ended.
pub fn ended(job: &Value) -> bool {
    matches!(
        job["state"].as_str().unwrap_or(""),
        "done" | "failed" | "interrupted" | "cancelled"
    )
}
