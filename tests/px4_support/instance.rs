//! One PX4 SIH instance: `run-px4.sh -I N --home LAT,LON,ALT --foreground` from `ANTPLAN_PX4_DIR`,
//! on an instance number (0..=3) held by a lock, waited for until PX4 says "Ready for takeoff"
//! (the launcher's own bounded wait), stopped when the guard drops (also on a panic).
//!
//! `--foreground` keeps the launcher our child: on SIGTERM it stops PX4 and removes PX4's fresh
//! folder (parameters, mission store, log), so a test leaves nothing behind.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The instance numbers the tier may use: PX4's GCS ports 14550+N, 18570+N.
const INSTANCES: std::ops::RangeInclusive<u16> = 0..=3;
/// How long a test waits for a free instance (others may hold all four).
const FREE_WAIT: Duration = Duration::from_secs(120);
/// The launcher's own wait for "Ready for takeoff", seconds.
const READY_S: u32 = 60;

/// A running PX4; stopped on drop.
pub struct Px4 {
    launcher: Child,
    /// Its instance number (`-I`).
    pub instance: u16,
    /// PX4's process id (the launcher's `PX4_PID`).
    pub pid: i32,
    /// PX4's log (`PX4_LOG`), read for what PX4 printed.
    pub log: PathBuf,
    /// The endpoint a ground station uses (`udpin:127.0.0.1:14550+N`).
    pub endpoint: String,
    _lock: File,
}

/// The instance's lock (see `sitl_support::instance::lock_file`).
fn lock_instance(n: u16) -> Option<File> {
    crate::sitl_support::instance::lock_file(&format!("antplan-px4-I{n}.lock"))
}

/// Whether the instance's GCS ports are free (someone else's PX4 or ground station may hold them).
fn ports_free(n: u16) -> bool {
    [14550 + n, 18570 + n]
        .iter()
        .all(|&p| std::net::UdpSocket::bind(("127.0.0.1", p)).is_ok())
}

impl Px4 {
    /// Starts PX4 SIH with home at `(lat, lon, alt AMSL)` on the first free instance of 0..=3
    /// (waiting up to two minutes for one), and returns once it is ready for takeoff.
    pub fn start(dir: &Path, home: (f64, f64, f64)) -> Px4 {
        Px4::start_with(dir, home, 1)
    }

    /// [`Px4::start`] with simulated time running `speedup` times as fast as the clock (SIH is
    /// lockstepped: a loaded machine slows the simulation, it does not change what it flies).
    pub fn start_with(dir: &Path, home: (f64, f64, f64), speedup: u32) -> Px4 {
        let deadline = Instant::now() + FREE_WAIT;
        let (instance, lock) = loop {
            if let Some(found) = INSTANCES.clone().find_map(|n| {
                let lock = lock_instance(n)?;
                ports_free(n).then_some((n, lock))
            }) {
                break found;
            }
            assert!(
                Instant::now() < deadline,
                "no free PX4 instance in {INSTANCES:?} within {} s",
                FREE_WAIT.as_secs()
            );
            std::thread::sleep(Duration::from_millis(500));
        };
        let (lat, lon, alt) = home;
        let script = dir.join("run-px4.sh");
        let mut launcher = Command::new(&script)
            .args(["-I", &instance.to_string()])
            .args(["--home", &format!("{lat:.7},{lon:.7},{alt:.2}")])
            .args(["--speedup", &speedup.to_string()])
            .args(["--timeout", &READY_S.to_string(), "--foreground"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            // Its own process group: a Ctrl-C to the test run reaches the launcher once, through us.
            .process_group(0)
            .spawn()
            .unwrap_or_else(|e| panic!("{}: {e}", script.display()));
        let mut out = BufReader::new(launcher.stdout.take().expect("stdout"));
        let (mut endpoint, mut pid, mut log) = (None, None, None);
        let mut line = String::new();
        // Bounded by the launcher: it prints these four lines once ready, or exits within READY_S.
        while log.is_none() {
            line.clear();
            if out.read_line(&mut line).unwrap_or(0) == 0 {
                let mut err = String::new();
                if let Some(mut e) = launcher.stderr.take() {
                    let _ = std::io::Read::read_to_string(&mut e, &mut err);
                }
                let status = launcher.wait();
                panic!("run-px4.sh -I {instance} did not start PX4 ({status:?}):\n{err}");
            }
            let l = line.trim();
            if let Some(v) = l.strip_prefix("PX4_PID=") {
                pid = v.parse().ok();
            } else if let Some(v) = l.strip_prefix("PX4_LOG=") {
                log = Some(PathBuf::from(v));
            } else if l.starts_with("udpin:") {
                endpoint = Some(l.to_string());
            }
        }
        let px4 = Px4 {
            launcher,
            instance,
            pid: pid.expect("PX4_PID"),
            log: log.expect("PX4_LOG"),
            endpoint: endpoint.expect("the endpoint line"),
            _lock: lock,
        };
        eprintln!(
            "PX4 instance {instance} (pid {}) home {lat:.7},{lon:.7},{alt:.1} on {}",
            px4.pid, px4.endpoint
        );
        px4
    }

    /// What PX4 has printed so far (its console log).
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Px4 {
    fn drop(&mut self) {
        let script = self.launcher.id() as libc::pid_t;
        // SAFETY: signalling our own child (the launcher, which stops PX4 and removes its folder).
        unsafe { libc::kill(script, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.launcher.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        // SAFETY: PX4 is the launcher's child, started for this test; SIGKILL it by its id.
        unsafe { libc::kill(self.pid, libc::SIGKILL) };
        let _ = self.launcher.kill();
        let _ = self.launcher.wait();
    }
}
