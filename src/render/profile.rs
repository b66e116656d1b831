//! The elevation profile of a mission: distance along the path (m) against metres AMSL, with the
//! terrain directly under the path, the highest terrain within half a cell (what the clearance is
//! measured from), the band the altitude must stay in (floor = that terrain + `clearance_m`, top =
//! `max_agl_m` above the ground below and the ceiling `max_altitude_m`), the altitude flown (take-off
//! and landing included) and the waypoints. Drawn with plotters' SVG backend.
//!
//! [`ElevationProfile::of`] samples a built mission over its grid (pure; at most
//! [`MAX_SAMPLES`] samples, so a long path costs a bounded amount); the daemon keeps that data in
//! its job record and draws `profile.svg` from it, the CLI draws it directly
//! (`antplan render --profile`).

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::{RenderError, Size};
use crate::mission::corridor::MARGIN_CELLS;
use crate::mission::flight_time::horizontal_m;
use crate::mission::BuiltMission;
use crate::terrain::{Cell, Grid};

/// Most samples along the path.
const MAX_SAMPLES: usize = 4000;

/// One sample along the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct ProfileSample {
    /// Distance along the path from the start, metres.
    s_m: f64,
    /// Terrain of the cell directly below, metres AMSL.
    below_m: f64,
    /// Highest terrain within half a cell, metres AMSL.
    high_m: f64,
    /// The altitude flown there, metres AMSL.
    pub(crate) alt_m: f64,
}

/// A waypoint on the profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct ProfileWaypoint {
    /// Its item.
    pub(crate) seq: u16,
    /// Distance along the path, metres.
    s_m: f64,
    /// Its altitude, metres AMSL.
    pub(crate) alt_m: f64,
}

/// What the profile picture shows, in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElevationProfile {
    /// Samples in order along the path.
    samples: Vec<ProfileSample>,
    /// The waypoints, start first.
    pub(crate) waypoints: Vec<ProfileWaypoint>,
    /// Home's ground (where the take-off starts), metres AMSL.
    home_ground_m: f64,
    /// The ground at the goal when the mission lands there, metres AMSL.
    landing_ground_m: Option<f64>,
    /// `clearance_m`.
    pub(crate) clearance_m: f64,
    /// `max_agl_m`, when set.
    pub(crate) max_agl_m: Option<f64>,
    /// `max_altitude_m`, when set.
    ceiling_m: Option<f64>,
    /// Total climb, metres.
    pub(crate) climb_m: f64,
    /// Total descent, metres.
    pub(crate) descent_m: f64,
    /// Flight time, seconds.
    time_s: f64,
}

/// The terrain directly below grid point (`row`, `col`) and the highest within half a cell.
fn terrain_at(grid: &Grid, row: f64, col: f64) -> (f64, f64) {
    let (rows, cols) = (grid.rows() as i64, grid.cols() as i64);
    let clamp = |v: f64, n: i64| (v.floor() as i64).clamp(0, n - 1);
    let (r0, c0) = (clamp(row, rows), clamp(col, cols));
    let below = grid.height_m(Cell::new(r0 as usize, c0 as usize));
    let mut high = below;
    for r in (r0 - 1).max(0)..=(r0 + 1).min(rows - 1) {
        for c in (c0 - 1).max(0)..=(c0 + 1).min(cols - 1) {
            let dy = (r as f64 - row).max(row - (r as f64 + 1.0)).max(0.0);
            let dx = (c as f64 - col).max(col - (c as f64 + 1.0)).max(0.0);
            if dy.hypot(dx) <= MARGIN_CELLS {
                high = high.max(grid.height_m(Cell::new(r as usize, c as usize)));
            }
        }
    }
    (below, high)
}

impl ElevationProfile {
    /// Samples `built` over `grid` (the grid it was built on; waypoints outside it are clamped to
    /// its edge). `ceiling_m` is the mission's `max_altitude_m`.
    pub fn of(grid: &Grid, built: &BuiltMission, ceiling_m: Option<f64>) -> Self {
        let wps = &built.waypoints;
        let coords: Vec<(f64, f64)> = wps
            .iter()
            .map(|w| match grid.georef() {
                Some(g) => g.to_cell_coords(w.position),
                None => (w.cell.row as f64 + 0.5, w.cell.col as f64 + 0.5),
            })
            .collect();
        let lengths: Vec<f64> = wps
            .windows(2)
            .map(|w| horizontal_m(w[0].position, w[1].position))
            .collect();
        let cell_m = grid
            .cell_size_m()
            .map(|(ew, ns)| ew.min(ns))
            .unwrap_or(1.0)
            .max(1e-3);
        let total: f64 = lengths.iter().sum();
        // A quarter cell apart, at most MAX_SAMPLES in all.
        let step = (cell_m / 4.0).max(total / MAX_SAMPLES as f64).max(1e-3);
        let mut samples = Vec::new();
        let mut waypoints = Vec::with_capacity(wps.len());
        let mut s0 = 0.0;
        for (i, w) in wps.iter().enumerate() {
            waypoints.push(ProfileWaypoint {
                seq: w.seq,
                s_m: s0,
                alt_m: w.alt_amsl_m,
            });
            let Some(&len) = lengths.get(i) else {
                let (below, high) = terrain_at(grid, coords[i].0, coords[i].1);
                samples.push(ProfileSample {
                    s_m: s0,
                    below_m: below,
                    high_m: high,
                    alt_m: w.alt_amsl_m,
                });
                break;
            };
            let n = ((len / step).ceil() as usize).clamp(1, MAX_SAMPLES);
            let (a, b) = (coords[i], coords[i + 1]);
            let (za, zb) = (w.alt_amsl_m, wps[i + 1].alt_amsl_m);
            for k in 0..n {
                let t = k as f64 / n as f64;
                let (below, high) = terrain_at(grid, a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
                samples.push(ProfileSample {
                    s_m: s0 + len * t,
                    below_m: below,
                    high_m: high,
                    alt_m: za + (zb - za) * t,
                });
            }
            s0 += len;
        }
        let lands = built
            .items
            .last()
            .is_some_and(|i| i.command == crate::mission::Command::NAV_LAND);
        ElevationProfile {
            samples,
            waypoints,
            home_ground_m: built.home.1,
            landing_ground_m: lands.then(|| wps.last().map(|w| w.terrain_m)).flatten(),
            clearance_m: built.clearance_m,
            max_agl_m: built.max_agl_m,
            ceiling_m,
            climb_m: built.flight.climb_m,
            descent_m: built.flight.descent_m,
            time_s: built.flight.total_s,
        }
    }

    /// The band's top at a sample: `max_agl_m` above the ground below, capped by the ceiling.
    fn top_m(&self, s: &ProfileSample) -> Option<f64> {
        let band = self.max_agl_m.map(|m| s.below_m + m);
        match (band, self.ceiling_m) {
            (Some(b), Some(c)) => Some(b.min(c)),
            (b, c) => b.or(c),
        }
    }
}

fn chart_err<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError::Chart(e.to_string())
}

/// The profile picture as an SVG of `size`, headed by `title` (usually the mission's name).
pub fn profile_svg(title: &str, p: &ElevationProfile, size: Size) -> Result<String, RenderError> {
    let (Some(first), Some(last)) = (p.samples.first(), p.samples.last()) else {
        return Err(RenderError::NoData { metric: "profile" });
    };
    let x_hi = last.s_m.max(first.s_m + 1.0);
    let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &p.samples {
        for v in [s.below_m, s.high_m + p.clearance_m, s.alt_m] {
            y_lo = y_lo.min(v);
            y_hi = y_hi.max(v);
        }
        if let Some(t) = p.max_agl_m.map(|m| s.below_m + m) {
            y_hi = y_hi.max(t.min(p.ceiling_m.unwrap_or(f64::INFINITY)));
        }
    }
    y_lo = y_lo.min(p.home_ground_m);
    if let Some(c) = p
        .ceiling_m
        .filter(|c| *c < y_hi + 0.25 * (y_hi - y_lo).max(10.0))
    {
        y_hi = y_hi.max(c);
    }
    let pad = ((y_hi - y_lo) * 0.06).max(5.0);
    let (y_lo, y_hi) = (y_lo - pad, y_hi + pad);

    let terrain_col = RGBColor(140, 110, 80);
    let high_col = RGBColor(190, 150, 110);
    let band_col = RGBColor(70, 150, 90);
    let flown_col = RGBColor(20, 80, 200);
    let grey = RGBColor(90, 90, 90);
    let mut out = String::new();
    {
        let root =
            SVGBackend::with_string(&mut out, (size.width_px, size.height_px)).into_drawing_area();
        root.fill(&WHITE).map_err(chart_err)?;
        let caption = format!(
            "{title}: elevation profile (climb {:.0} m, descent {:.0} m, {:.0} s)",
            p.climb_m, p.descent_m, p.time_s
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 15))
            .margin(12)
            .x_label_area_size(38)
            .y_label_area_size(62)
            .build_cartesian_2d(0f64..x_hi, y_lo..y_hi)
            .map_err(chart_err)?;
        chart
            .configure_mesh()
            .x_desc("distance along the path / m")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc("altitude / m AMSL")
            .y_label_formatter(&|y| format!("{y:.0}"))
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(218, 218, 218))
            .draw()
            .map_err(chart_err)?;
        // The band: floor to top (or a strip above the floor without a top).
        let floor: Vec<(f64, f64)> = p
            .samples
            .iter()
            .map(|s| (s.s_m, s.high_m + p.clearance_m))
            .collect();
        if p.max_agl_m.is_some() || p.ceiling_m.is_some() {
            let band: Vec<(f64, f64)> = floor
                .iter()
                .copied()
                .chain(
                    p.samples
                        .iter()
                        .rev()
                        .map(|s| (s.s_m, p.top_m(s).unwrap_or(y_hi).min(y_hi))),
                )
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    band_col.mix(0.12).filled(),
                )))
                .map_err(chart_err)?
                .label(match (p.max_agl_m, p.ceiling_m) {
                    (Some(m), Some(c)) => format!("band: floor to {m:.0} m AGL, ceiling {c:.0} m"),
                    (Some(m), None) => format!("band: floor to {m:.0} m AGL"),
                    (None, Some(c)) => format!("band: floor to ceiling {c:.0} m"),
                    (None, None) => unreachable!("checked above"),
                })
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], band_col.mix(0.25).filled())
                });
        }
        let ground: Vec<(f64, f64)> = p
            .samples
            .iter()
            .map(|s| (s.s_m, s.below_m))
            .chain([(x_hi, y_lo), (0.0, y_lo)])
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                ground,
                terrain_col.mix(0.35).filled(),
            )))
            .map_err(chart_err)?
            .label("terrain under the path")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], terrain_col.mix(0.5).filled())
            });
        chart
            .draw_series(LineSeries::new(
                p.samples.iter().map(|s| (s.s_m, s.high_m)),
                high_col.stroke_width(1),
            ))
            .map_err(chart_err)?
            .label("highest terrain within half a cell")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], high_col));
        chart
            .draw_series(DashedLineSeries::new(
                floor.iter().copied(),
                5,
                3,
                band_col.stroke_width(1),
            ))
            .map_err(chart_err)?
            .label(format!("floor: + clearance {:.0} m", p.clearance_m))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], band_col));
        let mut flown: Vec<(f64, f64)> = vec![(0.0, p.home_ground_m)];
        flown.extend(p.samples.iter().map(|s| (s.s_m, s.alt_m)));
        if let Some(g) = p.landing_ground_m {
            flown.push((last.s_m, g));
        }
        chart
            .draw_series(LineSeries::new(flown, flown_col.stroke_width(2)))
            .map_err(chart_err)?
            .label("altitude flown")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], flown_col.stroke_width(2))
            });
        chart
            .draw_series(
                p.waypoints
                    .iter()
                    .map(|w| Circle::new((w.s_m, w.alt_m), 3, flown_col.filled())),
            )
            .map_err(chart_err)?
            .label("waypoints (seq)")
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, flown_col.filled()));
        // Label the waypoints with their seq, at most ~40 so that labels stay readable.
        let every = p.waypoints.len().div_ceil(40).max(1);
        chart
            .draw_series(p.waypoints.iter().step_by(every).map(|w| {
                Text::new(
                    format!("{}", w.seq),
                    (w.s_m, w.alt_m),
                    ("sans-serif", 11).into_font().color(&grey),
                )
            }))
            .map_err(chart_err)?;
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 12))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(chart_err)?;
        root.present().map_err(chart_err)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(max_agl_m: Option<f64>) -> ElevationProfile {
        let samples = (0..=20)
            .map(|k| {
                let s = k as f64 * 50.0;
                let below = 400.0 + if k == 10 { 200.0 } else { 0.0 };
                ProfileSample {
                    s_m: s,
                    below_m: below,
                    high_m: below.max(if (9..=11).contains(&k) { 600.0 } else { 400.0 }),
                    alt_m: 630.0,
                }
            })
            .collect();
        ElevationProfile {
            samples,
            waypoints: vec![
                ProfileWaypoint {
                    seq: 1,
                    s_m: 0.0,
                    alt_m: 630.0,
                },
                ProfileWaypoint {
                    seq: 3,
                    s_m: 1000.0,
                    alt_m: 630.0,
                },
            ],
            home_ground_m: 400.0,
            landing_ground_m: Some(400.0),
            clearance_m: 30.0,
            max_agl_m,
            ceiling_m: Some(700.0),
            climb_m: 230.0,
            descent_m: 230.0,
            time_s: 300.0,
        }
    }

    #[test]
    fn the_picture_has_every_layer_and_the_figures() {
        let svg = profile_svg("m&", &profile(Some(250.0)), Size::new(800, 400).unwrap()).unwrap();
        for s in [
            "terrain under the path",
            "highest terrain within half a cell",
            "floor: + clearance 30 m",
            "altitude flown",
            "band: floor to 250 m AGL, ceiling 700 m",
            "climb 230 m, descent 230 m, 300 s",
            "m&amp;",
        ] {
            assert!(svg.contains(s), "{s} missing");
        }
        // Band and terrain are filled polygons.
        assert!(svg.matches("<polygon").count() >= 2, "{svg}");
        let no_band = profile_svg("m", &profile(None), Size::new(800, 400).unwrap()).unwrap();
        assert!(no_band.contains("band: floor to ceiling 700 m"));
    }

    #[test]
    fn an_empty_profile_is_an_error() {
        let mut p = profile(None);
        p.samples.clear();
        assert!(profile_svg("m", &p, Size::new(800, 400).unwrap()).is_err());
    }

    #[test]
    fn terrain_within_half_a_cell_is_the_highest_neighbour_in_reach() {
        let mut h = vec![0.0; 9];
        h[5] = 100.0; // (1, 2)
        let g = Grid::new("t", 3, 3, h, vec![false; 9], None).unwrap();
        // Centre of (1, 1): (1, 2) is half a cell away.
        assert_eq!(terrain_at(&g, 1.5, 1.5), (0.0, 100.0));
        // A point in the west half of (1, 1) is further from it.
        assert_eq!(terrain_at(&g, 1.5, 1.2), (0.0, 0.0));
    }
}
