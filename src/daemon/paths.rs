//! The path rule: which files a submitted mission may make the daemon open.
//!
//! A mission's `terrain:` is a configured terrain name, or (when `terrain_files` is on) a relative
//! path resolved against the mission's folder (watch-folder jobs) or `missions_dir`, then
//! canonicalised (`..` and symlinks resolved) and accepted only when it is a regular file inside an
//! allowed root: `missions_dir`, `watch_dir`, or the folder of a configured terrain (the bundled
//! missions say `../terrain/paper-30x30.yaml`). The files a terrain YAML names are held to the same
//! roots. Every refusal says the same thing whether the file exists or not, and quotes no byte of it.

use std::path::{Component, Path, PathBuf};

use super::config::DaemonConfig;

/// The path rule's one refusal: the same words whether the file exists or not, quoting none of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("not a regular file under the missions folder or a configured terrain's folder")]
pub struct Refused;

/// The canonical folders a mission's files may be in.
#[derive(Debug, Clone, Default)]
pub(crate) struct Roots {
    roots: Vec<PathBuf>,
}

impl Roots {
    /// The roots of a configuration (paths resolved). Folders that do not exist are left out.
    pub(crate) fn of(config: &DaemonConfig) -> Roots {
        let folders = config
            .missions_dir
            .iter()
            .chain(config.watch_dir.iter())
            .cloned()
            .chain(
                config
                    .terrains
                    .values()
                    .filter_map(|p| p.parent().map(Path::to_path_buf)),
            );
        let mut roots: Vec<PathBuf> = folders.filter_map(|f| f.canonicalize().ok()).collect();
        roots.sort();
        roots.dedup();
        Roots { roots }
    }

    /// Roots from explicit folders (tests).
    #[cfg(test)]
    pub(crate) fn new(folders: &[&Path]) -> Roots {
        Roots {
            roots: folders
                .iter()
                .filter_map(|f| f.canonicalize().ok())
                .collect(),
        }
    }

    /// The canonical path of `path` when it is a regular file inside a root.
    pub(crate) fn check(&self, path: &Path) -> Result<PathBuf, Refused> {
        let canonical = path.canonicalize().map_err(|_| Refused)?;
        let inside = self.roots.iter().any(|r| canonical.starts_with(r));
        let regular = std::fs::metadata(&canonical).is_ok_and(|m| m.is_file());
        if inside && regular {
            Ok(canonical)
        } else {
            Err(Refused)
        }
    }

    /// Resolves a mission's relative `terrain:` against `bases` in order: the first that gives an
    /// allowed regular file. [`Refused`] for an absolute path, a missing file and a file outside
    /// the roots alike.
    pub(crate) fn resolve(&self, relative: &str, bases: &[&Path]) -> Result<PathBuf, Refused> {
        let rel = Path::new(relative);
        if rel.is_absolute() || rel.components().any(|c| matches!(c, Component::Prefix(_))) {
            return Err(Refused);
        }
        bases
            .iter()
            .find_map(|b| self.check(&b.join(rel)).ok())
            .ok_or(Refused)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_inside_the_roots_even_through_symlinks() {
        let dir = tempfile::tempdir().unwrap();
        let missions = dir.path().join("missions");
        let terrain = dir.path().join("terrain");
        let secret = dir.path().join("secret");
        for d in [&missions, &terrain, &secret] {
            std::fs::create_dir_all(d).unwrap();
        }
        std::fs::write(terrain.join("t.csv"), "1,2\n3,4\n").unwrap();
        std::fs::write(secret.join("s.csv"), "42\n").unwrap();
        std::os::unix::fs::symlink(secret.join("s.csv"), missions.join("link.csv")).unwrap();
        std::os::unix::fs::symlink(&secret, missions.join("dirlink")).unwrap();
        let roots = Roots::new(&[&missions, &terrain]);
        let bases = [missions.as_path()];
        assert_eq!(
            roots.resolve("../terrain/t.csv", &bases),
            Ok(terrain.join("t.csv").canonicalize().unwrap())
        );
        for refused in [
            "../secret/s.csv",
            "../../../../../../etc/passwd",
            "link.csv",
            "dirlink/s.csv",
            "nothing-here.csv",
            "../terrain",
            "/etc/passwd",
        ] {
            assert_eq!(roots.resolve(refused, &bases), Err(Refused), "{refused}");
        }
    }
}
