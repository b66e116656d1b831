//! `antplan check` (being written).
use std::process::ExitCode;
/// Arguments of `antplan check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {}
/// Runs `antplan check`.
pub fn run(_a: CheckArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("antplan check is not built yet")
}
