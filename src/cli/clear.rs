//! `antplan clear`: clear the mission on a vehicle (MISSION_CLEAR_ALL). ArduPilot keeps its home
//! at seq 0. Exit status 0 on success, 1 when the vehicle refuses or does not answer, 2 for bad
//! input.

use std::process::ExitCode;

use antplan::link::ops;
use antplan::link::Endpoint;
use anyhow::Context;

use super::link_args::{failure, parse_endpoint, runtime, LinkArgs};

/// Clear the mission on a vehicle.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
ArduPilot refuses to clear a mission it is flying (in AUTO): the DENIED answer is reported.

Exit status: 0 cleared, 1 refused or no answer, 2 bad input.")]
pub struct ClearArgs {
    /// Where the vehicle is (udpin:, udpout:, tcpout:, tcpin:HOST:PORT).
    #[arg(long, value_parser = parse_endpoint, value_name = "ENDPOINT")]
    pub to: Endpoint,
    /// MAVLink options.
    #[command(flatten)]
    pub link: LinkArgs,
}

/// Runs `antplan clear`.
pub fn run(args: ClearArgs) -> anyhow::Result<ExitCode> {
    let signing = args.link.signing()?;
    let rt = runtime()?;
    let vehicle = rt.block_on(async {
        let (mut link, vehicle) = args.link.connect(&args.to, signing).await?;
        ops::clear(&mut link, &vehicle, args.link.transfer(), &mut |_, _| {})
            .await
            .map_err(failure)
            .with_context(|| format!("clear on {}", args.to))?;
        anyhow::Ok(vehicle)
    })?;
    println!("cleared the mission on {}", vehicle.describe());
    Ok(ExitCode::SUCCESS)
}
