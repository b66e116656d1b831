//! Pheromone on the moves of the grid: the deposit Q/S of Eq. (8), evaporation of Eq. (9), the
//! bounds τ_min ≤ τ < τ_max of Eqs. (10)-(11) and the evaporation factor that shrinks by σ each
//! iteration down to ρ_min.

use crate::planner::moves::Direction;

/// Pheromone τ on each directed move (cell, direction), all starting at τ(0).
#[derive(Debug, Clone)]
pub(crate) struct Pheromone {
    tau: Vec<f64>,
    /// τ^α for each move, kept in step with `tau` so that an ant's step needs no power.
    tau_alpha: Vec<f64>,
    alpha: f64,
    delta: Vec<f64>,
}

/// The bounds of Eqs. (10)-(11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bounds {
    /// τ_min: no move's pheromone falls below it.
    pub(crate) min: f64,
    /// τ_max: no move's pheromone exceeds it.
    pub(crate) max: f64,
}

impl Pheromone {
    /// τ(0) = `tau0` on every move of a grid of `cells` cells; `alpha` is the exponent α of Eq. (6).
    pub(crate) fn new(cells: usize, tau0: f64, alpha: f64) -> Self {
        Self {
            tau: vec![tau0; cells * 8],
            tau_alpha: vec![tau0.powf(alpha); cells * 8],
            alpha,
            delta: vec![0.0; cells * 8],
        }
    }

    /// \[τ\]^α of the eight moves from cell index `i`, in [`Direction::ALL`] order.
    #[inline]
    pub(crate) fn weighted_row(&self, i: usize) -> &[f64; 8] {
        self.tau_alpha[i * 8..i * 8 + 8]
            .try_into()
            .expect("eight directions per cell")
    }

    /// \[τ\]^α of the move from cell index `i` in direction `d`: its pheromone factor in Eq. (6).
    #[inline]
    #[cfg(test)]
    fn weighted(&self, i: usize, d: Direction) -> f64 {
        self.tau_alpha[i * 8 + d.index()]
    }

    /// τ of the move from cell index `i` in direction `d`.
    #[inline]
    #[cfg(test)]
    pub(crate) fn get(&self, i: usize, d: Direction) -> f64 {
        self.tau[i * 8 + d.index()]
    }

    /// Eq. (8): adds Δτ = Q / S_k to every move of an ant's path (given as cell indices, start first),
    /// to be applied by the next [`Pheromone::update`]. `weight` scales the deposit (1 for an ant).
    pub(crate) fn deposit(&mut self, path: &[u32], dirs: &[Direction], amount: f64) {
        debug_assert_eq!(path.len(), dirs.len() + 1);
        for (i, d) in path.iter().zip(dirs) {
            self.delta[*i as usize * 8 + d.index()] += amount;
        }
    }

    /// Eq. (9): τ ← (1 − ρ)·τ + ΣΔτ, then, with `bounds`, clamps into [τ_min, τ_max] (Eqs. 10-11).
    pub(crate) fn update(&mut self, rho: f64, bounds: Option<Bounds>) {
        let keep = 1.0 - rho;
        let alpha = self.alpha;
        for ((t, d), ta) in self
            .tau
            .iter_mut()
            .zip(self.delta.iter_mut())
            .zip(self.tau_alpha.iter_mut())
        {
            *t = keep * *t + *d;
            *d = 0.0;
            if let Some(b) = bounds {
                *t = t.clamp(b.min, b.max);
            }
            *ta = crate::planner::transition::pow(*t, alpha);
        }
    }

    /// The largest τ on the grid (for diagnostics and tests).
    #[cfg(test)]
    pub(crate) fn max(&self) -> f64 {
        self.tau.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The smallest τ on the grid (for diagnostics and tests).
    #[cfg(test)]
    pub(crate) fn min(&self) -> f64 {
        self.tau.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// The evaporation factor after an iteration: σ·ρ when that stays above ρ_min, else ρ_min.
pub(crate) fn next_rho(rho: f64, sigma: f64, rho_min: f64) -> f64 {
    let shrunk = sigma * rho;
    if shrunk > rho_min {
        shrunk
    } else {
        rho_min
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eq8_9_deposit_and_evaporation() {
        let mut p = Pheromone::new(4, 20.0, 1.0);
        // Two ants walk 0 -E-> 1; S = 50 and 25, Q = 100: Δτ = 2 + 4.
        p.deposit(&[0, 1], &[Direction::East], 100.0 / 50.0);
        p.deposit(&[0, 1], &[Direction::East], 100.0 / 25.0);
        p.update(0.3, None);
        assert_relative_eq!(p.get(0, Direction::East), 0.7 * 20.0 + 6.0);
        assert_relative_eq!(p.get(0, Direction::South), 14.0);
        assert_relative_eq!(p.get(1, Direction::East), 14.0);
        let mut sq = Pheromone::new(1, 3.0, 2.0);
        assert_relative_eq!(sq.weighted(0, Direction::North), 9.0);
        sq.update(0.5, None);
        assert_relative_eq!(sq.weighted(0, Direction::North), 2.25);
    }

    #[test]
    fn eq10_11_bounds_hold() {
        let mut p = Pheromone::new(2, 20.0, 1.0);
        let b = Bounds {
            min: 10.0,
            max: 40.0,
        };
        p.deposit(&[0, 1], &[Direction::East], 1000.0);
        p.update(0.3, Some(b));
        assert_eq!(p.get(0, Direction::East), 40.0);
        for _ in 0..20 {
            p.update(0.3, Some(b));
        }
        assert_eq!((p.min(), p.max()), (10.0, 10.0));
        // Without bounds the untouched moves decay towards 0.
        let mut q = Pheromone::new(2, 20.0, 1.0);
        for _ in 0..20 {
            q.update(0.3, None);
        }
        assert!(q.max() < 0.02);
    }

    #[test]
    fn rho_shrinks_to_its_floor() {
        assert_relative_eq!(next_rho(0.3, 0.9, 0.2), 0.27);
        assert_relative_eq!(next_rho(0.21, 0.9, 0.2), 0.2);
        let mut rho = 0.3;
        for _ in 0..100 {
            rho = next_rho(rho, 0.95, 0.2);
        }
        assert_eq!(rho, 0.2);
    }
}
