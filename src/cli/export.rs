//! `antplan export` (being written).
use std::process::ExitCode;
/// Arguments of `antplan export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {}
/// Runs `antplan export`.
pub fn run(_a: ExportArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("antplan export is not built yet")
}
