//! `--algorithm` and `--seed`: the planner overrides of every command that plans a mission file.

use antplan::planner::{Algorithm, PlannerConfig};

/// Which planner and seed to use instead of the mission file's `planner` block.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct PlannerArgs {
    /// Override the mission file's planner: refined (default), improved (the paper), baseline
    /// (Li Li [25]) or astar.
    #[arg(long)]
    pub algorithm: Option<Algorithm>,
    /// Override the mission file's RNG seed (the same seed gives the same path).
    #[arg(long)]
    pub seed: Option<u64>,
}

impl PlannerArgs {
    /// Just the planner `a`, with the mission file's seed.
    pub fn algorithm(a: Algorithm) -> PlannerArgs {
        PlannerArgs {
            algorithm: Some(a),
            seed: None,
        }
    }

    /// Whether either override was given.
    pub fn is_given(self) -> bool {
        self.algorithm.is_some() || self.seed.is_some()
    }

    /// The mission file's planner block `cfg` with these overrides.
    pub fn applied_to(self, cfg: &PlannerConfig) -> PlannerConfig {
        let mut cfg = cfg.clone();
        if let Some(a) = self.algorithm {
            cfg.algorithm = a;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        cfg
    }
}
