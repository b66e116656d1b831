//! `antplan clear`: clear the mission on a vehicle (MISSION_CLEAR_ALL), or with `--list` its
//! fence, its rally points, or all three. ArduPilot keeps its home at seq 0. Exit status 0 on success, 1 when the vehicle refuses or does not answer, 2 for bad
//! input.

use std::process::ExitCode;

use antplan::link::ops;
use antplan::link::{Endpoint, MissionList};
use anyhow::Context;

use super::link_args::{failure, parse_endpoint, runtime, LinkArgs};

/// Clear the mission (or the fence, the rally points, or all) on a vehicle.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
ArduPilot refuses to clear a mission it is flying (in AUTO): the DENIED answer is reported. \
--list all clears the mission, the fence and the rally points, in that order, and stops at the \
first one the vehicle refuses.

Exit status: 0 cleared, 1 refused or no answer, 2 bad input.")]
pub struct ClearArgs {
    /// Where the vehicle is (udpin:, udpout:, tcpout:, tcpin:HOST:PORT; serial:PATH:BAUD[:rtscts]).
    #[arg(long, value_parser = parse_endpoint, value_name = "ENDPOINT")]
    pub to: Endpoint,
    /// Which list: mission, fence, rally or all.
    #[arg(long, default_value = "mission", value_parser = parse_lists, value_name = "LIST")]
    pub list: Lists,
    /// MAVLink options.
    #[command(flatten)]
    pub link: LinkArgs,
}

/// The lists `--list` names: one, or all three.
#[derive(Debug, Clone)]
pub struct Lists(Vec<MissionList>);

fn parse_lists(s: &str) -> anyhow::Result<Lists> {
    if s.eq_ignore_ascii_case("all") {
        return Ok(Lists(MissionList::ALL.to_vec()));
    }
    s.parse()
        .map(|l| Lists(vec![l]))
        .map_err(|e: antplan::link::list::UnknownList| anyhow::anyhow!("{e} (or all)"))
}

/// Runs `antplan clear`.
pub fn run(args: ClearArgs) -> anyhow::Result<ExitCode> {
    let signing = args.link.signing()?;
    let rt = runtime()?;
    rt.block_on(async {
        let (mut link, vehicle) = args.link.connect(&args.to, signing).await?;
        for &list in &args.list.0 {
            ops::clear_list(
                &mut link,
                &vehicle,
                list,
                args.link.transfer(),
                &mut |_, _| {},
            )
            .await
            .map_err(failure)
            .with_context(|| format!("{list} clear on {}", args.to))?;
            let what = match list {
                MissionList::Mission => "the mission",
                MissionList::Fence => "the fence",
                MissionList::Rally => "the rally points",
            };
            println!("cleared {what} on {}", vehicle.describe());
        }
        anyhow::Ok(())
    })?;
    Ok(ExitCode::SUCCESS)
}
