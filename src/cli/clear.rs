//! `antplan clear` (being written).
use std::process::ExitCode;
/// Arguments of `antplan clear`.
#[derive(Debug, clap::Args)]
pub struct ClearArgs {}
/// Runs `antplan clear`.
pub fn run(_a: ClearArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("antplan clear is not built yet")
}
