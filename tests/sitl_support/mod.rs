//! Shared helpers of the SITL tier (`tests/sitl.rs`): a real ArduCopter SITL per test, started
//! fresh (new EEPROM in a temp dir, home at the mission's start, free ports) and killed when its
//! guard drops, also on a panic; a ground station's flight (streams, pre-arm wait, arm, AUTO) and
//! the checks of the flown track against our terrain grid.
//!
//! Opt-in, so that the README's `cargo test` stays light: every SITL test is `#[ignore]`d (listed
//! as ignored, never a silent `ok`) and runs with `--include-ignored` when `ANTPLAN_SITL_BIN` names
//! an `arducopter` SITL binary (`.ci/run` sets it when `../shared/sitl/arducopter` exists).

#![allow(dead_code)]

pub mod daemon;
pub mod flight;
pub mod instance;
pub mod mission;
pub mod proxy;
pub mod replan;
pub mod track;

// Unused in the PX4 tier, which borrows `mission` from here.
#[allow(unused_imports)]
pub use instance::{Sitl, SitlOptions};

use antplan::link::ops::{self, HomeItem, UploadOptions, UploadReport};
use antplan::link::{Link, TransferConfig, Vehicle};
use antplan::mission::MissionItem;

/// The protocol's default timeouts and a verified upload: a SITL answers like a real vehicle.
pub fn upload_options() -> UploadOptions {
    UploadOptions {
        transfer: TransferConfig::default(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: None,
    }
}

/// Uploads `items` (verified), downloads them and compares, clears, and checks that at most
/// home is left (ArduPilot keeps it; PX4 keeps nothing). Returns the upload's report.
pub async fn upload_download_clear(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
) -> UploadReport {
    let opts = upload_options();
    let report = ops::upload(link, vehicle, items, &opts, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("upload: {e}"));
    let verified = report.verified.as_ref().expect("verified");
    assert_eq!(verified.items, report.items.len());
    let got = ops::download(link, vehicle, opts.transfer, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("download: {e}"));
    let rules = antplan::link::CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type);
    if let Err(e) = antplan::link::verify::compare(&report.items, &got.items, &rules) {
        panic!("the downloaded mission differs from the one sent: {e}");
    }
    ops::clear(link, vehicle, opts.transfer, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("clear: {e}"));
    // A moment for a vehicle that clears its store after acknowledging.
    tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    let after = ops::download(link, vehicle, opts.transfer, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("download after the clear: {e}"));
    assert!(
        after.items.len() <= 1,
        "{} items after a clear",
        after.items.len()
    );
    report
}

/// The SITL binary to start, from `ANTPLAN_SITL_BIN`. The SITL tests are `#[ignore]`d, so this
/// runs only when they are asked for (`--include-ignored`): then a missing or wrong variable fails
/// the test with what to set, never passes it unrun.
pub fn sitl_bin() -> std::path::PathBuf {
    let p = std::env::var_os("ANTPLAN_SITL_BIN").unwrap_or_else(|| {
        panic!(
            "the SITL tier needs ANTPLAN_SITL_BIN=PATH/arducopter \
             (.ci/run sets it when ../shared/sitl/arducopter exists)"
        )
    });
    let p = std::path::PathBuf::from(p);
    assert!(
        p.is_file(),
        "ANTPLAN_SITL_BIN={}: no such file",
        p.display()
    );
    p
}

/// Where the SITL tests write what they record (tracks, logs): `target/tmp/sitl/`.
pub fn out_dir() -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sitl");
    std::fs::create_dir_all(&dir).expect("target/tmp/sitl");
    dir
}

/// The project's root (where `missions/` is).
pub fn root() -> &'static std::path::Path {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The probe names docs/sitl.md's "Known differences of the sim" lists (one `probe` name in backticks
/// at the start of each bullet): the flight probes (`flight_` names) or the protocol ones.
pub fn known_sim_differences(flight: bool) -> std::collections::BTreeSet<String> {
    listed_differences("Known differences of the sim")
        .into_iter()
        .filter(|name| name.starts_with("flight_") == flight)
        .collect()
}

/// The probe names in backticks at the start of the bullets of docs/sitl.md's section `heading`.
pub fn listed_differences(heading: &str) -> std::collections::BTreeSet<String> {
    let page = std::fs::read_to_string(root().join("docs/sitl.md")).unwrap();
    let start = page
        .find(&format!("\n## {heading}\n"))
        .unwrap_or_else(|| panic!("docs/sitl.md has a \"{heading}\" section"));
    let section = &page[start + 1..];
    let section = &section[section.find('\n').unwrap_or(0)..];
    let end = section.find("\n#").unwrap_or(section.len());
    section[..end]
        .lines()
        .filter_map(|l| l.strip_prefix("* `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect()
}

/// `antplan sim` (with `args`) listening on a free TCP port for 600 s; killed on drop.
pub struct SimProcess {
    child: std::process::Child,
    /// Where a ground station reaches it: `tcpout:127.0.0.1:PORT`.
    pub endpoint: String,
}

impl SimProcess {
    /// Starts it and reads its endpoint from its first line.
    pub fn start(args: &[&str]) -> SimProcess {
        use std::io::BufRead;
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
            .arg("sim")
            .args(args)
            .args(["--listen", "tcpin:127.0.0.1:0", "--duration", "600"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("antplan sim starts");
        let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
        let mut first = String::new();
        out.read_line(&mut first).unwrap();
        // The sim reports what changes on stdout: keep reading it, or it dies of a closed pipe.
        std::thread::spawn(move || {
            let mut line = String::new();
            while out.read_line(&mut line).is_ok_and(|n| n > 0) {
                line.clear();
            }
        });
        let endpoint = first
            .split("--to ")
            .nth(1)
            .unwrap_or_else(|| panic!("antplan sim's first line: {first:?}"))
            .trim()
            .to_string();
        SimProcess { child, endpoint }
    }
}

impl Drop for SimProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
