//! The multi-heuristic function η of Eq. (12) and its parts: the distance correction φ of Eq. (2),
//! the safety (straightness) function r of Eq. (3) and the smoothness function h of Eq. (4).
//!
//! The "adjacent grids" over which Eqs. (2)-(4) normalise are the feasible moves of Steps 1-4
//! ([`crate::planner::moves`]), and `J(allowed_i)` is their count. The tabu list only removes cells
//! from the choice in Eq. (6); it does not change the heuristic values.

use crate::planner::moves::Direction;
use crate::terrain::{Cell, Grid};

/// The paper's 0.001 in the denominators of Eqs. (2) and (4): keeps them finite when all neighbours tie.
const TIE_GUARD: f64 = 0.001;

/// Eq. (2): φ(i, j) = (dis_max − dis(j, E)) / (dis_max − dis_min + 0.001) · γ1 · g1.
///
/// `dist_to_goal` is dis(j, E) for neighbour j, `max`/`min` its extremes over the feasible neighbours of i.
/// The closest neighbour scores ≈ γ1·g1, the farthest 0.
fn distance_correction(dist_to_goal: f64, max: f64, min: f64, gamma1: f64, g1: f64) -> f64 {
    (max - dist_to_goal) / (max - min + TIE_GUARD) * gamma1 * g1
}

/// Where the ant came from, for the safety function of Eq. (3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Heading {
    /// The ant stands on the start cell: no previous direction.
    AtStart,
    /// The ant reached the current cell moving in this direction.
    Moving(Direction),
}

/// Eq. (3): the safety function r(i, j).
///
/// * u / J(allowed_i) at the start (no previous direction),
/// * θ·u when the step i→j keeps the direction v→i,
/// * (1 − θ)·u / J(allowed_i) when it turns.
fn safety(heading: Heading, step: Direction, allowed: usize, u: f64, theta: f64) -> f64 {
    let j = allowed.max(1) as f64;
    match heading {
        Heading::AtStart => u / j,
        Heading::Moving(d) if d == step => theta * u,
        Heading::Moving(_) => (1.0 - theta) * u / j,
    }
}

/// Eq. (4): h(i, j) = (h_max − |h(i) − h(j)|) / (h_max − h_min + 0.001) · γ2 + g2.
///
/// `climb_m` is |h(i) − h(j)|, `max`/`min` its extremes over the feasible neighbours of i (metres).
/// The gentlest step scores ≈ γ2 + g2, the steepest g2.
fn smoothness(climb_m: f64, max: f64, min: f64, gamma2: f64, g2: f64) -> f64 {
    (max - climb_m) / (max - min + TIE_GUARD) * gamma2 + g2
}

/// Eq. (12): η = 1/d(i, j) + φ + h + r. The baseline \[25\] omits the 1/d term (`with_inverse_distance = false`).
pub(crate) fn eta(d_cells: f64, phi: f64, h: f64, r: f64, with_inverse_distance: bool) -> f64 {
    let inv = if with_inverse_distance {
        1.0 / d_cells
    } else {
        0.0
    };
    inv + phi + h + r
}

/// The parameters Eqs. (2)-(4) and (12) need.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HeuristicParams {
    /// γ1 of Eq. (2).
    pub(crate) gamma1: f64,
    /// g1 of Eq. (2).
    pub(crate) g1: f64,
    /// γ2 of Eq. (4).
    pub(crate) gamma2: f64,
    /// g2 of Eq. (4).
    pub(crate) g2: f64,
    /// u of Eq. (3).
    pub(crate) u: f64,
    /// θ of Eq. (3).
    pub(crate) theta: f64,
    /// Whether η includes 1/d(i, j) (the improved algorithm) or not (the baseline).
    pub(crate) with_inverse_distance: bool,
}

/// One cell's feasible moves and their η, computed once per plan.
///
/// Everything in η except r depends only on (i, j); r takes one of three values per cell. So a cell
/// keeps, per direction, η for "straight on", "turning" and "at the start".
#[derive(Debug, Clone, Copy)]
pub(crate) struct CellHeuristic {
    /// The feasible moves as (direction, neighbour index, step length in cells), the first `count`.
    moves: [(Direction, u32, f64); 8],
    count: u8,
    /// Per direction: [η straight, η turning, η at start]; NaN for infeasible moves.
    eta: [[f64; 3]; 8],
}

impl CellHeuristic {
    /// The heuristics of cell index `i`, whose row of
    /// [`crate::planner::moves::neighbour_table`] is `next`;
    /// `dist_to_goal[j]` is the distance from cell j to the goal used by φ, in cells.
    pub(crate) fn new(
        grid: &Grid,
        i: usize,
        next: &[u32; 8],
        dist_to_goal: &[f64],
        p: &HeuristicParams,
    ) -> Self {
        let mut out = Self {
            moves: [(Direction::North, 0, 0.0); 8],
            count: 0,
            eta: [[f64::NAN; 3]; 8],
        };
        for (d, &j) in Direction::ALL.iter().zip(next) {
            if (j as usize) < grid.len() {
                out.moves[out.count as usize] = (*d, j, d.step_cells());
                out.count += 1;
            }
        }
        let cell = grid.cell_at(i);
        let mv = &out.moves[..out.count as usize];
        if mv.is_empty() {
            return out;
        }
        let (dmin, dmax) = min_max(mv.iter().map(|m| dist_to_goal[m.1 as usize]));
        let hi = grid.height_m(cell);
        let climbs = mv.iter().map(|m| (grid.heights()[m.1 as usize] - hi).abs());
        let (cmin, cmax) = min_max(climbs);
        let allowed = mv.len();
        for &(d, j, len) in mv {
            let phi = distance_correction(dist_to_goal[j as usize], dmax, dmin, p.gamma1, p.g1);
            let climb = (grid.heights()[j as usize] - hi).abs();
            let h = smoothness(climb, cmax, cmin, p.gamma2, p.g2);
            let base = eta(len, phi, h, 0.0, p.with_inverse_distance);
            out.eta[d.index()] = [
                base + safety(Heading::Moving(d), d, allowed, p.u, p.theta),
                base + (1.0 - p.theta) * p.u / allowed as f64,
                base + safety(Heading::AtStart, d, allowed, p.u, p.theta),
            ];
        }
        out
    }

    /// The feasible moves: (direction, neighbour index, step length in cells).
    #[inline]
    pub(crate) fn moves(&self) -> &[(Direction, u32, f64)] {
        &self.moves[..self.count as usize]
    }

    /// η(i, j) for the move in direction `step`, arriving with `heading`.
    #[inline]
    pub(crate) fn eta(&self, step: Direction, heading: Heading) -> f64 {
        let e = &self.eta[step.index()];
        match heading {
            Heading::Moving(d) if d == step => e[0],
            Heading::Moving(_) => e[1],
            Heading::AtStart => e[2],
        }
    }
}

fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// Euclidean distance in cells between two cell centres.
#[inline]
pub(crate) fn euclid(a: Cell, b: Cell) -> f64 {
    let dr = a.row as f64 - b.row as f64;
    let dc = a.col as f64 - b.col as f64;
    dr.hypot(dc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eq2_distance_correction_by_hand() {
        // Neighbour distances to the goal range over 5..7; the nearest gets (7-5)/(2.001)*10*1.
        assert_relative_eq!(
            distance_correction(5.0, 7.0, 5.0, 10.0, 1.0),
            9.995_002_498_750_625
        );
        assert_relative_eq!(distance_correction(7.0, 7.0, 5.0, 10.0, 1.0), 0.0);
        assert_relative_eq!(
            distance_correction(6.0, 7.0, 5.0, 10.0, 1.0),
            4.997_501_249_375_312
        );
        // All neighbours tie: the guard keeps it at 0, not NaN.
        assert_eq!(distance_correction(6.0, 6.0, 6.0, 10.0, 1.0), 0.0);
    }

    #[test]
    fn eq3_safety_by_hand() {
        // u = 10, θ = 0.5, 4 feasible neighbours.
        assert_relative_eq!(safety(Heading::AtStart, Direction::East, 4, 10.0, 0.5), 2.5);
        assert_relative_eq!(
            safety(
                Heading::Moving(Direction::East),
                Direction::East,
                4,
                10.0,
                0.5
            ),
            5.0
        );
        assert_relative_eq!(
            safety(
                Heading::Moving(Direction::East),
                Direction::South,
                4,
                10.0,
                0.5
            ),
            1.25
        );
    }

    #[test]
    fn eq4_smoothness_by_hand() {
        // Climbs range over 0..20 m: flat scores (20/20.001)*10+1, steepest 1.
        assert_relative_eq!(smoothness(0.0, 20.0, 0.0, 10.0, 1.0), 10.999_500_024_998_75);
        assert_relative_eq!(smoothness(20.0, 20.0, 0.0, 10.0, 1.0), 1.0);
        assert_relative_eq!(smoothness(5.0, 20.0, 0.0, 10.0, 1.0), 8.499_625_018_749_063);
    }

    #[test]
    fn eq12_sums_the_parts() {
        assert_relative_eq!(
            eta(2f64.sqrt(), 3.0, 4.0, 5.0, true),
            12.0 + 1.0 / 2f64.sqrt()
        );
        assert_relative_eq!(eta(2f64.sqrt(), 3.0, 4.0, 5.0, false), 12.0);
    }

    #[test]
    fn table_matches_the_formulas() {
        // 3x3 flat grid, goal at the south-east corner, ant in the centre.
        let g = Grid::flat(3, 3);
        let goal = Cell::new(2, 2);
        let dist: Vec<f64> = (0..9).map(|i| euclid(g.cell_at(i), goal)).collect();
        let p = HeuristicParams {
            gamma1: 10.0,
            g1: 1.0,
            gamma2: 10.0,
            g2: 1.0,
            u: 10.0,
            theta: 0.5,
            with_inverse_distance: true,
        };
        let centre = g.index(Cell::new(1, 1));
        let next = crate::planner::moves::neighbour_table(&g);
        let t = CellHeuristic::new(&g, centre, &next[centre], &dist, &p);
        assert_eq!(t.moves().len(), 8);
        // Towards the goal (SE): φ = (max − 0)/(max − 0 + 0.001)·10, flat so h = 0/0.001·10 + 1 = 1.
        let max = 8f64.sqrt();
        let phi = max / (max + 0.001) * 10.0;
        let expect = 1.0 / 2f64.sqrt() + phi + 1.0 + 5.0;
        assert_relative_eq!(
            t.eta(Direction::SouthEast, Heading::Moving(Direction::SouthEast)),
            expect
        );
        assert_relative_eq!(
            t.eta(Direction::SouthEast, Heading::AtStart),
            expect - 5.0 + 10.0 / 8.0
        );
    }
}
