//! Round numbers for axes and scale bars.

/// The largest "nice" value (1, 2 or 5 times a power of ten) not above `x`; `x` must be positive.
pub(crate) fn nice_floor(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let n = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    n * p
}

/// Evenly spaced round ticks covering `lo..=hi`, about `count` of them (at least the two ends' ticks).
pub(crate) fn ticks(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let step = nice_floor((hi - lo) / count.max(1) as f64);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A round distance in metres as a scale-bar label: `750 m`, `2 km`, `1.5 km`, `0.2 m`.
pub(crate) fn distance_label(m: f64) -> String {
    if m >= 1000.0 {
        format!("{} km", trim(m / 1000.0))
    } else {
        format!("{} m", trim(m))
    }
}

/// A measured length in metres: `518 m` below a kilometre, `46.39 km` above.
pub(crate) fn length_label(m: f64) -> String {
    if m >= 1000.0 {
        format!("{:.2} km", m / 1000.0)
    } else {
        format!("{m:.0} m")
    }
}

/// `v` with at most three decimals and no trailing zeros (hides binary noise such as 0.30000000004).
fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn nice_values() {
        assert_eq!(nice_floor(7.3), 5.0);
        assert_eq!(nice_floor(1999.0), 1000.0);
        assert_eq!(nice_floor(0.25), 0.2);
        assert_eq!(distance_label(2000.0), "2 km");
        assert_eq!(distance_label(500.0), "500 m");
        assert_eq!(distance_label(1500.0000000002), "1.5 km");
        assert_eq!(distance_label(0.2), "0.2 m");
        assert_eq!(length_label(46_389.3 + 6e-12), "46.39 km");
        assert_eq!(length_label(517.6), "518 m");
    }

    #[test]
    fn ticks_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(
            ticks(512.0, 1480.0, 4),
            vec![600.0, 800.0, 1000.0, 1200.0, 1400.0]
        );
    }

    proptest! {
        #[test]
        fn nice_floor_is_within_a_factor_of_two_and_a_half(x in 1e-6f64..1e9) {
            let n = nice_floor(x);
            prop_assert!(n <= x * (1.0 + 1e-12));
            prop_assert!(n * 2.5 >= x * (1.0 - 1e-12));
        }

        #[test]
        fn ticks_lie_inside_and_are_few(lo in -1e4f64..1e4, span in 1e-3f64..1e5, count in 1usize..10) {
            let t = ticks(lo, lo + span, count);
            prop_assert!(!t.is_empty());
            prop_assert!(t.len() <= 3 * count + 1);
            for v in t {
                prop_assert!(v >= lo - span * 1e-9 && v <= lo + span * (1.0 + 1e-9));
            }
        }
    }
}
