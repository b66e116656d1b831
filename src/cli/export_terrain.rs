//! `antplan export-terrain`: plan a mission and write the terrain ArduPilot reads from its SD card
//! (`NxxEyyy.DAT`, [`antplan::terrain::dat`]) for the mission's area, from the mission's own
//! terrain; then read the files back and check every point against the grid.

use std::borrow::Cow;
use std::path::PathBuf;
use std::process::ExitCode;

use antplan::escape::escape_control;
use antplan::geo::LatLon;
use antplan::mission::fence::FenceShape;
use antplan::terrain::dat::{self, AreaBlocks, POINTS_EAST, POINTS_NORTH};
use antplan::terrain::window::LatLonBox;
use antplan::terrain::Grid;
use anyhow::{bail, Context};

use super::export::write_atomically;
use super::load::{load_mission, LoadedMission};
use super::plan::plan_and_build;
use super::planner_args::PlannerArgs;
use super::terrain_file::load_terrain_for;
use super::JobFailed;

/// Write the mission area's terrain for ArduPilot's SD card (AP_Terrain's NxxEyyy.DAT files).
#[derive(Debug, clap::Args)]
#[command(after_help = "\
DIR is the folder ArduPilot reads its terrain from: APM/TERRAIN on a flight controller's SD card, \
terrain/ in the folder SITL runs in. A file per whole degree (N46E008.DAT), replaced whole (never left \
half-written); blocks of 28 x 32 points at --spacing-m, which must be the vehicle's TERRAIN_SPACING \
(blocks of another spacing are ignored). The area is the box around the planned waypoints, the start, \
the goal and the fence, plus --margin-m. A point's height is the terrain cell's under it, rounded to \
the metre. A block not wholly on the terrain grid is left out, never filled in: the vehicle asks a \
ground station for it. The files are read back and every point checked against the grid. A tile-set terrain is read again for \
the blocks, within the tiles the mission's own area uses.

Examples:
  antplan export-terrain missions/alps-valley.yaml -o /media/sdcard/APM/TERRAIN
  antplan export-terrain missions/alps-valley.yaml -o sitl/terrain --spacing-m 30")]
pub struct ExportTerrainArgs {
    /// The mission file (missions/*.yaml).
    pub mission: PathBuf,
    /// The terrain folder to write the .DAT files into (created if missing).
    #[arg(long, short = 'o', value_name = "DIR")]
    pub output: PathBuf,
    /// Metres between points: the vehicle's TERRAIN_SPACING (ArduPilot's default 100). At least
    /// the terrain's cell size.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u16).range(1..))]
    pub spacing_m: u16,
    /// Metres around the mission's box [default: 0.7 x 32 x spacing, 2240 m at 100 m: the blocks
    /// around itself a vehicle asks for while a ground station is linked].
    #[arg(long, value_name = "M")]
    pub margin_m: Option<f64>,
    #[command(flatten)]
    pub planner: PlannerArgs,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// The widest margin accepted, metres: beyond it the area is another mission's.
const MAX_MARGIN_M: f64 = 50_000.0;

/// The margin to use: the given one (0 ..= [`MAX_MARGIN_M`]) or 0.7 of a block's width, the
/// offset at which ArduPilot's `send_request` looks for the blocks around the vehicle.
fn margin_m(given: Option<f64>, spacing_m: u16) -> anyhow::Result<f64> {
    match given {
        Some(m) if (0.0..=MAX_MARGIN_M).contains(&m) => Ok(m),
        Some(m) => bail!("--margin-m {m}: give 0 ..= {MAX_MARGIN_M} m"),
        None => Ok(0.7 * POINTS_EAST as f64 * f64::from(spacing_m)),
    }
}

/// Refuses a spacing finer than the grid's cells: its points would repeat cells, a resolution the
/// terrain does not have. Returns the cell size (east-west, north-south metres).
fn check_spacing(m: &LoadedMission, spacing_m: u16) -> anyhow::Result<(f64, f64)> {
    let Some((ew, ns)) = m.prepared.grid.cell_size_m() else {
        bail!(
            "{}: the terrain has no georeference, so it has no latitudes and longitudes for ArduPilot",
            m.path.display()
        );
    };
    let cell = ew.max(ns);
    if f64::from(spacing_m) < cell {
        bail!(
            "--spacing-m {spacing_m}: the terrain's cells are {ew:.1} x {ns:.1} m, so points {spacing_m} m apart \
             would repeat cells; give --spacing-m {} or more (and the vehicle the same TERRAIN_SPACING)",
            cell.ceil()
        );
    }
    Ok((ew, ns))
}

/// The positions the mission's area is the box of: every item with a position (home, take-off,
/// waypoints, landing), start, goal, fence zones (a circle's box), return point and rally points.
fn mission_area(m: &LoadedMission, items: &[antplan::mission::MissionItem]) -> Option<LatLonBox> {
    let grid = &m.prepared.grid;
    let mut points: Vec<LatLon> = items
        .iter()
        .filter(|i| (i.lat_e7(), i.lon_e7()) != (0, 0))
        .map(|i| LatLon {
            lat_deg: i.lat_deg,
            lon_deg: i.lon_deg,
        })
        .collect();
    points.extend(grid.cell_centre(m.prepared.start));
    points.extend(grid.cell_centre(m.prepared.goal));
    let mut circles = Vec::new();
    if let Some(f) = &m.prepared.fence {
        for z in &f.zones {
            match &z.shape {
                FenceShape::Polygon { vertices } => points.extend(vertices.iter().copied()),
                FenceShape::Circle { center, radius_m } => {
                    circles.push(LatLonBox::around([*center])?.grown(*radius_m));
                }
            }
        }
        points.extend(f.return_point);
        points.extend(f.rally.iter().map(|r| r.position));
    }
    let area = LatLonBox::around(points)?;
    Some(circles.into_iter().fold(area, LatLonBox::union))
}

/// The terrain the blocks are sampled from: the mission's grid, or for a tile set (read for the
/// mission's own area) the set read again for `area` and the blocks that meet it, within the
/// whole-degree tiles the mission's area was read from, so that the blocks around the mission lie
/// wholly on it.
fn terrain_for_blocks<'a>(
    m: &'a LoadedMission,
    area: &LatLonBox,
    spacing_m: u16,
) -> anyhow::Result<Cow<'a, Grid>> {
    if m.tiles_read == 0 {
        return Ok(Cow::Borrowed(&m.prepared.grid));
    }
    let block_m = (POINTS_EAST as f64).hypot(POINTS_NORTH as f64) * f64::from(spacing_m);
    let wide = area.grown(block_m);
    // Within the whole-degree tiles the mission's own area was read from (the set has them; a
    // block beyond them is left out, as off any other terrain).
    let grid = &m.prepared.grid;
    let Some(g) = grid.georef() else {
        bail!("{}: the terrain has no georeference", m.path.display());
    };
    let nw = g.to_latlon(0.0, 0.0);
    let se = g.to_latlon(grid.rows() as f64, grid.cols() as f64);
    const INSET_DEG: f64 = 1e-3;
    let hull = (
        (se.lat_deg + INSET_DEG).floor(),
        (nw.lat_deg - INSET_DEG).ceil(),
        (nw.lon_deg + INSET_DEG).floor(),
        (se.lon_deg - INSET_DEG).ceil(),
    );
    let path = m
        .path
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join(&m.file.terrain);
    let grid = load_terrain_for(
        &path,
        Some(&LatLonBox {
            north_lat_deg: wide.north_lat_deg.min(hull.1),
            south_lat_deg: wide.south_lat_deg.max(hull.0),
            west_lon_deg: wide.west_lon_deg.max(hull.2),
            east_lon_deg: wide.east_lon_deg.min(hull.3),
        }),
    )
    .with_context(|| format!("{}: terrain `{}`", m.path.display(), m.file.terrain))?;
    Ok(Cow::Owned(grid))
}

/// Reads every written file back and checks each block's points against the grid; returns the
/// points checked.
fn read_back(grid: &Grid, blocks: &AreaBlocks, paths: &[PathBuf]) -> anyhow::Result<usize> {
    let mut points = 0;
    for (path, written) in paths.iter().zip(blocks.files.values()) {
        let bytes =
            std::fs::read(path).with_context(|| format!("{}: cannot read back", path.display()))?;
        let back =
            dat::read_file(&bytes).with_context(|| format!("{}: reading back", path.display()))?;
        if back.len() != written.len() {
            return Err(JobFailed(format!(
                "{}: {} blocks read back of the {} written",
                path.display(),
                back.len(),
                written.len()
            ))
            .into());
        }
        for block in &back {
            if let Some((x, y, got, want)) = dat::mismatches(grid, block).first() {
                return Err(JobFailed(format!(
                    "{}: block ({}, {}) point ({x}, {y}) holds {got} m, the terrain grid {want:?}",
                    path.display(),
                    block.id.grid_idx_x,
                    block.id.grid_idx_y
                ))
                .into());
            }
            points += POINTS_NORTH * POINTS_EAST;
        }
    }
    Ok(points)
}

/// Runs `antplan export-terrain`.
pub fn run(args: ExportTerrainArgs) -> anyhow::Result<ExitCode> {
    let margin = margin_m(args.margin_m, args.spacing_m)?;
    let m = load_mission(&args.mission)?;
    check_spacing(&m, args.spacing_m)?;
    let (_, built) = plan_and_build(&m, args.planner)?;
    let Some(core) = mission_area(&m, &built.items) else {
        bail!("{}: the mission has no positions", args.mission.display());
    };
    let area = core.grown(margin);
    let grid = terrain_for_blocks(&m, &area, args.spacing_m)?;
    let blocks = dat::blocks_for_area(&grid, &area, args.spacing_m)
        .with_context(|| args.mission.display().to_string())?;
    if blocks.written() == 0 {
        bail!(
            "{}: none of the {} blocks of 28 x 32 points at {} m around the mission ({area}) lies wholly on the \
             terrain grid: nothing written (a wider terrain, a smaller --margin-m or a finer --spacing-m)",
            args.mission.display(),
            blocks.left_out.len(),
            args.spacing_m
        );
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create the folder", args.output.display()))?;
    let mut paths = Vec::new();
    let mut lines = Vec::new();
    for ((lat, lon), file_blocks) in &blocks.files {
        let mut bytes = Vec::new();
        dat::write_file(file_blocks, &mut bytes).context("formatting the terrain file")?;
        let path = args.output.join(dat::file_name(*lat, *lon));
        write_atomically(&path, &bytes)?;
        lines.push(format!(
            "  {}: {} blocks, {} bytes",
            dat::file_name(*lat, *lon),
            file_blocks.len(),
            bytes.len()
        ));
        paths.push(path);
    }
    let points = read_back(&grid, &blocks, &paths)?;
    if args.quiet {
        return Ok(ExitCode::SUCCESS);
    }
    let mut out = vec![format!(
        "{}: area {core} plus {margin:.0} m: {area}",
        m.name
    )];
    out.extend(lines);
    out.push(format!(
        "{} blocks of 28 x 32 points at {} m; {} left out (not wholly on the terrain grid: the vehicle \
         asks a ground station for them)",
        blocks.written(),
        args.spacing_m,
        blocks.left_out.len()
    ));
    out.push(format!(
        "read back: {points} points, each the height of the terrain cell under it"
    ));
    let uncovered: Vec<String> = built
        .items
        .iter()
        .filter(|i| (i.lat_e7(), i.lon_e7()) != (0, 0))
        .filter(|i| {
            !blocks.covers(
                LatLon {
                    lat_deg: i.lat_deg,
                    lon_deg: i.lon_deg,
                },
                args.spacing_m,
            )
        })
        .map(|i| i.seq.to_string())
        .collect();
    if !uncovered.is_empty() {
        out.push(format!(
            "warning: no block on the card under mission items {} (the terrain grid does not cover their blocks)",
            uncovered.join(", ")
        ));
    }
    let n = paths.len();
    out.push(format!(
        "wrote {n} file{} to {}",
        if n == 1 { "" } else { "s" },
        args.output.display()
    ));
    for line in out {
        println!("{}", escape_control(&line));
    }
    Ok(ExitCode::SUCCESS)
}
