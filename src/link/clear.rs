//! Mission clear, ground-station side: MISSION_CLEAR_ALL (sent again every `timeout`, at most
//! `retries` times) → MISSION_ACK.

use std::collections::VecDeque;
use std::time::Instant;

use mavlink::dialects::ardupilotmega::{MavMessage, MavMissionResult, MISSION_CLEAR_ALL_DATA};

use super::error::{AckContext, TransferError};
use super::list::MissionList;
use super::machine::{Input, Machine, Partner, Peers, Progress, TransferConfig};

/// The clear state machine. [`Clear::new`] queues MISSION_CLEAR_ALL.
#[derive(Debug)]
pub(crate) struct Clear {
    list: MissionList,
    peers: Peers,
    partner: Partner,
    cfg: TransferConfig,
    sends: u32,
    resend_at: Option<Instant>,
    outbox: VecDeque<MavMessage>,
    outcome: Option<Result<(), TransferError>>,
}

impl Clear {
    /// Starts clearing the vehicle's mission.
    #[cfg(test)]
    pub(crate) fn new(peers: Peers, cfg: TransferConfig, now: Instant) -> Clear {
        Clear::of_list(MissionList::Mission, peers, cfg, now)
    }

    /// Starts clearing the vehicle's `list` (MISSION_CLEAR_ALL with its `mission_type`; only
    /// an ACK of that type answers it).
    pub(crate) fn of_list(
        list: MissionList,
        peers: Peers,
        cfg: TransferConfig,
        now: Instant,
    ) -> Clear {
        let mut c = Clear {
            list,
            peers,
            partner: Partner::new(peers),
            cfg,
            sends: 1,
            resend_at: Some(now + cfg.timeout),
            outbox: VecDeque::new(),
            outcome: None,
        };
        c.queue();
        c
    }

    fn queue(&mut self) {
        self.outbox
            .push_back(MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                mission_type: self.list.mav_type(),
            }));
    }

    fn finish(&mut self, r: Result<(), TransferError>) {
        self.resend_at = None;
        self.outcome = Some(r);
    }
}

impl Machine for Clear {
    type Output = ();

    fn handle(&mut self, input: Input<'_>, now: Instant) {
        let Some(resend_at) = self.resend_at else {
            return;
        };
        match input {
            Input::Message(from, MavMessage::MISSION_ACK(a))
                if a.mission_type == self.list.mav_type()
                    && self
                        .partner
                        .accepts(from, a.target_system, a.target_component) =>
            {
                match a.mavtype {
                    MavMissionResult::MAV_MISSION_ACCEPTED => self.finish(Ok(())),
                    error => self.finish(Err(TransferError::Rejected {
                        result: error,
                        context: AckContext::Request("MISSION_CLEAR_ALL"),
                    })),
                }
            }
            Input::Tick if now >= resend_at => {
                if self.sends > self.cfg.retries {
                    self.finish(Err(TransferError::NoAnswer {
                        request: "MISSION_CLEAR_ALL",
                        attempts: self.sends,
                        timeout: self.cfg.timeout,
                    }));
                } else {
                    self.sends += 1;
                    self.queue();
                    self.resend_at = Some(now + self.cfg.timeout);
                }
            }
            _ => {}
        }
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        self.resend_at
    }

    fn poll_outcome(&mut self) -> Option<Result<(), TransferError>> {
        self.outcome.take()
    }

    fn progress(&self) -> Progress {
        Progress {
            done: usize::from(self.outcome.is_some()),
            total: 1,
            retries: self.sends - 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{MavMissionType, MISSION_ACK_DATA};

    use super::*;
    use crate::link::testutil::{peers, typed, vehicle_header};

    fn ack(result: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: result,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    #[test]
    fn clears_on_ack_retries_and_reports_errors() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let mut c = Clear::new(peers(), TransferConfig::default(), t0);
        assert!(matches!(
            c.poll_transmit(),
            Some(MavMessage::MISSION_CLEAR_ALL(_))
        ));
        let at = c.deadline().unwrap();
        c.handle(Input::Tick, at);
        assert!(matches!(
            c.poll_transmit(),
            Some(MavMessage::MISSION_CLEAR_ALL(_))
        ));
        c.handle(
            Input::Message(&h, &ack(MavMissionResult::MAV_MISSION_ACCEPTED)),
            at,
        );
        assert_eq!(c.poll_outcome(), Some(Ok(())));

        let mut c = Clear::new(peers(), TransferConfig::default(), t0);
        c.handle(
            Input::Message(&h, &ack(MavMissionResult::MAV_MISSION_DENIED)),
            t0,
        );
        let err = c.poll_outcome().unwrap().unwrap_err().to_string();
        assert!(
            err.contains("DENIED") && err.contains("MISSION_CLEAR_ALL"),
            "{err}"
        );

        let mut c = Clear::new(peers(), TransferConfig::default(), t0);
        while let Some(at) = c.deadline() {
            c.handle(Input::Tick, at);
        }
        assert!(matches!(
            c.poll_outcome(),
            Some(Err(TransferError::NoAnswer { attempts: 6, .. }))
        ));
    }

    #[test]
    fn clearing_the_rally_points_waits_for_a_rally_ack_through_loss() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let rally_t = MavMissionType::MAV_MISSION_TYPE_RALLY;
        let mut c = Clear::of_list(MissionList::Rally, peers(), TransferConfig::default(), t0);
        assert!(
            matches!(c.poll_transmit(), Some(MavMessage::MISSION_CLEAR_ALL(m)) if m.mission_type == rally_t)
        );
        // The mission's ACK does not answer it; the request is lost once and sent again.
        c.handle(
            Input::Message(&h, &ack(MavMissionResult::MAV_MISSION_ACCEPTED)),
            t0,
        );
        assert!(c.poll_outcome().is_none());
        let at = c.deadline().unwrap();
        c.handle(Input::Tick, at);
        assert!(
            matches!(c.poll_transmit(), Some(MavMessage::MISSION_CLEAR_ALL(m)) if m.mission_type == rally_t)
        );
        let fence_ack = typed(
            ack(MavMissionResult::MAV_MISSION_ACCEPTED),
            MavMissionType::MAV_MISSION_TYPE_FENCE,
        );
        c.handle(Input::Message(&h, &fence_ack), at);
        assert!(c.poll_outcome().is_none());
        let rally_ack = typed(ack(MavMissionResult::MAV_MISSION_ACCEPTED), rally_t);
        c.handle(Input::Message(&h, &rally_ack), at);
        assert_eq!(c.poll_outcome(), Some(Ok(())));
        assert_eq!(c.progress().retries, 1);
    }
}
