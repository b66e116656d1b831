//! Job records: what the daemon was asked to do and how it went, kept in memory and persisted
//! under `state_dir/jobs/ID.json` (written atomically: temporary file, fsync, rename), so that a
//! restarted daemon lists its past jobs. A job still running when the daemon stopped is marked
//! [`JobState::Interrupted`] at the next start, never `done`.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use super::error::DaemonError;
use super::prepare::PlanSummary;
use crate::mission::MissionItem;

/// Where a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum JobState {
    /// Accepted; waiting for the planner or for the vehicle.
    Queued,
    /// The planner runs.
    Planning,
    /// Planned, but the vehicle is armed: waiting for it to disarm (`reason` says so), so that a
    /// mission being flown is never replaced (unless the mission says `in_flight: replace`).
    Held,
    /// The mission is being sent.
    Uploading,
    /// The mission is being read back and compared.
    Verifying,
    /// Uploaded and verified.
    Done,
    /// Did not succeed; `reason` says why.
    Failed,
    /// Was running when the daemon stopped without finishing it.
    Interrupted,
    /// Stopped by the daemon's shutdown (a transfer cancelled with OPERATION_CANCELLED), or a
    /// watch-folder job whose file was replaced before its upload.
    Cancelled,
}

impl JobState {
    /// Whether the job has ended.
    pub(crate) fn is_final(self) -> bool {
        matches!(
            self,
            JobState::Done | JobState::Failed | JobState::Interrupted | JobState::Cancelled
        )
    }
}

/// Where a job came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub(crate) enum JobSource {
    /// `POST /missions`.
    Api,
    /// `POST /vehicles/{name}/replan`: an in-flight re-plan of the vehicle's mission.
    Replan,
    /// A file dropped in the watch folder.
    Watch {
        /// The file.
        path: String,
        /// The SHA-256 of the content taken (hex), which tells whether the file still holds it.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sha256: Option<String>,
    },
}

/// A mission item as job records store it (NaN params, "unused", become `null`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct ItemRecord {
    /// Position in the mission; 0 = home.
    pub(crate) seq: u16,
    /// MAV_FRAME.
    pub(crate) frame: u8,
    /// MAV_CMD.
    command: u16,
    /// The command's name.
    command_name: String,
    /// Whether it is the current item.
    pub(crate) current: bool,
    /// Autocontinue.
    autocontinue: bool,
    /// Params 1-4; `null` for NaN.
    pub(crate) params: [Option<f32>; 4],
    /// Latitude, degrees.
    pub(crate) lat_deg: f64,
    /// Longitude, degrees.
    pub(crate) lon_deg: f64,
    /// Altitude, metres in `frame`.
    pub(crate) alt_m: f32,
}

impl From<&MissionItem> for ItemRecord {
    fn from(i: &MissionItem) -> Self {
        ItemRecord {
            seq: i.seq,
            frame: i.frame.0,
            command: i.command.0,
            command_name: i.command.name(),
            current: i.current,
            autocontinue: i.autocontinue,
            params: i.params.map(|p| (!p.is_nan()).then_some(p)),
            lat_deg: i.lat_deg,
            lon_deg: i.lon_deg,
            alt_m: i.alt_m,
        }
    }
}

/// Transfer progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct TransferProgress {
    /// Items sent (uploading) or read back (verifying).
    pub(crate) done: usize,
    /// Items in the transfer.
    pub(crate) total: usize,
    /// Messages sent again so far.
    pub(crate) retries: u32,
}

/// The verified readback.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Readback {
    /// Items read back and compared (all of them matched).
    pub(crate) items: usize,
    /// The comparison rules, in words.
    rules: String,
    /// Params not compared (ArduPilot stores some commands in its own format).
    params_not_compared: usize,
    /// Whether the vehicle's final MISSION_ACK arrived.
    pub(crate) acknowledged: bool,
    /// Retries of the whole transfer.
    pub(crate) retries: u32,
    /// Upload time, seconds.
    upload_s: f64,
    /// Readback time, seconds.
    verify_s: f64,
    /// Fence items uploaded and verified after the mission (`None`: the mission has no fence).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) fence_items: Option<usize>,
    /// Rally points uploaded and verified after the mission (`None`: it has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rally_points: Option<usize>,
    /// FENCE_* parameters set for `fence: {enable: true}`, as `NAME=value`, each confirmed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    fence_params: Vec<String>,
    /// The in-flight sequence's steps (`in_flight: replace` on an armed vehicle), each as
    /// `step`, `took_s` and `note`; empty for an ordinary upload.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    in_flight_steps: Vec<crate::link::inflight::StepRecord>,
    /// What the autopilot will fly other than planned, read from its parameters right before
    /// the upload (legs steeper than it climbs or descends at its cruise speed, which it flies
    /// slower); empty when nothing.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    vehicle_warnings: Vec<String>,
    /// The vehicle's mission checksum, the same at upload and readback (PX4; `None`: the
    /// vehicle reports none, as ArduPilot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mission_checksum: Option<u32>,
}

impl Readback {
    /// What a verified upload's report says (`None` when it was not read back), with the fence
    /// and rally points uploaded after it and the vehicle's preflight warnings.
    pub(crate) fn of(
        report: &crate::link::ops::UploadReport,
        fenced: Option<&crate::link::fence_upload::FenceUploadReport>,
        vehicle_warnings: Vec<String>,
    ) -> Option<Readback> {
        let v = report.verified.as_ref()?;
        Some(Readback {
            items: v.items,
            rules: v.rules.clone(),
            params_not_compared: v.params_not_compared,
            acknowledged: report.outcome.acknowledged,
            retries: report.retries(),
            upload_s: report.upload_time.as_secs_f64(),
            verify_s: report.verify_time.as_secs_f64(),
            fence_items: fenced.and_then(|f| f.fence.as_ref()).map(|r| r.items.len()),
            rally_points: fenced.and_then(|f| f.rally.as_ref()).map(|r| r.items.len()),
            fence_params: fenced
                .map(|f| {
                    f.params
                        .iter()
                        .map(|p| format!("{}={}", p.name, p.value))
                        .collect()
                })
                .unwrap_or_default(),
            in_flight_steps: report.in_flight.clone(),
            vehicle_warnings,
            mission_checksum: v.checksum,
        })
    }
}

/// One job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct JobRecord {
    /// Its id.
    pub(crate) id: String,
    /// The mission's name.
    pub(crate) mission: String,
    /// The vehicle it goes to.
    pub(crate) vehicle: String,
    /// Where it came from.
    pub(crate) source: JobSource,
    /// Its state.
    pub(crate) state: JobState,
    /// While `queued` for a planning slot: its place in line, 1 = next (see [`super::queue`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) queue_position: Option<usize>,
    /// Why it failed, was cancelled or interrupted.
    pub(crate) reason: Option<String>,
    /// When it was accepted, Unix seconds.
    pub(crate) created_unix_s: f64,
    /// When it last changed, Unix seconds.
    pub(crate) updated_unix_s: f64,
    /// The plan, once planned.
    pub(crate) plan: Option<PlanSummary>,
    /// The items, once built.
    pub(crate) items: Vec<ItemRecord>,
    /// The transfer's progress.
    pub(crate) progress: Option<TransferProgress>,
    /// The readback, once verified.
    pub(crate) readback: Option<Readback>,
    /// What the map needs (`GET /missions/{id}/map.svg`), once planned; absent in older records.
    #[serde(default)]
    pub(crate) map: Option<super::page::JobMap>,
    /// An in-flight re-plan's steps as they are done (`step`, `took_s`, `note`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) steps: Vec<crate::link::inflight::StepRecord>,
}

/// A job in `GET /missions`: the record without its items.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct JobSummary {
    /// Its id.
    pub(crate) id: String,
    /// The mission's name.
    pub(crate) mission: String,
    /// The vehicle.
    pub(crate) vehicle: String,
    /// Its state.
    pub(crate) state: JobState,
    /// While `queued` for a planning slot: its place in line, 1 = next.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) queue_position: Option<usize>,
    /// Why it failed.
    pub(crate) reason: Option<String>,
    /// When it was accepted, Unix seconds.
    pub(crate) created_unix_s: f64,
    /// Mission items.
    pub(crate) items: usize,
    /// The planned path's length, metres, once planned.
    pub(crate) length_m: Option<f64>,
    /// Total climb, metres, once planned.
    pub(crate) climb_m: Option<f64>,
    /// Flight time, seconds, once planned.
    pub(crate) flight_time_s: Option<f64>,
    /// An in-flight re-plan's steps so far, as `step took_s`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub(crate) steps: Vec<String>,
}

/// Seconds since the Unix epoch.
pub(crate) fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Creates and removes a file in `dir`: whether the daemon can save records there (a folder
/// can be listed and still refuse new files: permissions, a read-only mount).
fn probe_writable(dir: &Path) -> std::io::Result<()> {
    let probe = dir.join(format!(".write-probe-{}", std::process::id()));
    std::fs::File::create(&probe)?.write_all(b"probe")?;
    std::fs::remove_file(&probe)
}

/// The records not on disk, and why, while the state folder refuses writes.
#[derive(Debug, Default)]
struct Unsaved {
    ids: std::collections::BTreeSet<String>,
    error: Option<String>,
}

/// The job records.
#[derive(Debug)]
pub(crate) struct Jobs {
    dir: PathBuf,
    records: Mutex<BTreeMap<String, JobRecord>>,
    counter: AtomicU64,
    unsaved: Mutex<Unsaved>,
}

impl Jobs {
    /// Opens (creating) `state_dir/jobs`, loads every record and marks the unfinished ones
    /// interrupted. Unreadable records are logged and skipped (renamed `*.bad`), not fatal.
    pub(crate) fn open(state_dir: &Path) -> Result<Jobs, DaemonError> {
        let dir = state_dir.join("jobs");
        let folder = |source| DaemonError::Folder {
            path: dir.clone(),
            source,
        };
        std::fs::create_dir_all(&dir).map_err(folder)?;
        probe_writable(&dir).map_err(|source| DaemonError::StateNotWritable {
            path: dir.clone(),
            source,
        })?;
        let mut records = BTreeMap::new();
        for entry in std::fs::read_dir(&dir).map_err(folder)? {
            let Ok(entry) = entry else { continue };
            let path = entry.path();
            if path.extension().and_then(|e| e.to_str()) != Some("json") {
                continue;
            }
            let parsed = std::fs::read(&path)
                .map_err(|e| e.to_string())
                .and_then(|b| serde_json::from_slice::<JobRecord>(&b).map_err(|e| e.to_string()));
            match parsed {
                Ok(r) => {
                    records.insert(r.id.clone(), r);
                }
                Err(e) => {
                    tracing::warn!(path = %path.display(), error = %e, "unreadable job record set aside");
                    let _ = std::fs::rename(&path, path.with_extension("json.bad"));
                }
            }
        }
        let jobs = Jobs {
            dir,
            records: Mutex::new(records),
            counter: AtomicU64::new(0),
            unsaved: Mutex::new(Unsaved::default()),
        };
        let unfinished: Vec<(String, JobState)> = jobs
            .lock()
            .values()
            .filter(|r| !r.state.is_final())
            .map(|r| (r.id.clone(), r.state))
            .collect();
        for (id, state) in unfinished {
            tracing::warn!(job = %id, "job was running when the daemon stopped: interrupted");
            let reason = if matches!(state, JobState::Uploading | JobState::Verifying) {
                "the daemon stopped before the job finished: the mission on the vehicle is unknown (download it, or upload again, before flying)"
            } else {
                "the daemon stopped before the job's upload started: nothing was sent to the vehicle"
            };
            jobs.update(&id, |r| {
                r.state = JobState::Interrupted;
                r.queue_position = None;
                r.reason = Some(reason.into());
            });
        }
        Ok(jobs)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BTreeMap<String, JobRecord>> {
        // A panic elsewhere must not stop the daemon from reporting jobs.
        self.records.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn unsaved(&self) -> std::sync::MutexGuard<'_, Unsaved> {
        self.unsaved.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Saves a record (called with the records locked). A failed write is logged, remembered
    /// (see [`Jobs::store_problem`]) and tried again by [`Jobs::retry_unsaved`].
    fn persist(&self, r: &JobRecord) {
        let path = self.dir.join(format!("{}.json", r.id));
        // The write and its fsyncs block: off the async workers (an update comes from any task).
        let result = serde_json::to_vec_pretty(r)
            .map_err(std::io::Error::other)
            .and_then(|b| super::off_the_runtime(|| crate::files::write_atomic(&path, &b)));
        let mut u = self.unsaved();
        match result {
            Ok(()) => {
                u.ids.remove(&r.id);
                if u.ids.is_empty() {
                    u.error = None;
                }
            }
            Err(e) => {
                tracing::error!(job = %r.id, path = %path.display(), error = %e, "job record not saved; retrying every second");
                u.ids.insert(r.id.clone());
                u.error = Some(format!(
                    "job records cannot be saved in {}: {e}",
                    self.dir.display()
                ));
            }
        }
    }

    /// Checks that the state folder takes files and writes again every record whose last save
    /// failed. The daemon calls it every second.
    pub(crate) fn retry_unsaved(&self) {
        if let Err(e) = super::off_the_runtime(|| probe_writable(&self.dir)) {
            self.unsaved().error = Some(format!(
                "the state folder {} is not writable: {e}",
                self.dir.display()
            ));
            return;
        }
        let map = self.lock();
        let ids: Vec<String> = self.unsaved().ids.iter().cloned().collect();
        for id in ids {
            match map.get(&id) {
                Some(r) => self.persist(r),
                None => {
                    self.unsaved().ids.remove(&id);
                }
            }
        }
        let mut u = self.unsaved();
        if u.ids.is_empty() {
            u.error = None;
        }
    }

    /// Why job records cannot be saved, while they cannot (the last write or probe failed);
    /// `None` when every record is on disk.
    pub(crate) fn store_problem(&self) -> Option<String> {
        self.unsaved().error.clone()
    }

    /// Whether job `id`'s latest state is only in memory (its last save failed).
    pub(crate) fn is_unsaved(&self, id: &str) -> bool {
        self.unsaved().ids.contains(id)
    }

    /// Creates a queued job and saves it.
    pub(crate) fn create(&self, mission: String, vehicle: String, source: JobSource) -> JobRecord {
        let now = unix_now();
        let n = self.counter.fetch_add(1, Ordering::Relaxed);
        // Sortable by creation and unique across restarts (milliseconds + a counter).
        let id = format!("{:013}-{:03}", (now * 1000.0) as u64, n % 1000);
        let r = JobRecord {
            id: id.clone(),
            mission,
            vehicle,
            source,
            state: JobState::Queued,
            queue_position: None,
            reason: None,
            created_unix_s: now,
            updated_unix_s: now,
            plan: None,
            items: Vec::new(),
            progress: None,
            readback: None,
            map: None,
            steps: Vec::new(),
        };
        let mut map = self.lock();
        self.persist(&r);
        map.insert(id, r.clone());
        r
    }

    /// Changes a job and saves it when its state, plan or readback changed (progress alone is
    /// kept in memory: it changes on every item). Returns the record after the change.
    pub(crate) fn update(&self, id: &str, f: impl FnOnce(&mut JobRecord)) -> Option<JobRecord> {
        let mut map = self.lock();
        let r = map.get_mut(id)?;
        let before = (
            r.state,
            r.plan.is_some(),
            r.readback.is_some(),
            r.reason.clone(),
            r.steps.len(),
        );
        f(r);
        r.updated_unix_s = unix_now();
        let after = (
            r.state,
            r.plan.is_some(),
            r.readback.is_some(),
            r.reason.clone(),
            r.steps.len(),
        );
        let copy = r.clone();
        // Saved under the lock, so that two updates cannot reach the disk out of order.
        if before != after {
            self.persist(&copy);
        }
        drop(map);
        Some(copy)
    }

    /// One job.
    pub(crate) fn get(&self, id: &str) -> Option<JobRecord> {
        self.lock().get(id).cloned()
    }

    /// Every job, oldest first.
    pub(crate) fn list(&self) -> Vec<JobSummary> {
        let mut v: Vec<JobSummary> = self
            .lock()
            .values()
            .map(|r| JobSummary {
                id: r.id.clone(),
                mission: r.mission.clone(),
                vehicle: r.vehicle.clone(),
                state: r.state,
                queue_position: r.queue_position,
                reason: r.reason.clone(),
                created_unix_s: r.created_unix_s,
                items: r.items.len(),
                length_m: r.plan.as_ref().map(|p| p.length_m),
                climb_m: r.plan.as_ref().and_then(|p| p.climb_m),
                flight_time_s: r.plan.as_ref().and_then(|p| p.flight_time_s),
                steps: r
                    .steps
                    .iter()
                    .map(|s| format!("{} {:.1} s", s.step, s.took_s))
                    .collect(),
            })
            .collect();
        v.sort_by(|a, b| {
            a.created_unix_s
                .total_cmp(&b.created_unix_s)
                .then(a.id.cmp(&b.id))
        });
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // As root, permission bits stop nothing: the folder is replaced by a regular file instead.
    #[test]
    fn a_failed_record_write_is_shown_and_retried() {
        let dir = tempfile::tempdir().unwrap();
        let jobs = Jobs::open(dir.path()).unwrap();
        let folder = dir.path().join("jobs");
        let away = dir.path().join("away");
        std::fs::rename(&folder, &away).unwrap();
        std::fs::write(&folder, b"").unwrap();
        let a = jobs.create("m".into(), "v".into(), JobSource::Api);
        assert!(jobs.is_unsaved(&a.id));
        let problem = jobs.store_problem().unwrap();
        assert!(problem.contains("cannot be saved"), "{problem}");
        jobs.retry_unsaved();
        assert!(jobs.store_problem().unwrap().contains("not writable"));
        std::fs::remove_file(&folder).unwrap();
        std::fs::rename(&away, &folder).unwrap();
        jobs.retry_unsaved();
        assert_eq!(jobs.store_problem(), None);
        assert!(!jobs.is_unsaved(&a.id));
        let saved: JobRecord =
            serde_json::from_slice(&std::fs::read(folder.join(format!("{}.json", a.id))).unwrap())
                .unwrap();
        assert_eq!(saved, a);
    }

    #[test]
    fn a_folder_that_takes_no_file_is_refused_at_open() {
        let dir = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink("/proc/self/fdinfo", dir.path().join("jobs")).unwrap();
        let e = Jobs::open(dir.path()).unwrap_err();
        assert!(matches!(e, DaemonError::StateNotWritable { .. }), "{e}");
    }

    #[test]
    fn records_survive_a_restart_and_running_ones_become_interrupted() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = {
            let jobs = Jobs::open(dir.path()).unwrap();
            let a = jobs.create("m".into(), "v".into(), JobSource::Api);
            let b = jobs.create("m".into(), "v".into(), JobSource::Api);
            let c = jobs.create("m".into(), "v".into(), JobSource::Api);
            jobs.update(&a.id, |r| r.state = JobState::Done);
            jobs.update(&b.id, |r| r.state = JobState::Uploading);
            jobs.update(&c.id, |r| r.state = JobState::Held);
            (a.id, b.id, c.id)
        };
        let jobs = Jobs::open(dir.path()).unwrap();
        assert_eq!(jobs.get(&a).unwrap().state, JobState::Done);
        let b = jobs.get(&b).unwrap();
        assert_eq!(b.state, JobState::Interrupted);
        assert!(b.reason.unwrap().contains("unknown"));
        let c = jobs.get(&c).unwrap();
        assert_eq!(c.state, JobState::Interrupted);
        assert!(c.reason.unwrap().contains("nothing was sent"));
        assert_eq!(jobs.list().len(), 3);
    }

    #[test]
    fn a_corrupt_record_is_set_aside() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("jobs")).unwrap();
        std::fs::write(dir.path().join("jobs/x.json"), b"{not json").unwrap();
        let jobs = Jobs::open(dir.path()).unwrap();
        assert!(jobs.list().is_empty());
        assert!(dir.path().join("jobs/x.json.bad").exists());
    }

    #[test]
    fn nan_params_round_trip_as_null() {
        let item = MissionItem {
            seq: 1,
            frame: crate::mission::Frame::GLOBAL,
            command: crate::mission::Command::NAV_LAND,
            current: false,
            autocontinue: true,
            params: [0.0, f32::NAN, 0.0, f32::NAN],
            lat_deg: 1.0,
            lon_deg: 2.0,
            alt_m: 3.0,
        };
        let r = ItemRecord::from(&item);
        let text = serde_json::to_string(&r).unwrap();
        let back: ItemRecord = serde_json::from_str(&text).unwrap();
        assert_eq!(back, r);
        assert_eq!(back.params[1], None);
    }
}
