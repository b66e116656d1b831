//! [`TerrainFiles`]: how the terrain loader reaches the files a terrain YAML names, whole or in part,
//! without knowing where they live (the CLI and daemon read them from disk, tests from memory).

use std::io;

/// The files a terrain YAML names, by the path written in it (relative to the YAML).
///
/// Any `FnMut(&str) -> io::Result<Vec<u8>>` is one: it reads whole files, and the ranged reads of a
/// tile set then read a tile whole and keep the part asked for. The disk side
/// ([`crate::files::TerrainDir`]) reads only the bytes asked for.
pub trait TerrainFiles {
    /// The whole file.
    fn read(&mut self, path: &str) -> io::Result<Vec<u8>>;

    /// The file's size in bytes, or `None` when there is no such file.
    fn size(&mut self, path: &str) -> io::Result<Option<u64>> {
        match self.read(path) {
            Ok(bytes) => Ok(Some(bytes.len() as u64)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// `len` bytes from byte `offset`; an error when the file is shorter.
    fn read_range(&mut self, path: &str, offset: u64, len: usize) -> io::Result<Vec<u8>> {
        let bytes = self.read(path)?;
        usize::try_from(offset)
            .ok()
            .and_then(|start| Some(start..start.checked_add(len)?))
            .and_then(|range| bytes.get(range))
            .map(<[u8]>::to_vec)
            .ok_or_else(|| {
                io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    format!(
                        "{len} bytes at {offset} are past the end of the file ({} bytes)",
                        bytes.len()
                    ),
                )
            })
    }
}

impl<F: FnMut(&str) -> io::Result<Vec<u8>>> TerrainFiles for F {
    fn read(&mut self, path: &str) -> io::Result<Vec<u8>> {
        self(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_file(path: &str) -> io::Result<Vec<u8>> {
        match path {
            "a" => Ok(b"0123456789".to_vec()),
            "denied" => Err(io::Error::new(io::ErrorKind::PermissionDenied, "no")),
            _ => Err(io::Error::new(io::ErrorKind::NotFound, "none")),
        }
    }

    #[test]
    fn a_closure_reads_whole_files_sizes_and_ranges() {
        let mut f = one_file;
        assert_eq!(f.size("a").unwrap(), Some(10));
        assert_eq!(f.size("b").unwrap(), None);
        assert!(f.size("denied").is_err(), "only a missing file is None");
        assert_eq!(f.read_range("a", 3, 4).unwrap(), b"3456");
        assert_eq!(f.read_range("a", 6, 4).unwrap(), b"6789");
        let e = f.read_range("a", 7, 4).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::UnexpectedEof);
        assert!(f.read_range("a", u64::MAX, 1).is_err());
    }
}
