//! Mission upload, ground-station side, as a sans-IO state machine.
//!
//! MISSION_COUNT goes out and is sent again every `timeout` until the vehicle requests item 0
//! (at most `retries` times; a request for another item before it is an earlier transfer's).
//! From then on the vehicle drives: every MISSION_REQUEST_INT (and legacy MISSION_REQUEST) is
//! answered with the MISSION_ITEM_INT it asks for, in whatever order, repeats included. With
//! ArduPilot ([`TransferConfig::pipeline`] above 1) the items are streamed: up to a window of
//! items goes out ahead of the requests, since ArduPilot takes the next item whether or not it
//! asked for it yet; each request then confirms the items before it, a repeated request or an
//! INVALID_SEQUENCE (an item that arrived before a lost one) sends the missing item again, and
//! the items sent before it again after it (go-back-N). Over a radio with a 0.6 s round trip
//! this is the difference between one item per round trip (100 items: 65 s) and the radio's
//! byte rate (4 s). Every other autopilot gets nothing unasked. The transfer ends with the
//! vehicle's MISSION_ACK, or with `retries × timeout` without any mission message from the
//! vehicle. If that silence comes after every item was delivered, the final ACK was probably
//! lost: the upload is reported as delivered but unacknowledged, and the readback decides.
//!
//! The transfer is bounded by progress, not by traffic: once the same window passes without a
//! request for a new item, a vehicle that kept asking for items already sent (more than
//! `2 × retries` times since its last new item: item 0 forever) fails with
//! [`TransferError::UploadStalled`], which is not worth starting again; one that asked fewer
//! times (our answers were lost on a bad link) counts as silent, and is started again. Once the
//! vehicle has started asking for this upload's items, a request beyond the count or an ACCEPTED
//! before every item was sent fails at once ([`TransferError::BeyondCount`],
//! [`TransferError::EarlyAccept`]): retrying cannot make that vehicle's answer right (streaming,
//! an ACCEPTED after every item was sent but before the request for the last one counts as
//! unacknowledged: the requests may have been lost, and the readback decides). Before its first
//! request such messages may be stale answers to an earlier transfer, and are ignored.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
};

use super::convert::{is_mission_message, item_to_mavlink};
use super::error::{AckContext, TransferError};
use super::list::MissionList;
use super::machine::{Input, Machine, Partner, Peers, Progress, TransferConfig, Window};
use crate::mission::MissionItem;

/// How an upload ended when it did not fail.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct UploadOutcome {
    /// Whether the vehicle's MISSION_ACK (ACCEPTED) arrived; `false` when every item was delivered
    /// but the ACK was lost (only a readback can tell whether the vehicle stored the mission).
    pub acknowledged: bool,
    /// Items sent (one per request answered, repeats included).
    pub items_sent: usize,
    /// Requests for an item already sent once (the vehicle's retries).
    pub repeats: u32,
    /// MISSION_COUNT messages sent again.
    pub count_resends: u32,
    /// INVALID_SEQUENCE ACKs tolerated because they answered a repeated item.
    pub(crate) invalid_sequence_tolerated: u32,
    /// The mission checksum of the accepting MISSION_ACK (`opaque_id`; 0: none reported).
    pub(crate) mission_id: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// MISSION_COUNT sent `sends` times; no request yet.
    Announcing {
        sends: u32,
        resend_at: Instant,
    },
    /// The vehicle is requesting items; give up at `silence_until` (no mission message) or at
    /// `progress_until` (no new item asked for).
    Transferring {
        silence_until: Instant,
        progress_until: Instant,
    },
    Finished,
}

/// The upload state machine. Create it with [`Upload::new`]; it queues MISSION_COUNT at once.
#[derive(Debug)]
pub(crate) struct Upload {
    list: MissionList,
    peers: Peers,
    partner: Partner,
    cfg: TransferConfig,
    wire: Vec<MISSION_ITEM_INT_DATA>,
    items: Vec<MissionItem>,
    times_sent: Vec<u32>,
    /// When each item was last sent.
    sent_at: Vec<Option<Instant>>,
    delivered: usize,
    last_sent: Option<u16>,
    /// The highest item the vehicle has requested: it holds every item before it.
    asked: Option<u16>,
    /// Items sent ahead of the vehicle's requests (ArduPilot, see the module documentation).
    streaming: bool,
    /// The first item never sent.
    next_new: u16,
    /// Items ahead of the vehicle's requests, at most.
    window: Window,
    /// The item sent again at once after an INVALID_SEQUENCE (once per item).
    fast_resent: Option<u16>,
    /// When the last request arrived (streaming: a repeat crossing a copy sent after it).
    asked_at: Instant,
    /// Requests for items already sent since the last new one.
    repeats_since_progress: u32,
    /// The last mission message from the vehicle.
    last_heard: Instant,
    state: State,
    /// With a readback to follow: how long to wait for the final ACK once every item was
    /// delivered, instead of the whole silence window.
    ack_grace: Option<Duration>,
    outbox: VecDeque<MavMessage>,
    outcome: Option<Result<UploadOutcome, TransferError>>,
    stats: UploadOutcome,
    /// An INVALID_SEQUENCE no resend of ours explains, and when it becomes final: see
    /// [`Upload::doubt`].
    doubted: Option<(TransferError, Instant)>,
}

/// The most repeats of items already sent, within one window without a new item, that still
/// count as a bad link rather than a stuck vehicle: `2 × retries` (10 by default). ArduPilot asks
/// again once a second and gives up after 8 s, PX4 after its own few retries, so over a link that
/// loses our answers neither repeats more than about 7 times in the 7.5 s window; a vehicle
/// asking for item 0 forever repeats with every answer.
fn stall_repeats(cfg: TransferConfig) -> u32 {
    cfg.retries.saturating_mul(2)
}

impl Upload {
    /// Prepares the upload of the mission `items` (seq 0, 1, 2, ...) and queues MISSION_COUNT.
    #[cfg(test)]
    pub(crate) fn new(
        items: Vec<MissionItem>,
        peers: Peers,
        cfg: TransferConfig,
        now: Instant,
    ) -> Result<Upload, TransferError> {
        Upload::of_list(MissionList::Mission, items, peers, cfg, now)
    }

    /// Prepares the upload of `items` (seq 0, 1, 2, ...) as the vehicle's `list` and queues
    /// MISSION_COUNT; every message carries that list's `mission_type`.
    pub(crate) fn of_list(
        list: MissionList,
        items: Vec<MissionItem>,
        peers: Peers,
        cfg: TransferConfig,
        now: Instant,
    ) -> Result<Upload, TransferError> {
        if items.len() > usize::from(u16::MAX) {
            return Err(TransferError::TooLong(items.len()));
        }
        if let Some((index, item)) = items
            .iter()
            .enumerate()
            .find(|(i, item)| usize::from(item.seq) != *i)
        {
            return Err(TransferError::BadSequence {
                index,
                seq: item.seq,
            });
        }
        let wire = items
            .iter()
            .map(|item| {
                item_to_mavlink(item, peers.target_system, peers.target_component).map(|mut w| {
                    w.mission_type = list.mav_type();
                    w
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut upload = Upload {
            list,
            peers,
            partner: Partner::new(peers),
            cfg,
            times_sent: vec![0; items.len()],
            sent_at: vec![None; items.len()],
            wire,
            items,
            delivered: 0,
            last_sent: None,
            asked: None,
            streaming: cfg.pipeline > 1,
            next_new: 0,
            window: Window::new(cfg.pipeline),
            fast_resent: None,
            asked_at: now,
            repeats_since_progress: 0,
            last_heard: now,
            state: State::Announcing {
                sends: 1,
                resend_at: now + cfg.timeout,
            },
            ack_grace: None,
            outbox: VecDeque::new(),
            outcome: None,
            doubted: None,
            stats: UploadOutcome {
                acknowledged: false,
                items_sent: 0,
                repeats: 0,
                count_resends: 0,
                invalid_sequence_tolerated: 0,
                mission_id: 0,
            },
        };
        upload.queue_count();
        Ok(upload)
    }

    /// When a readback follows, a lost final ACK need not cost the whole silence window: once
    /// every item was delivered, `grace` without a mission message from the vehicle ends the
    /// upload as delivered-but-unacknowledged (the readback then runs while still answering any
    /// late item request, see [`super::readback::Readback`]).
    pub(crate) fn with_ack_grace(mut self, grace: Duration) -> Upload {
        self.ack_grace = Some(grace);
        self
    }

    /// The items as sent on the wire (for answering late requests during a readback).
    pub(crate) fn wire_items(&self) -> &[MISSION_ITEM_INT_DATA] {
        &self.wire
    }

    fn quiet_deadline(&self, now: Instant) -> Instant {
        match self.ack_grace {
            Some(grace) if self.all_delivered() => now + grace,
            _ => now + self.cfg.silence_window(),
        }
    }

    fn queue_count(&mut self) {
        self.outbox
            .push_back(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: self.items.len() as u16,
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                mission_type: self.list.mav_type(),
                opaque_id: 0,
            }));
    }

    fn finish(&mut self, result: Result<(), TransferError>) {
        self.state = State::Finished;
        self.outcome = Some(result.map(|()| self.stats.clone()));
    }

    /// Whether the vehicle has every item: each one sent and, when streaming, the last one
    /// requested (the vehicle asks for items in order, so it holds all before it).
    fn all_delivered(&self) -> bool {
        let n = self.items.len();
        self.delivered == n && (!self.streaming || n == 0 || self.asked == Some((n - 1) as u16))
    }

    /// Items the vehicle is known to hold or to have asked for (for progress and errors).
    fn confirmed(&self) -> usize {
        if self.streaming {
            self.asked
                .map_or(0, |a| usize::from(a) + 1)
                .min(self.delivered)
        } else {
            self.delivered
        }
    }

    fn send_item(&mut self, seq: u16, now: Instant) {
        let i = usize::from(seq);
        if self.times_sent[i] == 0 {
            self.delivered += 1;
        }
        self.times_sent[i] += 1;
        self.sent_at[i] = Some(now);
        self.stats.items_sent += 1;
        self.last_sent = Some(seq);
        self.next_new = self.next_new.max(seq + 1);
        self.outbox
            .push_back(MavMessage::MISSION_ITEM_INT(self.wire[i].clone()));
    }

    fn on_request(&mut self, seq: u16, now: Instant) {
        if self.doubted.take().is_some() {
            // The vehicle asks on: the INVALID_SEQUENCE answered a copy of an item the link
            // duplicated or delayed, and the vehicle waits for the one it wants.
            self.stats.invalid_sequence_tolerated += 1;
        }
        if usize::from(seq) >= self.wire.len() {
            if let State::Transferring { .. } = self.state {
                return self.finish(Err(TransferError::BeyondCount {
                    seq,
                    count: self.items.len(),
                }));
            }
            // Before the vehicle asked for any of our items: a stale transfer on its side, not
            // ours to answer; its own timeout will sort it out.
            tracing::warn!(
                seq,
                count = self.items.len(),
                "vehicle requested an item beyond the mission"
            );
            return;
        }
        if seq != 0 && matches!(self.state, State::Announcing { .. }) {
            // Every transfer starts at item 0: a request for another before any request of
            // ours is the vehicle still serving an earlier attempt (whose COUNT we gave up
            // on). Answering it would let that transfer finish with our items under its count;
            // our MISSION_COUNT, sent again, starts it over.
            tracing::debug!(seq, "ignoring a request of an earlier transfer");
            return;
        }
        let new_item = if self.streaming {
            self.asked.is_none_or(|a| seq > a)
        } else {
            self.times_sent[usize::from(seq)] == 0
        };
        if self.streaming && self.asked.is_some_and(|a| seq < a) {
            // A stale repeat of a request the vehicle has moved past (its 1 s timer crossed
            // our resend): answering it would only draw an INVALID_SEQUENCE.
            return;
        }
        let needs_sending = !self.streaming || self.stream_needs(seq, new_item);
        if new_item {
            if let (true, Some(before)) = (self.streaming, self.asked) {
                // The request for `seq` confirms every item from the last one asked for.
                for _ in before..seq {
                    self.window.answered();
                }
            }
            self.asked = Some(seq);
            self.fast_resent = None;
            self.repeats_since_progress = 0;
        } else {
            self.stats.repeats += 1;
            self.repeats_since_progress += 1;
        }
        self.asked_at = now;
        if needs_sending {
            if self.streaming && self.times_sent[usize::from(seq)] > 0 {
                self.window.lost();
            }
            self.send_item(seq, now);
        }
        if self.streaming {
            self.send_ahead(seq, now);
        }
        let progress_until = match self.state {
            State::Transferring { progress_until, .. } if !new_item => progress_until,
            _ => self.quiet_deadline(now),
        };
        self.state = State::Transferring {
            silence_until: self.quiet_deadline(now),
            progress_until,
        };
    }

    /// Streaming: whether the vehicle's request for `seq` needs an answer. On a link that keeps
    /// order an item arrives after every item sent before it, so:
    /// * a first request for an item sent after the last copy of the one before it needs
    ///   nothing (it is on its way, behind that copy); one sent before that copy reached the
    ///   vehicle first and was refused (INVALID_SEQUENCE), or was lost with it: send it again;
    /// * a repeated request (ArduPilot asks again after 1 s without the item) needs a copy
    ///   unless one went out since its previous request: that copy and this request crossed,
    ///   and answering both would only queue duplicates on a slow radio.
    fn stream_needs(&self, seq: u16, first_request: bool) -> bool {
        let i = usize::from(seq);
        let Some(sent) = self.sent_at[i] else {
            return true;
        };
        if first_request {
            i > 0 && self.sent_at[i - 1].is_some_and(|before| sent < before)
        } else {
            sent <= self.asked_at
        }
    }

    /// Streaming: sends the items within the window ahead of `asked` that are not on their way:
    /// new ones, and (go-back-N) those sent before the last copy of the item ahead of them.
    fn send_ahead(&mut self, asked: u16, now: Instant) {
        let end = (self.wire.len() as u16).min(asked.saturating_add(self.window.size()));
        for seq in asked.saturating_add(1)..end {
            let i = usize::from(seq);
            let behind = self.sent_at[i - 1]
                .is_some_and(|before| self.sent_at[i].is_none_or(|sent| sent < before));
            if self.sent_at[i].is_none() || behind {
                self.send_item(seq, now);
            }
        }
    }

    fn on_ack(&mut self, result: MavMissionResult, opaque_id: u32, now: Instant) {
        match result {
            MavMissionResult::MAV_MISSION_ACCEPTED => {
                // Every item sent (streaming: the request for the last one may have been lost
                // while the item itself arrived).
                if self.delivered == self.items.len() {
                    // Streaming, an ACCEPTED before the request for the last item is either
                    // those requests lost or a vehicle that accepts early: unacknowledged, and
                    // the readback decides.
                    self.stats.acknowledged = self.all_delivered();
                    self.stats.mission_id = opaque_id;
                    if !self.stats.acknowledged {
                        tracing::info!(
                            asked = ?self.asked,
                            total = self.items.len(),
                            "ACCEPTED before the last item was asked for: the readback decides"
                        );
                    }
                    self.finish(Ok(()));
                } else if let State::Transferring { .. } = self.state {
                    // The vehicle is serving this upload and calls it complete without having
                    // asked for everything.
                    self.finish(Err(TransferError::EarlyAccept {
                        delivered: self.confirmed(),
                        total: self.items.len(),
                    }));
                } else {
                    // Before the vehicle asked for any item, an ACCEPTED cannot be about this
                    // upload (a late ACK of an earlier one): ignore it.
                    tracing::debug!(
                        delivered = self.delivered,
                        total = self.items.len(),
                        "ignoring an early MISSION_ACK ACCEPTED"
                    );
                }
            }
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
                if self.streaming && matches!(self.state, State::Transferring { .. }) =>
            {
                // An item sent ahead reached the vehicle before the one it waits for (lost or
                // delayed): send that one again at once, once, rather than wait for its 1 s
                // re-request.
                self.stats.invalid_sequence_tolerated += 1;
                if let Some(wanted) = self.asked.filter(|a| self.fast_resent != Some(*a)) {
                    self.fast_resent = Some(wanted);
                    self.window.lost();
                    self.send_item(wanted, now);
                    self.send_ahead(wanted, now);
                }
            }
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE if self.answered_a_resend() => {
                // A late answer to a request the vehicle had already repeated reached it after it
                // moved on (ArduPilot answers that with INVALID_SEQUENCE): it waits for the item it
                // wants and will request it again.
                self.stats.invalid_sequence_tolerated += 1;
                if let State::Transferring { progress_until, .. } = self.state {
                    self.state = State::Transferring {
                        silence_until: self.quiet_deadline(now),
                        progress_until,
                    };
                }
            }
            error => {
                // Streaming, the vehicle refuses the item it waits for, not the last one sent.
                let refused = if self.streaming {
                    self.asked
                } else {
                    self.last_sent
                };
                let context = match refused {
                    Some(seq) => AckContext::Item {
                        seq,
                        command: self.items[usize::from(seq)].command,
                    },
                    None => AckContext::Request("MISSION_COUNT"),
                };
                let rejected = TransferError::Rejected {
                    result: error,
                    context,
                };
                if error == MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
                    && matches!(self.state, State::Transferring { .. })
                {
                    self.doubt(rejected, now);
                } else {
                    self.finish(Err(rejected));
                }
            }
        }
    }

    /// An INVALID_SEQUENCE during the transfer that no resend of ours explains: a link that
    /// duplicates or delays datagrams delivers a copy of an item after the vehicle moved on, and
    /// ArduPilot answers it so but keeps the transfer (MissionItemProtocol::handle_mission_item
    /// returns without resetting). So it is final only if the vehicle asks for nothing more
    /// within `timeout` (ArduPilot asks again within 1 s); a request clears it.
    fn doubt(&mut self, rejected: TransferError, now: Instant) {
        if self.doubted.is_none() {
            self.doubted = Some((rejected, now + self.cfg.timeout));
        }
    }

    fn answered_a_resend(&self) -> bool {
        self.stats.repeats > 0 || self.stats.count_resends > 0
    }
}

impl Machine for Upload {
    type Output = UploadOutcome;

    // MISSION_REQUEST and MISSION_ITEM are deprecated, but the protocol requires handling them.
    #[allow(deprecated)]
    fn handle(&mut self, input: Input<'_>, now: Instant) {
        if self.state == State::Finished {
            return;
        }
        if let Input::Message(from, msg) = input {
            if is_mission_message(msg) && self.partner.is_vehicle(from) {
                self.last_heard = now;
            }
        }
        match input {
            Input::Message(from, msg) if self.partner.is_ours(from, msg, self.list.mav_type()) => {
                match msg {
                    MavMessage::MISSION_REQUEST_INT(r) => self.on_request(r.seq, now),
                    // Deprecated, but ArduPilot still sends it during uploads; the answer is the
                    // same MISSION_ITEM_INT.
                    MavMessage::MISSION_REQUEST(r) => self.on_request(r.seq, now),
                    MavMessage::MISSION_ACK(a) => self.on_ack(a.mavtype, a.opaque_id, now),
                    _ => {}
                }
            }
            Input::Message(..) => {}
            Input::Item(..) => {}
            Input::Tick if self.doubted.as_ref().is_some_and(|(_, at)| now >= *at) => {
                if let Some((rejected, _)) = self.doubted.take() {
                    self.finish(Err(rejected));
                }
            }
            Input::Tick => match self.state {
                State::Announcing { sends, resend_at } if now >= resend_at => {
                    if sends > self.cfg.retries {
                        self.finish(Err(TransferError::NoAnswer {
                            request: "MISSION_COUNT",
                            attempts: sends,
                            timeout: self.cfg.timeout,
                        }));
                    } else {
                        self.stats.count_resends += 1;
                        self.queue_count();
                        self.state = State::Announcing {
                            sends: sends + 1,
                            resend_at: now + self.cfg.timeout,
                        };
                    }
                }
                State::Transferring {
                    silence_until,
                    progress_until,
                } if now >= silence_until.min(progress_until) => {
                    if self.all_delivered() {
                        tracing::info!(
                            "every item was delivered but no MISSION_ACK came: the readback decides"
                        );
                        self.finish(Ok(()));
                    } else if now >= silence_until
                        || self.repeats_since_progress <= stall_repeats(self.cfg)
                    {
                        self.finish(Err(TransferError::VehicleSilent {
                            waited: now.saturating_duration_since(self.last_heard),
                            delivered: self.confirmed(),
                            total: self.items.len(),
                        }));
                    } else {
                        let seq = self.last_sent.unwrap_or(0);
                        self.finish(Err(TransferError::UploadStalled {
                            waited: self.cfg.silence_window(),
                            seq,
                            sends: self.times_sent[usize::from(seq)],
                            delivered: self.confirmed(),
                            total: self.items.len(),
                        }));
                    }
                }
                _ => {}
            },
        }
        // An empty mission has nothing to deliver: the ACK answers MISSION_COUNT directly, handled
        // above (all_delivered() is true for 0 items).
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        let doubted = self.doubted.as_ref().map(|(_, at)| *at);
        match self.state {
            State::Announcing { resend_at, .. } => Some(resend_at),
            State::Transferring {
                silence_until,
                progress_until,
            } => Some(
                silence_until
                    .min(progress_until)
                    .min(doubted.unwrap_or(silence_until)),
            ),
            State::Finished => None,
        }
    }

    fn poll_outcome(&mut self) -> Option<Result<UploadOutcome, TransferError>> {
        self.outcome.take()
    }

    fn progress(&self) -> Progress {
        Progress {
            done: self.confirmed(),
            total: self.items.len(),
            retries: self.stats.repeats + self.stats.count_resends,
        }
    }
}

#[cfg(test)]
#[allow(deprecated)] // The legacy MISSION_REQUEST is exercised on purpose.
mod tests {
    use std::time::Duration;

    use mavlink::dialects::ardupilotmega::{
        MavMissionType, MISSION_ACK_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
    };
    use mavlink::MavHeader;

    use super::*;
    use crate::link::testutil::{fence, mission, peers, rally, typed, vehicle_header};

    fn request(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        })
    }

    fn legacy_request(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        })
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

    fn drain(u: &mut Upload) -> Vec<MavMessage> {
        std::iter::from_fn(|| u.poll_transmit()).collect()
    }

    fn feed(u: &mut Upload, h: &MavHeader, m: MavMessage, now: Instant) -> Vec<MavMessage> {
        u.handle(Input::Message(h, &m), now);
        drain(u)
    }

    fn sent_seq(m: &MavMessage) -> u16 {
        match m {
            MavMessage::MISSION_ITEM_INT(i) => i.seq,
            other => panic!("expected an item, got {other:?}"),
        }
    }

    #[test]
    fn the_accepting_ack_s_checksum_is_kept() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = Upload::new(mission(1), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        let MavMessage::MISSION_ACK(mut a) = ack(MavMissionResult::MAV_MISSION_ACCEPTED) else {
            unreachable!()
        };
        a.opaque_id = 0xc0ff_ee00;
        feed(&mut u, &h, MavMessage::MISSION_ACK(a), t0);
        assert_eq!(u.poll_outcome().unwrap().unwrap().mission_id, 0xc0ff_ee00);
    }

    #[test]
    fn answers_requests_in_any_order_and_finishes_on_ack() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = Upload::new(mission(4), peers(), TransferConfig::default(), t0).unwrap();
        let out = drain(&mut u);
        assert!(matches!(&out[..], [MavMessage::MISSION_COUNT(c)] if c.count == 4));
        // Before the first request for item 0, a request for another is an earlier transfer's
        // (a vehicle still serving a COUNT we gave up on): not answered.
        assert!(feed(&mut u, &h, request(2), t0).is_empty());
        for seq in [0, 3, 1, 2] {
            let out = feed(&mut u, &h, request(seq), t0);
            assert_eq!(out.len(), 1);
            assert_eq!(sent_seq(&out[0]), seq);
        }
        assert!(u.poll_outcome().is_none());
        assert!(feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0).is_empty());
        let outcome = u.poll_outcome().unwrap().unwrap();
        assert!(outcome.acknowledged);
        assert_eq!(outcome.items_sent, 4);
        assert_eq!(u.deadline(), None);
    }

    #[test]
    fn repeats_are_answered_again_and_legacy_requests_get_item_int() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = Upload::new(mission(2), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        assert_eq!(sent_seq(&feed(&mut u, &h, request(0), t0)[0]), 0);
        assert_eq!(sent_seq(&feed(&mut u, &h, legacy_request(0), t0)[0]), 0);
        assert_eq!(sent_seq(&feed(&mut u, &h, legacy_request(1), t0)[0]), 1);
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        let outcome = u.poll_outcome().unwrap().unwrap();
        assert_eq!(outcome.repeats, 1);
        assert_eq!(u.progress().retries, 1);
    }

    #[test]
    fn never_pushes_unrequested_items_and_ignores_strangers() {
        let t0 = Instant::now();
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        // Another system's request, a request for a fence, one beyond the count: no answer.
        let stranger = MavHeader {
            system_id: 7,
            component_id: 1,
            sequence: 0,
        };
        assert!(feed(&mut u, &stranger, request(0), t0).is_empty());
        let fence = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        });
        assert!(feed(&mut u, &vehicle_header(), fence, t0).is_empty());
        assert!(feed(&mut u, &vehicle_header(), request(9), t0).is_empty());
        // Ticks before the first request only ever resend MISSION_COUNT.
        u.handle(Input::Tick, t0 + Duration::from_secs(2));
        assert!(drain(&mut u)
            .iter()
            .all(|m| matches!(m, MavMessage::MISSION_COUNT(_))));
    }

    #[test]
    fn resends_count_then_gives_up() {
        let t0 = Instant::now();
        let cfg = TransferConfig::default();
        let mut u = Upload::new(mission(3), peers(), cfg, t0).unwrap();
        let mut counts = drain(&mut u).len();
        let mut now = t0;
        while u.poll_outcome().is_none() {
            now = u.deadline().unwrap();
            u.handle(Input::Tick, now);
            counts += drain(&mut u).len();
        }
        // 1 + 5 retries, then failure after the last wait.
        assert_eq!(counts, 6);
        assert_eq!(now - t0, Duration::from_millis(1500 * 6));
        let mut u = Upload::new(mission(3), peers(), cfg, t0).unwrap();
        while u.deadline().is_some() {
            let d = u.deadline().unwrap();
            u.handle(Input::Tick, d);
        }
        let err = u.poll_outcome().unwrap().unwrap_err();
        assert!(matches!(
            err,
            TransferError::NoAnswer {
                request: "MISSION_COUNT",
                attempts: 6,
                ..
            }
        ));
    }

    #[test]
    fn progress_not_traffic_bounds_the_upload() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let cfg = TransferConfig::default();
        let mut u = Upload::new(mission(3), peers(), cfg, t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        // Item 1 arrives at 1 s: the window runs from there.
        let t1 = t0 + Duration::from_secs(1);
        feed(&mut u, &h, request(1), t1);
        // Then the vehicle asks for item 1 again every 100 ms, forever: traffic, no progress.
        let mut now = t1;
        while now < t1 + Duration::from_millis(7400) {
            now += Duration::from_millis(100);
            assert_eq!(feed(&mut u, &h, request(1), now).len(), 1);
        }
        u.handle(Input::Tick, t1 + Duration::from_millis(7499));
        assert!(u.poll_outcome().is_none(), "stopped before the window");
        assert_eq!(u.deadline(), Some(t1 + Duration::from_millis(7500)));
        u.handle(Input::Tick, t1 + Duration::from_millis(7500));
        let err = u.poll_outcome().unwrap().unwrap_err();
        assert_eq!(
            err,
            TransferError::UploadStalled {
                waited: Duration::from_millis(7500),
                seq: 1,
                sends: 75,
                delivered: 2,
                total: 3
            }
        );
        assert!(
            !err.is_silence(),
            "a talking vehicle is not a signing problem"
        );

        // The boundary: `2 × retries` (10) repeats since the last new item is a bad link
        // (silence, started again by the verified upload), one more is a stuck vehicle.
        assert_eq!(stall_repeats(cfg), 10);
        for (repeats, stalled) in [(10, false), (11, true)] {
            let mut u = Upload::new(mission(3), peers(), cfg, t0).unwrap();
            drain(&mut u);
            feed(&mut u, &h, request(0), t0);
            for i in 0..repeats {
                feed(
                    &mut u,
                    &h,
                    request(0),
                    t0 + Duration::from_millis(600 * (i + 1)),
                );
            }
            u.handle(Input::Tick, t0 + Duration::from_millis(7500));
            let err = u.poll_outcome().unwrap().unwrap_err();
            assert_eq!(
                matches!(err, TransferError::UploadStalled { .. }),
                stalled,
                "{repeats}: {err}"
            );
            assert_eq!(err.is_silence(), !stalled, "{repeats}: {err}");
        }
    }

    #[test]
    fn a_silent_vehicle_is_still_reported_as_silent() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        u.handle(Input::Tick, t0 + Duration::from_millis(7500));
        let err = u.poll_outcome().unwrap().unwrap_err();
        assert!(
            matches!(err, TransferError::VehicleSilent { delivered: 1, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("1 of 3 items"), "{err}");
    }

    #[test]
    fn a_request_beyond_the_count_fails_at_once_once_the_vehicle_serves_us() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        // Before its first request: possibly a stale transfer, ignored.
        assert!(feed(&mut u, &h, request(3), t0).is_empty());
        assert!(u.poll_outcome().is_none());
        feed(&mut u, &h, request(0), t0);
        // The last item is fine; one past it is not.
        assert_eq!(sent_seq(&feed(&mut u, &h, request(2), t0)[0]), 2);
        assert!(feed(&mut u, &h, request(3), t0).is_empty());
        let err = u.poll_outcome().unwrap().unwrap_err();
        assert_eq!(err, TransferError::BeyondCount { seq: 3, count: 3 });
        assert!(
            err.to_string().contains("item 3 of a 3-item upload"),
            "{err}"
        );
    }

    #[test]
    fn a_second_ground_station_s_messages_are_not_ours_once_the_vehicle_serves_us() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let to_other_gcs = |m: MavMessage| match m {
            MavMessage::MISSION_ACK(mut a) => {
                a.target_component = 0;
                MavMessage::MISSION_ACK(a)
            }
            MavMessage::MISSION_REQUEST_INT(mut r) => {
                r.target_component = 0;
                MavMessage::MISSION_REQUEST_INT(r)
            }
            other => other,
        };
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        // ArduPilot's DENIED to a GCS at 255/0 polling the mission, and a request for it.
        let denied = to_other_gcs(ack(MavMissionResult::MAV_MISSION_DENIED));
        assert!(feed(&mut u, &h, denied.clone(), t0).is_empty());
        assert!(feed(&mut u, &h, to_other_gcs(request(1)), t0).is_empty());
        assert!(
            u.poll_outcome().is_none(),
            "another GCS's DENIED ended our upload"
        );
        feed(&mut u, &h, request(1), t0);
        feed(&mut u, &h, request(2), t0);
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        assert!(u.poll_outcome().unwrap().unwrap().acknowledged);
        // A vehicle that addresses ground stations with component 0 from the start is heard.
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        assert_eq!(feed(&mut u, &h, to_other_gcs(request(0)), t0).len(), 1);
        feed(&mut u, &h, denied, t0);
        assert!(u.poll_outcome().unwrap().is_err());
    }

    #[test]
    fn replies_from_the_vehicle_s_mission_components_are_the_vehicle_s() {
        let t0 = Instant::now();
        for (component, served) in [(1, true), (0, true), (190, true), (154, false)] {
            let h = MavHeader {
                system_id: 1,
                component_id: component,
                sequence: 0,
            };
            let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
            drain(&mut u);
            assert_eq!(
                feed(&mut u, &h, request(0), t0).len() == 1,
                served,
                "{component}"
            );
        }
    }

    #[test]
    fn a_lost_final_ack_is_not_a_failure() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = Upload::new(mission(2), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(1), t0);
        let d = u.deadline().unwrap();
        u.handle(Input::Tick, d);
        let outcome = u.poll_outcome().unwrap().unwrap();
        assert!(!outcome.acknowledged);
    }

    #[test]
    fn with_a_readback_to_follow_a_lost_ack_costs_only_the_grace() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let grace = Duration::from_millis(1500);
        let mut u = Upload::new(mission(2), peers(), TransferConfig::default(), t0)
            .unwrap()
            .with_ack_grace(grace);
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        // Before the last item the full window applies.
        assert_eq!(u.deadline(), Some(t0 + Duration::from_millis(7500)));
        feed(&mut u, &h, request(1), t0);
        assert_eq!(u.deadline(), Some(t0 + grace));
        u.handle(Input::Tick, t0 + grace);
        assert!(!u.poll_outcome().unwrap().unwrap().acknowledged);
    }

    #[test]
    fn error_acks_name_the_result_and_the_item() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_NO_SPACE), t0);
        let err = u.poll_outcome().unwrap().unwrap_err().to_string();
        assert!(
            err.contains("NO_SPACE") && err.contains("MISSION_COUNT"),
            "{err}"
        );

        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(1), t0);
        feed(
            &mut u,
            &h,
            ack(MavMissionResult::MAV_MISSION_INVALID_PARAM7),
            t0,
        );
        let err = u.poll_outcome().unwrap().unwrap_err().to_string();
        assert!(
            err.contains("INVALID_PARAM7") && err.contains("item 1 (NAV_WAYPOINT)"),
            "{err}"
        );
    }

    #[test]
    fn invalid_sequence_after_a_resend_is_tolerated_but_not_otherwise() {
        let t0 = Instant::now();
        let h = vehicle_header();
        // Without any resend, INVALID_SEQUENCE is a real error once the vehicle asks for
        // nothing more within the timeout (1.5 s), not a moment before.
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(
            &mut u,
            &h,
            ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
            t0,
        );
        assert!(u.poll_outcome().is_none());
        let final_at = t0 + Duration::from_millis(1500);
        assert_eq!(u.deadline(), Some(final_at));
        u.handle(Input::Tick, final_at - Duration::from_millis(1));
        assert!(u.poll_outcome().is_none());
        u.handle(Input::Tick, final_at);
        let err = u.poll_outcome().unwrap().unwrap_err();
        assert!(err.to_string().contains("INVALID_SEQUENCE"), "{err}");

        // A link that duplicated item 0: the copy draws INVALID_SEQUENCE, the vehicle asks on.
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(1), t0);
        feed(
            &mut u,
            &h,
            ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
            t0,
        );
        feed(&mut u, &h, request(2), t0 + Duration::from_millis(1400));
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        let outcome = u.poll_outcome().unwrap().unwrap();
        assert_eq!(outcome.invalid_sequence_tolerated, 1);

        // After a repeated request (our duplicate answer arrived late), it is not.
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(1), t0);
        feed(
            &mut u,
            &h,
            ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
            t0,
        );
        assert!(u.poll_outcome().is_none());
        feed(&mut u, &h, request(1), t0);
        feed(&mut u, &h, request(2), t0);
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        let outcome = u.poll_outcome().unwrap().unwrap();
        assert_eq!(outcome.invalid_sequence_tolerated, 1);
        assert!(outcome.acknowledged);
    }

    #[test]
    fn an_early_accepted_fails_once_the_vehicle_serves_us() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let accepted = || ack(MavMissionResult::MAV_MISSION_ACCEPTED);
        let mut u = Upload::new(mission(3), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        // Before the first request: a late ACK of an earlier upload, ignored.
        feed(&mut u, &h, accepted(), t0);
        assert!(u.poll_outcome().is_none());
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(1), t0);
        // One item short of the end.
        feed(&mut u, &h, accepted(), t0);
        let err = u.poll_outcome().unwrap().unwrap_err();
        assert_eq!(
            err,
            TransferError::EarlyAccept {
                delivered: 2,
                total: 3
            }
        );
    }

    #[test]
    fn an_empty_mission_completes_on_the_ack_to_count() {
        let t0 = Instant::now();
        let mut u = Upload::new(Vec::new(), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(
            &mut u,
            &vehicle_header(),
            ack(MavMissionResult::MAV_MISSION_ACCEPTED),
            t0,
        );
        assert!(u.poll_outcome().unwrap().unwrap().acknowledged);
    }

    #[test]
    fn refuses_missions_that_cannot_be_sent() {
        let t0 = Instant::now();
        let mut items = mission(3);
        items[2].seq = 7;
        assert!(matches!(
            Upload::new(items, peers(), TransferConfig::default(), t0),
            Err(TransferError::BadSequence { index: 2, seq: 7 })
        ));
        let mut items = mission(2);
        items[1].command = crate::mission::Command(64_000);
        assert!(matches!(
            Upload::new(items, peers(), TransferConfig::default(), t0),
            Err(TransferError::Encode(_))
        ));
    }

    #[test]
    fn a_fence_upload_speaks_only_the_fence_type() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = fence();
        let n = items.len();
        let mut u = Upload::of_list(
            MissionList::Fence,
            items,
            peers(),
            TransferConfig::default(),
            t0,
        )
        .unwrap();
        let out = drain(&mut u);
        assert!(
            matches!(&out[..], [MavMessage::MISSION_COUNT(c)] if c.count as usize == n && c.mission_type == MavMissionType::MAV_MISSION_TYPE_FENCE)
        );
        // Requests and ACKs of the mission are not about this upload.
        assert!(feed(&mut u, &h, request(0), t0).is_empty());
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_NO_SPACE), t0);
        assert!(u.poll_outcome().is_none());
        let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
        for seq in 0..n as u16 {
            let out = feed(&mut u, &h, typed(request(seq), fence_t), t0);
            assert!(
                matches!(&out[..], [MavMessage::MISSION_ITEM_INT(i)] if i.seq == seq && i.mission_type == fence_t && i.command as u16 >= 5000)
            );
        }
        feed(
            &mut u,
            &h,
            typed(ack(MavMissionResult::MAV_MISSION_ACCEPTED), fence_t),
            t0,
        );
        assert!(u.poll_outcome().unwrap().unwrap().acknowledged);
    }

    #[test]
    fn a_rally_upload_resends_its_count_on_loss_and_names_its_failure() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let rally_t = MavMissionType::MAV_MISSION_TYPE_RALLY;
        let mut u = Upload::of_list(
            MissionList::Rally,
            rally(),
            peers(),
            TransferConfig::default(),
            t0,
        )
        .unwrap();
        drain(&mut u);
        // The COUNT is lost twice: it goes out again, typed.
        for _ in 0..2 {
            let at = u.deadline().unwrap();
            u.handle(Input::Tick, at);
            assert!(
                matches!(&drain(&mut u)[..], [MavMessage::MISSION_COUNT(c)] if c.mission_type == rally_t)
            );
        }
        feed(&mut u, &h, typed(request(0), rally_t), t0);
        // The request for item 1 is lost: the vehicle asks again, and the repeat is counted.
        feed(&mut u, &h, typed(request(1), rally_t), t0);
        feed(&mut u, &h, typed(request(1), rally_t), t0);
        feed(
            &mut u,
            &h,
            typed(ack(MavMissionResult::MAV_MISSION_INVALID_PARAM7), rally_t),
            t0,
        );
        let err = u.poll_outcome().unwrap().unwrap_err().to_string();
        assert!(
            err.contains("INVALID_PARAM7") && err.contains("NAV_RALLY_POINT"),
            "{err}"
        );
        assert_eq!(u.progress().retries, 3);
    }

    /// ArduPilot's pipeline: items sent ahead of the requests.
    fn streaming(n: usize, t0: Instant) -> Upload {
        let cfg = TransferConfig::default().for_autopilot(3);
        Upload::new(mission(n), peers(), cfg, t0).unwrap()
    }

    fn seqs(out: &[MavMessage]) -> Vec<u16> {
        out.iter().map(sent_seq).collect()
    }

    #[test]
    fn streaming_sends_the_window_ahead_and_answers_only_repeats_again() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = streaming(40, t0);
        drain(&mut u);
        // The first request: item 0 and 7 more (the initial window of 8).
        assert_eq!(
            seqs(&feed(&mut u, &h, request(0), t0)),
            (0..8).collect::<Vec<_>>()
        );
        // The request for 1 says the vehicle holds 0: item 1 is on its way, not sent again;
        // the window grows by one, so two new items follow.
        assert_eq!(seqs(&feed(&mut u, &h, request(1), t0)), [8, 9]);
        assert_eq!(u.progress().done, 2);
        // The same request again (ArduPilot's 1 s re-request): item 1 was lost. Sent again,
        // and the window halves (9 -> 4): nothing new until the vehicle is 4 behind.
        assert_eq!(seqs(&feed(&mut u, &h, request(1), t0)), [1]);
        assert_eq!(u.stats.repeats, 1);
        assert!(feed(&mut u, &h, request(2), t0).is_empty());
        // A stale request for an item the vehicle has moved past is not answered.
        assert!(feed(&mut u, &h, request(1), t0).is_empty());
        for seq in 3..40 {
            feed(&mut u, &h, request(seq), t0);
        }
        assert_eq!(u.delivered, 40);
        let out = feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        assert!(out.is_empty());
        let outcome = u.poll_outcome().unwrap().unwrap();
        assert!(outcome.acknowledged);
        // 40 items and the one resent, nothing else.
        assert_eq!(outcome.items_sent, 41);
    }

    #[test]
    fn streaming_goes_back_for_the_items_sent_before_a_lost_one_was_sent_again() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let h = vehicle_header();
        let mut u = streaming(40, t0);
        drain(&mut u);
        assert_eq!(
            seqs(&feed(&mut u, &h, request(0), t0)),
            (0..8).collect::<Vec<_>>()
        );
        assert_eq!(seqs(&feed(&mut u, &h, request(1), t0 + ms(10))), [8, 9]);
        // Item 1 was lost; ArduPilot asks again after 1 s: sent again, the window halves
        // (9 -> 4), and the items behind it in the window go again too: they went out before
        // this copy of 1, so they would reach the vehicle first and be refused (go-back-N).
        let t1 = t0 + ms(1010);
        assert_eq!(seqs(&feed(&mut u, &h, request(1), t1)), [1, 2, 3, 4]);
        // The request for 2: item 2 is on its way behind that copy; the window grows to 5 and
        // takes in items 5 and 6, sent first before the copies ahead of them.
        let t2 = t1 + ms(650);
        assert_eq!(seqs(&feed(&mut u, &h, request(2), t2)), [5, 6]);
        // A repeat of an older request changes nothing.
        assert!(feed(&mut u, &h, request(1), t2).is_empty());
    }

    #[test]
    fn streaming_does_not_answer_a_repeat_that_crossed_a_copy() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let h = vehicle_header();
        let mut u = streaming(20, t0);
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(1), t0 + ms(10));
        // Item 1 was lost, item 2 arrived first: INVALID_SEQUENCE, item 1 sent again at once
        // with the items behind it in the halved window (9 -> 4).
        let invalid = ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        assert_eq!(seqs(&feed(&mut u, &h, invalid, t0 + ms(20))), [1, 2, 3, 4]);
        // ArduPilot's own repeat, sent before our copy reached it: a copy is on its way.
        assert!(feed(&mut u, &h, request(1), t0 + ms(1010)).is_empty());
        // Its next repeat, a second later, means that copy was lost too (window 4 -> 2).
        assert_eq!(seqs(&feed(&mut u, &h, request(1), t0 + ms(2010))), [1, 2]);
    }

    #[test]
    fn streaming_resends_the_wanted_item_once_on_invalid_sequence() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = streaming(20, t0);
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(1), t0);
        // Item 2 was lost: items 3.. reach the vehicle first and draw INVALID_SEQUENCE.
        feed(&mut u, &h, request(2), t0);
        let invalid = ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        assert_eq!(seqs(&feed(&mut u, &h, invalid.clone(), t0)), [2]);
        // The rest of the burst changes nothing: item 2 is on its way again.
        for _ in 0..5 {
            assert!(feed(&mut u, &h, invalid.clone(), t0).is_empty());
        }
        assert!(u.poll_outcome().is_none());
        for seq in 3..20 {
            feed(&mut u, &h, request(seq), t0);
        }
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        let outcome = u.poll_outcome().unwrap().unwrap();
        assert_eq!(outcome.invalid_sequence_tolerated, 6);
    }

    #[test]
    fn streaming_leaves_an_accept_before_the_last_request_to_the_readback() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = streaming(6, t0);
        drain(&mut u);
        // All 6 sent at once; the requests for 1..5 are lost (or the vehicle accepts early):
        // not a failure, not acknowledged either. The readback decides.
        assert_eq!(seqs(&feed(&mut u, &h, request(0), t0)).len(), 6);
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        assert!(!u.poll_outcome().unwrap().unwrap().acknowledged);
        // With the last item asked for, the same ACK acknowledges.
        let mut u = streaming(6, t0);
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, request(5), t0);
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        assert!(u.poll_outcome().unwrap().unwrap().acknowledged);
        // One at a time, the same ACK is a vehicle's bug: it asked for 1 of 6.
        let mut u = Upload::new(mission(6), peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut u);
        feed(&mut u, &h, request(0), t0);
        feed(&mut u, &h, ack(MavMissionResult::MAV_MISSION_ACCEPTED), t0);
        assert!(matches!(
            u.poll_outcome().unwrap(),
            Err(TransferError::EarlyAccept {
                delivered: 1,
                total: 6
            })
        ));
    }

    #[test]
    fn a_vehicle_asking_for_item_0_forever_stalls_a_streaming_upload_too() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut u = streaming(10, t0);
        drain(&mut u);
        let (mut now, mut outcome) = (t0, None);
        while outcome.is_none() && now < t0 + Duration::from_secs(60) {
            feed(&mut u, &h, request(0), now);
            now += Duration::from_millis(250);
            u.handle(Input::Tick, now);
            outcome = u.poll_outcome();
        }
        // The progress window (7.5 s) without a request for a new item.
        assert_eq!(now - t0, Duration::from_millis(7500));
        assert!(
            matches!(
                outcome,
                Some(Err(TransferError::UploadStalled { seq: 0, .. }))
            ),
            "{outcome:?}"
        );
    }
}
