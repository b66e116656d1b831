//! `antplan download`: read the mission from a vehicle and write it as QGC WPL 110 (to a file or
//! to stdout), or, with `--list fence|rally`, the geofence or the rally points as a listing or
//! JSON. Exit status 0 on success, 1 when the transfer fails, 2 for bad input.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use antplan::escape::escape_control;
use antplan::link::download::Downloaded;
use antplan::link::home_row::{request_home_position, HomePosition, HomeRowSource};
use antplan::link::ops::{self, items_from_vehicle, strips_home, HomeItem};
use antplan::link::{Endpoint, MissionList, Vehicle};
use antplan::mission::export::write_wpl;
use antplan::mission::MissionItem;
use anyhow::{bail, Context};
use serde::Serialize;

use super::link_args::{failure, parse_endpoint, parse_home_item, runtime, Bar, LinkArgs};
use super::JobFailed;

/// Download the mission (or the fence, or the rally points) from a vehicle.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The mission is written as QGC WPL 110 (seq 0 = home, frames 0/3/10 for the _INT frames 5/6/11 a \
vehicle reads back), to -o FILE or to stdout. A vehicle without a home item (PX4) gets a home row \
at seq 0 made from its HOME_POSITION (asked for, 2 s at most), else from the first item with a \
position (said on stderr), so that the file has the usual layout and uploads back unchanged.

--list fence or --list rally reads that list instead (MAV_MISSION_TYPE_FENCE, _RALLY): a \
listing on stdout, or JSON to -o FILE.json. They are shown as the vehicle stores them (ArduPilot: \
fence items in frame 0 at altitude 0, rally altitudes in whole metres).

Exit status: 0 downloaded, 1 the transfer failed, 2 bad input.")]
pub struct DownloadArgs {
    /// Where the vehicle is (udpin:, udpout:, tcpout:, tcpin:HOST:PORT; serial:PATH:BAUD[:rtscts]).
    #[arg(long, value_parser = parse_endpoint, value_name = "ENDPOINT")]
    pub from: Endpoint,
    /// Which list: mission, fence or rally.
    #[arg(long, default_value = "mission", value_parser = parse_list, value_name = "LIST")]
    pub list: MissionList,
    /// Write the mission here (.waypoints; .json for a fence or rally list) instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Print a JSON summary on stdout (the mission then needs -o).
    #[arg(long)]
    pub json: bool,
    /// Whether the vehicle keeps a home item at seq 0: auto (ArduPilot does, PX4 does not),
    /// send (it does), strip (it does not).
    #[arg(long, default_value = "auto", value_parser = parse_home_item, value_name = "WHEN")]
    pub home_item: HomeItem,
    /// MAVLink options.
    #[command(flatten)]
    pub link: LinkArgs,
}

fn parse_list(s: &str) -> Result<MissionList, antplan::link::list::UnknownList> {
    s.parse()
}

/// How long a download waits for the HOME_POSITION it asked for (PX4 answers within milliseconds).
const HOME_POSITION_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

#[derive(Serialize)]
struct DownloadJson {
    endpoint: String,
    vehicle: String,
    list: MissionList,
    items: usize,
    retries: u32,
    /// Where seq 0 came from, for a vehicle without a home item (PX4).
    #[serde(skip_serializing_if = "Option::is_none")]
    home_row: Option<String>,
    output: Option<String>,
    seconds: f64,
}

/// The output file's extension must say what it will hold.
fn check_output_name(args: &DownloadArgs) -> anyhow::Result<()> {
    if let Some(out) = &args.output {
        let ext = out
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        if args.list != MissionList::Mission {
            if ext.as_deref() != Some("json") {
                bail!(
                    "{}: a {} list is written as JSON; name the file .json",
                    out.display(),
                    args.list
                );
            }
        } else if !matches!(
            ext.as_deref(),
            Some("waypoints" | "txt" | "wpl" | "mission")
        ) {
            bail!(
                "{}: downloads are written as QGC WPL 110; name the file .waypoints",
                out.display()
            );
        }
    }
    if args.json && args.output.is_none() {
        bail!("--json prints a summary on stdout: give -o FILE for the mission itself");
    }
    Ok(())
}

/// Connects and downloads the list; for a mission from a vehicle without a home item, also its
/// HOME_POSITION (for the file's home row).
async fn fetch(args: &DownloadArgs) -> anyhow::Result<(Vehicle, Downloaded, Option<HomePosition>)> {
    let signing = args.link.signing()?;
    let (mut link, vehicle) = args.link.connect(&args.from, signing).await?;
    eprintln!(
        "vehicle: {} on {}",
        escape_control(&vehicle.describe()),
        args.from
    );
    let mut bar = Bar::new();
    let result = ops::download_list(
        &mut link,
        &vehicle,
        args.list,
        args.link.transfer(),
        &mut |phase, p| bar.update(phase, p),
    )
    .await;
    bar.finish();
    let downloaded = result
        .map_err(failure)
        .with_context(|| format!("{} download from {}", args.list, args.from))?;
    let home = if args.list == MissionList::Mission && strips_home(&vehicle, args.home_item) {
        request_home_position(&mut link, &vehicle, HOME_POSITION_WAIT)
            .await
            .map_err(failure)
            .with_context(|| format!("HOME_POSITION from {}", args.from))?
    } else {
        None
    };
    Ok((vehicle, downloaded, home))
}

/// Says on stderr what the file cannot show: legacy float items, commands outside the dialect.
fn warn_about(downloaded: &Downloaded) {
    if downloaded.legacy_items > 0 {
        eprintln!(
            "warning: {} items came as legacy MISSION_ITEM (float coordinates, about 1 m precision)",
            downloaded.legacy_items
        );
    }
    for item in &downloaded.items {
        if !antplan::link::convert::command_in_dialect(item.command) {
            eprintln!(
                "warning: item {} holds command {}, which the MAVLink dialect does not define (kept as a number)",
                item.seq, item.command.0
            );
        }
    }
}

/// What is written: the items, their text, and where the home row came from when the vehicle
/// has no home item.
struct Written {
    items: Vec<MissionItem>,
    text: Vec<u8>,
    home_row: Option<String>,
}

fn render(
    args: &DownloadArgs,
    downloaded: Downloaded,
    vehicle: &Vehicle,
    home: Option<HomePosition>,
) -> anyhow::Result<Written> {
    if args.list != MissionList::Mission {
        let text = match &args.output {
            Some(_) => super::list_listing::to_json(args.list, &downloaded.items)? + "\n",
            None => super::list_listing::listing(args.list, &downloaded.items),
        };
        return Ok(Written {
            items: downloaded.items,
            text: text.into_bytes(),
            home_row: None,
        });
    }
    // A home row on a full list would make it one item too long for a file.
    let (items, source) = items_from_vehicle(downloaded.items, vehicle, args.home_item, home)
        .map_err(|e| JobFailed(format!("{} download from {}: {e}", args.list, args.from)))?;
    let mut text = Vec::new();
    write_wpl(&mut text, &items)?;
    Ok(Written {
        items,
        text,
        home_row: (source != HomeRowSource::Vehicle).then(|| source.describe()),
    })
}

/// Runs `antplan download`.
pub fn run(args: DownloadArgs) -> anyhow::Result<ExitCode> {
    check_output_name(&args)?;
    let started = std::time::Instant::now();
    let (vehicle, downloaded, home) = runtime()?.block_on(fetch(&args))?;
    let retries = downloaded.retries;
    warn_about(&downloaded);
    let written = render(&args, downloaded, &vehicle, home)?;
    match &args.output {
        Some(path) => std::fs::write(path, &written.text)
            .with_context(|| format!("{}: cannot write", path.display()))?,
        None => std::io::stdout()
            .write_all(&written.text)
            .context("cannot write to stdout")?,
    }
    if args.json {
        let doc = DownloadJson {
            endpoint: args.from.to_string(),
            vehicle: vehicle.describe(),
            list: args.list,
            items: written.items.len(),
            retries,
            home_row: written.home_row,
            output: args.output.as_ref().map(|p| p.display().to_string()),
            seconds: started.elapsed().as_secs_f64(),
        };
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        let what = match args.list {
            MissionList::Mission => String::new(),
            list => format!("{list} "),
        };
        if let Some(from) = &written.home_row {
            eprintln!("home row (seq 0): {from}");
        }
        eprintln!(
            "downloaded {} {what}items ({} retries){}",
            written.items.len(),
            retries,
            args.output
                .as_ref()
                .map(|p| format!(" to {}", escape_control(&p.display().to_string())))
                .unwrap_or_default()
        );
    }
    Ok(ExitCode::SUCCESS)
}
