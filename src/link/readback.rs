//! The readback after an upload: a [`Download`] that still answers the vehicle's late item
//! requests from the upload.
//!
//! An upload may end without its final ACK (lost on the way back, or not sent yet: ArduPilot
//! defers it until it has checksummed the new mission). If in fact our last item was lost, the
//! vehicle is still receiving: it requests that item again and refuses to list its mission
//! (DENIED) until it has it. Answering those requests here, while the download retries its
//! MISSION_REQUEST_LIST, lets the upload complete instead of timing out on the vehicle's side.
//! Requests are only ever answered, never anticipated.

use std::collections::VecDeque;
use std::time::Instant;

use mavlink::dialects::ardupilotmega::{MavMessage, MavMissionType, MISSION_ITEM_INT_DATA};

use super::download::{Download, Downloaded};
use super::error::TransferError;
use super::machine::{Input, Machine, Peers, Progress, TransferConfig};

/// A download that keeps answering the upload's item requests.
#[derive(Debug)]
pub struct Readback {
    download: Download,
    peers: Peers,
    wire: Vec<MISSION_ITEM_INT_DATA>,
    late: VecDeque<MavMessage>,
    late_answers: u32,
}

impl Readback {
    /// Starts reading back; `wire` are the items just uploaded.
    pub fn new(
        peers: Peers,
        cfg: TransferConfig,
        wire: Vec<MISSION_ITEM_INT_DATA>,
        now: Instant,
    ) -> Readback {
        Readback {
            download: Download::new(peers, cfg, now),
            peers,
            wire,
            late: VecDeque::new(),
            late_answers: 0,
        }
    }

    /// Item requests of the upload answered during the readback.
    pub fn late_answers(&self) -> u32 {
        self.late_answers
    }
}

impl Machine for Readback {
    type Output = (Downloaded, u32);

    // MISSION_REQUEST is deprecated, but ArduPilot sends it during uploads.
    #[allow(deprecated)]
    fn handle(&mut self, input: Input<'_>, now: Instant) {
        if let Input::Message(from, msg) = input {
            let seq = match msg {
                MavMessage::MISSION_REQUEST_INT(r)
                    if r.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION
                        && self
                            .peers
                            .is_for_us(from, r.target_system, r.target_component) =>
                {
                    Some(r.seq)
                }
                MavMessage::MISSION_REQUEST(r)
                    if r.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION
                        && self
                            .peers
                            .is_for_us(from, r.target_system, r.target_component) =>
                {
                    Some(r.seq)
                }
                _ => None,
            };
            if let Some(item) = seq.and_then(|s| self.wire.get(usize::from(s))) {
                self.late_answers += 1;
                self.late
                    .push_back(MavMessage::MISSION_ITEM_INT(item.clone()));
                return;
            }
        }
        self.download.handle(input, now);
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.late
            .pop_front()
            .or_else(|| self.download.poll_transmit())
    }

    fn deadline(&self) -> Option<Instant> {
        self.download.deadline()
    }

    fn poll_outcome(&mut self) -> Option<Result<(Downloaded, u32), TransferError>> {
        let late = self.late_answers;
        self.download.poll_outcome().map(|r| r.map(|d| (d, late)))
    }

    fn progress(&self) -> Progress {
        let p = self.download.progress();
        Progress {
            retries: p.retries + self.late_answers,
            ..p
        }
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        MavMissionResult, MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_REQUEST_INT_DATA,
    };

    use super::*;
    use crate::link::convert::item_to_mavlink;
    use crate::link::testutil::{mission, peers, vehicle_header};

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
        let (downloaded, late) = r.poll_outcome().unwrap().unwrap();
        assert_eq!(downloaded.items.len(), 2);
        assert_eq!(late, 1);
    }
}
