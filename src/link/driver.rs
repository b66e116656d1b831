//! The tokio driver: opens a MAVLink 2 connection ([`super::connection`]), sends our heartbeat at
//! 1 Hz, finds the vehicle from its heartbeat and runs the sans-IO transfer machines over the link.
//!
//! A receive task owns the reading half of the connection and forwards every decoded message
//! into a channel, so the transfer loop can wait on "a message or the machine's deadline" without
//! cancelling a read half-way through a frame.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use mavlink::error::MessageReadError;
use mavlink::{MAVLinkMessageRaw, MavHeader, Message};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::connection::{open_connection, Connection};
use super::convert::{decode_raw_item, RawItem};
use super::endpoint::Endpoint;
use super::error::LinkError;
use super::machine::{Input, Machine, Peers, Progress};
use super::signing::SigningKey;
use super::vehicle::{Identity, Vehicle, VehicleSelect, AUTOPILOT_COMPONENT};

/// How a [`Link`] presents itself.
#[derive(Debug, Clone)]
pub struct LinkConfig {
    /// Our system and component ids.
    pub identity: Identity,
    /// Sign outgoing messages and accept only signed ones.
    pub signing: Option<SigningKey>,
    /// Our heartbeat period (1 s: ArduPilot and PX4 expect a ground station heartbeat at 1 Hz).
    pub heartbeat_period: Duration,
    /// How long to wait for a TCP connection to be established.
    pub connect_timeout: Duration,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            identity: Identity::default(),
            signing: None,
            heartbeat_period: Duration::from_secs(1),
            connect_timeout: Duration::from_secs(10),
        }
    }
}

/// A message as received: the sender's header and the message.
type Received = (MavHeader, MavMessage);

/// Answers to messages the vehicle sends on its own (e.g. TERRAIN_REQUEST → TERRAIN_DATA, see
/// [`super::terrain_server`]): called for every received message, its answers are sent at once.
type Responder = Box<dyn FnMut(&MavMessage) -> Vec<MavMessage> + Send + Sync>;

/// An open MAVLink 2 link to a vehicle.
pub struct Link {
    endpoint: Endpoint,
    responder: Option<Responder>,
    conn: Arc<Connection>,
    rx: mpsc::Receiver<Incoming>,
    identity: Identity,
    signed: bool,
    closed_reason: Arc<Mutex<Option<String>>>,
    /// A signed frame was heard (the vehicle signs, whether we do or not).
    peer_signs: Arc<AtomicBool>,
    tasks: Vec<JoinHandle<()>>,
    /// The vehicle picked (system, component), once one is.
    vehicle: Option<(u8, u8)>,
    /// Other autopilots warned about (at most [`MAX_WARNED`]).
    warned: Vec<(u32, u8)>,
}

/// How many other autopilots are warned about, each once: a bound on what a crowded (or
/// hostile) link can make us remember.
const MAX_WARNED: usize = 16;

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("endpoint", &self.endpoint)
            .field("identity", &self.identity)
            .field("signed", &self.signed)
            .finish()
    }
}

/// What the receive task forwards: a message of the dialect, or a mission item the dialect
/// cannot represent (an unknown command or frame), decoded from its raw fields.
// Almost everything is a `Message`: boxing it would cost an allocation per message received.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub(crate) enum Incoming {
    /// A message, with the header of its sender.
    Message(MavHeader, MavMessage),
    /// A MISSION_ITEM_INT or MISSION_ITEM the `mavlink` crate refused to parse.
    Item(MavHeader, RawItem),
}

/// Decodes one raw frame: the message, or an item with numbers outside the dialect; `None` for
/// anything else the dialect cannot parse.
fn decode(raw: &MAVLinkMessageRaw) -> Option<Incoming> {
    let header = MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    let version = match raw {
        MAVLinkMessageRaw::V1(_) => mavlink::MavlinkVersion::V1,
        MAVLinkMessageRaw::V2(_) => mavlink::MavlinkVersion::V2,
    };
    match MavMessage::parse(version, raw.message_id(), raw.payload()) {
        Ok(msg) => Some(Incoming::Message(header, msg)),
        Err(e) => match decode_raw_item(raw.message_id(), raw.payload()) {
            Some(item) => Some(Incoming::Item(header, item)),
            None => {
                tracing::trace!(error = %e, id = raw.message_id(), "skipping a message we cannot decode");
                None
            }
        },
    }
}

/// Spawns the task that reads `conn` into a channel. Messages outside the dialect are skipped,
/// except mission items, which are decoded from their raw fields ([`Incoming::Item`]); an I/O
/// error or end of stream ends the task and is recorded.
pub(crate) fn spawn_receiver(
    conn: Arc<Connection>,
    closed_reason: Arc<Mutex<Option<String>>>,
    heard_signed: Arc<AtomicBool>,
) -> (mpsc::Receiver<Incoming>, JoinHandle<()>) {
    let (tx, rx) = mpsc::channel(4096);
    let task = tokio::spawn(async move {
        loop {
            match conn.recv_raw().await {
                Ok(raw) => {
                    if let MAVLinkMessageRaw::V2(v2) = &raw {
                        if v2.incompatibility_flags() & mavlink::consts::v2::IFLAG_SIGNED != 0 {
                            heard_signed.store(true, Ordering::Relaxed);
                        }
                    }
                    let Some(incoming) = decode(&raw) else {
                        continue;
                    };
                    if tx.send(incoming).await.is_err() {
                        break;
                    }
                }
                Err(MessageReadError::Io(e)) => {
                    if let Ok(mut reason) = closed_reason.lock() {
                        *reason = Some(if e.kind() == std::io::ErrorKind::UnexpectedEof {
                            "the peer closed the connection".to_string()
                        } else {
                            e.to_string()
                        });
                    }
                    break;
                }
                Err(MessageReadError::Parse(e)) => {
                    tracing::trace!(error = %e, "skipping a message we cannot decode");
                }
            }
        }
    });
    (rx, task)
}

/// A ground station's HEARTBEAT.
fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

impl Link {
    /// Opens the endpoint and starts our heartbeat. Over `udpin` the peer is unknown until its
    /// first packet arrives, so our heartbeats start reaching it only then.
    pub async fn connect(endpoint: &Endpoint, cfg: LinkConfig) -> Result<Link, LinkError> {
        let conn =
            Arc::new(open_connection(endpoint, cfg.signing.as_ref(), cfg.connect_timeout).await?);
        let closed_reason = Arc::new(Mutex::new(None));
        let peer_signs = Arc::new(AtomicBool::new(false));
        let (rx, receiver) =
            spawn_receiver(conn.clone(), closed_reason.clone(), peer_signs.clone());
        let header = MavHeader {
            system_id: u32::from(cfg.identity.system),
            component_id: cfg.identity.component,
            sequence: 0,
        };
        let hb_conn = conn.clone();
        let period = cfg.heartbeat_period;
        let heartbeat = tokio::spawn(async move {
            let mut tick = tokio::time::interval(period);
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                tick.tick().await;
                if let Err(e) = hb_conn.send(&header, &gcs_heartbeat()).await {
                    tracing::debug!(error = %e, "heartbeat not sent");
                }
            }
        });
        tracing::info!(%endpoint, signed = cfg.signing.is_some(), "link open");
        Ok(Link {
            endpoint: endpoint.clone(),
            responder: None,
            conn,
            rx,
            identity: cfg.identity,
            signed: cfg.signing.is_some(),
            closed_reason,
            peer_signs,
            tasks: vec![receiver, heartbeat],
            vehicle: None,
            warned: Vec::new(),
        })
    }

    /// The endpoint this link was opened on.
    pub fn endpoint(&self) -> &Endpoint {
        &self.endpoint
    }

    /// Whether we sign our messages.
    pub(crate) fn is_signed(&self) -> bool {
        self.signed
    }

    /// Whether signing is in use on this link: we sign, or a signed frame was heard (a vehicle
    /// that signs ignores what we send unsigned or with another key). Only then do errors
    /// that look like silence suggest checking the key.
    pub(crate) fn signing_in_use(&self) -> bool {
        self.signed || self.peer_signs.load(Ordering::Relaxed)
    }

    /// The peers of a transfer with `vehicle`.
    pub fn peers(&self, vehicle: &Vehicle) -> Peers {
        Peers {
            own_system: self.identity.system,
            own_component: self.identity.component,
            target_system: vehicle.system,
            target_component: vehicle.component,
        }
    }

    fn closed(&self) -> LinkError {
        let reason = self
            .closed_reason
            .lock()
            .ok()
            .and_then(|r| r.clone())
            .unwrap_or_else(|| "the receive task ended".to_string());
        LinkError::Closed {
            endpoint: self.endpoint.clone(),
            reason,
        }
    }

    /// Sends one message with our identity.
    pub async fn send(&self, msg: &MavMessage) -> Result<(), LinkError> {
        let header = MavHeader {
            system_id: u32::from(self.identity.system),
            component_id: self.identity.component,
            sequence: 0,
        };
        self.conn
            .send(&header, msg)
            .await
            .map(|_| ())
            .map_err(|e| LinkError::Send {
                endpoint: self.endpoint.clone(),
                reason: e.to_string(),
            })
    }

    /// Answers the vehicle's own requests with `responder` from now on (`None` stops), during
    /// transfers too.
    pub fn set_responder(&mut self, responder: Option<Responder>) {
        self.responder = responder;
    }

    /// The next message, or `None` at `deadline` (mission items outside the dialect are
    /// skipped here; transfers see them). The responder's answers to it are sent first.
    pub async fn recv_until(&mut self, deadline: Instant) -> Result<Option<Received>, LinkError> {
        loop {
            match self.recv_incoming_until(deadline).await? {
                Some(Incoming::Message(header, msg)) => return Ok(Some((header, msg))),
                Some(Incoming::Item(..)) => continue,
                None => return Ok(None),
            }
        }
    }

    async fn recv_incoming_until(
        &mut self,
        deadline: Instant,
    ) -> Result<Option<Incoming>, LinkError> {
        let sleep = tokio::time::sleep_until(tokio::time::Instant::from_std(deadline));
        let incoming = tokio::select! {
            r = self.rx.recv() => match r {
                Some(incoming) => incoming,
                None => return Err(self.closed()),
            },
            () = sleep => return Ok(None),
        };
        if let Incoming::Message(header, MavMessage::HEARTBEAT(hb)) = &incoming {
            self.note_heartbeat(header, hb);
        }
        let answers = match (self.responder.as_mut(), &incoming) {
            (Some(responder), Incoming::Message(_, msg)) => responder(msg),
            _ => Vec::new(),
        };
        for answer in answers {
            self.send(&answer).await?;
        }
        Ok(Some(incoming))
    }

    /// Warns, once per autopilot, when another autopilot than the vehicle picked heartbeats on
    /// the link: our messages go to the one picked, but a user who meant the other should know.
    fn note_heartbeat(&mut self, header: &MavHeader, hb: &HEARTBEAT_DATA) {
        let Some((system, component)) = self.vehicle else {
            return;
        };
        let key = (header.system_id, header.component_id);
        if key == (u32::from(system), component)
            || header.component_id != AUTOPILOT_COMPONENT
            || self.warned.contains(&key)
            || self.warned.len() >= MAX_WARNED
        {
            return;
        }
        let Ok(other_system) = u8::try_from(header.system_id) else {
            return;
        };
        let Some(other) = Vehicle::from_heartbeat(other_system, header.component_id, hb) else {
            return;
        };
        self.warned.push(key);
        tracing::warn!(
            "a second autopilot is on {}: {}; talking to system {system} component {component} \
             (--target-system and --target-component pick another)",
            self.endpoint,
            other.describe()
        );
    }

    /// Waits for an autopilot's heartbeat (the first one, or system `select`'s).
    pub async fn wait_for_vehicle(
        &mut self,
        select: VehicleSelect,
        timeout: Duration,
    ) -> Result<Vehicle, LinkError> {
        let deadline = Instant::now() + timeout;
        let mut others = 0;
        while let Some((header, msg)) = self.recv_until(deadline).await? {
            let MavMessage::HEARTBEAT(hb) = &msg else {
                continue;
            };
            let (Ok(system), component) = (u8::try_from(header.system_id), header.component_id)
            else {
                others += 1;
                continue;
            };
            match select.pick(self.identity.system, system, component, hb) {
                Some(vehicle) => {
                    tracing::info!(vehicle = %vehicle.describe(), "vehicle found");
                    self.vehicle = Some((vehicle.system, vehicle.component));
                    return Ok(vehicle);
                }
                None => others += 1,
            }
        }
        Err(LinkError::NoHeartbeat {
            endpoint: self.endpoint.clone(),
            waited: timeout,
            target_system: select.system(),
            signed: self.signing_in_use(),
            other_heartbeats: others,
        })
    }

    /// Runs a transfer machine to its end. `observe` sees the progress after every event.
    pub(crate) async fn run<M: Machine>(
        &mut self,
        mut machine: M,
        observe: &mut (dyn FnMut(Progress) + Send),
    ) -> Result<M::Output, LinkError> {
        self.run_with(&mut machine, &mut |m: &M| observe(m.progress()))
            .await
    }

    /// Runs a transfer machine to its end; `observe` sees the machine after every event (for
    /// machines with more to say than their [`Progress`]).
    pub(crate) async fn run_with<M: Machine>(
        &mut self,
        machine: &mut M,
        observe: &mut (dyn FnMut(&M) + Send),
    ) -> Result<M::Output, LinkError> {
        loop {
            while let Some(msg) = machine.poll_transmit() {
                self.send(&msg).await?;
            }
            if let Some(outcome) = machine.poll_outcome() {
                observe(machine);
                return outcome.map_err(|error| LinkError::Transfer {
                    error,
                    signed: self.signing_in_use(),
                });
            }
            // A finished machine always has an outcome; a running one always has a deadline.
            let deadline = machine
                .deadline()
                .unwrap_or_else(|| Instant::now() + Duration::from_millis(100));
            match self.recv_incoming_until(deadline).await? {
                Some(incoming) => {
                    let now = Instant::now();
                    match &incoming {
                        Incoming::Message(header, msg) => {
                            machine.handle(Input::Message(header, msg), now)
                        }
                        Incoming::Item(header, item) => {
                            machine.handle(Input::Item(header, item), now)
                        }
                    }
                    // A busy link must not starve the machine's timers.
                    if machine.deadline().is_some_and(|d| now >= d) {
                        machine.handle(Input::Tick, now);
                    }
                }
                None => machine.handle(Input::Tick, Instant::now()),
            }
            observe(machine);
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        for task in &self.tasks {
            task.abort();
        }
    }
}
