//! A whole verified upload as one sans-IO machine: upload, read back, compare, and start again
//! with backoff when a lossy link made the vehicle give up.
//!
//! The vehicle drives an upload's retries and cancels it when they run out (our sim after
//! `retries` re-requests, ArduPilot after 8 s without progress). On a lossy link that is the
//! common way an upload fails, and starting it again is always safe: the next MISSION_COUNT
//! truncates and overwrites the vehicle's mission anyway. So an attempt that ends with the
//! vehicle's OPERATION_CANCELLED, with its silence mid-transfer, or (with a readback) with an
//! unacknowledged upload whose readback still differs once the vehicle has gone quiet, is
//! followed by another one after a backoff (0.25 s, doubling, at most `timeout`), up to
//! [`RestartPolicy::attempts`]. An upload the vehicle acknowledged and a readback that differs
//! anyway is a verification failure, never retried: the vehicle stored something else.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{MavMessage, MavMissionResult, MISSION_ITEM_INT_DATA};

use super::error::TransferError;
use super::list::MissionList;
use super::machine::{Input, Machine, Peers, Progress, TransferConfig};
use super::readback::{Readback, ReadbackOutcome};
use super::upload::{Upload, UploadOutcome};
use super::verify::{compare, compare_checksums, CompareRules, Mismatch, VerifyReport};
use crate::mission::MissionItem;

/// How often a verified upload starts again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RestartPolicy {
    /// Attempts in all (the first one included).
    pub(crate) attempts: u32,
    /// The wait before the first restart; it doubles for each further one.
    first_backoff: Duration,
    /// The longest wait between attempts.
    max_backoff: Duration,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        RestartPolicy {
            attempts: 8,
            first_backoff: Duration::from_millis(250),
            max_backoff: Duration::from_millis(1500),
        }
    }
}

impl RestartPolicy {
    /// The wait before attempt `next` (2, 3, ...).
    fn backoff(&self, next: u32) -> Duration {
        let doublings = next.saturating_sub(2).min(16);
        self.first_backoff
            .saturating_mul(1 << doublings)
            .min(self.max_backoff)
    }
}

/// The phase a verified upload is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stage {
    /// Sending the mission (or waiting to start again).
    Upload,
    /// Reading it back.
    Verify,
}

/// What the readback of an upload found.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Verification {
    /// No readback was asked for: the upload stands on the vehicle's ACK alone.
    NotRead,
    /// Read back, and every item matches by the rules.
    Verified(VerifyReport),
    /// Read back, and the vehicle holds something else.
    Mismatched(Mismatch),
}

/// How a verified upload ended, when the transfer itself did not fail.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct UploadVerifyOutcome {
    /// The last attempt's transfer, with the counters of all attempts added up.
    pub(crate) outcome: UploadOutcome,
    /// Attempts made (1 when nothing had to start again).
    pub(crate) attempts: u32,
    /// Readback requests sent again (all readbacks).
    pub(crate) verify_retries: u32,
    /// What the readback found.
    pub(crate) verified: Verification,
    /// Time spent uploading (all attempts and backoffs).
    pub(crate) upload_time: Duration,
    /// Time spent reading back.
    pub(crate) verify_time: Duration,
}

#[derive(Debug)]
enum Running {
    Uploading(Box<Upload>),
    Backoff { until: Instant },
    Reading(Box<Readback>),
    Finished,
}

/// Upload, readback and restarts (see the module documentation).
#[derive(Debug)]
pub(crate) struct UploadVerify {
    list: MissionList,
    peers: Peers,
    cfg: TransferConfig,
    items: Vec<MissionItem>,
    wire: Vec<MISSION_ITEM_INT_DATA>,
    rules: Option<CompareRules>,
    policy: RestartPolicy,
    attempt: u32,
    readback_attempt: u32,
    running: Running,
    /// The last attempt's transfer (for the readback's decision and the report).
    last: Option<UploadOutcome>,
    totals: UploadOutcome,
    verify_retries: u32,
    /// Why the first attempt failed, reported if a later one cannot even start.
    first_failure: Option<TransferError>,
    phase_started: Instant,
    upload_time: Duration,
    verify_time: Duration,
    /// The stage and progress before the machine finished, reported once it has.
    finished_as: (Stage, Progress),
    outbox: VecDeque<MavMessage>,
    outcome: Option<Result<UploadVerifyOutcome, TransferError>>,
}

/// The vehicle cancelled for a timeout, or went silent mid-transfer (a lost cancel looks the same).
fn vehicle_gave_up(e: &TransferError) -> bool {
    matches!(
        e,
        TransferError::Rejected {
            result: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ..
        } | TransferError::VehicleSilent { .. }
    )
}

impl UploadVerify {
    /// Starts uploading the mission `items` (seq 0, 1, ...); with `rules`, the mission is read
    /// back and compared under them.
    pub(crate) fn new(
        items: Vec<MissionItem>,
        peers: Peers,
        cfg: TransferConfig,
        rules: Option<CompareRules>,
        policy: RestartPolicy,
        now: Instant,
    ) -> Result<UploadVerify, TransferError> {
        UploadVerify::of_list(MissionList::Mission, items, peers, cfg, rules, policy, now)
    }

    /// Starts uploading `items` (seq 0, 1, ...) as the vehicle's `list`; with `rules`, that list
    /// is read back and compared under them.
    pub(crate) fn of_list(
        list: MissionList,
        items: Vec<MissionItem>,
        peers: Peers,
        cfg: TransferConfig,
        rules: Option<CompareRules>,
        policy: RestartPolicy,
        now: Instant,
    ) -> Result<UploadVerify, TransferError> {
        let first = Self::attempt(list, &items, peers, cfg, rules.is_some(), now)?;
        let wire = first.wire_items().to_vec();
        let mut machine = UploadVerify {
            list,
            peers,
            cfg,
            items,
            wire,
            rules,
            policy,
            attempt: 1,
            readback_attempt: 0,
            running: Running::Uploading(Box::new(first)),
            last: None,
            totals: UploadOutcome::default(),
            verify_retries: 0,
            first_failure: None,
            phase_started: now,
            upload_time: Duration::ZERO,
            verify_time: Duration::ZERO,
            finished_as: (Stage::Upload, Progress::default()),
            outbox: VecDeque::new(),
            outcome: None,
        };
        machine.pump(now);
        Ok(machine)
    }

    fn attempt(
        list: MissionList,
        items: &[MissionItem],
        peers: Peers,
        cfg: TransferConfig,
        verify: bool,
        now: Instant,
    ) -> Result<Upload, TransferError> {
        let upload = Upload::of_list(list, items.to_vec(), peers, cfg, now)?;
        // The readback settles a lost final ACK: wait one timeout for it, not the whole window.
        Ok(if verify {
            upload.with_ack_grace(cfg.timeout)
        } else {
            upload
        })
    }

    /// The phase now.
    pub(crate) fn stage(&self) -> Stage {
        match self.running {
            Running::Reading(_) => Stage::Verify,
            Running::Finished => self.finished_as.0,
            _ => Stage::Upload,
        }
    }

    fn add_up(&mut self, o: &UploadOutcome) {
        self.totals.items_sent += o.items_sent;
        self.totals.repeats += o.repeats;
        self.totals.count_resends += o.count_resends;
        self.totals.invalid_sequence_tolerated += o.invalid_sequence_tolerated;
    }

    fn finish(&mut self, now: Instant, result: Result<Verification, TransferError>) {
        self.close_phase(now);
        self.finished_as = (self.stage(), self.progress());
        self.running = Running::Finished;
        let last = self.last.clone().unwrap_or_default();
        self.outcome = Some(result.map(|verified| UploadVerifyOutcome {
            outcome: UploadOutcome {
                acknowledged: last.acknowledged,
                ..self.totals.clone()
            },
            attempts: self.attempt,
            verify_retries: self.verify_retries,
            verified,
            upload_time: self.upload_time,
            verify_time: self.verify_time,
        }));
    }

    fn close_phase(&mut self, now: Instant) {
        let spent = now.saturating_duration_since(self.phase_started);
        match self.running {
            Running::Reading(_) => self.verify_time += spent,
            _ => self.upload_time += spent,
        }
        self.phase_started = now;
    }

    /// Starts again after a backoff, or fails with `error` when the attempts are used up.
    fn restart_or_fail(&mut self, now: Instant, error: TransferError) {
        if self.attempt >= self.policy.attempts {
            let error = if self.attempt > 1 {
                TransferError::Exhausted {
                    attempts: self.attempt,
                    last: Box::new(error),
                }
            } else {
                error
            };
            return self.finish(now, Err(error));
        }
        tracing::warn!(attempt = self.attempt, %error, "upload interrupted; starting it again");
        self.first_failure.get_or_insert(error);
        self.close_phase(now);
        self.attempt += 1;
        self.running = Running::Backoff {
            until: now + self.policy.backoff(self.attempt),
        };
    }

    /// Moves the running machine's messages out and acts on its outcome.
    fn pump(&mut self, now: Instant) {
        match &mut self.running {
            Running::Uploading(upload) => {
                while let Some(m) = upload.poll_transmit() {
                    self.outbox.push_back(m);
                }
                if let Some(result) = upload.poll_outcome() {
                    self.on_uploaded(now, result);
                }
            }
            Running::Reading(readback) => {
                while let Some(m) = readback.poll_transmit() {
                    self.outbox.push_back(m);
                }
                if let Some(result) = readback.poll_outcome() {
                    self.on_read_back(now, result);
                }
            }
            Running::Backoff { until } => {
                if now >= *until {
                    self.close_phase(now);
                    match Self::attempt(
                        self.list,
                        &self.items,
                        self.peers,
                        self.cfg,
                        self.rules.is_some(),
                        now,
                    ) {
                        Ok(upload) => {
                            self.running = Running::Uploading(Box::new(upload));
                            self.pump(now);
                        }
                        Err(e) => self.finish(now, Err(e)),
                    }
                }
            }
            Running::Finished => {}
        }
    }

    /// An upload attempt ended: read the list back (or finish without), start again or fail.
    fn on_uploaded(&mut self, now: Instant, result: Result<UploadOutcome, TransferError>) {
        match result {
            Ok(outcome) => {
                self.add_up(&outcome);
                self.last = Some(outcome.clone());
                let Some(rules) = self.rules else {
                    return self.finish(now, Ok(Verification::NotRead));
                };
                self.close_phase(now);
                self.readback_attempt = 1;
                let mut readback =
                    Readback::of_list(self.list, self.peers, self.cfg, self.wire.clone(), now);
                if !outcome.acknowledged {
                    readback = readback.unacknowledged(self.items.clone(), rules);
                }
                self.running = Running::Reading(Box::new(readback));
                self.pump(now);
            }
            Err(e) if vehicle_gave_up(&e) => self.restart_or_fail(now, e),
            // A vehicle that does not even answer a fresh MISSION_COUNT is gone: report
            // why the first attempt ended, which says more than the silence after it.
            Err(e @ TransferError::NoAnswer { .. }) => {
                let first = self.first_failure.take();
                self.finish(now, Err(first.unwrap_or(e)))
            }
            Err(e) => self.finish(now, Err(e)),
        }
    }

    /// The readback ended: the verdict, another upload attempt, or another readback.
    fn on_read_back(&mut self, now: Instant, result: Result<ReadbackOutcome, TransferError>) {
        let rules = self.rules.unwrap_or_else(CompareRules::exact);
        match result {
            Ok(rb) => {
                self.verify_retries += rb.downloaded.retries;
                self.totals.repeats += rb.late_answers;
                if rb.acknowledged {
                    if let Some(last) = self.last.as_mut() {
                        last.acknowledged = true;
                    }
                }
                let acknowledged = self.last.as_ref().is_some_and(|l| l.acknowledged);
                if rb.upload_cancelled {
                    let e = TransferError::Rejected {
                        result: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                        context: super::error::AckContext::Request("the readback"),
                    };
                    return self.restart_or_fail(now, e);
                }
                let accepted = self.last.as_ref().map_or(0, |l| l.mission_id);
                let verdict = compare_checksums(
                    compare(&self.items, &rb.downloaded.items, &rules),
                    accepted,
                    rb.downloaded.mission_id,
                    self.items.len(),
                );
                match verdict {
                    Ok(report) => self.finish(now, Ok(Verification::Verified(report))),
                    Err(mismatch) if !acknowledged && self.attempt < self.policy.attempts => {
                        tracing::warn!(%mismatch, "unacknowledged upload did not stick; starting it again");
                        self.close_phase(now);
                        self.attempt += 1;
                        self.running = Running::Backoff {
                            until: now + self.policy.backoff(self.attempt),
                        };
                    }
                    Err(mismatch) => self.finish(now, Ok(Verification::Mismatched(mismatch))),
                }
            }
            // A readback only reads: on a lossy link, asking again is always safe.
            Err(e @ TransferError::NoAnswer { .. }) if self.readback_attempt < 3 => {
                tracing::warn!(error = %e, "readback got no answer; asking again");
                self.readback_attempt += 1;
                self.running = Running::Reading(Box::new(Readback::of_list(
                    self.list,
                    self.peers,
                    self.cfg,
                    self.wire.clone(),
                    now,
                )));
                self.pump(now);
            }
            Err(e) => self.finish(now, Err(e)),
        }
    }
}

impl Machine for UploadVerify {
    type Output = UploadVerifyOutcome;

    fn handle(&mut self, input: Input<'_>, now: Instant) {
        match &mut self.running {
            Running::Uploading(upload) => upload.handle(input, now),
            Running::Reading(readback) => readback.handle(input, now),
            Running::Backoff { .. } | Running::Finished => {}
        }
        self.pump(now);
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        match &self.running {
            Running::Uploading(upload) => upload.deadline(),
            Running::Reading(readback) => readback.deadline(),
            Running::Backoff { until } => Some(*until),
            Running::Finished => None,
        }
    }

    fn poll_outcome(&mut self) -> Option<Result<UploadVerifyOutcome, TransferError>> {
        self.outcome.take()
    }

    fn progress(&self) -> Progress {
        let p = match &self.running {
            Running::Uploading(upload) => upload.progress(),
            Running::Reading(readback) => readback.progress(),
            Running::Finished => return self.finished_as.1,
            Running::Backoff { .. } => Progress {
                total: self.items.len(),
                ..Progress::default()
            },
        };
        Progress {
            retries: p.retries
                + self.totals.repeats
                + self.totals.count_resends
                + self.verify_retries,
            ..p
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use mavlink::dialects::ardupilotmega::MavMessage;

    use super::*;
    use crate::link::sim::virtual_link::{run_virtual, seeded_loss, Direction};
    use crate::link::sim::List;
    use crate::link::sim::{HomePosition, MissionServerConfig, SimVehicle, VehicleConfig};
    use crate::link::testutil::{fence, gcs_header, mission, peers, rally};

    fn vehicle(mission: MissionServerConfig, t0: Instant) -> SimVehicle {
        SimVehicle::new(
            VehicleConfig {
                mission,
                ..VehicleConfig::default()
            },
            t0,
        )
    }

    fn machine(n: usize, rules: CompareRules, t0: Instant) -> UploadVerify {
        UploadVerify::new(
            mission(n),
            peers(),
            TransferConfig::default(),
            Some(rules),
            RestartPolicy::default(),
            t0,
        )
        .unwrap()
    }

    /// Runs `m` against `v` for at most `limit_s` seconds of protocol time.
    fn run(
        m: &mut UploadVerify,
        v: &mut SimVehicle,
        drop: &mut dyn FnMut(Direction, &MavMessage) -> bool,
        limit_s: u64,
    ) -> crate::link::sim::virtual_link::VirtualRun<UploadVerifyOutcome> {
        let t0 = Instant::now();
        run_virtual(m, gcs_header(), v, drop, t0, Duration::from_secs(limit_s))
    }

    /// The reported case: a strict vehicle that lists its old mission while it is still
    /// receiving, re-requesting every 1 s; the last item is lost, then its first re-request.
    #[test]
    #[allow(deprecated)] // The sim asks for items with MISSION_REQUEST, as ArduPilot does.
    fn a_readback_that_disagrees_mid_upload_is_not_final() {
        let t0 = Instant::now();
        let mut v = vehicle(
            MissionServerConfig {
                item_timeout: Duration::from_secs(1),
                retries: 7,
                keep_on_failure: true,
                list_during_upload: true,
                ..MissionServerConfig::default()
            },
            t0,
        );
        let mut m = machine(6, CompareRules::exact(), t0);
        let (mut item_lost, mut request_lost) = (false, false);
        let mut drop = |d: Direction, msg: &MavMessage| match (d, msg) {
            (Direction::Up, MavMessage::MISSION_ITEM_INT(i)) if i.seq == 5 && !item_lost => {
                item_lost = true;
                true
            }
            (Direction::Down, MavMessage::MISSION_REQUEST(r))
                if r.seq == 5 && item_lost && !request_lost =>
            {
                request_lost = true;
                true
            }
            _ => false,
        };
        let run = run(&mut m, &mut v, &mut drop, 120);
        assert!(item_lost && request_lost);
        let done = run.outcome.unwrap().unwrap();
        assert!(
            matches!(done.verified, Verification::Verified(_)),
            "{:?}",
            done.verified
        );
        // It took no new attempt: the readback waited for the vehicle to finish.
        assert_eq!(done.attempts, 1);
        assert_eq!(v.store().len(), 6);
    }

    /// Uploads and verifies `(items, loss)` for 20 seeds each, with `cfg`, to a vehicle with
    /// `server`, and checks the vehicle holds them all.
    fn assert_every_seed_verifies(
        cases: &[(usize, f64)],
        cfg: TransferConfig,
        server: MissionServerConfig,
    ) {
        for &(n, loss) in cases {
            for seed in 0..20 {
                let t0 = Instant::now();
                let mut v = vehicle(server, t0);
                let rules = Some(CompareRules::ardupilot(false));
                let policy = RestartPolicy::default();
                let mut m = UploadVerify::new(mission(n), peers(), cfg, rules, policy, t0).unwrap();
                let mut drop = seeded_loss(loss, seed);
                let run = run(&mut m, &mut v, &mut drop, 900);
                let done = run
                    .outcome
                    .unwrap()
                    .unwrap_or_else(|e| panic!("{n} items, seed {seed}: {e}"));
                assert!(
                    matches!(done.verified, Verification::Verified(_)),
                    "{n} items, seed {seed}: {:?}",
                    done.verified
                );
                assert_eq!(v.store().len(), n);
            }
        }
    }

    #[test]
    fn every_seed_verifies_at_30_percent_loss() {
        let cases = [(6, 0.3), (19, 0.3), (40, 0.3)];
        assert_every_seed_verifies(&cases, TransferConfig::default(), Default::default());
    }

    /// The same with ArduPilot's pipeline: items sent ahead of the requests, several item
    /// requests in flight in the readback, and the vehicle's re-requests at ArduPilot's 1 s for
    /// 8 s (at 30 % loss each way a long mission loses the same item 8 times in a row in about
    /// one upload in two, and the vehicle cancels, pipelined or not: 120 items at 10 %).
    #[test]
    fn every_seed_verifies_pipelined_at_30_percent_loss() {
        let ardupilot = MissionServerConfig {
            item_timeout: Duration::from_secs(1),
            retries: 8,
            ..MissionServerConfig::default()
        };
        let cases = [(6, 0.3), (19, 0.3), (120, 0.1)];
        assert_every_seed_verifies(
            &cases,
            TransferConfig::default().for_autopilot(3),
            ardupilot,
        );
    }

    #[test]
    fn a_vehicle_that_always_cancels_is_reported_after_every_attempt() {
        let t0 = Instant::now();
        let mut v = vehicle(MissionServerConfig::default(), t0);
        let mut m = machine(4, CompareRules::exact(), t0);
        let mut drop = |d: Direction, msg: &MavMessage| {
            d == Direction::Up && matches!(msg, MavMessage::MISSION_ITEM_INT(i) if i.seq == 2)
        };
        let run = run(&mut m, &mut v, &mut drop, 600);
        let err = run.outcome.unwrap().unwrap_err();
        assert!(
            matches!(err, TransferError::Exhausted { attempts: 8, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("tried 8 times"), "{err}");
        // Truncated and overwritten as ArduPilot does: the first two new items are there.
        assert_eq!(v.store().len(), 2);
    }

    #[test]
    fn an_acknowledged_upload_that_reads_back_differently_is_not_retried() {
        let t0 = Instant::now();
        let mut v = SimVehicle::new(
            VehicleConfig {
                home: Some(HomePosition {
                    lat_deg: 1.0,
                    lon_deg: 2.0,
                    alt_m: 3.0,
                }),
                ..VehicleConfig::default()
            },
            t0,
        );
        let mut m = machine(3, CompareRules::exact(), t0);
        let run = run(&mut m, &mut v, &mut |_, _| false, 60);
        let done = run.outcome.unwrap().unwrap();
        assert_eq!(done.attempts, 1);
        let Verification::Mismatched(mismatch) = done.verified else {
            panic!("not a mismatch: {:?}", done.verified)
        };
        assert!(mismatch.to_string().contains("item 0"), "{mismatch}");
    }

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let p = RestartPolicy::default();
        assert_eq!(p.backoff(2), Duration::from_millis(250));
        assert_eq!(p.backoff(3), Duration::from_millis(500));
        assert_eq!(p.backoff(5), Duration::from_millis(1500));
        assert_eq!(p.backoff(40), Duration::from_millis(1500));
    }

    /// A fence and the rally points verify through the same machine at 30 % loss, under the
    /// ArduPilot rules (the sim stores them as ArduPilot does), and leave the mission alone.
    #[test]
    fn fence_and_rally_verify_by_type_at_30_percent_loss() {
        for (list, items, stored) in [
            (MissionList::Fence, fence(), List::Fence),
            (MissionList::Rally, rally(), List::Rally),
        ] {
            for seed in 0..10 {
                let t0 = Instant::now();
                let mut v = vehicle(MissionServerConfig::default(), t0);
                let mut m = UploadVerify::of_list(
                    list,
                    items.clone(),
                    peers(),
                    TransferConfig::default(),
                    Some(CompareRules::ardupilot(false).for_list(list)),
                    RestartPolicy::default(),
                    t0,
                )
                .unwrap();
                let mut drop = seeded_loss(0.3, seed);
                let run = run(&mut m, &mut v, &mut drop, 600);
                let done = run
                    .outcome
                    .unwrap()
                    .unwrap_or_else(|e| panic!("{list}, seed {seed}: {e}"));
                assert!(
                    matches!(done.verified, Verification::Verified(_)),
                    "{list}, seed {seed}: {:?}",
                    done.verified
                );
                assert_eq!(v.store().list(stored).len(), items.len());
                // The mission is only home, as before.
                assert_eq!(v.store().len(), 1);
            }
        }
    }

    #[test]
    fn a_fence_the_vehicle_refuses_is_not_retried() {
        let t0 = Instant::now();
        let mut v = vehicle(MissionServerConfig::default(), t0);
        let mut items = fence();
        // A polygon that says 4 vertices but has 3 in a row: ArduPilot refuses the whole fence.
        items[3].command = crate::mission::Command(5000);
        let mut m = UploadVerify::of_list(
            MissionList::Fence,
            items,
            peers(),
            TransferConfig::default(),
            Some(CompareRules::ardupilot(false).for_list(MissionList::Fence)),
            RestartPolicy::default(),
            t0,
        )
        .unwrap();
        let run = run(&mut m, &mut v, &mut |_, _| false, 60);
        let err = run.outcome.unwrap().unwrap_err();
        assert!(err.to_string().contains("ERROR"), "{err}");
        assert!(v.store().list(List::Fence).is_empty());
    }
}
