//! Waypoint altitudes that keep every point of every leg `clearance_m` above the terrain under it.
//!
//! The vehicle climbs or descends linearly between waypoints, so a leg's altitude at parameter `t`
//! is `(1 − t)·a + t·b` for end altitudes `a` and `b`. For every cell of the leg's half-cell
//! [`corridor`] the vehicle must be at least `terrain + clearance` high while it is over that cell,
//! i.e. at both ends of the cell's interval `[t_enter, t_exit]` (the altitude is linear, so the ends
//! bound the whole interval). Each such requirement is a linear constraint on the two end altitudes.
//!
//! The profile is built in one pass:
//!
//! 1. every waypoint starts at the height its own spot needs (the cells within half a cell of it);
//! 2. legs are visited in order; a leg whose constraints are not met (a ridge in its middle) has both
//!    ends raised by the smallest common amount that clears it. A common raise keeps the leg's climb
//!    gradient and minimises the larger of the two raises. When that would take an end above the
//!    ceiling (`max_altitude_m`), that end is set to the ceiling and the other end is raised just
//!    enough instead; the leg is impossible only when its terrain needs more than the ceiling itself.
//!
//! Raising a waypoint never breaks a leg that is already clear (all constraints only ask for
//! "high enough"), so one pass yields a safe profile.

use crate::mission::corridor::{corridor, GridPoint};
use crate::terrain::Grid;

/// Why no safe profile exists. Legs are 0-based here: leg `i` joins points `i` and `i + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ProfileError {
    /// The corridor of leg `leg` reaches beyond the grid.
    LeavesGrid {
        /// 0-based leg index.
        leg: usize,
    },
    /// The terrain under leg `leg` needs `needed_m` metres AMSL, above the ceiling.
    AboveCeiling {
        /// 0-based leg index.
        leg: usize,
        /// The altitude needed, metres AMSL.
        needed_m: f64,
        /// The highest terrain under the leg, metres AMSL.
        terrain_m: f64,
    },
}

/// One "at least `min_alt_m` at parameter `t`" requirement on a leg.
#[derive(Debug, Clone, Copy)]
struct Need {
    t: f64,
    min_alt_m: f64,
    terrain_m: f64,
}

fn leg_needs(grid: &Grid, a: GridPoint, b: GridPoint, clearance_m: f64) -> Option<Vec<Need>> {
    let cor = corridor(a, b, grid.rows(), grid.cols());
    if cor.leaves_grid {
        return None;
    }
    let mut needs = Vec::with_capacity(cor.cells.len() * 2);
    for cc in &cor.cells {
        let terrain_m = grid.height_m(cc.cell);
        let min_alt_m = terrain_m + clearance_m;
        needs.push(Need {
            t: cc.t_enter,
            min_alt_m,
            terrain_m,
        });
        if cc.t_exit != cc.t_enter {
            needs.push(Need {
                t: cc.t_exit,
                min_alt_m,
                terrain_m,
            });
        }
    }
    Some(needs)
}

fn shortfall(needs: &[Need], a: f64, b: f64) -> f64 {
    needs
        .iter()
        .map(|n| n.min_alt_m - ((1.0 - n.t) * a + n.t * b))
        .fold(0.0, f64::max)
}

/// The lowest altitude of one end that clears every need with the other end fixed.
/// `t_of_end` maps a need's parameter to the weight of the free end (t for the far end, 1 − t for the
/// near one).
fn min_end(needs: &[Need], fixed: f64, free_weight: impl Fn(f64) -> f64) -> f64 {
    let mut lo = f64::NEG_INFINITY;
    for n in needs {
        let w = free_weight(n.t);
        if w > 0.0 {
            lo = lo.max((n.min_alt_m - (1.0 - w) * fixed) / w);
        }
    }
    lo
}

/// Altitudes in metres AMSL for `points`, the waypoints of the path in order, such that every point of
/// every leg is at least `clearance_m` above the highest terrain within half a cell of it, and none is
/// above `ceiling_m` when given. See the module documentation for how.
pub(crate) fn safe_altitudes(
    grid: &Grid,
    points: &[GridPoint],
    clearance_m: f64,
    ceiling_m: Option<f64>,
) -> Result<Vec<f64>, ProfileError> {
    let n = points.len();
    let legs: Vec<Vec<Need>> = points
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            leg_needs(grid, w[0], w[1], clearance_m).ok_or(ProfileError::LeavesGrid { leg: i })
        })
        .collect::<Result<_, _>>()?;
    // The ceiling is impossible for a leg whose terrain alone needs more.
    if let Some(c) = ceiling_m {
        for (i, needs) in legs.iter().enumerate() {
            if let Some(worst) = needs
                .iter()
                .max_by(|x, y| x.min_alt_m.total_cmp(&y.min_alt_m))
            {
                if worst.min_alt_m > c {
                    return Err(ProfileError::AboveCeiling {
                        leg: i,
                        needed_m: worst.min_alt_m,
                        terrain_m: worst.terrain_m,
                    });
                }
            }
        }
    }
    // 1. What each waypoint's own spot needs (needs at t = 0 of its outgoing leg, t = 1 of its incoming).
    let mut alt = vec![f64::NEG_INFINITY; n];
    for (i, needs) in legs.iter().enumerate() {
        for need in needs {
            if need.t == 0.0 {
                alt[i] = alt[i].max(need.min_alt_m);
            }
            if need.t == 1.0 {
                alt[i + 1] = alt[i + 1].max(need.min_alt_m);
            }
        }
    }
    if n == 1 {
        let needs = leg_needs(grid, points[0], points[0], clearance_m)
            .ok_or(ProfileError::LeavesGrid { leg: 0 })?;
        alt[0] = needs
            .iter()
            .map(|n| n.min_alt_m)
            .fold(f64::NEG_INFINITY, f64::max);
    }
    // 2. Raise the ends of legs that a ridge in their middle still cuts.
    for (i, needs) in legs.iter().enumerate() {
        let (a, b) = (alt[i], alt[i + 1]);
        let delta = shortfall(needs, a, b);
        if delta <= 0.0 {
            continue;
        }
        let (mut na, mut nb) = (a + delta, b + delta);
        if let Some(c) = ceiling_m {
            if na > c {
                na = c;
                nb = min_end(needs, na, |t| t).max(b).min(c);
            } else if nb > c {
                nb = c;
                na = min_end(needs, nb, |t| 1.0 - t).max(a).min(c);
            }
        }
        alt[i] = na;
        alt[i + 1] = nb;
    }
    Ok(alt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::corridor::corridor;
    use crate::terrain::Cell;
    use proptest::prelude::*;

    fn grid(rows: usize, cols: usize, h: Vec<f64>) -> Grid {
        Grid::new("t", rows, cols, h, vec![false; rows * cols], None).unwrap()
    }

    /// Lowest clearance over every cell of every leg, by the definition (independent of the profile code).
    fn lowest_clearance(g: &Grid, pts: &[GridPoint], alt: &[f64]) -> f64 {
        let mut low = f64::INFINITY;
        for (i, w) in pts.windows(2).enumerate() {
            for cc in corridor(w[0], w[1], g.rows(), g.cols()).cells {
                for t in [cc.t_enter, cc.t_exit] {
                    let a = (1.0 - t) * alt[i] + t * alt[i + 1];
                    low = low.min(a - g.height_m(cc.cell));
                }
            }
        }
        low
    }

    #[test]
    fn flat_ground_gives_clearance_everywhere() {
        let g = grid(1, 5, vec![100.0; 5]);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 4)),
        ];
        assert_eq!(
            safe_altitudes(&g, &pts, 30.0, None).unwrap(),
            vec![130.0, 130.0]
        );
    }

    #[test]
    fn a_ridge_in_the_middle_raises_both_ends() {
        // Ends at 0 m, a 200 m ridge in the middle of a 9-cell leg.
        let mut h = vec![0.0; 9];
        h[4] = 200.0;
        let g = grid(1, 9, h);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 8)),
        ];
        let alt = safe_altitudes(&g, &pts, 30.0, None).unwrap();
        // Checking only the ends would give 30/30 m and hit the ridge.
        assert!(alt[0] >= 230.0 - 1e-9 && alt[1] >= 230.0 - 1e-9, "{alt:?}");
        assert!(lowest_clearance(&g, &pts, &alt) >= 30.0 - 1e-9);
    }

    #[test]
    fn a_climbing_leg_keeps_its_gradient() {
        // Ground rising from 0 to 800 m with a bump near the low end.
        let h: Vec<f64> = (0..9)
            .map(|k| if k == 2 { 500.0 } else { k as f64 * 100.0 })
            .collect();
        let g = grid(1, 9, h);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 8)),
        ];
        let alt = safe_altitudes(&g, &pts, 30.0, None).unwrap();
        assert!(lowest_clearance(&g, &pts, &alt) >= 30.0 - 1e-9);
        let (a0, b0) = (30.0, 830.0); // the floors at the two ends
        assert!(((alt[1] - alt[0]) - (b0 - a0)).abs() < 1e-9, "{alt:?}");
    }

    #[test]
    fn the_ceiling_redistributes_the_raise() {
        // A high end at 2400 m and a low end at 1000 m with a ridge near the low end: raising both ends
        // equally would break the 2500 m ceiling; raising the low end alone works.
        let mut h = vec![1000.0; 11];
        h[10] = 2370.0;
        h[2] = 1400.0;
        let g = grid(1, 11, h);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 10)),
        ];
        let alt = safe_altitudes(&g, &pts, 30.0, Some(2500.0)).unwrap();
        assert!(alt.iter().all(|&a| a <= 2500.0), "{alt:?}");
        assert!(lowest_clearance(&g, &pts, &alt) >= 30.0 - 1e-6, "{alt:?}");
    }

    #[test]
    fn terrain_above_the_ceiling_is_an_error_naming_the_leg() {
        let g = grid(1, 3, vec![0.0, 0.0, 600.0]);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 1)),
            GridPoint::centre(Cell::new(0, 2)),
        ];
        let e = safe_altitudes(&g, &pts, 30.0, Some(500.0)).unwrap_err();
        assert_eq!(
            e,
            ProfileError::AboveCeiling {
                leg: 1,
                needed_m: 630.0,
                terrain_m: 600.0
            }
        );
    }

    proptest! {
        /// On random terrain and random waypoints, every point of every leg clears the terrain.
        #[test]
        fn every_leg_clears_random_terrain(
            heights in proptest::collection::vec(0.0f64..3000.0, 64),
            pts in proptest::collection::vec((0usize..8, 0usize..8), 2..8),
            clearance in 0.0f64..100.0,
        ) {
            let g = grid(8, 8, heights);
            let pts: Vec<GridPoint> =
                pts.iter().map(|&(r, c)| GridPoint::centre(Cell::new(r, c))).collect();
            let alt = safe_altitudes(&g, &pts, clearance, None).unwrap();
            prop_assert!(lowest_clearance(&g, &pts, &alt) >= clearance - 1e-6);
        }

        /// With a ceiling that the terrain allows, the profile stays under it and still clears.
        #[test]
        fn ceiling_is_respected_when_possible(
            heights in proptest::collection::vec(0.0f64..1000.0, 64),
            pts in proptest::collection::vec((0usize..8, 0usize..8), 2..8),
        ) {
            let g = grid(8, 8, heights);
            let pts: Vec<GridPoint> =
                pts.iter().map(|&(r, c)| GridPoint::centre(Cell::new(r, c))).collect();
            let ceiling = 1030.0;
            let alt = safe_altitudes(&g, &pts, 30.0, Some(ceiling)).unwrap();
            prop_assert!(alt.iter().all(|&a| a <= ceiling + 1e-9));
            prop_assert!(lowest_clearance(&g, &pts, &alt) >= 30.0 - 1e-6);
        }
    }
}
