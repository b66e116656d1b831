//! The daemon's configuration file (`config/daemon.yaml`): typed, unknown keys refused, and
//! validated as a whole by [`DaemonConfig::from_yaml`] before the daemon does any work.
//!
//! Paths in the file are kept as written; [`DaemonConfig::resolve_paths`] makes them relative to
//! the configuration file's folder.

use std::collections::BTreeMap;
use std::net::IpAddr;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::DaemonError;
use crate::link::Endpoint;

fn default_listen() -> IpAddr {
    IpAddr::from([127, 0, 0, 1])
}
fn default_port() -> u16 {
    8750
}
fn default_state_dir() -> PathBuf {
    PathBuf::from("state")
}
fn default_heartbeat_timeout_s() -> f64 {
    3.0
}
fn default_held_timeout_s() -> f64 {
    1800.0
}
fn default_plan_time_limit_s() -> f64 {
    60.0
}
fn default_watch_settle_s() -> f64 {
    2.0
}
fn yes() -> bool {
    true
}
fn default_header_timeout_s() -> f64 {
    10.0
}
fn default_body_timeout_s() -> f64 {
    30.0
}

/// How the daemon writes its logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object per line.
    Json,
}

/// One vehicle the daemon keeps a link to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleEntry {
    /// The name jobs use (`vehicle:` in a mission file).
    pub name: String,
    /// Where it is: `udpout:HOST:PORT`, `udpin:HOST:PORT`, `tcpout:HOST:PORT`, `tcpin:HOST:PORT`,
    /// `serial:PATH:BAUD[:rtscts]`.
    pub endpoint: String,
    /// The autopilot's MAVLink system id.
    #[serde(default = "one")]
    pub target_system: u8,
    /// A MAVLink 2 signing key file (32 raw bytes, or a passphrase), relative to the config file.
    #[serde(default)]
    pub signing_key_file: Option<PathBuf>,
    /// For an in-flight re-plan: the time from the decision to the vehicle braking over this
    /// link (radio latency, queues, command handling), seconds, within 0..=60; the commit point is
    /// chosen that much farther ahead at the vehicle's speed. Default 1 (a radio: 2 or more).
    #[serde(default = "default_stop_latency_s")]
    pub stop_latency_s: f64,
}

fn default_stop_latency_s() -> f64 {
    crate::mission::replan::StopModel::default().latency_s
}

fn one() -> u8 {
    1
}

/// The daemon's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// The HTTP API's address. Anything but a loopback address needs `bearer_token`.
    #[serde(default = "default_listen")]
    pub(crate) listen: IpAddr,
    /// The HTTP API's TCP port (0: any free port, logged at start).
    #[serde(default = "default_port")]
    pub(crate) port: u16,
    /// When set, every request needs `Authorization: Bearer TOKEN`.
    #[serde(default)]
    pub(crate) bearer_token: Option<String>,
    /// Terrain grids by name → file (YAML or DEM), relative to the config file.
    #[serde(default)]
    pub terrains: BTreeMap<String, PathBuf>,
    /// The vehicles to link to, one link each, opened when the daemon starts; names must be
    /// unique.
    #[serde(default)]
    pub vehicles: Vec<VehicleEntry>,
    /// Where job records persist, relative to the config file.
    #[serde(default = "default_state_dir")]
    pub(crate) state_dir: PathBuf,
    /// A folder watched for mission files to plan and upload (none by default).
    #[serde(default)]
    pub(crate) watch_dir: Option<PathBuf>,
    /// The folder a submitted mission's relative `terrain:` path is resolved against (default:
    /// the config file's folder).
    #[serde(default)]
    pub missions_dir: Option<PathBuf>,
    /// Log format (the `--log-format` flag overrides it).
    #[serde(default)]
    pub log_format: LogFormat,
    /// Seconds without a heartbeat before a vehicle's link counts as lost.
    #[serde(default = "default_heartbeat_timeout_s")]
    pub(crate) heartbeat_timeout_s: f64,
    /// Seconds a job waits (`held`) for its armed vehicle to disarm before it fails.
    #[serde(default = "default_held_timeout_s")]
    pub(crate) held_timeout_s: f64,
    /// Seconds a job's planner may run before the job fails.
    #[serde(default = "default_plan_time_limit_s")]
    pub(crate) plan_time_limit_s: f64,
    /// Jobs planning at once, 1-256 (default: the cores); the others wait `queued` in line.
    #[serde(default)]
    pub(crate) plan_workers: Option<usize>,
    /// Seconds a watched file's size and modification time must stay the same before it is read.
    #[serde(default = "default_watch_settle_s")]
    pub(crate) watch_settle_s: f64,
    /// Whether a submitted mission may name a terrain file (under `missions_dir` or a configured
    /// terrain's folder); `false`: configured terrain names only.
    #[serde(default = "yes")]
    pub(crate) terrain_files: bool,
    /// Host names (or IP literals, IPv6 in brackets) the API answers to besides `localhost`,
    /// `127.0.0.1`, `[::1]` and `listen` (see [`super::origin`]): the names clients reach it by
    /// through a proxy or on the network.
    #[serde(default)]
    pub(crate) allowed_hosts: Vec<String>,
    /// Seconds a connection may take to send a request's headers (also the idle time allowed
    /// between requests on a kept-alive connection) before it is closed.
    #[serde(default = "default_header_timeout_s")]
    pub(crate) header_timeout_s: f64,
    /// Seconds a request may take to send its body before it is refused (408).
    #[serde(default = "default_body_timeout_s")]
    pub(crate) body_timeout_s: f64,
    /// Open API connections at most; more are closed at once. Default: the open-file limit
    /// (RLIMIT_NOFILE) less a headroom for vehicle links, terrains and job records.
    #[serde(default)]
    pub(crate) max_connections: Option<usize>,
}

impl DaemonConfig {
    /// Parses and validates a configuration.
    pub fn from_yaml(text: &str) -> Result<DaemonConfig, DaemonError> {
        crate::mission::nesting::check_nesting(text)
            .map_err(|e| DaemonError::Config(e.to_string()))?;
        let cfg: DaemonConfig =
            serde_yaml::from_str(text).map_err(|e| DaemonError::Config(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// A configuration with defaults and no terrain, vehicle or watch folder.
    pub fn empty(state_dir: PathBuf) -> DaemonConfig {
        DaemonConfig {
            listen: default_listen(),
            port: 0,
            bearer_token: None,
            terrains: BTreeMap::new(),
            vehicles: Vec::new(),
            state_dir,
            watch_dir: None,
            missions_dir: None,
            log_format: LogFormat::Text,
            heartbeat_timeout_s: default_heartbeat_timeout_s(),
            held_timeout_s: default_held_timeout_s(),
            plan_time_limit_s: default_plan_time_limit_s(),
            plan_workers: None,
            watch_settle_s: default_watch_settle_s(),
            terrain_files: true,
            allowed_hosts: Vec::new(),
            header_timeout_s: default_header_timeout_s(),
            body_timeout_s: default_body_timeout_s(),
            max_connections: None,
        }
    }

    /// Checks everything that can be checked without I/O: the bind/token rule, endpoints,
    /// unique names, the timeouts.
    pub(crate) fn validate(&self) -> Result<(), DaemonError> {
        for (key, value, max) in [
            ("held_timeout_s", self.held_timeout_s, 7.0 * 86400.0),
            ("plan_time_limit_s", self.plan_time_limit_s, 86400.0),
            ("header_timeout_s", self.header_timeout_s, 3600.0),
            ("body_timeout_s", self.body_timeout_s, 3600.0),
        ] {
            if !(value.is_finite() && value > 0.0 && value <= max) {
                return Err(DaemonError::Config(format!(
                    "{key} {value}: expected seconds in (0, {max}]"
                )));
            }
        }
        if let Some(n) = self.plan_workers.filter(|n| !(1..=256).contains(n)) {
            return Err(DaemonError::Config(format!(
                "plan_workers {n}: expected 1 to 256"
            )));
        }
        if !(self.watch_settle_s.is_finite() && (0.0..=600.0).contains(&self.watch_settle_s)) {
            return Err(DaemonError::Config(format!(
                "watch_settle_s {}: expected seconds in [0, 600]",
                self.watch_settle_s
            )));
        }
        if !self.listen.is_loopback() && self.bearer_token.is_none() {
            return Err(DaemonError::UnsafeBind(self.listen));
        }
        if let Some(t) = &self.bearer_token {
            if t.len() < 16 || t.chars().any(|c| c.is_whitespace() || c.is_control()) {
                return Err(DaemonError::Config(
                    "bearer_token: at least 16 characters, no spaces".into(),
                ));
            }
        }
        if !(self.heartbeat_timeout_s.is_finite()
            && self.heartbeat_timeout_s > 0.0
            && self.heartbeat_timeout_s <= 600.0)
        {
            return Err(DaemonError::Config(format!(
                "heartbeat_timeout_s {}: expected seconds in (0, 600]",
                self.heartbeat_timeout_s
            )));
        }
        let mut seen = std::collections::BTreeSet::new();
        for v in &self.vehicles {
            if v.name.is_empty()
                || !v
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            {
                return Err(DaemonError::Config(format!(
                    "vehicle name `{}`: use letters, digits, `-`, `_` or `.`",
                    v.name
                )));
            }
            if !seen.insert(v.name.as_str()) {
                return Err(DaemonError::Config(format!(
                    "vehicle `{}` is configured twice",
                    v.name
                )));
            }
            if crate::mission::replan::StopModel::with_latency(v.stop_latency_s).is_none() {
                return Err(DaemonError::Config(format!(
                    "vehicle `{}`: stop_latency_s {}: expected seconds in [0, 60]",
                    v.name, v.stop_latency_s
                )));
            }
            v.endpoint
                .parse::<Endpoint>()
                .map_err(|e| DaemonError::Config(format!("vehicle `{}`: {e}", v.name)))?;
        }
        if let Some(h) = self
            .allowed_hosts
            .iter()
            .find(|h| !super::origin::valid_host_entry(h))
        {
            return Err(DaemonError::Config(format!(
                "allowed_hosts `{h}`: a host name or IP address (IPv6 in brackets), without scheme or port"
            )));
        }
        if self.max_connections == Some(0) {
            return Err(DaemonError::Config(
                "max_connections 0: expected at least 1".into(),
            ));
        }
        for name in self.terrains.keys() {
            if name.is_empty() {
                return Err(DaemonError::Config("terrains: an empty name".into()));
            }
        }
        Ok(())
    }

    /// Makes every relative path relative to `base` (the config file's folder).
    pub fn resolve_paths(&mut self, base: &Path) {
        let fix = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        };
        for p in self.terrains.values_mut() {
            fix(p);
        }
        for v in &mut self.vehicles {
            if let Some(k) = v.signing_key_file.as_mut() {
                fix(k);
            }
        }
        fix(&mut self.state_dir);
        if let Some(w) = self.watch_dir.as_mut() {
            fix(w);
        }
        match self.missions_dir.as_mut() {
            Some(m) => fix(m),
            None => self.missions_dir = Some(base.to_path_buf()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_example_config() {
        let cfg = DaemonConfig::from_yaml(include_str!("../../config/daemon.yaml")).unwrap();
        assert!(cfg.listen.is_loopback());
        assert!(!cfg.vehicles.is_empty());
        assert!(!cfg.terrains.is_empty());
    }

    #[test]
    fn refuses_unknown_keys_and_bad_endpoints() {
        let err = DaemonConfig::from_yaml("port: 1\nbogus: 2\n").unwrap_err();
        assert!(err.to_string().contains("bogus"), "{err}");
        let err = DaemonConfig::from_yaml("vehicles: [{name: a, endpoint: 'nope'}]\n").unwrap_err();
        assert!(err.to_string().contains("vehicle `a`"), "{err}");
        let err = DaemonConfig::from_yaml(
            "vehicles: [{name: a, endpoint: 'udpout:127.0.0.1:1'}, {name: a, endpoint: 'udpout:127.0.0.1:2'}]\n",
        )
        .unwrap_err();
        assert!(err.to_string().contains("twice"), "{err}");
    }

    #[test]
    fn a_vehicles_stop_latency_is_seconds_within_0_to_60() {
        let with = |l: &str| {
            DaemonConfig::from_yaml(&format!(
                "vehicles: [{{name: a, endpoint: 'udpout:127.0.0.1:1', stop_latency_s: {l}}}]\n"
            ))
        };
        assert_eq!(with("60").unwrap().vehicles[0].stop_latency_s, 60.0);
        assert_eq!(with("0").unwrap().vehicles[0].stop_latency_s, 0.0);
        for bad in ["60.01", "-0.01", ".nan"] {
            let err = with(bad).unwrap_err();
            assert!(err.to_string().contains("stop_latency_s"), "{bad}: {err}");
        }
        let cfg =
            DaemonConfig::from_yaml("vehicles: [{name: a, endpoint: 'udpout:127.0.0.1:1'}]\n");
        assert_eq!(cfg.unwrap().vehicles[0].stop_latency_s, 1.0);
    }

    #[test]
    fn the_safety_limits_are_range_checked() {
        let cfg = DaemonConfig::from_yaml("port: 1\n").unwrap();
        assert_eq!(
            (
                cfg.held_timeout_s,
                cfg.plan_time_limit_s,
                cfg.watch_settle_s
            ),
            (1800.0, 60.0, 2.0)
        );
        assert!(cfg.terrain_files);
        for bad in [
            "held_timeout_s: 0",
            "held_timeout_s: .nan",
            "plan_time_limit_s: -1",
            "plan_time_limit_s: 1e9",
            "watch_settle_s: -0.5",
            "header_timeout_s: 0",
            "body_timeout_s: .inf",
            "max_connections: 0",
            "allowed_hosts: ['gcs.local:8750']",
            "allowed_hosts: ['http://gcs.local']",
        ] {
            let key = bad.split(':').next().unwrap();
            let err = DaemonConfig::from_yaml(bad).unwrap_err().to_string();
            assert!(err.contains(key), "{bad}: {err}");
        }
        assert!(DaemonConfig::from_yaml("watch_settle_s: 0\nterrain_files: false\n").is_ok());
        let cfg = DaemonConfig::from_yaml(
            "allowed_hosts: [gcs.local, '[fe80::1]']\nmax_connections: 1\nheader_timeout_s: 0.5\n",
        )
        .unwrap();
        assert_eq!(cfg.allowed_hosts.len(), 2);
        assert_eq!(
            (
                cfg.max_connections,
                cfg.header_timeout_s,
                cfg.body_timeout_s
            ),
            (Some(1), 0.5, 30.0)
        );
        let deep = format!("port: {}1{}\n", "[".repeat(70), "]".repeat(70));
        let err = DaemonConfig::from_yaml(&deep).unwrap_err().to_string();
        assert!(err.contains("nested more than 64"), "{err}");
    }

    #[test]
    fn a_public_bind_needs_a_token() {
        let err = DaemonConfig::from_yaml("listen: 0.0.0.0\n").unwrap_err();
        assert!(matches!(err, DaemonError::UnsafeBind(_)));
        assert!(
            DaemonConfig::from_yaml("listen: 0.0.0.0\nbearer_token: abcdefghijklmnopq\n").is_ok()
        );
        assert!(DaemonConfig::from_yaml("listen: '::1'\n").is_ok());
    }
}
