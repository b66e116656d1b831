//! `antplan sim` (being written).
use std::process::ExitCode;
/// Arguments of `antplan sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {}
/// Runs `antplan sim`.
pub fn run(_a: SimArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("antplan sim is not built yet")
}
