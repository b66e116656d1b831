//! Build script: records the git revision for `antplan --version` as `ANTPLAN_GIT_REV`: the short
//! hash of HEAD, `-dirty` when tracked files differ from it, or `unknown` outside a git checkout
//! (a source tarball) or without git. It never fails the build.

use std::path::{Path, PathBuf};
use std::process::Command;

/// `git ARGS` in the package's folder, its trimmed stdout when it succeeds.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8(out.stdout).ok()?.trim().to_string())
}

/// The files whose change means another revision or another dirty state: HEAD, the branch's ref
/// (loose or packed), and our sources. Not the index: `git status` (here, in the tests, in an
/// editor) rewrites it to refresh its stat cache, and every rewrite would rebuild the crate and
/// every test binary (five minutes of a fresh clone's CI). A worktree's git dir differs from the
/// common one, so both are asked for.
fn watched() -> Vec<PathBuf> {
    let mut out = vec![
        PathBuf::from("src"),
        PathBuf::from("Cargo.toml"),
        PathBuf::from("build.rs"),
    ];
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        out.push(Path::new(&dir).join("HEAD"));
    }
    if let Some(common) = git(&["rev-parse", "--git-common-dir"]) {
        out.push(Path::new(&common).join("packed-refs"));
        if let Some(reference) = git(&["symbolic-ref", "-q", "HEAD"]) {
            out.push(Path::new(&common).join(reference));
        }
    }
    out
}

/// Whether the package's folder is the top of its git checkout: a source tarball unpacked inside
/// another repository must not take that repository's revision.
fn own_checkout() -> bool {
    let (Some(top), Ok(here)) = (
        git(&["rev-parse", "--show-toplevel"]),
        std::env::var("CARGO_MANIFEST_DIR"),
    ) else {
        return false;
    };
    match (std::fs::canonicalize(top), std::fs::canonicalize(here)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn revision() -> String {
    if !own_checkout() {
        return "unknown".to_string();
    }
    let Some(hash) = git(&["rev-parse", "--short", "HEAD"]).filter(|h| !h.is_empty()) else {
        return "unknown".to_string();
    };
    // Untracked files do not change what was built from the revision's files.
    // --no-optional-locks: a status that never rewrites the index.
    match git(&[
        "--no-optional-locks",
        "status",
        "--porcelain",
        "--untracked-files=no",
    ]) {
        Some(s) if s.is_empty() => hash,
        Some(_) => format!("{hash}-dirty"),
        None => hash,
    }
}

fn main() {
    for path in watched() {
        // A path that does not exist (no packed-refs yet) would make cargo rerun every build.
        if path.exists() {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    println!("cargo:rustc-env=ANTPLAN_GIT_REV={}", revision());
}
