//! `antplan render`: a picture of a mission (terrain, obstacles, each algorithm's path, numbered
//! waypoints), and the convergence charts that `antplan bench --plot` writes.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use antplan::escape::escape_control;
use antplan::planner::trials::TrialSummary;
use antplan::planner::Algorithm;
use antplan::render::{
    convergence_svg, encode, map_svg, profile_svg, ElevationProfile, ImageFormat, MapScene, Metric,
    PathLayer, Size, TrackLayer, WaypointMark,
};
use anyhow::{bail, Context};

use super::export::write_atomically;
use super::load::load_mission;
use super::plan::{build_mission, plan_mission};
use super::planner_args::PlannerArgs;

/// Draw a mission: shaded terrain with an elevation colour bar and a distance scale bar, obstacles,
/// start (S) and goal (G), each algorithm's path with its length and turns, and the waypoints of
/// the mission built from the first algorithm's path, numbered with their mission item seq.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  antplan render missions/paper-30x30.yaml -o paper.png --algorithms improved,baseline,astar
  antplan render missions/alps-valley.yaml -o alps.svg --width 1200 --height 1000
  antplan render missions/alps-valley.yaml --profile -o alps-profile.png")]
pub struct RenderArgs {
    /// The mission file (missions/*.yaml).
    pub mission: PathBuf,
    /// The picture to write; its extension (.png or .svg) chooses the format.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Comma-separated algorithms to draw (refined, improved, baseline, astar), each planned with the
    /// mission's planner block; the mission's waypoints come from the first. Default: the mission's
    /// algorithm, then astar.
    #[arg(long, value_delimiter = ',')]
    pub algorithms: Vec<Algorithm>,
    /// Picture width, pixels (240..=8192).
    #[arg(long, default_value_t = 800)]
    pub width: u32,
    /// Picture height, pixels (200..=8192). Default 760, 440 with --profile.
    #[arg(long)]
    pub height: Option<u32>,
    /// Draw the elevation profile instead of the map: distance along the path against metres AMSL,
    /// the terrain under the path and the highest within half a cell, the band [floor, top], the
    /// altitude flown and the waypoints (of the first algorithm's mission).
    #[arg(long, conflicts_with = "track")]
    pub profile: bool,
    /// Draw a flown track over the plan: a GeoJSON LineString (a FeatureCollection's first
    /// feature, a Feature or a bare geometry) of [lon, lat, alt] points, as the SITL flight tests
    /// write them.
    #[arg(long, value_name = "GEOJSON")]
    pub track: Option<PathBuf>,
    /// The track's legend text.
    #[arg(long, value_name = "TEXT", default_value = "flown", requires = "track")]
    pub track_label: String,
}

/// Reads a GeoJSON LineString's positions as (lat, lon) degrees.
fn read_track(path: &Path) -> anyhow::Result<Vec<antplan::geo::LatLon>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the track", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let geometry = match doc["type"].as_str() {
        Some("FeatureCollection") => &doc["features"][0]["geometry"],
        Some("Feature") => &doc["geometry"],
        _ => &doc,
    };
    if geometry["type"] != "LineString" {
        bail!("{}: no GeoJSON LineString", path.display());
    }
    let coords = geometry["coordinates"]
        .as_array()
        .with_context(|| format!("{}: a LineString without coordinates", path.display()))?;
    coords
        .iter()
        .enumerate()
        .map(|(i, c)| match (c[0].as_f64(), c[1].as_f64()) {
            (Some(lon_deg), Some(lat_deg)) => Ok(antplan::geo::LatLon { lat_deg, lon_deg }),
            _ => bail!("{}: position {i} is not [lon, lat, ...]", path.display()),
        })
        .collect()
}

/// The format an output path names by its extension.
fn format_of(path: &Path) -> anyhow::Result<ImageFormat> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    match ImageFormat::from_extension(ext) {
        Some(f) => Ok(f),
        None => bail!(
            "{}: unknown picture format `{ext}`: use a .png or .svg file name",
            path.display()
        ),
    }
}

/// Encodes `svg` as `format` and writes it to `output` whole, saying so on standard error.
fn write_picture(output: &Path, svg: &str, size: Size, format: ImageFormat) -> anyhow::Result<()> {
    let bytes = encode(svg, size, format)?;
    write_atomically(output, &bytes)?;
    eprintln!(
        "wrote {} ({}x{} px, {} bytes)",
        escape_control(&output.display().to_string()),
        size.width_px,
        size.height_px,
        bytes.len()
    );
    Ok(())
}

/// Runs `antplan render`.
pub fn run(args: RenderArgs) -> anyhow::Result<ExitCode> {
    let format = format_of(&args.output)?;
    let height = args.height.unwrap_or(if args.profile { 440 } else { 760 });
    let size = Size::new(args.width, height)?;
    let m = load_mission(&args.mission)?;
    if args.profile {
        let a = args
            .algorithms
            .first()
            .copied()
            .unwrap_or(m.file.planner.algorithm);
        let r = plan_mission(&m, PlannerArgs::algorithm(a))
            .with_context(|| format!("planning with {}", a.name()))?;
        let built = build_mission(&m, &r)?;
        let p = ElevationProfile::of(&m.grid, &built, m.file.max_altitude_m);
        let svg =
            profile_svg(&m.name, &p, size).with_context(|| args.mission.display().to_string())?;
        write_picture(&args.output, &svg, size, format)?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut algorithms = if args.algorithms.is_empty() {
        vec![m.file.planner.algorithm, Algorithm::Astar]
    } else {
        args.algorithms.clone()
    };
    let mut seen = Vec::new();
    algorithms.retain(|a| {
        let new = !seen.contains(a);
        seen.push(*a);
        new
    });
    let mut paths = Vec::with_capacity(algorithms.len());
    let mut first_plan = None;
    for a in &algorithms {
        let r = plan_mission(&m, PlannerArgs::algorithm(*a))
            .with_context(|| format!("planning with {}", a.name()))?;
        paths.push(PathLayer::from_plan(&r));
        first_plan.get_or_insert(r);
    }
    let first = first_plan.context("no algorithm to draw")?;
    let built = build_mission(&m, &first)
        .with_context(|| format!("building the mission from the {} path", first.algorithm))?;
    let track = match &args.track {
        None => None,
        Some(path) => {
            let georef = m
                .grid
                .georef()
                .with_context(|| format!("--track: {} has no georeference", m.grid.name()))?;
            Some(TrackLayer {
                label: args.track_label.clone(),
                points: read_track(path)?
                    .into_iter()
                    .map(|p| georef.to_cell_coords(p))
                    .collect(),
            })
        }
    };
    let scene = MapScene {
        title: format!("{} (waypoints: {})", m.name, first.algorithm.name()),
        grid: &m.grid,
        start: m.start,
        goal: m.goal,
        paths,
        waypoints: built
            .waypoints
            .iter()
            .map(|w| WaypointMark {
                seq: w.seq,
                cell: w.cell,
            })
            .collect(),
        track,
        fence: m.prepared.fence.as_ref().and_then(|f| {
            m.grid
                .georef()
                .map(|g| antplan::render::FenceLayer::of_plan(f, g))
        }),
    };
    let svg = map_svg(&scene, size).with_context(|| args.mission.display().to_string())?;
    write_picture(&args.output, &svg, size, format)?;
    Ok(ExitCode::SUCCESS)
}

/// Writes the convergence charts of `summaries` into `dir` (created if missing): `length`,
/// `height_sd`, `turns` and `index`, each as .png and .svg, 800 × 500 px. Lists what it wrote on
/// stderr (stdout stays the table or the JSON).
pub fn write_bench_plots(
    dir: &Path,
    mission: &str,
    summaries: &[TrialSummary],
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let size = Size::new(800, 500)?;
    for metric in Metric::ALL {
        let svg = convergence_svg(mission, metric, summaries, size)
            .with_context(|| format!("{}: {} chart", dir.display(), metric.file_stem()))?;
        for format in [ImageFormat::Png, ImageFormat::Svg] {
            let path = dir.join(format!("{}.{}", metric.file_stem(), format.extension()));
            write_picture(&path, &svg, size, format)?;
        }
    }
    Ok(())
}
