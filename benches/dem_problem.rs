//! The DEM-scale planning problem of the benchmarks (shared by `benches/planner.rs` and
//! `examples/dem_scale.rs`): the SRTM tile `terrain/N46E008.hgt` (1201 × 1201 cells, voids as
//! obstacles), a ceiling that blocks about 30 % of the cells at 60 m clearance, from the free cell
//! nearest the north-west corner to the reachable free cell nearest the south-east one; and the same
//! on a 2 × 2 tile set ([`tile_set_problem`]).

use std::path::Path;

use antplan::files::TerrainDir;
use antplan::planner::{astar, moves};
use antplan::terrain::{self, Cell, Grid, LoadReport};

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
    let grid = match size {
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
    with_ceiling_start_goal(grid)
}

/// The 2 × 2 tile set of the benchmarks, 2401 × 2401 cells: `terrain/srtm3-provence`'s N43E006 and
/// N43E007, and the same two files again as N44E006 and N44E007 (the repository holds two real
/// tiles; the northern seam then joins each tile's north edge row to its own south edge row, a
/// disagreement along the whole seam), in a temporary folder, read for the box of all four through
/// the loader's tile-set path (`tiles:`); the ceiling, start and goal of [`dem_problem`], so that the
/// path crosses both seams.
#[allow(dead_code)] // benches/planner.rs plans it; examples/dem_scale.rs times its two parts
pub fn tile_set_problem() -> (Grid, Cell, Cell) {
    let dir = tile_set_folder();
    with_ceiling_start_goal(load_tile_set(dir.path()).0)
}

/// A temporary folder holding `tiles/` of [`tile_set_problem`].
pub fn tile_set_folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let tiles = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain/srtm3-provence");
    std::fs::create_dir(dir.path().join("tiles")).expect("tiles/");
    for (from, to) in [
        ("N43E006", "N43E006"),
        ("N43E007", "N43E007"),
        ("N43E006", "N44E006"),
        ("N43E007", "N44E007"),
    ] {
        std::fs::copy(
            tiles.join(format!("{from}.hgt")),
            dir.path().join(format!("tiles/{to}.hgt")),
        )
        .expect("copy a tile");
    }
    dir
}

/// The whole 2 × 2 set in `dir` (from [`tile_set_folder`]) through the loader's tile-set path.
pub fn load_tile_set(dir: &Path) -> (Grid, LoadReport) {
    let yaml = "name: provence-2x2\ntiles: {folder: tiles}\nvoids: obstacle\n\
                crop: {north_lat_deg: 45.0, south_lat_deg: 43.0, west_lon_deg: 6.0, east_lon_deg: 8.0}\n";
    let mut files = TerrainDir::new(dir);
    terrain::load_for_area("provence-2x2.yaml", yaml.as_bytes(), &mut files, None)
        .expect("the tile set loads")
}

/// The ceiling that blocks [`ABOVE_CEILING`] of `grid`'s cells at [`CLEARANCE_M`], and start and goal
/// near the north-west and south-east corners.
pub fn with_ceiling_start_goal(mut grid: Grid) -> (Grid, Cell, Cell) {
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
    let goal = near(Cell::new(rows - 1, cols - 1))
        .into_iter()
        .find(|c| !grid.is_blocked(*c))
        .expect("a free cell near the south-east corner");
    // The free cell nearest the north-west corner that the goal's region reaches (one flood fill
    // over the planner's moves: a start in a pocket the ceiling closed is passed over).
    let mut seen = vec![false; grid.len()];
    seen[grid.index(goal)] = true;
    let mut stack = vec![goal];
    while let Some(c) = stack.pop() {
        for (n, _, _) in moves::moves(&grid, c) {
            let j = grid.index(n);
            if !seen[j] {
                seen[j] = true;
                stack.push(n);
            }
        }
    }
    let start = near(Cell::new(0, 0))
        .into_iter()
        .find(|c| seen[grid.index(*c)])
        .or_else(|| {
            // Nearest by Manhattan distance among all the region's cells.
            (0..grid.len())
                .filter(|&i| seen[i])
                .map(|i| grid.cell_at(i))
                .min_by_key(|c| c.row + c.col)
        })
        .expect("the goal's region");
    assert!(astar::reachable(&grid, start, goal));
    (grid, start, goal)
}
