//! The command line: one file per subcommand, each with its clap arguments and its `run`.
//!
//! Exit status: 0 on success, 1 when the job ran and failed (a transfer that did not verify, a
//! mission that flies too low), 2 for bad input (files, arguments, missions).

mod autopilot_args;
mod bench;
mod check;
mod clear;
mod completions;
mod daemon;
mod demo;
mod download;
mod export;
mod export_terrain;
mod link_args;
mod list_listing;
mod load;
mod man;
mod plan;
mod planner_args;
mod ports;
mod render;
mod replan;
mod sim;
mod terrain_file;
mod upload;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The version `--version` prints: the crate's and the git revision it was built from (`build.rs`).
const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("ANTPLAN_GIT_REV"),
    ")"
);

/// antplan: plans UAV paths over terrain with an improved ant colony algorithm, turns them into
/// MAVLink missions at a safe altitude and uploads them to an autopilot.
#[derive(Debug, Parser)]
#[command(name = "antplan", version = VERSION, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// Log filter when RUST_LOG is unset (error, warn, info, debug, trace).
    #[arg(long, global = true, default_value = "warn")]
    pub log_level: String,
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan a path for a mission file and print a summary (or JSON).
    Plan(plan::PlanArgs),
    /// Run a planner many times (seeds 1..=runs) and print the paper's Tables 2-3 layout.
    Bench(bench::BenchArgs),
    /// Plan a mission and write it for a dry run (QGC WPL 110, QGroundControl .plan, GeoJSON, CSV).
    Export(export::ExportArgs),
    /// Write the mission area's terrain for ArduPilot's SD card (NxxEyyy.DAT terrain files).
    ExportTerrain(export_terrain::ExportTerrainArgs),
    /// Draw a mission (terrain, obstacles, each algorithm's path, waypoints) as PNG or SVG.
    Render(render::RenderArgs),
    /// Check a .waypoints or .plan file's clearance over every leg against a terrain.
    Check(check::CheckArgs),
    /// Upload a mission to a vehicle over MAVLink 2 and verify it by reading it back.
    Upload(upload::UploadArgs),
    /// Re-plan a flying ArduCopter's mission around new no-fly zones, in flight.
    Replan(replan::ReplanArgs),
    /// Download the mission from a vehicle.
    Download(download::DownloadArgs),
    /// Clear the mission on a vehicle.
    Clear(clear::ClearArgs),
    /// List the serial ports (telemetry radios, flight controllers on USB).
    Ports(ports::PortsArgs),
    /// Run the embedded simulated vehicle (an ArduCopter-like MAVLink endpoint).
    Sim(sim::SimArgs),
    /// Run the ground-station daemon: vehicle links, HTTP control API, watch folder.
    Daemon(daemon::DaemonArgs),
    /// Run the whole chain in one process: flying sim, daemon, HTTP submission, flight.
    Demo(demo::DemoArgs),
    /// Print the shell completion script (bash, zsh, fish, powershell, elvish).
    Completions(completions::CompletionsArgs),
    /// Print the manual page (roff), or write one per subcommand with -o DIR.
    Man(man::ManArgs),
}

/// Runs the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Plan(a) => plan::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Export(a) => export::run(a),
        Command::ExportTerrain(a) => export_terrain::run(a),
        Command::Render(a) => render::run(a),
        Command::Check(a) => check::run(a),
        Command::Upload(a) => upload::run(a),
        Command::Replan(a) => replan::run(a),
        Command::Download(a) => download::run(a),
        Command::Clear(a) => clear::run(a),
        Command::Ports(a) => ports::run(a),
        Command::Sim(a) => sim::run(a),
        Command::Daemon(a) => daemon::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Completions(a) => completions::run(a),
        Command::Man(a) => man::run(a),
    }
}

/// An error raised after the input was accepted: the job ran and did not succeed (exit status 1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct JobFailed(pub String);

/// The exit status for an error: 1 when the chain holds a [`JobFailed`], 2 (bad input) otherwise.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    if err.chain().any(|e| e.is::<JobFailed>()) {
        1
    } else {
        2
    }
}

/// The message `antplan` prints for an error: its chain joined by ": ", each part once (a part that
/// the previous one already ends with is left out), with control characters escaped so that input
/// quoted in an error cannot drive the terminal (line breaks are kept).
pub fn error_message(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for part in err.chain().map(|e| e.to_string()) {
        if out.ends_with(&part) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&part);
    }
    out.split('\n')
        .map(antplan::escape::escape_control)
        .collect::<Vec<_>>()
        .join("\n")
}

/// Logs go to stderr through `tracing`, filtered by RUST_LOG or `--log-level`, coloured only when
/// stderr is a terminal (journald and log files get plain text).
pub fn init_tracing(cli: &Cli) {
    use std::io::IsTerminal;
    let ansi = std::io::stderr().is_terminal();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(&cli.log_level));
    if matches!(&cli.command, Command::Daemon(a) if a.wants_json()) {
        let _ = tracing_subscriber::fmt()
            .json()
            .with_env_filter(filter)
            .with_writer(std::io::stderr)
            .try_init();
        return;
    }
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(ansi)
        .with_writer(std::io::stderr)
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {0}")]
    struct Outer(#[source] std::io::Error);

    #[test]
    fn an_error_is_printed_once_and_escaped() {
        let inner = std::io::Error::other("bad \u{1b}[2J byte");
        let e = anyhow::Error::new(Outer(inner)).context("file.yaml");
        assert_eq!(error_message(&e), "file.yaml: outer: bad \\u{1b}[2J byte");
    }
}
