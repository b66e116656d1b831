//! The sans-IO contract shared by the mission transfer state machines, and their timing knobs.
//!
//! A machine consumes received messages (with the sender's header) and timer ticks, both stamped
//! with an `Instant` the caller passes in, and produces messages to send, the next instant at which
//! it wants a tick, and finally an outcome. Nothing here touches a socket or a clock, so the
//! machines are tested by feeding them messages and instants.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{MavMessage, MavMissionType};
use mavlink::MavHeader;

use super::convert::RawItem;
use super::error::TransferError;

/// One input to a machine.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Input<'a> {
    /// A message received from the link, with the header of its sender.
    Message(&'a MavHeader, &'a MavMessage),
    /// A mission item whose command or frame the dialect does not define, decoded from its raw
    /// fields (a vehicle's mission may hold such an item), with the header of its sender.
    Item(&'a MavHeader, &'a RawItem),
    /// The deadline returned by [`Machine::deadline`] has passed (or the caller wants the machine to
    /// look at the time: ticks early or late are harmless).
    Tick,
}

/// The system and component a transfer talks to, and who we are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peers {
    /// Our system id (the ground station's; messages addressed to another system are ignored).
    pub(crate) own_system: u8,
    /// Our component id.
    pub(crate) own_component: u8,
    /// The vehicle's system id.
    pub(crate) target_system: u8,
    /// The vehicle's (autopilot's) component id.
    pub(crate) target_component: u8,
}

impl Peers {
    /// Whether a message comes from the target and, when it names a recipient, is for us.
    pub(crate) fn is_for_us(
        &self,
        from: &MavHeader,
        target_system: u8,
        target_component: u8,
    ) -> bool {
        from.system_id == u32::from(self.target_system)
            && from.component_id == self.target_component
            && (target_system == 0 || target_system == self.own_system)
            && (target_component == 0 || target_component == self.own_component)
    }
}

/// Components of the vehicle's system whose mission replies a transfer takes as the vehicle's,
/// besides the autopilot's own: 0 (a router or an autopilot that sends as "all components") and
/// 190 (MAV_COMP_ID_MISSIONPLANNER: a companion computer that serves the mission for the
/// autopilot), as MAVSDK does.
const MISSION_SERVER_COMPONENTS: [u8; 2] = [0, 190];

/// Who a mission transfer listens to, and whether a message is addressed to it: one per
/// transfer, since what it accepts depends on what the vehicle has shown during that transfer.
///
/// A message counts when it comes from the vehicle's system, from the target component or one of
/// [`MISSION_SERVER_COMPONENTS`], and is addressed to us. "To us" is exactly our system and
/// component, or, until the vehicle has addressed this transfer exactly once, a broadcast (system
/// or component 0, as some autopilots address ground stations). Once the vehicle has shown it
/// knows our component, a message to component 0 is another ground station's: a second one at
/// 255/0 (pymavlink's and dronekit's default) polling the mission gets ArduPilot's DENIED
/// addressed to 255/0, which must not end our upload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Partner {
    peers: Peers,
    /// The vehicle has addressed a mission message of this transfer to our exact component.
    engaged: bool,
}

impl Partner {
    /// A partner for one transfer with `peers.target_*`.
    pub(crate) fn new(peers: Peers) -> Partner {
        Partner {
            peers,
            engaged: false,
        }
    }

    /// Whether `from` speaks for the vehicle in a mission transfer: its system, and its target
    /// component or one of [`MISSION_SERVER_COMPONENTS`].
    pub(crate) fn is_vehicle(&self, from: &MavHeader) -> bool {
        from.system_id == u32::from(self.peers.target_system)
            && (from.component_id == self.peers.target_component
                || MISSION_SERVER_COMPONENTS.contains(&from.component_id))
    }

    /// Whether `msg` is a mission-protocol message of the list `list`, from the vehicle and
    /// addressed to us ([`Partner::accepts`]): the one guard every machine's arms share.
    pub(crate) fn is_ours(
        &mut self,
        from: &MavHeader,
        msg: &MavMessage,
        list: MavMissionType,
    ) -> bool {
        let Some((mission_type, target_system, target_component)) = mission_address(msg) else {
            return false;
        };
        mission_type == list && self.accepts(from, target_system, target_component)
    }

    /// Whether a mission message of this transfer's list, from `from` and addressed to
    /// `target_system`/`target_component`, is ours (see [`Partner`]); an exactly addressed one
    /// makes broadcasts someone else's from then on.
    pub(crate) fn accepts(
        &mut self,
        from: &MavHeader,
        target_system: u8,
        target_component: u8,
    ) -> bool {
        let p = self.peers;
        if !self.is_vehicle(from) {
            return false;
        }
        if (target_system, target_component) == (p.own_system, p.own_component) {
            self.engaged = true;
            return true;
        }
        !self.engaged
            && (target_system == 0 || target_system == p.own_system)
            && (target_component == 0 || target_component == p.own_component)
    }
}

/// The list and addressee (mission type, target system, target component) of a mission transfer's
/// message (MISSION_COUNT, MISSION_ITEM(_INT), MISSION_REQUEST(_INT), MISSION_ACK); `None` for
/// any other message. (MISSION_ITEM and MISSION_REQUEST are deprecated, and still sent by
/// ArduPilot.)
#[allow(deprecated)]
fn mission_address(msg: &MavMessage) -> Option<(MavMissionType, u8, u8)> {
    Some(match msg {
        MavMessage::MISSION_COUNT(m) => (m.mission_type, m.target_system, m.target_component),
        MavMessage::MISSION_ITEM_INT(m) => (m.mission_type, m.target_system, m.target_component),
        MavMessage::MISSION_ITEM(m) => (m.mission_type, m.target_system, m.target_component),
        MavMessage::MISSION_REQUEST_INT(m) => (m.mission_type, m.target_system, m.target_component),
        MavMessage::MISSION_REQUEST(m) => (m.mission_type, m.target_system, m.target_component),
        MavMessage::MISSION_ACK(m) => (m.mission_type, m.target_system, m.target_component),
        _ => return None,
    })
}

/// Timeouts and retry counts of the mission protocol ("Timeouts and Retries" in the MAVLink
/// mission protocol: 1500 ms by default, 250 ms for mission items, at most 5 retries).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TransferConfig {
    /// How long to wait for the answer to MISSION_COUNT, MISSION_REQUEST_LIST or
    /// MISSION_CLEAR_ALL before sending it again; also the unit of the upload's silence window,
    /// and the longest wait before a download requests an item again.
    pub timeout: Duration,
    /// How long a download first waits for a MISSION_ITEM_INT before requesting it again: once
    /// round trips have been measured the wait adapts to them (see `RetransmitTimer`), between
    /// `min_item_timeout` and `timeout`.
    pub item_timeout: Duration,
    /// The shortest wait before a download requests an item again (equal to `item_timeout`
    /// and `timeout`: a fixed wait).
    pub min_item_timeout: Duration,
    /// How many times a request (COUNT, REQUEST_LIST, CLEAR_ALL) is sent again before giving up.
    /// During an upload the vehicle drives the retries; we give up after `retries × timeout`
    /// without a request for a new item (see [`crate::link::upload`]).
    pub retries: u32,
    /// How many times a download requests the same item again, at least, before giving up; it
    /// gives up only once the silence window (see `TransferConfig::silence_window`) has also
    /// passed with the vehicle silent or sending no new item.
    pub item_retries: u32,
    /// How many messages a transfer keeps in flight (1: one at a time, as the protocol
    /// describes and every autopilot accepts): a download's item requests, and an upload's
    /// items sent ahead of the vehicle's requests, each within a `Window` that grows while the
    /// link keeps up. `TransferConfig::for_autopilot` raises it to `ARDUPILOT_PIPELINE` for
    /// ArduPilot, which answers requests for any item in any order and takes an item it has
    /// not requested yet when it is the next one (MissionItemProtocol::handle_mission_item
    /// checks only the sequence); PX4 answers only the next item or the previous one again (a
    /// lost request would end a pipelined download there).
    pub pipeline: u16,
}

/// The messages in flight of a transfer with ArduPilot, at most (see [`Window`]): enough to
/// fill a 57 600-baud radio with a 0.6 s round trip (about 115 items/s × 0.6 s = 69 items,
/// halved because telemetry shares the radio) without queueing a whole mission at once.
const ARDUPILOT_PIPELINE: u16 = 32;

impl Default for TransferConfig {
    fn default() -> Self {
        TransferConfig {
            timeout: Duration::from_millis(1500),
            item_timeout: Duration::from_millis(250),
            min_item_timeout: Duration::from_millis(20),
            retries: 5,
            item_retries: 5,
            pipeline: 1,
        }
    }
}

impl TransferConfig {
    /// How long an upload (or a download's item requests) waits for the vehicle's next mission
    /// message before giving up (`retries × timeout`, 7.5 s by default).
    pub(crate) fn silence_window(&self) -> Duration {
        self.timeout.saturating_mul(self.retries.max(1))
    }

    /// The configuration for a vehicle whose heartbeat names `autopilot` (MAV_AUTOPILOT):
    /// transfers pipelined for ArduPilot (3), one message at a time for every other autopilot.
    /// A configuration that already allows a deeper pipeline keeps it.
    pub(crate) fn for_autopilot(self, autopilot: u8) -> TransferConfig {
        const ARDUPILOTMEGA: u8 = 3;
        let pipeline = if autopilot == ARDUPILOTMEGA {
            self.pipeline.max(ARDUPILOT_PIPELINE)
        } else {
            1
        };
        TransferConfig { pipeline, ..self }
    }
}

/// The wait before a request is sent again, adapted to the measured round trip as TCP does
/// (RFC 6298: RTO = SRTT + 4·RTTVAR, from samples of requests answered without a resend, Karn's
/// rule), clamped between a floor and a ceiling; an initial wait until the first sample. On a
/// link with a 2 ms round trip a lost item then costs the floor, not 250 ms; on a radio with a
/// 0.6 s round trip the wait grows past it instead of asking for every item three times.
///
/// A wait below the round trip would never see an answer to a request sent once, so the first
/// sample must come from a request with a longer wait: the download takes it from its
/// MISSION_REQUEST_LIST (1.5 s) and the count. Losses do not lengthen the wait (TCP doubles
/// it): the mission links lose at random more than they congest, a longer wait would leave
/// fewer requests within the silence window, and the download's [`Window`] answers congestion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RetransmitTimer {
    srtt_s: Option<f64>,
    rttvar_s: f64,
    min: Duration,
    initial: Duration,
    max: Duration,
}

impl RetransmitTimer {
    /// A timer between `min` and `max`, `initial` until the first sample.
    pub(crate) fn new(min: Duration, initial: Duration, max: Duration) -> RetransmitTimer {
        let max = max.max(min);
        RetransmitTimer {
            srtt_s: None,
            rttvar_s: 0.0,
            min,
            initial: initial.clamp(min, max),
            max,
        }
    }

    /// Records the round trip of a request answered without a resend.
    pub(crate) fn sample(&mut self, rtt: Duration) {
        let r = rtt.as_secs_f64();
        match self.srtt_s {
            None => {
                self.srtt_s = Some(r);
                self.rttvar_s = r / 2.0;
            }
            Some(srtt) => {
                self.rttvar_s = 0.75 * self.rttvar_s + 0.25 * (srtt - r).abs();
                self.srtt_s = Some(0.875 * srtt + 0.125 * r);
            }
        }
    }

    /// The current wait.
    pub(crate) fn timeout(&self) -> Duration {
        match self.srtt_s {
            None => self.initial,
            // 1 ms clock granularity, as RFC 6298's G.
            Some(srtt) => Duration::from_secs_f64(srtt + (4.0 * self.rttvar_s).max(0.001))
                .clamp(self.min, self.max),
        }
    }
}

/// How many item requests a download keeps in flight: TCP's congestion window in whole
/// requests. It starts at [`Window::INITIAL`] (at most the configured ceiling), grows by one for
/// each item answered to a request sent once (doubling per round trip while the link keeps up)
/// and halves when a request has to be sent again (the link lost or queued too much). So the
/// download fills what the link carries, measured, instead of a fixed guess.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Window {
    size: u16,
    max: u16,
}

impl Window {
    /// Requests in flight before anything is measured.
    const INITIAL: u16 = 8;

    /// A window of at most `max` requests (at least 1).
    pub(crate) fn new(max: u16) -> Window {
        let max = max.max(1);
        Window {
            size: Window::INITIAL.min(max),
            max,
        }
    }

    /// The requests that may be in flight now.
    pub(crate) fn size(&self) -> u16 {
        self.size
    }

    /// An item came back for a request sent once.
    pub(crate) fn answered(&mut self) {
        self.size = self.size.saturating_add(1).min(self.max);
    }

    /// A request had to be sent again.
    pub(crate) fn lost(&mut self) {
        self.size = (self.size / 2).max(1);
    }
}

/// Where a transfer is, for progress bars and reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Progress {
    /// Items transferred so far (distinct sequence numbers).
    pub done: usize,
    /// Items in the transfer (0 while a download does not know the count yet).
    pub total: usize,
    /// Messages sent again: resent requests, and items the vehicle asked for more than once.
    pub retries: u32,
}

/// A mission transfer as a sans-IO state machine.
pub(crate) trait Machine {
    /// What a successful transfer yields.
    type Output;

    /// Feeds one message or tick.
    fn handle(&mut self, input: Input<'_>, now: Instant);

    /// The next message to send, if any (call until `None` after each `handle`).
    fn poll_transmit(&mut self) -> Option<MavMessage>;

    /// When the machine next needs a [`Input::Tick`]; `None` once it has finished.
    fn deadline(&self) -> Option<Instant>;

    /// The outcome, once the machine has finished (taken once).
    fn poll_outcome(&mut self) -> Option<Result<Self::Output, TransferError>>;

    /// Where the transfer is.
    fn progress(&self) -> Progress;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wait_follows_the_round_trip_within_its_bounds() {
        let ms = Duration::from_millis;
        let mut t = RetransmitTimer::new(ms(20), ms(250), ms(1500));
        assert_eq!(t.timeout(), ms(250));
        // A radio: 0.6 s. SRTT + 4·RTTVAR = 1.8 s, capped at 1.5 s; then it settles towards
        // the round trip as the variance decays.
        t.sample(ms(600));
        assert_eq!(t.timeout(), ms(1500));
        for _ in 0..40 {
            t.sample(ms(600));
        }
        let settled = t.timeout();
        assert!(settled > ms(600) && settled < ms(700), "{settled:?}");
        // A fast link: the floor.
        let mut t = RetransmitTimer::new(ms(20), ms(250), ms(1500));
        t.sample(ms(1));
        assert_eq!(t.timeout(), ms(20));
    }

    #[test]
    fn the_window_grows_by_answers_and_halves_by_losses() {
        let mut w = Window::new(32);
        assert_eq!(w.size(), Window::INITIAL);
        for _ in 0..100 {
            w.answered();
        }
        assert_eq!(w.size(), 32);
        w.lost();
        assert_eq!(w.size(), 16);
        for _ in 0..10 {
            w.lost();
        }
        assert_eq!(w.size(), 1);
        // One at a time stays one at a time.
        let mut w = Window::new(1);
        w.answered();
        assert_eq!(w.size(), 1);
        assert_eq!(Window::new(0).size(), 1);
    }
}
