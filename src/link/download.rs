//! Mission download, ground-station side, as a sans-IO state machine.
//!
//! MISSION_REQUEST_LIST (sent again every `timeout`, at most `retries` times) → MISSION_COUNT →
//! MISSION_REQUEST_INT for each item in order → our MISSION_ACK. Here the ground station drives
//! the retries: an item is requested again after the item timeout (adapted to the measured round
//! trip, see [`RetransmitTimer`]), and the download gives up on it only once it was requested
//! `1 + item_retries` times *and* the vehicle has sent no mission message for the silence window
//! (`retries × timeout`, 7.5 s by default). A dead vehicle is thus reported within that window,
//! while a live one on a lossy link is never abandoned for a handful of unlucky losses (at 10 %
//! loss each way, a fixed 5 retries lose one item in 20 000, so one 500-item readback in 40).
//! Items that arrive out of sequence are dropped and the expected one is requested again.
//!
//! The window is measured from the last progress (the count, or a new item), not from the last
//! message: a vehicle that keeps answering with another item (item 0 forever) is live but gets
//! nowhere, and fails with [`TransferError::DownloadStalled`] once the window passes without a
//! new item.

use std::collections::VecDeque;
use std::time::Instant;

use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MISSION_ACK_DATA, MISSION_REQUEST_INT_DATA,
    MISSION_REQUEST_LIST_DATA,
};

use super::convert::{command_in_dialect, is_mission_message, item_from_legacy, item_from_mavlink};
use super::error::{AckContext, TransferError};
use super::list::MissionList;
use super::machine::{Input, Machine, Partner, Peers, Progress, RetransmitTimer, TransferConfig};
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
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Listing {
        sends: u32,
        resend_at: Instant,
    },
    Fetching {
        count: u16,
        sends: u32,
        /// When the current item was first requested (for round-trip samples).
        asked_at: Instant,
        resend_at: Instant,
    },
    Finished,
}

/// The download state machine. [`Download::new`] queues MISSION_REQUEST_LIST.
#[derive(Debug)]
pub struct Download {
    list: MissionList,
    peers: Peers,
    partner: Partner,
    cfg: TransferConfig,
    state: State,
    rto: RetransmitTimer,
    /// The last mission message from the vehicle.
    last_heard: Instant,
    /// When the count or the last new item arrived.
    last_progress: Instant,
    items: Vec<MissionItem>,
    legacy_items: usize,
    retries: u32,
    /// The progress, kept when the items move into the outcome.
    progress: Progress,
    outbox: VecDeque<MavMessage>,
    outcome: Option<Result<Downloaded, TransferError>>,
}

impl Download {
    /// Starts a download of the vehicle's mission (mission_type MISSION).
    pub fn new(peers: Peers, cfg: TransferConfig, now: Instant) -> Download {
        Download::of_list(MissionList::Mission, peers, cfg, now)
    }

    /// Starts a download of the vehicle's `list`: every message carries its `mission_type`,
    /// and messages about another list are not about this download.
    pub fn of_list(list: MissionList, peers: Peers, cfg: TransferConfig, now: Instant) -> Download {
        let mut d = Download {
            list,
            peers,
            partner: Partner::new(peers),
            cfg,
            state: State::Listing {
                sends: 1,
                resend_at: now + cfg.timeout,
            },
            rto: RetransmitTimer::new(cfg.min_item_timeout, cfg.item_timeout),
            last_heard: now,
            last_progress: now,
            items: Vec::new(),
            legacy_items: 0,
            retries: 0,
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

    fn next_seq(&self) -> u16 {
        self.items.len() as u16
    }

    fn finish(&mut self, result: Result<(), TransferError>) {
        self.progress = self.current_progress();
        self.state = State::Finished;
        self.outcome = Some(result.map(|()| Downloaded {
            items: std::mem::take(&mut self.items),
            retries: self.retries,
            legacy_items: self.legacy_items,
        }));
    }

    fn current_progress(&self) -> Progress {
        let total = match self.state {
            State::Fetching { count, .. } => usize::from(count),
            _ => self.items.len(),
        };
        Progress {
            done: self.items.len(),
            total,
            retries: self.retries,
        }
    }

    fn on_count(&mut self, count: u16, now: Instant) {
        match self.state {
            State::Listing { .. } => {
                if count == 0 {
                    self.queue_ack();
                    self.finish(Ok(()));
                } else {
                    self.queue_request(0);
                    self.last_progress = now;
                    self.state = State::Fetching {
                        count,
                        sends: 1,
                        asked_at: now,
                        resend_at: now + self.rto.timeout(),
                    };
                }
            }
            State::Fetching { count: first, .. } if first != count => {
                self.finish(Err(TransferError::CountChanged { first, then: count }));
            }
            // The same count again answers a MISSION_REQUEST_LIST we repeated: nothing new.
            _ => {}
        }
    }

    fn on_item(&mut self, item: MissionItem, legacy: bool, now: Instant) {
        let State::Fetching {
            count,
            sends,
            asked_at,
            ..
        } = self.state
        else {
            return;
        };
        let expected = self.next_seq();
        if item.seq != expected {
            if item.seq > expected {
                // We missed the one we wanted (or the vehicle skipped ahead): ask again now.
                self.retries += 1;
                self.queue_request(expected);
            }
            // A stale duplicate (seq < expected) answers a request we had repeated: drop it.
            return;
        }
        if legacy {
            self.legacy_items += 1;
        }
        if sends == 1 {
            // Karn: only a request sent once gives an unambiguous round trip.
            self.rto.sample(now.saturating_duration_since(asked_at));
        }
        self.items.push(item);
        self.last_progress = now;
        if self.items.len() == usize::from(count) {
            self.queue_ack();
            self.finish(Ok(()));
        } else {
            self.queue_request(self.next_seq());
            self.state = State::Fetching {
                count,
                sends: 1,
                asked_at: now,
                resend_at: now + self.rto.timeout(),
            };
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
                let seq = self.next_seq();
                self.finish(Err(TransferError::Rejected {
                    result: error,
                    context: AckContext::Download { seq },
                }))
            }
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
                MavMessage::MISSION_COUNT(c) => self.on_count(c.count, now),
                MavMessage::MISSION_ITEM_INT(i) => self.on_item(item_from_mavlink(i), false, now),
                MavMessage::MISSION_ITEM(i) => self.on_item(item_from_legacy(i), true, now),
                MavMessage::MISSION_ACK(a) => self.on_ack(a.mavtype),
                _ => {}
            },
            Input::Message(..) => {}
            Input::Tick => match self.state {
                State::Listing { sends, resend_at } if now >= resend_at => {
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
                            resend_at: now + self.cfg.timeout,
                        };
                    }
                }
                State::Fetching {
                    count,
                    sends,
                    asked_at,
                    resend_at,
                } if now >= resend_at => {
                    let seq = self.next_seq();
                    let silent = now.saturating_duration_since(self.last_heard);
                    let stalled = now.saturating_duration_since(self.last_progress);
                    let window = self.cfg.silence_window();
                    if sends > self.cfg.item_retries && silent >= window {
                        self.finish(Err(TransferError::ItemTimeout {
                            seq,
                            total: count,
                            attempts: sends,
                            waited: silent,
                        }));
                    } else if sends > self.cfg.item_retries && stalled >= window {
                        self.finish(Err(TransferError::DownloadStalled {
                            seq,
                            total: count,
                            attempts: sends,
                            waited: stalled,
                        }));
                    } else {
                        self.retries += 1;
                        self.queue_request(seq);
                        self.state = State::Fetching {
                            count,
                            sends: sends + 1,
                            asked_at,
                            resend_at: now + self.rto.timeout(),
                        };
                    }
                }
                _ => {}
            },
        }
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        match self.state {
            State::Listing { resend_at, .. } | State::Fetching { resend_at, .. } => Some(resend_at),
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
        feed(&mut d, &h, count(2), t0);
        assert_eq!(d.deadline(), Some(t0 + Duration::from_millis(250)));
        let mut requests = 1;
        let mut at = t0;
        while d.deadline().is_some() {
            at = d.deadline().unwrap();
            d.handle(Input::Tick, at);
            requests += requested(&drain(&mut d)).len();
        }
        // A silent vehicle: a request every 250 ms until both 1 + 5 requests went out and 7.5 s
        // passed without a mission message from it.
        assert_eq!(requests, 30);
        assert_eq!(at - t0, Duration::from_millis(7500));
        let err = d.poll_outcome().unwrap().unwrap_err();
        assert!(matches!(
            err,
            TransferError::ItemTimeout {
                seq: 0,
                total: 2,
                attempts: 30,
                ..
            }
        ));
        assert!(err.to_string().contains("after 30 requests"), "{err}");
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
