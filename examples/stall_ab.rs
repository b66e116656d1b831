//! A/B of refined's stop on a stall, per seed: every iteration against `stall_iterations: K`, on the
//! 30 seeds of paper-30x30 and trap-30x30, with the mission's `start_path` (or the one given).
//! Prints each seed's index S both ways and how many seeds the stop leaves with a worse S.
//! Run: `cargo run --release --example stall_ab [K] [least-turns|none]` (K defaults to 10).

use antplan::planner::{Algorithm, Budget, PlannerConfig, Problem, StartPath};

#[path = "../benches/mission_file.rs"]
mod mission_file;

use mission_file::mission;

fn main() {
    let stall: usize = std::env::args()
        .nth(1)
        .map_or(10, |s| s.parse().expect("a number of iterations"));
    let start_path = std::env::args().nth(2).map(|s| match s.as_str() {
        "least-turns" => StartPath::LeastTurns,
        "none" => StartPath::None,
        _ => panic!("start path: least-turns or none"),
    });
    for m in ["missions/paper-30x30.yaml", "missions/trap-30x30.yaml"] {
        let (grid, s, g, base) = mission(m);
        let (mut worse, mut s_full, mut s_stop) = (0, 0.0, 0.0);
        for seed in 1..=30u64 {
            let full = PlannerConfig {
                algorithm: Algorithm::Refined,
                seed,
                start_path: start_path.or(base.start_path),
                stall_iterations: Some(0),
                ..base.clone()
            };
            let stop = PlannerConfig {
                stall_iterations: Some(stall),
                ..full.clone()
            };
            let plan = |cfg: &PlannerConfig| {
                Problem::new(&grid, s, g, cfg)
                    .and_then(|p| p.plan(&Budget::unlimited()))
                    .expect("plans")
            };
            let (a, b) = (plan(&full), plan(&stop));
            s_full += a.index / 30.0;
            s_stop += b.index / 30.0;
            let flag = if b.index > a.index + 1e-9 {
                worse += 1;
                "worse"
            } else {
                ""
            };
            println!(
                "{m} seed {seed:2}: every iteration S {:.4} ({} turns, best at {:2}) | \
                 stall {stall}: S {:.4} ({} turns, best at {:2}, {} run) {flag}",
                a.index,
                a.turns,
                a.best_iteration,
                b.index,
                b.turns,
                b.best_iteration,
                b.convergence.len()
            );
        }
        println!("{m}: {worse} of 30 seeds worse; mean S {s_full:.4} against {s_stop:.4}");
    }
}
