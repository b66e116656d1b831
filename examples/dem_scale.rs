//! Measures the planners on the DEM problem of the benchmarks (`benches/dem_problem.rs`): time
//! (wall and user CPU of this process), path length against A*, the spread over 10 seeds and the
//! planner's peak heap per cell (a counting allocator; the grid itself is not counted, and the
//! process's max RSS is printed too). Run: `cargo run --release --example dem_scale [600|1201|2x2]`
//! (`2x2`: the 2 × 2 tile set of `dem_problem::tile_set_problem`, its read measured too).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::{Duration, Instant};

use antplan::planner::{Algorithm, Budget, PlannerConfig, Problem};

#[path = "../benches/dem_problem.rs"]
mod dem_problem;

/// The system allocator, counting the bytes in use and their peak.
struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = IN_USE.fetch_add(l.size(), Relaxed) + l.size();
            PEAK.fetch_max(now, Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        IN_USE.fetch_sub(l.size(), Relaxed);
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// User CPU time of this process so far.
fn user_cpu() -> Duration {
    let mut u = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage fills the struct it is given.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, u.as_mut_ptr()) };
    let tv = unsafe { u.assume_init() }.ru_utime;
    Duration::new(tv.tv_sec as u64, tv.tv_usec as u32 * 1000)
}

fn max_rss_mb() -> f64 {
    let mut u = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    unsafe { libc::getrusage(libc::RUSAGE_SELF, u.as_mut_ptr()) };
    unsafe { u.assume_init() }.ru_maxrss as f64 / 1024.0
}

fn main() {
    // None: the whole tile; Some(0): the 2 × 2 tile set; Some(n): an n × n crop of the tile.
    let sizes: Vec<Option<usize>> = match std::env::args().nth(1).as_deref() {
        Some("1201") => vec![None],
        Some("2x2") => vec![Some(0)],
        Some(n) => vec![Some(n.parse().expect("a crop size, 1201 or 2x2"))],
        None => vec![Some(600), None],
    };
    let algorithms: Vec<Algorithm> = match std::env::args().nth(2) {
        Some(a) => vec![a.parse().expect("an algorithm")],
        None => vec![Algorithm::Astar, Algorithm::Refined],
    };
    for size in sizes {
        let (grid, start, goal) = if size == Some(0) {
            let dir = dem_problem::tile_set_folder();
            let base = IN_USE.load(Relaxed);
            PEAK.store(base, Relaxed);
            let (u0, t0) = (user_cpu(), Instant::now());
            let (grid, report) = dem_problem::load_tile_set(dir.path());
            println!(
                "  the 2x2 tile set read: {:.3} s wall, {:.3} s user, peak heap {:.1} B/cell (the grid \
                 included), {} tiles, {} seam samples compared, {} differing",
                t0.elapsed().as_secs_f64(),
                (user_cpu() - u0).as_secs_f64(),
                (PEAK.load(Relaxed) - base) as f64 / grid.len() as f64,
                report.tiles_read,
                report.seam_compared,
                report.seam_differing
            );
            dem_problem::with_ceiling_start_goal(grid)
        } else {
            dem_problem::dem_problem(size)
        };
        let n = grid.len();
        println!(
            "{} ({}x{}, {:.1} % blocked) from {start} to {goal}",
            grid.name(),
            grid.rows(),
            grid.cols(),
            100.0 * grid.blocked_count() as f64 / n as f64
        );
        let mut optimum = f64::NAN;
        for alg in &algorithms {
            let seeds = if *alg == Algorithm::Astar { 1 } else { 10 };
            let mut lengths = Vec::new();
            for seed in 1..=seeds {
                let cfg = PlannerConfig {
                    algorithm: *alg,
                    seed,
                    ..PlannerConfig::default()
                };
                let base = IN_USE.load(Relaxed);
                PEAK.store(base, Relaxed);
                let (t0, u0) = (Instant::now(), user_cpu());
                let r = Problem::new(&grid, start, goal, &cfg)
                    .and_then(|p| p.plan(&Budget::unlimited()))
                    .expect("plans");
                let (wall, user) = (t0.elapsed(), user_cpu() - u0);
                let peak = PEAK.load(Relaxed) - base;
                if *alg == Algorithm::Astar {
                    optimum = r.length_cells;
                }
                println!(
                    "  {alg} seed {seed}: {:.3} s wall, {:.3} s user, {:.1} cells ({:.4} x A*), \
                     peak heap {:.1} B/cell, turns {}",
                    wall.as_secs_f64(),
                    user.as_secs_f64(),
                    r.length_cells,
                    r.length_cells / optimum,
                    peak as f64 / n as f64,
                    r.turns
                );
                lengths.push(r.length_cells);
            }
            if lengths.len() > 1 {
                let m = lengths.iter().sum::<f64>() / lengths.len() as f64;
                let var = lengths.iter().map(|l| (l - m).powi(2)).sum::<f64>()
                    / (lengths.len() - 1) as f64;
                let (lo, hi) = lengths
                    .iter()
                    .fold((f64::MAX, 0f64), |(a, b), l| (a.min(*l), b.max(*l)));
                println!(
                    "  {alg} over {} seeds: mean {m:.1} cells ({:.4} x A*), sd {:.3} % of the mean, \
                     range {:.3} %",
                    lengths.len(),
                    m / optimum,
                    100.0 * var.sqrt() / m,
                    100.0 * (hi - lo) / m
                );
            }
        }
        println!(
            "  grid {:.1} B/cell; max RSS so far {:.0} MB",
            (n * 9) as f64 / n as f64,
            max_rss_mb()
        );
    }
}
