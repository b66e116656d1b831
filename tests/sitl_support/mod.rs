//! Shared helpers of the SITL tier (`tests/sitl_*.rs`): a real ArduCopter SITL per test, started
//! fresh (new EEPROM in a temp dir, home at the mission's start, free ports) and killed when its
//! guard drops, also on a panic; a ground station's flight (streams, pre-arm wait, arm, AUTO) and
//! the checks of the flown track against our terrain grid.
//!
//! Opt-in, so that the README's `cargo test` stays light: the tests run when `ANTPLAN_SITL_BIN`
//! names an `arducopter` SITL binary (`.ci/run` sets it when `../shared/sitl/arducopter` exists),
//! and are skipped with a message otherwise.

#![allow(dead_code)]

pub mod flight;
pub mod instance;
pub mod mission;
pub mod proxy;
pub mod track;

pub use instance::{Sitl, SitlOptions};

/// The SITL binary to start, from `ANTPLAN_SITL_BIN`; `None` (after printing why `test` is skipped)
/// when it is not set. A set variable that names no file is an error, not a skip.
pub fn sitl_bin_or_skip(test: &str) -> Option<std::path::PathBuf> {
    match std::env::var_os("ANTPLAN_SITL_BIN") {
        None => {
            eprintln!(
                "skipping {test}: set ANTPLAN_SITL_BIN=PATH/arducopter to run the SITL tier \
                 (.ci/run does when ../shared/sitl/arducopter exists)"
            );
            None
        }
        Some(p) => {
            let p = std::path::PathBuf::from(p);
            assert!(
                p.is_file(),
                "ANTPLAN_SITL_BIN={}: no such file",
                p.display()
            );
            Some(p)
        }
    }
}

/// Where the SITL tests write what they record (tracks, logs): `target/tmp/sitl/`.
pub fn out_dir() -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sitl");
    std::fs::create_dir_all(&dir).expect("target/tmp/sitl");
    dir
}

/// The project's root (where `missions/` is).
pub fn root() -> &'static std::path::Path {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
}
