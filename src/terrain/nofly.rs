//! No-fly polygons (WGS84 degrees) rasterised onto a grid as obstacles.
//!
//! A cell is blocked when its closed area meets the closed polygon: every cell that a polygon edge
//! touches (even along a cell border or at a corner) and every cell whose centre is inside. Together
//! these are exactly the cells meeting the polygon, since a cell that meets it without touching its
//! boundary lies wholly inside (its centre is inside) or wholly holds it (the edges touch the cell).
//!
//! Edges are taken as the geodesic-like great-ellipse arcs between vertices, not as straight lines in the
//! grid's projection: each edge is followed in quarter-cell steps along the ECEF chord projected onto
//! the ellipsoid, so a long edge across a degree grid bulges the way it does on the ground.
//!
//! Cost: the steps are taken only where the edge can touch a cell (within a cell of the grid); an
//! edge's stretches north, south or east of the grid are left out, and those west of it stand as one
//! straight segment (only the rows they cross matter), found by halving the edge's step range. The
//! cells themselves are marked by [`scanline`](super::scanline), so the work is about the edge
//! length within the grid plus the rows crossed, not the polygon's size, and the memory is two grid
//! layers. A [`Budget`] stops it.

use nalgebra::Vector3;

use crate::geo::ecef::{ecef_to_geodetic, geodetic_to_ecef};
use crate::geo::{Georef, LatLon};
use crate::planner::{Budget, Meter};
use crate::terrain::scanline::{Reach, Scanline};
use crate::terrain::{Cell, Grid, TerrainError};

/// Most vertices of one polygon: bounds the self-intersection test (quadratic in the vertices).
const MAX_VERTICES: usize = 10_000;

/// Marks every cell whose area meets the polygon (WGS84 degrees) as an obstacle; returns how many
/// cells became obstacles. Needs a georeferenced grid.
///
/// The polygon is closed implicitly (the last vertex joins the first; repeating the first vertex at the
/// end is fine); it needs at least three distinct vertices (at most `MAX_VERTICES`) with finite
/// coordinates, latitudes in -90..=90. Refused, because the zone it meant cannot be told: a polygon
/// whose edges cross or touch each other, one with zero area, and one that does not touch the grid at
/// all (a zone meant for another terrain). A polygon partly outside the grid blocks the cells it covers.
pub fn rasterise_no_fly(grid: &mut Grid, polygon: &[LatLon]) -> Result<usize, TerrainError> {
    rasterise_no_fly_within(grid, polygon, &Budget::unlimited())
}

/// [`rasterise_no_fly`] that stops at `budget` with [`TerrainError::Stopped`] (the grid is then
/// unchanged).
pub(crate) fn rasterise_no_fly_within(
    grid: &mut Grid,
    polygon: &[LatLon],
    budget: &Budget,
) -> Result<usize, TerrainError> {
    let georef = grid
        .georef()
        .cloned()
        .ok_or_else(|| TerrainError::NoGeoreference {
            what: "a no-fly polygon".into(),
        })?;
    validate(polygon)?;
    let polygon = without_repeats(polygon);
    let vertices = polygon
        .iter()
        .enumerate()
        .map(|(i, p)| to_cells(&georef, *p, i))
        .collect::<Result<Vec<_>, _>>()?;
    check_simple(&plane_of(&polygon), budget)?;
    let mut work = Meter::new(budget, "no-fly steps");
    let mut scan = Scanline::new(grid.rows(), grid.cols());
    for (i, a) in polygon.iter().enumerate() {
        let j = (i + 1) % polygon.len();
        let edge = Edge::new(&georef, *a, polygon[j], vertices[i], vertices[j], i);
        edge.follow(&mut scan, &mut work)?;
    }
    let hit = scan.finish();
    let (rows, cols) = (grid.rows(), grid.cols());
    if !hit.contains(&true) {
        let (r0, r1) = span(vertices.iter().map(|v| v.0));
        let (c0, c1) = span(vertices.iter().map(|v| v.1));
        return Err(TerrainError::NoFly {
            message: format!(
                "it does not touch the {rows}×{cols} grid (its vertices lie between rows {r0:.1} and {r1:.1}, columns {c0:.1} and {c1:.1}): is it meant for another terrain?"
            ),
        });
    }
    let mut n = 0;
    for (i, h) in hit.iter().enumerate() {
        if *h {
            let cell = Cell::new(i / cols, i % cols);
            if !grid.is_blocked(cell) {
                grid.set_blocked(cell, true);
                n += 1;
            }
        }
    }
    Ok(n)
}

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// The polygon without consecutive repeated vertices (the closing repeat of the first included).
fn without_repeats(polygon: &[LatLon]) -> Vec<LatLon> {
    let mut out: Vec<LatLon> = Vec::with_capacity(polygon.len());
    for p in polygon {
        if out.last() != Some(p) {
            out.push(*p);
        }
    }
    while out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

/// Twice the signed area of `a b c` (positive when counter-clockwise in (row, col)).
fn orient(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> f64 {
    (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
}

/// Whether `p`, collinear with `a b`, lies on the closed segment.
fn within(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> bool {
    p.0 >= a.0.min(b.0) && p.0 <= a.0.max(b.0) && p.1 >= a.1.min(b.1) && p.1 <= a.1.max(b.1)
}

/// Whether the closed segments `p1 p2` and `q1 q2` meet.
fn segments_meet(p1: (f64, f64), p2: (f64, f64), q1: (f64, f64), q2: (f64, f64)) -> bool {
    let d1 = orient(q1, q2, p1);
    let d2 = orient(q1, q2, p2);
    let d3 = orient(p1, p2, q1);
    let d4 = orient(p1, p2, q2);
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return true;
    }
    (d1 == 0.0 && within(q1, q2, p1))
        || (d2 == 0.0 && within(q1, q2, p2))
        || (d3 == 0.0 && within(p1, p2, q1))
        || (d4 == 0.0 && within(p1, p2, q2))
}

/// The vertices on a local plane as the user wrote them: (latitude, longitude east of the first
/// vertex × cos latitude), degrees, so that points on one parallel or meridian are exactly in line.
fn plane_of(polygon: &[LatLon]) -> Vec<(f64, f64)> {
    let p0 = polygon[0];
    let k = p0.lat_deg.to_radians().cos();
    polygon
        .iter()
        .map(|p| {
            let dlon = crate::geo::convert::wrap_lon_deg(p.lon_deg - p0.lon_deg);
            (p.lat_deg, dlon * k)
        })
        .collect()
}

/// Refuses a polygon (vertices on a plane, no repeats) with zero area or edges that cross.
fn check_simple(v: &[(f64, f64)], budget: &Budget) -> Result<(), TerrainError> {
    let n = v.len();
    // Zero area: every vertex within a billionth of the polygon's size of one line.
    let d2 = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2);
    let far = v
        .iter()
        .copied()
        .fold(v[0], |f, p| if d2(v[0], p) > d2(v[0], f) { p } else { f });
    let len = d2(v[0], far).sqrt();
    if len == 0.0
        || v.iter()
            .all(|p| orient(v[0], far, *p).abs() <= 1e-9 * len * len)
    {
        return Err(TerrainError::NoFly {
            message: "it has zero area (its vertices are on one line)".into(),
        });
    }
    for i in 0..n {
        // Quadratic: n − i pairs per row of the triangle.
        if i % 64 == 0 {
            budget.check(i * n, "no-fly edge pairs")?;
        }
        let (a, b) = (v[i], v[(i + 1) % n]);
        for j in i + 1..n {
            let (c, d) = (v[j], v[(j + 1) % n]);
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            let meet = if adjacent {
                // Neighbours share a vertex; they must not fold back over each other.
                let (shared, other_a, other_b) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                orient(other_a, shared, other_b) == 0.0
                    && (within(shared, other_a, other_b) || within(shared, other_b, other_a))
            } else {
                segments_meet(a, b, c, d)
            };
            if meet {
                return Err(TerrainError::NoFly {
                    message: format!(
                        "edge {i}→{} and edge {j}→{} cross or touch: the polygon must not intersect itself",
                        (i + 1) % n,
                        (j + 1) % n
                    ),
                });
            }
        }
    }
    Ok(())
}

fn validate(polygon: &[LatLon]) -> Result<(), TerrainError> {
    if polygon.len() > MAX_VERTICES {
        return Err(TerrainError::NoFly {
            message: format!("{} vertices: more than {MAX_VERTICES}", polygon.len()),
        });
    }
    for (i, p) in polygon.iter().enumerate() {
        if !p.lat_deg.is_finite() || !p.lon_deg.is_finite() || p.lat_deg.abs() > 90.0 {
            return Err(TerrainError::NoFly {
                message: format!(
                    "vertex {i} ({}, {}) is not a valid latitude/longitude",
                    p.lat_deg, p.lon_deg
                ),
            });
        }
    }
    let mut distinct: Vec<(f64, f64)> = Vec::new();
    for p in polygon {
        if !distinct.contains(&(p.lat_deg, p.lon_deg)) {
            distinct.push((p.lat_deg, p.lon_deg));
        }
        if distinct.len() >= 3 {
            return Ok(());
        }
    }
    Err(TerrainError::NoFly {
        message: format!("needs at least 3 distinct vertices, has {}", distinct.len()),
    })
}

/// One polygon edge as the great-ellipse arc between its vertices, in `steps` equal steps of the
/// ECEF chord (a quarter cell or less each): step `s` is the chord's point `s / steps` projected
/// onto the ellipsoid, in cell coordinates.
struct Edge<'a> {
    georef: &'a Georef,
    ea: Vector3<f64>,
    eb: Vector3<f64>,
    a: (f64, f64),
    b: (f64, f64),
    steps: u64,
    vertex: usize,
}

impl<'a> Edge<'a> {
    fn new(
        georef: &'a Georef,
        a: LatLon,
        b: LatLon,
        ca: (f64, f64),
        cb: (f64, f64),
        vertex: usize,
    ) -> Edge<'a> {
        let len_cells = (cb.0 - ca.0).hypot(cb.1 - ca.1);
        // At most 2^62 steps: an edge of a billion billion cells is a far larger polygon than
        // any grid, and the halving below stays within u64.
        let steps = (len_cells * 4.0).ceil().clamp(1.0, (1u64 << 62) as f64) as u64;
        Edge {
            georef,
            ea: geodetic_to_ecef(a.lat_deg, a.lon_deg, 0.0),
            eb: geodetic_to_ecef(b.lat_deg, b.lon_deg, 0.0),
            a: ca,
            b: cb,
            steps,
            vertex,
        }
    }

    fn point(&self, s: u64) -> Result<(f64, f64), TerrainError> {
        if s == 0 {
            return Ok(self.a);
        }
        if s == self.steps {
            return Ok(self.b);
        }
        let t = s as f64 / self.steps as f64;
        let (lat_deg, lon_deg, _) = ecef_to_geodetic(&(self.ea + (self.eb - self.ea) * t));
        to_cells(self.georef, LatLon { lat_deg, lon_deg }, self.vertex)
    }

    /// Feeds the edge's steps to `scan` where they can touch a cell, halving the step range
    /// elsewhere (see the module header).
    fn follow(&self, scan: &mut Scanline, work: &mut Meter) -> Result<(), TerrainError> {
        // Step ranges still to look at; a depth-first stack of at most 63 halvings × 2.
        let mut todo = vec![(0u64, self.a, self.steps, self.b)];
        while let Some((s0, p0, s1, p1)) = todo.pop() {
            work.add(1)?;
            if s1 - s0 == 1 {
                scan.add_segment(p0, p1);
                continue;
            }
            let sm = s0 + (s1 - s0) / 2;
            let pm = self.point(sm)?;
            // How far the arc strays from its chord, with room: the box holds the arc's piece.
            let bulge = (pm.0 - (p0.0 + p1.0) / 2.0).hypot(pm.1 - (p0.1 + p1.1) / 2.0);
            let margin = 2.0 * bulge + 1.0;
            let lo = (
                p0.0.min(p1.0).min(pm.0) - margin,
                p0.1.min(p1.1).min(pm.1) - margin,
            );
            let hi = (
                p0.0.max(p1.0).max(pm.0) + margin,
                p0.1.max(p1.1).max(pm.1) + margin,
            );
            match scan.reach(lo, hi) {
                Reach::Nothing => {}
                Reach::WholeRows => scan.add_segment(p0, p1),
                Reach::Cells => {
                    // The first half on top, so that the steps are fed in order.
                    todo.push((sm, pm, s1, p1));
                    todo.push((s0, p0, sm, pm));
                }
            }
        }
        Ok(())
    }
}

fn to_cells(georef: &Georef, p: LatLon, vertex: usize) -> Result<(f64, f64), TerrainError> {
    let (r, c) = georef.to_cell_coords(p);
    if r.is_finite() && c.is_finite() {
        Ok((r, c))
    } else {
        Err(TerrainError::NoFly {
            message: format!(
                "vertex {vertex} ({}, {}) is too far from the terrain to map onto its grid",
                p.lat_deg, p.lon_deg
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_10x10() -> Grid {
        let mut g = Grid::flat(10, 10);
        g.set_georef(Some(Georef::Geographic {
            nw_corner: LatLon {
                lat_deg: 1.0,
                lon_deg: 0.0,
            },
            cell_lat_deg: 0.1,
            cell_lon_deg: 0.1,
        }));
        g
    }

    fn ll(lat_deg: f64, lon_deg: f64) -> LatLon {
        LatLon { lat_deg, lon_deg }
    }

    fn blocked(g: &Grid) -> Vec<(usize, usize)> {
        (0..g.len())
            .filter(|i| g.obstacles()[*i])
            .map(|i| (i / g.cols(), i % g.cols()))
            .collect()
    }

    #[test]
    fn tiny_triangle_inside_one_cell_blocks_it() {
        let mut g = grid_10x10();
        // Inside cell (row 2, col 3): lat 0.8..0.7, lon 0.3..0.4.
        let n =
            rasterise_no_fly(&mut g, &[ll(0.75, 0.33), ll(0.76, 0.35), ll(0.74, 0.36)]).unwrap();
        assert_eq!(n, 1);
        assert_eq!(blocked(&g), vec![(2, 3)]);
    }

    #[test]
    fn square_covering_cell_parts_blocks_every_touched_cell() {
        let mut g = grid_10x10();
        // From lat 0.85 to 0.55 (rows 1..=4), lon 0.15 to 0.45 (cols 1..=4).
        let sq = [
            ll(0.85, 0.15),
            ll(0.85, 0.45),
            ll(0.55, 0.45),
            ll(0.55, 0.15),
        ];
        let n = rasterise_no_fly(&mut g, &sq).unwrap();
        assert_eq!(n, 16);
        let mut want = Vec::new();
        for r in 1..=4 {
            for c in 1..=4 {
                want.push((r, c));
            }
        }
        assert_eq!(blocked(&g), want);
        // A second pass adds nothing.
        assert_eq!(rasterise_no_fly(&mut g, &sq).unwrap(), 0);
    }

    #[test]
    fn polygon_bigger_than_the_grid_blocks_all() {
        let mut g = grid_10x10();
        let n = rasterise_no_fly(
            &mut g,
            &[ll(5.0, -5.0), ll(5.0, 5.0), ll(-5.0, 5.0), ll(-5.0, -5.0)],
        )
        .unwrap();
        assert_eq!(n, 100);
    }

    #[test]
    fn polygon_off_the_grid_is_an_error() {
        let mut g = grid_10x10();
        let e = rasterise_no_fly(&mut g, &[ll(3.0, 3.0), ll(3.0, 4.0), ll(2.0, 4.0)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not touch the 10×10 grid"), "{e}");
        assert_eq!(g.blocked_count(), 0);
    }

    #[test]
    fn polygon_partly_off_the_grid_blocks_its_part() {
        let mut g = grid_10x10();
        // Covers lat 0.95..1.5 (row 0 only) and lon -0.5..0.05 (col 0 only).
        let n = rasterise_no_fly(
            &mut g,
            &[ll(1.5, -0.5), ll(1.5, 0.05), ll(0.95, 0.05), ll(0.95, -0.5)],
        )
        .unwrap();
        assert_eq!(n, 1);
        assert_eq!(blocked(&g), vec![(0, 0)]);
    }

    #[test]
    fn self_intersecting_and_flat_polygons_are_errors() {
        let mut g = grid_10x10();
        // A bow tie.
        let e = rasterise_no_fly(
            &mut g,
            &[ll(0.8, 0.2), ll(0.8, 0.6), ll(0.4, 0.2), ll(0.4, 0.6)],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("must not intersect itself"), "{e}");
        // Three vertices on one line.
        let e = rasterise_no_fly(&mut g, &[ll(0.5, 0.1), ll(0.5, 0.3), ll(0.5, 0.6)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("zero area"), "{e}");
        // A spike folding back on itself.
        let e = rasterise_no_fly(
            &mut g,
            &[ll(0.8, 0.2), ll(0.8, 0.6), ll(0.8, 0.4), ll(0.4, 0.4)],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("must not intersect itself"), "{e}");
        assert_eq!(g.blocked_count(), 0);
        // A ring closed by repeating its first vertex is fine.
        let sq = [
            ll(0.85, 0.15),
            ll(0.85, 0.45),
            ll(0.55, 0.45),
            ll(0.55, 0.15),
            ll(0.85, 0.15),
        ];
        assert_eq!(rasterise_no_fly(&mut g, &sq).unwrap(), 16);
    }

    #[test]
    fn edge_along_a_cell_border_blocks_both_sides() {
        let mut g = grid_10x10();
        // A thin sliver whose north edge is exactly on the border between rows 4 and 5 (lat 0.5).
        let n = rasterise_no_fly(&mut g, &[ll(0.5, 0.25), ll(0.5, 0.35), ll(0.45, 0.3)]).unwrap();
        assert!(n >= 4, "{:?}", blocked(&g));
        assert!(g.is_blocked(Cell::new(4, 2)) && g.is_blocked(Cell::new(5, 2)));
    }

    /// Every step of every edge fed to the scanline, none left out: the reference the halving
    /// in [`Edge::follow`] must equal.
    fn every_step(grid: &Grid, polygon: &[LatLon]) -> Vec<bool> {
        let georef = grid.georef().unwrap();
        let mut scan = Scanline::new(grid.rows(), grid.cols());
        for (i, a) in polygon.iter().enumerate() {
            let j = (i + 1) % polygon.len();
            let (ca, cb) = (
                to_cells(georef, *a, i).unwrap(),
                to_cells(georef, polygon[j], j).unwrap(),
            );
            let edge = Edge::new(georef, *a, polygon[j], ca, cb, i);
            let mut prev = edge.point(0).unwrap();
            for s in 1..=edge.steps {
                let p = edge.point(s).unwrap();
                scan.add_segment(prev, p);
                prev = p;
            }
        }
        scan.finish()
    }

    #[test]
    fn leaving_out_the_steps_off_the_grid_changes_no_cell() {
        // Long edges far past every side of the grid, curved ones (east-west arcs at 60° bulge
        // poleward by many cells) among them, and short ones inside it.
        let polygons = [
            vec![
                ll(3.0, -2.0),
                ll(3.0, 0.55),
                ll(0.45, 0.55),
                ll(0.45, 2.0),
                ll(-2.0, 2.0),
                ll(-2.0, -2.0),
            ],
            vec![ll(0.95, -3.0), ll(0.37, 0.41), ll(0.05, 4.0), ll(-1.0, 0.2)],
            vec![
                ll(0.52, -1.0),
                ll(0.58, 0.33),
                ll(0.63, -0.9),
                ll(0.71, 0.77),
                ll(0.8, -1.0),
            ],
        ];
        for polygon in &polygons {
            let mut g = grid_10x10();
            rasterise_no_fly(&mut g, polygon).unwrap();
            assert_eq!(
                g.obstacles(),
                &every_step(&grid_10x10(), polygon)[..],
                "{polygon:?}"
            );
        }
        let mut high = Grid::flat(20, 30);
        high.set_georef(Some(Georef::Geographic {
            nw_corner: ll(60.2, 10.0),
            cell_lat_deg: 0.01,
            cell_lon_deg: 0.01,
        }));
        // Its north edge runs 5° along 60.1° N: the arc rises some 5 cells north of the chord.
        let polygon = [ll(60.1, 7.0), ll(60.1, 12.0), ll(59.5, 12.0), ll(59.5, 7.0)];
        let mut g = high.clone();
        rasterise_no_fly(&mut g, &polygon).unwrap();
        assert_eq!(g.obstacles(), &every_step(&high, &polygon)[..]);
        assert!(!g.is_blocked(Cell::new(0, 0)) && g.is_blocked(Cell::new(19, 0)));
    }

    #[test]
    fn the_budget_stops_a_comb_of_long_edges() {
        use std::sync::atomic::AtomicBool;
        use std::sync::Arc;
        // Five teeth from far south to far north of the grid, 150 cells long.
        let mut comb = vec![ll(-10.0, 0.0)];
        for k in 0..5 {
            let x = k as f64 / 5.0 + 0.02;
            comb.extend([
                ll(5.0, x),
                ll(5.0, x + 0.05),
                ll(-5.0, x + 0.05),
                ll(-5.0, x + 0.2),
            ]);
        }
        comb.pop();
        comb.push(ll(-10.0, 1.0));
        let mut g = grid_10x10();
        let flag = Arc::new(AtomicBool::new(true));
        let e = rasterise_no_fly_within(&mut g, &comb, &Budget::unlimited().with_stop(flag))
            .unwrap_err();
        assert!(matches!(e, TerrainError::Stopped(_)), "{e}");
        assert_eq!(g.blocked_count(), 0);
        let e = rasterise_no_fly_within(
            &mut g,
            &comb,
            &Budget::time_limit(std::time::Duration::ZERO),
        )
        .unwrap_err();
        assert!(e.to_string().contains("time limit 0 s"), "{e}");
        // Unlimited, the teeth block every other column.
        assert_eq!(rasterise_no_fly(&mut g, &comb).unwrap(), 50);
        assert!((0..10).all(|c| g.is_blocked(Cell::new(4, c)) == (c % 2 == 0)));
    }

    #[test]
    fn errors() {
        let mut g = Grid::flat(3, 3);
        assert!(matches!(
            rasterise_no_fly(&mut g, &[ll(0.0, 0.0), ll(0.0, 1.0), ll(1.0, 0.0)]),
            Err(TerrainError::NoGeoreference { .. })
        ));
        let mut g = grid_10x10();
        assert!(matches!(
            rasterise_no_fly(&mut g, &[ll(0.0, 0.0), ll(0.0, 1.0), ll(0.0, 1.0)]),
            Err(TerrainError::NoFly { .. })
        ));
        assert!(matches!(
            rasterise_no_fly(&mut g, &[ll(f64::NAN, 0.0), ll(0.0, 1.0), ll(1.0, 1.0)]),
            Err(TerrainError::NoFly { .. })
        ));
    }
}
