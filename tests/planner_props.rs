//! Property tests of the planners on random grids: every path is connected, in bounds, free of
//! obstacles, cuts no corner, runs from start to goal, is never shorter than A*, refined never scores
//! worse than the least-turns path it starts from, and the same seed gives the same path.

use antplan::planner::{
    astar, index, moves, turn_astar, Algorithm, Budget, PlanError, PlanResult, PlannerConfig,
    Problem,
};
use antplan::terrain::{Cell, Grid};
use proptest::prelude::*;

/// One plan, seeded by `cfg.seed`.
fn plan_seeded(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    cfg: &PlannerConfig,
) -> Result<PlanResult, PlanError> {
    antplan::planner::plan(grid, start, goal, cfg, &Budget::unlimited())
}

fn grid_strategy() -> impl Strategy<Value = Grid> {
    (3usize..14, 3usize..14).prop_flat_map(|(rows, cols)| {
        (
            proptest::collection::vec(0.0f64..80.0, rows * cols),
            proptest::collection::vec(proptest::bool::weighted(0.25), rows * cols),
        )
            .prop_map(move |(h, mut b)| {
                b[0] = false;
                b[rows * cols - 1] = false;
                Grid::new("random", rows, cols, h, b, None).expect("valid random grid")
            })
    })
}

fn small_cfg(algorithm: Algorithm, seed: u64) -> PlannerConfig {
    PlannerConfig {
        algorithm,
        seed,
        ants: 8,
        iterations: 5,
        ..PlannerConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn every_path_is_valid_and_never_beats_astar(grid in grid_strategy(), seed in 0u64..1000) {
        let start = Cell::new(0, 0);
        let goal = Cell::new(grid.rows() - 1, grid.cols() - 1);
        let optimum = astar::shortest_path(&grid, start, goal);
        for alg in Algorithm::ALL {
            let r = plan_seeded(&grid, start, goal, &small_cfg(alg, seed));
            match (&optimum, r) {
                (None, Err(PlanError::Unreachable { .. })) => {}
                (Some((_, best)), Ok(r)) => {
                    prop_assert_eq!(r.cells.first(), Some(&start));
                    prop_assert_eq!(r.cells.last(), Some(&goal));
                    prop_assert!(moves::is_valid_path(&grid, &r.cells), "{:?} {:?}", alg, r.cells);
                    prop_assert!(r.cells.iter().all(|c| grid.contains(*c) && !grid.is_blocked(*c)));
                    prop_assert!(r.length_cells >= best - 1e-9, "{} shorter than A* {}", r.length_cells, best);
                    if alg == Algorithm::Astar {
                        prop_assert!((r.length_cells - best).abs() < 1e-9);
                    }
                }
                (o, r) => prop_assert!(false, "A* {:?} but {:?} gave {:?}", o.is_some(), alg, r.map(|r| r.length_cells)),
            }
        }
    }

    /// Refined starts from the least x·length + z·turns path: its index S is never above that
    /// path's, and its length + turns part is never below it.
    #[test]
    fn refined_never_scores_worse_than_its_start_path(grid in grid_strategy(), seed in 0u64..1000) {
        let start = Cell::new(0, 0);
        let goal = Cell::new(grid.rows() - 1, grid.cols() - 1);
        let cfg = small_cfg(Algorithm::Refined, seed);
        let Ok(r) = plan_seeded(&grid, start, goal, &cfg) else { return Ok(()) };
        let known = turn_astar::least_length_and_turns(
            &moves::neighbour_table(&grid),
            grid.index(start),
            grid.index(goal),
            cfg.x,
            cfg.z,
            &astar::distance_field(&grid, goal),
            &Budget::unlimited(),
        )
        .unwrap()
        .expect("reachable, since refined planned");
        let cells: Vec<Cell> = known.path.iter().map(|i| grid.cell_at(*i as usize)).collect();
        prop_assert!(moves::is_valid_path(&grid, &cells), "{:?}", cells);
        let s = index::score(&grid, &cells, cfg.x, cfg.y, cfg.z);
        prop_assert!(r.index <= s.index + 1e-9, "refined S {} above its start's {}", r.index, s.index);
        let additive = |l: f64, t: usize| cfg.x * l + cfg.z * t as f64;
        prop_assert!(
            additive(r.length_cells, r.turns) >= additive(s.length_cells, s.turns) - 1e-5,
            "refined's x·L + z·T below the exact optimum's"
        );
    }

    #[test]
    fn same_seed_same_path(grid in grid_strategy(), seed in 0u64..1000) {
        let start = Cell::new(0, 0);
        let goal = Cell::new(grid.rows() - 1, grid.cols() - 1);
        for alg in [Algorithm::Refined, Algorithm::Improved, Algorithm::Baseline] {
            let a = plan_seeded(&grid, start, goal, &small_cfg(alg, seed));
            let b = plan_seeded(&grid, start, goal, &small_cfg(alg, seed));
            prop_assert_eq!(a.map(|r| r.cells), b.map(|r| r.cells));
        }
    }
}

#[test]
fn convergence_is_monotone_and_complete() {
    let mut grid = Grid::flat(12, 12);
    for r in 0..9 {
        grid.set_blocked(Cell::new(r, 6), true);
    }
    let cfg = PlannerConfig {
        algorithm: Algorithm::Improved,
        ants: 10,
        iterations: 12,
        ..PlannerConfig::default()
    };
    let r = plan_seeded(&grid, Cell::new(0, 0), Cell::new(0, 11), &cfg).unwrap();
    assert_eq!(r.convergence.len(), 12);
    assert!(r
        .convergence
        .windows(2)
        .all(|w| w[1].best_index <= w[0].best_index));
    let last = r.convergence.last().unwrap();
    assert!((last.best_index - r.index).abs() < 1e-9);
    assert!((1..=12).contains(&r.best_iteration));
}

#[test]
fn planning_errors_are_named() {
    let mut grid = Grid::flat(4, 4);
    grid.set_blocked(Cell::new(1, 1), true);
    let cfg = PlannerConfig::default();
    let e = plan_seeded(&grid, Cell::new(0, 0), Cell::new(9, 0), &cfg).unwrap_err();
    assert_eq!(e.to_string(), "goal (row 9, col 0) is outside the 4×4 grid");
    let e = plan_seeded(&grid, Cell::new(1, 1), Cell::new(3, 3), &cfg).unwrap_err();
    assert_eq!(e.to_string(), "start (row 1, col 1) is on an obstacle");
    for c in 0..4 {
        grid.set_blocked(Cell::new(2, c), true);
    }
    let e = plan_seeded(&grid, Cell::new(0, 0), Cell::new(3, 3), &cfg).unwrap_err();
    assert!(matches!(e, PlanError::Unreachable { .. }), "{e}");
    let zero = PlannerConfig {
        ants: 0,
        ..PlannerConfig::default()
    };
    let e = plan_seeded(&grid, Cell::new(0, 0), Cell::new(0, 3), &zero).unwrap_err();
    assert_eq!(e.to_string(), "planner.ants: must be at least 1");
}

#[test]
fn trials_do_not_depend_on_the_thread_count() {
    let mut grid = Grid::flat(10, 10);
    for r in 2..9 {
        grid.set_blocked(Cell::new(r, 4), true);
    }
    let cfg = PlannerConfig {
        ants: 10,
        iterations: 6,
        ..PlannerConfig::default()
    };
    let algs = [Algorithm::Refined, Algorithm::Improved, Algorithm::Baseline];
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                Problem::new(&grid, Cell::new(9, 0), Cell::new(9, 9), &cfg)
                    .unwrap()
                    .trials(&algs, 8, &|| {}, &Budget::unlimited)
                    .unwrap()
            })
    };
    let (one, two) = (run(1), run(2));
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.algorithm, b.algorithm);
        assert_eq!(a.best_seed, b.best_seed);
        assert_eq!(a.mean_length_cells, b.mean_length_cells);
        assert_eq!(a.variance_length_cells, b.variance_length_cells);
    }
}
