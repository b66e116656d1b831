//! The adaptive heuristic function factor μ of Eq. (5), which weighs each candidate cell by how far it
//! is from the goal and how long a start → cell → goal path through it would be.

/// Eq. (5): μ_ij = 1 / (a · d_jE) + 1 / (b · (d_Aj + d_jE)), distances in cells.
///
/// At the goal itself (`d_je == 0`) μ is +∞: in Eq. (6) the goal then takes all the probability, so
/// an ant next to the goal always steps onto it.
pub(crate) fn adaptive_factor(d_aj: f64, d_je: f64, a: f64, b: f64) -> f64 {
    if d_je <= 0.0 {
        return f64::INFINITY;
    }
    1.0 / (a * d_je) + 1.0 / (b * (d_aj + d_je))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eq5_by_hand() {
        // d_Aj = 3, d_jE = 4, a = 1, b = 2: 1/4 + 1/(2·7).
        assert_relative_eq!(adaptive_factor(3.0, 4.0, 1.0, 2.0), 0.25 + 1.0 / 14.0);
        assert_relative_eq!(adaptive_factor(0.0, 10.0, 1.0, 1.0), 0.2);
        assert_eq!(adaptive_factor(5.0, 0.0, 1.0, 1.0), f64::INFINITY);
    }

    #[test]
    fn nearer_cells_score_higher() {
        assert!(adaptive_factor(2.0, 3.0, 1.0, 1.0) > adaptive_factor(2.0, 4.0, 1.0, 1.0));
        assert!(adaptive_factor(2.0, 3.0, 1.0, 1.0) > adaptive_factor(3.0, 3.0, 1.0, 1.0));
    }
}
