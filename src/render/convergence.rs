//! The paper's convergence figures (Figures 6-9 and 11-14) from our runs: one chart per measure,
//! best-so-far value per iteration, one line per algorithm for the mean over the runs and a shaded
//! band from the minimum to the maximum. Drawn with plotters' SVG backend.

use plotters::prelude::*;

use super::colour::algorithm_colour;
use super::{RenderError, Size};
use crate::planner::trials::{Band, ConvergenceBand, TrialSummary};

/// A measure of the best path so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Path length, cells (Figures 6 and 11).
    Length,
    /// Standard deviation of the path's heights, metres (Figures 7 and 12).
    HeightSd,
    /// Number of turns (Figures 8 and 13).
    Turns,
    /// The comprehensive index (Figures 9 and 14).
    Index,
}

impl Metric {
    /// Every measure, in the paper's order.
    pub const ALL: [Metric; 4] = [
        Metric::Length,
        Metric::HeightSd,
        Metric::Turns,
        Metric::Index,
    ];

    /// The file stem for this chart: `length`, `height_sd`, `turns`, `index`.
    pub fn file_stem(self) -> &'static str {
        match self {
            Metric::Length => "length",
            Metric::HeightSd => "height_sd",
            Metric::Turns => "turns",
            Metric::Index => "index",
        }
    }

    /// The axis label, with units.
    fn label(self) -> &'static str {
        match self {
            Metric::Length => "best path length / cells",
            Metric::HeightSd => "height standard deviation / m",
            Metric::Turns => "number of turns",
            Metric::Index => "comprehensive index",
        }
    }

    fn band(self, c: &ConvergenceBand) -> Band {
        match self {
            Metric::Length => c.length_cells,
            Metric::HeightSd => c.height_sd_m,
            Metric::Turns => c.turns,
            Metric::Index => c.index,
        }
    }
}

fn chart_err<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError::Chart(e.to_string())
}

/// The chart of `metric` for every summary that has convergence data (A* has none), as an SVG of
/// `size` headed by `title` (usually the mission's name).
pub fn convergence_svg(
    title: &str,
    metric: Metric,
    summaries: &[TrialSummary],
    size: Size,
) -> Result<String, RenderError> {
    let series: Vec<&TrialSummary> = summaries
        .iter()
        .filter(|s| !s.convergence.is_empty())
        .collect();
    let bands = series.iter().flat_map(|s| {
        s.convergence
            .iter()
            .map(move |c| (c.iteration, metric.band(c)))
    });
    let (mut x_hi, mut y_lo, mut y_hi) = (0usize, f64::INFINITY, f64::NEG_INFINITY);
    for (it, b) in bands {
        x_hi = x_hi.max(it);
        for v in [b.min, b.max, b.mean] {
            if v.is_finite() {
                y_lo = y_lo.min(v);
                y_hi = y_hi.max(v);
            }
        }
    }
    if series.is_empty() || !(y_lo.is_finite() && y_hi.is_finite()) {
        return Err(RenderError::NoData {
            metric: metric.file_stem(),
        });
    }
    // The A* optimum bounds every length from below: the yardstick of the length chart.
    let optimum = match metric {
        Metric::Length => series
            .iter()
            .map(|s| s.optimal_length_cells)
            .find(|v| v.is_finite() && *v > 0.0),
        _ => None,
    };
    if let Some(opt) = optimum {
        y_lo = y_lo.min(opt);
    }
    let pad = if y_hi > y_lo {
        (y_hi - y_lo) * 0.06
    } else {
        y_lo.abs().max(1.0) * 0.05
    };
    let (y_lo, y_hi) = (y_lo - pad, y_hi + pad);
    let x_hi = (x_hi.max(2)) as f64;

    let mut out = String::new();
    {
        let root =
            SVGBackend::with_string(&mut out, (size.width_px, size.height_px)).into_drawing_area();
        root.fill(&WHITE).map_err(chart_err)?;
        let runs = series.iter().map(|s| s.runs).max().unwrap_or(0);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: {} ({runs} runs)", metric.label()),
                ("sans-serif", 15),
            )
            .margin(12)
            .x_label_area_size(38)
            .y_label_area_size(58)
            .build_cartesian_2d(1f64..x_hi, y_lo..y_hi)
            .map_err(chart_err)?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc(metric.label())
            .y_label_formatter(&|y| match metric {
                // Turns are counted: label whole numbers (the mean between them is still drawn).
                Metric::Turns => format!("{y:.0}"),
                _ => format!("{y:.1}"),
            })
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(chart_err)?;
        for s in &series {
            let [r, g, b] = algorithm_colour(s.algorithm);
            let colour = RGBColor(r, g, b);
            let band: Vec<(f64, f64)> = s
                .convergence
                .iter()
                .map(|c| (c.iteration as f64, metric.band(c).max))
                .chain(
                    s.convergence
                        .iter()
                        .rev()
                        .map(|c| (c.iteration as f64, metric.band(c).min)),
                )
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    colour.mix(0.18).filled(),
                )))
                .map_err(chart_err)?;
            let mean = s
                .convergence
                .iter()
                .map(|c| (c.iteration as f64, metric.band(c).mean));
            chart
                .draw_series(LineSeries::new(mean, colour.stroke_width(2)))
                .map_err(chart_err)?
                .label(format!("{}: mean, band min-max", s.algorithm.name()))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        if let Some(opt) = optimum {
            let grey = RGBColor(60, 60, 60);
            chart
                .draw_series(DashedLineSeries::new(
                    [(1.0, opt), (x_hi, opt)],
                    6,
                    4,
                    grey.stroke_width(1),
                ))
                .map_err(chart_err)?
                .label(format!("A* optimum {opt:.2}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(1))
                });
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 12))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(chart_err)?;
        root.present().map_err(chart_err)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::Algorithm;

    fn band(v: f64) -> Band {
        Band {
            mean: v,
            min: v - 1.0,
            max: v + 1.0,
        }
    }

    fn summary(algorithm: Algorithm, n: usize) -> TrialSummary {
        let convergence = (1..=n)
            .map(|i| ConvergenceBand {
                iteration: i,
                length_cells: band(50.0 - i as f64),
                height_sd_m: band(10.0),
                turns: band(8.0),
                index: band(30.0),
            })
            .collect();
        TrialSummary {
            algorithm,
            runs: 5,
            best_seed: 1,
            best_length_cells: 40.0,
            best_height_sd_m: 1.0,
            best_turns: 3,
            best_index: 1.0,
            best_iteration: 3,
            mean_length_cells: 41.0,
            variance_length_cells: 0.5,
            worst_length_cells: 42.0,
            mean_best_iteration: 3.0,
            mean_dead_ends: 0.0,
            optimal_length_cells: 40.0,
            mean_over_optimal: 1.02,
            mean_ms: 1.0,
            convergence,
        }
    }

    #[test]
    fn one_band_and_one_line_per_colony() {
        let s = [
            summary(Algorithm::Improved, 10),
            summary(Algorithm::Baseline, 10),
            summary(Algorithm::Astar, 0),
        ];
        let svg = convergence_svg("m", Metric::Length, &s, Size::new(640, 400).unwrap()).unwrap();
        assert_eq!(svg.matches("<polygon").count(), 2);
        assert!(svg.contains("improved: mean"));
        assert!(!svg.contains("astar: mean"));
        assert!(
            svg.contains("A* optimum 40.00"),
            "the length chart shows the optimum"
        );
        let turns = convergence_svg("m", Metric::Turns, &s, Size::new(640, 400).unwrap()).unwrap();
        assert!(!turns.contains("A* optimum"));
    }

    #[test]
    fn nothing_to_plot_is_an_error() {
        let s = [summary(Algorithm::Astar, 0)];
        assert!(matches!(
            convergence_svg("m", Metric::Turns, &s, Size::new(640, 400).unwrap()),
            Err(RenderError::NoData { .. })
        ));
    }
}
