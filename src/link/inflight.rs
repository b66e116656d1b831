//! Replacing the mission of a vehicle that flies it, as a sans-IO state machine: never one item
//! written while the vehicle is in AUTO.
//!
//! ArduCopter in AUTO restarts its current command on every mission write and flies whatever item
//! sits at the current index at that moment (`AP_Mission_ChangeDetector`, "Auto mission changed,
//! restarted command"); MISSION_COUNT truncates its mission at once, so a cut transfer leaves old
//! and new items mixed. GUIDED stops the mission (`ModeAuto::exit` calls `mission.stop()`), so the
//! sequence is, each step checked before the next:
//!
//! 1. **guided**: DO_SET_MODE GUIDED, confirmed by its COMMAND_ACK and by a HEARTBEAT in GUIDED.
//!    ArduCopter's GUIDED starts at the vehicle's stopping point, so the vehicle holds there;
//! 2. **upload** and 3. **verify**: the whole mission (`UploadVerify`), read back and compared;
//! 4. **set_current**: DO_SET_MISSION_CURRENT to the first item to fly ([`first_item_to_fly`]),
//!    confirmed by its ACK and by MISSION_CURRENT;
//! 5. **auto**: DO_SET_MODE AUTO, confirmed by its ACK and a HEARTBEAT in AUTO.
//!
//! AUTO is commanded only from a verified readback: the state that sends it is built from the
//! [`VerifyReport`] alone. Any failure (upload refused, readback mismatch, no answer) leaves the
//! vehicle holding in GUIDED; a mode the pilot picks meanwhile aborts the sequence. Every step is
//! recorded with its time ([`StepRecord`]).
//!
//! PX4 runs the same sequence with its own modes (`super::modes`): Hold (AUTO.LOITER) where
//! ArduCopter uses GUIDED, AUTO.MISSION for AUTO, the current item by MISSION_SET_CURRENT in
//! PX4's seqs (ours less one: it has no home item; PX4 answers DO_SET_MISSION_CURRENT with
//! MAV_RESULT_FAILED). PX4 stores an upload double-buffered, so a cut
//! transfer cannot mix missions; but in Mission mode it would fly the new mission from its old
//! index, which is why it too holds while the mission changes.
//!
//! [`preconditions`] decides whether the sequence applies: an armed ArduCopter in AUTO or PX4 in
//! AUTO.MISSION. An armed vehicle in another mode does not fly its mission: the mission is
//! replaced without a mode change ([`Hold::Keep`]). Other autopilots armed are refused.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavCmd, MavMessage, MavMissionResult, MavMissionType, MavResult, COMMAND_LONG_DATA,
    MISSION_ACK_DATA,
};
use mavlink::MavHeader;
use serde::{Deserialize, Serialize};

use super::error::TransferError;
use super::flight_state::{Firmware, FlightState};
use super::machine::{Input, Machine, Peers, Progress, TransferConfig};
use super::modes::{Autopilot, Mode};
use super::upload_verify::{RestartPolicy, Stage, UploadVerify, UploadVerifyOutcome, Verification};
use super::verify::{CompareRules, Mismatch, VerifyReport};
use crate::mission::{Command, MissionItem};

/// MISSION_CURRENT's message id, and the interval it is asked for at (2 Hz), microseconds.
const MISSION_CURRENT_ID: f32 = 42.0;
const MISSION_CURRENT_INTERVAL_US: f32 = 500_000.0;
/// The last navigation command number (MAV_CMD_NAV_LAST): below it, a command moves the vehicle.
const NAV_LAST: u16 = 95;

/// One step of the sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Step {
    /// A re-plan's first step: GUIDED to the commit point on the current leg.
    Commit,
    /// A re-plan that found a new zone inside the stopping distance: BRAKE where it is.
    Brake,
    /// A re-plan's planning from the commit point.
    Plan,
    /// A re-plan's fence with the new zones as exclusions (`add_to_fence`), uploaded and read
    /// back while the vehicle holds at the commit point.
    Fence,
    /// Switching to GUIDED (the vehicle then holds at its stopping point).
    Guided,
    /// Switching to PX4's Hold (the vehicle then holds at its stopping point).
    Hold,
    /// Sending the mission.
    Upload,
    /// Reading it back and comparing.
    Verify,
    /// Setting the first item to fly as the current one.
    SetCurrent,
    /// Switching back to AUTO.
    Auto,
    /// A re-plan's last step: the vehicle flies the new mission's first item.
    Resumed,
    /// A re-plan's upload attempt that failed (the link lost, a step not confirmed): the vehicle
    /// holds in GUIDED and the sequence is redone once it is heard again.
    Retry,
}

impl std::fmt::Display for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Step::Commit => "commit",
            Step::Brake => "brake",
            Step::Plan => "plan",
            Step::Fence => "fence",
            Step::Resumed => "resumed",
            Step::Retry => "retry",
            Step::Guided => "guided",
            Step::Hold => "hold",
            Step::Upload => "upload",
            Step::Verify => "verify",
            Step::SetCurrent => "set_current",
            Step::Auto => "auto",
        })
    }
}

/// A step done, with how long it took.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Which step.
    pub step: Step,
    /// Seconds from the step's start to its confirmation.
    pub took_s: f64,
    /// What confirmed it, in words.
    pub note: String,
}

/// The steps done, in words for a message: `guided 0.21 s, upload 0.03 s`, or `none`.
pub fn describe_steps(steps: &[StepRecord]) -> String {
    if steps.is_empty() {
        return "none".into();
    }
    let done: Vec<String> = steps
        .iter()
        .map(|s| format!("{} {:.2} s", s.step, s.took_s))
        .collect();
    done.join(", ")
}

/// Whether the sequence takes the vehicle out of AUTO and back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// The autopilot's hold mode first (ArduCopter's GUIDED, PX4's Hold), its mission mode at
    /// the end (a vehicle flying its mission).
    OffMission(Autopilot),
    /// The vehicle is armed in `custom_mode`, not flying its mission: upload, verify and set the
    /// current item without a mode change; the sequence aborts if the mode changes meanwhile.
    Keep(u32),
}

/// Why in-flight replacement does not start, or where it stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InFlightError {
    /// Not started: the sequence does not apply to this vehicle.
    #[error("{0}")]
    Unsupported(String),
    /// The vehicle refused a command.
    #[error("step {step}: the vehicle refused {command} ({result:?})")]
    Refused {
        /// Where.
        step: Step,
        /// The command, by name.
        command: &'static str,
        /// Its COMMAND_ACK result.
        result: MavResult,
    },
    /// The vehicle never confirmed a step.
    #[error("step {step}: not confirmed after {tries} tries ({waited_for})")]
    NotConfirmed {
        /// Where.
        step: Step,
        /// Commands sent.
        tries: u32,
        /// What was missing.
        waited_for: &'static str,
    },
    /// The mode changed to one the sequence did not ask for (a pilot, or a failsafe).
    #[error(
        "step {step}: the vehicle switched to {mode} meanwhile (a pilot or a failsafe): aborted"
    )]
    ModeChanged {
        /// Where.
        step: Step,
        /// The mode it reported.
        mode: String,
    },
    /// The transfer failed.
    #[error("step {step}: {error}")]
    Transfer {
        /// Where.
        step: Step,
        /// Why.
        error: TransferError,
    },
    /// The readback differs from the mission.
    #[error("step verify: the vehicle holds another mission than the one sent: {0}")]
    Mismatch(Mismatch),
}

/// How the sequence ended badly: the error, the steps done before it, and where that leaves the
/// vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct InFlightFailure {
    /// What went wrong.
    pub(crate) error: InFlightError,
    /// The steps confirmed before it.
    pub steps: Vec<StepRecord>,
    /// The vehicle's situation, in words ("holds in GUIDED ...").
    pub(crate) left: String,
}

impl std::fmt::Display for InFlightFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}; {}", self.error, self.left)
    }
}

impl std::error::Error for InFlightFailure {}

/// A completed replacement.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct InFlightDone {
    /// The steps, in order, with their times.
    pub(crate) steps: Vec<StepRecord>,
    /// The transfer and its readback.
    pub(crate) upload: UploadVerifyOutcome,
    /// The comparison that verified the readback.
    pub(crate) verified: VerifyReport,
    /// The item made current (the vehicle flies it once in AUTO).
    first_item: u16,
}

/// What the machine yields: it always finishes with one of these (a failed step is a result of
/// its own, not a transfer error, so that the caller learns where the vehicle was left).
type InFlightOutcome = Result<InFlightDone, InFlightFailure>;

/// Timing of the command steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct InFlightConfig {
    /// The mission transfer's timeouts and retries.
    pub(crate) transfer: TransferConfig,
    /// How long a command waits for its ACK and its confirmation before it is sent again (a
    /// heartbeat comes once a second: at least 1.5 s).
    pub(crate) command_timeout: Duration,
    /// Commands sent per step before giving up.
    pub(crate) command_tries: u32,
}

impl Default for InFlightConfig {
    fn default() -> Self {
        InFlightConfig {
            transfer: TransferConfig::default(),
            command_timeout: Duration::from_millis(2500),
            command_tries: 4,
        }
    }
}

/// Whether, and how, a vehicle's mission may be replaced in flight: `Ok(None)` disarmed (an
/// ordinary upload), `Ok(Some(hold))` the sequence to run, `Err` why not.
pub fn preconditions(flight: &FlightState) -> Result<Option<Hold>, InFlightError> {
    if !flight.armed {
        return Ok(None);
    }
    match flight.firmware {
        Firmware::Copter if flight.in_auto() => Ok(Some(Hold::OffMission(Autopilot::ArduCopter))),
        Firmware::Px4 if flight.in_auto() => Ok(Some(Hold::OffMission(Autopilot::Px4))),
        Firmware::Other => Err(InFlightError::Unsupported(format!(
            "the vehicle is armed and its autopilot is not one antplan knows ({}): whether it \
             flies its mission cannot be told; nothing was uploaded",
            flight.mode()
        ))),
        _ if flight.in_auto() => Err(InFlightError::Unsupported(format!(
            "the vehicle is armed in {}: in-flight replacement takes an ArduCopter out of AUTO \
             and back (a PX4 out of AUTO.MISSION and back); for this vehicle switch it out of \
             AUTO first (a mission write in AUTO \
             restarts the command it flies); nothing was uploaded",
            flight.mode()
        ))),
        _ => Ok(Some(Hold::Keep(flight.custom_mode))),
    }
}

/// The item the vehicle flies first once back in AUTO: the first navigation item after the
/// mission's first NAV_TAKEOFF (the vehicle is airborne), else the first navigation item after
/// home. DO items before it are not run (a DO_CHANGE_SPEED there leaves the vehicle at its
/// present speed). `None` when the mission has no navigation item to fly.
pub fn first_item_to_fly(items: &[MissionItem]) -> Option<u16> {
    first_to_fly(items, 1)
}

/// [`first_item_to_fly`] of items whose first `home_items` are home (1 as ArduPilot stores a
/// mission, 0 as PX4 does).
fn first_to_fly(items: &[MissionItem], home_items: usize) -> Option<u16> {
    let is_nav = |i: &MissionItem| i.command.0 < NAV_LAST;
    let from = items
        .iter()
        .position(|i| i.command == Command::NAV_TAKEOFF)
        .map_or(home_items, |t| t + 1);
    items
        .iter()
        .enumerate()
        .skip(from.max(home_items))
        .find(|(_, i)| is_nav(i) && i.command != Command::NAV_TAKEOFF)
        .map(|(seq, _)| seq as u16)
}

/// A command being confirmed.
#[derive(Debug, Clone, Copy)]
struct Pending {
    tries: u32,
    resend_at: Instant,
    acked: bool,
    /// The confirmation after the ACK (a heartbeat in the mode, MISSION_CURRENT at the item).
    confirmed: bool,
}

#[derive(Debug)]
enum State {
    Guided(Pending),
    Transfer(Box<UploadVerify>),
    /// Holds the verified readback: only this state, through [`State::Auto`], commands AUTO.
    SetCurrent(Pending, Box<(UploadVerifyOutcome, VerifyReport)>),
    Auto(Pending, Box<(UploadVerifyOutcome, VerifyReport)>),
    Finished,
}

/// The in-flight replacement (see the module documentation).
#[derive(Debug)]
pub(crate) struct InFlightReplace {
    peers: Peers,
    cfg: InFlightConfig,
    hold: Hold,
    /// Whether the vehicle stores home at seq 0 (ArduPilot) or not (PX4).
    home_on_vehicle: bool,
    first_item: u16,
    state: State,
    /// Kept until the transfer starts (built when GUIDED is confirmed).
    pending_upload: Option<(Vec<MissionItem>, CompareRules)>,
    /// Items in the mission.
    items_len: usize,
    upload_stage: Stage,
    steps: Vec<StepRecord>,
    step_started: Instant,
    outbox: VecDeque<MavMessage>,
    outcome: Option<InFlightOutcome>,
}

impl InFlightReplace {
    /// Starts replacing the mission with `items` (as they go to the vehicle: seq 0 = home, or
    /// no home item when `home_on_vehicle` is false, as for PX4), compared under `rules` once
    /// read back. Fails at once for a mission without an item to fly or that cannot be encoded.
    pub(crate) fn new(
        items: Vec<MissionItem>,
        home_on_vehicle: bool,
        peers: Peers,
        cfg: InFlightConfig,
        rules: CompareRules,
        hold: Hold,
        now: Instant,
    ) -> Result<InFlightReplace, InFlightError> {
        let first_item = first_to_fly(&items, usize::from(home_on_vehicle)).ok_or_else(|| {
            InFlightError::Unsupported(
                "the mission has no navigation item to fly after its take-off; nothing was \
                 uploaded"
                    .into(),
            )
        })?;
        let mut m = InFlightReplace {
            peers,
            cfg,
            hold,
            home_on_vehicle,
            first_item,
            state: State::Finished,
            items_len: items.len(),
            pending_upload: Some((items, rules)),
            upload_stage: Stage::Upload,
            steps: Vec::new(),
            step_started: now,
            outbox: VecDeque::new(),
            outcome: None,
        };
        // The current-item step is confirmed by MISSION_CURRENT, which not every link streams
        // unasked (PX4's onboard link does not): 2 Hz for the sequence (the ACK is not waited
        // for).
        m.command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            MISSION_CURRENT_ID,
            MISSION_CURRENT_INTERVAL_US,
            0,
        );
        match hold {
            Hold::OffMission(autopilot) => {
                m.state = State::Guided(m.pending(now));
                m.send_mode(autopilot.hold(), 0);
            }
            Hold::Keep(_) => m.start_transfer(now)?,
        }
        Ok(m)
    }

    /// The step under way (`None` once finished).
    pub(crate) fn step(&self) -> Option<Step> {
        match &self.state {
            State::Guided(_) => Some(self.hold_step()),
            State::Transfer(t) => Some(match t.stage() {
                Stage::Upload => Step::Upload,
                Stage::Verify => Step::Verify,
            }),
            State::SetCurrent(..) => Some(Step::SetCurrent),
            State::Auto(..) => Some(Step::Auto),
            State::Finished => None,
        }
    }

    /// The steps confirmed so far.
    pub(crate) fn steps(&self) -> &[StepRecord] {
        &self.steps
    }

    /// The item that will be made current.
    #[cfg(test)]
    fn first_item(&self) -> u16 {
        self.first_item
    }

    fn pending(&self, now: Instant) -> Pending {
        Pending {
            tries: 1,
            resend_at: now + self.cfg.command_timeout,
            acked: false,
            confirmed: false,
        }
    }

    fn command(&mut self, command: MavCmd, param1: f32, param2: f32, confirmation: u8) {
        self.outbox
            .push_back(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                command,
                confirmation,
                param1,
                param2,
                ..Default::default()
            }));
    }

    fn send_mode(&mut self, mode: Mode, confirmation: u8) {
        self.outbox
            .push_back(mode.command(self.peers, confirmation));
    }

    /// The first step's name: GUIDED on ArduCopter, Hold on PX4.
    fn hold_step(&self) -> Step {
        match self.hold {
            Hold::OffMission(Autopilot::Px4) => Step::Hold,
            _ => Step::Guided,
        }
    }

    fn is_px4(&self) -> bool {
        match self.hold {
            Hold::OffMission(a) => a == Autopilot::Px4,
            Hold::Keep(_) => !self.home_on_vehicle,
        }
    }

    #[allow(deprecated)] // MISSION_SET_CURRENT: what PX4 takes (see below).
    fn send_set_current(&mut self, confirmation: u8) {
        if self.is_px4() {
            // PX4 (main of August 2026, measured on SIH) answers DO_SET_MISSION_CURRENT with
            // MAV_RESULT_FAILED and sets its current item by MISSION_SET_CURRENT, answered by
            // MISSION_CURRENT at once (no COMMAND_ACK): acknowledged once sent.
            self.outbox.push_back(MavMessage::MISSION_SET_CURRENT(
                mavlink::dialects::ardupilotmega::MISSION_SET_CURRENT_DATA {
                    seq: self.first_item,
                    target_system: self.peers.target_system,
                    target_component: self.peers.target_component,
                },
            ));
            if let State::SetCurrent(p, _) = &mut self.state {
                p.acked = true;
            }
            return;
        }
        // param2 0: no reset (jump counters kept); the item is set whatever the mission's state.
        self.command(
            MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
            f32::from(self.first_item),
            0.0,
            confirmation,
        );
    }

    fn record(&mut self, step: Step, now: Instant, note: String) {
        let took_s = now
            .saturating_duration_since(self.step_started)
            .as_secs_f64();
        tracing::info!(%step, took_s, %note, "in-flight step confirmed");
        self.steps.push(StepRecord { step, took_s, note });
        self.step_started = now;
    }

    fn left(&self) -> String {
        match (&self.state, self.hold) {
            (State::Guided(_), Hold::OffMission(a)) => format!(
                "no mission item was written; the vehicle may be in {} holding at its stopping \
                 point or still in {} on its old mission (check its mode)",
                a.hold().name,
                a.mission().name
            ),
            (State::Auto(..), Hold::OffMission(a)) => format!(
                "the new mission is on the vehicle and verified, its current item set; the \
                 vehicle holds in {} until {} is selected",
                a.hold().name,
                a.mission().name
            ),
            (_, Hold::OffMission(a)) => format!(
                "the vehicle holds in {} at its stopping point; {} was not commanded (what it \
                 holds now is not a verified mission: do not select {} before a good upload)",
                a.hold().name,
                a.mission().name,
                a.mission().name
            ),
            (_, Hold::Keep(_)) => "the vehicle's mode was left as it was".into(),
        }
    }

    fn fail(&mut self, error: InFlightError) {
        if matches!(self.state, State::Transfer(_)) {
            // Tell the vehicle to drop the transfer, as a ground station abandoning it does.
            self.outbox
                .push_back(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                    target_system: self.peers.target_system,
                    target_component: self.peers.target_component,
                    mavtype: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                    ..Default::default()
                }));
        }
        tracing::warn!(%error, "in-flight replacement stopped");
        let left = self.left();
        self.state = State::Finished;
        self.outcome = Some(Err(InFlightFailure {
            error,
            steps: std::mem::take(&mut self.steps),
            left,
        }));
    }

    fn start_transfer(&mut self, now: Instant) -> Result<(), InFlightError> {
        let Some((items, rules)) = self.pending_upload.take() else {
            return Ok(());
        };
        let upload = UploadVerify::new(
            items,
            self.peers,
            self.cfg.transfer,
            Some(rules),
            RestartPolicy::default(),
            now,
        )
        .map_err(|error| InFlightError::Transfer {
            step: Step::Upload,
            error,
        })?;
        self.upload_stage = Stage::Upload;
        self.state = State::Transfer(Box::new(upload));
        self.pump_transfer(now);
        Ok(())
    }

    /// The mode the vehicle must keep during the transfer and the current-item step.
    fn held_mode(&self) -> u32 {
        match self.hold {
            Hold::OffMission(a) => a.hold().custom_mode,
            Hold::Keep(mode) => mode,
        }
    }

    fn pump_transfer(&mut self, now: Instant) {
        let State::Transfer(upload) = &mut self.state else {
            return;
        };
        while let Some(m) = upload.poll_transmit() {
            self.outbox.push_back(m);
        }
        let stage = upload.stage();
        let progress = upload.progress();
        let outcome = upload.poll_outcome();
        if stage == Stage::Verify && self.upload_stage == Stage::Upload {
            self.upload_stage = Stage::Verify;
            self.record(
                Step::Upload,
                now,
                format!(
                    "{} items acknowledged, {} retries so far",
                    self.items_len, progress.retries
                ),
            );
        }
        let Some(outcome) = outcome else {
            return;
        };
        let step = match stage {
            Stage::Upload => Step::Upload,
            Stage::Verify => Step::Verify,
        };
        let done = match outcome {
            Err(error) => return self.fail(InFlightError::Transfer { step, error }),
            Ok(done) => done,
        };
        let report = match &done.verified {
            Verification::Verified(report) => report.clone(),
            Verification::Mismatched(mismatch) => {
                return self.fail(InFlightError::Mismatch(mismatch.clone()))
            }
            Verification::NotRead => {
                // Unreachable by construction (the transfer always has rules): still, no readback
                // means no AUTO.
                return self.fail(InFlightError::NotConfirmed {
                    step: Step::Verify,
                    tries: 1,
                    waited_for: "a readback",
                });
            }
        };
        self.record(
            Step::Verify,
            now,
            format!("{} items read back match ({})", report.items, report.rules),
        );
        let pending = self.pending(now);
        self.state = State::SetCurrent(pending, Box::new((done, report)));
        self.send_set_current(0);
    }

    fn on_heartbeat(&mut self, flight: FlightState, now: Instant) {
        let mode = flight.custom_mode;
        let step = self.step();
        let hold_step = self.hold_step();
        // Keep has no mode change: its states below are Transfer and SetCurrent only.
        let (hold, mission) = match self.hold {
            Hold::OffMission(a) => (a.hold().custom_mode, a.mission().custom_mode),
            Hold::Keep(m) => (m, m),
        };
        match &mut self.state {
            State::Guided(p) => {
                if mode == hold {
                    p.confirmed = true;
                } else if mode != mission {
                    return self.fail(InFlightError::ModeChanged {
                        step: hold_step,
                        mode: flight.mode(),
                    });
                }
            }
            State::Transfer(_) | State::SetCurrent(..) => {
                if mode != self.held_mode() {
                    return self.fail(InFlightError::ModeChanged {
                        step: step.unwrap_or(Step::Upload),
                        mode: flight.mode(),
                    });
                }
            }
            State::Auto(p, _) => {
                if mode == mission {
                    p.confirmed = true;
                } else if mode != hold {
                    return self.fail(InFlightError::ModeChanged {
                        step: Step::Auto,
                        mode: flight.mode(),
                    });
                }
            }
            State::Finished => {}
        }
        self.advance(now);
    }

    fn on_ack(&mut self, command: MavCmd, result: MavResult, now: Instant) {
        let px4 = self.is_px4();
        let (step, expected, name) = match &self.state {
            State::Guided(_) => (
                self.hold_step(),
                MavCmd::MAV_CMD_DO_SET_MODE,
                if px4 {
                    "DO_SET_MODE Hold"
                } else {
                    "DO_SET_MODE GUIDED"
                },
            ),
            State::SetCurrent(..) => (
                Step::SetCurrent,
                MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
                "DO_SET_MISSION_CURRENT",
            ),
            State::Auto(..) => (
                Step::Auto,
                MavCmd::MAV_CMD_DO_SET_MODE,
                if px4 {
                    "DO_SET_MODE AUTO.MISSION"
                } else {
                    "DO_SET_MODE AUTO"
                },
            ),
            _ => return,
        };
        if command != expected {
            return;
        }
        match result {
            MavResult::MAV_RESULT_ACCEPTED => {
                if let State::Guided(p) | State::SetCurrent(p, _) | State::Auto(p, _) =
                    &mut self.state
                {
                    p.acked = true;
                }
                self.advance(now);
            }
            MavResult::MAV_RESULT_IN_PROGRESS => {}
            result => self.fail(InFlightError::Refused {
                step,
                command: name,
                result,
            }),
        }
    }

    /// Moves on once the step under way is acknowledged and confirmed.
    fn advance(&mut self, now: Instant) {
        match &self.state {
            State::Guided(p) if p.acked && p.confirmed => {
                let name = match self.hold {
                    Hold::OffMission(a) => a.hold().name,
                    Hold::Keep(_) => "the mode",
                };
                self.record(
                    self.hold_step(),
                    now,
                    format!(
                        "{name} acknowledged and reported by HEARTBEAT: the vehicle holds at its \
                         stopping point"
                    ),
                );
                if let Err(e) = self.start_transfer(now) {
                    self.fail(e);
                }
            }
            State::SetCurrent(p, _) if p.acked && p.confirmed => {
                let note = if self.is_px4() {
                    format!(
                        "item {} (PX4's seq {}) set by MISSION_SET_CURRENT and reported by \
                         MISSION_CURRENT",
                        self.first_item + 1,
                        self.first_item
                    )
                } else {
                    format!(
                        "item {} acknowledged and reported by MISSION_CURRENT",
                        self.first_item
                    )
                };
                self.record(Step::SetCurrent, now, note);
                let State::SetCurrent(_, verified) =
                    std::mem::replace(&mut self.state, State::Finished)
                else {
                    return;
                };
                match self.hold {
                    Hold::OffMission(a) => {
                        self.state = State::Auto(self.pending(now), verified);
                        self.send_mode(a.mission(), 0);
                    }
                    Hold::Keep(_) => self.succeed(*verified),
                }
            }
            State::Auto(p, _) if p.acked && p.confirmed => {
                let name = match self.hold {
                    Hold::OffMission(a) => a.mission().name,
                    Hold::Keep(_) => "the mode",
                };
                self.record(
                    Step::Auto,
                    now,
                    format!("{name} acknowledged and reported by HEARTBEAT"),
                );
                if let State::Auto(_, verified) =
                    std::mem::replace(&mut self.state, State::Finished)
                {
                    self.succeed(*verified);
                }
            }
            _ => {}
        }
    }

    fn succeed(&mut self, verified: (UploadVerifyOutcome, VerifyReport)) {
        let (upload, verified) = verified;
        self.state = State::Finished;
        self.outcome = Some(Ok(InFlightDone {
            steps: std::mem::take(&mut self.steps),
            upload,
            verified,
            first_item: self.first_item,
        }));
    }

    fn on_tick(&mut self, now: Instant) {
        let tries_max = self.cfg.command_tries;
        let timeout = self.cfg.command_timeout;
        let hold_step = self.hold_step();
        let (p, step, waited_for) = match &mut self.state {
            State::Guided(p) => (p, hold_step, "COMMAND_ACK and a HEARTBEAT in the hold mode"),
            State::SetCurrent(p, _) => (
                p,
                Step::SetCurrent,
                "COMMAND_ACK and MISSION_CURRENT at the item",
            ),
            State::Auto(p, _) => (
                p,
                Step::Auto,
                "COMMAND_ACK and a HEARTBEAT in the mission mode",
            ),
            _ => return,
        };
        if now < p.resend_at {
            return;
        }
        if p.tries >= tries_max {
            let tries = p.tries;
            return self.fail(InFlightError::NotConfirmed {
                step,
                tries,
                waited_for,
            });
        }
        let confirmation = u8::try_from(p.tries).unwrap_or(u8::MAX);
        p.tries += 1;
        p.resend_at = now + timeout;
        let Hold::OffMission(a) = self.hold else {
            if step == Step::SetCurrent {
                self.send_set_current(confirmation);
            }
            return;
        };
        match step {
            Step::Guided | Step::Hold => self.send_mode(a.hold(), confirmation),
            Step::SetCurrent => self.send_set_current(confirmation),
            _ => self.send_mode(a.mission(), confirmation),
        }
    }

    fn is_autopilot(&self, from: &MavHeader) -> bool {
        from.system_id == u32::from(self.peers.target_system)
            && from.component_id == self.peers.target_component
    }
}

impl Machine for InFlightReplace {
    type Output = InFlightOutcome;

    fn handle(&mut self, input: Input<'_>, now: Instant) {
        if let State::Transfer(upload) = &mut self.state {
            upload.handle(input, now);
            self.pump_transfer(now);
        }
        match input {
            Input::Message(from, MavMessage::HEARTBEAT(hb)) if self.is_autopilot(from) => {
                self.on_heartbeat(FlightState::from_heartbeat(hb), now)
            }
            Input::Message(from, MavMessage::COMMAND_ACK(a))
                if self
                    .peers
                    .is_for_us(from, a.target_system, a.target_component) =>
            {
                self.on_ack(a.command, a.result, now)
            }
            Input::Message(from, MavMessage::MISSION_CURRENT(c)) if self.is_autopilot(from) => {
                if let State::SetCurrent(p, _) = &mut self.state {
                    if c.seq == self.first_item {
                        p.confirmed = true;
                    }
                }
                self.advance(now);
            }
            Input::Tick => self.on_tick(now),
            _ => {}
        }
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        match &self.state {
            State::Guided(p) | State::SetCurrent(p, _) | State::Auto(p, _) => Some(p.resend_at),
            State::Transfer(upload) => upload.deadline(),
            State::Finished => None,
        }
    }

    fn poll_outcome(&mut self) -> Option<Result<InFlightOutcome, TransferError>> {
        self.outcome.take().map(Ok)
    }

    fn progress(&self) -> Progress {
        match &self.state {
            State::Transfer(upload) => upload.progress(),
            _ => Progress::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    };

    use super::*;
    use crate::link::sim::journal::writes_in_auto;
    use crate::link::sim::{FlyConfig, SimVehicle, VehicleConfig};
    use crate::link::testutil::{gcs_header, peers};
    use crate::mission::Frame;

    fn item(seq: u16, command: Command, lat: f64, lon: f64, alt: f32) -> MissionItem {
        MissionItem {
            seq,
            frame: if seq == 0 {
                Frame::GLOBAL
            } else {
                Frame::GLOBAL_RELATIVE_ALT
            },
            command,
            current: seq == 0,
            autocontinue: true,
            params: [0.0, 2.0, 0.0, 0.0],
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt,
        }
    }

    /// Home, take-off to 30 m, `n` waypoints 110 m apart heading north (shifted east by
    /// `east_deg`), a landing.
    fn flight(n: usize, east_deg: f64) -> Vec<MissionItem> {
        let mut items = vec![
            item(0, Command::NAV_WAYPOINT, 46.0, 8.0, 500.0),
            item(1, Command::NAV_TAKEOFF, 0.0, 0.0, 30.0),
        ];
        for k in 0..n {
            let seq = items.len() as u16;
            let lat = 46.0 + (k + 1) as f64 * 1e-3;
            items.push(item(seq, Command::NAV_WAYPOINT, lat, 8.0 + east_deg, 30.0));
        }
        let seq = items.len() as u16;
        let last = 46.0 + (n + 1) as f64 * 1e-3;
        items.push(item(seq, Command::NAV_LAND, last, 8.0 + east_deg, 0.0));
        items
    }

    /// A flying simulated vehicle and a virtual clock.
    struct Bench {
        v: SimVehicle,
        now: Instant,
        /// What the vehicle said, in order.
        heard: Vec<MavMessage>,
    }

    fn veh() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        }
    }

    impl Bench {
        /// A vehicle flying `flight(6, 0)`, `fly_s` seconds after MISSION_START.
        fn flying(fly_s: u64) -> Bench {
            let now = Instant::now();
            let cfg = VehicleConfig {
                fly: Some(FlyConfig::default()),
                ..VehicleConfig::default()
            };
            let mut b = Bench {
                v: SimVehicle::new(cfg, now),
                now,
                heard: Vec::new(),
            };
            let up = UploadVerify::new(
                flight(6, 0.0),
                peers(),
                TransferConfig::default(),
                Some(CompareRules::exact()),
                RestartPolicy::default(),
                now,
            )
            .unwrap();
            let (out, _) = b.run(up, &mut |_, _| false);
            assert!(out.is_some());
            b.v.handle(
                &gcs_header(),
                &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                    target_system: 1,
                    target_component: 1,
                    command: MavCmd::MAV_CMD_MISSION_START,
                    ..Default::default()
                }),
                b.now,
            );
            b.advance(Duration::from_secs(fly_s));
            b
        }

        /// Lets the vehicle fly on its own.
        fn advance(&mut self, d: Duration) {
            let end = self.now + d;
            while self.now < end {
                self.now += Duration::from_millis(100);
                self.v.tick(self.now);
                while let Some(m) = self.v.poll_transmit() {
                    self.heard.push(m);
                }
            }
        }

        /// Runs `m` against the vehicle until its outcome (within 120 s of protocol time);
        /// `tamper(direction_up, msg)` drops a message by returning true (and may change it).
        /// Returns the outcome and every message the ground station sent.
        fn run<M: Machine>(
            &mut self,
            mut m: M,
            tamper: &mut dyn FnMut(bool, &mut MavMessage) -> bool,
        ) -> (Option<M::Output>, Vec<MavMessage>) {
            let mut sent = Vec::new();
            let limit = self.now + Duration::from_secs(120);
            for _ in 0..1_000_000 {
                let mut moved = false;
                while let Some(mut msg) = m.poll_transmit() {
                    moved = true;
                    sent.push(msg.clone());
                    if !tamper(true, &mut msg) {
                        self.v.handle(&gcs_header(), &msg, self.now);
                    }
                }
                while let Some(mut msg) = self.v.poll_transmit() {
                    moved = true;
                    self.heard.push(msg.clone());
                    if !tamper(false, &mut msg) {
                        m.handle(Input::Message(&veh(), &msg), self.now);
                    }
                }
                if let Some(outcome) = m.poll_outcome() {
                    // The driver sends what a finished machine left (a cancel) before returning.
                    while let Some(msg) = m.poll_transmit() {
                        sent.push(msg.clone());
                        self.v.handle(&gcs_header(), &msg, self.now);
                    }
                    return (outcome.ok(), sent);
                }
                if moved {
                    continue;
                }
                let next = [m.deadline(), self.v.deadline()]
                    .into_iter()
                    .flatten()
                    .min()
                    .unwrap_or(self.now + Duration::from_millis(100));
                self.now = self.now.max(next);
                if self.now > limit {
                    break;
                }
                if m.deadline().is_some_and(|d| d <= self.now) {
                    m.handle(Input::Tick, self.now);
                }
                self.v.tick(self.now);
            }
            (None, sent)
        }

        fn replace(&mut self, items: Vec<MissionItem>) -> InFlightReplace {
            InFlightReplace::new(
                items,
                true,
                peers(),
                InFlightConfig::default(),
                CompareRules::for_autopilot(3, 2),
                Hold::OffMission(Autopilot::ArduCopter),
                self.now,
            )
            .unwrap()
        }

        fn journal(&self) -> Vec<String> {
            self.v.journal().since(0).map(str::to_string).collect()
        }

        /// Items reached since journal entry `from`, in order.
        fn reached_since(&self, from: usize) -> Vec<u16> {
            self.journal()[from..]
                .iter()
                .filter_map(|e| e.strip_prefix("reached ")?.parse().ok())
                .collect()
        }
    }

    /// Whether the ground station ever commanded AUTO.
    fn commanded_auto(sent: &[MavMessage]) -> bool {
        sent.iter().any(|m| {
            matches!(m, MavMessage::COMMAND_LONG(c)
                if c.command == MavCmd::MAV_CMD_DO_SET_MODE && c.param2 == 3.0)
        })
    }

    fn failure(out: Option<InFlightOutcome>) -> InFlightFailure {
        match out {
            Some(Err(f)) => f,
            other => panic!("expected a failure, got {other:?}"),
        }
    }

    #[test]
    fn replaces_the_mission_out_of_auto_and_flies_the_new_one_in_order() {
        let mut b = Bench::flying(20);
        let from = b.journal().len();
        let new = flight(4, 1e-3);
        let m = b.replace(new.clone());
        assert_eq!(m.first_item(), 2, "the first waypoint after the take-off");
        let (out, sent) = b.run(m, &mut |_, _| false);
        let done = match out {
            Some(Ok(done)) => done,
            other => panic!("{other:?}"),
        };
        let steps: Vec<Step> = done.steps.iter().map(|s| s.step).collect();
        assert_eq!(
            steps,
            [
                Step::Guided,
                Step::Upload,
                Step::Verify,
                Step::SetCurrent,
                Step::Auto
            ]
        );
        assert!(done.steps.iter().all(|s| s.took_s >= 0.0));
        let journal = b.journal();
        assert!(
            writes_in_auto(journal.iter().map(String::as_str)).is_empty(),
            "{journal:#?}"
        );
        assert!(crate::link::verify::compare(
            &new,
            b.v.store().items(),
            &CompareRules::for_autopilot(3, 2)
        )
        .is_ok());
        // The current item was set before AUTO was commanded.
        let set = sent.iter().position(|m| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT));
        let auto = sent.iter().position(|m| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE && c.param2 == 3.0));
        assert!(set.is_some() && set < auto, "{set:?} {auto:?}");
        b.advance(Duration::from_secs(120));
        assert_eq!(
            b.reached_since(from),
            [2, 3, 4, 5, 6],
            "{:#?}",
            &b.journal()[from..]
        );
    }

    #[test]
    fn the_same_vehicle_restarts_its_command_when_written_in_auto() {
        // What `--in-flight` did before: an ordinary upload while the vehicle flies AUTO.
        let mut b = Bench::flying(20);
        let up = UploadVerify::new(
            flight(4, 1e-3),
            peers(),
            TransferConfig::default(),
            Some(CompareRules::for_autopilot(3, 2)),
            RestartPolicy::default(),
            b.now,
        )
        .unwrap();
        let (out, _) = b.run(up, &mut |_, _| false);
        assert!(out.is_some());
        let journal = b.journal();
        let found = writes_in_auto(journal.iter().map(String::as_str));
        assert!(
            found.iter().any(|f| f.contains("received in AUTO")),
            "{found:?}"
        );
        assert!(
            found.iter().any(|f| f.contains("Auto mission changed")),
            "{found:?}"
        );
    }

    #[test]
    fn a_refused_guided_writes_nothing() {
        let mut b = Bench::flying(20);
        let m = b.replace(flight(4, 1e-3));
        let (out, sent) = b.run(m, &mut |up, msg| {
            if let MavMessage::COMMAND_ACK(a) = msg {
                if !up && a.command == MavCmd::MAV_CMD_DO_SET_MODE {
                    a.result = MavResult::MAV_RESULT_FAILED;
                }
            }
            false
        });
        let f = failure(out);
        assert!(
            matches!(
                f.error,
                InFlightError::Refused {
                    step: Step::Guided,
                    ..
                }
            ),
            "{f}"
        );
        assert!(!sent
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_COUNT(_))));
        assert!(f.left.contains("no mission item was written"), "{}", f.left);
    }

    #[test]
    fn a_readback_mismatch_stays_in_guided() {
        let mut b = Bench::flying(20);
        let m = b.replace(flight(4, 1e-3));
        let (out, sent) = b.run(m, &mut |up, msg| {
            if let MavMessage::MISSION_ITEM_INT(i) = msg {
                if !up && i.seq == 3 {
                    i.z += 7.0;
                }
            }
            false
        });
        let f = failure(out);
        assert!(matches!(f.error, InFlightError::Mismatch(_)), "{f}");
        assert!(!commanded_auto(&sent));
        assert!(f.left.contains("holds in GUIDED"), "{}", f.left);
        let steps: Vec<Step> = f.steps.iter().map(|s| s.step).collect();
        assert_eq!(steps, [Step::Guided, Step::Upload]);
        b.advance(Duration::from_secs(5));
        assert_eq!(
            b.v.journal()
                .since(0)
                .filter(|e| e.starts_with("mode"))
                .last(),
            Some("mode armed, GUIDED")
        );
    }

    #[test]
    fn a_link_lost_mid_upload_never_resumes_auto() {
        let mut b = Bench::flying(20);
        let m = b.replace(flight(4, 1e-3));
        let mut items = 0;
        let (out, sent) = b.run(m, &mut |up, msg| {
            if up && matches!(msg, MavMessage::MISSION_ITEM_INT(_)) {
                items += 1;
            }
            items >= 3
        });
        let f = failure(out);
        assert!(matches!(f.error, InFlightError::Transfer { .. }), "{f}");
        assert!(!commanded_auto(&sent));
    }

    #[test]
    fn a_pilot_taking_over_aborts_and_cancels_the_transfer() {
        let mut b = Bench::flying(20);
        let m = b.replace(flight(4, 1e-3));
        // The pilot picks LOITER while item 3 is being sent: its heartbeat arrives instead of
        // the vehicle's request for item 3.
        let loiter = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 5,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        let (out, sent) = b.run(m, &mut |up, msg| {
            #[allow(deprecated)] // ArduPilot requests items with the legacy MISSION_REQUEST.
            let item_3 = matches!(msg, MavMessage::MISSION_REQUEST(r) if !up && r.seq == 3);
            if item_3 {
                *msg = loiter.clone();
            }
            false
        });
        let f = failure(out);
        assert!(
            matches!(&f.error, InFlightError::ModeChanged { mode, .. } if mode == "LOITER"),
            "{f}"
        );
        assert!(!commanded_auto(&sent));
        assert!(
            matches!(sent.last(), Some(MavMessage::MISSION_ACK(a)) if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
        );
    }

    #[test]
    fn an_unconfirmed_current_item_never_resumes_auto() {
        let mut b = Bench::flying(20);
        let m = b.replace(flight(4, 1e-3));
        let (out, sent) = b.run(m, &mut |up, msg| {
            !up && matches!(msg, MavMessage::MISSION_CURRENT(_))
        });
        let f = failure(out);
        assert!(
            matches!(
                f.error,
                InFlightError::NotConfirmed {
                    step: Step::SetCurrent,
                    tries: 4,
                    ..
                }
            ),
            "{f}"
        );
        assert!(!commanded_auto(&sent));
    }

    fn hb(autopilot: MavAutopilot, t: MavType, armed: bool, custom_mode: u32) -> FlightState {
        FlightState::from_heartbeat(&crate::link::testutil::heartbeat(
            autopilot,
            t,
            armed,
            custom_mode,
        ))
    }

    #[test]
    fn preconditions_by_vehicle_and_mode() {
        let ap = MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;
        let quad = MavType::MAV_TYPE_QUADROTOR;
        assert_eq!(preconditions(&hb(ap, quad, false, 3)), Ok(None));
        assert_eq!(
            preconditions(&hb(ap, quad, true, 3)),
            Ok(Some(Hold::OffMission(Autopilot::ArduCopter)))
        );
        assert_eq!(
            preconditions(&hb(ap, quad, true, 5)),
            Ok(Some(Hold::Keep(5)))
        );
        let px4 = hb(
            MavAutopilot::MAV_AUTOPILOT_PX4,
            quad,
            true,
            (4 << 16) | (4 << 24),
        );
        assert_eq!(
            preconditions(&px4),
            Ok(Some(Hold::OffMission(Autopilot::Px4)))
        );
        // PX4 in Hold: not flying its mission (and its storage is double-buffered).
        let px4_hold = (4 << 16) | (3 << 24);
        assert_eq!(
            preconditions(&hb(MavAutopilot::MAV_AUTOPILOT_PX4, quad, true, px4_hold)),
            Ok(Some(Hold::Keep(px4_hold)))
        );
        let plane = hb(ap, MavType::MAV_TYPE_FIXED_WING, true, 10);
        assert!(matches!(
            preconditions(&plane),
            Err(InFlightError::Unsupported(_))
        ));
        let generic = hb(MavAutopilot::MAV_AUTOPILOT_GENERIC, quad, true, 3);
        assert!(matches!(
            preconditions(&generic),
            Err(InFlightError::Unsupported(_))
        ));
    }

    #[test]
    fn the_first_item_flown_is_the_first_navigation_item_after_the_take_off() {
        let f = flight(3, 0.0);
        assert_eq!(first_item_to_fly(&f), Some(2));
        let mut speed = item(2, Command::DO_CHANGE_SPEED, 0.0, 0.0, 0.0);
        speed.params = [1.0, 5.0, -1.0, 0.0];
        let mut with_speed = f.clone();
        with_speed.insert(2, speed);
        assert_eq!(first_item_to_fly(&with_speed), Some(3));
        // Without a take-off: the first navigation item after home.
        let no_takeoff: Vec<MissionItem> = f
            .iter()
            .filter(|i| i.command != Command::NAV_TAKEOFF)
            .cloned()
            .collect();
        assert_eq!(first_item_to_fly(&no_takeoff), Some(1));
        assert_eq!(first_item_to_fly(&f[..2]), None);
    }

    /// A PX4 in AUTO.MISSION, sans IO: the mission messages go to the simulated vehicle as PX4
    /// (no home item); DO_SET_MODE, DO_SET_MISSION_CURRENT and MISSION_SET_CURRENT are answered
    /// here as PX4 answers them (COMMAND_ACK, then a HEARTBEAT in the main/sub mode asked for;
    /// MAV_RESULT_FAILED; MISSION_CURRENT at the item).
    #[test]
    fn px4_holds_in_hold_and_resumes_in_auto_mission_at_its_seq_for_our_first_item() {
        use crate::link::sim::Personality;
        let px4 = Autopilot::Px4;
        let mut now = Instant::now();
        let cfg = VehicleConfig {
            personality: Personality::Px4,
            ..VehicleConfig::default()
        };
        let mut v = SimVehicle::new(cfg, now);
        // Ours as a re-plan makes them: home, waypoints from C (no take-off: the vehicle is
        // airborne), landing; PX4 gets them without home.
        let mut ours = flight(4, 0.0);
        ours.remove(1);
        let to_send: Vec<MissionItem> = ours[1..]
            .iter()
            .enumerate()
            .map(|(i, it)| MissionItem {
                seq: i as u16,
                current: i == 0,
                ..it.clone()
            })
            .collect();
        let mut m = InFlightReplace::new(
            to_send.clone(),
            false,
            peers(),
            InFlightConfig::default(),
            CompareRules::for_autopilot(12, 2),
            Hold::OffMission(px4),
            now,
        )
        .unwrap();
        // Our first item to fly is 1 (C): PX4's 0.
        assert_eq!(m.first_item(), 0);
        let px4_hb = |mode: u32| {
            MavMessage::HEARTBEAT(crate::link::testutil::heartbeat(
                MavAutopilot::MAV_AUTOPILOT_PX4,
                MavType::MAV_TYPE_QUADROTOR,
                true,
                mode,
            ))
        };
        let ack = |command| {
            MavMessage::COMMAND_ACK(mavlink::dialects::ardupilotmega::COMMAND_ACK_DATA {
                command,
                result: MavResult::MAV_RESULT_ACCEPTED,
                target_system: peers().own_system,
                target_component: peers().own_component,
                ..Default::default()
            })
        };
        let mut modes_asked = Vec::new();
        let mut current_asked = Vec::new();
        let mut mode = px4.mission().custom_mode;
        let mut outcome = None;
        for _ in 0..10_000 {
            let mut answers = Vec::new();
            while let Some(msg) = m.poll_transmit() {
                match &msg {
                    MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_SET_MODE => {
                        assert_eq!(c.param1, 1.0);
                        modes_asked.push((c.param2, c.param3));
                        mode = ((c.param2 as u32) << 16) | ((c.param3 as u32) << 24);
                        answers.push(ack(c.command));
                        answers.push(px4_hb(mode));
                    }
                    MavMessage::COMMAND_LONG(c)
                        if c.command == MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT =>
                    {
                        // As PX4 answers it.
                        answers.push(MavMessage::COMMAND_ACK(
                            mavlink::dialects::ardupilotmega::COMMAND_ACK_DATA {
                                command: c.command,
                                result: MavResult::MAV_RESULT_FAILED,
                                target_system: peers().own_system,
                                target_component: peers().own_component,
                                ..Default::default()
                            },
                        ));
                    }
                    #[allow(deprecated)]
                    MavMessage::MISSION_SET_CURRENT(c) => {
                        // Nothing is made current while PX4 still flies its mission.
                        assert_eq!(mode, px4.hold().custom_mode);
                        current_asked.push(c.seq);
                        answers.push(MavMessage::MISSION_CURRENT(
                            mavlink::dialects::ardupilotmega::MISSION_CURRENT_DATA {
                                seq: c.seq,
                                ..Default::default()
                            },
                        ));
                    }
                    MavMessage::MISSION_COUNT(_) => {
                        assert_eq!(mode, px4.hold().custom_mode, "written in Mission mode");
                        v.handle(&gcs_header(), &msg, now);
                    }
                    _ => v.handle(&gcs_header(), &msg, now),
                }
            }
            while let Some(msg) = v.poll_transmit() {
                // The sim's own heartbeats are ArduPilot's: PX4's are the ones sent here.
                if !matches!(msg, MavMessage::HEARTBEAT(_)) {
                    answers.push(msg);
                }
            }
            for a in &answers {
                m.handle(Input::Message(&veh(), a), now);
            }
            if let Some(o) = m.poll_outcome() {
                outcome = Some(o.unwrap());
                break;
            }
            if answers.is_empty() {
                now += Duration::from_millis(100);
                v.tick(now);
                m.handle(Input::Tick, now);
            }
        }
        let done = outcome.expect("finished").expect("succeeded");
        let steps: Vec<Step> = done.steps.iter().map(|s| s.step).collect();
        assert_eq!(
            steps,
            [
                Step::Hold,
                Step::Upload,
                Step::Verify,
                Step::SetCurrent,
                Step::Auto
            ]
        );
        assert_eq!(modes_asked, [(4.0, 3.0), (4.0, 4.0)]);
        assert_eq!(current_asked, [0]);
        assert_eq!(done.first_item, 0);
        assert_eq!(v.store().len(), to_send.len());
        assert!(
            done.steps[3]
                .note
                .contains("item 1 (PX4's seq 0) set by MISSION_SET_CURRENT"),
            "{:?}",
            done.steps[3]
        );
    }
}
