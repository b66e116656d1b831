//! The simulated vehicle as a sans-IO state machine: a set of components (heartbeat, mission
//! protocol) sharing the stored mission, fed with received messages and ticks, producing
//! messages to send.
//!
//! A later "fly the mission" feature is one more [`Component`]: it would read the
//! [`MissionStore`], handle MISSION_START / COMMAND_LONG, and emit GLOBAL_POSITION_INT,
//! MISSION_CURRENT and MISSION_ITEM_REACHED from its `tick`, without touching the others.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavMissionType, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use mavlink::MavHeader;

use super::commands::Commands;
use super::fence_breach::{FenceMonitor, FenceParams};
use super::fly::{FlyConfig, Flyer};
use super::journal::Journal;
use super::mission_server::{MissionServer, MissionServerConfig, MissionStats};
use super::params::ParamServer;
use super::personality::Personality;
use super::store::{HomePosition, MissionStore};
use crate::link::convert::RawItem;

/// What a component sees while it handles an input.
#[derive(Debug)]
pub(crate) struct Ctx<'a> {
    /// The current time.
    pub(crate) now: Instant,
    /// The vehicle's system id.
    pub(crate) system: u8,
    /// The vehicle's component id (the autopilot).
    pub(crate) component: u8,
    /// The stored mission.
    pub(crate) store: &'a mut MissionStore,
    /// Messages to send.
    pub(crate) out: &'a mut VecDeque<MavMessage>,
}

impl Ctx<'_> {
    /// Queues a message for sending.
    pub(crate) fn send(&mut self, msg: MavMessage) {
        self.out.push_back(msg);
    }
}

/// A part of the simulated vehicle.
pub(crate) trait Component {
    /// Handles a received message (from the sender `from`).
    fn handle(&mut self, ctx: &mut Ctx<'_>, from: &MavHeader, msg: &MavMessage);
    /// Handles a received mission item the dialect cannot represent (ignored by default).
    fn handle_item(&mut self, _ctx: &mut Ctx<'_>, _from: &MavHeader, _item: &RawItem) {}
    /// Looks at the time (called at or after [`Component::deadline`], and at other times).
    fn tick(&mut self, ctx: &mut Ctx<'_>);
    /// When the component next needs a tick.
    fn deadline(&self) -> Option<Instant>;
}

/// Sends the vehicle's HEARTBEAT: an ArduCopter quadrotor; armed and in AUTO while the flying
/// sim flies (see [`Heartbeat::set_flight`]), else disarmed in STABILIZE, standby.
///
/// Besides the periodic one, a heartbeat goes out at once whenever a ground station sends its
/// own (at most one such answer per [`Heartbeat::ANSWER_GAP`]): ArduPilot streams to every link,
/// but over `udpin` the sim reaches only the address it heard last, so a ground station that just
/// started (a new socket with the same ids as the one before) would otherwise wait up to a
/// period to find the vehicle.
#[derive(Debug)]
struct Heartbeat {
    period: Duration,
    next: Instant,
    last_answer: Option<Instant>,
    armed: bool,
    custom_mode: u32,
    autopilot: MavAutopilot,
}

impl Heartbeat {
    /// The shortest time between two heartbeats sent in answer to ground stations' ones.
    const ANSWER_GAP: Duration = Duration::from_millis(10);

    /// A heartbeat every `period`, the first one at `now`.
    pub(super) fn new(period: Duration, now: Instant) -> Heartbeat {
        Heartbeat {
            period,
            next: now,
            last_answer: None,
            armed: false,
            custom_mode: 0,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        }
    }

    /// The same, reporting `autopilot` (ArduPilot's by default).
    fn with_autopilot(self, autopilot: MavAutopilot) -> Heartbeat {
        Heartbeat { autopilot, ..self }
    }

    /// Sends a heartbeat now (asked for by REQUEST_MESSAGE).
    fn send_now(&mut self, ctx: &mut Ctx<'_>) {
        self.next = ctx.now;
        self.tick(ctx);
    }

    /// What the next heartbeats report: armed or not, and ArduCopter's `custom_mode` (0
    /// STABILIZE, 3 AUTO).
    fn set_flight(&mut self, armed: bool, custom_mode: u32) {
        self.armed = armed;
        self.custom_mode = custom_mode;
    }
}

impl Component for Heartbeat {
    fn handle(&mut self, ctx: &mut Ctx<'_>, _from: &MavHeader, msg: &MavMessage) {
        if !matches!(msg, MavMessage::HEARTBEAT(_)) {
            return;
        }
        let due = self
            .last_answer
            .is_none_or(|t| ctx.now.saturating_duration_since(t) >= Self::ANSWER_GAP);
        if due {
            self.last_answer = Some(ctx.now);
            self.send_now(ctx);
        }
    }

    fn tick(&mut self, ctx: &mut Ctx<'_>) {
        if ctx.now < self.next {
            return;
        }
        self.next = ctx.now + self.period;
        let mut base_mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
        if self.armed {
            base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        ctx.send(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.custom_mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: self.autopilot,
            base_mode,
            system_status: if self.armed {
                MavState::MAV_STATE_ACTIVE
            } else {
                MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        }));
    }

    fn deadline(&self) -> Option<Instant> {
        Some(self.next)
    }
}

/// Settings of the simulated vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleConfig {
    /// System id (1, as SITL).
    pub system: u8,
    /// Component id (1, MAV_COMP_ID_AUTOPILOT1).
    pub component: u8,
    /// Time between the vehicle's HEARTBEATs (1 s by default, as SITL).
    pub heartbeat_period: Duration,
    /// The mission protocol's settings.
    pub mission: MissionServerConfig,
    /// A home that replaces every upload's seq 0, as ArduPilot does; `None` keeps seq 0 as
    /// uploaded.
    pub home: Option<HomePosition>,
    /// Fault injection: after accepting this many upload items in total, the vehicle stops
    /// answering anything (as if it lost power).
    pub freeze_after_items: Option<u64>,
    /// Fly the stored mission on MISSION_START (`None`: the vehicle stays on the ground).
    pub fly: Option<FlyConfig>,
    /// The autopilot it answers as (its heartbeat, mission protocol and parameters).
    pub personality: Personality,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        VehicleConfig {
            system: 1,
            component: 1,
            heartbeat_period: Duration::from_secs(1),
            mission: MissionServerConfig::default(),
            home: None,
            freeze_after_items: None,
            fly: None,
            personality: Personality::Ardupilot,
        }
    }
}

/// The simulated vehicle.
#[derive(Debug)]
pub(crate) struct SimVehicle {
    cfg: VehicleConfig,
    store: MissionStore,
    heartbeat: Heartbeat,
    mission: MissionServer,
    commands: Commands,
    params: ParamServer,
    fence: FenceMonitor,
    out: VecDeque<MavMessage>,
    frozen: bool,
    fly: Option<Flyer>,
    journal: Journal,
    /// The flight state and current item last journaled.
    journaled: (Option<(bool, u32)>, Option<u16>),
}

impl SimVehicle {
    /// A vehicle holding only home; its first heartbeat is due at `now`.
    pub(crate) fn new(cfg: VehicleConfig, now: Instant) -> SimVehicle {
        SimVehicle {
            store: match cfg.personality {
                Personality::Ardupilot => MissionStore::new(cfg.home),
                Personality::Px4 => MissionStore::without_home(),
            },
            heartbeat: Heartbeat::new(cfg.heartbeat_period, now)
                .with_autopilot(cfg.personality.autopilot()),
            mission: MissionServer::new(cfg.mission, cfg.personality),
            commands: Commands::new(cfg.fly.is_some()).answering_as(cfg.personality),
            params: ParamServer::new(cfg.personality.params())
                .bytewise(cfg.personality.params_bytewise()),
            fence: FenceMonitor::default(),
            out: VecDeque::new(),
            frozen: false,
            fly: cfg.fly.map(|f| Flyer::new(f, now)),
            journal: Journal::default(),
            journaled: (None, None),
            cfg,
        }
    }

    fn each(&mut self, now: Instant, mut f: impl FnMut(&mut dyn Component, &mut Ctx<'_>)) {
        if self.frozen {
            return;
        }
        let queued = self.out.len();
        let mut ctx = Ctx {
            now,
            system: self.cfg.system,
            component: self.cfg.component,
            store: &mut self.store,
            out: &mut self.out,
        };
        f(&mut self.heartbeat, &mut ctx);
        f(&mut self.mission, &mut ctx);
        f(&mut self.commands, &mut ctx);
        f(&mut self.params, &mut ctx);
        if let Some(fly) = self.fly.as_mut() {
            f(fly, &mut ctx);
            if let Some(model) = fly.model() {
                let params = FenceParams::from_table(&self.params);
                let (at, home, airborne) = (model.position(), model.home(), model.is_flying());
                if let Some(action) =
                    self.fence
                        .check(&mut ctx, &params, at, home, airborne, fly.started_at())
                {
                    // RTL_ALT is in centimetres.
                    let rtl_alt_m = f64::from(self.params.get("RTL_ALT").unwrap_or(1500.0)) / 100.0;
                    fly.failsafe(action, rtl_alt_m);
                }
            }
            // The heartbeat tells the truth about the flight (armed, AUTO) from the next one on.
            let (armed, mode) = fly.heartbeat_state();
            self.heartbeat.set_flight(armed, mode);
        }
        if self.commands.take_heartbeat_request() {
            self.heartbeat.send_now(&mut ctx);
        }
        if let Some(limit) = self.cfg.freeze_after_items {
            if self.mission.stats().items_received >= limit {
                tracing::info!(items = limit, "simulated vehicle freezes (fault injection)");
                self.frozen = true;
                self.out.clear();
            }
        }
        if self.fly.is_some() {
            self.journal_flight(queued);
        }
    }

    /// Journals what the flying vehicle just did: its mode, the item it flies, items reached,
    /// its STATUSTEXTs and mission ACKs (the messages queued from `queued` on).
    fn journal_flight(&mut self, queued: usize) {
        for msg in self.out.iter().skip(queued) {
            match msg {
                MavMessage::MISSION_CURRENT(c) if self.journaled.1 != Some(c.seq) => {
                    self.journaled.1 = Some(c.seq);
                    self.journal.push(format!("current {}", c.seq));
                }
                MavMessage::MISSION_ITEM_REACHED(r) => {
                    self.journal.push(format!("reached {}", r.seq))
                }
                MavMessage::STATUSTEXT(t) => self
                    .journal
                    .push(format!("statustext {}", t.text.to_str().unwrap_or("?"))),
                MavMessage::MISSION_ACK(a)
                    if a.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION =>
                {
                    self.journal.push(format!("mission ack {:?}", a.mavtype))
                }
                _ => {}
            }
        }
        let state = self.fly.as_ref().map(Flyer::heartbeat_state);
        if state.is_some() && state != self.journaled.0 {
            self.journaled.0 = state;
            if let Some((armed, custom_mode)) = state {
                let flight = crate::link::FlightState {
                    armed,
                    firmware: crate::link::flight_state::Firmware::Copter,
                    custom_mode,
                    custom_mode_enabled: true,
                };
                self.journal.push(format!("mode {}", flight.describe()));
            }
        }
    }

    /// What the flying vehicle did, in order (empty without `fly`).
    pub(crate) fn journal(&self) -> &Journal {
        &self.journal
    }

    /// Handles a received message.
    pub(crate) fn handle(&mut self, from: &MavHeader, msg: &MavMessage, now: Instant) {
        // Our own messages echoed back (a broadcast link) are not for us.
        if from.system_id == u32::from(self.cfg.system) && from.component_id == self.cfg.component {
            return;
        }
        if let MavMessage::MISSION_COUNT(c) = msg {
            if self.fly.is_some() {
                match c.mission_type {
                    MavMissionType::MAV_MISSION_TYPE_MISSION => {
                        self.journal.push(format!("mission count {}", c.count))
                    }
                    MavMissionType::MAV_MISSION_TYPE_FENCE => {
                        self.journal.push(format!("fence count {}", c.count))
                    }
                    _ => {}
                }
            }
        }
        self.each(now, |c, ctx| c.handle(ctx, from, msg));
    }

    /// Handles a received mission item whose command or frame the dialect does not define.
    pub(crate) fn handle_item(&mut self, from: &MavHeader, item: &RawItem, now: Instant) {
        self.each(now, |c, ctx| c.handle_item(ctx, from, item));
    }

    /// Looks at the time.
    pub(crate) fn tick(&mut self, now: Instant) {
        self.each(now, |c, ctx| c.tick(ctx));
    }

    /// The next message to send.
    pub(crate) fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.out.pop_front()
    }

    /// When the vehicle next needs a tick (`None` once frozen).
    pub(crate) fn deadline(&self) -> Option<Instant> {
        if self.frozen {
            return None;
        }
        [
            self.heartbeat.deadline(),
            self.mission.deadline(),
            self.fly.as_ref().and_then(Component::deadline),
        ]
        .into_iter()
        .flatten()
        .min()
    }

    /// The stored mission (seq 0 = home).
    pub(crate) fn store(&self) -> &MissionStore {
        &self.store
    }

    /// The parameter table.
    pub(crate) fn params(&self) -> &ParamServer {
        &self.params
    }

    /// Fence breaches so far (flying sim).
    pub(crate) fn fence_breaches(&self) -> u16 {
        self.fence.count()
    }

    /// The mission protocol's counters.
    pub(crate) fn mission_stats(&self) -> MissionStats {
        self.mission.stats()
    }

    /// Whether the fault injection froze the vehicle.
    pub(crate) fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// The vehicle's system id.
    #[cfg(test)]
    pub(crate) fn system(&self) -> u8 {
        self.cfg.system
    }

    /// The vehicle's component id.
    #[cfg(test)]
    pub(crate) fn component(&self) -> u8 {
        self.cfg.component
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::link::machine::{Input, Machine, TransferConfig};
    use crate::link::testutil::{gcs_header, mission, peers};
    use crate::link::upload::Upload;

    /// Runs an upload machine against the vehicle with no sockets, a virtual clock and a
    /// deterministic loss pattern, to check the two state machines fit together.
    fn run_upload(n: usize, drop_every: usize) -> (SimVehicle, bool) {
        let t0 = Instant::now();
        let mut now = t0;
        let mut v = SimVehicle::new(VehicleConfig::default(), t0);
        let cfg = TransferConfig {
            timeout: Duration::from_millis(300),
            ..TransferConfig::default()
        };
        let mut u = Upload::new(mission(n), peers(), cfg, t0).unwrap();
        let gcs = gcs_header();
        let veh = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let mut k = 0usize;
        let mut lossy = |_: &MavMessage| {
            k += 1;
            drop_every > 0 && k.is_multiple_of(drop_every)
        };
        for _ in 0..100_000 {
            while let Some(m) = u.poll_transmit() {
                if !lossy(&m) {
                    v.handle(&gcs, &m, now);
                }
            }
            while let Some(m) = v.poll_transmit() {
                if matches!(m, MavMessage::HEARTBEAT(_)) || !lossy(&m) {
                    u.handle(Input::Message(&veh, &m), now);
                }
            }
            if let Some(outcome) = u.poll_outcome() {
                return (v, outcome.is_ok());
            }
            let next = [u.deadline(), v.deadline()].into_iter().flatten().min();
            now = next.unwrap_or(now + Duration::from_millis(10)).max(now);
            u.handle(Input::Tick, now);
            v.tick(now);
        }
        panic!("the transfer never ended");
    }

    #[test]
    fn upload_machine_and_vehicle_agree() {
        let (v, ok) = run_upload(20, 0);
        assert!(ok);
        let rules = crate::link::verify::CompareRules::exact();
        assert!(crate::link::verify::compare(&mission(20), v.store().items(), &rules).is_ok());
    }

    #[test]
    fn they_recover_from_regular_losses() {
        for every in [3, 4, 7] {
            let (v, ok) = run_upload(30, every);
            assert!(ok, "drop every {every}");
            assert_eq!(v.store().len(), 30, "drop every {every}");
        }
    }

    /// The flight state of the next heartbeat the vehicle sends at `now`.
    fn heartbeat_at(v: &mut SimVehicle, now: Instant) -> crate::link::FlightState {
        v.tick(now);
        let mut found = None;
        while let Some(m) = v.poll_transmit() {
            if let MavMessage::HEARTBEAT(hb) = m {
                found = Some(crate::link::FlightState::from_heartbeat(&hb));
            }
        }
        found.expect("a heartbeat is due")
    }

    #[test]
    fn the_heartbeat_says_armed_and_auto_when_it_is() {
        use super::super::fly::tests::command;
        use mavlink::dialects::ardupilotmega::MavCmd;
        let t0 = Instant::now();
        let mut v = SimVehicle::new(
            VehicleConfig {
                fly: Some(FlyConfig::default()),
                ..VehicleConfig::default()
            },
            t0,
        );
        let second = Duration::from_secs(1);
        assert_eq!(heartbeat_at(&mut v, t0).describe(), "disarmed, STABILIZE");
        v.handle(
            &gcs_header(),
            &command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
            t0,
        );
        assert_eq!(
            heartbeat_at(&mut v, t0 + second).describe(),
            "armed, STABILIZE"
        );
        v.handle(
            &gcs_header(),
            &command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 3.0),
            t0,
        );
        let s = heartbeat_at(&mut v, t0 + 2 * second);
        assert!(s.armed && s.in_auto(), "{}", s.describe());
        v.handle(
            &gcs_header(),
            &command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0),
            t0,
        );
        assert_eq!(
            heartbeat_at(&mut v, t0 + 3 * second).describe(),
            "disarmed, AUTO"
        );
    }

    #[test]
    fn a_frozen_vehicle_says_nothing() {
        let t0 = Instant::now();
        let mut v = SimVehicle::new(
            VehicleConfig {
                freeze_after_items: Some(0),
                ..VehicleConfig::default()
            },
            t0,
        );
        v.tick(t0);
        assert!(v.poll_transmit().is_none());
        assert!(v.is_frozen());
        assert_eq!(v.deadline(), None);
    }

    #[test]
    fn a_new_ground_station_gets_a_heartbeat_at_once_even_with_the_same_ids() {
        let t0 = Instant::now();
        let mut v = SimVehicle::new(VehicleConfig::default(), t0);
        v.tick(t0);
        while v.poll_transmit().is_some() {}
        let gcs_hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::DEFAULT);
        // One ground station, then another process with the same ids 300 ms later.
        for at in [
            t0 + Duration::from_millis(10),
            t0 + Duration::from_millis(310),
        ] {
            v.handle(&gcs_header(), &gcs_hb, at);
            let out: Vec<_> = std::iter::from_fn(|| v.poll_transmit()).collect();
            assert!(
                out.iter().any(|m| matches!(m, MavMessage::HEARTBEAT(_))),
                "no heartbeat at {:?}",
                at - t0
            );
        }
        // A flood is answered at most every ANSWER_GAP.
        v.handle(&gcs_header(), &gcs_hb, t0 + Duration::from_millis(315));
        assert!(v.poll_transmit().is_none());
    }
}
