//! `antplan daemon`: a long-running ground-station service. It keeps a MAVLink link to each
//! configured vehicle, loads the configured terrains once (reloading changed files), takes
//! missions over an HTTP API and from a watch folder, plans them on blocking threads, uploads
//! and verifies them one at a time per vehicle (vehicles in parallel), and persists job records.
//!
//! Structure: `config` (typed configuration), `terrains` (shared grids), `jobs` (records and
//! their persistence), `prepare` (plan + build, pure), `queue` (the planning slots),
//! `runner` (a job's steps), `vehicle`
//! (one task per link; others talk to it through messages), `api` (axum routes), `page`
//! (the status page and job maps), `origin` (which requests are taken at all), `serve` (the
//! connections: timeouts and a cap), `watch`
//! (the folder), [`paths`] (which files a submitted mission may name), [`client`] (a tiny HTTP
//! client for the demo and tests).
//!
//! Shutdown: cancelling the [`CancellationToken`] stops the HTTP server from taking requests,
//! cancels a transfer in flight (MISSION_ACK OPERATION_CANCELLED, job `cancelled`) and waits for
//! every task (a [`TaskTracker`]) at most `SHUTDOWN_WAIT`.

mod api;
pub mod client;
mod config;
pub mod error;
mod jobs;
mod origin;
mod page;
pub mod paths;
pub(crate) mod prepare;
mod queue;
mod replan;
mod runner;
pub(crate) mod serve;
mod terrains;
pub(crate) mod vehicle;
pub(crate) mod watch;

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

pub use config::{DaemonConfig, LogFormat, VehicleEntry};
pub use error::DaemonError;

use crate::link::{Endpoint, SigningKey};
use jobs::Jobs;
use terrains::Terrains;
use vehicle::{VehicleHandle, VehicleSettings};

/// The longest the daemon waits for its tasks after the shutdown is asked.
const SHUTDOWN_WAIT: Duration = Duration::from_secs(4);

/// What every task of the daemon shares.
#[derive(Debug)]
pub(crate) struct Shared {
    /// The configuration, paths resolved.
    pub(crate) config: DaemonConfig,
    /// The folders a submitted mission's files may be in.
    pub(crate) roots: paths::Roots,
    /// The terrains.
    terrains: Arc<Terrains>,
    /// The job records.
    jobs: Arc<Jobs>,
    /// The planning slots ([`queue`]).
    pub(crate) planning: Arc<queue::PlanQueue>,
    /// The vehicles by name.
    vehicles: BTreeMap<String, VehicleHandle>,
    /// Cancelled at shutdown.
    shutdown: CancellationToken,
    /// Every task the daemon spawned.
    tracker: TaskTracker,
}

/// A running daemon.
#[derive(Debug)]
pub struct Daemon {
    addr: SocketAddr,
    task: JoinHandle<Result<(), DaemonError>>,
}

impl Daemon {
    /// The API's bound address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Waits until the daemon has stopped (after its shutdown token was cancelled).
    pub async fn wait(self) -> Result<(), DaemonError> {
        match self.task.await {
            Ok(r) => r,
            Err(e) => Err(DaemonError::Server(std::io::Error::other(e.to_string()))),
        }
    }
}

/// Starts the daemon: validates the configuration, loads terrains and signing keys, opens the
/// job store, binds the API, then starts the vehicle links, the watch folder and the terrain
/// reloader. Any error here happens before any work was done.
pub async fn start(
    config: DaemonConfig,
    shutdown: CancellationToken,
) -> Result<Daemon, DaemonError> {
    config.validate()?;
    let mut settings = Vec::new();
    for v in &config.vehicles {
        let endpoint: Endpoint = v
            .endpoint
            .parse()
            .map_err(|e| DaemonError::Config(format!("vehicle `{}`: {e}", v.name)))?;
        let signing = v
            .signing_key_file
            .as_deref()
            .map(SigningKey::load)
            .transpose()
            .map_err(|e| DaemonError::Vehicle {
                vehicle: v.name.clone(),
                message: e.to_string(),
            })?;
        settings.push(VehicleSettings {
            name: v.name.clone(),
            endpoint,
            target_system: v.target_system,
            signing,
            heartbeat_timeout: Duration::from_secs_f64(config.heartbeat_timeout_s),
            stop: crate::mission::replan::StopModel::with_latency(v.stop_latency_s)
                .unwrap_or_default(),
        });
    }
    let files = config.terrains.clone();
    let terrains = tokio::task::spawn_blocking(move || Terrains::load_all(&files))
        .await
        .map_err(|e| DaemonError::Config(format!("terrain loading crashed: {e}")))??;
    let cap = serve::cap_for_process(config.max_connections, config.vehicles.len())?;
    let jobs = Jobs::open(&config.state_dir)?;
    if let Some(w) = &config.watch_dir {
        std::fs::create_dir_all(w).map_err(|source| DaemonError::Folder {
            path: w.clone(),
            source,
        })?;
    }
    let address = SocketAddr::new(config.listen, config.port);
    let listener = tokio::net::TcpListener::bind(address)
        .await
        .map_err(|source| DaemonError::Bind { address, source })?;
    let addr = listener
        .local_addr()
        .map_err(|source| DaemonError::Bind { address, source })?;

    let tracker = TaskTracker::new();
    let vehicles = settings
        .into_iter()
        .map(|s| {
            (
                s.name.clone(),
                vehicle::spawn(s, shutdown.clone(), &tracker),
            )
        })
        .collect();
    let shared = Arc::new(Shared {
        roots: paths::Roots::of(&config),
        planning: queue::PlanQueue::new(config.plan_workers.unwrap_or_else(queue::default_workers)),
        config,
        terrains: Arc::new(terrains),
        jobs: Arc::new(jobs),
        vehicles,
        shutdown: shutdown.clone(),
        tracker: tracker.clone(),
    });
    if let Some(dir) = shared.config.watch_dir.clone() {
        tracker.spawn(watch::watch(shared.clone(), dir));
    }
    tracker.spawn(every_second(shared.clone(), |sh| {
        sh.terrains.reload_changed();
    }));
    // The state folder checked, and the records whose write failed saved again.
    tracker.spawn(every_second(shared.clone(), |sh| sh.jobs.retry_unsaved()));
    tracing::info!(%addr, vehicles = shared.vehicles.len(), max_connections = cap, "daemon API listening");
    let app = api::router(shared.clone());
    let header_timeout = Duration::from_secs_f64(shared.config.header_timeout_s);
    let task = tokio::spawn(async move {
        serve::serve(
            listener,
            app,
            header_timeout,
            cap,
            shutdown.clone(),
            tracker.clone(),
        )
        .await;
        // The server also ends when the token is cancelled; make sure the others see it too.
        shutdown.cancel();
        tracing::info!("shutting down: no new jobs; cancelling transfers in flight");
        tracker.close();
        if tokio::time::timeout(SHUTDOWN_WAIT, tracker.wait())
            .await
            .is_err()
        {
            tracing::warn!(
                waited_s = SHUTDOWN_WAIT.as_secs(),
                "some tasks did not stop in time"
            );
        }
        drop(shared);
        Ok(())
    });
    Ok(Daemon { addr, task })
}

/// Runs `work` on a blocking thread every second until the shutdown.
async fn every_second(shared: Arc<Shared>, work: impl Fn(&Shared) + Send + Sync + 'static) {
    let work = Arc::new(work);
    loop {
        tokio::select! {
            () = tokio::time::sleep(Duration::from_secs(1)) => {}
            () = shared.shutdown.cancelled() => break,
        }
        let (sh, w) = (shared.clone(), work.clone());
        let _ = tokio::task::spawn_blocking(move || w(&sh)).await;
    }
}

/// Runs blocking work `f` (planning, a file written and synced) from async code: under
/// [`tokio::task::block_in_place`] on a multi-thread runtime (the daemon's: the worker's other
/// tasks move to another worker meanwhile), as it is anywhere else.
fn off_the_runtime<R>(f: impl FnOnce() -> R) -> R {
    use tokio::runtime::{Handle, RuntimeFlavor};
    match Handle::try_current().map(|h| h.runtime_flavor()) {
        Ok(RuntimeFlavor::MultiThread) => tokio::task::block_in_place(f),
        _ => f(),
    }
}

#[cfg(test)]
mod tests {
    use super::off_the_runtime;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn blocking_work_runs_from_a_worker_and_from_a_blocking_thread() {
        assert_eq!(off_the_runtime(|| 1), 1);
        let from_pool = tokio::task::spawn_blocking(|| off_the_runtime(|| 2)).await;
        assert_eq!(from_pool.unwrap(), 2);
    }

    #[tokio::test(flavor = "current_thread")]
    async fn and_on_a_current_thread_runtime_it_simply_runs() {
        assert_eq!(off_the_runtime(|| 3), 3);
    }

    #[test]
    fn and_outside_any_runtime() {
        assert_eq!(off_the_runtime(|| 4), 4);
    }
}
