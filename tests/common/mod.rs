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

/// Writes a copy of the bundled paper 30×30 mission's terrain, start and goal with `extra` YAML
/// keys into `dir` and exports it to `dir/name.ext`; returns the exported file.
pub fn export_paper_30x30(dir: &Path, name: &str, extra: &str, ext: &str) -> PathBuf {
    let m = dir.join(format!("{name}.yaml"));
    std::fs::write(
        &m,
        format!(
            "terrain: {}\nstart: {{row: 0, col: 0}}\ngoal: {{row: 29, col: 29}}\n{extra}",
            root().join("terrain/paper-30x30.yaml").display()
        ),
    )
    .unwrap();
    let out_file = dir.join(format!("{name}.{ext}"));
    let out = antplan(&[
        "export",
        m.to_str().unwrap(),
        "-o",
        out_file.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    out_file
}
