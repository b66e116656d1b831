//! The DEM-scale planning problem of the benchmarks (shared by `benches/planner.rs` and
//! `examples/dem_scale.rs`): the SRTM tile `terrain/N46E008.hgt` (1201 × 1201 cells, voids as
//! obstacles), a ceiling that blocks about 30 % of the cells at 60 m clearance, from the free cell
//! nearest the north-west corner to the reachable free cell nearest the south-east one.

use std::path::Path;

use antplan::planner::astar;
use antplan::terrain::{self, Cell, Grid};

/// Clearance above the terrain, metres.
pub const CLEARANCE_M: f64 = 60.0;
/// Share of the cells whose height plus clearance is above the ceiling.
pub const ABOVE_CEILING: f64 = 0.30;

/// The whole tile (`size` = None) or a `size × size` crop of its centre, with start and goal.
pub fn dem_problem(size: Option<usize>) -> (Grid, Cell, Cell) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain/N46E008.hgt");
    let bytes = std::fs::read(&path).expect("the bundled SRTM tile");
    let tile = terrain::load("N46E008.hgt", &bytes, &mut |p: &str| std::fs::read(p))
        .expect("the tile loads");
    let mut grid = match size {
        None => tile,
        Some(n) => {
            let (r0, c0) = ((tile.rows() - n) / 2, (tile.cols() - n) / 2);
            let mut heights = Vec::with_capacity(n * n);
            let mut blocked = Vec::with_capacity(n * n);
            for r in r0..r0 + n {
                let i = tile.index(Cell::new(r, c0));
                heights.extend_from_slice(&tile.heights()[i..i + n]);
                blocked.extend_from_slice(&tile.obstacles()[i..i + n]);
            }
            Grid::new(format!("N46E008 {n}x{n}"), n, n, heights, blocked, None).expect("crop")
        }
    };
    let mut sorted = grid.heights().to_vec();
    sorted.sort_by(f64::total_cmp);
    let ceiling = sorted[((1.0 - ABOVE_CEILING) * sorted.len() as f64) as usize] + CLEARANCE_M;
    grid.block_above_ceiling(ceiling, CLEARANCE_M);
    let (rows, cols) = (grid.rows(), grid.cols());
    // Free cells by distance from a corner, nearest first.
    let near = |corner: Cell| {
        let mut cells = Vec::new();
        for d in 0..rows.min(cols) {
            for k in 0..=d {
                let (dr, dc) = (k, d - k);
                let r = if corner.row == 0 { dr } else { corner.row - dr };
                let c = if corner.col == 0 { dc } else { corner.col - dc };
                cells.push(Cell::new(r, c));
            }
            if cells.len() > 4000 {
                break;
            }
        }
        cells
    };
    let start = near(Cell::new(0, 0))
        .into_iter()
        .find(|c| !grid.is_blocked(*c))
        .expect("a free cell near the north-west corner");
    let goal = near(Cell::new(rows - 1, cols - 1))
        .into_iter()
        .filter(|c| !grid.is_blocked(*c))
        .take(200)
        .find(|c| astar::reachable(&grid, start, *c))
        .expect("a reachable free cell near the south-east corner");
    (grid, start, goal)
}
