//! The mission map: terrain, obstacles, start and goal, one path per algorithm, numbered waypoints,
//! an elevation colour bar, a distance scale bar, a north arrow and a legend, as one SVG.
//!
//! Each algorithm's path is a `<polyline class="path" data-algorithm="NAME">` inside
//! `<g class="path-layer" id="path-N-NAME">`, so that pages and tests can find them.

use std::fmt::Write as _;

use super::colour::{algorithm_colour, height_range_m, hex, ramp, terrain_rgba, OBSTACLE};
use super::fence_layer::{FenceLayer, EXCLUSION_COLOUR, INCLUSION_COLOUR, RALLY_COLOUR};
use super::raster::FONT_FAMILY;
use super::scale::{distance_label, length_label, nice_floor, ticks};
use super::svg::{esc, png_data_url, upscale};
use super::{RenderError, Size};
use crate::planner::{Algorithm, PlanResult};
use crate::terrain::{Cell, Grid};

/// One algorithm's path and the figures its legend shows.
#[derive(Debug, Clone, PartialEq)]
pub struct PathLayer {
    /// The algorithm (names and colours the path).
    pub(crate) algorithm: Algorithm,
    /// The path's cells, start first.
    pub(crate) cells: Vec<Cell>,
    /// Length in cells (diagonal steps count √2).
    pub(crate) length_cells: f64,
    /// Length in metres over the ground (1 m cells without georeference).
    pub(crate) length_m: f64,
    /// Number of turns.
    pub(crate) turns: usize,
}

impl PathLayer {
    /// The layer of a planner result.
    pub fn from_plan(r: &PlanResult) -> Self {
        Self {
            algorithm: r.algorithm,
            cells: r.cells.clone(),
            length_cells: r.length_cells,
            length_m: r.length_m,
            turns: r.turns,
        }
    }
}

/// A numbered waypoint of the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaypointMark {
    /// The mission item sequence number that flies to it (what a ground station shows).
    pub seq: u16,
    /// The grid cell the number is drawn on.
    pub cell: Cell,
}

/// Everything a mission map shows.
#[derive(Debug, Clone)]
pub struct MapScene<'a> {
    /// The heading (usually the mission's name).
    pub title: String,
    /// The terrain, obstacles included.
    pub grid: &'a Grid,
    /// The cell marked as the start.
    pub start: Cell,
    /// The cell marked as the goal.
    pub goal: Cell,
    /// The paths, drawn in this order (the first one widest, underneath).
    pub paths: Vec<PathLayer>,
    /// The waypoints of the mission built from one of the paths.
    pub waypoints: Vec<WaypointMark>,
    /// A flown track to draw over the plan (e.g. a SITL flight), if any.
    pub track: Option<TrackLayer>,
    /// The mission's geofence and rally points, if it has them.
    pub fence: Option<FenceLayer>,
}

/// A recorded track: points in fractional grid coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackLayer {
    /// Its legend text.
    pub label: String,
    /// (row, col) in cells, fractional: (0, 0) is the north-west corner of cell (0, 0).
    pub points: Vec<(f64, f64)>,
}

/// The track's colour: a blue that reads over the terrain and next to the planners' colours.
const TRACK_COLOUR: &str = "#1f3cff";

impl MapScene<'_> {
    fn check(&self) -> Result<(), RenderError> {
        let g = self.grid;
        let off = |what: String, cell: Cell| RenderError::CellOffGrid {
            what,
            cell,
            rows: g.rows(),
            cols: g.cols(),
        };
        for (what, cell) in [("start", self.start), ("goal", self.goal)] {
            if !g.contains(cell) {
                return Err(off(what.into(), cell));
            }
        }
        for p in &self.paths {
            if let Some(&c) = p.cells.iter().find(|&&c| !g.contains(c)) {
                return Err(off(format!("path {}", p.algorithm.name()), c));
            }
        }
        if let Some(w) = self.waypoints.iter().find(|w| !g.contains(w.cell)) {
            return Err(off(format!("waypoint {}", w.seq), w.cell));
        }
        Ok(())
    }
}

/// Where the map lies in the picture, in pixels.
struct Frame {
    x: f64,
    y: f64,
    cell_w: f64,
    cell_h: f64,
}

impl Frame {
    fn centre(&self, c: Cell) -> (f64, f64) {
        (
            self.x + (c.col as f64 + 0.5) * self.cell_w,
            self.y + (c.row as f64 + 0.5) * self.cell_h,
        )
    }
}

const TOP_PX: f64 = 44.0;
const SIDE_PX: f64 = 14.0;
const BAR_PANEL_PX: f64 = 92.0;
const LEGEND_ROW_PX: f64 = 18.0;
const SCALE_ROW_PX: f64 = 34.0;

/// The mission map as an SVG document of `size`.
pub fn map_svg(scene: &MapScene<'_>, size: Size) -> Result<String, RenderError> {
    scene.check()?;
    let g = scene.grid;
    let (w, h) = (f64::from(size.width_px), f64::from(size.height_px));
    let georef = g.cell_size_m();
    let cell_m = georef.unwrap_or((1.0, 1.0));
    let fence = scene.fence.as_ref().filter(|l| !l.is_empty());
    let legend_rows =
        scene.paths.len() + 1 + usize::from(scene.track.is_some()) + usize::from(fence.is_some());
    let bottom_px = SCALE_ROW_PX + LEGEND_ROW_PX * legend_rows as f64 + 8.0;
    let (area_w, area_h) = (
        (w - 2.0 * SIDE_PX - BAR_PANEL_PX).max(10.0),
        (h - TOP_PX - bottom_px).max(10.0),
    );
    let (world_w, world_h) = (g.cols() as f64 * cell_m.0, g.rows() as f64 * cell_m.1);
    let px_per_m = (area_w / world_w).min(area_h / world_h);
    let (map_w, map_h) = (world_w * px_per_m, world_h * px_per_m);
    let f = Frame {
        x: SIDE_PX,
        y: TOP_PX,
        cell_w: cell_m.0 * px_per_m,
        cell_h: cell_m.1 * px_per_m,
    };

    let mut s = String::with_capacity(64 * 1024);
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT_FAMILY}, sans-serif">"#
    );
    s += "\n<title>";
    s += &esc(&scene.title);
    s += "</title>\n";
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);

    // Heading.
    let _ = writeln!(
        s,
        r#"<text x="{SIDE_PX}" y="20" font-size="15" font-weight="bold">{}</text>"#,
        esc(&scene.title)
    );
    let cells_text = match georef {
        Some((e, n)) => format!("cells {e:.0} m × {n:.0} m"),
        None => "no georeference: 1 cell = 1 unit".to_string(),
    };
    let _ = writeln!(
        s,
        r##"<text x="{SIDE_PX}" y="36" font-size="11" fill="#444">{} · {} × {} cells · {}</text>"##,
        esc(g.name()),
        g.rows(),
        g.cols(),
        cells_text
    );

    // Terrain, at an integer multiple of one pixel per cell.
    let (cols, rows) = (g.cols() as u32, g.rows() as u32);
    let k = ((f.cell_w.max(f.cell_h)).ceil() as u32).clamp(1, (2048 / cols.max(rows)).max(1));
    let rgba = upscale(cols, rows, &terrain_rgba(g, cell_m), k);
    let url = png_data_url(cols * k, rows * k, &rgba)?;
    let _ = writeln!(
        s,
        r#"<image class="terrain" x="{:.2}" y="{:.2}" width="{map_w:.2}" height="{map_h:.2}" preserveAspectRatio="none" image-rendering="optimizeSpeed" style="image-rendering:pixelated" href="{url}"/>"#,
        f.x, f.y
    );
    let _ = writeln!(
        s,
        r##"<rect x="{:.2}" y="{:.2}" width="{map_w:.2}" height="{map_h:.2}" fill="none" stroke="#222" stroke-width="1"/>"##,
        f.x, f.y
    );

    // The fence under the paths: the path must be seen inside it.
    if let Some(layer) = fence {
        layer.draw(&mut s, |(r, c)| (f.x + c * f.cell_w, f.y + r * f.cell_h));
    }

    // Paths: the first widest, each over a white halo so it reads on any terrain.
    let base = (f.cell_w.min(f.cell_h) * 0.3).clamp(1.5, 4.0);
    let n = scene.paths.len();
    for (i, p) in scene.paths.iter().enumerate() {
        let width = base * (1.0 + 0.7 * (n - 1 - i) as f64);
        let pts: Vec<String> = p
            .cells
            .iter()
            .map(|&c| {
                let (x, y) = f.centre(c);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let pts = pts.join(" ");
        let name = p.algorithm.name();
        let _ = writeln!(
            s,
            r#"<g class="path-layer" id="path-{i}-{name}"><polyline class="halo" points="{pts}" fill="none" stroke="white" stroke-opacity="0.85" stroke-width="{:.1}" stroke-linejoin="round" stroke-linecap="round"/><polyline class="path" data-algorithm="{name}" points="{pts}" fill="none" stroke="{}" stroke-width="{width:.1}" stroke-linejoin="round" stroke-linecap="round"/></g>"#,
            width + 2.0,
            hex(algorithm_colour(p.algorithm))
        );
    }

    // The route the vehicle flies: straight legs between the waypoints.
    if scene.waypoints.len() >= 2 {
        let pts: Vec<String> = scene
            .waypoints
            .iter()
            .map(|w| {
                let (x, y) = f.centre(w.cell);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            s,
            r##"<polyline class="route" points="{}" fill="none" stroke="#111" stroke-width="1.6" stroke-dasharray="6 4" stroke-linejoin="round"/>"##,
            pts.join(" ")
        );
    }

    // The flown track, thin and solid over the dashed route.
    if let Some(track) = &scene.track {
        let pts: Vec<String> = track
            .points
            .iter()
            .filter(|(r, c)| r.is_finite() && c.is_finite())
            .map(|&(r, c)| format!("{:.1},{:.1}", f.x + c * f.cell_w, f.y + r * f.cell_h))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline class="track" points="{}" fill="none" stroke="{TRACK_COLOUR}" stroke-width="1.8" stroke-linejoin="round"/>"#,
            pts.join(" ")
        );
    }

    // Waypoints, numbered with their mission item seq.
    let wp_colour = scene
        .paths
        .first()
        .map(|p| hex(algorithm_colour(p.algorithm)))
        .unwrap_or_else(|| "#000000".into());
    s += "<g class=\"waypoints\">\n";
    for wp in &scene.waypoints {
        let (x, y) = f.centre(wp.cell);
        let _ = writeln!(
            s,
            r#"<circle class="waypoint" cx="{x:.1}" cy="{y:.1}" r="4.5" fill="white" stroke="{wp_colour}" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="11" font-weight="bold" stroke="white" stroke-width="3" paint-order="stroke" stroke-linejoin="round">{}</text>"#,
            x + 6.0,
            y - 6.0,
            wp.seq
        );
    }
    s += "</g>\n";

    // Start and goal.
    let (sx, sy) = f.centre(scene.start);
    let (gx, gy) = f.centre(scene.goal);
    s += &marker(sx, sy, "S", "white", "black");
    s += &marker(gx, gy, "G", "black", "white");

    colour_bar(&mut s, g, f.x + map_w + 22.0, f.y, map_h.clamp(60.0, 360.0));
    let below = f.y + map_h + 12.0;
    scale_bar(&mut s, &f, map_w, below, px_per_m, georef.is_some());
    legend(
        &mut s,
        scene,
        SIDE_PX,
        below + SCALE_ROW_PX,
        georef.is_some(),
        &wp_colour,
    );
    s += "</svg>\n";
    Ok(s)
}

/// [`map_svg`], for callers that must show something: on error, a small SVG of `size` stating it.
#[cfg(test)]
fn mission_svg(scene: &MapScene<'_>, size: Size) -> String {
    map_svg(scene, size).unwrap_or_else(|e| {
        let (w, h) = (size.width_px, size.height_px);
        format!(
            r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT_FAMILY}, sans-serif"><rect width="{w}" height="{h}" fill="#fff4f4"/><text class="error" x="12" y="24" font-size="13" fill="#a00">cannot draw the map: {}</text></svg>
"##,
            esc(&e.to_string())
        )
    })
}

fn marker(x: f64, y: f64, label: &str, fill: &str, ink: &str) -> String {
    format!(
        r#"<g class="marker"><circle cx="{x:.1}" cy="{y:.1}" r="8" fill="{fill}" stroke="{ink}" stroke-width="1.5"/><text x="{x:.1}" y="{:.1}" font-size="11" font-weight="bold" text-anchor="middle" fill="{ink}">{label}</text></g>
"#,
        y + 4.0
    )
}

fn colour_bar(s: &mut String, g: &Grid, x: f64, y: f64, bar_h: f64) {
    let (lo, hi) = height_range_m(g);
    s.push_str(r#"<defs><linearGradient id="elevation" x1="0" y1="1" x2="0" y2="0">"#);
    for i in 0..=20 {
        let t = f64::from(i) / 20.0;
        let _ = write!(
            s,
            r#"<stop offset="{t:.2}" stop-color="{}"/>"#,
            hex(ramp(t))
        );
    }
    s.push_str("</linearGradient></defs>\n");
    let _ = writeln!(
        s,
        r#"<text x="{x:.1}" y="{:.1}" font-size="11">m AMSL</text>"#,
        y + 2.0
    );
    let top = y + 10.0;
    let _ = writeln!(
        s,
        r##"<rect class="colour-bar" x="{x:.1}" y="{top:.1}" width="14" height="{bar_h:.1}" fill="url(#elevation)" stroke="#222" stroke-width="0.8"/>"##
    );
    let ty = |v: f64| {
        if hi > lo {
            top + bar_h * (hi - v) / (hi - lo)
        } else {
            top + bar_h
        }
    };
    let labels = if hi > lo { ticks(lo, hi, 5) } else { vec![lo] };
    for v in labels {
        let yy = ty(v);
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="#222"/><text x="{:.1}" y="{:.1}" font-size="10">{}</text>"##,
            x + 14.0,
            x + 18.0,
            x + 21.0,
            yy + 3.5,
            fmt_height(v)
        );
    }
    let _ = writeln!(
        s,
        r##"<rect x="{x:.1}" y="{:.1}" width="14" height="10" fill="{}"/><text x="{:.1}" y="{:.1}" font-size="10">obstacle</text>"##,
        top + bar_h + 14.0,
        hex(OBSTACLE),
        x + 18.0,
        top + bar_h + 23.0
    );
}

fn fmt_height(v: f64) -> String {
    if v.abs() >= 100.0 || v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

fn scale_bar(s: &mut String, f: &Frame, map_w: f64, y: f64, px_per_m: f64, metres: bool) {
    let target_m = (map_w / 4.0) / px_per_m;
    let len_m = nice_floor(target_m);
    let len_px = len_m * px_per_m;
    let half = len_px / 2.0;
    let x = f.x;
    let _ = writeln!(
        s,
        r#"<g class="scale-bar"><rect x="{x:.1}" y="{y:.1}" width="{half:.1}" height="6" fill="black"/><rect x="{:.1}" y="{y:.1}" width="{half:.1}" height="6" fill="white" stroke="black" stroke-width="1"/><text x="{x:.1}" y="{:.1}" font-size="11">0</text><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text></g>"#,
        x + half,
        y + 19.0,
        x + len_px,
        y + 19.0,
        if metres {
            distance_label(len_m)
        } else if len_m == 1.0 {
            "1 cell".to_string()
        } else {
            format!("{len_m} cells")
        }
    );
    // North is up: row 0 is the north edge.
    let nx = x + len_px + 40.0;
    let _ = writeln!(
        s,
        r#"<g class="north"><path d="M {nx:.1} {:.1} l 5 12 l -5 -3 l -5 3 z" fill="black"/><text x="{:.1}" y="{:.1}" font-size="11" font-weight="bold">N</text></g>"#,
        y - 4.0,
        nx + 8.0,
        y + 7.0
    );
}

fn legend(s: &mut String, scene: &MapScene<'_>, x: f64, y: f64, metres: bool, wp_colour: &str) {
    for (i, p) in scene.paths.iter().enumerate() {
        let yy = y + i as f64 * LEGEND_ROW_PX;
        let length = if metres {
            format!("{:.2} cells, {}", p.length_cells, length_label(p.length_m))
        } else {
            format!("{:.2} cells", p.length_cells)
        };
        let _ = writeln!(
            s,
            r#"<g class="legend-entry"><line x1="{x:.1}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="{}" stroke-width="4" stroke-linecap="round"/><text x="{:.1}" y="{:.1}" font-size="12">{}: {length}, {} turn{}</text></g>"#,
            x + 26.0,
            hex(algorithm_colour(p.algorithm)),
            x + 34.0,
            yy + 4.0,
            p.algorithm.name(),
            p.turns,
            if p.turns == 1 { "" } else { "s" }
        );
    }
    let mut yy = y + scene.paths.len() as f64 * LEGEND_ROW_PX;
    if let Some(track) = &scene.track {
        let _ = writeln!(
            s,
            r#"<g class="legend-entry"><line x1="{x:.1}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="{TRACK_COLOUR}" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="12">{}</text></g>"#,
            x + 26.0,
            x + 34.0,
            yy + 4.0,
            esc(&track.label)
        );
        yy += LEGEND_ROW_PX;
    }
    if let Some(layer) = scene.fence.as_ref().filter(|l| !l.is_empty()) {
        let _ = writeln!(
            s,
            r##"<g class="legend-entry"><line x1="{x:.1}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="{INCLUSION_COLOUR}" stroke-width="2" stroke-dasharray="8 3"/><text x="{:.1}" y="{:.1}" font-size="12">fence</text><line x1="{:.1}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="{EXCLUSION_COLOUR}" stroke-width="2" stroke-dasharray="8 3"/><text x="{:.1}" y="{:.1}" font-size="12">exclusion</text><polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{RALLY_COLOUR}" stroke="#111"/><text x="{:.1}" y="{:.1}" font-size="12">rally ({})</text></g>"##,
            x + 26.0,
            x + 34.0,
            yy + 4.0,
            x + 74.0,
            x + 100.0,
            x + 108.0,
            yy + 4.0,
            x + 176.0,
            yy - 6.0,
            x + 171.0,
            yy + 4.0,
            x + 181.0,
            yy + 4.0,
            x + 188.0,
            yy + 4.0,
            layer.rally.len()
        );
        yy += LEGEND_ROW_PX;
    }
    s.push_str(&marker(x + 6.0, yy, "S", "white", "black"));
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" font-size="12">start</text>"#,
        x + 18.0,
        yy + 4.0
    );
    s.push_str(&marker(x + 66.0, yy, "G", "black", "white"));
    let _ = writeln!(
        s,
        r##"<text x="{:.1}" y="{:.1}" font-size="12">goal</text><circle cx="{:.1}" cy="{yy:.1}" r="4.5" fill="white" stroke="{wp_colour}" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="12">waypoint (mission item seq)</text><line x1="{:.1}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="#111" stroke-width="1.6" stroke-dasharray="6 4"/><text x="{:.1}" y="{:.1}" font-size="12">route flown</text>"##,
        x + 78.0,
        yy + 4.0,
        x + 126.0,
        x + 136.0,
        yy + 4.0,
        x + 316.0,
        x + 346.0,
        x + 352.0,
        yy + 4.0
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(grid: &Grid) -> MapScene<'_> {
        let cells: Vec<Cell> = (0..5).map(|i| Cell::new(i, i)).collect();
        MapScene {
            title: "diag <test>".into(),
            grid,
            start: Cell::new(0, 0),
            goal: Cell::new(4, 4),
            paths: vec![
                PathLayer {
                    algorithm: Algorithm::Improved,
                    cells: cells.clone(),
                    length_cells: 4.0 * 2f64.sqrt(),
                    length_m: 4.0 * 2f64.sqrt(),
                    turns: 0,
                },
                PathLayer {
                    algorithm: Algorithm::Astar,
                    cells,
                    length_cells: 4.0 * 2f64.sqrt(),
                    length_m: 4.0 * 2f64.sqrt(),
                    turns: 0,
                },
            ],
            waypoints: vec![
                WaypointMark {
                    seq: 1,
                    cell: Cell::new(0, 0),
                },
                WaypointMark {
                    seq: 3,
                    cell: Cell::new(4, 4),
                },
            ],
            track: None,
            fence: None,
        }
    }

    #[test]
    fn one_tagged_polyline_per_path_and_escaped_title() {
        let g = Grid::flat(5, 5);
        let svg = map_svg(&scene(&g), Size::new(400, 400).unwrap()).unwrap();
        assert_eq!(svg.matches(r#"class="path""#).count(), 2);
        assert!(svg.contains(r#"data-algorithm="astar""#));
        assert!(svg.contains("diag &lt;test&gt;"));
        assert_eq!(svg.matches(r#"class="waypoint""#).count(), 2);
        assert_eq!(svg.matches(r#"class="route""#).count(), 1);
        assert_eq!(svg.matches(r#"class="track""#).count(), 0);
        assert!(svg.contains(r#"class="scale-bar""#));
        assert!(
            svg.contains("1 cell<"),
            "a 5-cell map gets a 1-cell scale bar"
        );
    }

    #[test]
    fn a_track_is_drawn_with_its_legend() {
        let g = Grid::flat(5, 5);
        let mut sc = scene(&g);
        sc.track = Some(TrackLayer {
            label: "flown <SITL>".into(),
            points: vec![(0.5, 0.5), (2.5, 2.6), (f64::NAN, 1.0), (4.5, 4.5)],
        });
        let svg = map_svg(&sc, Size::new(400, 400).unwrap()).unwrap();
        assert_eq!(svg.matches(r#"class="track""#).count(), 1);
        assert!(svg.contains("flown &lt;SITL&gt;"));
        let line = svg
            .lines()
            .find(|l| l.contains(r#"class="track""#))
            .unwrap();
        let points = line
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        assert_eq!(
            points.split(' ').count(),
            3,
            "the non-finite point is left out"
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        #[test]
        fn any_scene_gives_a_parsable_svg_with_one_path_per_layer(
            rows in 1usize..40,
            cols in 1usize..40,
            heights in proptest::collection::vec(-50.0f64..3000.0, 1600),
            layers in 0usize..4,
            w in 240u32..900,
            h in 200u32..900,
        ) {
            let n = rows * cols;
            let blocked = (0..n).map(|i| heights[i] > 2500.0).collect();
            let g = Grid::new("p", rows, cols, heights[..n].to_vec(), blocked, None).unwrap();
            let diag: Vec<Cell> = (0..rows.min(cols)).map(|i| Cell::new(i, i)).collect();
            let algs = [Algorithm::Refined, Algorithm::Improved, Algorithm::Baseline, Algorithm::Astar];
            let paths = algs[..layers]
                .iter()
                .map(|&algorithm| PathLayer {
                    algorithm,
                    cells: diag.clone(),
                    length_cells: 1.0,
                    length_m: 1.0,
                    turns: 0,
                })
                .collect();
            let scene = MapScene {
                title: "p & q".into(),
                grid: &g,
                start: Cell::new(0, 0),
                goal: Cell::new(rows - 1, cols - 1),
                paths,
                waypoints: diag.iter().map(|&cell| WaypointMark { seq: 1, cell }).collect(),
                track: None,
            fence: None,
            };
            let svg = map_svg(&scene, Size::new(w, h).unwrap()).unwrap();
            proptest::prop_assert_eq!(svg.matches(r#"class="path""#).count(), layers);
            let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default());
            proptest::prop_assert!(tree.is_ok(), "{:?}", tree.err());
            let size = tree.unwrap().size();
            proptest::prop_assert_eq!((size.width(), size.height()), (w as f32, h as f32));
        }
    }

    #[test]
    fn cells_off_the_grid_are_reported_not_drawn() {
        let g = Grid::flat(3, 3);
        let err = map_svg(&scene(&g), Size::new(400, 400).unwrap()).unwrap_err();
        assert!(err.to_string().contains("off the 3x3 grid"), "{err}");
        let svg = mission_svg(&scene(&g), Size::new(400, 400).unwrap());
        assert!(svg.contains(r#"class="error""#));
        assert!(svg.contains("cannot draw the map"));
    }
}
