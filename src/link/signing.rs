//! MAVLink 2 message signing keys: a 32-byte secret read from a key file or derived from a
//! passphrase, and the `mavlink` crate configuration built from it.
//!
//! The secret never leaves this module in printable form: [`SigningKey`]'s `Debug` shows only a
//! short fingerprint, and no error message quotes the file's content.

use std::fmt;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// A MAVLink 2 signing secret (32 bytes).
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey([u8; 32]);

/// Why a key file could not be used. Never contains the key material.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The file could not be read.
    #[error("signing key file {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file holds no passphrase (empty, or only a newline).
    #[error("signing key file {}: empty (expected 32 raw bytes or a passphrase)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The passphrase is not UTF-8 text (and the file is not exactly 32 bytes).
    #[error("signing key file {}: not 32 raw bytes and not a UTF-8 passphrase", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
    },
}

impl SigningKey {
    /// A key from its 32 secret bytes.
    #[cfg(test)]
    fn from_bytes(bytes: [u8; 32]) -> SigningKey {
        SigningKey(bytes)
    }

    /// The key for a passphrase: SHA-256 of its UTF-8 bytes, as MAVProxy's `signing setup` and
    /// Mission Planner derive it.
    pub fn from_passphrase(passphrase: &str) -> SigningKey {
        SigningKey(Sha256::digest(passphrase.as_bytes()).into())
    }

    /// Interprets the content of a key file: exactly 32 bytes are the raw secret (as written by
    /// `head -c 32 /dev/urandom > key`); anything else is a passphrase, with one trailing newline
    /// (`\n` or `\r\n`) removed, hashed with SHA-256. `path` only labels errors.
    fn from_file_content(content: &[u8], path: &Path) -> Result<SigningKey, KeyError> {
        if let Ok(raw) = <[u8; 32]>::try_from(content) {
            return Ok(SigningKey(raw));
        }
        let text = std::str::from_utf8(content).map_err(|_| KeyError::NotText {
            path: path.to_path_buf(),
        })?;
        let text = text
            .strip_suffix("\r\n")
            .or_else(|| text.strip_suffix('\n'))
            .unwrap_or(text);
        if text.is_empty() {
            return Err(KeyError::Empty {
                path: path.to_path_buf(),
            });
        }
        Ok(SigningKey::from_passphrase(text))
    }

    /// Reads a key file (see `SigningKey::from_file_content`).
    pub fn load(path: &Path) -> Result<SigningKey, KeyError> {
        let content = std::fs::read(path).map_err(|source| KeyError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        SigningKey::from_file_content(&content, path)
    }

    /// A short fingerprint (first 4 bytes of SHA-256 of the key, hex) that is safe to log and lets
    /// two people check that they hold the same key without revealing it.
    fn fingerprint(&self) -> String {
        let digest = Sha256::digest(self.0);
        digest[..4].iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The `mavlink` crate's configuration: sign everything we send on `link_id`, and accept only
    /// correctly signed messages (unsigned ones are dropped, as a signed vehicle does).
    pub(crate) fn config(&self, link_id: u8) -> mavlink::SigningConfig {
        mavlink::SigningConfig::new(self.0, link_id, true, false)
    }
}

impl fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SigningKey(fingerprint {})", self.fingerprint())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_keys_and_passphrases() {
        let p = Path::new("k");
        let raw = [7u8; 32];
        assert_eq!(
            SigningKey::from_file_content(&raw, p).unwrap(),
            SigningKey::from_bytes(raw)
        );
        let a = SigningKey::from_file_content(b"correct horse\n", p).unwrap();
        let b = SigningKey::from_file_content(b"correct horse\r\n", p).unwrap();
        let c = SigningKey::from_passphrase("correct horse");
        assert_eq!(a, c);
        assert_eq!(b, c);
        // SHA-256("abc"), the FIPS 180-2 test vector.
        let abc = SigningKey::from_passphrase("abc");
        assert_eq!(abc.0[..4], [0xba, 0x78, 0x16, 0xbf]);
        assert!(SigningKey::from_file_content(b"\n", p).is_err());
        assert!(SigningKey::from_file_content(&[0xff, 0xfe], p).is_err());
    }

    #[test]
    fn debug_never_shows_the_secret() {
        let k = SigningKey::from_passphrase("hunter2");
        let shown = format!("{k:?}");
        assert!(shown.contains("fingerprint"));
        let hex: String = k.0.iter().map(|b| format!("{b:02x}")).collect();
        assert!(!shown.contains(&hex[..8]));
        assert!(!shown.contains("hunter2"));
    }
}
