//! Files at the edge: input read from regular files only, never more than a size limit; output
//! written whole or not at all ([`write_atomic`]).
//!
//! Every file the CLI reads (mission files, terrains and the files a terrain YAML names, WPL and
//! `.plan` files) and the daemon's terrain loader go through [`read_limited`]. A FIFO, a device
//! (`/dev/zero`), a socket or a folder is refused before a byte is read, so nothing blocks forever or
//! grows without bound; a regular file larger than its limit is refused too.
//!
//! The file is opened with `O_NONBLOCK` (so that a path swapped for a FIFO after the check still
//! cannot block the open) and checked again through the opened handle.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Most bytes of a terrain file (a DEM, a heights CSV, a terrain YAML or a mask it names): 1 GiB.
const TERRAIN_MAX_BYTES: u64 = 1 << 30;
/// Most bytes of a mission file (`.yaml`), a QGC WPL `.waypoints` or a QGroundControl `.plan`:
/// 8 MiB (a WPL of MAVLink's 65 535 items is about 5 MiB).
pub const MISSION_MAX_BYTES: u64 = 8 << 20;

/// Why a file was not read.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not a regular file: a FIFO, a device, a socket or a folder.
    #[error("{}: is {kind}, not a regular file", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is, e.g. "a FIFO (named pipe)".
        kind: &'static str,
    },
    /// Larger than the limit for its kind.
    #[error("{}: larger than the {limit_bytes}-byte limit for {what}", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, bytes.
        limit_bytes: u64,
        /// What kind of file, e.g. "a mission file".
        what: &'static str,
    },
}

impl FileError {
    /// The I/O error kind behind this error ([`std::io::ErrorKind::InvalidInput`] for a file that is
    /// not regular or too large).
    pub(crate) fn io_kind(&self) -> std::io::ErrorKind {
        match self {
            FileError::Io { source, .. } => source.kind(),
            _ => std::io::ErrorKind::InvalidInput,
        }
    }
}

fn kind_of(ft: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a folder"
    } else {
        "not a file"
    }
}

/// Opens the regular file `path` for reading, refusing anything else and anything over
/// `limit_bytes` (checked before the open, which must not wait on a FIFO, and again through the
/// handle, in case the path was replaced in between).
fn open_regular(
    path: &Path,
    limit_bytes: u64,
    what: &'static str,
) -> Result<std::fs::File, FileError> {
    let io = |source| FileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let regular = |meta: &std::fs::Metadata| -> Result<(), FileError> {
        if !meta.file_type().is_file() {
            return Err(FileError::NotRegular {
                path: path.to_path_buf(),
                kind: kind_of(&meta.file_type()),
            });
        }
        if meta.len() > limit_bytes {
            return Err(FileError::TooLarge {
                path: path.to_path_buf(),
                limit_bytes,
                what,
            });
        }
        Ok(())
    };
    regular(&std::fs::metadata(path).map_err(io)?)?;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(io)?;
    regular(&file.metadata().map_err(io)?)?;
    Ok(file)
}

/// Reads the regular file `path` whole, refusing anything else and anything over `limit_bytes`
/// (`what` names the kind of file in the error, e.g. "a mission file").
pub fn read_limited(
    path: &Path,
    limit_bytes: u64,
    what: &'static str,
) -> Result<Vec<u8>, FileError> {
    let io = |source| FileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = open_regular(path, limit_bytes, what)?;
    let mut bytes = Vec::new();
    // One byte more than the limit tells a file that grew past it while we read.
    file.take(limit_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > limit_bytes {
        return Err(FileError::TooLarge {
            path: path.to_path_buf(),
            limit_bytes,
            what,
        });
    }
    Ok(bytes)
}

/// [`read_limited`] for a terrain file (DEM, heights CSV, terrain YAML), up to `TERRAIN_MAX_BYTES`.
pub fn read_terrain(path: &Path) -> Result<Vec<u8>, FileError> {
    read_limited(path, TERRAIN_MAX_BYTES, "a terrain file")
}

/// [`read_limited`] for a mission, WPL or `.plan` file, up to [`MISSION_MAX_BYTES`].
pub fn read_mission(path: &Path) -> Result<Vec<u8>, FileError> {
    read_limited(path, MISSION_MAX_BYTES, "a mission file")
}

/// The files a terrain YAML in `dir` names (relative to `dir`), for [`crate::terrain::load`]: each
/// through [`read_terrain`]'s checks (regular files, `TERRAIN_MAX_BYTES`), and a tile set's tiles
/// read only in the parts asked for. A path `rule` (the daemon's allowed roots) may refuse a path
/// before it is touched.
pub struct TerrainDir<'a> {
    dir: &'a Path,
    rule: Box<PathRule<'a>>,
}

/// A path rule of [`TerrainDir::with_rule`]: the path to read for a joined path, or why not.
type PathRule<'a> = dyn FnMut(&Path) -> std::io::Result<PathBuf> + 'a;

impl<'a> TerrainDir<'a> {
    /// Every file under `dir`, as named.
    pub fn new(dir: &'a Path) -> Self {
        Self::with_rule(dir, |p| Ok(p.to_path_buf()))
    }

    /// Files under `dir` that `rule` allows: it gets the joined path and returns the path to read
    /// (or an error, given to the loader as the file's I/O error).
    pub(crate) fn with_rule(
        dir: &'a Path,
        rule: impl FnMut(&Path) -> std::io::Result<PathBuf> + 'a,
    ) -> Self {
        Self {
            dir,
            rule: Box::new(rule),
        }
    }

    fn path(&mut self, rel: &str) -> std::io::Result<PathBuf> {
        (self.rule)(&self.dir.join(rel))
    }
}

fn as_io(e: FileError) -> std::io::Error {
    std::io::Error::new(e.io_kind(), e.to_string())
}

impl crate::terrain::TerrainFiles for TerrainDir<'_> {
    fn read(&mut self, rel: &str) -> std::io::Result<Vec<u8>> {
        read_terrain(&self.path(rel)?).map_err(as_io)
    }

    fn size(&mut self, rel: &str) -> std::io::Result<Option<u64>> {
        let path = self.path(rel)?;
        match std::fs::metadata(&path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e),
            Ok(_) => open_regular(&path, TERRAIN_MAX_BYTES, "a terrain file")
                .and_then(|f| {
                    f.metadata().map_err(|source| FileError::Io {
                        path: path.clone(),
                        source,
                    })
                })
                .map(|m| Some(m.len()))
                .map_err(as_io),
        }
    }

    fn read_range(&mut self, rel: &str, offset: u64, len: usize) -> std::io::Result<Vec<u8>> {
        use std::io::{Seek, SeekFrom};
        let path = self.path(rel)?;
        let mut file = open_regular(&path, TERRAIN_MAX_BYTES, "a terrain file").map_err(as_io)?;
        let size = file.metadata()?.len();
        if offset.checked_add(len as u64).is_none_or(|end| end > size) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                format!("{len} bytes at {offset} are past the end of the file ({size} bytes)"),
            ));
        }
        // Bounded by the file's size, itself under the limit.
        let mut bytes = vec![0; len];
        file.seek(SeekFrom::Start(offset))?;
        file.read_exact(&mut bytes)?;
        Ok(bytes)
    }
}

/// Writes `bytes` to `path` whole or not at all: a temporary file beside it (named for this
/// process and write, so concurrent writers never share one), fsync, rename over `path`, fsync of
/// the folder (so the rename itself survives a power cut). On failure the temporary file is
/// removed and `path` keeps what it held.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let Some(name) = path.file_name() else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a file name",
        ));
    };
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.{}-{n}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_whole_and_a_failed_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.waypoints");
        std::fs::write(&path, b"old").unwrap();
        write_atomic(&path, b"new contents").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new contents");
        // A folder in the way of the rename: the write fails, the folder stays, nothing is left.
        let blocked = dir.path().join("sub");
        std::fs::create_dir(&blocked).unwrap();
        std::fs::write(blocked.join("x"), b"x").unwrap();
        assert!(write_atomic(&blocked, b"never").is_err());
        assert!(blocked.is_dir());
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names.len(), 2, "no temporary file left: {names:?}");
        assert!(write_atomic(&dir.path().join("missing/out"), b"x").is_err());
    }

    #[test]
    fn reads_a_regular_file_and_refuses_one_over_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, b"12345").unwrap();
        assert_eq!(read_limited(&p, 5, "a test file").unwrap(), b"12345");
        let e = read_limited(&p, 4, "a test file").unwrap_err().to_string();
        assert!(
            e.contains("larger than the 4-byte limit for a test file"),
            "{e}"
        );
    }

    #[test]
    fn refuses_a_folder_a_device_and_a_fifo_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_terrain(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is a folder, not a regular file"), "{e}");
        let e = read_terrain(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a character device"), "{e}");
        let fifo = dir.path().join("pipe");
        let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only creates a file system node.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_mission(&fifo).unwrap_err().to_string();
        assert!(
            e.contains("is a FIFO (named pipe), not a regular file"),
            "{e}"
        );
    }

    #[test]
    fn a_terrain_dir_sizes_reads_ranges_and_keeps_its_rule() {
        use crate::terrain::TerrainFiles;
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("t.hgt"), b"0123456789").unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let mut files = TerrainDir::new(dir.path());
        assert_eq!(files.size("t.hgt").unwrap(), Some(10));
        assert_eq!(files.size("none.hgt").unwrap(), None);
        assert!(files.size("sub").is_err(), "a folder is not a missing file");
        assert_eq!(files.read_range("t.hgt", 2, 3).unwrap(), b"234");
        let e = files.read_range("t.hgt", 8, 3).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::UnexpectedEof);
        assert!(files.read_range("t.hgt", u64::MAX, 2).is_err());
        let mut ruled = TerrainDir::with_rule(dir.path(), |p| {
            Err(std::io::Error::new(
                std::io::ErrorKind::PermissionDenied,
                format!("{} is outside", p.display()),
            ))
        });
        let e = ruled.size("t.hgt").unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::PermissionDenied);
        assert!(ruled.read_range("t.hgt", 0, 1).is_err());
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let e = read_mission(Path::new("/nonexistent/m.yaml")).unwrap_err();
        assert_eq!(e.io_kind(), std::io::ErrorKind::NotFound);
        assert!(
            e.to_string()
                .starts_with("/nonexistent/m.yaml: cannot read"),
            "{e}"
        );
    }
}
