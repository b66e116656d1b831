//! An in-flight re-plan over a link: an ArduCopter flying its mission in AUTO (a PX4 in
//! AUTO.MISSION) is taken to a commit point C on its leg, a new mission is planned from C around
//! new no-fly zones, uploaded and read back while the vehicle holds in GUIDED (PX4: Hold), and the
//! vehicle resumes in AUTO (AUTO.MISSION) at C. PX4 goes to C by DO_REPOSITION, brakes in Hold,
//! and counts its items from ours less one (`super::modes`). Each step is checked before the
//! next:
//!
//! 1. **preconditions**: a fresh position stream (`Snapshot`, asked for at 10 Hz with
//!    SET_MESSAGE_INTERVAL), an armed ArduCopter in AUTO, the mission running; the vehicle holds
//!    the mission the re-plan starts from (downloaded and compared: someone else may have changed
//!    it);
//! 2. **commit** ([`crate::mission::replan::commit`]): C the stopping distance ahead on the leg and
//!    the way to it clear of the new zones, then GUIDED to C (`GoTo`; a vehicle that flew past C
//!    before GUIDED took effect, as on a lossy link, is not sent back: it holds at its stopping
//!    point, and once it has stopped that is C, its way checked as C's); a zone inside the
//!    stopping distance: BRAKE where it is, and stop there; no room left on the leg: wait for the
//!    next leg (bounded);
//! 3. **plan**: the caller's planner from C (pure, [`crate::mission::replan::replan`]);
//! 4. **fence** (asked for with `add_to_fence`): the fence with the new zones as exclusions,
//!    uploaded and read back while the vehicle holds at C in GUIDED;
//! 5. **guided, upload, verify, set_current, auto**: [`super::ops::replace_in_flight`], no item
//!    written in AUTO, AUTO only from a verified readback. A link lost meanwhile: the vehicle
//!    holds in GUIDED at C; once it is heard again the sequence is redone from the upload (at
//!    most `UPLOAD_ATTEMPTS` times), never AUTO without a verified readback. A mode the pilot
//!    chose ends it;
//! 6. **resumed**: the vehicle flies the new mission's first item (MISSION_CURRENT past C, or C
//!    reached).

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage, COMMAND_LONG_DATA};

use super::commit::{Committed, GoTo, Target};
use super::error::LinkError;
use super::fence_upload::{upload_fence_and_rally, FenceToUpload, FenceUploadError};
use super::inflight::{Hold, InFlightConfig, InFlightError, Step, StepRecord};
use super::modes::Autopilot;
use super::ops::{self, UploadOptions, UploadReport};
use super::snapshot::{Fix, Snapshot};
use super::verify::{compare, CompareRules};
use super::{Link, Vehicle};
use crate::mission::replan::{
    commit_point, current_leg, way_to_commit, Commit, CommitPoint, ReplanError, Replanned,
    StopModel, VehicleAt,
};
use crate::mission::{MissionItem, NoFlyZone};
use crate::terrain::Grid;

/// What the caller's planner made from C.
#[derive(Debug, Clone)]
pub struct NewMission {
    /// The items to upload, seq 0 = home.
    pub(crate) items: Vec<MissionItem>,
    /// The fence to upload before them (`add_to_fence`), if any.
    pub(crate) fence: Option<FenceToUpload>,
}

impl NewMission {
    /// What goes to the vehicle of a re-plan: its items, and its fence (`add_to_fence`) with
    /// FENCE_ALT_MAX measured from the original home's ground (`home_ground_m`, metres AMSL).
    pub fn of(r: &Replanned, home_ground_m: f64) -> NewMission {
        NewMission {
            items: r.items.clone(),
            fence: FenceToUpload::for_mission(
                r.fence.as_ref(),
                r.file.max_altitude_m,
                home_ground_m,
            ),
        }
    }
}

/// The caller's planner: the new mission from where the vehicle is and C.
type PlanFromCommit<'a> =
    dyn FnMut(VehicleAt, &CommitPoint) -> Result<NewMission, ReplanError> + Send + 'a;

/// Uploads tried before the re-plan gives up (the vehicle then holds in GUIDED).
const UPLOAD_ATTEMPTS: u32 = 3;
/// How long a fresh fix is waited for.
const FIX_WAIT: Duration = Duration::from_secs(5);
/// How long the vehicle is waited for after a lost link, per attempt.
const RECONNECT_WAIT: Duration = Duration::from_secs(60);

/// What the re-plan starts from.
#[derive(Debug, Clone, Copy)]
pub struct ReplanInputs<'a> {
    /// The mission the vehicle should hold (seq 0 = home): the last one verified on it.
    pub expected: &'a [MissionItem],
    /// The mission's terrain.
    pub grid: &'a Grid,
    /// The new zones.
    pub zones: &'a [NoFlyZone],
    /// Margin from the new zones, metres.
    pub margin_m: f64,
    /// The mission's clearance, metres (checked on the way to C before the vehicle goes).
    pub clearance_m: f64,
    /// The mission's ceiling (`max_altitude_m`), metres AMSL.
    pub ceiling_m: Option<f64>,
    /// How the vehicle stops.
    pub stop: StopModel,
    /// How long to wait for a leg with room for the commit point.
    pub wait_for_room: Duration,
}

/// A re-plan done: the vehicle flies the new mission.
#[derive(Debug, Clone)]
pub struct ReplanReport {
    /// Every step, in order, with its time.
    pub steps: Vec<StepRecord>,
    /// The fix the commit point was chosen from.
    pub fix: Fix,
    /// Where on its leg the vehicle stops for the new mission, chosen from `fix`.
    pub commit: CommitPoint,
    /// The upload and its readback.
    pub upload: UploadReport,
    /// Uploads tried.
    pub attempts: u32,
}

/// Why a re-plan stopped.
#[derive(Debug, thiserror::Error)]
pub enum ReplanStop {
    /// Not started: what is missing.
    #[error("not started: {0}")]
    Precondition(String),
    /// Not started: the vehicle holds another mission.
    #[error("not started: the vehicle holds another mission than the one to re-plan from: {0}")]
    OtherMission(String),
    /// A new zone inside the stopping distance: the vehicle braked.
    #[error(
        "the new zone `{zone}` is {distance_m:.1} m from the vehicle's way, within its stopping \
         distance ({stopping_m:.1} m): braked"
    )]
    Braked {
        /// The zone.
        zone: String,
        /// Metres.
        distance_m: f64,
        /// Metres.
        stopping_m: f64,
    },
    /// A step the vehicle did not confirm or refused.
    #[error("{0}")]
    Step(InFlightError),
    /// The fence with the new zones did not go through.
    #[error("the fence with the new zones: {0}")]
    Fence(FenceUploadError),
    /// The planning from C failed.
    #[error("{0}")]
    Plan(ReplanError),
    /// The link failed.
    #[error("{0}")]
    Link(LinkError),
    /// AUTO was confirmed but the vehicle was not seen flying past C.
    #[error("{0}")]
    NotResumed(String),
}

/// A re-plan that stopped: why, the steps done, where that leaves the vehicle.
#[derive(Debug)]
pub struct ReplanFailure {
    /// Why.
    pub error: ReplanStop,
    /// Steps done before.
    pub steps: Vec<StepRecord>,
    /// The vehicle's situation, in words.
    pub left: String,
}

impl std::fmt::Display for ReplanFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}; {}", self.error, self.left)
    }
}

impl std::error::Error for ReplanFailure {}

/// Asks for GLOBAL_POSITION_INT at 10 Hz and the navigation health at 2 Hz: EKF_STATUS_REPORT
/// (ArduPilot) or ESTIMATOR_STATUS (PX4), GPS_RAW_INT, MISSION_CURRENT (either answers
/// SET_MESSAGE_INTERVAL for any message it streams; the ACK is not waited for).
async fn ask_streams(link: &Link, vehicle: &Vehicle) -> Result<(), LinkError> {
    let peers = link.peers(vehicle);
    // ArduPilot says "No ap_message for mavlink id (230)" to the pilot for PX4's message.
    let health = match Autopilot::of(&vehicle.flight) {
        Some(Autopilot::Px4) => 230.0,
        _ => 193.0,
    };
    for (id, interval_us) in [
        (33.0, 100_000.0),
        (42.0, 500_000.0),
        (health, 500_000.0),
        (24.0, 500_000.0),
    ] {
        link.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system: peers.target_system,
            target_component: peers.target_component,
            command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            param1: id,
            param2: interval_us,
            ..Default::default()
        }))
        .await?;
    }
    Ok(())
}

/// What the vehicle does when the ground station's link is lost (ArduCopter's FS_GCS_ENABLE and
/// RTL_ALT), in words for the record: a return to launch flies straight home, perhaps through a
/// new zone. Unreadable parameters are said so, not fatal.
async fn lost_link_behaviour(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    opts: &UploadOptions,
) -> String {
    if autopilot == Autopilot::Px4 {
        return px4_lost_link_behaviour(link, vehicle, opts).await;
    }
    let read = ops::read_params(link, vehicle, &["FS_GCS_ENABLE", "RTL_ALT"], opts.transfer).await;
    let Ok(params) = read else {
        return "its lost-link failsafe (FS_GCS_ENABLE) could not be read".into();
    };
    let value = |name: &str| params.iter().find(|p| p.name == name).map(|p| p.value);
    let action = match value("FS_GCS_ENABLE").map(|v| v.round() as i32) {
        Some(0) => "disabled (the vehicle goes on with its mission)",
        Some(1) => "RTL (straight home)",
        Some(2) => "continue in AUTO, else RTL",
        Some(3) => "SmartRTL (back along its path), else RTL",
        Some(4) => "SmartRTL, else land",
        Some(5) => "land where it is",
        Some(6) => "the mission's DO_LAND_START, else RTL",
        Some(7) => "brake, else land",
        Some(_) => "a value this version does not know",
        None => "not reported",
    };
    let rtl_alt =
        value("RTL_ALT").map_or("unknown".to_string(), |cm| format!("{:.1} m", cm / 100.0));
    format!("lost-link failsafe FS_GCS_ENABLE: {action}, RTL_ALT {rtl_alt}")
}

/// PX4's lost-link failsafe (NAV_DLL_ACT after COM_DL_LOSS_T), in words for the record.
async fn px4_lost_link_behaviour(
    link: &mut Link,
    vehicle: &Vehicle,
    opts: &UploadOptions,
) -> String {
    let read = ops::read_params(
        link,
        vehicle,
        &["NAV_DLL_ACT", "COM_DL_LOSS_T"],
        opts.transfer,
    )
    .await;
    let Ok(params) = read else {
        return "its lost-link failsafe (NAV_DLL_ACT) could not be read".into();
    };
    let value = |name: &str| {
        params
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.bytewise_value())
    };
    let action = match value("NAV_DLL_ACT").map(|v| v.round() as i32) {
        Some(0) => "disabled (the vehicle goes on with its mission)",
        Some(1) => "Hold",
        Some(2) => "Return (straight home)",
        Some(3) => "Land where it is",
        Some(5) => "Terminate",
        Some(6) => "Disarm",
        Some(_) => "a value this version does not know",
        None => "not reported",
    };
    let after = value("COM_DL_LOSS_T").map_or("unknown".to_string(), |s| format!("{s:.0} s"));
    format!("lost-link failsafe NAV_DLL_ACT: {action}, after COM_DL_LOSS_T {after}")
}

/// Waits (at most [`FIX_WAIT`]) for a usable fix of an armed ArduCopter in AUTO or PX4 in
/// AUTO.MISSION; its `current` in our seqs (home at 0).
async fn fix_in_auto(link: &mut Link, vehicle: &Vehicle) -> Result<(Fix, Autopilot), ReplanStop> {
    let peers = link.peers(vehicle);
    let mut snap = Snapshot::default();
    let deadline = Instant::now() + FIX_WAIT;
    let mut why = "nothing heard from the vehicle".to_string();
    // Asked again every second without a fix: on a lossy link the request itself may be lost.
    let mut ask_at = Instant::now();
    loop {
        if Instant::now() >= ask_at {
            ask_streams(link, vehicle).await.map_err(ReplanStop::Link)?;
            ask_at = Instant::now() + Duration::from_secs(1);
        }
        let Some((header, msg)) = link
            .recv_until(deadline.min(ask_at))
            .await
            .map_err(ReplanStop::Link)?
        else {
            if Instant::now() >= deadline {
                break;
            }
            continue;
        };
        snap.observe(&peers, &header, &msg, Instant::now());
        match snap.fix(Instant::now()) {
            Ok(fix) => {
                if !fix.flight.armed {
                    return Err(ReplanStop::Precondition("the vehicle is not armed".into()));
                }
                let Some(autopilot) = Autopilot::of(&fix.flight) else {
                    return Err(ReplanStop::Precondition(format!(
                        "the vehicle is neither an ArduCopter nor a PX4 ({}): in-flight \
                         re-planning is built for ArduCopter's GUIDED and AUTO and PX4's Hold \
                         and AUTO.MISSION",
                        fix.flight.mode()
                    )));
                };
                if !fix.flight.in_auto() {
                    return Err(ReplanStop::Precondition(format!(
                        "the vehicle is in {}, not flying its mission in {}",
                        fix.flight.mode(),
                        autopilot.mission_name()
                    )));
                }
                let mut fix = fix;
                fix.current += autopilot.seq_offset();
                return Ok((fix, autopilot));
            }
            Err(e) => why = e.0,
        }
        if Instant::now() >= deadline {
            break;
        }
    }
    Err(ReplanStop::Precondition(format!(
        "no usable position after {} s: {why}",
        FIX_WAIT.as_secs()
    )))
}

/// What the vehicle is left doing when a re-plan stops before anything was sent.
const UNTOUCHED: &str = "nothing was sent: the vehicle flies its mission as before";
/// What the vehicle is left doing when a re-plan stops while it holds at C.
const AT_C: &str = "the vehicle holds in GUIDED (PX4: Hold) at the commit point (or its stopping \
                    point before it); AUTO (AUTO.MISSION) was not commanded";

/// Why a step stopped the re-plan, and the vehicle's situation then, in words.
type Stopped = (ReplanStop, &'static str);

/// Runs the re-plan (see the module documentation). `plan` makes the new mission from where the
/// vehicle is and C; `observe` sees the steps as they are done.
pub async fn replan_in_flight(
    link: &mut Link,
    vehicle: &Vehicle,
    inputs: &ReplanInputs<'_>,
    opts: &UploadOptions,
    plan: &mut PlanFromCommit<'_>,
    observe: &mut (dyn FnMut(&[StepRecord]) + Send),
) -> Result<ReplanReport, ReplanFailure> {
    let mut steps: Vec<StepRecord> = Vec::new();
    let fail = |(error, left): Stopped, steps: &[StepRecord]| ReplanFailure {
        error,
        steps: steps.to_vec(),
        left: left.to_string(),
    };

    let (_, autopilot) = fix_in_auto(link, vehicle)
        .await
        .map_err(|e| fail((e, UNTOUCHED), &steps))?;
    let holds = vehicle_holds_expected(link, vehicle, autopilot, inputs, opts)
        .await
        .map_err(|e| fail((e, UNTOUCHED), &steps))?;
    steps.push(holds);
    observe(&steps);

    let (fix, c) = match choose_commit(link, vehicle, autopilot, inputs, opts).await {
        Ok(chosen) => chosen,
        Err((stopped, braked)) => {
            if let Some(step) = braked {
                steps.push(step);
                observe(&steps);
            }
            return Err(fail(stopped, &steps));
        }
    };
    let committed = go_to_commit(link, vehicle, autopilot, opts, &c)
        .await
        .map_err(|e| fail(e, &steps))?;
    let passed = committed.passed;
    steps.push(committed.step);
    observe(&steps);
    // Past C when the hold took effect: the new mission starts where the vehicle stopped.
    let (fix, c) = if passed {
        stopped_point(link, vehicle, autopilot, inputs, &c)
            .await
            .map_err(|e| fail((e, AT_C), &steps))?
    } else {
        (fix, c)
    };
    let here = VehicleAt {
        position: fix.position,
        alt_amsl_m: fix.alt_amsl_m,
    };

    let t = Instant::now();
    let new = plan(here, &c).map_err(|e| fail((ReplanStop::Plan(e), AT_C), &steps))?;
    steps.push(StepRecord {
        step: Step::Plan,
        took_s: t.elapsed().as_secs_f64(),
        note: format!("{} items from the commit point", new.items.len()),
    });
    observe(&steps);

    let (upload, attempts) =
        upload_until_verified(link, vehicle, autopilot, &new, opts, &mut steps, observe)
            .await
            .map_err(|e| fail(e, &steps))?;

    let t = Instant::now();
    let note = resumed(link, vehicle, autopilot, &fix, &c)
        .await
        .map_err(|e| {
            let left =
                "the vehicle is in AUTO on the verified new mission but was not seen flying \
                    past the commit point: watch it";
            fail((e, left), &steps)
        })?;
    steps.push(StepRecord {
        step: Step::Resumed,
        took_s: t.elapsed().as_secs_f64(),
        note,
    });
    observe(&steps);
    Ok(ReplanReport {
        steps,
        fix,
        commit: c,
        upload,
        attempts,
    })
}

/// Step 1's last check: the vehicle holds the mission the re-plan starts from (downloaded and
/// compared: someone else may have changed it). Its record says the lost-link behaviour too.
async fn vehicle_holds_expected(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    inputs: &ReplanInputs<'_>,
    opts: &UploadOptions,
) -> Result<StepRecord, ReplanStop> {
    let rules = opts
        .rules
        .unwrap_or_else(|| CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type));
    let started = Instant::now();
    let held = ops::download(link, vehicle, opts.transfer, &mut |_, _| {})
        .await
        .map_err(ReplanStop::Link)?;
    // As the vehicle stores it (PX4: no home item).
    let (expected, _) = ops::items_for_vehicle(inputs.expected, vehicle, opts.home_item);
    if let Err(m) = compare(&expected, &held.items, &rules) {
        return Err(ReplanStop::OtherMission(m.to_string()));
    }
    if held.items.len() != expected.len() {
        return Err(ReplanStop::OtherMission(format!(
            "{} items on the vehicle, {} expected",
            held.items.len(),
            expected.len()
        )));
    }
    let lost_link = lost_link_behaviour(link, vehicle, autopilot, opts).await;
    Ok(StepRecord {
        step: Step::Verify,
        took_s: started.elapsed().as_secs_f64(),
        note: format!(
            "the vehicle holds the {} items the re-plan starts from; {lost_link}",
            held.items.len()
        ),
    })
}

/// Step 2: the commit point, from a fix taken after the download, waiting (bounded by
/// `wait_for_room`) for a leg with room and a safe straight way to it. A new zone inside the
/// stopping distance brakes the vehicle: the error then comes with the BRAKE step if confirmed.
async fn choose_commit(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    inputs: &ReplanInputs<'_>,
    opts: &UploadOptions,
) -> Result<(Fix, CommitPoint), (Stopped, Option<StepRecord>)> {
    let room_deadline = Instant::now() + inputs.wait_for_room;
    loop {
        let (fix, _) = fix_in_auto(link, vehicle)
            .await
            .map_err(|e| ((e, UNTOUCHED), None))?;
        let leg = current_leg(inputs.grid, inputs.expected, fix.current)
            .map_err(|e| ((ReplanStop::Plan(e), UNTOUCHED), None))?;
        let commit = commit_point(
            &leg,
            fix.position,
            fix.speed_m_s,
            inputs.zones,
            inputs.margin_m,
            &inputs.stop,
        );
        let waited_out = Instant::now() >= room_deadline;
        match commit {
            Commit::At(c) => {
                // The straight way to C (past a turn it cuts the corner) must keep the clearance;
                // if not now, then maybe from further along: wait as for room.
                let here = VehicleAt {
                    position: fix.position,
                    alt_amsl_m: fix.alt_amsl_m,
                };
                let Some(home) = inputs.expected.first() else {
                    return Ok((fix, c));
                };
                match way_to_commit(
                    inputs.grid,
                    home,
                    here,
                    &c,
                    inputs.clearance_m,
                    inputs.ceiling_m,
                ) {
                    Ok(c) => return Ok((fix, c)),
                    Err(e) if waited_out => return Err(((ReplanStop::Plan(e), UNTOUCHED), None)),
                    Err(e) => {
                        tracing::info!(error = %e, "no safe way to a commit point yet; waiting")
                    }
                }
            }
            Commit::Brake {
                zone,
                distance_m,
                stopping_m,
            } => {
                let braked = brake(link, vehicle, autopilot, opts).await;
                let left = match (braked.is_some(), autopilot) {
                    (true, Autopilot::ArduCopter) => {
                        "the vehicle holds in BRAKE where it stopped: the pilot decides from here"
                    }
                    (true, Autopilot::Px4) => {
                        "the vehicle holds in Hold where it stopped: the pilot decides from here"
                    }
                    (false, _) => {
                        "a stop was commanded (BRAKE, PX4: Hold) but not confirmed: check the \
                         vehicle's mode now"
                    }
                };
                let error = ReplanStop::Braked {
                    zone,
                    distance_m,
                    stopping_m,
                };
                return Err(((error, left), braked));
            }
            Commit::NoRoom { left_m, needed_m } if waited_out => {
                let error = ReplanStop::Precondition(format!(
                    "no leg with room for a commit point within {} s ({left_m:.0} m left on the \
                     leg to item {}, {needed_m:.0} m needed)",
                    inputs.wait_for_room.as_secs(),
                    leg.to_seq
                ));
                return Err(((error, UNTOUCHED), None));
            }
            Commit::NoRoom { left_m, needed_m } => {
                tracing::info!(left_m, needed_m, "no room for a commit point yet; waiting");
            }
        }
    }
}

/// How long a vehicle that flew past C is waited for to stop at its stopping point.
const STOP_WAIT: Duration = Duration::from_secs(30);
/// Slower than this (m/s) the vehicle holds where it is.
const STOPPED_M_S: f64 = 0.5;

/// The commit point a vehicle that flew past C holds at (`passed`): once it has stopped (bounded
/// by [`STOP_WAIT`]), where it is, on the leg it then flies, the way to it checked as C's is.
async fn stopped_point(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    inputs: &ReplanInputs<'_>,
    c: &CommitPoint,
) -> Result<(Fix, CommitPoint), ReplanStop> {
    let peers = link.peers(vehicle);
    let offset = autopilot.seq_offset();
    let mut snap = Snapshot::default();
    let deadline = Instant::now() + STOP_WAIT;
    let mut why = "nothing heard from the vehicle".to_string();
    while let Some((header, msg)) = link.recv_until(deadline).await.map_err(ReplanStop::Link)? {
        snap.observe(&peers, &header, &msg, Instant::now());
        match snap.fix_held(Instant::now()) {
            Ok(fix) if fix.speed_m_s < STOPPED_M_S => {
                let mut fix = fix;
                fix.current += offset;
                let leg = current_leg(inputs.grid, inputs.expected, fix.current)
                    .map_err(ReplanStop::Plan)?;
                let stopped = CommitPoint {
                    position: fix.position,
                    alt_amsl_m: fix.alt_amsl_m,
                    ahead_m: 0.0,
                    stopping_m: c.stopping_m,
                    to_seq: leg.to_seq,
                };
                let here = VehicleAt {
                    position: fix.position,
                    alt_amsl_m: fix.alt_amsl_m,
                };
                let Some(home) = inputs.expected.first() else {
                    return Ok((fix, stopped));
                };
                let stopped = way_to_commit(
                    inputs.grid,
                    home,
                    here,
                    &stopped,
                    inputs.clearance_m,
                    inputs.ceiling_m,
                )
                .map_err(ReplanStop::Plan)?;
                return Ok((fix, stopped));
            }
            Ok(fix) => why = format!("still moving at {:.1} m/s", fix.speed_m_s),
            Err(e) => why = e.0,
        }
    }
    Err(ReplanStop::Precondition(format!(
        "the vehicle flew past the commit point and was not seen stopped within {} s: {why}",
        STOP_WAIT.as_secs()
    )))
}

/// The in-flight step machine's settings for a re-plan.
fn in_flight_config(opts: &UploadOptions) -> InFlightConfig {
    InFlightConfig {
        transfer: opts.transfer,
        ..InFlightConfig::default()
    }
}

/// BRAKE (PX4: Hold) where the vehicle is: its step when confirmed.
async fn brake(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    opts: &UploadOptions,
) -> Option<StepRecord> {
    let go = GoTo::new(
        link.peers(vehicle),
        autopilot,
        in_flight_config(opts),
        Target::Brake,
        Instant::now(),
    );
    match link.run(go, &mut |_| {}).await {
        Ok(Ok(done)) => Some(done.step),
        _ => None,
    }
}

/// GUIDED to C (PX4: DO_REPOSITION), confirmed.
async fn go_to_commit(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    opts: &UploadOptions,
    c: &CommitPoint,
) -> Result<Committed, Stopped> {
    let target = Target::Point(c.position, c.alt_amsl_m);
    let go = GoTo::new(
        link.peers(vehicle),
        autopilot,
        in_flight_config(opts),
        target,
        Instant::now(),
    );
    match link.run(go, &mut |_| {}).await {
        Ok(Ok(done)) => Ok(done),
        Ok(Err(e)) => Err((
            ReplanStop::Step(e),
            "the vehicle may be in GUIDED, holding at its stopping point on the leg, or still in \
             AUTO: check its mode",
        )),
        Err(e) => Err((
            ReplanStop::Link(e),
            "the link failed while the vehicle was asked for GUIDED: check its mode",
        )),
    }
}

/// The fence (once verified, not again) and the in-flight sequence from GUIDED on, redone after
/// a lost link once the vehicle is heard again.
async fn upload_until_verified(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    new: &NewMission,
    opts: &UploadOptions,
    steps: &mut Vec<StepRecord>,
    observe: &mut (dyn FnMut(&[StepRecord]) + Send),
) -> Result<(UploadReport, u32), Stopped> {
    const HOLDS: &str = "the vehicle holds in GUIDED at the commit point; AUTO was not commanded \
                         (what it holds now is not a verified mission: do not select AUTO)";
    let mut base = steps.len();
    let mut attempt = 0;
    let mut fence = new.fence.as_ref();
    loop {
        attempt += 1;
        let started = Instant::now();
        if let Some(f) = fence {
            match upload_fence_and_rally(link, vehicle, f, opts, &mut |_, _| {}).await {
                Ok(report) => {
                    steps.push(StepRecord {
                        step: Step::Fence,
                        took_s: started.elapsed().as_secs_f64(),
                        note: report.lines().join("; "),
                    });
                    observe(steps);
                    base = steps.len();
                    fence = None;
                }
                Err(e) => {
                    let error = ReplanStop::Fence(e);
                    match retry_after(link, vehicle, attempt, started, &error, steps, observe).await
                    {
                        Ok(()) => {
                            base = steps.len();
                            continue;
                        }
                        Err(()) => return Err((error, HOLDS)),
                    }
                }
            }
        }
        let items = &new.items[..];
        let mut show = |s: &[StepRecord], _| {
            steps.truncate(base);
            steps.extend_from_slice(s);
            observe(steps);
        };
        let error = match ops::replace_in_flight(
            link,
            vehicle,
            items,
            opts,
            Hold::OffMission(autopilot),
            &mut show,
        )
        .await
        {
            Ok(Ok(report)) => {
                steps.truncate(base);
                steps.extend(report.in_flight.iter().cloned());
                return Ok((report, attempt));
            }
            Ok(Err(failed)) => {
                if matches!(failed.error, InFlightError::ModeChanged { .. }) {
                    return Err((
                        ReplanStop::Step(failed.error),
                        "the vehicle left GUIDED (a pilot or a failsafe): the re-plan stopped",
                    ));
                }
                ReplanStop::Step(failed.error)
            }
            Err(e) => ReplanStop::Link(e),
        };
        // The attempt stays in the record, whatever it had confirmed.
        steps.truncate(base);
        if retry_after(link, vehicle, attempt, started, &error, steps, observe)
            .await
            .is_err()
        {
            return Err((error, HOLDS));
        }
        base = steps.len();
    }
}

/// Records the failed `attempt` as a `retry` step; `Ok` once the vehicle is heard again (it holds
/// at C meanwhile) and another attempt is allowed.
async fn retry_after(
    link: &mut Link,
    vehicle: &Vehicle,
    attempt: u32,
    started: Instant,
    error: &ReplanStop,
    steps: &mut Vec<StepRecord>,
    observe: &mut (dyn FnMut(&[StepRecord]) + Send),
) -> Result<(), ()> {
    tracing::warn!(attempt, %error, "in-flight upload failed");
    steps.push(StepRecord {
        step: Step::Retry,
        took_s: started.elapsed().as_secs_f64(),
        note: format!("attempt {attempt} of {UPLOAD_ATTEMPTS} failed: {error}"),
    });
    observe(steps);
    if attempt >= UPLOAD_ATTEMPTS {
        return Err(());
    }
    link.wait_for_vehicle(super::VehicleSelect::System(vehicle.system), RECONNECT_WAIT)
        .await
        .map(|_| ())
        .map_err(|_| ())
}

/// Waits until the vehicle flies past C: MISSION_CURRENT beyond item 1, or item 1 reached.
async fn resumed(
    link: &mut Link,
    vehicle: &Vehicle,
    autopilot: Autopilot,
    fix: &Fix,
    c: &CommitPoint,
) -> Result<String, ReplanStop> {
    let peers = link.peers(vehicle);
    let d = crate::mission::fence::geometry::Projection::new(fix.position)
        .xy(c.position)
        .dist(crate::mission::fence::geometry::Xy { x: 0.0, y: 0.0 });
    let wait = Duration::from_secs_f64(30.0 + 3.0 * d / fix.speed_m_s.max(1.0));
    let deadline = Instant::now() + wait;
    while let Some((h, msg)) = link.recv_until(deadline).await.map_err(ReplanStop::Link)? {
        if h.system_id != u32::from(peers.target_system) {
            continue;
        }
        // In our seqs (PX4 counts from ours less one).
        let ours = |seq: u16| seq + autopilot.seq_offset();
        match msg {
            MavMessage::MISSION_CURRENT(m) if ours(m.seq) > 1 => {
                return Ok(format!(
                    "the vehicle flies item {} (past the commit point)",
                    ours(m.seq)
                ))
            }
            MavMessage::MISSION_ITEM_REACHED(r) if ours(r.seq) == 1 => {
                return Ok("the commit point (item 1) reached in AUTO".into())
            }
            _ => {}
        }
    }
    Err(ReplanStop::NotResumed(format!(
        "not seen past the commit point within {} s",
        wait.as_secs()
    )))
}
