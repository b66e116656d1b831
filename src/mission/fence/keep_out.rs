//! The fence's keep-out cells: the cells the planner must not use so that every leg keeps the
//! fence margin by construction, rather than being refused after the build.
//!
//! A cell is kept out of a zone when its closed square comes closer than `margin_m` to the
//! zone's wrong side ([`kept_out`]): for an exclusion zone, to the zone itself (a square inside
//! it is at distance 0); for an inclusion zone, to its outside. A leg between free cells stays
//! within the half-cell corridor of free cells (less the corridor's graze tolerance, see
//! [`crate::mission::corridor`]), so every point of it lies in a free square, and a free square
//! is at least `margin_m` from the zone's wrong side: the leg keeps the margin that
//! [`super::check`] then verifies on the built legs.
//!
//! Distances are taken on the fence's plane ([`super::geometry::Projection`], the one the check
//! and the autopilot use), from the squares' corners as the grid's georeference places them.
//!
//! Cost: a polygon's edges are walked in quarter-cell steps and only the cells within
//! `margin_m` + a cell of each step are measured (the band); every other cell of a row takes the
//! side of the previous one, so one point-in-polygon test is made per run of cells between band
//! cells, not per cell. A circle measures the cells of its bounding box. A [`Budget`] stops it.

use std::collections::HashSet;

use super::geometry::{self, Projection, Xy};
use super::{FenceShape, FenceZone};
use crate::geo::Georef;
use crate::planner::{Budget, Meter, Stopped};
use crate::terrain::{Cell, Grid};

/// Whether a cell whose square is at `distance_m` from a zone's wrong side is kept out at
/// `margin_m`: closer than the margin (at exactly the margin it is free, as the check passes a
/// leg at exactly the margin).
pub fn kept_out(distance_m: f64, margin_m: f64) -> bool {
    distance_m < margin_m
}

/// Blocks the cells of `grid` kept out of `zone` at `margin_m` (see the module), except
/// `exempt` (start and goal: their points are checked as home and the last waypoint are); returns
/// the cells it blocked (free before). A grid without a georeference is left alone.
pub fn block_kept_out(
    grid: &mut Grid,
    zone: &FenceZone,
    margin_m: f64,
    projection: &Projection,
    exempt: &[Cell],
    budget: &Budget,
) -> Result<Vec<Cell>, Stopped> {
    let Some(georef) = grid.georef().cloned() else {
        return Ok(Vec::new());
    };
    let squares = Squares {
        georef: &georef,
        pr: projection,
        rows: grid.rows(),
        cols: grid.cols(),
    };
    let mut work = Meter::new(budget, "fence keep-out cells");
    let out = match &zone.shape {
        FenceShape::Circle { center, radius_m } => circle_cells(
            &squares,
            projection.xy(*center),
            *radius_m,
            zone.inclusion,
            margin_m,
            &mut work,
        )?,
        FenceShape::Polygon { vertices } => {
            let poly: Vec<Xy> = vertices.iter().map(|p| projection.xy(*p)).collect();
            polygon_cells(&squares, &poly, zone.inclusion, margin_m, &mut work)?
        }
    };
    let mut blocked = Vec::new();
    for cell in out {
        if !exempt.contains(&cell) && !grid.is_blocked(cell) {
            grid.set_blocked(cell, true);
            blocked.push(cell);
        }
    }
    Ok(blocked)
}

/// The grid's cell squares on the fence's plane.
struct Squares<'a> {
    georef: &'a Georef,
    pr: &'a Projection,
    rows: usize,
    cols: usize,
}

impl Squares<'_> {
    /// The square of `cell`, corners in order around it.
    fn square(&self, cell: Cell) -> [Xy; 4] {
        let (r, c) = (cell.row as f64, cell.col as f64);
        [(r, c), (r, c + 1.0), (r + 1.0, c + 1.0), (r + 1.0, c)]
            .map(|(r, c)| self.pr.xy(self.georef.to_latlon(r, c)))
    }

    fn centre(&self, cell: Cell) -> Xy {
        self.pr.xy(self
            .georef
            .to_latlon(cell.row as f64 + 0.5, cell.col as f64 + 0.5))
    }

    /// The cells within `radius` cells of fractional cell coordinates (`r`, `c`), on the grid.
    fn around(&self, (r, c): (f64, f64), radius: f64) -> impl Iterator<Item = Cell> {
        let span = |x: f64, n: usize| {
            let lo = (x - radius).floor().max(0.0);
            let hi = (x + radius).floor().min(n as f64 - 1.0);
            if lo.is_finite() && hi.is_finite() && lo <= hi {
                lo as usize..hi as usize + 1
            } else {
                0..0
            }
        };
        let cols = span(c, self.cols);
        span(r, self.rows).flat_map(move |row| cols.clone().map(move |col| Cell::new(row, col)))
    }

    /// The smallest cell side, metres on the plane (from the grid's first cell).
    fn cell_m(&self) -> f64 {
        let s = self.square(Cell::new(0, 0));
        s[0].dist(s[1]).min(s[0].dist(s[3])).max(1e-3)
    }
}

/// Distance from the square to the point `p`, metres (0 inside).
fn square_point(sq: &[Xy; 4], p: Xy) -> f64 {
    if geometry::inside(sq, p) {
        return 0.0;
    }
    (0..4)
        .map(|i| geometry::point_segment(p, sq[i], sq[(i + 1) % 4]))
        .fold(f64::INFINITY, f64::min)
}

/// Distance from the square to the segment `a`–`b`, metres (0 when they meet).
fn square_segment(sq: &[Xy; 4], a: Xy, b: Xy) -> f64 {
    if geometry::inside(sq, a) {
        return 0.0;
    }
    geometry::segment_boundary(sq, a, b)
}

fn circle_cells(
    sq: &Squares<'_>,
    centre: Xy,
    radius_m: f64,
    inclusion: bool,
    margin_m: f64,
    work: &mut Meter<'_>,
) -> Result<Vec<Cell>, Stopped> {
    let mut out = Vec::new();
    let cells: Box<dyn Iterator<Item = Cell>> = if inclusion {
        Box::new((0..sq.rows).flat_map(|row| (0..sq.cols).map(move |col| Cell::new(row, col))))
    } else {
        let at = sq.georef.to_cell_coords(sq.pr.latlon(centre));
        Box::new(sq.around(at, (radius_m + margin_m) / sq.cell_m() + 2.0))
    };
    for cell in cells {
        work.add(1)?;
        let s = sq.square(cell);
        let distance_m = if inclusion {
            // The square's farthest point from the centre is a corner (a circle is convex).
            let far = s.iter().map(|p| p.dist(centre)).fold(0.0, f64::max);
            radius_m - far
        } else {
            square_point(&s, centre) - radius_m
        };
        if kept_out(distance_m, margin_m) {
            out.push(cell);
        }
    }
    Ok(out)
}

fn polygon_cells(
    sq: &Squares<'_>,
    poly: &[Xy],
    inclusion: bool,
    margin_m: f64,
    work: &mut Meter<'_>,
) -> Result<Vec<Cell>, Stopped> {
    // The band: every cell whose square comes closer than the margin to an edge (every cell an
    // edge crosses is at distance 0).
    let cell_m = sq.cell_m();
    let reach = margin_m / cell_m + 2.0;
    let mut measured = HashSet::new();
    let mut band = HashSet::new();
    // The band's bounding box (rows, then columns): a cell outside it is not in the band, which
    // spares the set a lookup for most cells of a large grid.
    let mut bounds: Option<[usize; 4]> = None;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let steps = (a.dist(b) / (0.25 * cell_m)).ceil().max(1.0) as usize;
        for s in 0..=steps {
            work.add(1)?;
            let t = s as f64 / steps as f64;
            let p = Xy {
                x: a.x + t * (b.x - a.x),
                y: a.y + t * (b.y - a.y),
            };
            let at = sq.georef.to_cell_coords(sq.pr.latlon(p));
            for cell in sq.around(at, reach) {
                if measured.insert(cell) {
                    work.add(1)?;
                    let s = sq.square(cell);
                    let d = (0..n)
                        .map(|k| square_segment(&s, poly[k], poly[(k + 1) % n]))
                        .fold(f64::INFINITY, f64::min);
                    if kept_out(d, margin_m) {
                        band.insert(cell);
                        let b = bounds.get_or_insert([cell.row, cell.row, cell.col, cell.col]);
                        *b = [
                            b[0].min(cell.row),
                            b[1].max(cell.row),
                            b[2].min(cell.col),
                            b[3].max(cell.col),
                        ];
                    }
                }
            }
        }
    }
    // Outside the band a run of cells along a row lies wholly on one side: one test per run.
    let mut out = Vec::new();
    for row in 0..sq.rows {
        let mut side: Option<bool> = None;
        for col in 0..sq.cols {
            let cell = Cell::new(row, col);
            let in_band = bounds.is_some_and(|[r0, r1, c0, c1]| {
                (r0..=r1).contains(&row) && (c0..=c1).contains(&col)
            }) && band.contains(&cell);
            if in_band {
                out.push(cell);
                side = None;
                continue;
            }
            let inside = match side {
                Some(s) => s,
                None => {
                    work.add(n)?;
                    geometry::inside(poly, sq.centre(cell))
                }
            };
            side = Some(inside);
            if inside != inclusion {
                out.push(cell);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::LatLon;

    const ORIGIN: LatLon = LatLon {
        lat_deg: 47.397697,
        lon_deg: 8.545660,
    };

    /// A flat 20 × 20 grid of 10 m cells whose north-west corner is ORIGIN.
    fn grid() -> Grid {
        let mut g = Grid::flat(20, 20);
        g.set_georef(Some(Georef::LocalTangent {
            origin: ORIGIN,
            cell_size_m: 10.0,
        }));
        g
    }

    fn pr() -> Projection {
        Projection::new(ORIGIN)
    }

    /// The plane point of the grid's fractional cell coordinates.
    fn xy(g: &Grid, row: f64, col: f64) -> Xy {
        pr().xy(g.georef().unwrap().to_latlon(row, col))
    }

    fn circle(inclusion: bool, centre: Xy, radius_m: f64) -> FenceZone {
        FenceZone {
            name: "c".into(),
            inclusion,
            shape: FenceShape::Circle {
                center: pr().latlon(centre),
                radius_m,
            },
        }
    }

    fn polygon(inclusion: bool, corners: &[Xy]) -> FenceZone {
        FenceZone {
            name: "p".into(),
            inclusion,
            shape: FenceShape::Polygon {
                vertices: corners.iter().map(|p| pr().latlon(*p)).collect(),
            },
        }
    }

    fn blocked(g: &Grid) -> Vec<Cell> {
        (0..g.rows())
            .flat_map(|r| (0..g.cols()).map(move |c| Cell::new(r, c)))
            .filter(|c| g.is_blocked(*c))
            .collect()
    }

    #[test]
    fn the_rule_keeps_out_just_under_the_margin_and_frees_at_it() {
        assert!(kept_out(1.99, 2.0));
        assert!(!kept_out(2.0, 2.0));
        assert!(kept_out(0.0, 0.01));
        assert!(!kept_out(0.0, 0.0));
    }

    #[test]
    fn an_exclusion_circle_keeps_out_the_cells_within_the_margin_of_it() {
        // A circle of 5 m whose edge is `gap` east of the east side of cell (10, 9).
        let g0 = grid();
        let east_side = xy(&g0, 10.5, 10.0);
        let run = |gap: f64| {
            let mut g = grid();
            let centre = Xy {
                x: east_side.x + gap + 5.0,
                y: east_side.y,
            };
            block_kept_out(
                &mut g,
                &circle(false, centre, 5.0),
                20.0,
                &pr(),
                &[],
                &Budget::unlimited(),
            )
            .unwrap();
            g.is_blocked(Cell::new(10, 9))
        };
        assert!(run(19.99), "0.01 m closer than the margin: kept out");
        assert!(!run(20.01), "beyond the margin: free");
    }

    #[test]
    fn an_exclusion_square_keeps_out_a_band_of_the_margin_around_it() {
        // A square covering cells (8..12, 8..12) exactly; margin 9.9 m: the ring of cells that
        // touches it (distance 0) is kept out, the next ring (10 m away) is not.
        let mut g = grid();
        let zone = polygon(
            false,
            &[
                xy(&g, 8.0, 8.0),
                xy(&g, 8.0, 12.0),
                xy(&g, 12.0, 12.0),
                xy(&g, 12.0, 8.0),
            ],
        );
        let n = block_kept_out(&mut g, &zone, 9.9, &pr(), &[], &Budget::unlimited()).unwrap();
        let b = blocked(&g);
        assert_eq!(n.len(), b.len());
        assert_eq!(b.len(), 36, "{b:?}");
        assert!(b
            .iter()
            .all(|c| (7..13).contains(&c.row) && (7..13).contains(&c.col)));
    }

    #[test]
    fn an_inclusion_polygon_keeps_out_its_outside_and_its_inner_band_but_not_the_exempt() {
        let mut g = grid();
        // Inclusion: cells (2..18, 2..18); margin 5 m keeps out the 1-cell inner ring.
        let zone = polygon(
            true,
            &[
                xy(&g, 2.0, 2.0),
                xy(&g, 18.0, 2.0),
                xy(&g, 18.0, 18.0),
                xy(&g, 2.0, 18.0),
            ],
        );
        let start = Cell::new(0, 0);
        block_kept_out(&mut g, &zone, 5.0, &pr(), &[start], &Budget::unlimited()).unwrap();
        assert!(!g.is_blocked(start), "exempt");
        assert!(g.is_blocked(Cell::new(0, 1)), "outside");
        assert!(
            g.is_blocked(Cell::new(2, 10)),
            "inside, touching the boundary"
        );
        assert!(
            !g.is_blocked(Cell::new(3, 10)),
            "inside, 10 m from the boundary"
        );
        assert!(!g.is_blocked(Cell::new(10, 10)));
        // Free: the 14 × 14 cells of (3..17, 3..17); the rest blocked but the start.
        assert_eq!(blocked(&g).len(), 400 - 14 * 14 - 1);
    }

    #[test]
    fn an_inclusion_circle_keeps_out_the_squares_reaching_past_its_inner_margin() {
        let mut g = grid();
        let centre = xy(&g, 10.0, 10.0);
        block_kept_out(
            &mut g,
            &circle(true, centre, 50.0),
            10.0,
            &pr(),
            &[],
            &Budget::unlimited(),
        )
        .unwrap();
        // Cell (9, 9): corners within 14.2 m of the centre: free. Cell (6, 9): its farthest
        // corner is 40.0 m north and 10 m west = 41.2 m > 40: kept out. Cell (7, 9): 31.6 m: free.
        assert!(!g.is_blocked(Cell::new(9, 9)));
        assert!(!g.is_blocked(Cell::new(7, 9)));
        assert!(g.is_blocked(Cell::new(6, 9)));
        assert!(g.is_blocked(Cell::new(0, 0)));
    }

    #[test]
    fn a_stopped_budget_stops_it() {
        let mut g = grid();
        let zone = circle(true, xy(&g, 10.0, 10.0), 50.0);
        let budget = Budget::time_limit(std::time::Duration::ZERO);
        std::thread::sleep(std::time::Duration::from_millis(2));
        // 400 cells are under one look at the budget: a large grid is needed to see it stop.
        let mut big = Grid::flat(200, 200);
        big.set_georef(g.georef().cloned());
        assert!(block_kept_out(&mut big, &zone, 1.0, &pr(), &[], &budget).is_err());
        assert!(block_kept_out(&mut g, &zone, 1.0, &pr(), &[], &Budget::unlimited()).is_ok());
    }
}
