//! The seam rule of a tile set: adjacent SRTM tiles share their edge row or column (the samples on
//! the whole degree), and tiles of different releases disagree there (up to 174 m on the bundled
//! pair). A mosaic keeps one value per seam sample, chosen here, and one row or column for the seam:
//! never both copies.

/// What a seam sample becomes when two tiles hold it (`NaN` = a void in that tile): the higher of the
/// two values, so that the clearance above the mosaic holds above either tile's ground; a void yields
/// to a value, and two voids stay a void (filled, or an obstacle, as any void of the set).
fn seam_value(first_m: f64, second_m: f64) -> f64 {
    match (first_m.is_nan(), second_m.is_nan()) {
        (true, _) => second_m,
        (false, true) => first_m,
        (false, false) => first_m.max(second_m),
    }
}

/// What the seams of one load held, for the user's information.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct SeamReport {
    /// Seam samples that two tiles both held a value for (a corner shared by four tiles counts
    /// once per pair merged).
    pub(crate) compared: usize,
    /// Of those, the samples where the tiles disagreed.
    pub(crate) differing: usize,
    /// The largest disagreement, metres.
    max_difference_m: f64,
}

impl SeamReport {
    /// Merges `new_m` into the sample `kept_m` by [`seam_value`], counting a comparison.
    pub(crate) fn merge(&mut self, kept_m: &mut f64, new_m: f64) {
        if !kept_m.is_nan() && !new_m.is_nan() {
            self.compared += 1;
            let d = (*kept_m - new_m).abs();
            if d > 0.0 {
                self.differing += 1;
                self.max_difference_m = self.max_difference_m.max(d);
            }
        }
        *kept_m = seam_value(*kept_m, new_m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_higher_value_wins_and_a_void_yields() {
        assert_eq!(seam_value(100.0, 274.0), 274.0);
        assert_eq!(seam_value(274.0, 100.0), 274.0, "the order does not matter");
        assert_eq!(seam_value(-3.0, -3.0), -3.0);
        assert_eq!(seam_value(f64::NAN, 12.0), 12.0);
        assert_eq!(seam_value(12.0, f64::NAN), 12.0);
        assert!(seam_value(f64::NAN, f64::NAN).is_nan());
    }

    #[test]
    fn the_report_counts_what_two_tiles_held() {
        let mut r = SeamReport::default();
        let mut kept = f64::NAN;
        r.merge(&mut kept, 5.0);
        assert_eq!(
            (kept, r.compared),
            (5.0, 0),
            "a first value is no comparison"
        );
        r.merge(&mut kept, 5.0);
        assert_eq!((r.compared, r.differing), (1, 0));
        r.merge(&mut kept, 179.0);
        r.merge(&mut kept, f64::NAN);
        assert_eq!(kept, 179.0);
        assert_eq!((r.compared, r.differing), (2, 1));
        assert_eq!(r.max_difference_m, 174.0);
    }
}
