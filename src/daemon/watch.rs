//! The watch folder: a mission file (`.yaml`, `.yml`, `.json`) dropped there is planned and
//! uploaded, like a `POST /missions`; its result goes beside it as `NAME.result.json`.
//!
//! Whole files only: a file is taken once its size and modification time have stayed the same
//! for `watch_settle_s` (default 2 s) and it parses; dotfiles, `*.tmp` and `*.part` are never
//! read. The safe way to drop a file is to write it elsewhere in the same filesystem (or as a
//! dotfile / `*.tmp` here) and `rename` it in: the name appears with the whole content at once.
//!
//! Once: a file with a result newer than itself is done (also across restarts). A file changed
//! after its result was written is a new job (its result is replaced), and a file that did not
//! parse is taken again once it changes. A file whose job was interrupted by a restart (no
//! result) is taken again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use super::api::terrain_of;
use super::jobs::{unix_now, JobSource};
use super::runner::{submit, Submission};
use super::Shared;
use crate::mission::MissionFile;

/// How often the folder is listed.
pub const POLL: Duration = Duration::from_millis(500);
/// The largest mission file the folder takes, bytes (a mission file is a few hundred bytes).
pub const MAX_MISSION_BYTES: u64 = 1 << 20;

/// `dir/NAME.result.json` for `dir/NAME.yaml`.
pub fn result_path(file: &Path) -> PathBuf {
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

/// A file's size and modification time.
type Stamp = (u64, Option<SystemTime>);

/// Whether the file with `modified` time already has a result at least as new.
fn has_result(path: &Path, modified: Option<SystemTime>) -> bool {
    let result = std::fs::metadata(result_path(path)).and_then(|m| m.modified());
    match (result, modified) {
        (Ok(r), Some(m)) => r >= m,
        (Ok(_), None) => true,
        (Err(_), _) => false,
    }
}

/// Whether the file at `stamp` is to be taken now. A result's mtime tells what an earlier run
/// finished; for a file taken in this run the stamp it was taken at decides, since a fix written in
/// the same clock tick as the result has no newer mtime than the result.
fn due(settle: &mut Settle, path: &Path, stamp: Stamp, now: Instant, settle_for: Duration) -> bool {
    let done_before = !settle.was_taken(path) && has_result(path, stamp.1);
    !done_before && settle.ready(path, stamp, now, settle_for)
}

/// What the folder's poller remembers between two listings.
#[derive(Debug, Default)]
pub struct Settle {
    /// Files seen changing: their stamp and since when it has been the same.
    seen: BTreeMap<PathBuf, (Stamp, Instant)>,
    /// Files taken, at the stamp they had (taken again only once it changes).
    taken: BTreeMap<PathBuf, Stamp>,
}

impl Settle {
    /// Looks at one file (`stamp` now, at `now`): whether it has settled and is to be taken.
    pub fn ready(&mut self, path: &Path, stamp: Stamp, now: Instant, settle: Duration) -> bool {
        if self.taken.get(path) == Some(&stamp) {
            return false;
        }
        match self.seen.get(path) {
            Some((s, since)) if *s == stamp => now.duration_since(*since) >= settle,
            _ => {
                self.seen.insert(path.to_path_buf(), (stamp, now));
                settle.is_zero()
            }
        }
    }

    /// Whether this run has taken `path` (at any stamp).
    pub fn was_taken(&self, path: &Path) -> bool {
        self.taken.contains_key(path)
    }

    /// Marks a file taken at `stamp`.
    pub fn take(&mut self, path: &Path, stamp: Stamp) {
        self.seen.remove(path);
        self.taken.insert(path.to_path_buf(), stamp);
    }

    /// Forgets the files that are gone.
    pub fn retain(&mut self, present: &std::collections::BTreeSet<PathBuf>) {
        self.seen.retain(|p, _| present.contains(p));
        self.taken.retain(|p, _| present.contains(p));
    }
}

/// Watches `dir` until the shutdown.
pub async fn watch(shared: Arc<Shared>, dir: PathBuf) {
    let settle_for = Duration::from_secs_f64(shared.config.watch_settle_s);
    let mut settle = Settle::default();
    tracing::info!(dir = %dir.display(), settle_s = settle_for.as_secs_f64(), "watching for mission files");
    loop {
        tokio::select! {
            () = tokio::time::sleep(POLL) => {}
            () = shared.shutdown.cancelled() => break,
        }
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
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
            let stamp = (meta.len(), meta.modified().ok());
            if !due(&mut settle, &path, stamp, Instant::now(), settle_for) {
                continue;
            }
            settle.take(&path, stamp);
            take(&shared, &path, stamp);
        }
        settle.retain(&present);
    }
}

fn fail(path: &Path, reason: String) {
    tracing::warn!(file = %path.display(), %reason, "watched mission refused");
    let doc = serde_json::json!({
        "source": { "kind": "watch", "path": path.display().to_string() },
        "state": "failed",
        "reason": reason,
        "updated_unix_s": unix_now(),
    });
    let bytes = serde_json::to_vec_pretty(&doc).unwrap_or_default();
    if let Err(e) = super::jobs::write_atomic(&result_path(path), &bytes) {
        tracing::error!(file = %path.display(), error = %e, "result not written");
    }
}

fn take(shared: &Arc<Shared>, path: &Path, stamp: Stamp) {
    if stamp.0 > MAX_MISSION_BYTES {
        return fail(
            path,
            format!(
                "{} bytes: a mission file has at most {MAX_MISSION_BYTES}",
                stamp.0
            ),
        );
    }
    // Regular files only, size-capped, never blocking (the same reader as the CLI's).
    let text = match crate::files::read_mission(path).map(String::from_utf8) {
        Ok(Ok(t)) => t,
        Ok(Err(_)) => return fail(path, "the file is not UTF-8 text".into()),
        Err(e) => return fail(path, e.to_string()),
    };
    let file = match MissionFile::from_yaml(&text) {
        Ok(f) => f,
        Err(e) => return fail(path, format!("mission: {e}")),
    };
    let vehicle = match &file.vehicle {
        Some(v) if shared.vehicles.contains_key(v) => v.clone(),
        Some(v) => return fail(path, format!("unknown vehicle `{v}`")),
        None if shared.vehicles.len() == 1 => {
            shared.vehicles.keys().next().cloned().unwrap_or_default()
        }
        None => {
            return fail(
                path,
                "the mission names no `vehicle` and the daemon has several (or none)".into(),
            )
        }
    };
    let terrain = match terrain_of(shared, &file, path.parent()) {
        Ok(t) => t,
        Err(e) => return fail(path, e),
    };
    let name = file.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "mission".into())
    });
    submit(
        shared,
        Submission {
            file,
            name,
            vehicle,
            terrain,
            source: JobSource::Watch {
                path: path.display().to_string(),
            },
            result_path: Some(result_path(path)),
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn result_files_are_named_after_the_mission_and_never_taken() {
        assert_eq!(
            result_path(Path::new("/w/a.yaml")),
            PathBuf::from("/w/a.result.json")
        );
        assert!(is_candidate(Path::new("/w/a.yaml")));
        assert!(is_candidate(Path::new("/w/a.json")));
        assert!(!is_candidate(Path::new("/w/a.result.json")));
        assert!(!is_candidate(Path::new("/w/.a.yaml.tmp")));
        assert!(!is_candidate(Path::new("/w/.a.yaml")));
        assert!(!is_candidate(Path::new("/w/a.yaml.tmp")));
        assert!(!is_candidate(Path::new("/w/a.yaml.part")));
        assert!(!is_candidate(Path::new("/w/a.tmp.yaml")));
        assert!(!is_candidate(Path::new("/w/a.txt")));
    }

    #[test]
    fn a_file_is_ready_once_unchanged_for_the_settle_time_and_again_once_it_changes() {
        let mut s = Settle::default();
        let p = Path::new("/w/a.yaml");
        let t0 = Instant::now();
        let settle = Duration::from_secs(2);
        let ms = Duration::from_millis;
        let half = (10, None);
        let whole = (20, None);
        assert!(!s.ready(p, half, t0, settle));
        assert!(!s.ready(p, half, t0 + ms(1600), settle));
        // The rest arrives 1.6 s later: the clock starts again.
        assert!(!s.ready(p, whole, t0 + ms(1600), settle));
        assert!(!s.ready(p, whole, t0 + ms(3000), settle));
        assert!(s.ready(p, whole, t0 + ms(3600), settle));
        s.take(p, whole);
        assert!(!s.ready(p, whole, t0 + ms(9000), settle), "taken once");
        // Changed after it was taken: a new job once it settles.
        let changed = (21, None);
        assert!(!s.ready(p, changed, t0 + ms(9000), settle));
        assert!(s.ready(p, changed, t0 + ms(11000), settle));
        // No settle time: at first sight.
        assert!(Settle::default().ready(p, whole, t0, Duration::ZERO));
    }

    #[test]
    fn a_file_fixed_in_the_same_clock_tick_as_its_result_is_taken_again() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("m.yaml");
        std::fs::write(&file, "start: nowhere\n").unwrap();
        let stamp_of = |p: &Path| {
            let m = std::fs::metadata(p).unwrap();
            (m.len(), m.modified().ok())
        };
        let mut settle = Settle::default();
        let t0 = Instant::now();
        assert!(due(&mut settle, &file, stamp_of(&file), t0, Duration::ZERO));
        settle.take(&file, stamp_of(&file));
        // Its (failed) result, then the fix, both with the same mtime.
        std::fs::write(result_path(&file), "{}").unwrap();
        std::fs::write(&file, "terrain: t\nstart: {row: 0, col: 0}\n").unwrap();
        let tick = std::fs::metadata(result_path(&file))
            .unwrap()
            .modified()
            .unwrap();
        std::fs::File::options()
            .write(true)
            .open(&file)
            .unwrap()
            .set_modified(tick)
            .unwrap();
        assert!(has_result(&file, Some(tick)), "the mtimes tie");
        assert!(due(&mut settle, &file, stamp_of(&file), t0, Duration::ZERO));
        // A new run (nothing taken yet) trusts the result for an unchanged file.
        let mut fresh = Settle::default();
        assert!(!due(&mut fresh, &file, stamp_of(&file), t0, Duration::ZERO));
    }
}
