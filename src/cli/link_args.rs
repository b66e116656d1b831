//! What `upload`, `download` and `clear` share: the MAVLink flags (identity, target, heartbeat
//! timeout, signing key, timeouts and retries), connecting to the vehicle, the progress bar, and
//! the mapping of link errors to exit statuses.

use std::path::PathBuf;
use std::time::Duration;

use antplan::link::ops::{HomeItem, Phase};
use antplan::link::{
    Endpoint, Link, LinkConfig, LinkError, Progress, SigningKey, TransferConfig, Vehicle,
    VehicleSelect,
};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::JobFailed;

/// Parses an endpoint for clap (a malformed one is a usage error, exit status 2).
pub fn parse_endpoint(s: &str) -> Result<Endpoint, antplan::link::EndpointError> {
    s.parse::<Endpoint>()
}

/// Parses a duration in seconds (`1.5`, `0.25`) for clap.
pub fn parse_secs(s: &str) -> anyhow::Result<Duration> {
    let secs: f64 = s
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("`{s}` is not a number of seconds"))?;
    if !(secs.is_finite() && secs > 0.0 && secs <= 3600.0) {
        anyhow::bail!("`{s}`: expected seconds in (0, 3600]");
    }
    Ok(Duration::from_secs_f64(secs))
}

/// Parses `auto`, `send` or `strip` for `--home-item`.
pub fn parse_home_item(s: &str) -> anyhow::Result<HomeItem> {
    match s {
        "auto" => Ok(HomeItem::Auto),
        "send" => Ok(HomeItem::Send),
        "strip" => Ok(HomeItem::Strip),
        _ => anyhow::bail!("`{s}`: expected auto, send or strip"),
    }
}

/// The MAVLink flags of the ground-station commands.
#[derive(Debug, Clone, clap::Args)]
pub struct LinkArgs {
    /// Our MAVLink system id (255 is the usual ground station).
    #[arg(long, default_value_t = 255, value_name = "N")]
    pub sysid: u8,
    /// Our MAVLink component id (190 = MAV_COMP_ID_MISSIONPLANNER).
    #[arg(long, default_value_t = 190, value_name = "N")]
    pub compid: u8,
    /// Talk to the autopilot with this system id (default: the first autopilot heard).
    #[arg(long, value_name = "N")]
    pub target_system: Option<u8>,
    /// Talk to this component of the vehicle (default 1, MAV_COMP_ID_AUTOPILOT1: heartbeats of
    /// gimbals, cameras and companion computers are never taken for the vehicle).
    #[arg(long, value_name = "N")]
    pub target_component: Option<u8>,
    /// Seconds to wait for the vehicle's heartbeat (and for a TCP connection).
    #[arg(long, default_value = "10", value_parser = parse_secs, value_name = "S")]
    pub heartbeat_timeout: Duration,
    /// MAVLink 2 signing key: a file of exactly 32 raw bytes, or a passphrase (hashed with
    /// SHA-256, as MAVProxy's `signing setup` does). Everything we send is signed and unsigned
    /// messages are ignored. The key is never printed.
    #[arg(long, value_name = "FILE")]
    pub signing_key: Option<PathBuf>,
    /// Seconds before MISSION_COUNT, MISSION_REQUEST_LIST or MISSION_CLEAR_ALL is sent again;
    /// an upload gives up after --retries × this without a request for a new item (a vehicle
    /// that only repeats requests makes no progress).
    #[arg(long, default_value = "1.5", value_parser = parse_secs, value_name = "S")]
    pub timeout: Duration,
    /// Seconds before a download first requests an item again: the wait then adapts to the
    /// measured round trip (as TCP's retransmission timer) between
    /// --min-item-timeout and --timeout.
    #[arg(long, default_value = "0.25", value_parser = parse_secs, value_name = "S")]
    pub item_timeout: Duration,
    /// The shortest wait before a download requests an item again (set it, --item-timeout and
    /// --timeout alike for a fixed wait).
    #[arg(long, default_value = "0.02", value_parser = parse_secs, value_name = "S")]
    pub min_item_timeout: Duration,
    /// Resends of a request before giving up (raise it on lossy links).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub retries: u32,
    /// Re-requests of one item in a download, at least, before giving up: after them it gives up
    /// once --retries × --timeout passes with the vehicle silent or sending no new item.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub item_retries: u32,
}

impl LinkArgs {
    /// The timeouts and retries.
    pub fn transfer(&self) -> TransferConfig {
        TransferConfig {
            timeout: self.timeout,
            item_timeout: self.item_timeout,
            min_item_timeout: self.min_item_timeout.min(self.item_timeout),
            retries: self.retries,
            item_retries: self.item_retries,
            pipeline: 1,
        }
    }

    /// Reads the signing key, if one is given (a bad key file is bad input).
    pub fn signing(&self) -> anyhow::Result<Option<SigningKey>> {
        self.signing_key
            .as_deref()
            .map(SigningKey::load)
            .transpose()
            .map_err(anyhow::Error::from)
    }

    /// Opens the link and waits for the vehicle.
    pub async fn connect(
        &self,
        endpoint: &Endpoint,
        signing: Option<SigningKey>,
    ) -> anyhow::Result<(Link, Vehicle)> {
        let cfg = LinkConfig {
            identity: antplan::link::Identity {
                system: self.sysid,
                component: self.compid,
            },
            signing,
            connect_timeout: self.heartbeat_timeout,
            ..LinkConfig::default()
        };
        resolve(endpoint, self.heartbeat_timeout).await?;
        let mut link = Link::connect(endpoint, cfg).await.map_err(failure)?;
        let select = match (self.target_system, self.target_component) {
            (system, Some(component)) => VehicleSelect::Component { system, component },
            (Some(n), None) => VehicleSelect::System(n),
            (None, None) => VehicleSelect::First,
        };
        let vehicle = link
            .wait_for_vehicle(select, self.heartbeat_timeout)
            .await
            .map_err(failure)?;
        Ok((link, vehicle))
    }
}

/// Refuses, as bad input (exit status 2), an endpoint whose host does not resolve within
/// `timeout`: a typo in a host name is the user's to fix, not a failed transfer.
async fn resolve(endpoint: &Endpoint, timeout: Duration) -> anyhow::Result<()> {
    let quoted = |s: &str| antplan::escape::quote_input(s, 120);
    let Endpoint::Net(net) = endpoint else {
        return Ok(());
    };
    let why = match tokio::time::timeout(timeout, tokio::net::lookup_host(net.host_port())).await {
        Ok(Ok(mut addrs)) => match addrs.next() {
            Some(_) => return Ok(()),
            None => "resolves to no address".to_string(),
        },
        Ok(Err(e)) => format!("does not resolve ({e})"),
        Err(_) => format!("did not resolve within {:.1} s", timeout.as_secs_f64()),
    };
    anyhow::bail!(
        "endpoint `{}`: host `{}` {why}",
        quoted(&endpoint.to_string()),
        quoted(&net.host)
    )
}

/// A link error as the CLI reports it: bad input (exit 2) or a failed job (exit 1).
pub fn failure(e: LinkError) -> anyhow::Error {
    if e.is_bad_input() {
        anyhow::Error::new(e)
    } else {
        anyhow::Error::new(JobFailed(e.to_string()))
    }
}

/// A current-thread tokio runtime for one command.
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

/// A progress bar on stderr (hidden when stderr is not a terminal), one phase at a time.
pub struct Bar {
    bar: ProgressBar,
    phase: Option<Phase>,
}

impl Bar {
    /// A hidden bar until the first progress arrives.
    pub fn new() -> Bar {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{msg:>9} [{bar:30}] {pos}/{len} items, {prefix} retries")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        Bar { bar, phase: None }
    }

    /// Shows `p` for `phase`.
    pub fn update(&mut self, phase: Phase, p: Progress) {
        if self.phase != Some(phase) {
            self.phase = Some(phase);
            self.bar.reset();
            self.bar.set_message(match phase {
                Phase::Upload => "upload",
                Phase::Verify => "verify",
                Phase::Download => "download",
                Phase::Clear => "clear",
            });
        }
        self.bar.set_length(p.total as u64);
        self.bar.set_position(p.done as u64);
        self.bar.set_prefix(p.retries.to_string());
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
