//! Running a job: wait for a planning slot ([`super::queue`]), plan on `spawn_blocking`, hand the
//! items to the vehicle's task, record every step in the job store, and for a watch-folder job
//! write `FILE.result.json` beside the file (unless the file was replaced meanwhile).
//!
//! A job survives anything its input does: the planner runs within `plan_time_limit_s` (a
//! [`Budget`] it checks, plus a stop flag), and a panic anywhere in the job fails that job, not the
//! daemon. A job whose vehicle is armed waits `held` (at most `held_timeout_s`) until it disarms.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::oneshot;

use super::error::{PlanningError, TaskEnded};
use super::jobs::{ItemRecord, JobRecord, JobSource, JobState, Readback, TransferProgress};
use super::prepare::{prepare, Prepared};
use super::queue::Ticket;
use super::terrains::load_within;
use super::vehicle::{Upload, UploadResult, VehicleCommand, VehicleHandle};
use super::Shared;
use crate::escape::escape_control;
use crate::link::ops::Phase;
use crate::link::FlightState;
use crate::mission::{InFlight, MissionFile};
use crate::planner::Budget;
use crate::terrain::Grid;

/// How often a held job looks at its vehicle's heartbeat.
const HELD_POLL: Duration = Duration::from_millis(250);
/// How long after its time limit a planner that does not stop is given up on (the limit is
/// checked between iterations; this only covers a single step that runs long).
const PLAN_GRACE: Duration = Duration::from_secs(5);

/// The terrain of a job.
#[derive(Debug, Clone)]
pub(crate) enum TerrainSource {
    /// A terrain of the configuration (shared, already loaded).
    Named(Arc<Grid>),
    /// A file to load for this job.
    File(PathBuf),
}

/// A mission to run.
#[derive(Debug, Clone)]
pub(crate) struct Submission {
    /// The parsed, validated mission.
    pub(crate) file: MissionFile,
    /// Its name.
    pub(crate) name: String,
    /// The vehicle (a configured name).
    pub(crate) vehicle: String,
    /// Its terrain.
    pub(crate) terrain: TerrainSource,
    /// Where it came from.
    pub(crate) source: JobSource,
    /// Where to write the result (watch-folder jobs).
    pub(crate) result_path: Option<PathBuf>,
}

/// Creates the job and starts it; returns the queued record.
pub(crate) fn submit(shared: &Arc<Shared>, sub: Submission) -> JobRecord {
    let record = shared
        .jobs
        .create(sub.name.clone(), sub.vehicle.clone(), sub.source.clone());
    tracing::info!(job = %record.id, mission = %escape_control(&sub.name), vehicle = %escape_control(&sub.vehicle), "job accepted");
    let sh = shared.clone();
    let id = record.id.clone();
    // The place in line is taken now: jobs plan in the order they were submitted.
    let ticket = shared.planning.enter(&shared.jobs, &id);
    shared.tracker.spawn(async move {
        let result_path = sub.result_path.clone();
        let (sh2, id2) = (sh.clone(), id.clone());
        if let Err(why) = guarded(async move { run(&sh2, &id2, sub, ticket).await }).await {
            tracing::error!(job = %id, error = %why, "job panicked");
            finish(
                &sh,
                &id,
                JobState::Failed,
                Some(format!(
                    "internal error: {why}; nothing more was done for this job"
                )),
            );
        }
        match (result_path, sh.jobs.get(&id)) {
            // A job the shutdown cancelled leaves no result, so the next start takes the file again.
            (Some(_), Some(r)) if r.state == JobState::Cancelled => {}
            (Some(path), Some(r)) => match replaced(&r.source).await {
                // The file's result is its new content's.
                Some(why) => {
                    tracing::warn!(job = %id, path = %path.display(), %why, "result not written")
                }
                None => write_result(&path, &r),
            },
            _ => {}
        }
    });
    record
}

/// [`super::watch::replaced`] off the async threads.
async fn replaced(source: &JobSource) -> Option<String> {
    let source = source.clone();
    tokio::task::spawn_blocking(move || super::watch::replaced(&source))
        .await
        .ok()
        .flatten()
}

/// Writes a watch-folder job's result beside its file.
fn write_result(path: &std::path::Path, r: &JobRecord) {
    let result = serde_json::to_vec_pretty(r)
        .map_err(std::io::Error::other)
        .and_then(|b| super::off_the_runtime(|| crate::files::write_atomic(path, &b)));
    match result {
        Ok(()) => tracing::info!(path = %path.display(), state = ?r.state, "result written"),
        Err(e) => tracing::error!(path = %path.display(), error = %e, "result not written"),
    }
}

/// Runs `job` as its own task, so that a panic in it comes back as `Err` (with the panic's
/// message) instead of leaving the job unfinished.
pub(crate) async fn guarded<F>(job: F) -> Result<(), TaskEnded>
where
    F: std::future::Future<Output = ()> + Send + 'static,
{
    tokio::spawn(job).await.map_err(panic_message)
}

/// A task's panic and its message (or why it did not finish).
fn panic_message(e: tokio::task::JoinError) -> TaskEnded {
    if !e.is_panic() {
        return TaskEnded::Early(e.to_string());
    }
    let payload = e.into_panic();
    let text = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into());
    TaskEnded::Panicked(text)
}

fn finish(shared: &Shared, id: &str, state: JobState, reason: Option<String>) {
    if let Some(r) = shared.jobs.update(id, |r| {
        r.state = state;
        r.reason = reason;
    }) {
        tracing::info!(job = %id, state = ?r.state, reason = r.reason.as_deref().unwrap_or(""), "job ended");
    }
}

/// Waits `queued` for a planning slot, then plans within `plan_time_limit_s`, counted from
/// the slot; `None` once the job has ended (failed or cancelled).
async fn plan(
    shared: &Arc<Shared>,
    id: &str,
    sub: &Submission,
    ticket: Ticket,
) -> Option<Prepared> {
    let slot = tokio::select! {
        s = ticket.slot() => s,
        () = shared.shutdown.cancelled() => {
            finish(shared, id, JobState::Cancelled, Some("the daemon shut down while the job waited to plan".into()));
            return None;
        }
    };
    shared.jobs.update(id, |r| r.state = JobState::Planning);
    let file = sub.file.clone();
    let terrain = sub.terrain.clone();
    let limit = Duration::from_secs_f64(shared.config.plan_time_limit_s);
    // Raised when the daemon gives up on the planner (shutdown, or a step past the limit).
    let stop = Arc::new(AtomicBool::new(false));
    let budget = Budget::time_limit(limit).with_stop(stop.clone());
    let roots = shared.roots.clone();
    let planning = tokio::task::spawn_blocking(move || -> Result<Prepared, PlanningError> {
        // Held until the planner returns, also when the job gave up on it.
        let _slot = slot;
        let grid = match terrain {
            TerrainSource::Named(g) => g,
            TerrainSource::File(p) => Arc::new(load_within(
                &p,
                &roots,
                crate::mission::area::terrain_area(&file).as_ref(),
            )?),
        };
        Ok(prepare(&file, grid, &budget)?)
    });
    let prepared = tokio::select! {
        r = planning => r,
        () = shared.shutdown.cancelled() => {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
            finish(shared, id, JobState::Cancelled, Some("the daemon shut down while planning".into()));
            return None;
        }
        () = tokio::time::sleep(limit + PLAN_GRACE) => {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
            let why = format!(
                "planning: still running {} s after its time limit of {} s (plan_time_limit_s); given up",
                PLAN_GRACE.as_secs(),
                limit.as_secs_f64()
            );
            finish(shared, id, JobState::Failed, Some(why));
            return None;
        }
    };
    let why = match prepared {
        Ok(Ok(p)) => return Some(p),
        Ok(Err(e)) => format!("planning: {e}"),
        Err(e) => format!("the planner crashed: {e}"),
    };
    finish(shared, id, JobState::Failed, Some(why));
    None
}

async fn run(shared: &Arc<Shared>, id: &str, sub: Submission, ticket: Ticket) {
    let Some(prepared) = plan(shared, id, &sub, ticket).await else {
        return;
    };
    if let Err(e) = crate::link::convert::check_encodable(&prepared.items) {
        return finish(shared, id, JobState::Failed, Some(e.to_string()));
    }
    let terrain_ref = match &sub.terrain {
        TerrainSource::Named(_) => super::page::TerrainRef::Named {
            name: sub.file.terrain.clone(),
        },
        TerrainSource::File(p) => super::page::TerrainRef::File {
            path: p.display().to_string(),
            area: crate::mission::area::terrain_area(&sub.file),
        },
    };
    shared.jobs.update(id, |r| {
        r.state = JobState::Queued;
        r.plan = Some(prepared.summary.clone());
        r.items = prepared.items.iter().map(ItemRecord::from).collect();
        r.map = Some(super::page::JobMap {
            terrain: terrain_ref.clone(),
            planned: prepared.planned.clone(),
        });
    });
    let Some(handle) = shared.vehicles.get(&sub.vehicle) else {
        return finish(
            shared,
            id,
            JobState::Failed,
            Some(format!("no vehicle `{}`", sub.vehicle)),
        );
    };
    let in_flight = sub.file.in_flight;
    let held_until = Instant::now() + Duration::from_secs_f64(shared.config.held_timeout_s);
    loop {
        if in_flight == InFlight::Hold {
            if let Err((state, why)) =
                hold_while_armed(shared, id, &sub.vehicle, handle, held_until).await
            {
                return finish(shared, id, state, Some(why));
            }
        }
        if let Some(why) = replaced(&sub.source).await {
            let why = format!(
                "{why}: this version is not uploaded; the file's result is the new version's"
            );
            return finish(shared, id, JobState::Cancelled, Some(why));
        }
        let answer = upload(
            shared,
            id,
            handle,
            &prepared,
            in_flight,
            super::replan::FlownMission {
                job: id.to_string(),
                file: sub.file.clone(),
                terrain: prepared.terrain.clone(),
                terrain_ref: terrain_ref.clone(),
                items: prepared.items.clone(),
            },
        )
        .await;
        match answer {
            // Armed between our look and the transfer: hold again (within the same time).
            Some(UploadResult::Armed(flight)) => {
                tracing::warn!(job = %id, flight = %flight.describe(), "vehicle armed at upload time: job held again");
                if Instant::now() >= held_until {
                    return finish(
                        shared,
                        id,
                        JobState::Failed,
                        Some(stayed_armed(
                            &sub.vehicle,
                            &flight,
                            shared.config.held_timeout_s,
                        )),
                    );
                }
                tokio::time::sleep(HELD_POLL).await;
            }
            other => return conclude(shared, id, other),
        }
    }
}

/// Why a held job is waiting, for its record.
fn held_reason(vehicle: &str, flight: &FlightState, limit_s: f64) -> String {
    format!(
        "vehicle `{vehicle}` is armed ({}): a mission it may be flying is never replaced; waiting for it to disarm (at most {limit_s} s, held_timeout_s; `in_flight: replace` in the mission uploads anyway)",
        flight.mode()
    )
}

fn stayed_armed(vehicle: &str, flight: &FlightState, limit_s: f64) -> String {
    format!(
        "vehicle `{vehicle}` stayed armed ({}) for {limit_s} s (held_timeout_s): nothing was uploaded; the vehicle keeps the mission it has",
        flight.mode()
    )
}

/// Waits while the vehicle's last heartbeat says armed, the job `held` with the reason. `Err`
/// with the job's final state when the hold timed out or the daemon stops.
async fn hold_while_armed(
    shared: &Shared,
    id: &str,
    vehicle: &str,
    handle: &VehicleHandle,
    until: Instant,
) -> Result<(), (JobState, String)> {
    let limit_s = shared.config.held_timeout_s;
    let mut held = false;
    loop {
        // The last known state, also while the link is lost: a vehicle last seen armed may fly.
        let flight = handle
            .status
            .lock()
            .ok()
            .and_then(|s| s.vehicle.map(|v| v.flight));
        let Some(flight) = flight.filter(|f| f.armed) else {
            if held {
                tracing::info!(job = %id, %vehicle, "vehicle disarmed: held job continues");
                shared.jobs.update(id, |r| {
                    r.state = JobState::Queued;
                    r.reason = None;
                });
            }
            return Ok(());
        };
        if !held {
            tracing::warn!(job = %id, %vehicle, flight = %flight.describe(), "job held: the vehicle is armed");
        }
        held = true;
        // Updated on every look: the mode may change while the job waits (saved when it does).
        shared.jobs.update(id, |r| {
            r.state = JobState::Held;
            r.reason = Some(held_reason(vehicle, &flight, limit_s));
        });
        if Instant::now() >= until {
            return Err((JobState::Failed, stayed_armed(vehicle, &flight, limit_s)));
        }
        tokio::select! {
            () = tokio::time::sleep(HELD_POLL) => {}
            () = shared.shutdown.cancelled() => {
                return Err((JobState::Cancelled, "the daemon shut down while the job was held; nothing was uploaded".into()));
            }
        }
    }
}

/// Hands the items to the vehicle's task and waits for its answer (`None`: the daemon shut down
/// before the upload started).
async fn upload(
    shared: &Shared,
    id: &str,
    handle: &VehicleHandle,
    prepared: &Prepared,
    in_flight: InFlight,
    flown: super::replan::FlownMission,
) -> Option<UploadResult> {
    let (reply, answer) = oneshot::channel();
    let jobs = shared.jobs.clone();
    let job = id.to_string();
    let observe = Box::new(move |phase: Phase, p: crate::link::Progress| {
        jobs.update(&job, |r| {
            r.state = match phase {
                Phase::Verify => JobState::Verifying,
                _ => JobState::Uploading,
            };
            r.progress = Some(TransferProgress {
                done: p.done,
                total: p.total,
                retries: p.retries,
            });
        });
    });
    let upload = Upload {
        job: id.to_string(),
        items: prepared.items.clone(),
        in_flight,
        terrain: Some(prepared.grid.clone()),
        fence: prepared.fence.clone(),
        flown: Some(Box::new(flown)),
        observe,
    };
    let cmd = VehicleCommand::Upload { upload, reply };
    if !handle.send(cmd, &shared.shutdown).await {
        return None;
    }
    answer.await.ok()
}

/// Ends the job from the vehicle task's answer.
fn conclude(shared: &Shared, id: &str, answer: Option<UploadResult>) {
    match answer {
        Some(UploadResult::Verified(report, fenced, vehicle_warnings)) => {
            let readback = Readback::of(&report, fenced.as_deref(), vehicle_warnings);
            let verified = readback.is_some();
            shared.jobs.update(id, |r| r.readback = readback);
            if verified {
                finish(shared, id, JobState::Done, None);
            } else {
                finish(shared, id, JobState::Failed, Some("the upload was not read back".into()));
            }
        }
        Some(UploadResult::Failed(e)) => finish(shared, id, JobState::Failed, Some(format!("upload: {e}"))),
        Some(UploadResult::Cancelled) => finish(
            shared,
            id,
            JobState::Cancelled,
            Some("the daemon shut down during the transfer; MISSION_ACK OPERATION_CANCELLED was sent (a vehicle that follows the protocol keeps its previous mission)".into()),
        ),
        Some(UploadResult::Armed(flight)) => finish(
            shared,
            id,
            JobState::Failed,
            Some(format!("the vehicle is armed ({}): nothing was uploaded", flight.mode())),
        ),
        None => finish(shared, id, JobState::Cancelled, Some("the daemon shut down before the upload started".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_panicking_job_comes_back_as_an_error_with_its_message() {
        let r = guarded(async { panic!("bad input {}", 42) }).await;
        assert_eq!(r.unwrap_err().to_string(), "the job panicked: bad input 42");
        let r = guarded(async { panic!("static") }).await;
        assert_eq!(r.unwrap_err(), TaskEnded::Panicked("static".into()));
        assert!(guarded(async {}).await.is_ok());
    }
}
