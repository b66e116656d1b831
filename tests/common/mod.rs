//! Helpers shared by the integration tests that run the `antplan` binary and read what it
//! printed. The link and daemon tests have their own (`link_support`, `daemon_support`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root: the bundled missions and terrains are relative to it.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `antplan args` in `dir` to its end.
pub fn antplan_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_antplan"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Runs `antplan args` in the repository root to its end.
pub fn antplan(args: &[&str]) -> Output {
    antplan_in(&root(), args)
}

/// What a run printed on standard error.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}
