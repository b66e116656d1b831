//! In-flight re-plans in the daemon: `POST /vehicles/{name}/replan` makes a job of its own
//! ([`submit_replan`]), which the vehicle's task runs on its link ([`run_on_link`]) from the last
//! mission this daemon verified on that vehicle ([`FlownMission`]): the sequence of
//! `crate::link::replan` (fresh fix, the vehicle still holds that mission, commit point, GUIDED
//! (PX4: Hold), plan from C, upload and readback in GUIDED (Hold), AUTO (AUTO.MISSION), resumed). Every step goes into the job record
//! as it is done, and the new plan (its summary and its map: the new zones as obstacles, the path
//! from C) as soon as it is made; once verified, the new mission is the one the next re-plan
//! starts from.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::oneshot;

use super::jobs::{ItemRecord, JobRecord, JobSource, JobState, Readback};
use super::page::{JobMap, PlannedPath, TerrainRef};
use super::prepare::PlanSummary;
use super::vehicle::VehicleCommand;
use super::Shared;
use crate::link::inflight::StepRecord;
use crate::link::ops::UploadOptions;
use crate::link::replan::{replan_in_flight, NewMission, ReplanInputs};
use crate::link::{Link, Vehicle};
use crate::mission::replan::{replan, Origin, ReplanRequest, StopModel};
use crate::mission::{MissionFile, MissionItem};
use crate::planner::Budget;
use crate::terrain::Grid;

/// How long a re-plan waits for a leg with room for its commit point.
const WAIT_FOR_ROOM: Duration = Duration::from_secs(60);
/// The planner's time limit from C (the vehicle holds at C meanwhile).
const PLAN_LIMIT: Duration = Duration::from_secs(30);

/// A mission this daemon verified on a vehicle: what a re-plan starts from.
#[derive(Debug, Clone)]
pub(crate) struct FlownMission {
    /// The job that uploaded it.
    pub(crate) job: String,
    /// Its mission file (for a re-planned mission: the original with start C and the new zones).
    pub(crate) file: MissionFile,
    /// Its terrain, as loaded (without the mission's obstacles).
    pub(crate) terrain: Arc<Grid>,
    /// Where that terrain comes from, for the re-plan's map.
    pub(crate) terrain_ref: TerrainRef,
    /// The items verified on the vehicle, seq 0 = home.
    pub(crate) items: Vec<MissionItem>,
}

/// What a re-plan tells its job while it runs.
#[derive(Debug)]
pub(crate) enum ReplanProgress<'a> {
    /// The steps done so far.
    Steps(&'a [StepRecord]),
    /// The new plan from C, before it is uploaded.
    Planned(&'a ShownPlan),
}

/// A re-plan's new mission as the API shows it: its summary (the re-plan's warnings among the
/// builder's) and its map.
#[derive(Debug, Clone)]
pub(crate) struct ShownPlan {
    /// The summary.
    pub(crate) summary: PlanSummary,
    /// The map: the terrain, the new zones as obstacles, the path from C.
    map: JobMap,
    /// The new items, seq 0 = home.
    pub(crate) items: Vec<MissionItem>,
}

/// Called as the re-plan goes on.
pub(crate) type StepObserver = Box<dyn for<'a> FnMut(ReplanProgress<'a>) + Send>;

/// How a re-plan ended.
#[derive(Debug)]
pub(crate) enum ReplanResult {
    /// The vehicle flies the verified new mission.
    Done {
        /// Every step.
        steps: Vec<StepRecord>,
        /// The new mission's items.
        items: Vec<MissionItem>,
        /// The readback, for the record.
        readback: Box<Readback>,
    },
    /// It stopped: why (with where the vehicle was left) and the steps done.
    Failed {
        /// Why, and the vehicle's situation.
        reason: String,
        /// Steps done.
        steps: Vec<StepRecord>,
    },
}

/// Runs a re-plan on the vehicle task's `link`, with the vehicle's stop model (its link's
/// latency). Returns the result and, when it verified, the
/// mission the vehicle now flies.
pub(crate) async fn run_on_link(
    link: &mut Link,
    vehicle: &Vehicle,
    flown: &FlownMission,
    request: &ReplanRequest,
    stop: StopModel,
    observe: &mut StepObserver,
) -> (ReplanResult, Option<FlownMission>) {
    let file = &flown.file;
    let Some(home) = flown.items.first() else {
        return (
            ReplanResult::Failed {
                reason: "the mission to re-plan from is empty".into(),
                steps: Vec::new(),
            },
            None,
        );
    };
    let home_ground_m = crate::geo::LatLon {
        lat_deg: home.lat_deg,
        lon_deg: home.lon_deg,
    };
    let home_ground_m = flown
        .terrain
        .cell_of(home_ground_m)
        .map_or(f64::from(home.alt_m), |c| flown.terrain.height_m(c));
    let inputs = ReplanInputs {
        expected: &flown.items,
        grid: &flown.terrain,
        zones: &request.no_fly,
        margin_m: request.margin_for(file),
        clearance_m: file.clearance_m,
        ceiling_m: file.max_altitude_m,
        stop,
        wait_for_room: WAIT_FOR_ROOM,
    };
    let opts = UploadOptions {
        verify: true,
        ..UploadOptions::default()
    };
    // Filled by the planner, read by the observer and at the end (both run on this task; a
    // Mutex only because the transfer future must be Send).
    let replanned: Mutex<Option<(MissionFile, Vec<MissionItem>)>> = Mutex::new(None);
    let shown: Mutex<Option<ShownPlan>> = Mutex::new(None);
    fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
        m.lock().unwrap_or_else(|e| e.into_inner())
    }
    let mut plan = |at, c: &_| {
        // Planning is CPU work of up to PLAN_LIMIT inside the vehicle's task: off the async
        // workers' queue, so that the API and the other vehicles go on meanwhile.
        let r = super::off_the_runtime(|| {
            replan(
                Origin {
                    file,
                    home,
                    home_ground_m,
                },
                Grid::clone(&flown.terrain),
                at,
                c,
                request,
                &Budget::time_limit(PLAN_LIMIT),
            )
        })?;
        for w in &r.warnings {
            tracing::warn!(warning = %w, "re-plan");
        }
        let (mut summary, path) = super::prepare::describe(&r.file, &r.planned, &flown.terrain);
        summary.warnings.extend(r.warnings.iter().cloned());
        *lock(&shown) = Some(shown_plan(summary, path, flown, &r.items));
        *lock(&replanned) = Some((r.file.clone(), r.items.clone()));
        Ok(NewMission::of(&r, home_ground_m))
    };
    let mut show = |steps: &[StepRecord]| {
        let planned = lock(&shown).take();
        if let Some(p) = planned {
            observe(ReplanProgress::Planned(&p));
        }
        observe(ReplanProgress::Steps(steps));
    };
    match replan_in_flight(link, vehicle, &inputs, &opts, &mut plan, &mut show).await {
        Ok(report) => {
            let items = report.upload.items.clone();
            // A re-plan ends only with its upload read back and compared.
            let readback =
                Box::new(Readback::of(&report.upload, None, Vec::new()).unwrap_or_default());
            let next = replanned
                .into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .map(|(file, planned)| FlownMission {
                    job: flown.job.clone(),
                    file,
                    terrain: flown.terrain.clone(),
                    terrain_ref: flown.terrain_ref.clone(),
                    items: planned,
                });
            (
                ReplanResult::Done {
                    steps: report.steps,
                    items,
                    readback,
                },
                next,
            )
        }
        Err(failed) => (
            ReplanResult::Failed {
                reason: failed.to_string(),
                steps: failed.steps,
            },
            None,
        ),
    }
}

fn shown_plan(
    summary: PlanSummary,
    planned: PlannedPath,
    flown: &FlownMission,
    items: &[MissionItem],
) -> ShownPlan {
    ShownPlan {
        summary,
        map: JobMap {
            terrain: flown.terrain_ref.clone(),
            planned,
        },
        items: items.to_vec(),
    }
}

/// Creates the re-plan job for vehicle `name` and starts it; returns the queued record.
pub(crate) fn submit_replan(shared: &Arc<Shared>, name: &str, request: ReplanRequest) -> JobRecord {
    let record = shared.jobs.create(
        format!("re-plan on {name}"),
        name.to_string(),
        JobSource::Replan,
    );
    tracing::info!(job = %record.id, vehicle = %crate::escape::escape_control(name), zones = request.no_fly.len(), "re-plan accepted");
    let sh = shared.clone();
    let id = record.id.clone();
    let name = name.to_string();
    shared.tracker.spawn(async move {
        let (sh2, id2) = (sh.clone(), id.clone());
        let run = async move { run_job(&sh2, &id2, &name, request).await };
        if let Err(why) = super::runner::guarded(run).await {
            sh.jobs.update(&id, |r| {
                r.state = JobState::Failed;
                r.reason = Some(format!("internal error: {why}"));
            });
        }
    });
    record
}

async fn run_job(shared: &Shared, id: &str, name: &str, request: ReplanRequest) {
    let end = |state: JobState, reason: Option<String>| {
        if let Some(r) = shared.jobs.update(id, |r| {
            r.state = state;
            r.reason = reason;
        }) {
            tracing::info!(job = %id, state = ?r.state, reason = r.reason.as_deref().unwrap_or(""), "re-plan ended");
        }
    };
    let Some(handle) = shared.vehicles.get(name) else {
        return end(JobState::Failed, Some(format!("no vehicle `{name}`")));
    };
    shared.jobs.update(id, |r| r.state = JobState::Uploading);
    let jobs = shared.jobs.clone();
    let job = id.to_string();
    let observe: StepObserver = Box::new(move |p: ReplanProgress<'_>| {
        jobs.update(&job, |r| match p {
            ReplanProgress::Steps(steps) => r.steps = steps.to_vec(),
            ReplanProgress::Planned(plan) => {
                r.plan = Some(plan.summary.clone());
                r.map = Some(plan.map.clone());
                r.items = plan.items.iter().map(ItemRecord::from).collect();
            }
        });
    });
    let (reply, answer) = oneshot::channel();
    let cmd = VehicleCommand::Replan {
        job: id.to_string(),
        request: Box::new(request),
        observe,
        reply,
    };
    if !handle.send(cmd, &shared.shutdown).await {
        return end(
            JobState::Cancelled,
            Some("the daemon shut down before the re-plan started; nothing was sent".into()),
        );
    }
    match answer.await {
        Ok(ReplanResult::Done {
            steps,
            items,
            readback,
        }) => {
            shared.jobs.update(id, |r| {
                r.steps = steps;
                r.items = items.iter().map(ItemRecord::from).collect();
                r.readback = Some(*readback);
            });
            end(JobState::Done, None)
        }
        Ok(ReplanResult::Failed { reason, steps }) => {
            shared.jobs.update(id, |r| r.steps = steps);
            end(JobState::Failed, Some(format!("re-plan: {reason}")))
        }
        Err(_) => end(
            JobState::Cancelled,
            Some("the vehicle task stopped (the daemon shut down) during the re-plan: check the vehicle's mode".into()),
        ),
    }
}
