//! `antplan upload` (being written).
use std::process::ExitCode;
/// Arguments of `antplan upload`.
#[derive(Debug, clap::Args)]
pub struct UploadArgs {}
/// Runs `antplan upload`.
pub fn run(_a: UploadArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("antplan upload is not built yet")
}
