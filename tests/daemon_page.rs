//! The daemon's status page and job maps end to end: the daemon binary with a simulated vehicle
//! (`antplan sim`) on 127.0.0.1, `GET /missions/{id}/map.svg` against `antplan render`, and `GET /`
//! in a real headless Chromium whose DOM, after the page's script ran, must show the vehicle, the
//! job and its path. The browser test is `#[ignore]`d (it needs Chromium);
//! `.ci/run` installs Chromium and runs it. Every wait is bounded.

use crate::daemon_support;

use std::io::Read;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use antplan::daemon::client::{request, Answer};
use daemon_support::{get_raw, repo, sim, Proc, BIN, WAIT};
use serde_json::Value;

const TOKEN: &str = "page-test-token-0123456789";

fn daemon(dir: &Path, endpoint: &str, extra: &str) -> (Proc, SocketAddr) {
    let text = format!(
        "listen: 127.0.0.1\nport: 0\nstate_dir: state\nmissions_dir: {}\n\
         terrains:\n  paper-10x10: {}\nvehicles:\n  - {{name: sim1, endpoint: '{endpoint}'}}\n{extra}",
        repo().join("missions").display(),
        repo().join("terrain/paper-10x10.yaml").display(),
    );
    let cfg = dir.join("daemon.yaml");
    std::fs::write(&cfg, text).unwrap();
    daemon_support::daemon(&cfg)
}

fn http(addr: SocketAddr, method: &str, path: &str, token: Option<&str>, body: &str) -> Answer {
    request(
        addr,
        method,
        path,
        token,
        Some(("application/yaml", body.as_bytes())),
        Duration::from_secs(10),
    )
    .unwrap()
}

/// The mission, with a ceiling so that the map must also show the obstacles the mission adds.
fn mission(terrain: &str) -> String {
    format!(
        "name: page-test\nterrain: {terrain}\nstart: {{row: 0, col: 0}}\ngoal: {{row: 9, col: 9}}\n\
         planner: {{algorithm: astar}}\nclearance_m: 30\nmax_altitude_m: 455\nvehicle: sim1\n"
    )
}

fn submit(addr: SocketAddr, token: Option<&str>, body: &str) -> String {
    let a = http(addr, "POST", "/missions", token, body);
    assert_eq!(a.status, 202, "{}", a.body);
    a.json()["id"].as_str().unwrap().to_string()
}

fn wait_final(addr: SocketAddr, token: Option<&str>, id: &str) -> Value {
    let deadline = Instant::now() + WAIT;
    loop {
        let j = http(addr, "GET", &format!("/missions/{id}"), token, "").json();
        let state = j["state"].as_str().unwrap_or("");
        if ["done", "failed", "cancelled", "interrupted"].contains(&state) {
            return j;
        }
        assert!(Instant::now() < deadline, "job {id} stuck: {j}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Chromium: `$CHROMIUM`, else `chromium` or `chromium-browser` on the PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

/// Runs headless Chromium on `url` with `mode` (`--dump-dom` or `--screenshot=...`), killed after
/// 90 s; returns its stdout.
fn run_chromium(exe: &Path, profile: &Path, mode: &str, url: &str) -> String {
    let profile_arg = format!("--user-data-dir={}", profile.display());
    let mut child = Command::new(exe)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--window-size=1440,1100",
            &profile_arg,
            "--virtual-time-budget=5000",
            mode,
            url,
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromium");
    let mut out = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let deadline = Instant::now() + Duration::from_secs(90);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 90 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(status.success(), "chromium failed: {status}");
    reader.join().unwrap()
}

#[test]
fn the_map_of_a_job_is_the_picture_antplan_render_draws() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let (_d, addr) = daemon(dir.path(), &endpoint, "");

    let id = submit(addr, None, &mission("paper-10x10"));
    let job = wait_final(addr, None, &id);
    assert_eq!(job["state"], "done", "{job}");
    let (head, svg) = get_raw(addr, &format!("/missions/{id}/map.svg"), "");
    assert!(head.starts_with("http/1.1 200"), "{head}");
    assert!(head.contains("content-type: image/svg+xml"), "{head}");

    // The same mission through the CLI, over the same terrain file.
    let file = dir.path().join("page-test.yaml");
    let terrain = repo().join("terrain/paper-10x10.yaml");
    std::fs::write(&file, mission(terrain.to_str().unwrap())).unwrap();
    let out_svg = dir.path().join("render.svg");
    let out = Command::new(BIN)
        .args(["render", file.to_str().unwrap(), "-o"])
        .arg(&out_svg)
        .args(["--algorithms", "astar"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rendered = std::fs::read_to_string(&out_svg).unwrap();
    assert_eq!(
        svg, rendered,
        "the daemon's map differs from `antplan render`"
    );
    assert_eq!(svg.matches("class=\"path\"").count(), 1);

    // The elevation profile: the picture `antplan render --profile` draws.
    let (head, profile) = get_raw(addr, &format!("/missions/{id}/profile.svg"), "");
    assert!(head.starts_with("http/1.1 200"), "{head}");
    assert!(head.contains("content-type: image/svg+xml"), "{head}");
    let out_profile = dir.path().join("profile.svg");
    let out = Command::new(BIN)
        .args(["render", file.to_str().unwrap(), "--profile", "-o"])
        .arg(&out_profile)
        .args(["--algorithms", "astar"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        profile,
        std::fs::read_to_string(&out_profile).unwrap(),
        "the daemon's profile differs from `antplan render --profile`"
    );
    assert!(profile.contains("altitude flown"), "{profile}");

    let (head, body) = get_raw(addr, "/missions/no-such-job/map.svg", "");
    assert!(head.starts_with("http/1.1 404"), "{head}");
    assert!(body.contains("no job"), "{body}");

    // A job that was never planned (its goal is off the grid) has no map: 409 with the reason.
    let bad = mission("paper-10x10").replace("{row: 9, col: 9}", "{row: 50, col: 9}");
    let id = submit(addr, None, &bad);
    assert_eq!(wait_final(addr, None, &id)["state"], "failed");
    let (head, body) = get_raw(addr, &format!("/missions/{id}/map.svg"), "");
    assert!(head.starts_with("http/1.1 409"), "{head}");
    assert!(body.contains("not planned yet"), "{body}");
    let (head, body) = get_raw(addr, &format!("/missions/{id}/profile.svg"), "");
    assert!(head.starts_with("http/1.1 409"), "{head}");
    assert!(body.contains("not planned yet"), "{body}");
}

#[test]
fn the_page_needs_the_token_like_the_rest_of_the_api() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let (_d, addr) = daemon(dir.path(), &endpoint, &format!("bearer_token: {TOKEN}\n"));
    assert_eq!(http(addr, "GET", "/", None, "").status, 401);
    assert_eq!(
        http(addr, "GET", "/missions/x/map.svg", None, "").status,
        401
    );
    let page = http(addr, "GET", "/", Some(TOKEN), "");
    assert_eq!(page.status, 200);
    assert!(page.body.contains("<title>antplan daemon</title>"));
    // Offline ground stations: nothing may come from elsewhere.
    assert!(!page.body.contains("http://") && !page.body.contains("https://"));
    assert!(!page.body.contains(" src="), "no external script or image");
}

#[test]
#[ignore = "needs Chromium (apt-get install -y chromium)"]
fn the_status_page_shows_vehicles_jobs_and_the_map_in_a_real_browser() {
    let exe = chromium().expect("chromium is not installed (apt-get install -y chromium)");
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let (_d, addr) = daemon(dir.path(), &endpoint, "");
    let id = submit(addr, None, &mission("paper-10x10"));
    assert_eq!(wait_final(addr, None, &id)["state"], "done");
    // A newer job that never got a plan: the default map stays the newest job *with* a plan.
    let bad = mission("paper-10x10").replace("{row: 9, col: 9}", "{row: 50, col: 9}");
    let failed = submit(addr, None, &bad);
    assert_eq!(wait_final(addr, None, &failed)["state"], "failed");

    let url = format!("http://{addr}/");
    let dom = run_chromium(&exe, &dir.path().join("profile"), "--dump-dom", &url);
    // Only the script puts these in the document: the served HTML has empty tables.
    assert!(
        dom.contains("<td class=\"vehicle-name\">sim1</td>"),
        "{dom}"
    );
    assert!(
        dom.contains(&format!("<td class=\"job-id\">{id}</td>")),
        "{dom}"
    );
    assert!(dom.contains("<td class=\"state-done\">done</td>"), "{dom}");
    assert!(dom.contains("class=\"path\""), "no path polyline: {dom}");
    assert!(dom.contains(&format!("Map of {id}")), "{dom}");
    assert!(
        dom.contains("<div id=\"status\" class=\"\">updated "),
        "the script did not finish a refresh: {dom}"
    );

    assert!(
        dom.contains(&format!("<td class=\"job-id\">{failed}</td>")),
        "{dom}"
    );
    assert!(
        dom.contains(&format!("<tr class=\"job selected\" data-id=\"{id}\">")),
        "{dom}"
    );

    // `?job=ID` selects a job: one without a plan shows why, not another job's map.
    let url = format!("http://{addr}/?job={failed}");
    let dom = run_chromium(&exe, &dir.path().join("profile"), "--dump-dom", &url);
    assert!(dom.contains(&format!("Map of {failed}")), "{dom}");
    assert!(dom.contains("not planned yet (state: failed)"), "{dom}");
    assert!(!dom.contains("class=\"path\""), "{dom}");

    // An unknown one says so.
    let url = format!("http://{addr}/?job=nope");
    let dom = run_chromium(&exe, &dir.path().join("profile"), "--dump-dom", &url);
    assert!(dom.contains("no job nope"), "{dom}");
    assert!(!dom.contains("class=\"path\""), "{dom}");

    // For the README (and for eyes): ANTPLAN_PAGE_SCREENSHOT=/path/to.png.
    if let Some(png) = std::env::var_os("ANTPLAN_PAGE_SCREENSHOT") {
        let mode = format!("--screenshot={}", PathBuf::from(png).display());
        run_chromium(
            &exe,
            &dir.path().join("profile"),
            &mode,
            &format!("http://{addr}/"),
        );
    }
}
