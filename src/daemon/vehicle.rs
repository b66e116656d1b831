//! One task per vehicle owns its MAVLink link: heartbeats both ways, link state (lost after the
//! heartbeat timeout, reconnecting), flight progress from MISSION_CURRENT, MISSION_ITEM_REACHED
//! and GLOBAL_POSITION_INT, and the commands other tasks send it over a channel ([`VehicleCommand`]):
//! an upload (one at a time: the channel is the vehicle's queue) or a mission start.
//!
//! Terrain answers: once a mission is uploaded and verified, the task answers the vehicle's
//! TERRAIN_REQUESTs from that mission's terrain grid (`crate::link::terrain_server`, sub-blocks off
//! the grid left unanswered) on this link and on every reopened one, until another mission is
//! verified: ArduPilot without terrain of its own asks the ground station, and it asks on a link
//! only once that link has asked for data streams, which the task does on every link it opens
//! (REQUEST_DATA_STREAM, as MAVProxy and QGroundControl do).
//!
//! The interlock: an upload to a vehicle whose last heartbeat says armed is refused here, right
//! before the transfer, with [`UploadResult::Armed`] (the job then waits, `held`), unless the
//! mission says `in_flight: replace`; then the mission goes up by the in-flight sequence
//! (`crate::link::inflight`: GUIDED, upload, readback, current item, AUTO), never while the
//! vehicle flies AUTO.
//!
//! Everything else reads the shared [`VehicleStatus`]. Each vehicle task is an ordinary task of
//! the daemon's runtime, tracked by its `TaskTracker` (so that shutdown waits for it): it only
//! awaits its link, the channel and the token; the one piece of CPU work it does (an in-flight
//! re-plan's planner) runs off the async workers, so a busy link never delays the API or another
//! vehicle.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavCmd, MavMessage, MavMissionResult, MavMissionType, MavResult, COMMAND_LONG_DATA,
    MISSION_ACK_DATA,
};
use serde::Serialize;
use tokio::sync::{mpsc, oneshot};
use tokio_util::sync::CancellationToken;

use crate::link::fence_upload::{upload_fence_and_rally, FenceToUpload, FenceUploadReport};
use crate::link::ops::{self, Phase, UploadOptions, UploadReport};
use crate::link::preflight;
use crate::link::terrain_server::{self, OffGrid};
use crate::link::{
    Endpoint, FlightState, Link, LinkConfig, Progress, SigningKey, Transport, Vehicle,
};
use crate::mission::replan::ReplanRequest;
use crate::mission::{InFlight, MissionItem};
use crate::terrain::Grid;

use super::error::VehicleError;
use super::replan::{FlownMission, ReplanResult, StepObserver};

/// How long an upload waits for the vehicle's first heartbeat before failing.
const CONNECT_WAIT: Duration = Duration::from_secs(10);
/// COMMAND_LONGs of a MISSION_START (confirmation 0, 1, 2) before it gives up.
const START_TRIES: u8 = 3;
/// Items reached kept in the status (the most recent ones).
const REACHED_KEPT: usize = 256;

/// Called with the transfer's progress.
type Observer = Box<dyn FnMut(Phase, Progress) + Send>;

/// How an upload ended.
#[derive(Debug)]
pub(crate) enum UploadResult {
    /// Uploaded and verified, with the fence and rally points when the mission has them, and
    /// what the autopilot's parameters say it will fly other than planned (preflight warnings).
    Verified(
        Box<UploadReport>,
        Option<Box<FenceUploadReport>>,
        Vec<String>,
    ),
    /// It failed (the reason).
    Failed(VehicleError),
    /// The daemon's shutdown cancelled it (OPERATION_CANCELLED was sent).
    Cancelled,
    /// Not started: the vehicle is armed and the mission does not say `in_flight: replace`.
    Armed(FlightState),
}

/// The daemon's last gate before a transfer, on the freshest heartbeat: a disarmed vehicle gets
/// an ordinary upload (`Ok(None)`); an armed one is refused (`Err`, the answer to send) unless
/// the mission says `in_flight: replace` and the in-flight sequence applies to it
/// (`Ok(Some(hold))`: never an item written while it flies AUTO).
fn armed_gate(
    flight: &FlightState,
    in_flight: InFlight,
) -> Result<Option<crate::link::inflight::Hold>, UploadResult> {
    if !flight.armed {
        return Ok(None);
    }
    if in_flight == InFlight::Hold {
        return Err(UploadResult::Armed(*flight));
    }
    crate::link::inflight::preconditions(flight)
        .map_err(|e| UploadResult::Failed(VehicleError::InFlightRefused(e)))
}

/// A mission to upload and verify.
pub(crate) struct Upload {
    /// The job, for logs.
    pub(crate) job: String,
    /// The items, seq 0 = home.
    pub(crate) items: Vec<MissionItem>,
    /// Whether an armed vehicle's mission may be replaced.
    pub(crate) in_flight: InFlight,
    /// The mission's terrain: once verified, the vehicle's TERRAIN_REQUESTs are answered from it
    /// (`None`: no terrain answers after this mission).
    pub(crate) terrain: Option<Arc<Grid>>,
    /// The mission's fence and rally points, uploaded and verified after it.
    pub(crate) fence: Option<FenceToUpload>,
    /// The mission as a re-plan would start from it, once verified.
    pub(crate) flown: Option<Box<FlownMission>>,
    /// Progress.
    pub(crate) observe: Observer,
}

/// What other tasks ask a vehicle task.
pub(crate) enum VehicleCommand {
    /// Upload and verify a mission.
    Upload {
        /// What to upload.
        upload: Upload,
        /// The result.
        reply: oneshot::Sender<UploadResult>,
    },
    /// Re-plan the mission the vehicle flies (the last one verified here), in flight.
    Replan {
        /// The job, for logs.
        job: String,
        /// New zones and/or goal.
        request: Box<ReplanRequest>,
        /// Steps as they are done.
        observe: StepObserver,
        /// The result.
        reply: oneshot::Sender<ReplanResult>,
    },
    /// Send MAV_CMD_MISSION_START.
    Start {
        /// The vehicle's answer, or why there was none.
        reply: oneshot::Sender<Result<&'static str, VehicleError>>,
    },
}

impl std::fmt::Debug for VehicleCommand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VehicleCommand::Upload { upload, .. } => f
                .debug_struct("Upload")
                .field("job", &upload.job)
                .field("items", &upload.items.len())
                .finish(),
            VehicleCommand::Replan { job, .. } => {
                f.debug_struct("Replan").field("job", job).finish()
            }
            VehicleCommand::Start { .. } => f.write_str("Start"),
        }
    }
}

/// The state of a vehicle's link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum LinkState {
    /// Opening the link, or no heartbeat yet.
    Connecting,
    /// Heartbeats arrive.
    Connected,
    /// No heartbeat within the timeout.
    Lost,
}

/// A position report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(crate) struct PositionReport {
    /// Latitude, degrees.
    pub(crate) lat_deg: f64,
    /// Longitude, degrees.
    pub(crate) lon_deg: f64,
    /// Altitude, metres AMSL.
    pub(crate) alt_m: f64,
    /// Altitude above home, metres.
    relative_alt_m: f64,
}

/// What is known about a vehicle.
#[derive(Debug, Clone)]
pub(crate) struct VehicleStatus {
    /// Its configured name.
    pub(crate) name: String,
    /// Its endpoint.
    pub(crate) endpoint: String,
    /// The link.
    pub(crate) link: LinkState,
    /// Why the link is not up, when it is not.
    link_error: Option<String>,
    /// The autopilot, from its heartbeat.
    pub(crate) vehicle: Option<Vehicle>,
    /// The last heartbeat's arrival.
    last_heartbeat: Option<Instant>,
    /// The last position.
    pub(crate) position: Option<PositionReport>,
    /// MISSION_CURRENT's seq.
    current_item: Option<u16>,
    /// MISSION_CURRENT's total (items after home).
    mission_total: Option<u16>,
    /// MISSION_ITEM_REACHED seqs since the last start through the daemon, oldest first (the
    /// last 256).
    items_reached: Vec<u16>,
    /// The job whose transfer runs now.
    transfer_job: Option<String>,
    /// The terrain the vehicle's TERRAIN_REQUESTs are answered from (the last verified mission's).
    pub(crate) terrain: Option<String>,
    /// TERRAIN_DATA messages sent from it.
    terrain_data_sent: Arc<AtomicU64>,
}

/// [`VehicleStatus`] as `GET /vehicles` shows it.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct VehicleView {
    /// Name.
    pub(crate) name: String,
    /// Endpoint.
    pub(crate) endpoint: String,
    /// Link state.
    pub(crate) link: LinkState,
    /// Why the link is down.
    link_error: Option<String>,
    /// The autopilot, in words.
    pub(crate) autopilot: Option<String>,
    /// Whether the last heartbeat said armed (`MAV_MODE_FLAG_SAFETY_ARMED`).
    armed: Option<bool>,
    /// The flight mode of the last heartbeat ("AUTO", "STABILIZE", "AUTO.MISSION").
    mode: Option<String>,
    /// Whether that mode flies the mission (ArduPilot AUTO, PX4 AUTO.MISSION).
    pub(crate) in_auto: Option<bool>,
    /// Seconds since the last heartbeat.
    last_heartbeat_s_ago: Option<f64>,
    /// The last position.
    pub(crate) position: Option<PositionReport>,
    /// The item being flown.
    current_item: Option<u16>,
    /// Items in the mission after home, as the vehicle reports.
    mission_total: Option<u16>,
    /// Items reached, oldest first.
    items_reached: Vec<u16>,
    /// The job transferring now.
    transfer_job: Option<String>,
    /// The terrain TERRAIN_REQUESTs are answered from: the last uploaded and verified mission's.
    terrain_answers_from: Option<String>,
    /// TERRAIN_DATA messages sent to the vehicle from it (since the daemon started).
    terrain_data_sent: u64,
}

impl VehicleStatus {
    fn new(name: &str, endpoint: &Endpoint) -> VehicleStatus {
        VehicleStatus {
            name: name.to_string(),
            endpoint: endpoint.to_string(),
            link: LinkState::Connecting,
            link_error: None,
            vehicle: None,
            last_heartbeat: None,
            position: None,
            current_item: None,
            mission_total: None,
            items_reached: Vec::new(),
            transfer_job: None,
            terrain: None,
            terrain_data_sent: Arc::new(AtomicU64::new(0)),
        }
    }

    /// The view for the API.
    pub(crate) fn view(&self) -> VehicleView {
        VehicleView {
            name: self.name.clone(),
            endpoint: self.endpoint.clone(),
            link: self.link,
            link_error: self.link_error.clone(),
            autopilot: self.vehicle.map(|v| v.describe()),
            armed: self.vehicle.map(|v| v.flight.armed),
            mode: self.vehicle.map(|v| v.flight.mode()),
            in_auto: self.vehicle.map(|v| v.flight.in_auto()),
            last_heartbeat_s_ago: self.last_heartbeat.map(|t| t.elapsed().as_secs_f64()),
            position: self.position,
            current_item: self.current_item,
            mission_total: self.mission_total,
            items_reached: self.items_reached.clone(),
            transfer_job: self.transfer_job.clone(),
            terrain_answers_from: self.terrain.clone(),
            terrain_data_sent: self.terrain_data_sent.load(Ordering::Relaxed),
        }
    }
}

/// A vehicle as the rest of the daemon holds it: its status and its command channel.
#[derive(Debug, Clone)]
pub(crate) struct VehicleHandle {
    /// The status.
    pub(crate) status: Arc<Mutex<VehicleStatus>>,
    /// Commands to its task.
    pub(crate) commands: mpsc::Sender<VehicleCommand>,
}

impl VehicleHandle {
    /// Queues `cmd` for the vehicle's task; `false` when the task has stopped or `shutdown` came
    /// first (the command was not queued).
    pub(crate) async fn send(&self, cmd: VehicleCommand, shutdown: &CancellationToken) -> bool {
        tokio::select! {
            r = self.commands.send(cmd) => r.is_ok(),
            () = shutdown.cancelled() => false,
        }
    }

    /// A copy of the status.
    pub(crate) fn view(&self) -> Option<VehicleView> {
        self.status.lock().ok().map(|s| s.view())
    }
}

/// What a vehicle task needs.
#[derive(Debug, Clone)]
pub(crate) struct VehicleSettings {
    /// Configured name.
    pub(crate) name: String,
    /// Endpoint.
    pub(crate) endpoint: Endpoint,
    /// The autopilot's system id.
    pub(crate) target_system: u8,
    /// Signing key.
    pub(crate) signing: Option<SigningKey>,
    /// Lost after this long without a heartbeat.
    pub(crate) heartbeat_timeout: Duration,
    /// How an in-flight re-plan over this link models the vehicle's stop.
    pub(crate) stop: crate::mission::replan::StopModel,
}

struct Task {
    s: VehicleSettings,
    status: Arc<Mutex<VehicleStatus>>,
    shutdown: CancellationToken,
    /// The terrain the vehicle's requests are answered from (set on every link opened).
    terrain: Mutex<Option<Arc<Grid>>>,
    /// The last mission verified on the vehicle by this daemon: what a re-plan starts from.
    flown: Mutex<Option<FlownMission>>,
}

fn set(status: &Mutex<VehicleStatus>, f: impl FnOnce(&mut VehicleStatus)) {
    if let Ok(mut s) = status.lock() {
        f(&mut s);
    }
}

/// Starts a vehicle's task; it ends on `shutdown` (cancelling a transfer in flight) or when every
/// command sender is gone.
pub(crate) fn spawn(
    s: VehicleSettings,
    shutdown: CancellationToken,
    tracker: &tokio_util::task::TaskTracker,
) -> VehicleHandle {
    let status = Arc::new(Mutex::new(VehicleStatus::new(&s.name, &s.endpoint)));
    // A bounded queue: a flood of jobs waits in the job tasks, not here.
    let (tx, rx) = mpsc::channel(64);
    let task = Task {
        s,
        status: status.clone(),
        shutdown,
        terrain: Mutex::new(None),
        flown: Mutex::new(None),
    };
    // One task owns the vehicle's link; the rest of the daemon talks to it through the channel,
    // the status and the token.
    tracker.spawn(task.run(rx));
    VehicleHandle {
        status,
        commands: tx,
    }
}

impl Task {
    async fn run(self, mut rx: mpsc::Receiver<VehicleCommand>) {
        let name = self.s.name.clone();
        let mut backoff = Duration::from_millis(500);
        loop {
            if self.shutdown.is_cancelled() {
                break;
            }
            let cfg = LinkConfig {
                signing: self.s.signing.clone(),
                connect_timeout: Duration::from_secs(5),
                ..LinkConfig::default()
            };
            let opened = tokio::select! {
                r = Link::connect(&self.s.endpoint, cfg) => r,
                () = self.shutdown.cancelled() => break,
            };
            match opened {
                Ok(mut link) => {
                    backoff = Duration::from_millis(500);
                    self.answer_terrain(&mut link);
                    set(&self.status, |st| {
                        st.link = LinkState::Connecting;
                        st.link_error = None;
                    });
                    match self.serve(&mut link, &mut rx).await {
                        Served::Stop => break,
                        Served::Reconnect(why) => {
                            tracing::warn!(vehicle = %name, reason = %why, "link down; reconnecting");
                            set(&self.status, |st| {
                                st.link = LinkState::Lost;
                                st.link_error = Some(why);
                            });
                        }
                    }
                }
                Err(e) => {
                    tracing::warn!(vehicle = %name, error = %e, "cannot open the link; retrying");
                    set(&self.status, |st| {
                        st.link = LinkState::Lost;
                        st.link_error = Some(e.to_string());
                    });
                }
            }
            // Commands that arrive while the link is down are answered, not left waiting.
            while let Ok(cmd) = rx.try_recv() {
                refuse(cmd, VehicleError::LinkDown);
            }
            tokio::select! {
                () = tokio::time::sleep(backoff) => {}
                () = self.shutdown.cancelled() => break,
            }
            backoff = (backoff * 2).min(Duration::from_secs(5));
        }
        // Answer whatever is still queued: the job tasks mark those jobs cancelled.
        rx.close();
        while let Ok(cmd) = rx.try_recv() {
            drop(cmd);
        }
        tracing::info!(vehicle = %name, "vehicle task stopped");
    }

    /// Serves commands and telemetry until the link fails or the daemon stops.
    async fn serve(&self, link: &mut Link, rx: &mut mpsc::Receiver<VehicleCommand>) -> Served {
        let opened_at = Instant::now();
        let mut streams_requested = false;
        loop {
            if !streams_requested {
                streams_requested = self.request_streams(link, opened_at).await;
            }
            let deadline = Instant::now() + Duration::from_millis(250);
            tokio::select! {
                biased;
                () = self.shutdown.cancelled() => return Served::Stop,
                cmd = rx.recv() => match cmd {
                    None => return Served::Stop,
                    Some(cmd) => {
                        if let Some(stop) = self.command(link, cmd).await {
                            return stop;
                        }
                    }
                },
                r = link.recv_until(deadline) => match r {
                    Ok(Some((header, msg))) => self.telemetry(header.system_id, header.component_id, &msg),
                    Ok(None) => {}
                    Err(e) => return Served::Reconnect(e.to_string()),
                },
            }
            // Link state from the heartbeat's age (or the link's, before the first heartbeat).
            let timeout = self.s.heartbeat_timeout;
            let Ok(mut st) = self.status.lock() else {
                continue;
            };
            let since = st.last_heartbeat.map_or(opened_at, |t| t.max(opened_at));
            let silent = since.elapsed();
            if silent > timeout && st.link != LinkState::Lost {
                tracing::warn!(vehicle = %self.s.name, timeout_s = timeout.as_secs_f64(), "no heartbeat: link lost");
                st.link = LinkState::Lost;
                st.link_error = Some(format!(
                    "no heartbeat from system {} for {:.1} s",
                    self.s.target_system,
                    timeout.as_secs_f64()
                ));
            }
            drop(st);
            // A silent TCP link is reopened (the peer may have restarted); UDP has nothing to
            // reopen: our heartbeats keep going out and the next one from the vehicle brings
            // the state back to connected.
            let tcp = matches!(
                self.s.endpoint.transport(),
                Some(Transport::TcpOut | Transport::TcpIn)
            );
            if tcp && silent > timeout * 2 {
                return Served::Reconnect("no heartbeat on the TCP link".into());
            }
        }
    }

    /// Answers the vehicle's TERRAIN_REQUESTs on `link` from the last verified mission's terrain
    /// (none before the first). Sub-blocks off the grid stay unanswered: the vehicle then knows it
    /// has no height there rather than holding an invented one.
    fn answer_terrain(&self, link: &mut Link) {
        let grid = self.terrain.lock().ok().and_then(|g| g.clone());
        let Some(grid) = grid else {
            link.set_responder(None);
            return;
        };
        let sent = self
            .status
            .lock()
            .map(|s| s.terrain_data_sent.clone())
            .unwrap_or_default();
        link.set_responder(Some(Box::new(move |msg| {
            let answers = terrain_server::answer(msg, &grid, OffGrid::Skip);
            sent.fetch_add(answers.len() as u64, Ordering::Relaxed);
            answers
        })));
    }

    /// Once the vehicle's first heartbeat on this link has come: asks an ArduPilot for its data
    /// streams (REQUEST_DATA_STREAM, all streams at 4 Hz, as MAVProxy and QGroundControl do on
    /// connecting); it sends positions, MISSION_CURRENT and its TERRAIN_REQUESTs on a link only
    /// then. PX4 streams by itself. `true` once done (or nothing to do).
    #[allow(deprecated)]
    async fn request_streams(&self, link: &mut Link, opened_at: Instant) -> bool {
        let vehicle = self
            .status
            .lock()
            .ok()
            .and_then(|s| s.last_heartbeat.filter(|t| *t >= opened_at).and(s.vehicle));
        let Some(vehicle) = vehicle else {
            return false;
        };
        if vehicle.autopilot
            != mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA as u8
        {
            return true;
        }
        let msg = MavMessage::REQUEST_DATA_STREAM(
            mavlink::dialects::ardupilotmega::REQUEST_DATA_STREAM_DATA {
                target_system: vehicle.system,
                target_component: vehicle.component,
                req_stream_id: mavlink::dialects::ardupilotmega::MavDataStream::MAV_DATA_STREAM_ALL,
                req_message_rate: 4,
                start_stop: 1,
            },
        );
        if let Err(e) = link.send(&msg).await {
            tracing::warn!(vehicle = %self.s.name, error = %e, "REQUEST_DATA_STREAM not sent");
        }
        true
    }

    fn telemetry(&self, system: u32, component: u8, msg: &MavMessage) {
        if system != u32::from(self.s.target_system) {
            return;
        }
        let Ok(mut st) = self.status.lock() else {
            return;
        };
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                let Some(v) = Vehicle::from_heartbeat(self.s.target_system, component, hb) else {
                    return;
                };
                if st.link != LinkState::Connected {
                    tracing::info!(vehicle = %self.s.name, autopilot = %v.describe(), flight = %v.flight.describe(), "vehicle connected");
                } else if st
                    .vehicle
                    .is_some_and(|old| old.flight.armed != v.flight.armed)
                {
                    tracing::info!(vehicle = %self.s.name, flight = %v.flight.describe(), "vehicle armed state changed");
                }
                st.vehicle = Some(v);
                st.last_heartbeat = Some(Instant::now());
                st.link = LinkState::Connected;
                st.link_error = None;
            }
            MavMessage::GLOBAL_POSITION_INT(p) => {
                st.position = Some(PositionReport {
                    lat_deg: f64::from(p.lat) / 1e7,
                    lon_deg: f64::from(p.lon) / 1e7,
                    alt_m: f64::from(p.alt) / 1000.0,
                    relative_alt_m: f64::from(p.relative_alt) / 1000.0,
                });
            }
            MavMessage::MISSION_CURRENT(m) => {
                st.current_item = Some(m.seq);
                if m.total != u16::MAX && m.total != 0 {
                    st.mission_total = Some(m.total);
                }
            }
            MavMessage::MISSION_ITEM_REACHED(m) => {
                tracing::info!(vehicle = %self.s.name, seq = m.seq, "mission item reached");
                if st.items_reached.len() >= REACHED_KEPT {
                    st.items_reached.remove(0);
                }
                st.items_reached.push(m.seq);
            }
            _ => {}
        }
    }

    /// Waits (serving telemetry) for the vehicle's heartbeat.
    async fn vehicle(&self, link: &mut Link) -> Result<Vehicle, VehicleError> {
        let deadline = Instant::now() + CONNECT_WAIT;
        loop {
            if let Some(v) = self.status.lock().ok().and_then(|s| {
                (s.link == LinkState::Connected)
                    .then_some(s.vehicle)
                    .flatten()
            }) {
                return Ok(v);
            }
            if Instant::now() >= deadline || self.shutdown.is_cancelled() {
                return Err(VehicleError::NoHeartbeat {
                    system: self.s.target_system,
                    endpoint: self.s.endpoint.clone(),
                    wait_s: CONNECT_WAIT.as_secs(),
                });
            }
            match link
                .recv_until(Instant::now() + Duration::from_millis(100))
                .await
            {
                Ok(Some((h, msg))) => self.telemetry(h.system_id, h.component_id, &msg),
                Ok(None) => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    /// Runs one command; `Some` when the link must be reopened or the task stop.
    async fn command(&self, link: &mut Link, cmd: VehicleCommand) -> Option<Served> {
        match cmd {
            VehicleCommand::Upload { upload, reply } => self.upload(link, upload, reply).await,
            VehicleCommand::Replan {
                job,
                request,
                observe,
                reply,
            } => self.replan(link, &job, &request, observe, reply).await,
            VehicleCommand::Start { reply } => {
                let r = self.start(link).await;
                if r.is_ok() {
                    // A new flight: the items reached are this flight's.
                    set(&self.status, |st| st.items_reached.clear());
                }
                let _ = reply.send(r);
                None
            }
        }
    }

    /// Uploads and verifies a mission (and its fence), after the armed gate on the freshest
    /// heartbeat; the answer goes to `reply`.
    async fn upload(
        &self,
        link: &mut Link,
        mut cmd: Upload,
        reply: oneshot::Sender<UploadResult>,
    ) -> Option<Served> {
        let job = cmd.job.clone();
        let vehicle = match self.vehicle(link).await {
            Ok(v) => v,
            Err(e) => {
                let _ = reply.send(UploadResult::Failed(e));
                return None;
            }
        };
        // The last check before the transfer, on the freshest heartbeat.
        let hold = match armed_gate(&vehicle.flight, cmd.in_flight) {
            Ok(hold) => hold,
            Err(refusal) => {
                tracing::warn!(vehicle = %self.s.name, %job, flight = %vehicle.flight.describe(), "upload not started: the vehicle is armed");
                let _ = reply.send(refusal);
                return None;
            }
        };
        if hold.is_some() {
            tracing::warn!(vehicle = %self.s.name, %job, flight = %vehicle.flight.describe(), "replacing the mission of an armed vehicle (in_flight: replace): in-flight sequence");
        }
        // What this autopilot would refuse, not use, or fly other than planned (its parameters).
        let fence_plan = cmd.fence.as_ref().map(|f| &f.plan);
        let transfer = crate::link::TransferConfig::default();
        let warnings = match preflight::check(link, &vehicle, &cmd.items, fence_plan, transfer)
            .await
        {
            Ok(warnings) => {
                for w in &warnings {
                    tracing::warn!(vehicle = %self.s.name, %job, "{w}");
                }
                warnings
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<String>>()
            }
            Err(refused) => {
                tracing::warn!(vehicle = %self.s.name, %job, error = %refused, "upload refused");
                let _ = reply.send(UploadResult::Failed(VehicleError::Refused(refused)));
                return None;
            }
        };
        set(&self.status, |st| st.transfer_job = Some(job.clone()));
        tracing::info!(vehicle = %self.s.name, %job, items = cmd.items.len(), "upload starts");
        let result = tokio::select! {
            r = self.transfer(link, &vehicle, &mut cmd, hold) => Some(r),
            () = self.shutdown.cancelled() => None,
        };
        set(&self.status, |st| st.transfer_job = None);
        match result {
            Some(Ok((report, fenced))) => {
                tracing::info!(vehicle = %self.s.name, %job, "upload verified");
                // The vehicle flies this mission now: its terrain is the one to answer from.
                let name = cmd.terrain.as_ref().map(|g| g.name().to_string());
                if let Ok(mut t) = self.terrain.lock() {
                    *t = cmd.terrain;
                }
                set(&self.status, |st| st.terrain = name);
                if let Ok(mut f) = self.flown.lock() {
                    *f = cmd.flown.map(|b| *b);
                }
                self.answer_terrain(link);
                let _ = reply.send(UploadResult::Verified(Box::new(report), fenced, warnings));
                None
            }
            Some(Err(e)) => {
                tracing::warn!(vehicle = %self.s.name, %job, error = %e, "upload failed");
                let closed = e.link_closed();
                let _ = reply.send(UploadResult::Failed(e));
                closed.then(|| Served::Reconnect("the link closed during a transfer".into()))
            }
            None => {
                self.cancel_upload(link, &vehicle).await;
                tracing::warn!(vehicle = %self.s.name, %job, "upload cancelled by the shutdown");
                let _ = reply.send(UploadResult::Cancelled);
                Some(Served::Stop)
            }
        }
    }

    /// The transfer of an upload: the mission (by the in-flight sequence under `hold`), then,
    /// once it is verified, its fence and rally points.
    async fn transfer(
        &self,
        link: &mut Link,
        vehicle: &Vehicle,
        cmd: &mut Upload,
        hold: Option<crate::link::inflight::Hold>,
    ) -> Result<(UploadReport, Option<Box<FenceUploadReport>>), VehicleError> {
        let opts = UploadOptions {
            verify: true,
            ..UploadOptions::default()
        };
        let status = self.status.clone();
        let observe = &mut cmd.observe;
        let mut observe_all = |phase: Phase, p: Progress| {
            // Every transfer event is a message from the vehicle: the link is alive even
            // though the transfer loop, not this task, reads its heartbeats meanwhile.
            set(&status, |st| {
                if st.link == LinkState::Connected {
                    st.last_heartbeat = Some(Instant::now());
                }
            });
            observe(phase, p);
        };
        let report = match hold {
            None => ops::upload(link, vehicle, &cmd.items, &opts, &mut observe_all).await?,
            Some(hold) => {
                let mut on_step =
                    |_: &[crate::link::inflight::StepRecord], p| observe_all(Phase::Upload, p);
                ops::replace_in_flight(link, vehicle, &cmd.items, &opts, hold, &mut on_step)
                    .await?
                    .map_err(VehicleError::InFlight)?
            }
        };
        // Only once the mission is verified: a fence without its mission would fence in a path
        // the vehicle does not fly.
        let fenced = match &cmd.fence {
            Some(f) => Some(Box::new(
                upload_fence_and_rally(link, vehicle, f, &opts, &mut observe_all).await?,
            )),
            None => None,
        };
        Ok((report, fenced))
    }

    /// Tells the vehicle to drop a partial upload (it keeps its previous mission), as
    /// QGroundControl does when a transfer is abandoned.
    async fn cancel_upload(&self, link: &mut Link, vehicle: &Vehicle) {
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: vehicle.system,
            target_component: vehicle.component,
            mavtype: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            ..Default::default()
        });
        if let Err(e) = link.send(&ack).await {
            tracing::warn!(vehicle = %self.s.name, error = %e, "cancel not sent");
        }
    }

    /// Re-plans the mission the vehicle flies (the last one verified here), in flight.
    async fn replan(
        &self,
        link: &mut Link,
        job: &str,
        request: &ReplanRequest,
        mut observe: StepObserver,
        reply: oneshot::Sender<ReplanResult>,
    ) -> Option<Served> {
        let from = self.flown.lock().ok().and_then(|f| f.clone());
        let Some(from) = from else {
            let _ = reply.send(ReplanResult::Failed {
                reason: format!(
                    "no mission was verified on vehicle `{}` by this daemon since it \
                     started: a re-plan starts from the mission the vehicle flies; \
                     nothing was sent",
                    self.s.name
                ),
                steps: Vec::new(),
            });
            return None;
        };
        let vehicle = match self.vehicle(link).await {
            Ok(v) => v,
            Err(e) => {
                let _ = reply.send(ReplanResult::Failed {
                    reason: format!("{e}; nothing was sent"),
                    steps: Vec::new(),
                });
                return None;
            }
        };
        set(&self.status, |st| st.transfer_job = Some(job.to_string()));
        tracing::warn!(vehicle = %self.s.name, %job, flight = %vehicle.flight.describe(), "in-flight re-plan starts");
        let run =
            super::replan::run_on_link(link, &vehicle, &from, request, self.s.stop, &mut observe);
        let result = tokio::select! {
            r = run => Some(r),
            () = self.shutdown.cancelled() => None,
        };
        set(&self.status, |st| st.transfer_job = None);
        match result {
            Some((result, next)) => {
                if let (Some(next), Ok(mut f)) = (next, self.flown.lock()) {
                    *f = Some(next);
                }
                let _ = reply.send(result);
                None
            }
            None => {
                drop(reply);
                Some(Served::Stop)
            }
        }
    }

    /// MAV_CMD_MISSION_START by COMMAND_LONG, resent (confirmation + 1) until COMMAND_ACK.
    async fn start(&self, link: &mut Link) -> Result<&'static str, VehicleError> {
        let vehicle = self
            .status
            .lock()
            .ok()
            .and_then(|s| {
                (s.link == LinkState::Connected)
                    .then_some(s.vehicle)
                    .flatten()
            })
            .ok_or(VehicleError::NotConnected)?;
        for confirmation in 0..START_TRIES {
            let cmd = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                target_system: vehicle.system,
                target_component: vehicle.component,
                command: MavCmd::MAV_CMD_MISSION_START,
                confirmation,
                // First and last item: 0 = the whole mission.
                param1: 0.0,
                param2: 0.0,
                ..Default::default()
            });
            link.send(&cmd).await?;
            let deadline = Instant::now() + Duration::from_millis(1500);
            loop {
                let received = tokio::select! {
                    r = link.recv_until(deadline) => r?,
                    () = self.shutdown.cancelled() => return Err(VehicleError::ShuttingDown),
                };
                let Some((h, msg)) = received else { break };
                if let MavMessage::COMMAND_ACK(a) = &msg {
                    if h.system_id == u32::from(vehicle.system)
                        && a.command == MavCmd::MAV_CMD_MISSION_START
                    {
                        return match a.result {
                            MavResult::MAV_RESULT_ACCEPTED => Ok("accepted"),
                            MavResult::MAV_RESULT_IN_PROGRESS => Ok("in progress"),
                            other => Err(VehicleError::StartRefused(other)),
                        };
                    }
                }
                self.telemetry(h.system_id, h.component_id, &msg);
            }
        }
        Err(VehicleError::NoStartAck { tries: START_TRIES })
    }
}

enum Served {
    Stop,
    Reconnect(String),
}

/// Answers a command that cannot start.
fn refuse(cmd: VehicleCommand, why: VehicleError) {
    match cmd {
        VehicleCommand::Upload { reply, .. } => {
            let _ = reply.send(UploadResult::Failed(why));
        }
        VehicleCommand::Replan { reply, .. } => {
            let _ = reply.send(ReplanResult::Failed {
                reason: format!("{why}; nothing was sent"),
                steps: Vec::new(),
            });
        }
        VehicleCommand::Start { reply } => {
            let _ = reply.send(Err(why));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::sim::{FlyConfig, Sim, SimConfig, VehicleConfig};
    use crate::link::VehicleSelect;
    use crate::mission::{Command, Frame};

    /// Home and `n - 1` waypoints.
    fn mission(n: usize) -> Vec<MissionItem> {
        (0..n)
            .map(|i| MissionItem {
                seq: i as u16,
                frame: Frame::GLOBAL_RELATIVE_ALT,
                command: Command::NAV_WAYPOINT,
                current: i == 0,
                autocontinue: true,
                params: [0.0; 4],
                lat_deg: 46.5 + i as f64 * 1e-4,
                lon_deg: 8.25,
                alt_m: 50.0,
            })
            .collect()
    }

    /// Arms the sim as a pilot's ground station would.
    async fn arm(endpoint: &Endpoint) {
        let mut link = Link::connect(endpoint, LinkConfig::default())
            .await
            .unwrap();
        let v = link
            .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(10))
            .await
            .unwrap();
        link.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: v.system,
            target_component: v.component,
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            param1: 1.0,
            ..Default::default()
        }))
        .await
        .unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        while let Some((_, msg)) = link.recv_until(deadline).await.unwrap() {
            if matches!(msg, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM)
            {
                return;
            }
        }
        panic!("no COMMAND_ACK for ARM_DISARM");
    }

    /// The vehicle task's own gate, without the job runner's wait before it: an armed vehicle
    /// gets nothing unless the mission says `in_flight: replace`.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn the_vehicle_task_refuses_an_armed_vehicle_right_before_the_transfer() {
        let mut cfg = SimConfig::new("udpin:127.0.0.1:0".parse().unwrap());
        cfg.vehicle = VehicleConfig {
            fly: Some(FlyConfig::default()),
            ..VehicleConfig::default()
        };
        let sim = Sim::spawn(cfg).await.unwrap();
        arm(&sim.gcs_endpoint()).await;
        let tracker = tokio_util::task::TaskTracker::new();
        let shutdown = CancellationToken::new();
        let handle = spawn(
            VehicleSettings {
                name: "sim1".into(),
                endpoint: sim.gcs_endpoint(),
                target_system: 1,
                signing: None,
                heartbeat_timeout: Duration::from_secs(5),
                stop: crate::mission::replan::StopModel::default(),
            },
            shutdown.clone(),
            &tracker,
        );
        let upload = |in_flight| {
            let (reply, answer) = oneshot::channel();
            let upload = Upload {
                job: "j1".into(),
                items: mission(5),
                in_flight,
                terrain: None,
                fence: None,
                flown: None,
                observe: Box::new(|_, _| {}),
            };
            let cmd = VehicleCommand::Upload { upload, reply };
            (cmd, answer)
        };
        let (cmd, answer) = upload(InFlight::Hold);
        handle.commands.send(cmd).await.unwrap();
        let answer = tokio::time::timeout(Duration::from_secs(30), answer)
            .await
            .unwrap()
            .unwrap();
        assert!(
            matches!(&answer, UploadResult::Armed(f) if f.armed),
            "{answer:?}"
        );
        let s = sim.snapshot();
        assert_eq!(s.mission_stats.items_received, 0, "{:?}", s.mission_stats);
        assert_eq!(s.mission.len(), 1);
        shutdown.cancel();
    }
}
