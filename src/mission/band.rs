//! Waypoint altitudes inside a height band over the terrain (`max_agl_m`), splitting legs where the
//! band forces the vehicle to follow the ground.
//!
//! Two limits hold at every point of every leg:
//!
//! * the floor: `clearance_m` above the highest terrain within half a cell (`corridor`), as
//!   `crate::mission::profile` keeps it;
//! * the band's top: at most `max_agl_m` above the ground directly below (and never above the
//!   ceiling `max_altitude_m`).
//!
//! Each leg is cut at every parameter where either limit changes: where a corridor cell starts or
//! stops being within half a cell, and where the leg passes from one cell to the next. Between two
//! cuts (a *piece*) both limits are constants, and the altitude is linear, so a piece is in the band
//! exactly when both of its ends are. Every cut thus gets a box `[lo, hi]`, the intersection of its two
//! pieces' limits; when a box is empty, no altitude satisfies both limits there and the leg is refused
//! with the cell and the numbers. A cut within [`MIN_CUT_GAP_M`] of either end of its leg is dropped
//! where the two pieces beside it can take one box (the higher floor, the lower top): no waypoint
//! then lands centimetres from a turn, and the joined limits are stricter than both.
//!
//! Altitudes are chosen lazily, which needs the least climb any profile in the boxes needs: take off to
//! the lowest altitude the first box allows, then keep the altitude as long as the next box holds it,
//! and climb (or descend) only to its nearest edge. Finally the cuts that a straight line between their
//! neighbours does not need are dropped again (within one leg only, so the path keeps its turns): what
//! stays are the waypoints where the band forces a change of gradient.
//!
//! Robustness: cut positions are later rounded to MAVLink's 1e-7° (under 1 cm) and altitudes rounded up
//! to the centimetre. The floor is therefore taken from a corridor slightly wider than the check's
//! (`FLOOR_RADIUS_CELLS`), the ground below from the cells within `GROUND_RADIUS_CELLS` of the leg,
//! and the top is lowered by `TOP_MARGIN_M`.

use crate::mission::corridor::{
    corridor, corridor_with_radius, CorridorCell, GridPoint, GRAZE_TOLERANCE_CELLS, MARGIN_CELLS,
};
use crate::terrain::{Cell, Grid};

/// Radius of the corridor the floor is taken from, cells: the check's corridor (half a cell less its
/// graze tolerance) plus room for the rounding of cut positions.
const FLOOR_RADIUS_CELLS: f64 = MARGIN_CELLS - GRAZE_TOLERANCE_CELLS + 0.005;
/// Cells within this distance of a leg count as "directly below" for the band's top, cells.
const GROUND_RADIUS_CELLS: f64 = 0.02;
/// The band's top above ground is lowered by this much, metres, so that rounding altitudes up to the
/// centimetre stays inside it (the ceiling is kept as the profile keeps it).
const TOP_MARGIN_M: f64 = 0.02;

/// A cut closer than this to either end of its leg (metres along the leg) is merged into the piece
/// beside it, the two pieces' limits joined (the higher floor, the lower top), when that leaves
/// room. A profile waypoint centimetres from a turn, with a step of altitude between them, is no
/// waypoint to fly: it lies inside the turn's acceptance radius (ArduCopter's WPNAV_RADIUS is 2 m
/// by default), so the vehicle would take the step as a vertical move at the turn.
pub const MIN_CUT_GAP_M: f64 = 3.0;

/// How far above the target profile [`Boxes::funnel`] may end a line, metres: enough to drop the
/// waypoints a centimetre-scale kink of the floor would need.
const FUNNEL_RISE_M: f64 = 0.5;

/// Why no profile fits in the band. Legs are 0-based here: leg `i` joins points `i` and `i + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum BandError {
    /// The corridor of leg `leg` reaches beyond the grid.
    LeavesGrid {
        /// 0-based leg index.
        leg: usize,
    },
    /// Somewhere on leg `leg` the floor is above the band's top.
    NoRoom {
        /// 0-based leg index.
        leg: usize,
        /// The ground that sets the floor and the ground that sets the top there.
        conflict: BandConflict,
    },
}

/// A place where no altitude fits in the band: the floor (clearance above the highest ground
/// within half a cell) is above the top (`max_agl_m` above the lowest ground directly below, or
/// the ceiling).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandConflict {
    /// The highest cell within half a cell there.
    pub high_cell: Cell,
    /// Its terrain, metres AMSL.
    pub high_terrain_m: f64,
    /// The lowest cell directly below there.
    pub low_cell: Cell,
    /// Its terrain, metres AMSL.
    pub low_terrain_m: f64,
    /// The floor there, metres AMSL.
    pub floor_m: f64,
    /// The band's top there (also capped by the ceiling), metres AMSL.
    pub top_m: f64,
}

/// One waypoint of a banded profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BandPoint {
    /// Where it is, fractional cell coordinates.
    pub(crate) point: GridPoint,
    /// Its altitude, metres AMSL.
    pub(crate) alt_m: f64,
    /// Whether it is one of the input points (a turn of the path), not a cut added inside a leg.
    pub(crate) corner: bool,
    /// The 0-based input leg it starts (the last point: the last leg).
    pub(crate) leg: usize,
}

/// The limits of one piece and where they come from.
#[derive(Debug, Clone, Copy)]
struct Piece {
    lo: f64,
    hi: f64,
    high: (Cell, f64),
    low: (Cell, f64),
}

/// A cut: leg, parameter on it, and whether it is an input point.
#[derive(Debug, Clone, Copy)]
struct Cut {
    leg: usize,
    t: f64,
    corner: bool,
}

/// The cuts (leg parameters, from 0 to 1) and pieces of the leg from `a` to `b`; with
/// `merge_near_ends`, the cuts within [`MIN_CUT_GAP_M`] of its ends are merged where they can be.
fn pieces_of_leg(
    grid: &Grid,
    a: GridPoint,
    b: GridPoint,
    clearance_m: f64,
    top_m: impl Fn(f64) -> f64,
    merge_near_ends: bool,
) -> Option<(Vec<f64>, Vec<Piece>)> {
    let (rows, cols) = (grid.rows(), grid.cols());
    let floor = corridor_with_radius(a, b, rows, cols, FLOOR_RADIUS_CELLS);
    let below = corridor_with_radius(a, b, rows, cols, GROUND_RADIUS_CELLS);
    // Off-grid cells of the slightly wider corridors are rounding room only: the grid's edge is the
    // check's corridor's business.
    let exact = corridor(a, b, rows, cols);
    if exact.leaves_grid {
        return None;
    }
    let mut ts: Vec<f64> = vec![0.0, 1.0];
    for cc in floor.cells.iter().chain(&below.cells) {
        ts.push(cc.t_enter.clamp(0.0, 1.0));
        ts.push(cc.t_exit.clamp(0.0, 1.0));
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup_by(|x, y| (*x - *y).abs() < 1e-12);
    let pieces = ts
        .windows(2)
        .map(|w| {
            let (s, e) = (w[0], w[1]);
            // Every interval end is a cut, so a cell covers a whole piece or none of its inside; a
            // cell touched at a single parameter (a corner) counts for the pieces on both sides.
            let touches = |c: &&CorridorCell| {
                let overlap = c.t_exit.min(e) - c.t_enter.max(s);
                if c.t_exit - c.t_enter <= 1e-12 {
                    overlap >= -1e-12
                } else {
                    overlap > 1e-12
                }
            };
            let high = floor
                .cells
                .iter()
                .filter(touches)
                .map(|c| (c.cell, grid.height_m(c.cell)))
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap_or((Cell::new(0, 0), f64::NEG_INFINITY));
            let low = below
                .cells
                .iter()
                .filter(touches)
                .map(|c| (c.cell, grid.height_m(c.cell)))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap_or((Cell::new(0, 0), f64::INFINITY));
            let hi = top_m(low.1);
            // A cell only in the rounding room (beyond the check's half cell) raises the floor no
            // higher than the top: it may be an obstacle (ground above the ceiling) that the path
            // keeps its half-cell margin from, and no altitude clears it under the ceiling.
            let exact_high = exact
                .cells
                .iter()
                .filter(touches)
                .map(|c| (c.cell, grid.height_m(c.cell)))
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap_or((Cell::new(0, 0), f64::NEG_INFINITY));
            let lo = (exact_high.1 + clearance_m).max((high.1 + clearance_m).min(hi));
            let high = if exact_high.1 + clearance_m >= lo {
                exact_high
            } else {
                high
            };
            Piece { lo, hi, high, low }
        })
        .collect();
    // Without a georeference there are no metres to measure (and no waypoints to fly).
    let gap = grid
        .cell_size_m()
        .filter(|_| merge_near_ends)
        .map_or(0.0, |(east_m, north_m)| {
            MIN_CUT_GAP_M / ((b.col - a.col) * east_m).hypot((b.row - a.row) * north_m)
        });
    let (ts, pieces) = merge_cuts_near_ends(ts, pieces, gap);
    Some((ts, pieces))
}

/// The limits that hold over both pieces (the higher floor, the lower top), if any altitude meets them.
fn join(p: &Piece, q: &Piece) -> Option<Piece> {
    let (lo, hi) = (p.lo.max(q.lo), p.hi.min(q.hi));
    (lo <= hi).then_some(Piece {
        lo,
        hi,
        high: if p.high.1 >= q.high.1 { p.high } else { q.high },
        low: if p.low.1 <= q.low.1 { p.low } else { q.low },
    })
}

/// Drops the inner cuts of a leg that lie less than `gap` (a leg parameter) from its start or its
/// end, joining the pieces on both sides of each ([`MIN_CUT_GAP_M`]); a cut whose pieces cannot
/// be joined stays. The joined limits are stricter than both, so any profile they allow was allowed.
fn merge_cuts_near_ends(
    mut ts: Vec<f64>,
    mut pieces: Vec<Piece>,
    gap: f64,
) -> (Vec<f64>, Vec<Piece>) {
    if !gap.is_finite() {
        return (ts, pieces);
    }
    while ts.len() > 2 && ts[1] - ts[0] < gap {
        let Some(j) = join(&pieces[0], &pieces[1]) else {
            break;
        };
        pieces.splice(0..2, [j]);
        ts.remove(1);
    }
    while ts.len() > 2 && ts[ts.len() - 1] - ts[ts.len() - 2] < gap {
        let n = pieces.len();
        let Some(j) = join(&pieces[n - 2], &pieces[n - 1]) else {
            break;
        };
        pieces.splice(n - 2..n, [j]);
        ts.remove(ts.len() - 2);
    }
    (ts, pieces)
}

/// Marks as obstacles the cells under which the band has no room: those with a neighbour (one of the
/// 8 cells within half a cell of any point above it) higher than its own terrain plus `max_agl_m`
/// less `clearance_m` (and [`TOP_MARGIN_M`]). A path that keeps the half-cell margin from every
/// obstacle then always has an altitude in the band: the planner goes around such cliffs instead of
/// the mission being refused. Returns how many cells became obstacles.
pub(crate) fn block_cliffs(grid: &mut Grid, clearance_m: f64, max_agl_m: f64) -> usize {
    let room = max_agl_m - clearance_m - TOP_MARGIN_M;
    let (rows, cols) = (grid.rows(), grid.cols());
    let mut cliffs = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let cell = Cell::new(r, c);
            if grid.is_blocked(cell) {
                continue;
            }
            let h = grid.height_m(cell);
            let high = (r.saturating_sub(1)..=(r + 1).min(rows - 1))
                .flat_map(|nr| {
                    (c.saturating_sub(1)..=(c + 1).min(cols - 1)).map(move |nc| (nr, nc))
                })
                .map(|(nr, nc)| grid.height_m(Cell::new(nr, nc)))
                .fold(h, f64::max);
            if high - h > room {
                cliffs.push(cell);
            }
        }
    }
    for &cell in &cliffs {
        grid.set_blocked(cell, true);
    }
    cliffs.len()
}

/// The boxes of a path: every cut with its `[lo, hi]` (metres AMSL) and the limits of the pieces
/// between cuts. Cut `k` lies between piece `k - 1` and piece `k`.
#[derive(Debug, Clone)]
pub(crate) struct Boxes {
    cuts: Vec<Cut>,
    pieces: Vec<Piece>,
    /// Per cut, the lowest and highest altitude allowed there, metres AMSL.
    pub(crate) bounds: Vec<(f64, f64)>,
}

impl Boxes {
    /// The cuts' positions, fractional cell coordinates.
    pub(crate) fn points(&self, points: &[GridPoint]) -> Vec<GridPoint> {
        (0..self.cuts.len())
            .map(|k| cut_point(&self.cuts, points, k))
            .collect()
    }

    /// The profile with altitude `alt[k]` at cut `k` (each inside its box), simplified: see
    /// [`band_profile`].
    pub(crate) fn profile(&self, alt: &[f64], points: &[GridPoint]) -> Vec<BandPoint> {
        simplify(&self.cuts, &self.pieces, alt, points)
    }

    /// A profile of few waypoints through (or just above) `target` (one altitude per cut, each
    /// inside its box): from each kept cut, the farthest cut of the same leg that one straight line
    /// from it reaches inside every piece in between (the funnel of feasible gradients) at the
    /// target's altitude there or at most [`FUNNEL_RISE_M`] above it. Corners are always kept. Every
    /// line stays inside the pieces' limits, as [`simplify`] keeps them; the climb exceeds the
    /// target's by at most [`FUNNEL_RISE_M`] per waypoint.
    pub(crate) fn funnel(&self, target: &[f64], points: &[GridPoint]) -> Vec<BandPoint> {
        let (cuts, pieces) = (&self.cuts, &self.pieces);
        let t_on = |j: usize, leg: usize| if cuts[j].leg == leg { cuts[j].t } else { 1.0 };
        let mut out = Vec::new();
        let (mut i, mut a) = (0, target[0]);
        loop {
            out.push(BandPoint {
                point: cut_point(cuts, points, i),
                alt_m: a,
                corner: cuts[i].corner,
                leg: cuts[i].leg,
            });
            if i + 1 >= cuts.len() {
                break;
            }
            let leg = cuts[i].leg;
            let ti = t_on(i, leg);
            let (mut smin, mut smax) = (f64::NEG_INFINITY, f64::INFINITY);
            let (blo, bhi) = self.bounds[i + 1];
            let (mut best_j, mut best_a) = (i + 1, target[i + 1].clamp(blo, bhi));
            for j in i + 1..cuts.len() {
                let p = &pieces[j - 1];
                let tj = t_on(j, leg);
                for t in [t_on(j - 1, leg), tj] {
                    let d = t - ti;
                    if d > 1e-12 {
                        smin = smin.max((p.lo - a) / d);
                        smax = smax.min((p.hi - a) / d);
                    }
                }
                if smin > smax {
                    break;
                }
                let d = tj - ti;
                let (blo, bhi) = self.bounds[j];
                let (elo, ehi) = ((a + smin * d).max(blo), (a + smax * d).min(bhi));
                // The line may end on the target or up to FUNNEL_RISE_M above it, never below.
                if elo <= ehi && target[j] <= ehi && target[j] + FUNNEL_RISE_M >= elo {
                    best_j = j;
                    best_a = target[j].max(elo);
                }
                if cuts[j].corner {
                    break;
                }
            }
            i = best_j;
            a = best_a;
        }
        out
    }
}

fn cut_point(cuts: &[Cut], points: &[GridPoint], k: usize) -> GridPoint {
    let c = cuts[k];
    if c.t == 1.0 {
        points[c.leg + 1]
    } else {
        points[c.leg].lerp(points[c.leg + 1], c.t)
    }
}

/// The boxes of the path through `points` (at least two) for the floor `clearance_m` above the
/// terrain within half a cell and the top `top_m(ground)` over the ground directly below (metres
/// AMSL): see the module documentation. Fails on the first empty box.
///
/// Cuts near the turns are merged ([`MIN_CUT_GAP_M`]) unless that leaves a box empty that was not:
/// a joined piece is stricter than both, and with its neighbour across a cut (or across a turn,
/// in the next leg) it may have no altitude in common; the boxes are then those without merging,
/// so merging never refuses a mission.
pub(crate) fn boxes(
    grid: &Grid,
    points: &[GridPoint],
    clearance_m: f64,
    top_m: impl Fn(f64) -> f64 + Copy,
) -> Result<Boxes, BandError> {
    boxes_with(grid, points, clearance_m, top_m, true)
        .or_else(|_| boxes_with(grid, points, clearance_m, top_m, false))
}

fn boxes_with(
    grid: &Grid,
    points: &[GridPoint],
    clearance_m: f64,
    top_m: impl Fn(f64) -> f64 + Copy,
    merge_near_turns: bool,
) -> Result<Boxes, BandError> {
    let mut cuts: Vec<Cut> = Vec::new();
    let mut pieces: Vec<Piece> = Vec::new();
    for (leg, w) in points.windows(2).enumerate() {
        let (ts, ps) = pieces_of_leg(grid, w[0], w[1], clearance_m, top_m, merge_near_turns)
            .ok_or(BandError::LeavesGrid { leg })?;
        for &t in &ts[..ts.len() - 1] {
            cuts.push(Cut {
                leg,
                t,
                corner: t == 0.0,
            });
        }
        pieces.extend(ps);
    }
    if let Some(last) = points.len().checked_sub(2) {
        cuts.push(Cut {
            leg: last,
            t: 1.0,
            corner: true,
        });
    }
    let no_room = |k: usize, p: &Piece, q: &Piece| {
        let (high, low) = if p.high.1 >= q.high.1 {
            (p.high, if p.low.1 <= q.low.1 { p.low } else { q.low })
        } else {
            (q.high, if p.low.1 <= q.low.1 { p.low } else { q.low })
        };
        BandError::NoRoom {
            leg: cuts[k].leg,
            conflict: BandConflict {
                high_cell: high.0,
                high_terrain_m: high.1,
                low_cell: low.0,
                low_terrain_m: low.1,
                floor_m: p.lo.max(q.lo),
                top_m: p.hi.min(q.hi),
            },
        }
    };
    let mut bounds = Vec::with_capacity(cuts.len());
    for k in 0..cuts.len() {
        let p = &pieces[k.saturating_sub(1)];
        let q = &pieces[k.min(pieces.len() - 1)];
        let (lo, hi) = (p.lo.max(q.lo), p.hi.min(q.hi));
        if lo > hi {
            return Err(no_room(k, p, q));
        }
        bounds.push((lo, hi));
    }
    Ok(Boxes {
        cuts,
        pieces,
        bounds,
    })
}

/// The lazy altitudes in `bounds`: start at the lowest altitude of the first box, then keep the
/// altitude while the next box holds it, else move to its nearest edge. This needs the least climb
/// of any profile in the boxes that starts at the first box's bottom.
pub(crate) fn lazy(bounds: &[(f64, f64)]) -> Vec<f64> {
    let mut alt: Vec<f64> = Vec::with_capacity(bounds.len());
    for &(lo, hi) in bounds {
        let prev = alt.last().copied().unwrap_or(lo);
        alt.push(f64::clamp(prev, lo, hi));
    }
    alt
}

/// The top of the band over ground `ground_m`: `max_agl_m` above it less [`TOP_MARGIN_M`], capped
/// by the ceiling; without a band, the ceiling or no limit.
pub(crate) fn band_top(
    max_agl_m: Option<f64>,
    ceiling_m: Option<f64>,
) -> impl Fn(f64) -> f64 + Copy {
    move |ground_m: f64| {
        let band = max_agl_m.map_or(f64::INFINITY, |m| ground_m + m - TOP_MARGIN_M);
        band.min(ceiling_m.unwrap_or(f64::INFINITY))
    }
}

/// The banded profile of the path through `points` (input waypoints in order, at least two): see the
/// module documentation. `max_agl_m` is the band's top above the ground directly below, `ceiling_m`
/// the optional `max_altitude_m`, both in metres.
pub(crate) fn band_profile(
    grid: &Grid,
    points: &[GridPoint],
    clearance_m: f64,
    max_agl_m: f64,
    ceiling_m: Option<f64>,
) -> Result<Vec<BandPoint>, BandError> {
    let b = boxes(
        grid,
        points,
        clearance_m,
        band_top(Some(max_agl_m), ceiling_m),
    )?;
    let alt = lazy(&b.bounds);
    Ok(b.profile(&alt, points))
}

/// Drops cuts inside a leg that the straight line between the kept neighbours does not need.
fn simplify(cuts: &[Cut], pieces: &[Piece], alt: &[f64], points: &[GridPoint]) -> Vec<BandPoint> {
    // The parameter of cut `j` on leg `leg` (a corner that starts the next leg ends this one).
    let t_on = |j: usize, leg: usize| if cuts[j].leg == leg { cuts[j].t } else { 1.0 };
    let fits = |i: usize, j: usize| {
        let leg = cuts[i].leg;
        let (ti, tj) = (t_on(i, leg), t_on(j, leg));
        let line = |t: f64| alt[i] + (alt[j] - alt[i]) * (t - ti) / (tj - ti);
        (i..j).all(|p| {
            let pc = &pieces[p];
            [t_on(p, leg), t_on(p + 1, leg)]
                .iter()
                .all(|&t| (pc.lo..=pc.hi).contains(&line(t)))
        })
    };
    let point = |k: usize| cut_point(cuts, points, k);
    let mut out = Vec::new();
    let mut i = 0;
    loop {
        out.push(BandPoint {
            point: point(i),
            alt_m: alt[i],
            corner: cuts[i].corner,
            leg: cuts[i].leg,
        });
        if i + 1 >= cuts.len() {
            break;
        }
        let mut j = i + 1;
        while !cuts[j].corner && j + 1 < cuts.len() && fits(i, j + 1) {
            j += 1;
        }
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: usize, cols: usize, h: Vec<f64>) -> Grid {
        Grid::new("t", rows, cols, h, vec![false; rows * cols], None).unwrap()
    }

    /// Samples the banded path densely: the lowest clearance (over the cells within half a cell) and
    /// the highest height above the cell directly below, independent of the band code.
    fn sample(g: &Grid, pts: &[BandPoint]) -> (f64, f64) {
        let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
        for w in pts.windows(2) {
            let n = 2000;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let p = w[0].point.lerp(w[1].point, t);
                let alt = w[0].alt_m + (w[1].alt_m - w[0].alt_m) * t;
                let below = g.height_m(Cell::new(p.row as usize, p.col as usize));
                high = high.max(alt - below);
                for r in 0..g.rows() {
                    for c in 0..g.cols() {
                        let dy = (r as f64 - p.row).max(p.row - (r as f64 + 1.0)).max(0.0);
                        let dx = (c as f64 - p.col).max(p.col - (c as f64 + 1.0)).max(0.0);
                        if dy.hypot(dx) < 0.49 {
                            low = low.min(alt - g.height_m(Cell::new(r, c)));
                        }
                    }
                }
            }
        }
        (low, high)
    }

    #[test]
    fn a_valley_is_followed_down_and_up_again() {
        // A valley 400 m deep in the middle of a 21-cell leg, its slopes 50 m a cell.
        let h: Vec<f64> = (0..21)
            .map(|k: i32| -(50.0 * k.min(20 - k) as f64).min(400.0))
            .collect();
        let g = grid(1, 21, h);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 20)),
        ];
        let b = band_profile(&g, &pts, 30.0, 120.0, None).unwrap();
        assert!(b.len() > 2, "the leg must be split: {b:?}");
        let (low, high) = sample(&g, &b);
        assert!(low >= 30.0 - 1e-6, "{low}");
        assert!(high <= 120.0 + 1e-6, "{high}");
        assert!(b.first().unwrap().corner && b.last().unwrap().corner);
    }

    #[test]
    fn a_cliff_taller_than_the_band_is_refused_with_its_cells() {
        let g = grid(1, 4, vec![0.0, 0.0, 500.0, 500.0]);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 3)),
        ];
        match band_profile(&g, &pts, 30.0, 120.0, None).unwrap_err() {
            BandError::NoRoom {
                leg,
                conflict:
                    BandConflict {
                        high_cell,
                        high_terrain_m,
                        low_cell,
                        low_terrain_m,
                        floor_m,
                        top_m,
                    },
            } => {
                assert_eq!(leg, 0);
                assert_eq!((high_cell.row, high_terrain_m), (0, 500.0));
                assert_eq!((low_cell.row, low_terrain_m), (0, 0.0));
                assert_eq!((floor_m, top_m), (530.0, 120.0 - TOP_MARGIN_M));
                assert!(floor_m > top_m, "{floor_m} {top_m}");
            }
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn cuts_next_to_a_turn_join_their_pieces_unless_no_altitude_meets_both() {
        let piece = |lo: f64, hi: f64| Piece {
            lo,
            hi,
            high: (Cell::new(0, 0), lo),
            low: (Cell::new(0, 0), lo),
        };
        // Cuts 0.01 after the start and 0.005 before the end; the middle one is far from both.
        let ts = vec![0.0, 0.01, 0.5, 0.995, 1.0];
        let pieces = vec![
            piece(10.0, 90.0),
            piece(20.0, 80.0),
            piece(15.0, 85.0),
            piece(30.0, 70.0),
        ];
        let (t, p) = merge_cuts_near_ends(ts.clone(), pieces.clone(), 0.02);
        assert_eq!(t, vec![0.0, 0.5, 1.0]);
        assert_eq!(
            (p[0].lo, p[0].hi),
            (20.0, 80.0),
            "the higher floor, the lower top"
        );
        assert_eq!((p[1].lo, p[1].hi), (30.0, 70.0));
        // A floor above the other piece's top: no altitude meets both, the cut stays.
        let tight = vec![
            piece(10.0, 25.0),
            piece(30.0, 80.0),
            piece(15.0, 85.0),
            piece(30.0, 70.0),
        ];
        let (t, _) = merge_cuts_near_ends(ts.clone(), tight, 0.02);
        assert_eq!(t, vec![0.0, 0.01, 0.5, 1.0]);
        // A gap of 0 (no georeference) changes nothing.
        assert_eq!(merge_cuts_near_ends(ts.clone(), pieces, 0.0).0, ts);
    }

    #[test]
    fn flat_ground_keeps_one_leg() {
        let g = grid(1, 8, vec![100.0; 8]);
        let pts = [
            GridPoint::centre(Cell::new(0, 0)),
            GridPoint::centre(Cell::new(0, 7)),
        ];
        let b = band_profile(&g, &pts, 30.0, 120.0, None).unwrap();
        assert_eq!(b.len(), 2, "{b:?}");
        assert!((b[0].alt_m - 130.0).abs() < 1e-9);
    }

    #[test]
    fn the_foot_of_a_cliff_becomes_an_obstacle() {
        let mut g = grid(1, 4, vec![0.0, 0.0, 500.0, 500.0]);
        assert_eq!(block_cliffs(&mut g, 30.0, 120.0), 1);
        assert!(g.is_blocked(Cell::new(0, 1)) && !g.is_blocked(Cell::new(0, 2)));
    }

    proptest::proptest! {
        /// Random terrain and paths: whenever a profile is returned, it is in the band everywhere.
        #[test]
        fn a_returned_profile_is_in_the_band(
            heights in proptest::collection::vec(0.0f64..150.0, 36),
            pts in proptest::collection::vec((0usize..6, 0usize..6), 2..5),
        ) {
            let g = grid(6, 6, heights);
            let pts: Vec<GridPoint> =
                pts.iter().map(|&(r, c)| GridPoint::centre(Cell::new(r, c))).collect();
            if let Ok(b) = band_profile(&g, &pts, 30.0, 200.0, None) {
                let (low, high) = sample(&g, &b);
                proptest::prop_assert!(low >= 30.0 - 1e-6, "{}", low);
                proptest::prop_assert!(high <= 200.0 + 1e-6, "{}", high);
            }
        }
    }

    proptest::proptest! {
        // A merge that would refuse a path is rare (one input in a few thousand): enough cases to
        // meet one.
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(8000))]

        /// The same on 6 m cells, where the 3 m around each turn merges cuts: the profile stays in
        /// the band, and merging never refuses a path that the boxes without it allow.
        #[test]
        fn merged_cuts_keep_the_profile_in_the_band_and_refuse_nothing(
            // Up to 190 m of relief under 170 m of room: some paths have none.
            heights in proptest::collection::vec(0.0f64..190.0, 36),
            pts in proptest::collection::vec((0usize..6, 0usize..6), 2..5),
        ) {
            let georef = crate::geo::Georef::LocalTangent {
                origin: crate::geo::LatLon { lat_deg: 46.5, lon_deg: 8.5 },
                cell_size_m: 6.0,
            };
            let g = Grid::new("t", 6, 6, heights, vec![false; 36], Some(georef)).unwrap();
            let pts: Vec<GridPoint> =
                pts.iter().map(|&(r, c)| GridPoint::centre(Cell::new(r, c))).collect();
            let top = band_top(Some(200.0), None);
            let plain = boxes_with(&g, &pts, 30.0, top, false);
            match band_profile(&g, &pts, 30.0, 200.0, None) {
                Ok(b) => {
                    let (low, high) = sample(&g, &b);
                    proptest::prop_assert!(low >= 30.0 - 1e-6, "{}", low);
                    proptest::prop_assert!(high <= 200.0 + 1e-6, "{}", high);
                }
                Err(e) => proptest::prop_assert!(plain.is_err(), "refused only when merged: {:?}", e),
            }
        }
    }
}
