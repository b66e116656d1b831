//! Planner speed: one plan of paper-30x30 and of trap-30x30 (50 ants × 30 iterations) per algorithm, one plan on
//! a real-terrain mission of at least 200 × 200 cells, and the DEM scale: the full SRTM tile
//! (1201 × 1201) and a 600 × 600 crop of it ([`dem_problem`]), refined next to A*, one thread; a
//! 2 × 2 tile set (2401 × 2401, across two seams); and the smoothing of the tile's refined path
//! (`smoothing: line-of-sight`). Run with `cargo bench --bench planner`; only the DEM groups:
//! `cargo bench --bench planner -- N46E008`; only the tile set: `cargo bench --bench planner -- 2x2`.

use std::path::Path;

use antplan::mission::any_angle::smooth_any_angle;
use antplan::mission::waypoints::smooth_line_of_sight;
use antplan::planner::{plan, Algorithm, Budget, PlannerConfig};
use antplan::terrain::{Cell, Grid};
use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};

mod dem_problem;
mod mission_file;

use mission_file::mission;

/// One criterion group: a plan of `mission` per algorithm.
fn group(c: &mut Criterion, mission_path: &str, algorithms: &[Algorithm], samples: usize) {
    let (grid, start, goal, base) = mission(mission_path);
    let name = Path::new(mission_path)
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let mut g = c.benchmark_group(format!(
        "plan {name} ({}x{} cells, {} ants x {} iterations)",
        grid.rows(),
        grid.cols(),
        base.ants,
        base.iterations
    ));
    g.sample_size(samples);
    for alg in algorithms {
        let cfg = PlannerConfig {
            algorithm: *alg,
            ..base.clone()
        };
        g.bench_function(alg.name(), |b| {
            b.iter(|| plan(&grid, start, goal, &cfg, &Budget::unlimited()).expect("plans"))
        });
    }
    g.finish();
}

fn bench_planner(c: &mut Criterion) {
    group(c, "missions/paper-30x30.yaml", &Algorithm::ALL, 50);
    group(c, "missions/trap-30x30.yaml", &Algorithm::ALL, 50);
    group(
        c,
        "missions/bigtujunga-200.yaml",
        &[Algorithm::Refined, Algorithm::Improved, Algorithm::Astar],
        10,
    );
}

/// A group `title` timing refined and A* on `grid` from `start` to `goal` over `measure_s` seconds
/// each (few samples: the DEM groups fit in a minute or two); more may be added before `finish`.
fn plan_group<'a>(
    c: &'a mut Criterion,
    title: &str,
    grid: &Grid,
    (start, goal): (Cell, Cell),
    measure_s: u64,
) -> BenchmarkGroup<'a, WallTime> {
    let mut g = c.benchmark_group(format!(
        "{title} {}x{} ({:.0} % blocked)",
        grid.rows(),
        grid.cols(),
        100.0 * grid.blocked_count() as f64 / grid.len() as f64
    ));
    g.sample_size(10)
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(measure_s));
    for alg in [Algorithm::Refined, Algorithm::Astar] {
        let cfg = PlannerConfig {
            algorithm: alg,
            ..PlannerConfig::default()
        };
        g.bench_function(alg.name(), |b| {
            b.iter(|| plan(grid, start, goal, &cfg, &Budget::unlimited()).expect("plans"))
        });
    }
    g
}

/// The DEM groups: the tile and its centre crop.
fn bench_dem(c: &mut Criterion) {
    for size in [Some(600), None] {
        let (grid, start, goal) = dem_problem::dem_problem(size);
        plan_group(c, "plan N46E008", &grid, (start, goal), 4).finish();
    }
}

/// The 2 × 2 tile set (2401 × 2401 cells, [`dem_problem::tile_set_problem`]): planning across both
/// seams, refined next to A*; and the tile-set read itself.
fn bench_tile_set(c: &mut Criterion) {
    let (grid, start, goal) = dem_problem::tile_set_problem();
    let mut g = plan_group(c, "plan 2x2 tile set", &grid, (start, goal), 8);
    let dir = dem_problem::tile_set_folder();
    g.bench_function("read the set", |b| {
        b.iter(|| dem_problem::load_tile_set(dir.path()).1)
    });
    g.finish();
}

/// `smoothing: line-of-sight` on the full tile: the greedy string pull of the refined path and the
/// any-angle pass that starts from it (what `antplan export` adds to the plan).
fn bench_smoothing(c: &mut Criterion) {
    let (grid, start, goal) = dem_problem::dem_problem(None);
    let path = plan(
        &grid,
        start,
        goal,
        &PlannerConfig::default(),
        &Budget::unlimited(),
    )
    .expect("plans")
    .cells;
    let mut g = c.benchmark_group(format!(
        "smooth N46E008 {}x{} (refined path of {} cells)",
        grid.rows(),
        grid.cols(),
        path.len()
    ));
    g.sample_size(10)
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(4));
    g.bench_function("greedy line of sight", |b| {
        b.iter(|| smooth_line_of_sight(&grid, &path))
    });
    g.bench_function("any-angle", |b| b.iter(|| smooth_any_angle(&grid, &path)));
    g.finish();
}

criterion_group!(
    benches,
    bench_planner,
    bench_dem,
    bench_tile_set,
    bench_smoothing
);
criterion_main!(benches);
