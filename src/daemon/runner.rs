//! Running a job: plan on `spawn_blocking`, hand the items to the vehicle's task, record every
//! step in the job store, and for a watch-folder job write `NAME.result.json` beside the file.

use std::path::PathBuf;
use std::sync::Arc;

use tokio::sync::oneshot;

use super::jobs::{ItemRecord, JobRecord, JobSource, JobState, Readback, TransferProgress};
use super::prepare::{prepare, Prepared};
use super::terrains::load_terrain_file;
use super::vehicle::{UploadResult, VehicleCommand};
use super::Shared;
use crate::link::ops::Phase;
use crate::mission::MissionFile;
use crate::terrain::Grid;

/// The terrain of a job.
#[derive(Debug, Clone)]
pub enum TerrainSource {
    /// A terrain of the configuration (shared, already loaded).
    Named(Arc<Grid>),
    /// A file to load for this job.
    File(PathBuf),
}

/// A mission to run.
#[derive(Debug, Clone)]
pub struct Submission {
    /// The parsed, validated mission.
    pub file: MissionFile,
    /// Its name.
    pub name: String,
    /// The vehicle (a configured name).
    pub vehicle: String,
    /// Its terrain.
    pub terrain: TerrainSource,
    /// Where it came from.
    pub source: JobSource,
    /// Where to write the result (watch-folder jobs).
    pub result_path: Option<PathBuf>,
}

/// Creates the job and starts it; returns the queued record.
pub fn submit(shared: &Arc<Shared>, sub: Submission) -> JobRecord {
    let record = shared
        .jobs
        .create(sub.name.clone(), sub.vehicle.clone(), sub.source.clone());
    tracing::info!(job = %record.id, mission = %sub.name, vehicle = %sub.vehicle, "job accepted");
    let sh = shared.clone();
    let id = record.id.clone();
    shared.tracker.spawn(async move {
        let result_path = sub.result_path.clone();
        run(&sh, &id, sub).await;
        match (result_path, sh.jobs.get(&id)) {
            // A job the shutdown cancelled leaves no result, so the next start takes the file again.
            (Some(_), Some(r)) if r.state == JobState::Cancelled => {}
            (Some(path), Some(r)) => write_result(&path, &r),
            _ => {}
        }
    });
    record
}

/// Writes a watch-folder job's result beside its file.
pub fn write_result(path: &std::path::Path, r: &JobRecord) {
    let result = serde_json::to_vec_pretty(r)
        .map_err(std::io::Error::other)
        .and_then(|b| super::jobs::write_atomic(path, &b));
    match result {
        Ok(()) => tracing::info!(path = %path.display(), state = ?r.state, "result written"),
        Err(e) => tracing::error!(path = %path.display(), error = %e, "result not written"),
    }
}

fn finish(shared: &Shared, id: &str, state: JobState, reason: Option<String>) {
    if let Some(r) = shared.jobs.update(id, |r| {
        r.state = state;
        r.reason = reason;
    }) {
        tracing::info!(job = %id, state = ?r.state, reason = r.reason.as_deref().unwrap_or(""), "job ended");
    }
}

async fn run(shared: &Arc<Shared>, id: &str, sub: Submission) {
    shared.jobs.update(id, |r| r.state = JobState::Planning);
    let file = sub.file.clone();
    let terrain = sub.terrain.clone();
    let planning = tokio::task::spawn_blocking(move || -> Result<Prepared, String> {
        let grid = match terrain {
            TerrainSource::Named(g) => Grid::clone(&g),
            TerrainSource::File(p) => load_terrain_file(&p)?,
        };
        prepare(&file, grid)
    });
    let prepared = tokio::select! {
        r = planning => r,
        () = shared.shutdown.cancelled() => {
            finish(shared, id, JobState::Cancelled, Some("the daemon shut down while planning".into()));
            return;
        }
    };
    let prepared = match prepared {
        Ok(Ok(p)) => p,
        Ok(Err(e)) => return finish(shared, id, JobState::Failed, Some(format!("planning: {e}"))),
        Err(e) => {
            return finish(
                shared,
                id,
                JobState::Failed,
                Some(format!("the planner crashed: {e}")),
            )
        }
    };
    if let Err(e) = crate::link::convert::check_encodable(&prepared.items) {
        return finish(shared, id, JobState::Failed, Some(e.to_string()));
    }
    shared.jobs.update(id, |r| {
        r.state = JobState::Queued;
        r.plan = Some(prepared.summary.clone());
        r.items = prepared.items.iter().map(ItemRecord::from).collect();
        r.map = Some(super::page::JobMap {
            terrain: match &sub.terrain {
                TerrainSource::Named(_) => super::page::TerrainRef::Named {
                    name: sub.file.terrain.clone(),
                },
                TerrainSource::File(p) => super::page::TerrainRef::File {
                    path: p.display().to_string(),
                },
            },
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
    let cmd = VehicleCommand::Upload {
        job: id.to_string(),
        items: prepared.items,
        observe,
        reply,
    };
    let sent = tokio::select! {
        r = handle.commands.send(cmd) => r.is_ok(),
        () = shared.shutdown.cancelled() => false,
    };
    if !sent {
        return finish(
            shared,
            id,
            JobState::Cancelled,
            Some("the daemon shut down before the upload started".into()),
        );
    }
    match answer.await {
        Ok(UploadResult::Verified(report)) => {
            let readback = report.verified.as_ref().map(|v| Readback {
                items: v.items,
                rules: v.rules.clone(),
                params_not_compared: v.params_not_compared,
                acknowledged: report.outcome.acknowledged,
                retries: report.retries(),
                upload_s: report.upload_time.as_secs_f64(),
                verify_s: report.verify_time.as_secs_f64(),
            });
            let verified = readback.is_some();
            shared.jobs.update(id, |r| r.readback = readback);
            if verified {
                finish(shared, id, JobState::Done, None);
            } else {
                finish(shared, id, JobState::Failed, Some("the upload was not read back".into()));
            }
        }
        Ok(UploadResult::Failed(e)) => finish(shared, id, JobState::Failed, Some(format!("upload: {e}"))),
        Ok(UploadResult::Cancelled) => finish(
            shared,
            id,
            JobState::Cancelled,
            Some("the daemon shut down during the transfer; MISSION_ACK OPERATION_CANCELLED was sent (a vehicle that follows the protocol keeps its previous mission)".into()),
        ),
        Err(_) => finish(shared, id, JobState::Cancelled, Some("the daemon shut down before the upload started".into())),
    }
}
