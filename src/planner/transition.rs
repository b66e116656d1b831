//! The transition probability of Eq. (6) and the roulette wheel that samples it.

use rand::Rng;

/// One candidate's unnormalised weight in Eq. (6): \[τ_ij\]^α · \[η_ij\]^β · μ_ij (μ = 1 for the baseline).
#[inline]
pub(crate) fn weight(tau: f64, eta: f64, mu: f64, alpha: f64, beta: f64) -> f64 {
    pow(tau, alpha) * pow(eta, beta) * mu
}

/// x^e with fast paths for the small whole exponents that parameters usually take.
#[inline]
pub(crate) fn pow(x: f64, e: f64) -> f64 {
    if e == 1.0 {
        x
    } else if e == 2.0 {
        x * x
    } else if e == 3.0 {
        x * x * x
    } else if e == 0.0 {
        1.0
    } else if e.fract() == 0.0 && e.abs() <= 16.0 {
        x.powi(e as i32)
    } else {
        x.powf(e)
    }
}

/// Eq. (6) normalised: each weight divided by their sum.
#[cfg(test)]
fn probabilities(weights: &[f64]) -> Vec<f64> {
    let sum: f64 = weights.iter().sum();
    weights.iter().map(|w| w / sum).collect()
}

/// [`roulette`] for finite weights whose `sum` the caller already has (the ant's inner loop).
/// Degenerate sums (0, NaN, ∞) fall back to a uniform choice.
#[inline]
#[cfg(test)]
fn roulette_with_sum<R: Rng + ?Sized>(weights: &[f64], sum: f64, rng: &mut R) -> usize {
    if !(sum.is_finite() && sum > 0.0) {
        return rng.random_range(0..weights.len());
    }
    let mut x = rng.random::<f64>() * sum;
    for (i, w) in weights.iter().enumerate() {
        if x < *w {
            return i;
        }
        x -= w;
    }
    weights.iter().rposition(|w| *w > 0.0).unwrap_or(0)
}

/// [`roulette`] over the eight directions of one step, shaped for the ant's hot loop, where each
/// step waits on the one before: the prefix sums come from a three-level tree rather than a chain of
/// eight additions, and the choice is a count of comparisons rather than a loop of branches.
///
/// Bit k of `open` marks direction k as a candidate (`open` must not be 0); `weights[k]` is its
/// finite, non-negative weight and 0 for the others. One uniform number is drawn, as by
/// [`roulette_with_sum`], which this matches but for ties within rounding. Degenerate weights
/// (all 0, NaN, an overflowing sum) give a uniform choice among the candidates.
#[inline]
pub(crate) fn roulette_masked<R: Rng + ?Sized>(
    weights: &[f64; 8],
    open: u32,
    rng: &mut R,
) -> usize {
    debug_assert!(open != 0 && open < 256);
    let w = weights;
    let (p01, p23, p45, p67) = (w[0] + w[1], w[2] + w[3], w[4] + w[5], w[6] + w[7]);
    let p03 = p01 + p23;
    let p47 = p45 + p67;
    // c[k] = w[0] + … + w[k]; every c[k] adds to c[k-1]'s tree, so c never decreases and a zero
    // weight repeats its predecessor exactly: a candidate of weight 0 is never chosen.
    let c = [
        w[0],
        p01,
        p01 + w[2],
        p03,
        p03 + w[4],
        p03 + p45,
        p03 + (p45 + w[6]),
        p03 + p47,
    ];
    let sum = c[7];
    // Finite and positive (NaN fails both comparisons).
    if !(sum > 0.0 && sum < f64::INFINITY) {
        let nth = rng.random_range(0..open.count_ones() as usize);
        let mut bits = open;
        for _ in 0..nth {
            bits &= bits - 1;
        }
        return bits.trailing_zeros() as usize;
    }
    let x = rng.random::<f64>() * sum;
    // The c_k ≤ x form a prefix (c never decreases), so their count is the run of low ones.
    let le = c
        .iter()
        .enumerate()
        .fold(0u32, |m, (k, ck)| m | u32::from(*ck <= x) << k);
    let below = (!le).trailing_zeros() as usize;
    if below < 8 {
        return below;
    }
    // x rounded up to the sum: the last candidate of positive weight.
    (0..8).rev().find(|k| w[*k] > 0.0).unwrap_or(0)
}

/// Samples an index with probability proportional to `weights` (Eq. 6).
///
/// An infinite weight (μ at the goal) wins outright. If the weights carry no information (all zero,
/// or a NaN from degenerate parameters), the choice is uniform, so an ant never stalls.
/// `weights` must not be empty.
#[cfg(test)]
fn roulette<R: Rng + ?Sized>(weights: &[f64], rng: &mut R) -> usize {
    debug_assert!(!weights.is_empty());
    if let Some(i) = weights.iter().position(|w| w.is_infinite()) {
        return i;
    }
    roulette_with_sum(weights, weights.iter().sum(), rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn eq6_by_hand() {
        // τ = (20, 40), η = (2, 1), μ = (0.5, 1), α = 1, β = 2: weights 40 and 40 -> 1/2 each.
        let w = [
            weight(20.0, 2.0, 0.5, 1.0, 2.0),
            weight(40.0, 1.0, 1.0, 1.0, 2.0),
        ];
        assert_relative_eq!(w[0], 40.0);
        assert_relative_eq!(w[1], 40.0);
        let p = probabilities(&w);
        assert_relative_eq!(p[0], 0.5);
        // Non-integer exponents take powf.
        assert_relative_eq!(weight(4.0, 9.0, 1.0, 0.5, 0.5), 6.0);
    }

    #[test]
    fn roulette_follows_the_weights() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let w = [1.0, 3.0, 0.0];
        let mut counts = [0usize; 3];
        for _ in 0..40_000 {
            counts[roulette(&w, &mut rng)] += 1;
        }
        assert_eq!(counts[2], 0);
        let share = counts[1] as f64 / 40_000.0;
        assert!((share - 0.75).abs() < 0.01, "{share}");
    }

    #[test]
    fn masked_roulette_matches_the_scalar_one_draw_for_draw() {
        let mut gen = ChaCha8Rng::seed_from_u64(11);
        for case in 0..2_000 {
            let open: u32 = gen.random_range(1..256);
            let mut w = [0.0; 8];
            for (k, slot) in w.iter_mut().enumerate() {
                if open >> k & 1 == 1 {
                    // Some candidates weigh 0, and case 0 mod 7 makes all of them 0 (uniform).
                    *slot = if case % 7 == 0 || gen.random_bool(0.1) {
                        0.0
                    } else {
                        gen.random::<f64>() * 50.0
                    };
                }
            }
            let idx: Vec<usize> = (0..8).filter(|k| open >> k & 1 == 1).collect();
            let compact: Vec<f64> = idx.iter().map(|k| w[*k]).collect();
            let sum = compact.iter().sum::<f64>();
            let seed = gen.random::<u64>();
            let (mut r1, mut r2) = (
                ChaCha8Rng::seed_from_u64(seed),
                ChaCha8Rng::seed_from_u64(seed),
            );
            let a = roulette_masked(&w, open, &mut r1);
            let b = idx[roulette_with_sum(&compact, sum, &mut r2)];
            assert_eq!(a, b, "case {case}: open {open:08b} weights {w:?}");
            assert_eq!(r1.random::<u64>(), r2.random::<u64>(), "same draws");
        }
    }

    #[test]
    fn roulette_degenerate_weights() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(roulette(&[1.0, f64::INFINITY, 2.0], &mut rng), 1);
        for _ in 0..100 {
            assert!(roulette(&[0.0, 0.0], &mut rng) < 2);
            assert!(roulette(&[f64::NAN, 1.0], &mut rng) < 2);
        }
    }
}
