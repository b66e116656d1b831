//! The watch folder: a mission file (`.yaml`, `.yml`, `.json`) dropped there is planned and
//! uploaded, like a `POST /missions`; its result goes beside it as `FILE.result.json` (the whole
//! file name: `x.yaml` and `x.json` each have their own).
//!
//! Whole files only: a file is read once its size, modification time, inode and change time have
//! stayed the same for `watch_settle_s` (default 2 s), and taken if it parses; dotfiles, `*.tmp`,
//! `*.part` and `*.result.json` are never taken. The safe way to drop a file is to write it
//! elsewhere in the same filesystem (or as a dotfile / `*.tmp` here) and `rename` it in.
//!
//! Once per content: a file is known by the SHA-256 of its bytes, which its result records
//! (`source.sha256`). A file whose content has a result is done (also across restarts), whatever
//! its mtime; a file with new content is a new job, even moved in with an older mtime. A file
//! that was refused is taken again once it changes. A watched job uploads only while its file
//! still holds the content it was planned from: replaced before its upload, it is cancelled, and
//! its result is left to the newer version.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use sha2::{Digest as _, Sha256};

use super::api::terrain_of;
use super::jobs::{unix_now, JobSource};
use super::runner::{submit, Submission};
use super::Shared;
use crate::mission::MissionFile;

/// How often the folder is listed.
const POLL: Duration = Duration::from_millis(500);
/// The largest mission file the folder takes, bytes (a mission file is a few hundred bytes).
const MAX_MISSION_BYTES: u64 = 1 << 20;

/// `dir/x.yaml.result.json` for `dir/x.yaml`.
pub(crate) fn result_path(file: &Path) -> PathBuf {
    let name = file
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    file.with_file_name(format!("{name}.result.json"))
}

/// Where results were written before each file had its own: `dir/x.result.json` for `x.yaml`.
fn legacy_result_path(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    file.with_file_name(format!("{stem}.result.json"))
}

fn is_candidate(path: &Path) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    let partial = name
        .split('.')
        .any(|part| part.eq_ignore_ascii_case("tmp") || part.eq_ignore_ascii_case("part"));
    if name.starts_with('.') || partial || name.to_ascii_lowercase().ends_with(".result.json") {
        return false;
    }
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("yaml" | "yml" | "json")
    )
}

/// What tells cheaply that a file may have changed: size, mtime, inode and change time (the
/// change time moves on every write and rename and cannot be set back, unlike the mtime).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Stamp {
    len: u64,
    modified: Option<SystemTime>,
    inode: u64,
    changed_ns: i128,
}

impl Stamp {
    /// The stamp of a file's metadata.
    fn of(meta: &std::fs::Metadata) -> Stamp {
        use std::os::unix::fs::MetadataExt;
        Stamp {
            len: meta.len(),
            modified: meta.modified().ok(),
            inode: meta.ino(),
            changed_ns: i128::from(meta.ctime()) * 1_000_000_000 + i128::from(meta.ctime_nsec()),
        }
    }
}

/// A content's identity: the SHA-256 of its bytes.
type Digest = [u8; 32];

fn digest(bytes: &[u8]) -> Digest {
    Sha256::digest(bytes).into()
}

fn hex(d: &Digest) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// What was read of a settled file.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Content {
    /// Its bytes (at most [`MAX_MISSION_BYTES`]).
    Bytes(Vec<u8>),
    /// Why it could not be read (too large, not a regular file, an I/O error).
    Refused(String),
}

/// What [`Settle::decide`] says of a file.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Decision {
    /// Still changing, or not yet unchanged for the settle time.
    Wait,
    /// Its content was taken before (in this run, or its result records it): never again.
    Done,
    /// To take now: its content, and that content's digest (`None` when it could not be read).
    Take(Content, Option<Digest>),
}

/// What the folder's poller remembers between two listings.
#[derive(Debug, Default)]
struct Settle {
    /// Files seen changing: their stamp and since when it has been the same.
    seen: BTreeMap<PathBuf, (Stamp, Instant)>,
    /// Files looked at: the stamp they had then and their content's digest (`None`: refused).
    taken: BTreeMap<PathBuf, (Stamp, Option<Digest>)>,
}

impl Settle {
    /// Whether to take `path` now, the one rule of the folder. `stamp` is its metadata now;
    /// `read` reads it (called only once it has been unchanged for `settle`); `recorded` says
    /// whether its result on disk is for a content (asked only the first time this run sees the
    /// file). The same content is never taken twice, a new content always once.
    fn decide(
        &mut self,
        path: &Path,
        stamp: Stamp,
        now: Instant,
        settle: Duration,
        read: impl FnOnce() -> Content,
        recorded: impl FnOnce(&Digest) -> bool,
    ) -> Decision {
        // Unchanged since it was last read: neither read nor taken again.
        let before = self.taken.get(path).copied();
        if before.map(|(s, _)| s) == Some(stamp) {
            return Decision::Done;
        }
        match self.seen.get(path) {
            Some((s, since)) if *s == stamp && now.duration_since(*since) >= settle => {}
            Some((s, _)) if *s == stamp => return Decision::Wait,
            _ => {
                self.seen.insert(path.to_path_buf(), (stamp, now));
                if !settle.is_zero() {
                    return Decision::Wait;
                }
            }
        }
        self.seen.remove(path);
        let content = read();
        let d = match &content {
            Content::Bytes(b) => Some(digest(b)),
            Content::Refused(_) => None,
        };
        self.taken.insert(path.to_path_buf(), (stamp, d));
        let done = match (d, before) {
            (None, _) => false,
            (Some(d), Some((_, earlier))) => earlier == Some(d),
            (Some(d), None) => recorded(&d),
        };
        if done {
            Decision::Done
        } else {
            Decision::Take(content, d)
        }
    }

    /// Forgets the files that are gone.
    fn retain(&mut self, present: &std::collections::BTreeSet<PathBuf>) {
        self.seen.retain(|p, _| present.contains(p));
        self.taken.retain(|p, _| present.contains(p));
    }
}

/// Reads a settled file: regular files only, size-capped, never blocking.
fn read_content(path: &Path, len: u64) -> Content {
    if len > MAX_MISSION_BYTES {
        return Content::Refused(format!(
            "{len} bytes: a mission file has at most {MAX_MISSION_BYTES}"
        ));
    }
    match crate::files::read_mission(path) {
        Ok(b) if b.len() as u64 > MAX_MISSION_BYTES => Content::Refused(format!(
            "{} bytes: a mission file has at most {MAX_MISSION_BYTES}",
            b.len()
        )),
        Ok(b) => Content::Bytes(b),
        Err(e) => Content::Refused(e.to_string()),
    }
}

/// The digest a result file records for its watched file, if it is a result for `path`.
fn result_digest(result: &Path, path: &Path) -> Option<String> {
    let text = std::fs::read(result).ok()?;
    let v: serde_json::Value = serde_json::from_slice(&text).ok()?;
    let source = &v["source"];
    (source["path"].as_str()? == path.display().to_string().as_str())
        .then(|| source["sha256"].as_str().map(str::to_string))
        .flatten()
}

/// Whether `path`'s results on disk say content `d` was done: its own result records `d`, or
/// (written before results recorded digests) the old `NAME.result.json` is for this file and no
/// older than it.
fn recorded_on_disk(path: &Path, d: &Digest) -> bool {
    if std::fs::symlink_metadata(result_path(path)).is_ok() {
        return result_digest(&result_path(path), path).as_deref() == Some(hex(d).as_str());
    }
    let legacy = legacy_result_path(path);
    let for_this = std::fs::read(&legacy)
        .ok()
        .and_then(|t| serde_json::from_slice::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v["source"]["path"].as_str() == Some(&path.display().to_string()));
    let newer = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    for_this && matches!((newer(&legacy), newer(path)), (Some(r), Some(m)) if r >= m)
}

/// Why a watch-folder job's file no longer holds the content it was taken with (`None`: it
/// does, it is gone, or the job is not a watch-folder job). Blocking (reads the file).
pub(super) fn replaced(source: &JobSource) -> Option<String> {
    let JobSource::Watch {
        path,
        sha256: Some(taken),
    } = source
    else {
        return None;
    };
    let now = match crate::files::read_mission(Path::new(path)) {
        Ok(b) => hex(&digest(&b)),
        Err(e) if e.io_kind() == std::io::ErrorKind::NotFound => return None,
        Err(_) => String::new(),
    };
    (now != *taken).then(|| format!("the watched file {path} was replaced while this job ran"))
}

/// What the watcher keeps between two listings.
#[derive(Debug, Default)]
struct Folder {
    settle: Settle,
    /// The last job taken from each file.
    jobs: BTreeMap<PathBuf, String>,
    /// Why the folder is not being taken from (job records cannot be saved), once logged.
    paused: Option<String>,
}

/// Watches `dir` until the shutdown. Each listing runs on a blocking thread (it reads files).
pub(crate) async fn watch(shared: Arc<Shared>, dir: PathBuf) {
    let settle_for = Duration::from_secs_f64(shared.config.watch_settle_s);
    let folder = Arc::new(std::sync::Mutex::new(Folder::default()));
    tracing::info!(dir = %dir.display(), settle_s = settle_for.as_secs_f64(), "watching for mission files");
    loop {
        tokio::select! {
            () = tokio::time::sleep(POLL) => {}
            () = shared.shutdown.cancelled() => break,
        }
        let (sh, d, f) = (shared.clone(), dir.clone(), folder.clone());
        let listed = tokio::task::spawn_blocking(move || {
            // A panic in an earlier listing leaves what it knew intact.
            let mut f = f.lock().unwrap_or_else(|e| e.into_inner());
            list_once(&sh, &d, &mut f, settle_for);
        });
        if let Err(e) = listed.await {
            tracing::error!(error = %e, "watch folder listing crashed");
        }
    }
}

fn list_once(shared: &Arc<Shared>, dir: &Path, folder: &mut Folder, settle_for: Duration) {
    // As `POST /missions` is refused: a job whose record cannot be saved is not started. The files
    // stay and are taken once the state folder is writable again.
    let problem = shared.jobs.store_problem();
    if problem != folder.paused {
        match &problem {
            Some(p) => {
                tracing::error!(problem = %p, "watch folder paused: no new jobs until job records can be saved")
            }
            None => tracing::info!("watch folder resumed: job records can be saved again"),
        }
        folder.paused = problem;
    }
    if folder.paused.is_some() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut present = std::collections::BTreeSet::new();
    for entry in entries.flatten() {
        let path = entry.path();
        if !is_candidate(&path) {
            continue;
        }
        // Not following symlinks: a link out of the folder is not a mission dropped here.
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if !meta.is_file() {
            continue;
        }
        present.insert(path.clone());
        let stamp = Stamp::of(&meta);
        let decision = folder.settle.decide(
            &path,
            stamp,
            Instant::now(),
            settle_for,
            || read_content(&path, stamp.len),
            |d| recorded_on_disk(&path, d),
        );
        let Decision::Take(content, d) = decision else {
            continue;
        };
        let earlier = folder.jobs.get(&path).cloned();
        let Some(id) = take(shared, &path, content, d) else {
            continue;
        };
        if let Some(old) = earlier.and_then(|o| shared.jobs.get(&o)) {
            if !old.state.is_final() {
                tracing::warn!(file = %path.display(), old_job = %old.id, new_job = %id, "watched file replaced while its job runs: the new content is a new job; the old one uploads nothing more and writes no result");
            }
        }
        folder.jobs.insert(path, id);
    }
    folder.settle.retain(&present);
    folder.jobs.retain(|p, _| present.contains(p));
}

fn watch_source(path: &Path, d: Option<Digest>) -> JobSource {
    JobSource::Watch {
        path: path.display().to_string(),
        sha256: d.as_ref().map(hex),
    }
}

fn fail(path: &Path, d: Option<Digest>, reason: String) {
    tracing::warn!(file = %path.display(), %reason, "watched mission refused");
    let doc = serde_json::json!({
        "source": watch_source(path, d),
        "state": "failed",
        "reason": reason,
        "updated_unix_s": unix_now(),
    });
    let bytes = serde_json::to_vec_pretty(&doc).unwrap_or_default();
    if let Err(e) = crate::files::write_atomic(&result_path(path), &bytes) {
        tracing::error!(file = %path.display(), error = %e, "result not written");
    }
}

/// Takes a settled file: a job (its id), or a refusal written as its result (`None`).
fn take(shared: &Arc<Shared>, path: &Path, content: Content, d: Option<Digest>) -> Option<String> {
    let bytes = match content {
        Content::Bytes(b) => b,
        Content::Refused(why) => {
            fail(path, d, why);
            return None;
        }
    };
    let refuse = |why: String| {
        fail(path, d, why);
        None
    };
    let Ok(text) = String::from_utf8(bytes) else {
        return refuse("the file is not UTF-8 text".into());
    };
    let file = match MissionFile::from_yaml(&text) {
        Ok(f) => f,
        Err(e) => return refuse(format!("mission: {e}")),
    };
    let vehicle = match &file.vehicle {
        Some(v) if shared.vehicles.contains_key(v) => v.clone(),
        Some(v) => return refuse(format!("unknown vehicle `{v}`")),
        None if shared.vehicles.len() == 1 => {
            shared.vehicles.keys().next().cloned().unwrap_or_default()
        }
        None => {
            return refuse(
                "the mission names no `vehicle` and the daemon has several (or none)".into(),
            )
        }
    };
    let terrain = match terrain_of(shared, &file, path.parent()) {
        Ok(t) => t,
        Err(e) => return refuse(e.to_string()),
    };
    let name = file.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "mission".into())
    });
    let record = submit(
        shared,
        Submission {
            file,
            name,
            vehicle,
            terrain,
            source: watch_source(path, d),
            result_path: Some(result_path(path)),
        },
    );
    Some(record.id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_file_has_its_own_result_and_results_are_never_taken() {
        assert_eq!(
            result_path(Path::new("/w/a.yaml")),
            PathBuf::from("/w/a.yaml.result.json")
        );
        assert_ne!(
            result_path(Path::new("/w/x.yaml")),
            result_path(Path::new("/w/x.json"))
        );
        assert!(is_candidate(Path::new("/w/a.yaml")));
        assert!(is_candidate(Path::new("/w/a.json")));
        assert!(!is_candidate(&result_path(Path::new("/w/a.json"))));
        assert!(!is_candidate(Path::new("/w/a.result.json")));
        assert!(!is_candidate(Path::new("/w/.a.yaml.tmp")));
        assert!(!is_candidate(Path::new("/w/.a.yaml")));
        assert!(!is_candidate(Path::new("/w/a.yaml.tmp")));
        assert!(!is_candidate(Path::new("/w/a.yaml.part")));
        assert!(!is_candidate(Path::new("/w/a.tmp.yaml")));
        assert!(!is_candidate(Path::new("/w/a.txt")));
    }

    fn stamp(len: u64, inode: u64, changed_ns: i128) -> Stamp {
        Stamp {
            len,
            modified: None,
            inode,
            changed_ns,
        }
    }

    /// `decide` with `bytes` as the content and nothing recorded on disk.
    fn decide(s: &mut Settle, st: Stamp, at: Instant, settle: Duration, bytes: &[u8]) -> Decision {
        let p = Path::new("/w/a.yaml");
        s.decide(
            p,
            st,
            at,
            settle,
            || Content::Bytes(bytes.to_vec()),
            |_| false,
        )
    }

    fn taken(d: &Decision) -> bool {
        matches!(d, Decision::Take(..))
    }

    #[test]
    fn a_file_is_taken_once_unchanged_for_the_settle_time() {
        let mut s = Settle::default();
        let t0 = Instant::now();
        let settle = Duration::from_secs(2);
        let ms = Duration::from_millis;
        let (half, whole) = (stamp(10, 1, 1), stamp(20, 1, 2));
        assert_eq!(decide(&mut s, half, t0, settle, b"x"), Decision::Wait);
        assert_eq!(
            decide(&mut s, half, t0 + ms(1600), settle, b"x"),
            Decision::Wait
        );
        // The rest arrives 1.6 s later: the clock starts again.
        assert_eq!(
            decide(&mut s, whole, t0 + ms(1600), settle, b"xy"),
            Decision::Wait
        );
        assert_eq!(
            decide(&mut s, whole, t0 + ms(3599), settle, b"xy"),
            Decision::Wait
        );
        assert!(taken(&decide(&mut s, whole, t0 + ms(3600), settle, b"xy")));
        // No settle time: at first sight.
        assert!(taken(&decide(
            &mut Settle::default(),
            whole,
            t0,
            Duration::ZERO,
            b"xy"
        )));
    }

    #[test]
    fn the_same_content_is_never_taken_twice_and_a_new_one_always_is() {
        let mut s = Settle::default();
        let t0 = Instant::now();
        let z = Duration::ZERO;
        assert!(taken(&decide(&mut s, stamp(2, 1, 1), t0, z, b"v1")));
        // Polled again and again: the taken-once guard.
        for i in 0..5 {
            let at = t0 + Duration::from_secs(3 * i);
            assert_eq!(decide(&mut s, stamp(2, 1, 1), at, z, b"v1"), Decision::Done);
        }
        // Touched, or copied over with the same bytes: a new stamp, the same content.
        assert_eq!(decide(&mut s, stamp(2, 1, 9), t0, z, b"v1"), Decision::Done);
        assert_eq!(
            decide(&mut s, stamp(2, 7, 10), t0, z, b"v1"),
            Decision::Done
        );
        // Moved in over it with the same size and an older mtime: new content, a new job.
        let d = decide(&mut s, stamp(2, 8, 11), t0, z, b"v2");
        assert_eq!(
            d,
            Decision::Take(Content::Bytes(b"v2".to_vec()), Some(digest(b"v2")))
        );
        // Back to the first content: new again after v2.
        assert!(taken(&decide(&mut s, stamp(2, 9, 12), t0, z, b"v1")));
    }

    #[test]
    fn a_result_on_disk_for_this_content_makes_it_done_at_first_sight() {
        let p = Path::new("/w/a.yaml");
        let t0 = Instant::now();
        let (z, st) = (Duration::ZERO, stamp(2, 1, 1));
        let v1 = digest(b"v1");
        let read = || Content::Bytes(b"v1".to_vec());
        let mut s = Settle::default();
        assert_eq!(s.decide(p, st, t0, z, read, |d| *d == v1), Decision::Done);
        let mut s = Settle::default();
        let d = s.decide(p, st, t0, z, read, |d| *d != v1);
        assert!(taken(&d));
    }

    #[test]
    fn a_refused_file_is_taken_again_only_once_it_changes() {
        let p = Path::new("/w/a.yaml");
        let t0 = Instant::now();
        let z = Duration::ZERO;
        let big = || Content::Refused("too big".into());
        let mut s = Settle::default();
        assert!(taken(&s.decide(p, stamp(9, 1, 1), t0, z, big, |_| true)));
        assert_eq!(
            s.decide(p, stamp(9, 1, 1), t0, z, big, |_| true),
            Decision::Done
        );
        assert!(taken(&s.decide(p, stamp(9, 1, 2), t0, z, big, |_| true)));
    }

    #[test]
    fn results_on_disk_are_matched_by_digest_and_old_results_by_file_and_mtime() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("m.yaml");
        std::fs::write(&file, "v1").unwrap();
        let (v1, v2) = (digest(b"v1"), digest(b"v2"));
        let result = |p: &Path, d: Option<&Digest>| {
            serde_json::json!({"source": {"kind": "watch", "path": p.display().to_string(), "sha256": d.map(hex)}})
                .to_string()
        };
        assert!(!recorded_on_disk(&file, &v1), "no result");
        std::fs::write(result_path(&file), result(&file, Some(&v1))).unwrap();
        assert!(recorded_on_disk(&file, &v1));
        assert!(!recorded_on_disk(&file, &v2));
        // Another file's result (x.json's, say) says nothing of this one.
        std::fs::write(
            result_path(&file),
            result(Path::new("/elsewhere"), Some(&v1)),
        )
        .unwrap();
        assert!(!recorded_on_disk(&file, &v1));
        // An old-style result: for this file and no older than it.
        std::fs::remove_file(result_path(&file)).unwrap();
        std::fs::write(legacy_result_path(&file), result(&file, None)).unwrap();
        assert!(recorded_on_disk(&file, &v1));
        let later = SystemTime::now() + Duration::from_secs(10);
        std::fs::File::options()
            .write(true)
            .open(&file)
            .unwrap()
            .set_modified(later)
            .unwrap();
        assert!(!recorded_on_disk(&file, &v1), "changed after its result");
    }

    #[test]
    fn a_job_knows_when_its_file_was_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("m.yaml");
        std::fs::write(&file, "v1").unwrap();
        let source = watch_source(&file, Some(digest(b"v1")));
        assert_eq!(replaced(&source), None);
        std::fs::write(&file, "v2").unwrap();
        assert!(replaced(&source).unwrap().contains("was replaced"));
        std::fs::remove_file(&file).unwrap();
        assert_eq!(replaced(&source), None, "gone is not replaced");
        assert_eq!(replaced(&JobSource::Api), None);
    }
}
