//! The readback after an upload: a [`Download`] that still answers the vehicle's late item
//! requests from the upload, and does not take a disagreeing answer for final while the vehicle
//! may still be receiving.
//!
//! An upload may end without its final ACK (lost on the way back, or not sent yet: ArduPilot
//! defers it until it has checksummed the new mission). If in fact our last item was lost, the
//! vehicle is still receiving: it requests that item again and refuses to list its mission
//! (DENIED) until it has it. Answering those requests here, while the download retries its
//! MISSION_REQUEST_LIST, lets the upload complete instead of timing out on the vehicle's side.
//! Requests are only ever answered, never anticipated.
//!
//! After an unacknowledged upload a readback that differs from what was sent is provisional: a
//! vehicle may list its old mission while it is still receiving the new one (a strict vehicle
//! does), or the re-request of the last item may have been lost. The readback then keeps serving
//! the vehicle until it acknowledges, or stays silent for the whole protocol window
//! ([`TransferConfig::silence_window`]); if the vehicle did anything meanwhile, the mission is
//! read again (at most [`MAX_REREADS`] times). A vehicle's OPERATION_CANCELLED for the upload
//! ends the readback at once: the upload has to start again.

use std::collections::VecDeque;
use std::time::Instant;

use mavlink::dialects::ardupilotmega::{MavMessage, MavMissionResult, MISSION_ITEM_INT_DATA};

use super::download::{Download, Downloaded};
use super::error::TransferError;
use super::list::MissionList;
use super::machine::{Input, Machine, Partner, Peers, Progress, TransferConfig};
use super::verify::{compare, CompareRules};
use crate::mission::MissionItem;

/// How many times a provisional readback is read again after the vehicle showed it was still
/// transferring.
const MAX_REREADS: u32 = 3;

/// What a readback found.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ReadbackOutcome {
    /// The mission as read (the last read, when it was read again).
    pub(crate) downloaded: Downloaded,
    /// Item requests of the upload answered during the readback.
    pub(crate) late_answers: u32,
    /// Whether the vehicle's ACCEPTED for the upload arrived during the readback.
    pub(crate) acknowledged: bool,
    /// The vehicle cancelled the upload (MISSION_ACK OPERATION_CANCELLED) during the readback:
    /// `downloaded` is then empty and the upload must start again.
    pub(crate) upload_cancelled: bool,
    /// Times the mission was read again because the vehicle was still transferring.
    rereads: u32,
}

/// What an unacknowledged upload sent: a readback that does not match it is provisional.
#[derive(Debug, Clone)]
struct Expected {
    sent: Vec<MissionItem>,
    rules: CompareRules,
}

#[derive(Debug)]
enum Stage {
    Reading(Box<Download>),
    /// A provisional read: waiting for the vehicle to finish (or stay silent until `until`).
    Settling {
        read: Downloaded,
        until: Instant,
        active: bool,
    },
    Finished,
}

/// A download that keeps answering the upload's item requests.
#[derive(Debug)]
pub(crate) struct Readback {
    list: MissionList,
    stage: Stage,
    peers: Peers,
    /// Who the late item requests and the upload's ACK come from.
    partner: Partner,
    cfg: TransferConfig,
    wire: Vec<MISSION_ITEM_INT_DATA>,
    expected: Option<Expected>,
    /// The vehicle asked for an item (or acknowledged) since the current read started.
    active: bool,
    acknowledged: bool,
    rereads: u32,
    /// Requests resent by the reads that ended.
    retries: u32,
    /// The last read's progress once it ended (its retries counted in `retries`).
    read_progress: Progress,
    outbox: VecDeque<MavMessage>,
    late_answers: u32,
    outcome: Option<Result<ReadbackOutcome, TransferError>>,
}

impl Readback {
    /// Starts reading back the mission; `wire` are the items just uploaded.
    #[cfg(test)]
    pub(crate) fn new(
        peers: Peers,
        cfg: TransferConfig,
        wire: Vec<MISSION_ITEM_INT_DATA>,
        now: Instant,
    ) -> Readback {
        Readback::of_list(MissionList::Mission, peers, cfg, wire, now)
    }

    /// Starts reading back the vehicle's `list`; `wire` are its items just uploaded.
    pub(crate) fn of_list(
        list: MissionList,
        peers: Peers,
        cfg: TransferConfig,
        wire: Vec<MISSION_ITEM_INT_DATA>,
        now: Instant,
    ) -> Readback {
        let mut readback = Readback {
            list,
            stage: Stage::Reading(Box::new(Download::of_list(list, peers, cfg, now))),
            peers,
            partner: Partner::new(peers),
            cfg,
            wire,
            expected: None,
            active: false,
            acknowledged: false,
            rereads: 0,
            retries: 0,
            read_progress: Progress::default(),
            outbox: VecDeque::new(),
            late_answers: 0,
            outcome: None,
        };
        readback.pump_at(now);
        readback
    }

    /// The upload was not acknowledged: a read that does not match `sent` under `rules` is
    /// provisional (see the module documentation).
    pub(crate) fn unacknowledged(
        mut self,
        sent: Vec<MissionItem>,
        rules: CompareRules,
    ) -> Readback {
        self.expected = Some(Expected { sent, rules });
        self
    }

    fn finish(&mut self, result: Result<Downloaded, TransferError>, cancelled: bool) {
        self.stage = Stage::Finished;
        let (late_answers, acknowledged, rereads, retries) = (
            self.late_answers,
            self.acknowledged,
            self.rereads,
            self.retries,
        );
        self.outcome = Some(result.map(|downloaded| ReadbackOutcome {
            downloaded: Downloaded {
                retries,
                ..downloaded
            },
            late_answers,
            acknowledged,
            upload_cancelled: cancelled,
            rereads,
        }));
    }

    fn read_again(&mut self, now: Instant) {
        self.rereads += 1;
        self.active = false;
        tracing::info!(
            rereads = self.rereads,
            "the vehicle was still transferring: reading its mission again"
        );
        self.stage = Stage::Reading(Box::new(Download::of_list(
            self.list, self.peers, self.cfg, now,
        )));
        self.pump_at(now);
    }

    /// Moves the download's messages out and acts on its outcome.
    fn pump_at(&mut self, now: Instant) {
        let Stage::Reading(download) = &mut self.stage else {
            return;
        };
        while let Some(m) = download.poll_transmit() {
            self.outbox.push_back(m);
        }
        let Some(result) = download.poll_outcome() else {
            return;
        };
        let p = download.progress();
        self.retries += p.retries;
        self.read_progress = Progress { retries: 0, ..p };
        let read = match result {
            Ok(read) => read,
            Err(e) => return self.finish(Err(e), false),
        };
        let provisional = self
            .expected
            .as_ref()
            .is_some_and(|e| compare(&e.sent, &read.items, &e.rules).is_err());
        if !provisional {
            return self.finish(Ok(read), false);
        }
        // Requests that arrived while we read already show the vehicle was still receiving.
        self.stage = Stage::Settling {
            read,
            until: now + self.cfg.silence_window(),
            active: self.active,
        };
    }

    fn on_vehicle_activity(&mut self, now: Instant) {
        self.active = true;
        if let Stage::Settling { until, active, .. } = &mut self.stage {
            *active = true;
            *until = now + self.cfg.silence_window();
        }
    }
}

impl Machine for Readback {
    type Output = ReadbackOutcome;

    // MISSION_REQUEST is deprecated, but ArduPilot sends it during uploads.
    #[allow(deprecated)]
    fn handle(&mut self, input: Input<'_>, now: Instant) {
        if matches!(self.stage, Stage::Finished) {
            return;
        }
        if let Input::Message(from, msg) = input {
            let mission = self.list.mav_type();
            let partner = &mut self.partner;
            let mut ours = |ts: u8, tc: u8| partner.accepts(from, ts, tc);
            let seq = match msg {
                MavMessage::MISSION_REQUEST_INT(r)
                    if r.mission_type == mission && ours(r.target_system, r.target_component) =>
                {
                    Some(r.seq)
                }
                MavMessage::MISSION_REQUEST(r)
                    if r.mission_type == mission && ours(r.target_system, r.target_component) =>
                {
                    Some(r.seq)
                }
                _ => None,
            };
            if let Some(item) = seq.and_then(|s| self.wire.get(usize::from(s))) {
                self.late_answers += 1;
                self.outbox
                    .push_back(MavMessage::MISSION_ITEM_INT(item.clone()));
                self.on_vehicle_activity(now);
                return;
            }
            if let MavMessage::MISSION_ACK(a) = msg {
                if a.mission_type == mission
                    && self
                        .partner
                        .accepts(from, a.target_system, a.target_component)
                {
                    match a.mavtype {
                        MavMissionResult::MAV_MISSION_ACCEPTED if self.expected.is_some() => {
                            // The upload's final ACK, late: what we read from now on is final.
                            self.acknowledged = true;
                            self.expected = None;
                            self.on_vehicle_activity(now);
                            if matches!(self.stage, Stage::Settling { .. }) {
                                self.read_again(now);
                            }
                            return;
                        }
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED
                            if self.expected.is_some() =>
                        {
                            // The vehicle gave up on the upload; ArduPilot never answers a
                            // download with it.
                            return self.finish(
                                Ok(Downloaded {
                                    items: Vec::new(),
                                    retries: self.retries,
                                    legacy_items: 0,
                                    mission_id: 0,
                                }),
                                true,
                            );
                        }
                        _ => {}
                    }
                }
            }
        }
        match &mut self.stage {
            Stage::Reading(download) => {
                download.handle(input, now);
                self.pump_at(now);
            }
            Stage::Settling {
                read,
                until,
                active,
            } => {
                if matches!(input, Input::Tick) && now >= *until {
                    if *active && self.rereads < MAX_REREADS {
                        self.read_again(now);
                    } else {
                        let read = read.clone();
                        self.finish(Ok(read), false);
                    }
                }
            }
            Stage::Finished => {}
        }
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        match &self.stage {
            Stage::Reading(download) => download.deadline(),
            Stage::Settling { until, .. } => Some(*until),
            Stage::Finished => None,
        }
    }

    fn poll_outcome(&mut self) -> Option<Result<ReadbackOutcome, TransferError>> {
        self.outcome.take()
    }

    fn progress(&self) -> Progress {
        let p = match &self.stage {
            Stage::Reading(download) => download.progress(),
            _ => self.read_progress,
        };
        Progress {
            retries: p.retries + self.retries + self.late_answers,
            ..p
        }
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_COUNT_DATA,
        MISSION_REQUEST_INT_DATA,
    };

    use super::*;
    use crate::link::convert::item_to_mavlink;
    use crate::link::testutil::{fence, mission, peers, typed, vehicle_header};

    #[test]
    fn answers_a_late_request_while_the_vehicle_is_busy_then_reads_back() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let items = mission(2);
        let wire: Vec<_> = items
            .iter()
            .map(|i| item_to_mavlink(i, 1, 1).unwrap())
            .collect();
        let mut r = Readback::new(peers(), TransferConfig::default(), wire.clone(), t0);
        assert!(matches!(
            r.poll_transmit(),
            Some(MavMessage::MISSION_REQUEST_LIST(_))
        ));
        // Still receiving: the vehicle refuses to list, and asks for the last item again.
        let denied = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: MavMissionResult::MAV_MISSION_DENIED,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        });
        r.handle(Input::Message(&h, &denied), t0);
        let again = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 1,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        r.handle(Input::Message(&h, &again), t0);
        assert!(matches!(r.poll_transmit(), Some(MavMessage::MISSION_ITEM_INT(i)) if i.seq == 1));
        // The next list succeeds.
        let at = r.deadline().unwrap();
        r.handle(Input::Tick, at);
        assert!(matches!(
            r.poll_transmit(),
            Some(MavMessage::MISSION_REQUEST_LIST(_))
        ));
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 2,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        });
        r.handle(Input::Message(&h, &count), at);
        for w in &wire {
            while r.poll_transmit().is_some() {}
            let mut back = w.clone();
            back.target_system = 255;
            back.target_component = 190;
            r.handle(Input::Message(&h, &MavMessage::MISSION_ITEM_INT(back)), at);
        }
        let outcome = r.poll_outcome().unwrap().unwrap();
        assert_eq!(outcome.downloaded.items.len(), 2);
        assert_eq!(outcome.late_answers, 1);
    }

    #[test]
    fn a_fence_readback_answers_late_fence_requests_only() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let items = fence();
        let wire: Vec<_> = items
            .iter()
            .map(|i| {
                let mut w = item_to_mavlink(i, 1, 1).unwrap();
                w.mission_type = fence_t;
                w
            })
            .collect();
        let mut r = Readback::of_list(
            MissionList::Fence,
            peers(),
            TransferConfig::default(),
            wire.clone(),
            t0,
        );
        assert!(
            matches!(r.poll_transmit(), Some(MavMessage::MISSION_REQUEST_LIST(l)) if l.mission_type == fence_t)
        );
        let request = |seq: u16, t: MavMissionType| {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 255,
                target_component: 190,
                mission_type: t,
            })
        };
        // A mission request is not the fence upload's.
        r.handle(
            Input::Message(&h, &request(8, MavMissionType::MAV_MISSION_TYPE_MISSION)),
            t0,
        );
        assert!(r.poll_transmit().is_none());
        // The vehicle lost our last fence item and asks again (its list request answer lost).
        r.handle(Input::Message(&h, &request(8, fence_t)), t0);
        assert!(
            matches!(r.poll_transmit(), Some(MavMessage::MISSION_ITEM_INT(i)) if i.seq == 8 && i.mission_type == fence_t)
        );
        let at = r.deadline().unwrap();
        r.handle(Input::Tick, at);
        assert!(matches!(
            r.poll_transmit(),
            Some(MavMessage::MISSION_REQUEST_LIST(_))
        ));
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: wire.len() as u16,
            target_system: 255,
            target_component: 190,
            mission_type: fence_t,
            opaque_id: 0,
        });
        r.handle(Input::Message(&h, &count), at);
        for w in &wire {
            while r.poll_transmit().is_some() {}
            let mut back = w.clone();
            back.target_system = 255;
            back.target_component = 190;
            let msg = typed(MavMessage::MISSION_ITEM_INT(back), fence_t);
            r.handle(Input::Message(&h, &msg), at);
        }
        let outcome = r.poll_outcome().unwrap().unwrap();
        assert_eq!(outcome.downloaded.items.len(), items.len());
        assert_eq!(outcome.late_answers, 1);
    }
}
