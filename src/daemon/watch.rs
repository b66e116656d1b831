//! The watch folder: a mission file (`.yaml`, `.yml`, `.json`) dropped there is planned and
//! uploaded once, like a `POST /missions`; its result goes beside it as `NAME.result.json`.
//!
//! A file is taken once its size and modification time stay the same over one poll (so a file
//! still being written is not read half-way), and only when it has no result yet: a file whose
//! job was interrupted by a restart is taken again.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use super::api::terrain_of;
use super::jobs::{unix_now, JobSource};
use super::runner::{submit, Submission};
use super::Shared;
use crate::mission::MissionFile;

/// How often the folder is listed.
pub const POLL: Duration = Duration::from_millis(500);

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
    if name.starts_with('.') || name.ends_with(".result.json") {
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

/// Watches `dir` until the shutdown.
pub async fn watch(shared: Arc<Shared>, dir: PathBuf) {
    let mut seen: BTreeMap<PathBuf, (u64, Option<SystemTime>)> = BTreeMap::new();
    let mut taken: BTreeSet<PathBuf> = BTreeSet::new();
    tracing::info!(dir = %dir.display(), "watching for mission files");
    loop {
        tokio::select! {
            () = tokio::time::sleep(POLL) => {}
            () = shared.shutdown.cancelled() => break,
        }
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut present = BTreeSet::new();
        for entry in entries.flatten() {
            let path = entry.path();
            if !is_candidate(&path) || taken.contains(&path) || result_path(&path).exists() {
                continue;
            }
            let Ok(meta) = entry.metadata() else { continue };
            if !meta.is_file() {
                continue;
            }
            present.insert(path.clone());
            let stamp = (meta.len(), meta.modified().ok());
            if seen.get(&path) != Some(&stamp) {
                seen.insert(path, stamp);
                continue;
            }
            taken.insert(path.clone());
            take(&shared, &path);
        }
        seen.retain(|p, _| present.contains(p));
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

fn take(shared: &Arc<Shared>, path: &Path) {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => return fail(path, format!("cannot read: {e}")),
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
        assert!(!is_candidate(Path::new("/w/a.txt")));
    }
}
