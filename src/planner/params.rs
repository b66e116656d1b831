//! The planner block of a mission file: algorithm, colony size and the paper's parameters.
//!
//! Defaults are Table 1 of the paper (M = 50 ants, l_max = 30 iterations, ρ = 0.3, Q = 100,
//! γ1 = 10, g1 = 1, γ2 = 10, g2 = 1, u = 10, θ = 0.5, τ_min = 10, τ_max = 40, ρ_min = 0.2,
//! τ(0) = 20, X = 1, Y = 0.1, Z = 0.1). The paper leaves α, β, a, b and σ open; their defaults were
//! chosen by experiment (see the README).

use serde::{Deserialize, Serialize};

/// Which planner runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// The product's default: the paper's improved colony plus geodesic distances, a shortcut local
    /// search, an elite deposit and window re-optimisation, see `crate::planner::refined`.
    #[default]
    Refined,
    /// The paper's improved ant colony algorithm, as published.
    Improved,
    /// Li Li et al.'s multi-heuristic ant colony algorithm \[25\], as the paper describes it.
    Baseline,
    /// The optimal 8-connected path under the same move rules (A*).
    Astar,
}

impl Algorithm {
    /// Every algorithm, in report order.
    pub const ALL: [Algorithm; 4] = [
        Algorithm::Refined,
        Algorithm::Improved,
        Algorithm::Baseline,
        Algorithm::Astar,
    ];

    /// The name used on the command line and in mission files.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Refined => "refined",
            Algorithm::Improved => "improved",
            Algorithm::Baseline => "baseline",
            Algorithm::Astar => "astar",
        }
    }
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Algorithm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Algorithm::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                format!("unknown algorithm `{s}` (expected refined, improved, baseline or astar)")
            })
    }
}

macro_rules! defaults {
    ($($name:ident: $ty:ty = $val:expr;)*) => {
        mod default_values {
            $(pub(super) fn $name() -> $ty { $val })*
        }
    };
}

defaults! {
    ants: usize = 50;
    iterations: usize = 30;
    seed: u64 = 1;
    rho: f64 = 0.3;
    q: f64 = 100.0;
    gamma1: f64 = 10.0;
    g1: f64 = 1.0;
    gamma2: f64 = 10.0;
    g2: f64 = 1.0;
    u: f64 = 10.0;
    theta: f64 = 0.5;
    tau_min: f64 = 10.0;
    tau_max: f64 = 40.0;
    rho_min: f64 = 0.2;
    tau0: f64 = 20.0;
    x: f64 = 1.0;
    y: f64 = 0.1;
    z: f64 = 0.1;
    a: f64 = 1.0;
    b: f64 = 1.0;
    sigma: f64 = 0.95;
    elite: f64 = 15.0;
}

/// Planner parameters. Every field is optional in a mission file; names follow the paper's symbols.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// Which planner runs.
    #[serde(default)]
    pub algorithm: Algorithm,
    /// M, ants per iteration.
    #[serde(default = "default_values::ants")]
    pub ants: usize,
    /// l_max, iterations.
    #[serde(default = "default_values::iterations")]
    pub iterations: usize,
    /// RNG seed: the same seed gives the same path.
    #[serde(default = "default_values::seed")]
    pub seed: u64,
    /// α, pheromone exponent in Eq. (6); unset takes the algorithm's tuned default (`PlannerConfig::alpha`).
    #[serde(default)]
    pub alpha: Option<f64>,
    /// β, heuristic exponent in Eq. (6); unset takes the algorithm's tuned default (`PlannerConfig::beta`).
    #[serde(default)]
    pub beta: Option<f64>,
    /// ρ, initial evaporation factor of Eq. (9).
    #[serde(default = "default_values::rho")]
    pub rho: f64,
    /// Q, pheromone constant of Eq. (8).
    #[serde(default = "default_values::q")]
    pub q: f64,
    /// γ1, distance correction gain of Eq. (2).
    #[serde(default = "default_values::gamma1")]
    pub gamma1: f64,
    /// g1, distance correction factor of Eq. (2).
    #[serde(default = "default_values::g1")]
    pub g1: f64,
    /// γ2, smoothness gain of Eq. (4).
    #[serde(default = "default_values::gamma2")]
    pub gamma2: f64,
    /// g2, smoothness offset of Eq. (4).
    #[serde(default = "default_values::g2")]
    pub g2: f64,
    /// u, safety heuristic constant of Eq. (3).
    #[serde(default = "default_values::u")]
    pub u: f64,
    /// θ, importance of safety in Eq. (3), 0..=1.
    #[serde(default = "default_values::theta")]
    pub theta: f64,
    /// τ_min, lower pheromone bound of Eq. (10).
    #[serde(default = "default_values::tau_min")]
    pub tau_min: f64,
    /// τ_max, upper pheromone bound of Eq. (11).
    #[serde(default = "default_values::tau_max")]
    pub tau_max: f64,
    /// ρ_min, floor of the shrinking evaporation factor.
    #[serde(default = "default_values::rho_min")]
    pub rho_min: f64,
    /// τ(0), initial pheromone on every edge.
    #[serde(default = "default_values::tau0")]
    pub tau0: f64,
    /// X, weight of the path length in the index S of Eq. (7).
    #[serde(default = "default_values::x")]
    pub x: f64,
    /// Y, weight of the height standard deviation in S.
    #[serde(default = "default_values::y")]
    pub y: f64,
    /// Z, weight of the number of turns in S.
    #[serde(default = "default_values::z")]
    pub z: f64,
    /// a, weight of the distance to the goal in μ of Eq. (5).
    #[serde(default = "default_values::a")]
    pub a: f64,
    /// b, weight of the start-to-goal detour in μ of Eq. (5).
    #[serde(default = "default_values::b")]
    pub b: f64,
    /// σ, factor by which ρ shrinks each iteration, down to ρ_min (0 < σ ≤ 1).
    #[serde(default = "default_values::sigma")]
    pub sigma: f64,
    /// Refined only: how many ants' worth of pheromone (Q/S each) the best-so-far path deposits per iteration.
    #[serde(default = "default_values::elite")]
    pub elite: f64,
    /// Refined only: the path the colony starts from, as its best-so-far before any ant walks
    /// (unset: [`StartPath::LeastTurns`]; a mission with `smoothing: line-of-sight` leaves it
    /// unset as [`StartPath::None`], see [`StartPath`]). At DEM scale
    /// (`crate::planner::corridor::CORRIDOR_MIN_CELLS` cells or more) each piece's colony starts
    /// from the A* guide's piece, whatever this says.
    #[serde(default)]
    pub start_path: Option<StartPath>,
    /// Refined only: the colony stops once its best path has not improved for this many iterations
    /// in a row; 0 runs every iteration. Unset: `DEFAULT_STALL_ITERATIONS` when the colony starts
    /// from a known path (`start_path: least-turns`, or the guide's piece at DEM scale), which the
    /// ants rarely beat late (on the 30 × 30 maps, 1 seed of 60 finds a better S after iteration
    /// 10: in iteration 30, by 0.003 %); else 0.
    #[serde(default)]
    pub stall_iterations: Option<usize>,
}

/// `stall_iterations` when unset and the colony starts from a known path.
pub(crate) const DEFAULT_STALL_ITERATIONS: usize = 10;

/// What refined starts from (`start_path`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StartPath {
    /// The exact optimum of S without its height term, `x · length + z · turns`
    /// ([`crate::planner::turn_astar`]): the ants only ever improve on it. Its steps are ordered
    /// for the fewest turns, so on open ground it is an L of straight and diagonal steps: what
    /// `smoothing: none` flies, with the fewest waypoints.
    LeastTurns,
    /// Nothing: the colony's first iteration gives its first best. The ants' paths are as short
    /// but turn more, which line-of-sight smoothing flies straighter than an L.
    None,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        serde_yaml::from_str("{}").expect("every planner key has a default")
    }
}

/// Most ants per iteration (`ants`).
const MAX_ANTS: usize = 10_000;
/// Most iterations (`iterations`).
const MAX_ITERATIONS: usize = 10_000;
/// Most ant walks of one plan, `ants × iterations` (the paper's 50 × 30 is 1 500).
const MAX_WALKS: usize = 1_000_000;
/// Most `ants × iterations × cells` of one colony plan over a grid of `cells` cells: each walk may
/// visit every cell and each iteration updates the pheromone of every cell's moves, so this bounds the
/// planning time on large grids (50 × 30 over 200 × 200 cells is 6·10⁷).
const MAX_WORK: u64 = 20_000_000_000;

/// A planner parameter out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct ParamError {
    /// The parameter's key, e.g. `ants`.
    pub(crate) key: &'static str,
    /// What is wrong.
    pub(crate) reason: String,
}

impl PlannerConfig {
    /// α in force: the configured value, else 2 for improved and baseline and 1 for refined
    /// (chosen by the sweeps reported in the README).
    pub(crate) fn alpha(&self) -> f64 {
        self.alpha.unwrap_or(match self.algorithm {
            Algorithm::Refined => 1.0,
            _ => 2.0,
        })
    }

    /// β in force: the configured value, else 1 for improved and baseline and 3 for refined.
    pub(crate) fn beta(&self) -> f64 {
        self.beta.unwrap_or(match self.algorithm {
            Algorithm::Refined => 3.0,
            _ => 1.0,
        })
    }

    /// [`PlannerConfig::validate`], and for the colony algorithms the work bound over a grid of
    /// `cells` cells: `ants × iterations × cells ≤` [`MAX_WORK`].
    pub(crate) fn validate_for_grid(&self, cells: usize) -> Result<(), ParamError> {
        self.validate()?;
        if self.algorithm == Algorithm::Astar {
            return Ok(());
        }
        // ants × iterations ≤ 10⁶ and cells ≤ usize: the product fits u128.
        let work = (self.ants * self.iterations) as u128 * cells as u128;
        if work > u128::from(MAX_WORK) {
            return Err(ParamError {
                key: "ants",
                reason: format!(
                    "ants × iterations × cells = {} × {} × {cells} is more than {MAX_WORK}: fewer ants or iterations, or a smaller (cropped, downsampled) terrain",
                    self.ants, self.iterations
                ),
            });
        }
        Ok(())
    }

    /// Checks every range: 1 ≤ ants ≤ [`MAX_ANTS`], 1 ≤ iterations ≤ [`MAX_ITERATIONS`],
    /// ants × iterations ≤ [`MAX_WALKS`], finite positive constants, 0 < ρ_min ≤ ρ < 1,
    /// τ_min ≤ τ(0) ≤ τ_max.
    pub(crate) fn validate(&self) -> Result<(), ParamError> {
        let err = |key: &'static str, reason: &str| {
            Err(ParamError {
                key,
                reason: reason.into(),
            })
        };
        if self.ants == 0 {
            return err("ants", "must be at least 1");
        }
        if self.ants > MAX_ANTS {
            return err("ants", &format!("{} is more than {MAX_ANTS}", self.ants));
        }
        if self.iterations == 0 {
            return err("iterations", "must be at least 1");
        }
        if self.iterations > MAX_ITERATIONS {
            return err(
                "iterations",
                &format!("{} is more than {MAX_ITERATIONS}", self.iterations),
            );
        }
        if self.ants * self.iterations > MAX_WALKS {
            return err(
                "ants",
                &format!(
                    "ants × iterations = {} × {} is more than {MAX_WALKS} ant walks",
                    self.ants, self.iterations
                ),
            );
        }
        let finite_nonneg: [(&'static str, f64); 13] = [
            ("alpha", self.alpha()),
            ("beta", self.beta()),
            ("gamma1", self.gamma1),
            ("g1", self.g1),
            ("gamma2", self.gamma2),
            ("g2", self.g2),
            ("u", self.u),
            ("x", self.x),
            ("y", self.y),
            ("z", self.z),
            ("tau_min", self.tau_min),
            ("q", self.q),
            ("elite", self.elite),
        ];
        for (k, v) in finite_nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return err(k, "must be a finite number ≥ 0");
            }
        }
        for (k, v) in [("a", self.a), ("b", self.b), ("tau_max", self.tau_max)] {
            if !(v.is_finite() && v > 0.0) {
                return err(k, "must be a finite number > 0");
            }
        }
        if !(0.0..=1.0).contains(&self.theta) {
            return err("theta", "must be within 0..=1");
        }
        if !(self.rho > 0.0 && self.rho < 1.0) {
            return err("rho", "must be within 0 < rho < 1");
        }
        if !(self.rho_min > 0.0 && self.rho_min <= self.rho) {
            return err("rho_min", "must be within 0 < rho_min <= rho");
        }
        if !(self.sigma > 0.0 && self.sigma <= 1.0) {
            return err("sigma", "must be within 0 < sigma <= 1");
        }
        if self.tau_min > self.tau_max {
            return err("tau_min", "must not exceed tau_max");
        }
        if !(self.tau0.is_finite() && self.tau0 > 0.0) {
            return err("tau0", "must be a finite number > 0");
        }
        if self.x + self.y + self.z <= 0.0 {
            return err("x", "x, y and z cannot all be 0");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_1() {
        let p = PlannerConfig::default();
        assert_eq!((p.ants, p.iterations), (50, 30));
        assert_eq!((p.rho, p.q, p.gamma1, p.g1), (0.3, 100.0, 10.0, 1.0));
        assert_eq!((p.gamma2, p.g2, p.u, p.theta), (10.0, 1.0, 10.0, 0.5));
        assert_eq!(
            (p.tau_min, p.tau_max, p.rho_min, p.tau0),
            (10.0, 40.0, 0.2, 20.0)
        );
        assert_eq!((p.x, p.y, p.z), (1.0, 0.1, 0.1));
        p.validate().unwrap();
    }

    #[test]
    fn zero_ants_or_iterations_are_rejected() {
        let p = PlannerConfig {
            ants: 0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().key, "ants");
        let p = PlannerConfig {
            iterations: 0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().key, "iterations");
    }

    #[test]
    fn counts_are_bounded() {
        for (ants, iterations, key) in [
            (1_000_000_000, 30, "ants"),
            (50, 1_000_000_000, "iterations"),
            (5_000, 5_000, "ants"),
        ] {
            let p = PlannerConfig {
                ants,
                iterations,
                ..Default::default()
            };
            assert_eq!(p.validate().unwrap_err().key, key, "{ants} × {iterations}");
        }
        let p = PlannerConfig {
            ants: 1_000,
            iterations: 1_000,
            ..Default::default()
        };
        p.validate().unwrap();
        p.validate_for_grid(20_000).unwrap();
        let e = p.validate_for_grid(20_001).unwrap_err();
        assert!(e.reason.contains("× 20001 is more than"), "{e}");
        let astar = PlannerConfig {
            algorithm: Algorithm::Astar,
            ..p
        };
        astar.validate_for_grid(40_000_000).unwrap();
    }

    #[test]
    fn algorithm_names_round_trip() {
        for a in Algorithm::ALL {
            assert_eq!(a.name().parse::<Algorithm>().unwrap(), a);
        }
        assert!("aco".parse::<Algorithm>().is_err());
    }
}
