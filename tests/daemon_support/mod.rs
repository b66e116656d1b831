//! Helpers of the daemon's integration tests: the real binary as sims and daemons (killed on
//! drop), a temporary configuration, HTTP calls and bounded waits.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use antplan::daemon::client::{request, Answer};
use serde_json::Value;

pub const BIN: &str = env!("CARGO_BIN_EXE_antplan");
pub const WAIT: Duration = Duration::from_secs(60);
pub const TOKEN: &str = "test-token-0123456789";

/// A child process killed on drop, its stdout collected by a thread.
pub struct Proc {
    pub child: Child,
    lines: Arc<Mutex<Vec<String>>>,
    pub first: String,
}

impl Proc {
    pub fn spawn(args: &[&str]) -> Proc {
        let mut child = Command::new(BIN)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start antplan");
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut first = String::new();
        out.read_line(&mut first).unwrap();
        let lines = Arc::new(Mutex::new(Vec::new()));
        let l = lines.clone();
        std::thread::spawn(move || {
            for line in out.lines().map_while(Result::ok) {
                l.lock().unwrap().push(line);
            }
        });
        Proc {
            child,
            lines,
            first,
        }
    }

    pub fn lines(&self) -> Vec<String> {
        self.lines.lock().unwrap().clone()
    }

    /// SIGTERM, then the exit status (bounded wait).
    pub fn terminate(mut self) -> std::process::ExitStatus {
        let pid = self.child.id() as libc::pid_t;
        // SAFETY: signalling our own child by its pid.
        unsafe {
            libc::kill(pid, libc::SIGTERM);
        }
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(Instant::now() < deadline, "the process ignored SIGTERM");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A simulated vehicle; returns it and the endpoint the daemon uses.
pub fn sim(extra: &[&str]) -> (Proc, String) {
    let mut args = vec!["sim", "--listen", "udpin:127.0.0.1:0"];
    args.extend_from_slice(extra);
    let p = Proc::spawn(&args);
    let endpoint = p
        .first
        .split("--to ")
        .nth(1)
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| panic!("sim's first line: {}", p.first));
    (p, endpoint)
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Writes a configuration for `vehicles` (name, endpoint) into `dir`.
pub fn config(dir: &Path, vehicles: &[(&str, &str)], extra: &str) -> PathBuf {
    let mut text = format!(
        "listen: 127.0.0.1\nport: 0\nstate_dir: state\nwatch_dir: watch\nmissions_dir: {}\n\
         terrains:\n  paper-10x10: {}\n  paper-30x30: {}\nvehicles:\n",
        repo().join("missions").display(),
        repo().join("terrain/paper-10x10.yaml").display(),
        repo().join("terrain/paper-30x30.yaml").display(),
    );
    for (name, endpoint) in vehicles {
        text.push_str(&format!("  - {{name: {name}, endpoint: '{endpoint}'}}\n"));
    }
    text.push_str(extra);
    let path = dir.join("daemon.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

pub fn daemon(config: &Path) -> (Proc, SocketAddr) {
    let p = Proc::spawn(&["daemon", "--config", config.to_str().unwrap()]);
    let addr = p
        .first
        .trim()
        .strip_prefix("antplan daemon: API on http://")
        .unwrap_or_else(|| panic!("daemon's first line: {:?}", p.first))
        .parse()
        .unwrap();
    (p, addr)
}

pub fn http(addr: SocketAddr, method: &str, path: &str, body: Option<&str>) -> Answer {
    request(
        addr,
        method,
        path,
        None,
        body.map(|b| ("application/yaml", b.as_bytes())),
        Duration::from_secs(10),
    )
    .unwrap()
}

pub fn mission(vehicle: &str, terrain: &str) -> String {
    let goal = if terrain == "paper-10x10" { 9 } else { 29 };
    format!(
        "name: t-{vehicle}\nterrain: {terrain}\nstart: {{row: 0, col: 0}}\ngoal: {{row: {goal}, col: {goal}}}\n\
         planner: {{algorithm: astar}}\ncruise_speed_m_s: 8\nvehicle: {vehicle}\n"
    )
}

pub fn submit(addr: SocketAddr, body: &str) -> String {
    let a = http(addr, "POST", "/missions", Some(body));
    assert_eq!(a.status, 202, "{}", a.body);
    a.json()["id"].as_str().unwrap().to_string()
}

/// Waits for `path` (a watch-folder result) to hold JSON for which `done` holds.
pub fn wait_result(path: &Path, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + WAIT;
    loop {
        if let Some(v) = std::fs::read_to_string(path)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        {
            if done(&v) {
                return v;
            }
        }
        assert!(Instant::now() < deadline, "no result in {}", path.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Polls a job until `until(state)` holds; returns the record.
pub fn wait_job(addr: SocketAddr, id: &str, until: impl Fn(&str) -> bool) -> Value {
    let deadline = Instant::now() + WAIT;
    loop {
        let j = http(addr, "GET", &format!("/missions/{id}"), None).json();
        if until(j["state"].as_str().unwrap_or("")) {
            return j;
        }
        assert!(Instant::now() < deadline, "job {id} stuck: {j}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

pub fn assert_done_and_verified(job: &Value) {
    assert_eq!(job["state"], "done", "{job}");
    let items = job["items"].as_array().unwrap().len();
    assert!(items >= 3, "{job}");
    assert_eq!(
        job["readback"]["items"].as_u64(),
        Some(items as u64),
        "{job}"
    );
    assert_eq!(job["plan"]["items"].as_u64(), Some(items as u64));
}

/// The sim prints one line per mission stored: wait for one with `items` items.
pub fn wait_stored(sim: &Proc, items: usize) {
    let want = format!("mission stored: {items} items");
    let deadline = Instant::now() + WAIT;
    while !sim.lines().iter().any(|l| l.starts_with(&want)) {
        assert!(
            Instant::now() < deadline,
            "sim never stored {items}: {:?}",
            sim.lines()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

pub fn wait_link(addr: SocketAddr, want: &str) -> Value {
    let deadline = Instant::now() + WAIT;
    loop {
        let v = http(addr, "GET", "/vehicles", None).json();
        let v = v["vehicles"][0].clone();
        if v["link"] == want {
            return v;
        }
        assert!(Instant::now() < deadline, "link never {want}: {v}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// One GET with `headers` (each line ending in `\r\n`), answering the status line and headers
/// (lower-cased) and the body.
pub fn get_raw(addr: SocketAddr, path: &str, headers: &str) -> (String, String) {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(10)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\n{headers}Connection: close\r\n\r\n"
    )
    .unwrap();
    let mut raw = String::new();
    s.read_to_string(&mut raw).unwrap();
    let (head, body) = raw.split_once("\r\n\r\n").unwrap();
    (head.to_ascii_lowercase(), body.to_string())
}

/// Sends COMMAND_LONG `command` (param1 `param1`) to the vehicle at `endpoint`, as a pilot's
/// ground station would, and returns its COMMAND_ACK result (10 s at most).
pub fn command_ack(
    endpoint: &str,
    command: mavlink::dialects::ardupilotmega::MavCmd,
    param1: f32,
) -> mavlink::dialects::ardupilotmega::MavResult {
    use antplan::link::{Endpoint, Link, LinkConfig, VehicleSelect};
    use mavlink::dialects::ardupilotmega::{MavMessage, COMMAND_LONG_DATA};
    let endpoint: Endpoint = endpoint.parse().unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let mut link = Link::connect(&endpoint, LinkConfig::default())
            .await
            .unwrap();
        let v = link
            .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(10))
            .await
            .unwrap();
        link.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: v.system,
            target_component: v.component,
            command,
            param1,
            ..Default::default()
        }))
        .await
        .unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        while let Some((_, msg)) = link.recv_until(deadline).await.unwrap() {
            if let MavMessage::COMMAND_ACK(a) = msg {
                if a.command == command {
                    return a.result;
                }
            }
        }
        panic!("no COMMAND_ACK for {command:?}");
    })
}

/// The flying sim's journal so far (its `flight: ` lines without the prefix).
pub fn journal(sim: &Proc) -> Vec<String> {
    sim.lines()
        .iter()
        .filter_map(|l| l.strip_prefix("flight: ").map(str::to_string))
        .collect()
}

/// Waits (at most `WAIT`) until the journal has an entry `pred` accepts; returns its index.
pub fn wait_entry(sim: &Proc, what: &str, pred: impl Fn(&str) -> bool) -> usize {
    let deadline = Instant::now() + WAIT;
    loop {
        if let Some(i) = journal(sim).iter().position(|e| pred(e)) {
            return i;
        }
        assert!(
            Instant::now() < deadline,
            "never {what}: {:#?}",
            journal(sim)
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Waits (at most `timeout`) for the sim's `n`th "mode disarmed" entry (it boots disarmed: the
/// second one ends its first flight); returns its index in the journal.
pub fn wait_disarmed(sim: &Proc, n: usize, timeout: Duration) -> usize {
    let deadline = Instant::now() + timeout;
    loop {
        let j = journal(sim);
        if let Some((i, _)) = j
            .iter()
            .enumerate()
            .filter(|(_, e)| e.starts_with("mode disarmed"))
            .nth(n - 1)
        {
            return i;
        }
        assert!(Instant::now() < deadline, "never landed: {j:#?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// In a flying sim's journal `j`: the last MISSION_COUNT of an `items`-item mission came in
/// GUIDED, and item `first` was made current before the next AUTO; returns that AUTO's index.
pub fn assert_replaced_out_of_auto(j: &[String], items: usize, first: u16) -> usize {
    let count = j
        .iter()
        .rposition(|e| e == &format!("mission count {items}"))
        .unwrap_or_else(|| panic!("{j:#?}"));
    let guided = j[..count]
        .iter()
        .rposition(|e| e.starts_with("mode "))
        .unwrap();
    assert_eq!(j[guided], "mode armed, GUIDED", "{j:#?}");
    let auto = count
        + j[count..]
            .iter()
            .position(|e| e == "mode armed, AUTO")
            .unwrap_or_else(|| panic!("{j:#?}"));
    assert!(
        j[count..auto].contains(&format!("current {first}")),
        "the current item was not set before AUTO: {j:#?}"
    );
    auto
}

/// The items reached in `j[from..to]`, in order.
pub fn reached_in(j: &[String], from: usize, to: usize) -> Vec<u16> {
    j[from..to]
        .iter()
        .filter_map(|e| e.strip_prefix("reached ")?.parse().ok())
        .collect()
}
