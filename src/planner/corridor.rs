//! The refined colony at DEM scale: on a grid of [`CORRIDOR_MIN_CELLS`] cells or more, the colony
//! does not walk the whole grid. A* (lengths only) lays a guide path; the guide is cut into
//! segments of [`SEGMENT_CELLS`] cells, and the refined colony (50 ants × 30 iterations, as
//! configured) plans each segment inside a small crop around it (its bounding box plus
//! [`SEGMENT_MARGIN`] cells), optimising the whole index S (length, height spread, turns) there,
//! with the guide's piece as its best-so-far to begin with (so a segment is never worse by S).
//! The segment paths are joined and loops where they cross are cut.
//!
//! Why it is near the optimum: the guide is a shortest path, so every segment's ends lie on one,
//! and the shortest path between them lies inside its crop; the colony lands at or next to it on
//! such small crops. Why it is fast and lean: the work and the tables are those of the crops
//! (a few thousand cells each), not of the grid; the only whole-grid state is A*'s.

use rand::Rng;

use crate::planner::budget::{Budget, Stopped};
use crate::planner::colony::{Colony, ColonyOutcome, Features, Walk};
use crate::planner::moves::Direction;
use crate::planner::refined::{geodesic_distances, remove_loops};
use crate::planner::result::best_after;
use crate::planner::{IterationStats, PlanError, Problem};
use crate::terrain::{Cell, Grid};

/// Grids of at least this many cells (about 320 × 320) plan by corridor segments.
pub(crate) const CORRIDOR_MIN_CELLS: usize = 100_000;
/// Guide-path cells per segment.
const SEGMENT_CELLS: usize = 64;
/// Cells added around a segment's bounding box: room for the colony to leave the guide.
const SEGMENT_MARGIN: usize = 8;

/// Whether the refined colony plans `grid` by corridor segments.
pub(crate) fn applies(grid: &Grid) -> bool {
    grid.len() >= CORRIDOR_MIN_CELLS
}

/// A rectangle of a grid: its top-left cell and its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Crop {
    row: usize,
    col: usize,
    rows: usize,
    cols: usize,
}

impl Crop {
    /// The bounding box of `cells` plus `margin`, inside a `rows × cols` grid.
    fn around(cells: &[Cell], margin: usize, rows: usize, cols: usize) -> Crop {
        let (r0, r1, c0, c1) = cells
            .iter()
            .fold((usize::MAX, 0, usize::MAX, 0), |(r0, r1, c0, c1), c| {
                (r0.min(c.row), r1.max(c.row), c0.min(c.col), c1.max(c.col))
            });
        let (r0, c0) = (r0.saturating_sub(margin), c0.saturating_sub(margin));
        let (r1, c1) = ((r1 + margin).min(rows - 1), (c1 + margin).min(cols - 1));
        Crop {
            row: r0,
            col: c0,
            rows: r1 - r0 + 1,
            cols: c1 - c0 + 1,
        }
    }

    /// The crop's cells of `grid` as a grid of their own (no georeference: the colony needs none).
    fn of(&self, grid: &Grid) -> Grid {
        let mut heights = Vec::with_capacity(self.rows * self.cols);
        let mut blocked = Vec::with_capacity(self.rows * self.cols);
        for r in self.row..self.row + self.rows {
            let from = grid.index(Cell::new(r, self.col));
            heights.extend_from_slice(&grid.heights()[from..from + self.cols]);
            blocked.extend_from_slice(&grid.obstacles()[from..from + self.cols]);
        }
        Grid::new(grid.name(), self.rows, self.cols, heights, blocked, None)
            .expect("a crop of a valid grid is valid")
    }

    fn local(&self, c: Cell) -> Cell {
        Cell::new(c.row - self.row, c.col - self.col)
    }

    fn global(&self, c: Cell) -> Cell {
        Cell::new(c.row + self.row, c.col + self.col)
    }
}

/// Plans the problem's start → goal on a large grid by corridor segments of `guide`, its A*
/// optimum (see the module). `budget` is checked by every segment's colony; a stop reports the
/// segments done.
pub(crate) fn plan<R: Rng + ?Sized>(
    problem: &Problem<'_>,
    guide: &[Cell],
    rng: &mut R,
    budget: &Budget,
) -> Result<ColonyOutcome, PlanError> {
    let (grid, start, cfg) = (problem.grid(), problem.start(), problem.config());
    let segments: Vec<&[Cell]> = segments(guide).collect();
    let mut path: Vec<Cell> = vec![start];
    let mut convergence: Vec<IterationStats> = (1..=cfg.iterations)
        .map(|iteration| IterationStats {
            iteration,
            best_length_cells: 0.0,
            best_index: 0.0,
            best_height_sd_m: 0.0,
            best_turns: 0,
        })
        .collect();
    let (mut best_iteration, mut dead_ends, mut iterations_run) = (0, 0, 0);
    for (k, seg) in segments.iter().enumerate() {
        let stopped = |s: Stopped| Stopped {
            done: k,
            unit: "corridor segments",
            ..s
        };
        budget.check(k, "corridor segments")?;
        let crop = Crop::around(seg, SEGMENT_MARGIN, grid.rows(), grid.cols());
        let sub = crop.of(grid);
        let (a, b) = (crop.local(seg[0]), crop.local(seg[seg.len() - 1]));
        let distances = geodesic_distances(&sub, a, b);
        let known = walk_of(&sub, seg.iter().map(|c| crop.local(*c)));
        let out = Colony::new(&sub, a, b, cfg, Features::REFINED, &distances)
            .run_from(Some(known), rng, budget)
            .map_err(stopped)?;
        path.extend(out.best.iter().skip(1).map(|c| crop.global(*c)));
        best_iteration = best_iteration.max(out.best_iteration);
        dead_ends += out.dead_ends;
        iterations_run = iterations_run.max(out.convergence.len());
        let per_iteration = (0..cfg.iterations).filter_map(|i| best_after(&out.convergence, i));
        for (sum, s) in convergence.iter_mut().zip(per_iteration) {
            sum.best_length_cells += s.best_length_cells;
            sum.best_index += s.best_index;
            sum.best_height_sd_m = sum.best_height_sd_m.max(s.best_height_sd_m);
            sum.best_turns += s.best_turns;
        }
    }
    convergence.truncate(iterations_run);
    // Segments may cross one another near their joins: cut the loops.
    remove_loops(&mut path);
    Ok(ColonyOutcome {
        best: path,
        best_iteration,
        dead_ends,
        convergence,
    })
}

/// The guide cut into overlapping segments of [`SEGMENT_CELLS`] + 1 cells (each starts where the
/// one before ends); the last one may be shorter.
fn segments(guide: &[Cell]) -> impl Iterator<Item = &[Cell]> {
    let last = guide.len() - 1;
    (0..last.div_ceil(SEGMENT_CELLS).max(1)).map(move |k| {
        let a = k * SEGMENT_CELLS;
        &guide[a..=(a + SEGMENT_CELLS).min(last)]
    })
}

/// A path of 8-neighbours as a [`Walk`] on `grid`.
fn walk_of(grid: &Grid, cells: impl Iterator<Item = Cell>) -> Walk {
    let cells: Vec<Cell> = cells.collect();
    Walk {
        path: cells.iter().map(|c| grid.index(*c) as u32).collect(),
        dirs: cells
            .windows(2)
            .map(|w| Direction::between(w[0], w[1]).expect("the guide is 8-connected"))
            .collect(),
        dead_ends: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::{self, astar, moves, Algorithm, PlannerConfig};
    use std::time::Duration;

    /// A 320 × 320 grid (above [`CORRIDOR_MIN_CELLS`]) with hills and walls the path must go round.
    fn large() -> (Grid, Cell, Cell) {
        let n = 320;
        let heights = (0..n * n)
            .map(|i| ((i / n) as f64 / 9.0).sin() * 40.0 + ((i % n) as f64 / 7.0).cos() * 30.0)
            .collect();
        let mut g = Grid::new("large", n, n, heights, vec![false; n * n], None).unwrap();
        for k in 0..6 {
            let c = 40 + k * 45;
            let rows = if k % 2 == 0 { 0..n - 30 } else { 30..n };
            for r in rows {
                g.set_blocked(Cell::new(r, c), true);
            }
        }
        (g, Cell::new(0, 0), Cell::new(n - 1, n - 1))
    }

    #[test]
    fn a_large_grid_plans_by_segments_next_to_the_optimum() {
        let (g, start, goal) = large();
        assert!(applies(&g));
        let (_, optimum) = astar::shortest_path(&g, start, goal).unwrap();
        let cfg = PlannerConfig {
            ants: 10,
            iterations: 5,
            ..PlannerConfig::default()
        };
        let a = planner::plan(&g, start, goal, &cfg, &Budget::unlimited()).unwrap();
        assert_eq!(a.algorithm, Algorithm::Refined);
        assert!(moves::is_valid_path(&g, &a.cells));
        assert_eq!((a.cells[0], *a.cells.last().unwrap()), (start, goal));
        let mut seen = std::collections::HashSet::new();
        assert!(a.cells.iter().all(|c| seen.insert(*c)), "a simple path");
        assert!(
            a.length_cells <= 1.01 * optimum,
            "{} vs {optimum}",
            a.length_cells
        );
        assert_eq!(a.convergence.len(), 5);
        // Seeded: the same seed, the same path.
        let again = planner::plan(&g, start, goal, &cfg, &Budget::unlimited()).unwrap();
        assert_eq!(again.cells, a.cells);
    }

    #[test]
    fn segments_share_their_ends_and_cover_the_guide() {
        let guide: Vec<Cell> = (0..150).map(|k| Cell::new(k, k / 2)).collect();
        let segs: Vec<&[Cell]> = segments(&guide).collect();
        assert_eq!(segs.len(), 3);
        assert_eq!(segs[0][0], guide[0]);
        assert_eq!(*segs[2].last().unwrap(), guide[149]);
        for w in segs.windows(2) {
            assert_eq!(w[0].last(), w[1].first());
        }
        let short = [Cell::new(0, 0), Cell::new(0, 1)];
        assert_eq!(segments(&short).count(), 1);
    }

    #[test]
    fn a_large_plan_stops_at_its_deadline() {
        let (g, start, goal) = large();
        let err = planner::plan(
            &g,
            start,
            goal,
            &PlannerConfig::default(),
            &Budget::time_limit(Duration::ZERO),
        )
        .unwrap_err();
        assert!(matches!(err, PlanError::Stopped(_)), "{err}");
    }
}
