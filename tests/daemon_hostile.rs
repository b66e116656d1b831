//! The daemon against a hostile browser and hostile or slow clients, and a state folder that
//! refuses writes: the real binary on 127.0.0.1 (no vehicle behind its endpoint: nothing here
//! needs one), raw requests, and bounded waits everywhere.

use crate::daemon_support;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use antplan::daemon::client::Answer;
use daemon_support::{config, daemon, http, mission, Proc, BIN};

/// A vehicle endpoint with nothing behind it (the discard port).
const NOBODY: &str = "udpout:127.0.0.1:9";

fn start(dir: &Path, extra: &str) -> (Proc, SocketAddr) {
    daemon(&config(dir, &[("v1", NOBODY)], extra))
}

/// Sends `head` (request line and headers, without the blank line) and `body`, and answers
/// the status and body.
fn raw(addr: SocketAddr, head: &str, body: &[u8]) -> (u16, String) {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "{head}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .unwrap();
    s.write_all(body).unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text.split_once("\r\n\r\n").map(|x| x.1).unwrap_or("");
    (status, body.to_string())
}

fn health_within(addr: SocketAddr, timeout: Duration) -> std::io::Result<Answer> {
    antplan::daemon::client::request(addr, "GET", "/health", None, None, timeout)
}

#[test]
fn a_web_page_cannot_submit_start_or_read() {
    let dir = tempfile::tempdir().unwrap();
    let (_d, addr) = start(dir.path(), "allowed_hosts: [gcs.example]\n");
    let body = mission("v1", "paper-10x10");
    let host = format!("Host: {addr}");
    for (head, want, says) in [
        // A page's `fetch` or form without a preflight: the CORS-safelisted types.
        (
            format!("POST /missions HTTP/1.1\r\n{host}\r\nContent-Type: text/plain"),
            415,
            "Content-Type",
        ),
        (
            format!("POST /missions HTTP/1.1\r\n{host}\r\nContent-Type: application/x-www-form-urlencoded"),
            415,
            "Content-Type",
        ),
        (
            format!("POST /missions HTTP/1.1\r\n{host}\r\nContent-Type: text/plain\r\nOrigin: http://evil.example"),
            403,
            "Origin",
        ),
        // The right type from another page (no preflight happens in a browser, but say so).
        (
            format!("POST /missions HTTP/1.1\r\n{host}\r\nContent-Type: application/yaml\r\nOrigin: http://evil.example"),
            403,
            "Origin",
        ),
        (
            format!("POST /vehicles/v1/start HTTP/1.1\r\n{host}"),
            415,
            "Content-Type",
        ),
        // DNS rebinding: a foreign name that resolves to 127.0.0.1.
        (
            format!("GET /vehicles HTTP/1.1\r\nHost: evil.example:{}", addr.port()),
            421,
            "evil.example",
        ),
        (
            "POST /missions HTTP/1.1\r\nHost: evil.example\r\nContent-Type: application/yaml".to_string(),
            421,
            "Host",
        ),
    ] {
        let (status, answer) = raw(addr, &head, body.as_bytes());
        assert_eq!(status, want, "{head}: {answer}");
        assert!(answer.contains(says), "{head}: {answer}");
    }
    // Nothing of that became a job.
    assert_eq!(
        http(addr, "GET", "/missions", None).json()["jobs"],
        serde_json::json!([])
    );

    // What the daemon serves: its names (any port), the configured ones, a same-origin page.
    for head in [
        "GET /vehicles HTTP/1.1\r\nHost: localhost:8080".to_string(),
        "GET /vehicles HTTP/1.1\r\nHost: GCS.example".to_string(),
        format!("GET /vehicles HTTP/1.1\r\n{host}\r\nOrigin: http://{addr}"),
    ] {
        assert_eq!(raw(addr, &head, b"").0, 200, "{head}");
    }
    let (status, answer) = raw(
        addr,
        &format!(
            "POST /missions HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/yaml\r\nOrigin: http://localhost:{}",
            addr.port()
        ),
        body.as_bytes(),
    );
    assert_eq!(status, 202, "{answer}");
    // Our own client: a start without a body goes through to the vehicle (not connected: 409).
    assert_eq!(http(addr, "POST", "/vehicles/v1/start", None).status, 409);
}

#[test]
fn a_deeply_nested_mission_is_refused_at_once_while_the_api_answers() {
    let dir = tempfile::tempdir().unwrap();
    let (_d, addr) = start(dir.path(), "");
    let deep = format!("name: {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
    let posts: Vec<_> = (0..4)
        .map(|_| {
            let body = deep.clone();
            std::thread::spawn(move || {
                raw(
                    addr,
                    &format!(
                        "POST /missions HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/yaml"
                    ),
                    body.as_bytes(),
                )
            })
        })
        .collect();
    for _ in 0..5 {
        let t = Instant::now();
        let a = health_within(addr, Duration::from_secs(5))
            .expect("/health answers while the nested bodies are in");
        assert_eq!(a.status, 200, "{}", a.body);
        assert!(t.elapsed() < Duration::from_secs(5));
        std::thread::sleep(Duration::from_millis(20));
    }
    for p in posts {
        let (status, answer) = p.join().unwrap();
        assert_eq!(status, 400, "{answer}");
        assert!(
            answer.contains("nested more than 64 levels deep"),
            "{answer}"
        );
    }

    // The CLI and the daemon's own configuration take the same bound.
    let file = dir.path().join("deep.yaml");
    std::fs::write(&file, &deep).unwrap();
    for args in [
        vec!["plan", file.to_str().unwrap()],
        vec!["daemon", "--config", file.to_str().unwrap()],
    ] {
        let (code, err) = run_bounded(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains("nested more than 64"), "{args:?}: {err}");
    }
}

/// Runs the binary with `args` for at most 20 s (killed after that): its exit code (`None`
/// when killed) and its stderr.
fn run_bounded(args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let deadline = Instant::now() + Duration::from_secs(20);
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (code, reader.join().unwrap())
}

/// Opens a connection and sends the start of a request, never its end.
fn half_sent(addr: SocketAddr) -> TcpStream {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(8))).unwrap();
    s.write_all(format!("GET /health HTTP/1.1\r\nHost: {addr}\r\n").as_bytes())
        .unwrap();
    s
}

/// Reads until the daemon closes the connection (bounded by the read timeout): what it sent.
fn until_closed(s: &mut TcpStream) -> std::io::Result<String> {
    let mut text = String::new();
    s.read_to_string(&mut text).map(|_| text)
}

#[test]
fn idle_and_slow_clients_are_closed_and_capped() {
    let dir = tempfile::tempdir().unwrap();
    let (_d, addr) = start(
        dir.path(),
        "header_timeout_s: 1\nbody_timeout_s: 1\nmax_connections: 8\n",
    );
    let opened = Instant::now();
    let mut idle: Vec<TcpStream> = (0..8).map(|_| half_sent(addr)).collect();
    std::thread::sleep(Duration::from_millis(200));
    // Over the cap: a 503 at once, and closed. (It sends nothing: a close with the request
    // unread would be a reset, and the answer lost.)
    let mut over = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    over.set_read_timeout(Some(Duration::from_secs(8))).unwrap();
    let answer = until_closed(&mut over).expect("a connection over the cap is closed at once");
    assert!(answer.starts_with("HTTP/1.1 503"), "{answer}");
    assert!(answer.contains("too many open connections"), "{answer}");
    // The half-sent ones are closed after the header timeout, not before.
    for s in &mut idle {
        until_closed(s).expect("a half-sent request is closed within the read timeout");
    }
    let waited = opened.elapsed();
    assert!(waited >= Duration::from_millis(900), "{waited:?}");
    assert!(waited < Duration::from_secs(6), "{waited:?}");
    assert_eq!(http(addr, "GET", "/health", None).status, 200);

    // A body that never arrives whole: 408.
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(8))).unwrap();
    write!(
        s,
        "POST /missions HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/yaml\r\nContent-Length: 1000\r\n\r\nname: x\n"
    )
    .unwrap();
    let answer = until_closed(&mut s).expect("a slow body is answered");
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("body_timeout_s"), "{answer}");

    // A kept-alive connection left idle after its answer is closed too.
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(8))).unwrap();
    write!(s, "GET /health HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let answer = until_closed(&mut s).expect("an idle kept-alive connection is closed");
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");

    // And POST still works.
    let id = daemon_support::submit(addr, &mission("v1", "paper-10x10"));
    assert!(!id.is_empty());
}

/// The daemon's open file descriptors.
fn open_fds(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, |d| d.count())
}

#[test]
fn connections_never_take_the_descriptors_under_a_low_limit() {
    const LIMIT: u64 = 160;
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), &[("v1", NOBODY)], "header_timeout_s: 3\n");
    let mut cmd = Command::new(BIN);
    cmd.args(["daemon", "--config", cfg.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    // SAFETY: setrlimit is async-signal-safe; the child lowers its own limit before exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: LIMIT,
                rlim_max: LIMIT,
            };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().unwrap();
    let mut first = String::new();
    {
        use std::io::BufRead;
        let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
        out.read_line(&mut first).unwrap();
        std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
    }
    let guard = Kill(child);
    let addr: SocketAddr = first
        .trim()
        .strip_prefix("antplan daemon: API on http://")
        .unwrap_or_else(|| panic!("daemon's first line: {first:?}"))
        .parse()
        .unwrap();
    let pid = guard.0.id();
    let idle: Vec<TcpStream> = (0..150).map(|_| half_sent(addr)).collect();
    std::thread::sleep(Duration::from_millis(300));
    let fds = open_fds(pid);
    // The cap (160 - 64 - 2 = 94 connections) leaves the headroom free for records and links.
    assert!(
        fds > 90 && fds <= (LIMIT as usize) - 40,
        "{fds} descriptors open"
    );
    drop(idle);
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let a = health_within(addr, Duration::from_secs(2));
        if a.as_ref().is_ok_and(|a| a.status == 200) {
            break;
        }
        assert!(Instant::now() < deadline, "/health never answered: {a:?}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

struct Kill(std::process::Child);

impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Waits (bounded) until `/health` answers `want`; returns its body.
fn wait_health(addr: SocketAddr, want: u16) -> serde_json::Value {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let a = http(addr, "GET", "/health", None);
        if a.status == want {
            return a.json();
        }
        assert!(
            Instant::now() < deadline,
            "/health stayed {}: {}",
            a.status,
            a.body
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

// Tests run as root, and root writes through any permission bits. So the folder is made
// unwritable in ways that stop root too: `jobs` a symbolic link to a /proc folder (it lists, it
// takes no new file), and `jobs` replaced by a regular file while the daemon runs.
#[test]
fn an_unwritable_state_folder_stops_the_start_and_then_new_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), &[("v1", NOBODY)], "");
    let jobs = dir.path().join("state/jobs");
    std::fs::create_dir(dir.path().join("state")).unwrap();
    std::os::unix::fs::symlink("/proc/self/fdinfo", &jobs).unwrap();
    let (code, err) = run_bounded(&["daemon", "--config", cfg.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is not writable"), "{err}");
    assert!(err.contains(&jobs.display().to_string()), "{err}");
    assert!(err.contains("state_dir"), "{err}");
    std::fs::remove_file(&jobs).unwrap();

    let (_d, addr) = daemon(&cfg);
    let id = daemon_support::submit(addr, &mission("v1", "paper-10x10"));
    assert_eq!(wait_health(addr, 200)["status"], "ok");
    let away = dir.path().join("state/jobs.away");
    std::fs::rename(&jobs, &away).unwrap();
    std::fs::write(&jobs, b"not a folder").unwrap();
    let h = wait_health(addr, 503);
    assert_eq!(h["status"], "degraded", "{h}");
    assert!(h["reason"].as_str().unwrap().contains("state/jobs"), "{h}");
    let a = http(
        addr,
        "POST",
        "/missions",
        Some(&mission("v1", "paper-10x10")),
    );
    assert_eq!(a.status, 503, "{}", a.body);
    assert!(
        a.json()["error"]
            .as_str()
            .unwrap()
            .starts_with("no new jobs: "),
        "{}",
        a.body
    );

    // Back: healthy again, new jobs taken, and the records written meanwhile reach the disk.
    std::fs::remove_file(&jobs).unwrap();
    std::fs::rename(&away, &jobs).unwrap();
    wait_health(addr, 200);
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let api = http(addr, "GET", &format!("/missions/{id}"), None).json();
        let disk: serde_json::Value =
            serde_json::from_slice(&std::fs::read(jobs.join(format!("{id}.json"))).unwrap())
                .unwrap();
        if disk["state"] == api["state"] && api.get("not_saved").is_none() {
            break;
        }
        assert!(Instant::now() < deadline, "{disk} / {api}");
        std::thread::sleep(Duration::from_millis(100));
    }
    daemon_support::submit(addr, &mission("v1", "paper-10x10"));
}
