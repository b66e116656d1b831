//! The embedded simulated vehicle: an ArduCopter-like MAVLink 2 endpoint that heartbeats as a
//! quadrotor and serves the vehicle side of mission, fence and rally upload, download and clear,
//! a few parameters, and (flying) fence breaches, with seeded loss injection, an optional fixed
//! home, message signing and a "freeze" fault.
//!
//! [`Sim::spawn`] starts it on a tokio runtime and returns a [`SimHandle`] with the bound address,
//! a snapshot of its state and a shutdown. The protocol logic is the sans-IO `SimVehicle`; this
//! module only moves its messages over a `mavlink` connection.

mod commands;
mod fence_breach;
#[cfg(test)]
mod fence_flight_tests;
mod fly;
pub mod journal;
mod loss;
mod mission_server;
mod params;
mod personality;
mod store;
mod vehicle;
#[cfg(test)]
pub(crate) mod virtual_link;

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::{AsyncConnectable, MavHeader};
use tokio::sync::watch;
use tokio::task::JoinHandle;

pub use fly::FlyConfig;
pub(crate) use loss::Loss;
pub use loss::LossStats;
pub use mission_server::{MissionServerConfig, MissionStats};
pub use personality::Personality;
pub use store::{home_item, HomePosition, List, MissionStore};
pub(crate) use vehicle::SimVehicle;
pub use vehicle::VehicleConfig;

use super::connection::{open_connection, resolve, Connection};
use super::driver::{spawn_receiver, Incoming};
use super::endpoint::{Endpoint, Transport};
use super::error::LinkError;
use super::signing::SigningKey;
use super::udp::UdpConnection;
use crate::mission::MissionItem;

/// Everything about a simulated vehicle.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Where it listens (`udpin:127.0.0.1:0` picks a free port) or whom it reaches.
    pub listen: Endpoint,
    /// The vehicle itself.
    pub vehicle: VehicleConfig,
    /// Probability of dropping each mission message, in and out (0..=1).
    pub drop_probability: f64,
    /// Seed of the loss RNG.
    pub seed: u64,
    /// Sign everything and ignore unsigned (or wrongly signed) messages.
    pub signing: Option<SigningKey>,
}

impl SimConfig {
    /// A lossless, unsigned vehicle with the default settings on `listen`.
    pub fn new(listen: Endpoint) -> SimConfig {
        SimConfig {
            listen,
            vehicle: VehicleConfig::default(),
            drop_probability: 0.0,
            seed: 0,
            signing: None,
        }
    }
}

/// A copy of the simulated vehicle's state.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimSnapshot {
    /// The stored mission (seq 0 = home).
    pub mission: Vec<MissionItem>,
    /// The stored geofence items, as the vehicle keeps them.
    pub fence: Vec<MissionItem>,
    /// The stored rally points, as the vehicle keeps them.
    pub rally: Vec<MissionItem>,
    /// The parameters (name, value), in index order.
    pub params: Vec<(String, f32)>,
    /// Fence breaches so far (flying sim).
    pub fence_breaches: u16,
    /// Mission protocol counters.
    pub mission_stats: MissionStats,
    /// Messages dropped by the loss injection.
    pub loss: LossStats,
    /// Whether the freeze fault has triggered.
    pub frozen: bool,
    /// Ground-station connections served (TCP) or 1 once a UDP peer was heard.
    pub connections: u64,
    /// What the flying vehicle did, in order (see [`journal`]).
    pub journal: journal::Journal,
}

/// A running simulated vehicle. Dropping it stops the vehicle.
#[derive(Debug)]
pub struct SimHandle {
    address: Option<SocketAddr>,
    listen: Endpoint,
    shared: Arc<Mutex<SimSnapshot>>,
    shutdown: watch::Sender<bool>,
    task: Option<JoinHandle<()>>,
}

impl SimHandle {
    /// The bound address (udpin, tcpin) or the peer's address (udpout, tcpout); `None` on a
    /// serial port.
    pub fn address(&self) -> Option<SocketAddr> {
        self.address
    }

    /// Where the vehicle is: its endpoint with the port it bound (`udpin:127.0.0.1:0` becomes
    /// the port the system picked).
    pub fn endpoint(&self) -> Endpoint {
        match (self.address, self.listen.transport()) {
            (Some(address), Some(transport)) => {
                Endpoint::new(transport, address.ip().to_string(), address.port())
            }
            _ => self.listen.clone(),
        }
    }

    /// The endpoint a ground station on this machine uses to reach the vehicle (`udpout:` for a
    /// `udpin` vehicle, `tcpout:` for `tcpin`, `udpin:`/`tcpin:` on the peer address otherwise).
    /// A wildcard bind address (0.0.0.0, ::) becomes the loopback address. On a serial port,
    /// the vehicle's own endpoint: the ground station opens the other end of the line at the
    /// same baud and flow control.
    pub fn gcs_endpoint(&self) -> Endpoint {
        let (Some(address), Some(transport)) = (self.address, self.listen.transport()) else {
            return self.listen.clone();
        };
        let mut ip = address.ip();
        if ip.is_unspecified() {
            ip = if ip.is_ipv4() {
                std::net::Ipv4Addr::LOCALHOST.into()
            } else {
                std::net::Ipv6Addr::LOCALHOST.into()
            };
        }
        let transport = match transport {
            Transport::UdpIn => Transport::UdpOut,
            Transport::TcpIn => Transport::TcpOut,
            Transport::UdpOut => Transport::UdpIn,
            Transport::TcpOut => Transport::TcpIn,
        };
        Endpoint::new(transport, ip.to_string(), address.port())
    }

    /// The vehicle's state now.
    pub fn snapshot(&self) -> SimSnapshot {
        self.shared.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Stops the vehicle and waits for it.
    pub async fn shutdown(mut self) -> SimSnapshot {
        let _ = self.shutdown.send(true);
        if let Some(task) = self.task.take() {
            let _ = task.await;
        }
        self.snapshot()
    }

    /// Stops the vehicle at once, without a goodbye (a vehicle losing power).
    pub fn kill(&mut self) {
        if let Some(task) = self.task.take() {
            task.abort();
        }
    }
}

impl Drop for SimHandle {
    fn drop(&mut self) {
        self.kill();
    }
}

/// The simulated vehicle's entry point.
#[derive(Debug)]
pub struct Sim;

struct Runner {
    vehicle: SimVehicle,
    loss: Loss,
    shared: Arc<Mutex<SimSnapshot>>,
    published_generation: Option<u64>,
    published_param_sets: Option<u64>,
    connections: u64,
    header: MavHeader,
}

enum Ended {
    Shutdown,
    Closed,
}

impl Runner {
    fn publish(&mut self) {
        let Ok(mut s) = self.shared.lock() else {
            return;
        };
        let generation = self.vehicle.store().generation();
        if self.published_generation != Some(generation) {
            s.mission = self.vehicle.store().items().to_vec();
            s.fence = self.vehicle.store().list(List::Fence).to_vec();
            s.rally = self.vehicle.store().list(List::Rally).to_vec();
            self.published_generation = Some(generation);
        }
        if s.params.len() != self.vehicle.params().all().len()
            || self.published_param_sets != Some(self.vehicle.params().sets())
        {
            s.params = self
                .vehicle
                .params()
                .all()
                .iter()
                .map(|p| (p.name.to_string(), p.value))
                .collect();
            self.published_param_sets = Some(self.vehicle.params().sets());
        }
        s.fence_breaches = self.vehicle.fence_breaches();
        s.mission_stats = self.vehicle.mission_stats();
        s.loss = self.loss.stats();
        s.frozen = self.vehicle.is_frozen();
        s.connections = self.connections;
        if s.journal.total() != self.vehicle.journal().total() {
            s.journal = self.vehicle.journal().clone();
        }
    }

    async fn transmit(&mut self, conn: &Connection) {
        while let Some(msg) = self.vehicle.poll_transmit() {
            if self.loss.drop_outgoing(&msg) {
                continue;
            }
            if let Err(e) = conn.send(&self.header, &msg).await {
                tracing::debug!(error = %e, "sim: send failed");
            }
        }
    }

    /// Serves one connection until it closes or the shutdown comes.
    async fn serve(&mut self, conn: Connection, shutdown: &mut watch::Receiver<bool>) -> Ended {
        let conn = Arc::new(conn);
        let closed = Arc::new(Mutex::new(None));
        let (mut rx, receiver): (tokio::sync::mpsc::Receiver<Incoming>, _) =
            spawn_receiver(conn.clone(), closed, Arc::default());
        let ended = loop {
            self.vehicle.tick(Instant::now());
            self.transmit(&conn).await;
            self.publish();
            let deadline = self.vehicle.deadline();
            let sleep = async move {
                match deadline {
                    Some(d) => tokio::time::sleep_until(tokio::time::Instant::from_std(d)).await,
                    None => std::future::pending().await,
                }
            };
            tokio::select! {
                r = rx.recv() => match r {
                    Some(Incoming::Message(from, msg)) => {
                        if !self.loss.drop_incoming(&msg) {
                            if self.connections == 0 {
                                self.connections = 1;
                            }
                            self.vehicle.handle(&from, &msg, Instant::now());
                        }
                    }
                    Some(Incoming::Item(from, item)) => {
                        if !self.loss.drop_incoming_item() {
                            self.vehicle.handle_item(&from, &item, Instant::now());
                        }
                    }
                    None => break Ended::Closed,
                },
                () = sleep => {}
                _ = shutdown.changed() => break Ended::Shutdown,
            }
        };
        receiver.abort();
        self.publish();
        ended
    }
}

impl Sim {
    /// Starts a simulated vehicle on the current tokio runtime.
    pub async fn spawn(cfg: SimConfig) -> Result<SimHandle, LinkError> {
        let shared = Arc::new(Mutex::new(SimSnapshot::default()));
        let (shutdown_tx, mut shutdown_rx) = watch::channel(false);
        let mut runner = Runner {
            vehicle: SimVehicle::new(cfg.vehicle, Instant::now()),
            loss: Loss::new(cfg.drop_probability, cfg.seed),
            shared: shared.clone(),
            published_generation: None,
            published_param_sets: None,
            connections: 0,
            header: MavHeader {
                system_id: u32::from(cfg.vehicle.system),
                component_id: cfg.vehicle.component,
                sequence: 0,
            },
        };
        runner.publish();
        let open_err = |source: std::io::Error| LinkError::Open {
            endpoint: cfg.listen.clone(),
            source,
        };
        let signing = cfg.signing.clone();
        // The network endpoint to bind or reach; `None` for a serial port (opened like an
        // outgoing link: one peer, on the other end of the line).
        let net = match &cfg.listen {
            Endpoint::Net(net) => Some(net.clone()),
            Endpoint::Serial(_) => None,
        };
        let host_port = net.as_ref().map(|n| n.host_port()).unwrap_or_default();
        let (address, task) = match net.as_ref().map(|n| n.transport) {
            Some(Transport::UdpIn) => {
                let socket = std::net::UdpSocket::bind(&host_port).map_err(open_err)?;
                let udp = UdpConnection::listen(socket, signing.as_ref()).map_err(open_err)?;
                let address = udp.local_addr().map_err(open_err)?;
                let conn = Connection::Udp(udp);
                let task = tokio::spawn(async move {
                    runner.serve(conn, &mut shutdown_rx).await;
                });
                (Some(address), task)
            }
            Some(Transport::TcpIn) => {
                let listener = tokio::net::TcpListener::bind(&host_port)
                    .await
                    .map_err(open_err)?;
                let address = listener.local_addr().map_err(open_err)?;
                let task = tokio::spawn(async move {
                    loop {
                        let stream = tokio::select! {
                            r = listener.accept() => match r {
                                Ok((stream, peer)) => {
                                    tracing::info!(%peer, "sim: ground station connected");
                                    stream
                                }
                                Err(e) => {
                                    tracing::warn!(error = %e, "sim: accept failed");
                                    continue;
                                }
                            },
                            _ = shutdown_rx.changed() => break,
                        };
                        let conn = match stream.into_std().and_then(mavlink::TcpConfig::from_stream)
                        {
                            Ok(tcp) => tcp.connect_async::<MavMessage>().await,
                            Err(e) => Err(e),
                        };
                        let conn = match conn {
                            Ok(c) => Connection::tcp(c, signing.as_ref()),
                            Err(e) => {
                                tracing::warn!(error = %e, "sim: cannot use the connection");
                                continue;
                            }
                        };
                        runner.connections += 1;
                        if let Ended::Shutdown = runner.serve(conn, &mut shutdown_rx).await {
                            break;
                        }
                        tracing::info!("sim: ground station disconnected");
                    }
                });
                (Some(address), task)
            }
            Some(Transport::UdpOut | Transport::TcpOut) | None => {
                let address = match &net {
                    Some(net) => Some(resolve(net).await.map_err(open_err)?),
                    None => None,
                };
                let conn = open_connection(
                    &cfg.listen,
                    signing.as_ref(),
                    std::time::Duration::from_secs(10),
                )
                .await?;
                let task = tokio::spawn(async move {
                    runner.connections = 1;
                    runner.serve(conn, &mut shutdown_rx).await;
                });
                (address, task)
            }
        };
        tracing::info!(
            endpoint = %cfg.listen,
            ?address,
            drop = cfg.drop_probability,
            signed = cfg.signing.is_some(),
            "simulated vehicle running"
        );
        Ok(SimHandle {
            address,
            listen: cfg.listen,
            shared,
            shutdown: shutdown_tx,
            task: Some(task),
        })
    }
}
