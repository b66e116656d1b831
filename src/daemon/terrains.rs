//! The terrain grids the configuration names: loaded once at start, shared by every job
//! (`Arc<Grid>`), and reloaded when a file's modification time changes.
//!
//! A reload that fails keeps the previous grid (and logs why): a half-written file must not take a
//! terrain away from the jobs that use it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};
use std::time::SystemTime;

use super::error::{DaemonError, TerrainFileError};
use super::paths::Roots;
use crate::terrain::window::LatLonBox;
use crate::terrain::{self, Grid};

/// Reads a terrain file (YAML or DEM), resolving the files a YAML names against its folder; every
/// file through [`crate::files::read_terrain`] (regular files only, with a size limit).
pub(crate) fn load_terrain_file(path: &Path) -> Result<Grid, TerrainFileError> {
    load(path, None, None)
}

/// [`load_terrain_file`] for a submitted mission's terrain: the file and the files a YAML names
/// must pass the path rule (see [`super::paths`]); one that does not is refused without reading it.
/// A tile set without a `crop` is read for the mission's `area` ([`crate::mission::area`]).
pub(crate) fn load_within(
    path: &Path,
    roots: &Roots,
    area: Option<&LatLonBox>,
) -> Result<Grid, TerrainFileError> {
    let allowed = roots
        .check(path)
        .map_err(|refused| TerrainFileError::Refused {
            file: path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
            refused,
        })?;
    load(&allowed, Some(roots), area)
}

fn load(
    path: &Path,
    roots: Option<&Roots>,
    area: Option<&LatLonBox>,
) -> Result<Grid, TerrainFileError> {
    let bytes = crate::files::read_terrain(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut fetch = crate::files::TerrainDir::with_rule(dir, |joined| match roots {
        None => Ok(joined.to_path_buf()),
        Some(r) => r
            .check(joined)
            .map_err(|refused| std::io::Error::new(std::io::ErrorKind::PermissionDenied, refused)),
    });
    let name = path.display().to_string();
    terrain::load_for_area(&name, &bytes, &mut fetch, area)
        .map(|(grid, _)| grid)
        .map_err(TerrainFileError::Load)
}

fn mtime(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

#[derive(Debug)]
struct Entry {
    path: PathBuf,
    grid: Arc<Grid>,
    mtime: Option<SystemTime>,
    generation: u64,
}

/// The named terrain grids.
#[derive(Debug, Default)]
pub(crate) struct Terrains {
    entries: RwLock<BTreeMap<String, Entry>>,
}

/// A terrain as `GET /health` lists it.
#[derive(Debug, Clone, serde::Serialize)]
pub(crate) struct TerrainInfo {
    /// Its name.
    pub(crate) name: String,
    /// Its file.
    pub(crate) path: String,
    /// Rows × columns.
    pub(crate) rows: usize,
    /// Columns.
    pub(crate) cols: usize,
    /// Loads so far (1 = never reloaded).
    pub(crate) generation: u64,
}

impl Terrains {
    /// Loads every terrain; the first that fails stops the start.
    pub(crate) fn load_all(files: &BTreeMap<String, PathBuf>) -> Result<Terrains, DaemonError> {
        let mut entries = BTreeMap::new();
        for (name, path) in files {
            let grid = load_terrain_file(path).map_err(|error| DaemonError::Terrain {
                name: name.clone(),
                path: path.clone(),
                error: Box::new(error),
            })?;
            tracing::info!(terrain = %name, rows = grid.rows(), cols = grid.cols(), "terrain loaded");
            entries.insert(
                name.clone(),
                Entry {
                    path: path.clone(),
                    grid: Arc::new(grid),
                    mtime: mtime(path),
                    generation: 1,
                },
            );
        }
        Ok(Terrains {
            entries: RwLock::new(entries),
        })
    }

    /// The grid named `name`.
    pub(crate) fn get(&self, name: &str) -> Option<Arc<Grid>> {
        self.entries
            .read()
            .ok()
            .and_then(|e| e.get(name).map(|x| x.grid.clone()))
    }

    /// What is loaded.
    pub(crate) fn list(&self) -> Vec<TerrainInfo> {
        let Ok(e) = self.entries.read() else {
            return Vec::new();
        };
        e.iter()
            .map(|(name, x)| TerrainInfo {
                name: name.clone(),
                path: x.path.display().to_string(),
                rows: x.grid.rows(),
                cols: x.grid.cols(),
                generation: x.generation,
            })
            .collect()
    }

    /// Reloads every terrain whose file changed; returns the names reloaded. Blocking (file I/O
    /// and parsing): run it off the async workers.
    pub(crate) fn reload_changed(&self) -> Vec<String> {
        let changed: Vec<(String, PathBuf, Option<SystemTime>)> = match self.entries.read() {
            Ok(e) => e
                .iter()
                .filter_map(|(name, x)| {
                    let now = mtime(&x.path);
                    (now.is_some() && now != x.mtime).then(|| (name.clone(), x.path.clone(), now))
                })
                .collect(),
            Err(_) => return Vec::new(),
        };
        let mut reloaded = Vec::new();
        for (name, path, stamp) in changed {
            match load_terrain_file(&path) {
                Ok(grid) => {
                    if let Ok(mut e) = self.entries.write() {
                        if let Some(x) = e.get_mut(&name) {
                            x.grid = Arc::new(grid);
                            x.mtime = stamp;
                            x.generation += 1;
                            tracing::info!(terrain = %name, path = %path.display(), generation = x.generation, "terrain reloaded");
                        }
                    }
                    reloaded.push(name);
                }
                Err(message) => {
                    // Remember the stamp so a broken file is reported once, not every second.
                    if let Ok(mut e) = self.entries.write() {
                        if let Some(x) = e.get_mut(&name) {
                            x.mtime = stamp;
                        }
                    }
                    tracing::warn!(terrain = %name, error = %message, "terrain changed but did not load; keeping the previous grid");
                }
            }
        }
        reloaded
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_grid(path: &Path, height: f64) {
        let row = vec![format!("{height}"); 4].join(",");
        let csv = vec![row; 3].join("\n");
        std::fs::write(path, csv).unwrap();
    }

    #[test]
    fn a_changed_file_is_reloaded_and_a_broken_one_keeps_the_old_grid() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        write_grid(&path, 100.0);
        let files = BTreeMap::from([("t".to_string(), path.clone())]);
        let t = Terrains::load_all(&files).unwrap();
        assert_eq!(t.get("t").unwrap().rows(), 3);
        assert!(t.reload_changed().is_empty(), "nothing changed yet");
        // Make sure the modification time moves even on coarse-grained filesystems.
        let later = SystemTime::now() + std::time::Duration::from_secs(5);
        std::fs::write(&path, "1,2\n3,4\n5,6\n7,8\n").unwrap();
        std::fs::File::options()
            .write(true)
            .open(&path)
            .unwrap()
            .set_modified(later)
            .unwrap();
        assert_eq!(t.reload_changed(), ["t"]);
        assert_eq!(t.get("t").unwrap().rows(), 4);
        assert_eq!(t.list()[0].generation, 2);
        std::fs::write(&path, "not,a\ngrid").unwrap();
        std::fs::File::options()
            .write(true)
            .open(&path)
            .unwrap()
            .set_modified(later + std::time::Duration::from_secs(5))
            .unwrap();
        assert!(t.reload_changed().is_empty());
        assert_eq!(t.get("t").unwrap().rows(), 4, "the previous grid is kept");
    }

    #[test]
    fn the_path_rule_refuses_in_its_one_text_without_reading_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let (inside, outside) = (dir.path().join("in"), dir.path().join("out"));
        std::fs::create_dir_all(&inside).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        write_grid(&inside.join("t.csv"), 100.0);
        write_grid(&outside.join("t.csv"), 31337.0);
        let roots = Roots::new(&[&inside]);
        assert_eq!(
            load_within(&inside.join("t.csv"), &roots, None)
                .unwrap()
                .rows(),
            3
        );
        for refused in [outside.join("t.csv"), inside.join("missing.csv")] {
            let e = load_within(&refused, &roots, None).unwrap_err();
            assert!(
                matches!(
                    e,
                    TerrainFileError::Refused {
                        refused: super::super::paths::Refused,
                        ..
                    }
                ),
                "{e}"
            );
            let name = refused.file_name().unwrap().to_string_lossy().into_owned();
            assert_eq!(
                e.to_string(),
                format!("{name}: {}", super::super::paths::Refused)
            );
        }
    }

    #[test]
    fn a_missing_terrain_stops_the_start() {
        let files = BTreeMap::from([("x".to_string(), PathBuf::from("/nonexistent/x.yaml"))]);
        let err = Terrains::load_all(&files).unwrap_err().to_string();
        assert!(err.contains("terrain `x`"), "{err}");
    }
}
