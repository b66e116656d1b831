//! A bundled mission's grid, start and goal cells and planner block, loaded as the CLI does (shared
//! by `benches/planner.rs` and `examples/stall_ab.rs`).

use std::path::Path;

use antplan::mission::{MissionFile, Place};
use antplan::planner::PlannerConfig;
use antplan::terrain::{self, Cell, Grid};

/// Loads a mission's grid and its start/goal cells (row/col or lat/lon), as the CLI does.
pub fn mission(path: &str) -> (Grid, Cell, Cell, PlannerConfig) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mpath = root.join(path);
    let m =
        MissionFile::from_yaml(&std::fs::read_to_string(&mpath).expect("mission")).expect("valid");
    let tpath = mpath.parent().expect("dir").join(&m.terrain);
    let dir = tpath.parent().expect("dir").to_path_buf();
    let name = tpath
        .file_name()
        .expect("name")
        .to_string_lossy()
        .into_owned();
    let bytes = std::fs::read(&tpath).expect("terrain");
    let mut fetch = |p: &str| std::fs::read(dir.join(p));
    let mut grid = terrain::load(&name, &bytes, &mut fetch).expect("terrain loads");
    if let Some(c) = m.max_altitude_m {
        grid.block_above_ceiling(c, m.clearance_m);
    }
    for z in &m.no_fly {
        terrain::rasterise_no_fly(&mut grid, &z.polygon).expect("no-fly");
    }
    let cell = |p: Place| match p {
        Place::Cell(c) => Cell::from(c),
        Place::LatLon(ll) => grid.cell_of(ll).expect("on the grid"),
    };
    let (s, g) = (cell(m.start), cell(m.goal));
    (grid, s, g, m.planner)
}
