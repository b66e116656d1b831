//! Mission download, ground-station side, as a sans-IO state machine.
//!
//! MISSION_REQUEST_LIST (sent again every `timeout`, at most `retries` times) → MISSION_COUNT →
//! MISSION_REQUEST_INT for the items → our MISSION_ACK. The items are requested in order, several
//! at a time where the autopilot answers requests in any order (ArduPilot: up to
//! [`TransferConfig::pipeline`], as many as the link carries, see `Window`), one at a
//! time otherwise; they are kept by sequence number whatever order they arrive in. Here the
//! ground station drives the retries: an item is requested again after the item timeout (adapted
//! to the measured round trip and to the requests queued ahead, see `RetransmitTimer`), and the
//! download gives up on it only once it was requested `1 + item_retries` times *and* the vehicle
//! has sent no mission message for the silence window (`retries × timeout`, 7.5 s by default). A
//! dead vehicle is thus reported within that window, while a live one on a lossy link is never
//! abandoned for a handful of unlucky losses (at 10 % loss each way, a fixed 5 retries lose one
//! item in 20 000, so one 500-item readback in 40). An item nobody asked for (past what was
//! requested) is dropped and the first missing one requested again.
//!
//! The window is measured from the last progress (the count, or a new item), not from the last
//! message: a vehicle that keeps answering with another item (item 0 forever) is live but gets
//! nowhere, and fails with [`TransferError::DownloadStalled`] once the window passes without a
//! new item.

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MISSION_ACK_DATA, MISSION_REQUEST_INT_DATA,
    MISSION_REQUEST_LIST_DATA,
};

use super::convert::{command_in_dialect, is_mission_message, item_from_legacy, item_from_mavlink};
use super::error::{AckContext, TransferError};
use super::list::MissionList;
use super::machine::{
    Input, Machine, Partner, Peers, Progress, RetransmitTimer, TransferConfig, Window,
};
use crate::mission::MissionItem;

/// A downloaded mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Downloaded {
    /// The items, seq 0, 1, 2, ...
    pub items: Vec<MissionItem>,
    /// Requests sent again (list and items).
    pub retries: u32,
    /// Items that came as legacy MISSION_ITEM (float coordinates, about 1 m precision).
    pub legacy_items: usize,
    /// The list's checksum from MISSION_COUNT (`opaque_id`; 0: none reported).
    pub mission_id: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Listing {
        sends: u32,
        sent_at: Instant,
        resend_at: Instant,
    },
    Fetching {
        count: u16,
    },
    Finished,
}

/// One item request in flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Ask {
    /// Times it was sent.
    sends: u32,
    /// When it was last sent (a round-trip sample when `sends` is 1: Karn's rule).
    sent_at: Instant,
    resend_at: Instant,
}

/// The download state machine. [`Download::new`] queues MISSION_REQUEST_LIST.
#[derive(Debug)]
pub(crate) struct Download {
    list: MissionList,
    peers: Peers,
    partner: Partner,
    cfg: TransferConfig,
    state: State,
    rto: RetransmitTimer,
    window: Window,
    /// The last mission message from the vehicle.
    last_heard: Instant,
    /// When the count or the last new item arrived.
    last_progress: Instant,
    /// One slot per item of the count, filled as items arrive.
    slots: Vec<Option<MissionItem>>,
    received: usize,
    /// Requests in flight, by sequence number.
    asks: BTreeMap<u16, Ask>,
    /// The first item never requested.
    next_new: u16,
    /// When the last loss was taken into account (see [`Download::on_item_timeouts`]).
    loss_seen_at: Instant,
    /// When the last new item arrived.
    last_item_at: Option<Instant>,
    /// The measured time between items arriving back to back (the link's rate: how long each
    /// request queued ahead of another delays its answer), smoothed.
    item_gap: Duration,
    legacy_items: usize,
    retries: u32,
    /// The count's `opaque_id`.
    mission_id: u32,
    /// The progress, kept when the items move into the outcome.
    progress: Progress,
    outbox: VecDeque<MavMessage>,
    outcome: Option<Result<Downloaded, TransferError>>,
}

impl Download {
    /// Starts a download of the vehicle's mission (mission_type MISSION).
    #[cfg(test)]
    pub(crate) fn new(peers: Peers, cfg: TransferConfig, now: Instant) -> Download {
        Download::of_list(MissionList::Mission, peers, cfg, now)
    }

    /// Starts a download of the vehicle's `list`: every message carries its `mission_type`,
    /// and messages about another list are not about this download.
    pub(crate) fn of_list(
        list: MissionList,
        peers: Peers,
        cfg: TransferConfig,
        now: Instant,
    ) -> Download {
        let mut d = Download {
            list,
            peers,
            partner: Partner::new(peers),
            cfg,
            state: State::Listing {
                sends: 1,
                sent_at: now,
                resend_at: now + cfg.timeout,
            },
            rto: RetransmitTimer::new(cfg.min_item_timeout, cfg.item_timeout, cfg.timeout),
            window: Window::new(cfg.pipeline),
            last_heard: now,
            last_progress: now,
            slots: Vec::new(),
            received: 0,
            asks: BTreeMap::new(),
            next_new: 0,
            loss_seen_at: now,
            last_item_at: None,
            item_gap: Duration::ZERO,
            legacy_items: 0,
            retries: 0,
            mission_id: 0,
            progress: Progress::default(),
            outbox: VecDeque::new(),
            outcome: None,
        };
        d.queue_list();
        d
    }

    fn queue_list(&mut self) {
        self.outbox.push_back(MavMessage::MISSION_REQUEST_LIST(
            MISSION_REQUEST_LIST_DATA {
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                mission_type: self.list.mav_type(),
            },
        ));
    }

    fn queue_request(&mut self, seq: u16) {
        self.outbox
            .push_back(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                mission_type: self.list.mav_type(),
            }));
    }

    fn queue_ack(&mut self) {
        self.outbox
            .push_back(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                mission_type: self.list.mav_type(),
                opaque_id: 0,
            }));
    }

    /// The first item not received yet (for errors: where the download stands).
    fn first_missing(&self) -> u16 {
        let seq = self.slots.iter().position(Option::is_none);
        seq.map_or(self.slots.len(), |s| s) as u16
    }

    /// Requests new items while the window has room. Each waits the retransmission timeout
    /// plus the measured item gap for every request ahead of it: on a rate-capped radio the
    /// answers queue behind each other, and the 32nd answer of a burst comes a quarter of a
    /// second after the first.
    fn fill_window(&mut self, count: u16, now: Instant) {
        while self.asks.len() < usize::from(self.window.size()) && self.next_new < count {
            let seq = self.next_new;
            self.next_new += 1;
            self.queue_request(seq);
            let queued = self.item_gap.saturating_mul(self.asks.len() as u32);
            self.asks.insert(
                seq,
                Ask {
                    sends: 1,
                    sent_at: now,
                    resend_at: now + self.rto.timeout() + queued,
                },
            );
        }
    }

    fn finish(&mut self, result: Result<(), TransferError>) {
        self.progress = self.current_progress();
        self.state = State::Finished;
        let items = std::mem::take(&mut self.slots).into_iter().flatten();
        self.outcome = Some(result.map(|()| Downloaded {
            items: items.collect(),
            retries: self.retries,
            legacy_items: self.legacy_items,
            mission_id: self.mission_id,
        }));
    }

    fn current_progress(&self) -> Progress {
        let total = match self.state {
            State::Fetching { count } => usize::from(count),
            _ => self.received,
        };
        Progress {
            done: self.received,
            total,
            retries: self.retries,
        }
    }

    fn on_count(&mut self, count: u16, opaque_id: u32, now: Instant) {
        match self.state {
            State::Listing { sent_at, .. } => {
                self.mission_id = opaque_id;
                // The first round-trip sample, before any item is requested: the list
                // request's wait (1.5 s) outlasts a radio's round trip, so the count answers the
                // last request sent (an answer to an earlier one would have come before it).
                self.rto.sample(now.saturating_duration_since(sent_at));
                if count == 0 {
                    self.queue_ack();
                    self.finish(Ok(()));
                } else {
                    self.last_progress = now;
                    self.slots = vec![None; usize::from(count)];
                    self.state = State::Fetching { count };
                    self.fill_window(count, now);
                }
            }
            State::Fetching { count: first } if first != count => {
                self.finish(Err(TransferError::CountChanged { first, then: count }));
            }
            // The same count again answers a MISSION_REQUEST_LIST we repeated: nothing new.
            _ => {}
        }
    }

    fn on_item(&mut self, item: MissionItem, legacy: bool, now: Instant) {
        let State::Fetching { count } = self.state else {
            return;
        };
        let Some(ask) = self.asks.remove(&item.seq) else {
            if item.seq >= self.next_new {
                // Past what we asked for: we missed what we wanted (or the vehicle skipped
                // ahead). Ask for the first missing item again now.
                if let Some((&seq, ask)) = self.asks.iter_mut().next() {
                    ask.sends += 1;
                    ask.sent_at = now;
                    ask.resend_at = now + self.rto.timeout();
                    self.retries += 1;
                    self.queue_request(seq);
                }
            }
            // Else a stale duplicate of an item we hold (it answers a request we repeated).
            return;
        };
        if legacy {
            self.legacy_items += 1;
        }
        if ask.sends == 1 {
            // Karn: only a request sent once gives an unambiguous round trip. Items queued
            // behind others come later by their place in line: the round trip is what the
            // first of a burst sees, the gap what each one behind it adds.
            let ahead = self.asks.range(..item.seq).count() as u32;
            let rtt = now.saturating_duration_since(ask.sent_at);
            self.rto
                .sample(rtt.saturating_sub(self.item_gap.saturating_mul(ahead)));
            self.window.answered();
        }
        if let (Some(last), false) = (self.last_item_at, self.asks.is_empty()) {
            // Back to back (more were in flight): the gap measures the link's rate.
            let gap = now.saturating_duration_since(last);
            self.item_gap = (self.item_gap * 3 + gap) / 4;
        }
        self.last_item_at = Some(now);
        let seq = usize::from(item.seq);
        self.slots[seq] = Some(item);
        self.received += 1;
        self.last_progress = now;
        if self.received == usize::from(count) {
            self.queue_ack();
            self.finish(Ok(()));
        } else {
            self.fill_window(count, now);
        }
    }

    fn on_ack(&mut self, result: MavMissionResult) {
        match (result, self.state) {
            // A late ACK from an earlier operation.
            (MavMissionResult::MAV_MISSION_ACCEPTED, _) => {}
            // ArduPilot refuses to list while it is still finishing an upload (it defers its
            // final ACK); our next MISSION_REQUEST_LIST will find it ready.
            (MavMissionResult::MAV_MISSION_DENIED, State::Listing { .. }) => {
                tracing::debug!("vehicle busy (DENIED); will list again");
            }
            // Before the count, an INVALID_SEQUENCE can only answer a late item of an upload the
            // vehicle is still finishing, never our list request.
            (MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, State::Listing { .. }) => {
                tracing::debug!("ignoring an INVALID_SEQUENCE that answers an upload item");
            }
            (error, State::Listing { .. }) => self.finish(Err(TransferError::Rejected {
                result: error,
                context: AckContext::Request("MISSION_REQUEST_LIST"),
            })),
            (error, _) => {
                let seq = self.first_missing();
                self.finish(Err(TransferError::Rejected {
                    result: error,
                    context: AckContext::Download { seq },
                }))
            }
        }
    }

    fn on_list_timeout(&mut self, sends: u32, now: Instant) {
        if sends > self.cfg.retries {
            self.finish(Err(TransferError::NoAnswer {
                request: "MISSION_REQUEST_LIST",
                attempts: sends,
                timeout: self.cfg.timeout,
            }));
        } else {
            self.retries += 1;
            self.queue_list();
            self.state = State::Listing {
                sends: sends + 1,
                sent_at: now,
                resend_at: now + self.cfg.timeout,
            };
        }
    }

    /// Requests again every item whose wait has passed, or gives up on the first one that has
    /// used its retries with the vehicle silent (or making no progress) for the window.
    fn on_item_timeouts(&mut self, count: u16, now: Instant) {
        let due: Vec<(u16, Ask)> = (self.asks.iter())
            .filter(|(_, a)| now >= a.resend_at)
            .map(|(&seq, &a)| (seq, a))
            .collect();
        if due.is_empty() {
            return;
        }
        let silent = now.saturating_duration_since(self.last_heard);
        let stalled = now.saturating_duration_since(self.last_progress);
        let window = self.cfg.silence_window();
        if let Some(&(seq, ask)) = due.iter().find(|(_, a)| a.sends > self.cfg.item_retries) {
            let (total, attempts) = (count, ask.sends);
            if silent >= window {
                let waited = silent;
                return self.finish(Err(TransferError::ItemTimeout {
                    seq,
                    total,
                    attempts,
                    waited,
                }));
            }
            if stalled >= window {
                let waited = stalled;
                return self.finish(Err(TransferError::DownloadStalled {
                    seq,
                    total,
                    attempts,
                    waited,
                }));
            }
        }
        // One loss event for requests sent since the last one was seen (TCP's "once per
        // window"): the window halves once, however many requests a burst of loss caught.
        if due.iter().any(|(_, a)| a.sent_at >= self.loss_seen_at) {
            self.window.lost();
            self.loss_seen_at = now;
        }
        let wait = self.rto.timeout();
        for (seq, _) in due {
            if let Some(ask) = self.asks.get_mut(&seq) {
                ask.sends += 1;
                ask.sent_at = now;
                ask.resend_at = now + wait;
            }
            self.retries += 1;
            self.queue_request(seq);
        }
    }
}

impl Machine for Download {
    type Output = Downloaded;

    // MISSION_REQUEST and MISSION_ITEM are deprecated, but the protocol requires handling them.
    #[allow(deprecated)]
    fn handle(&mut self, input: Input<'_>, now: Instant) {
        if self.state == State::Finished {
            return;
        }
        let mission = self.list.mav_type();
        let heard = match input {
            Input::Message(from, msg) => is_mission_message(msg).then_some(from),
            Input::Item(from, _) => Some(from),
            Input::Tick => None,
        };
        if heard.is_some_and(|from| self.partner.is_vehicle(from)) {
            self.last_heard = now;
        }
        match input {
            // An item with a command (or frame) our dialect does not know: keep its numbers.
            Input::Item(from, raw) => {
                if raw.mission_type == self.list.number()
                    && self
                        .partner
                        .accepts(from, raw.target_system, raw.target_component)
                {
                    if !command_in_dialect(raw.item.command) {
                        tracing::warn!(
                            seq = raw.item.seq,
                            command = raw.item.command.0,
                            "the vehicle's mission holds a command our dialect does not know"
                        );
                    }
                    self.on_item(raw.item.clone(), !raw.int, now)
                }
            }
            Input::Message(from, msg) if self.partner.is_ours(from, msg, mission) => match msg {
                MavMessage::MISSION_COUNT(c) => self.on_count(c.count, c.opaque_id, now),
                MavMessage::MISSION_ITEM_INT(i) => self.on_item(item_from_mavlink(i), false, now),
                MavMessage::MISSION_ITEM(i) => self.on_item(item_from_legacy(i), true, now),
                MavMessage::MISSION_ACK(a) => self.on_ack(a.mavtype),
                _ => {}
            },
            Input::Message(..) => {}
            Input::Tick => match self.state {
                State::Listing {
                    sends, resend_at, ..
                } if now >= resend_at => self.on_list_timeout(sends, now),
                State::Fetching { count } => self.on_item_timeouts(count, now),
                _ => {}
            },
        }
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        match self.state {
            State::Listing { resend_at, .. } => Some(resend_at),
            State::Fetching { .. } => self.asks.values().map(|a| a.resend_at).min(),
            State::Finished => None,
        }
    }

    fn poll_outcome(&mut self) -> Option<Result<Downloaded, TransferError>> {
        self.outcome.take()
    }

    fn progress(&self) -> Progress {
        match self.state {
            State::Finished => self.progress,
            _ => self.current_progress(),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use mavlink::dialects::ardupilotmega::{
        MavMissionType, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
    };
    use mavlink::MavHeader;

    use super::*;
    use crate::link::convert::item_to_mavlink;
    use crate::link::testutil::{fence, mission, peers, rally, typed, vehicle_header};

    fn count(n: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    fn item(items: &[MissionItem], seq: u16) -> MavMessage {
        let data: MISSION_ITEM_INT_DATA =
            item_to_mavlink(&items[usize::from(seq)], 255, 190).unwrap();
        MavMessage::MISSION_ITEM_INT(data)
    }

    fn ack(result: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: result,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    fn drain(d: &mut Download) -> Vec<MavMessage> {
        std::iter::from_fn(|| d.poll_transmit()).collect()
    }

    fn feed(d: &mut Download, h: &MavHeader, m: MavMessage, now: Instant) -> Vec<MavMessage> {
        d.handle(Input::Message(h, &m), now);
        drain(d)
    }

    /// A download of `items` that has the count and item 0, requesting item 1.
    fn at_item_1(items: &[MissionItem], cfg: TransferConfig, t0: Instant) -> Download {
        let h = vehicle_header();
        let mut d = Download::new(peers(), cfg, t0);
        drain(&mut d);
        feed(&mut d, &h, count(items.len() as u16), t0);
        feed(&mut d, &h, item(items, 0), t0);
        d
    }

    fn requested(out: &[MavMessage]) -> Vec<u16> {
        out.iter()
            .filter_map(|m| match m {
                MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn downloads_in_order_and_acks() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(3);
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        assert!(matches!(
            &drain(&mut d)[..],
            [MavMessage::MISSION_REQUEST_LIST(_)]
        ));
        assert_eq!(requested(&feed(&mut d, &h, count(3), t0)), [0]);
        assert_eq!(requested(&feed(&mut d, &h, item(&items, 0), t0)), [1]);
        assert_eq!(requested(&feed(&mut d, &h, item(&items, 1), t0)), [2]);
        let out = feed(&mut d, &h, item(&items, 2), t0);
        assert!(
            matches!(&out[..], [MavMessage::MISSION_ACK(a)] if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        let got = d.poll_outcome().unwrap().unwrap();
        assert_eq!(got.items.len(), 3);
        assert_eq!(got.items[2].lat_e7(), items[2].lat_e7());
        assert_eq!(got.retries, 0);
        // The progress survives the items moving into the outcome.
        assert_eq!(d.progress().done, 3);
        assert_eq!(d.progress().total, 3);
    }

    #[test]
    fn the_count_s_checksum_is_kept() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(1);
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        let MavMessage::MISSION_COUNT(mut c) = count(1) else {
            unreachable!()
        };
        c.opaque_id = 0x5eed_f00d;
        feed(&mut d, &h, MavMessage::MISSION_COUNT(c), t0);
        feed(&mut d, &h, item(&items, 0), t0);
        assert_eq!(d.poll_outcome().unwrap().unwrap().mission_id, 0x5eed_f00d);
    }

    #[test]
    fn an_empty_mission_is_acked_at_once() {
        let t0 = Instant::now();
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        let out = feed(&mut d, &vehicle_header(), count(0), t0);
        assert!(matches!(&out[..], [MavMessage::MISSION_ACK(_)]));
        assert!(d.poll_outcome().unwrap().unwrap().items.is_empty());
    }

    #[test]
    fn re_requests_after_the_item_timeout_then_gives_up() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let cfg = TransferConfig::default();
        let mut d = Download::new(peers(), cfg, t0);
        drain(&mut d);
        // A radio's 0.6 s round trip: the wait starts at SRTT + 4·RTTVAR = 1.8 s, capped at the
        // 1.5 s timeout (the protocol's 250 ms would ask for every item three times).
        let t1 = t0 + Duration::from_millis(600);
        feed(&mut d, &h, count(2), t1);
        assert_eq!(d.deadline(), Some(t1 + Duration::from_millis(1500)));
        let mut requests = 1;
        let mut at = t1;
        while d.deadline().is_some() {
            at = d.deadline().unwrap();
            d.handle(Input::Tick, at);
            requests += requested(&drain(&mut d)).len();
        }
        // A silent vehicle: a request every 1.5 s until both 1 + 5 requests went out and 7.5 s
        // passed without a mission message from it (at the first deadline after both: 9 s).
        assert_eq!(requests, 6);
        assert_eq!(at - t1, Duration::from_millis(9000));
        let err = d.poll_outcome().unwrap().unwrap_err();
        assert!(matches!(
            err,
            TransferError::ItemTimeout {
                seq: 0,
                total: 2,
                attempts: 6,
                ..
            }
        ));
        assert!(err.to_string().contains("after 6 requests"), "{err}");
    }

    #[test]
    fn before_any_answer_the_protocol_s_item_timeout_applies() {
        // The count of a repeated list request gives the first sample from the last one sent.
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        let relisted = d.deadline().unwrap();
        d.handle(Input::Tick, relisted);
        assert!(matches!(
            &drain(&mut d)[..],
            [MavMessage::MISSION_REQUEST_LIST(_)]
        ));
        let t1 = relisted + Duration::from_millis(2);
        feed(&mut d, &h, count(2), t1);
        // 2 ms + 4 × 1 ms, under the 20 ms floor.
        assert_eq!(d.deadline(), Some(t1 + Duration::from_millis(20)));
    }

    /// A download with ArduPilot's pipelining.
    fn pipelined() -> TransferConfig {
        TransferConfig::default().for_autopilot(3)
    }

    #[test]
    fn pipelines_requests_within_the_window_and_keeps_items_by_seq() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(20);
        let mut d = Download::new(peers(), pipelined(), t0);
        drain(&mut d);
        // The initial window: 8 requests at once.
        assert_eq!(
            requested(&feed(&mut d, &h, count(20), t0)),
            (0..8).collect::<Vec<_>>()
        );
        // Answers out of order are kept; each grows the window by one, so two new requests
        // follow each answer.
        assert_eq!(requested(&feed(&mut d, &h, item(&items, 3), t0)), [8, 9]);
        assert_eq!(requested(&feed(&mut d, &h, item(&items, 0), t0)), [10, 11]);
        // A duplicate changes nothing.
        assert!(feed(&mut d, &h, item(&items, 3), t0).is_empty());
        let mut pending: Vec<u16> = (1..20).filter(|s| *s != 3).collect();
        pending.reverse();
        while let Some(seq) = pending.pop() {
            feed(&mut d, &h, item(&items, seq), t0);
        }
        let got = d.poll_outcome().unwrap().unwrap();
        assert_eq!(
            got.items.iter().map(|i| i.seq).collect::<Vec<_>>(),
            (0..20).collect::<Vec<_>>()
        );
        assert_eq!(got.retries, 0);
    }

    #[test]
    fn a_lost_item_in_the_pipeline_is_asked_again_alone_and_halves_the_window() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(40);
        let mut d = Download::new(peers(), pipelined(), t0);
        drain(&mut d);
        feed(&mut d, &h, count(40), t0);
        // Items 1..8 answered, item 0 lost: the window grew to 15 meanwhile.
        let t1 = t0 + Duration::from_millis(2);
        let mut asked: Vec<u16> = (0..8).collect();
        for seq in 1..8 {
            asked.extend(requested(&feed(&mut d, &h, item(&items, seq), t1)));
        }
        assert_eq!(asked, (0..22).collect::<Vec<_>>());
        // Only item 0 is due first (the count came at once: the 20 ms floor).
        let due = d.deadline().unwrap();
        assert_eq!(due, t0 + Duration::from_millis(20));
        d.handle(Input::Tick, due);
        assert_eq!(requested(&drain(&mut d)), [0]);
        assert_eq!(d.window.size(), 7);
        for seq in 0..40 {
            if !(1..8).contains(&seq) {
                feed(&mut d, &h, item(&items, seq), due);
            }
        }
        let got = d.poll_outcome().unwrap().unwrap();
        assert_eq!(got.items.len(), 40);
        assert_eq!(got.retries, 1);
    }

    #[test]
    fn only_ardupilot_gets_pipeline() {
        let cfg = TransferConfig::default();
        assert_eq!(cfg.pipeline, 1);
        assert_eq!(cfg.for_autopilot(3).pipeline, 32);
        // PX4 (12) and the rest: one at a time, even when configured otherwise.
        let wide = TransferConfig {
            pipeline: 64,
            ..cfg
        };
        assert_eq!(wide.for_autopilot(12).pipeline, 1);
        assert_eq!(wide.for_autopilot(3).pipeline, 64);
        let mut d = Download::new(peers(), cfg.for_autopilot(12), Instant::now());
        drain(&mut d);
        let out = feed(&mut d, &vehicle_header(), count(5), Instant::now());
        assert_eq!(requested(&out), [0]);
    }

    #[test]
    fn a_live_vehicle_is_not_abandoned_after_five_losses() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(3);
        let cfg = TransferConfig {
            min_item_timeout: Duration::from_millis(250),
            ..TransferConfig::default()
        };
        let mut d = Download::new(peers(), cfg, t0);
        drain(&mut d);
        feed(&mut d, &h, count(3), t0);
        feed(&mut d, &h, item(&items, 0), t0);
        // Item 1 is lost 12 times in a row (3 s): more than 5 retries, less than the window.
        let mut now = t0;
        for _ in 0..12 {
            now = d.deadline().unwrap();
            d.handle(Input::Tick, now);
            assert_eq!(requested(&drain(&mut d)), [1]);
        }
        assert!(d.poll_outcome().is_none());
        feed(&mut d, &h, item(&items, 1), now);
        feed(&mut d, &h, item(&items, 2), now);
        assert_eq!(d.poll_outcome().unwrap().unwrap().retries, 12);
    }

    #[test]
    fn a_vehicle_that_answers_item_0_forever_fails_after_the_window_without_progress() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(3);
        let mut d = at_item_1(&items, TransferConfig::default(), t0);
        // Every request for item 1 is answered with item 0: traffic, no progress.
        let (mut now, mut requests, mut outcome) = (t0, 1, None);
        while outcome.is_none() {
            now = d.deadline().unwrap();
            d.handle(Input::Tick, now);
            requests += requested(&drain(&mut d)).len();
            feed(&mut d, &h, item(&items, 0), now);
            outcome = d.poll_outcome();
            // Not a moment before the window.
            assert!(outcome.is_none() || now >= t0 + Duration::from_millis(7500));
        }
        assert_eq!(now - t0, Duration::from_millis(7500));
        let err = outcome.unwrap().unwrap_err();
        assert!(
            matches!(
                err,
                TransferError::DownloadStalled {
                    seq: 1,
                    total: 3,
                    ..
                }
            ),
            "{err}"
        );
        assert!(!err.is_silence());
        assert!(requests > 6);
    }

    #[test]
    fn another_ground_station_s_items_are_not_ours_once_the_vehicle_serves_us() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(3);
        let to_other_gcs = |m: MavMessage| match m {
            MavMessage::MISSION_ITEM_INT(mut i) => {
                i.target_component = 0;
                MavMessage::MISSION_ITEM_INT(i)
            }
            MavMessage::MISSION_ACK(mut a) => {
                a.target_component = 0;
                MavMessage::MISSION_ACK(a)
            }
            other => other,
        };
        let mut d = at_item_1(&items, TransferConfig::default(), t0);
        // Item 1 and a DENIED meant for a GCS at 255/0: not ours.
        let mut other = items[1].clone();
        other.alt_m += 50.0;
        let wrong = to_other_gcs(item(&[items[0].clone(), other], 1));
        assert!(feed(&mut d, &h, wrong, t0).is_empty());
        feed(
            &mut d,
            &h,
            to_other_gcs(ack(MavMissionResult::MAV_MISSION_DENIED)),
            t0,
        );
        assert!(d.poll_outcome().is_none());
        feed(&mut d, &h, item(&items, 1), t0);
        feed(&mut d, &h, item(&items, 2), t0);
        let got = d.poll_outcome().unwrap().unwrap();
        assert_eq!(got.items[1].alt_m, items[1].alt_m);
    }

    #[test]
    fn the_item_timeout_adapts_to_the_round_trip() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(12);
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        feed(&mut d, &h, count(12), t0);
        let mut now = t0;
        for seq in 0..10 {
            // Every item answers after 2 ms.
            now += Duration::from_millis(2);
            feed(&mut d, &h, item(&items, seq), now);
        }
        // RTO ≈ SRTT + 4·RTTVAR, far below 250 ms but not below the 20 ms floor.
        assert_eq!(d.deadline(), Some(now + Duration::from_millis(20)));
        let cfg = TransferConfig {
            min_item_timeout: Duration::from_millis(250),
            ..TransferConfig::default()
        };
        let mut d = Download::new(peers(), cfg, t0);
        drain(&mut d);
        feed(&mut d, &h, count(12), t0);
        feed(&mut d, &h, item(&items, 0), t0 + Duration::from_millis(2));
        assert_eq!(d.deadline(), Some(t0 + Duration::from_millis(252)));
    }

    #[test]
    fn out_of_sequence_items_are_dropped_and_the_expected_one_requested() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(3);
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        feed(&mut d, &h, count(3), t0);
        assert_eq!(requested(&feed(&mut d, &h, item(&items, 2), t0)), [0]);
        assert_eq!(requested(&feed(&mut d, &h, item(&items, 0), t0)), [1]);
        // A late duplicate of item 0 changes nothing.
        assert!(feed(&mut d, &h, item(&items, 0), t0).is_empty());
        feed(&mut d, &h, item(&items, 1), t0);
        feed(&mut d, &h, item(&items, 2), t0);
        let got = d.poll_outcome().unwrap().unwrap();
        assert_eq!(
            got.items.iter().map(|i| i.seq).collect::<Vec<_>>(),
            [0, 1, 2]
        );
    }

    #[test]
    fn lists_again_and_survives_a_busy_vehicle() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        assert!(feed(&mut d, &h, ack(MavMissionResult::MAV_MISSION_DENIED), t0).is_empty());
        let at = d.deadline().unwrap();
        d.handle(Input::Tick, at);
        assert!(matches!(
            &drain(&mut d)[..],
            [MavMessage::MISSION_REQUEST_LIST(_)]
        ));
        feed(&mut d, &h, count(1), at);
        // The answer to the first list arrives too: same count, ignored.
        assert!(feed(&mut d, &h, count(1), at).is_empty());
        feed(&mut d, &h, item(&mission(1), 0), at);
        assert_eq!(d.poll_outcome().unwrap().unwrap().retries, 1);
    }

    #[test]
    fn errors_and_changed_counts_fail() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        feed(&mut d, &h, count(3), t0);
        feed(&mut d, &h, count(4), t0);
        assert!(matches!(
            d.poll_outcome().unwrap(),
            Err(TransferError::CountChanged { first: 3, then: 4 })
        ));

        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        drain(&mut d);
        feed(&mut d, &h, count(3), t0);
        feed(
            &mut d,
            &h,
            ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
            t0,
        );
        let err = d.poll_outcome().unwrap().unwrap_err().to_string();
        assert!(
            err.contains("INVALID_SEQUENCE") && err.contains("item 0"),
            "{err}"
        );

        let mut d = Download::new(peers(), TransferConfig::default(), t0);
        while d.deadline().is_some() {
            let at = d.deadline().unwrap();
            d.handle(Input::Tick, at);
        }
        assert!(matches!(
            d.poll_outcome().unwrap(),
            Err(TransferError::NoAnswer {
                request: "MISSION_REQUEST_LIST",
                attempts: 6,
                ..
            })
        ));
    }

    #[test]
    fn a_command_the_dialect_does_not_know_is_kept_and_the_download_completes() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(3);
        let mut d = at_item_1(&items, TransferConfig::default(), t0);
        let mut odd = items[1].clone();
        odd.command = crate::mission::Command(65_000);
        let raw = crate::link::convert::RawItem {
            item: odd,
            target_system: 255,
            target_component: 190,
            mission_type: 0,
            int: true,
        };
        d.handle(Input::Item(&h, &raw), t0);
        assert_eq!(requested(&drain(&mut d)), [2]);
        feed(&mut d, &h, item(&items, 2), t0);
        let got = d.poll_outcome().unwrap().unwrap();
        assert_eq!(got.items[1].command.0, 65_000);
        assert_eq!(got.items[1].lat_e7(), items[1].lat_e7());
    }

    #[test]
    fn a_fence_download_ignores_the_mission_and_survives_loss() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = fence();
        let n = items.len() as u16;
        let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let mut d = Download::of_list(MissionList::Fence, peers(), TransferConfig::default(), t0);
        assert!(
            matches!(&drain(&mut d)[..], [MavMessage::MISSION_REQUEST_LIST(l)] if l.mission_type == fence_t)
        );
        // The mission's count and items are not the fence's.
        assert!(feed(&mut d, &h, count(3), t0).is_empty());
        let out = feed(&mut d, &h, typed(count(n), fence_t), t0);
        assert!(
            matches!(&out[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 0 && r.mission_type == fence_t)
        );
        assert!(feed(&mut d, &h, item(&mission(1), 0), t0).is_empty());
        let mut now = t0;
        for seq in 0..n {
            if seq == 2 {
                // Item 2 is lost twice: requested again, typed.
                for _ in 0..2 {
                    now = d.deadline().unwrap();
                    d.handle(Input::Tick, now);
                    let again = drain(&mut d);
                    assert!(
                        matches!(&again[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 2 && r.mission_type == fence_t)
                    );
                }
            }
            feed(&mut d, &h, typed(item(&items, seq), fence_t), now);
        }
        let got = d.poll_outcome().unwrap().unwrap();
        assert_eq!(got.items.len(), items.len());
        assert_eq!(got.retries, 2);
        assert_eq!(got.items[7].command.0, 5004);
        assert_eq!(got.items[7].params[0], 30.0);
    }

    #[test]
    fn a_rally_download_acks_with_the_rally_type_and_reads_raw_items_of_its_type() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = rally();
        let rally_t = MavMissionType::MAV_MISSION_TYPE_RALLY;
        let mut d = Download::of_list(MissionList::Rally, peers(), TransferConfig::default(), t0);
        drain(&mut d);
        feed(&mut d, &h, typed(count(2), rally_t), t0);
        // A raw item of the mission is not ours; one of the rally list is.
        let mut raw = crate::link::convert::RawItem {
            item: items[0].clone(),
            target_system: 255,
            target_component: 190,
            mission_type: 0,
            int: true,
        };
        d.handle(Input::Item(&h, &raw), t0);
        assert!(drain(&mut d).is_empty());
        raw.mission_type = 2;
        d.handle(Input::Item(&h, &raw), t0);
        assert_eq!(requested(&drain(&mut d)), [1]);
        let out = feed(&mut d, &h, typed(item(&items, 1), rally_t), t0);
        assert!(matches!(&out[..], [MavMessage::MISSION_ACK(a)] if a.mission_type == rally_t));
        assert_eq!(d.poll_outcome().unwrap().unwrap().items.len(), 2);
    }
}
