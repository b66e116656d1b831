//! `antplan download` (being written).
use std::process::ExitCode;
/// Arguments of `antplan download`.
#[derive(Debug, clap::Args)]
pub struct DownloadArgs {}
/// Runs `antplan download`.
pub fn run(_a: DownloadArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("antplan download is not built yet")
}
