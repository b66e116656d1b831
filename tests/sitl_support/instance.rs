//! One ArduCopter SITL process: started on free ports with a fresh EEPROM, waited for until it has
//! booted, stopped (SIGTERM, then SIGKILL) when the guard drops.
//!
//! We start `arducopter` ourselves rather than through `run-sitl.sh` so that the test process is
//! SITL's parent: SITL exits on its own when its parent is gone (AP_HAL_SITL checks), so even a
//! test killed with SIGKILL leaves nothing running.

use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use antplan::link::{Endpoint, Link, LinkConfig, Vehicle};
use mavlink::dialects::ardupilotmega::{MavMessage, MavState};

/// How a SITL instance starts.
#[derive(Debug, Clone)]
pub struct SitlOptions {
    /// Home: latitude, longitude (degrees), altitude (metres AMSL), heading (degrees).
    pub home: (f64, f64, f64, f64),
    /// Simulation speed-up (ArduPilot's `--speedup`).
    pub speedup: u32,
    /// More arguments for `arducopter` (e.g. `--serial1 udpclient:127.0.0.1:PORT`).
    pub extra: Vec<String>,
    /// A folder of terrain files (`NxxEyyy.DAT`) copied into the run folder's `terrain/`, where
    /// SITL's AP_Terrain reads and writes them, before SITL starts.
    pub terrain: Option<PathBuf>,
}

impl SitlOptions {
    /// Home at `(lat, lon, alt)` heading north, at speed-up 10.
    pub fn at(lat_deg: f64, lon_deg: f64, alt_m: f64) -> Self {
        SitlOptions {
            home: (lat_deg, lon_deg, alt_m, 0.0),
            speedup: 10,
            extra: Vec::new(),
            terrain: None,
        }
    }
}

/// A running SITL; stopped on drop.
pub struct Sitl {
    child: Child,
    /// Its instance number (`-I`): ports 5760 + 10 N (SERIAL0), 5762 + 10 N, 5763 + 10 N.
    pub instance: u16,
    dir: tempfile::TempDir,
    _lock: File,
}

/// Instances we may use: away from 0..=9, which people use by hand and `sim_vehicle.py` defaults to.
const FIRST_INSTANCE: u16 = 20;
const INSTANCES: u16 = 40;

fn lock_instance(n: u16) -> Option<File> {
    lock_file(&format!("antplan-sitl-I{n}.lock"))
}

/// Takes an exclusive, non-blocking `flock` on the file `name` in the temp dir (one per instance
/// number; the PX4 tier uses it too): the kernel drops it when the process dies, so a crashed run
/// never leaves the instance locked.
pub fn lock_file(name: &str) -> Option<File> {
    let path = std::env::temp_dir().join(name);
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .ok()?;
    // SAFETY: flock on a file descriptor we own; no memory is involved.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    (rc == 0).then_some(file)
}

/// Whether the instance's ports are free (SITL binds 0.0.0.0).
fn ports_free(n: u16) -> bool {
    let base = 5760 + 10 * n;
    [base, base + 2, base + 3]
        .iter()
        .all(|&p| std::net::TcpListener::bind(("0.0.0.0", p)).is_ok())
        && std::net::UdpSocket::bind(("0.0.0.0", 5501 + 10 * n)).is_ok()
}

fn defaults_for(bin: &Path) -> PathBuf {
    std::env::var_os("ANTPLAN_SITL_DEFAULTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            bin.parent()
                .unwrap_or(Path::new("."))
                .join("defaults/copter.parm")
        })
}

impl Sitl {
    /// Starts `bin` on the first free instance and waits (60 s at most) until its HEARTBEAT has
    /// left MAV_STATE_BOOT (before that ArduCopter answers a MISSION_COUNT with NO_SPACE).
    /// Returns the instance and a link to its SERIAL0 with the vehicle found there.
    pub async fn start(bin: &Path, opts: &SitlOptions) -> (Sitl, Link, Vehicle) {
        let defaults = defaults_for(bin);
        assert!(
            defaults.is_file(),
            "no SITL defaults file at {} (set ANTPLAN_SITL_DEFAULTS)",
            defaults.display()
        );
        let (instance, lock) = (FIRST_INSTANCE..FIRST_INSTANCE + INSTANCES)
            .find_map(|n| {
                let lock = lock_instance(n)?;
                ports_free(n).then_some((n, lock))
            })
            .expect("a free SITL instance number");
        let dir = tempfile::Builder::new()
            .prefix(&format!("antplan-sitl-I{instance}."))
            .tempdir()
            .expect("a temp dir");
        if let Some(from) = &opts.terrain {
            let to = dir.path().join("terrain");
            std::fs::create_dir_all(&to).expect("terrain/");
            for entry in std::fs::read_dir(from).expect("the terrain folder") {
                let path = entry.expect("an entry").path();
                std::fs::copy(&path, to.join(path.file_name().expect("a file name")))
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
        }
        let log = File::create(dir.path().join("sitl.log")).expect("sitl.log");
        let (lat, lon, alt, hdg) = opts.home;
        let child = Command::new(bin)
            .current_dir(dir.path())
            .args(["--model", "+", "--speedup", &opts.speedup.to_string()])
            .arg("--defaults")
            .arg(&defaults)
            .args(["-I", &instance.to_string()])
            .args(["--home", &format!("{lat:.7},{lon:.7},{alt:.2},{hdg:.0}")])
            // Not SITL's default `tcp:0:wait`, which stalls boot while no client is attached.
            .args(["--serial0", "tcp:0"])
            .args(&opts.extra)
            .stdin(Stdio::null())
            .stdout(log.try_clone().expect("log"))
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("{}: cannot start SITL: {e}", bin.display()));
        let mut sitl = Sitl {
            child,
            instance,
            dir,
            _lock: lock,
        };
        eprintln!(
            "SITL instance {instance} (pid {}) home {lat:.7},{lon:.7},{alt:.1} speedup {}",
            sitl.child.id(),
            opts.speedup
        );
        let (link, vehicle) = sitl.connect_ready(Duration::from_secs(60)).await;
        (sitl, link, vehicle)
    }

    /// SERIAL0's endpoint.
    pub fn serial0(&self) -> Endpoint {
        self.tcp(0)
    }

    /// SERIAL1's endpoint (a second client, e.g. the `antplan` binary beside a test's own link).
    pub fn serial1(&self) -> Endpoint {
        self.tcp(2)
    }

    fn tcp(&self, offset: u16) -> Endpoint {
        format!("tcpout:127.0.0.1:{}", 5760 + 10 * self.instance + offset)
            .parse()
            .expect("an endpoint")
    }

    /// The last lines SITL printed, for failure messages.
    pub fn log_tail(&self) -> String {
        let text = std::fs::read_to_string(self.dir.path().join("sitl.log")).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(20)..].join("\n")
    }

    fn assert_running(&mut self) {
        if let Ok(Some(status)) = self.child.try_wait() {
            panic!("SITL exited ({status}); its log:\n{}", self.log_tail());
        }
    }

    /// Connects to SERIAL0 (retrying while the port is not up) and waits for a HEARTBEAT out of
    /// MAV_STATE_BOOT.
    async fn connect_ready(&mut self, timeout: Duration) -> (Link, Vehicle) {
        let deadline = Instant::now() + timeout;
        let endpoint = self.serial0();
        let mut link = loop {
            self.assert_running();
            match Link::connect(&endpoint, LinkConfig::default()).await {
                Ok(link) => break link,
                Err(e) if Instant::now() < deadline => {
                    tracing::debug!(error = %e, "SITL not listening yet");
                    tokio::time::sleep(Duration::from_millis(200)).await;
                }
                Err(e) => panic!("SITL's SERIAL0 never accepted: {e}\n{}", self.log_tail()),
            }
        };
        loop {
            self.assert_running();
            let step = (Instant::now() + Duration::from_secs(1)).min(deadline);
            match link.recv_until(step).await {
                Ok(Some((header, MavMessage::HEARTBEAT(hb)))) => {
                    let Ok(system) = u8::try_from(header.system_id) else {
                        continue;
                    };
                    let Some(vehicle) = Vehicle::from_heartbeat(system, header.component_id, &hb)
                    else {
                        continue;
                    };
                    if hb.system_status != MavState::MAV_STATE_BOOT {
                        return (link, vehicle);
                    }
                }
                Ok(_) => {}
                Err(e) => panic!("SITL closed SERIAL0: {e}\n{}", self.log_tail()),
            }
            assert!(
                Instant::now() < deadline,
                "SITL did not finish booting within {:.0} s\n{}",
                timeout.as_secs_f64(),
                self.log_tail()
            );
        }
    }
}

impl Drop for Sitl {
    fn drop(&mut self) {
        let pid = self.child.id() as libc::pid_t;
        // SAFETY: signalling our own child, which has not been reaped yet.
        unsafe { libc::kill(pid, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
