//! The default altitude profile (`altitude: {profile: energy}`): the least energy inside the
//! boxes of [`crate::mission::band`].
//!
//! The energy model, stated once: flying a profile costs cruise power × flight time plus the climb,
//! `m·g·Δh⁺/η` (mass, gravity, total climb, efficiency of turning electric power into height);
//! descending is nearly free (the rotors unload). A leg's time is the larger of horizontal
//! distance / horizontal speed and climb / climb speed (descent / descent speed), see
//! [`crate::mission::flight_time`]. So, whatever the values of `m`, `η` and the cruise power:
//!
//! * any climb beyond the least the boxes need is wasted twice (the energy of climbing, and no time
//!   saved: flying lower does not fly faster); descending into a valley to climb out again is the
//!   waste the `lowest` profile makes;
//! * among the profiles of least climb, the one that climbs no steeper than climb speed /
//!   horizontal speed and descends no steeper than descent speed / horizontal speed, where the band
//!   leaves room, adds no time to the horizontal time.
//!
//! The profile is built in three passes over the boxes (cut `k` at distance `s_k` along the path,
//! allowed altitudes `[lo_k, hi_k]`):
//!
//! 1. the lazy profile `x` ([`crate::mission::band`]): start at the first box's bottom, keep the
//!    altitude while the next box holds it, else move to its nearest edge: the least climb;
//! 2. climb early (backwards): `y_k = min(hi_k, max(x_k, y_{k+1} − g_up·(s_{k+1} − s_k)))`: a climb
//!    the lazy profile makes at a ridge is spread over the distance before it, at the gradient the
//!    vehicle climbs at full horizontal speed, where the top leaves room;
//! 3. descend to the goal (backwards from the goal's box bottom):
//!    `z_k = max(lo_k, min(y_k, z_{k+1} + g_dn·(s_{k+1} − s_k)))`: the vehicle comes down towards the
//!    goal while it cruises, instead of a long vertical descent over the goal.
//!
//! Each pass stays inside the boxes (`lo ≤ x ≤ y ≤ hi`, `lo ≤ z ≤ y`). Pass 3 never adds climb (a
//! rise of `z` is at most the rise of `y` at the same cut). Pass 2 may in rare cases (a top that
//! pinches the ramp); the profile then falls back to the profile of pass 1 with pass 3 applied, or to
//! the lazy profile itself, whichever is first to need no more climb than the lazy one. Without a
//! band and a ceiling, the result climbs to what the path needs and no higher, and never re-climbs.
//!
//! Waypoints: a profile that hugs the floor would need a waypoint at every cell boundary. Inside
//! each leg the result is therefore drawn as the fewest straight lines that stay in the boxes
//! ([`crate::mission::band`]'s funnel), each ending at the altitude nearest the profile above,
//! unless those lines need more than [`FUNNEL_SLACK`] more climb (then the exact profile, simplified
//! as the band's).

use crate::mission::band::{band_top, boxes, lazy, BandError, BandPoint};
use crate::mission::corridor::GridPoint;
use crate::terrain::Grid;

/// How much more climb than the least the straight lines of [`crate::mission::band`]'s funnel may
/// need (a fraction): in exchange for far fewer waypoints than a profile that hugs the floor.
const FUNNEL_SLACK: f64 = 0.02;

/// The gradients the vehicle flies without slowing down, metres of height per metre of distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gradients {
    /// Climb speed / horizontal speed.
    pub(crate) up: f64,
    /// Descent speed / horizontal speed.
    pub(crate) down: f64,
}

/// Total climb and total descent of a sequence of altitudes, metres.
fn climb_descent(alt: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let mut it = alt.into_iter();
    let Some(mut prev) = it.next() else {
        return (0.0, 0.0);
    };
    let (mut up, mut down) = (0.0, 0.0);
    for a in it {
        let d = a - prev;
        if d > 0.0 {
            up += d;
        } else {
            down -= d;
        }
        prev = a;
    }
    (up, down)
}

fn climb_early(bounds: &[(f64, f64)], s: &[f64], x: &[f64], g_up: f64) -> Vec<f64> {
    let mut y = x.to_vec();
    for k in (0..y.len().saturating_sub(1)).rev() {
        let ramp = y[k + 1] - g_up * (s[k + 1] - s[k]);
        y[k] = x[k].max(ramp).min(bounds[k].1);
    }
    y
}

fn descend_to_goal(bounds: &[(f64, f64)], s: &[f64], y: &[f64], g_dn: f64) -> Vec<f64> {
    let mut z = y.to_vec();
    let Some(last) = z.len().checked_sub(1) else {
        return z;
    };
    z[last] = bounds[last].0;
    for k in (0..last).rev() {
        let ramp = z[k + 1] + g_dn * (s[k + 1] - s[k]);
        z[k] = y[k].min(ramp).max(bounds[k].0);
    }
    z
}

/// The energy profile of the path through `points` (input waypoints in order, at least two): see the
/// module documentation. `max_agl_m` is the optional band's top above the ground directly below,
/// `ceiling_m` the optional `max_altitude_m`, both in metres; `cell_m` the (east-west, north-south)
/// size of a cell in metres, for distances along the path.
pub(crate) fn energy_profile(
    grid: &Grid,
    points: &[GridPoint],
    clearance_m: f64,
    max_agl_m: Option<f64>,
    ceiling_m: Option<f64>,
    cell_m: (f64, f64),
    gradients: Gradients,
) -> Result<Vec<BandPoint>, BandError> {
    let b = boxes(grid, points, clearance_m, band_top(max_agl_m, ceiling_m))?;
    let cuts = b.points(points);
    let mut s = Vec::with_capacity(cuts.len());
    let mut along = 0.0;
    for (k, p) in cuts.iter().enumerate() {
        if k > 0 {
            let q = cuts[k - 1];
            along += ((p.col - q.col) * cell_m.0).hypot((p.row - q.row) * cell_m.1);
        }
        s.push(along);
    }
    let x = lazy(&b.bounds);
    // Climb counted from the lazy take-off altitude, so that taking off higher counts as climb.
    let x0 = x[0];
    let climb_of = |alt: &mut dyn Iterator<Item = f64>| {
        let Some(first) = alt.next() else { return 0.0 };
        (first - x0).max(0.0) + climb_descent(std::iter::once(first).chain(alt)).0
    };
    let least = climb_of(&mut x.iter().copied());
    let y = climb_early(&b.bounds, &s, &x, gradients.up);
    let alt = [y, x.clone()]
        .into_iter()
        .map(|y| descend_to_goal(&b.bounds, &s, &y, gradients.down))
        .chain(std::iter::once(x))
        .find(|z| climb_of(&mut z.iter().copied()) <= least + 1e-6)
        .unwrap_or_else(|| lazy(&b.bounds));
    // Few waypoints: the funnel's straight lines near the profile, unless they climb more than
    // [`FUNNEL_SLACK`] over the least.
    let few = b.funnel(&alt, points);
    if climb_of(&mut few.iter().map(|p| p.alt_m)) <= least * (1.0 + FUNNEL_SLACK) + 1e-6 {
        return Ok(few);
    }
    Ok(b.profile(&alt, points))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::Cell;

    fn grid(rows: usize, cols: usize, h: Vec<f64>) -> Grid {
        Grid::new("t", rows, cols, h, vec![false; rows * cols], None).unwrap()
    }

    const G: Gradients = Gradients {
        up: 0.25,
        down: 0.15,
    };

    fn ends(cols: usize) -> [GridPoint; 2] {
        [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, cols - 1)),
        ]
    }

    /// The altitude of the profile at column `col` (a 1-row grid), by linear interpolation.
    fn alt_at(b: &[BandPoint], col: f64) -> f64 {
        for w in b.windows(2) {
            let (c0, c1) = (w[0].point.col, w[1].point.col);
            if (c0..=c1).contains(&col) && c1 > c0 {
                return w[0].alt_m + (w[1].alt_m - w[0].alt_m) * (col - c0) / (c1 - c0);
            }
        }
        b.last().unwrap().alt_m
    }

    #[test]
    fn a_valley_is_crossed_at_the_height_of_its_far_side_without_re_climbing() {
        // 600 m, a 400 m deep valley, then 800 m: the lowest profile dives; this one does not.
        let h: Vec<f64> = (0..41)
            .map(|k| match k {
                0..=9 => 600.0,
                10..=29 => 200.0,
                _ => 800.0,
            })
            .collect();
        let g = grid(1, 41, h);
        let b = energy_profile(&g, &ends(41), 30.0, None, None, (100.0, 100.0), G).unwrap();
        let alts: Vec<f64> = b.iter().map(|p| p.alt_m).collect();
        let (up, _) = climb_descent(alts.iter().copied());
        // Take-off at 630 m, and the 800 m side needs 830 m: 200 m of climb, once.
        assert!(up <= 200.0 * (1.0 + FUNNEL_SLACK) + 1e-6, "{alts:?}");
        assert!(up >= 200.0 - 1e-6, "{alts:?}");
        // Over the valley floor it stays at 630 m or above (no dive).
        assert!(alt_at(&b, 20.0) >= 630.0 - 1e-9, "{alts:?}");
        // Climbing starts before the far side, at most at the vehicle's gradient of 0.25.
        for w in b.windows(2) {
            let run = (w[1].point.col - w[0].point.col) * 100.0;
            assert!(w[1].alt_m - w[0].alt_m <= 0.25 * run + 1e-6, "{alts:?}");
        }
    }

    #[test]
    fn the_profile_comes_down_towards_a_low_goal() {
        // A 500 m ridge near the start, a long plain at 0 m to the goal.
        let h: Vec<f64> = (0..61).map(|k| if k == 3 { 500.0 } else { 0.0 }).collect();
        let g = grid(1, 61, h);
        let b = energy_profile(&g, &ends(61), 30.0, None, None, (100.0, 100.0), G).unwrap();
        let last = b.last().unwrap().alt_m;
        assert!(
            (last - 30.0).abs() < 1e-9,
            "ends at the goal's floor: {b:?}"
        );
        // The descent is no steeper than 0.15 where the plain leaves room.
        for w in b.windows(2).filter(|w| w[0].point.col >= 4.0) {
            let run = (w[1].point.col - w[0].point.col) * 100.0;
            assert!(w[0].alt_m - w[1].alt_m <= 0.15 * run + 1e-6, "{b:?}");
        }
    }

    #[test]
    fn with_a_band_it_follows_the_ground_only_as_the_band_forces() {
        let h: Vec<f64> = (0..21)
            .map(|k: i32| -(50.0 * k.min(20 - k) as f64).min(400.0))
            .collect();
        let g = grid(1, 21, h);
        let b = energy_profile(&g, &ends(21), 30.0, Some(120.0), None, (100.0, 100.0), G).unwrap();
        let lazy = crate::mission::band::band_profile(&g, &ends(21), 30.0, 120.0, None).unwrap();
        let up = climb_descent(b.iter().map(|p| p.alt_m)).0;
        let least = climb_descent(lazy.iter().map(|p| p.alt_m)).0;
        assert!(up <= least * (1.0 + FUNNEL_SLACK) + 1e-6, "{up} > {least}");
    }

    proptest::proptest! {
        /// Random terrain, paths and bands: the energy profile never needs more climb than the lazy
        /// (least-climb) profile of the same boxes, and stays within its boxes.
        #[test]
        fn never_more_climb_than_the_lazy_profile(
            heights in proptest::collection::vec(0.0f64..300.0, 36),
            pts in proptest::collection::vec((0usize..6, 0usize..6), 2..5),
            band in proptest::option::of(150.0f64..400.0),
        ) {
            let g = grid(6, 6, heights);
            let pts: Vec<GridPoint> =
                pts.iter().map(|&(r, c)| GridPoint::centre(Cell::new(r, c))).collect();
            let top = band_top(band, Some(900.0));
            if let Ok(bx) = boxes(&g, &pts, 30.0, top) {
                let least = climb_descent(lazy(&bx.bounds)).0;
                let e = energy_profile(&g, &pts, 30.0, band, Some(900.0), (30.0, 30.0), G).unwrap();
                let up = climb_descent(e.iter().map(|p| p.alt_m)).0;
                proptest::prop_assert!(up <= least * (1.0 + FUNNEL_SLACK) + 1e-6, "{} > {}", up, least);
                proptest::prop_assert!(e.iter().all(|p| p.alt_m <= 900.0 + 1e-9));
            }
        }
    }
}
