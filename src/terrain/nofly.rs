//! No-fly polygons (WGS84 degrees) rasterised onto a grid as obstacles.
//!
//! A cell is blocked when its closed area meets the closed polygon: every cell that a polygon edge
//! touches (even along a cell border or at a corner) and every cell whose centre is inside. Together
//! these are exactly the cells meeting the polygon, since a cell that meets it without touching its
//! boundary lies wholly inside (its centre is inside) or wholly holds it (the edges touch the cell).
//!
//! Edges are taken as the geodesic-like great-ellipse arcs between vertices, not as straight lines in the
//! grid's projection: each edge is densified to quarter-cell steps along the ECEF chord projected onto
//! the ellipsoid, so a long edge across a degree grid bulges the way it does on the ground.

use crate::geo::ecef::{ecef_to_geodetic, geodetic_to_ecef};
use crate::geo::{Georef, LatLon};
use crate::terrain::{Cell, Grid, TerrainError};

/// Tolerance in cells: a point this close to a cell border counts as touching both cells.
const EPS_CELLS: f64 = 1e-9;
/// Most densification steps per edge: bounds the work for polygons far larger than the grid.
const MAX_STEPS_PER_EDGE: usize = 100_000;
/// Most vertices of one polygon: bounds the self-intersection test (quadratic in the vertices).
pub const MAX_VERTICES: usize = 10_000;

/// Marks every cell whose area meets the polygon (WGS84 degrees) as an obstacle; returns how many
/// cells became obstacles. Needs a georeferenced grid.
///
/// The polygon is closed implicitly (the last vertex joins the first; repeating the first vertex at the
/// end is fine); it needs at least three distinct vertices (at most [`MAX_VERTICES`]) with finite
/// coordinates, latitudes in -90..=90. Refused, because the zone it meant cannot be told: a polygon
/// whose edges cross or touch each other, one with zero area, and one that does not touch the grid at
/// all (a zone meant for another terrain). A polygon partly outside the grid blocks the cells it covers.
pub fn rasterise_no_fly(grid: &mut Grid, polygon: &[LatLon]) -> Result<usize, TerrainError> {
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
    check_simple(&plane_of(&polygon))?;
    let ring = cell_space_ring(&georef, &polygon)?;
    let mut hit = vec![false; grid.len()];
    let (rows, cols) = (grid.rows(), grid.cols());
    for (i, a) in ring.iter().enumerate() {
        let b = ring[(i + 1) % ring.len()];
        mark_segment(&mut hit, rows, cols, *a, b);
    }
    fill_interior(&mut hit, rows, cols, &ring);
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
fn check_simple(v: &[(f64, f64)]) -> Result<(), TerrainError> {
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

/// The polygon in fractional cell coordinates (row, col), edges densified to quarter-cell steps.
fn cell_space_ring(georef: &Georef, polygon: &[LatLon]) -> Result<Vec<(f64, f64)>, TerrainError> {
    let mut ring = Vec::with_capacity(polygon.len());
    for (i, a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        let ca = to_cells(georef, *a, i)?;
        let cb = to_cells(georef, b, (i + 1) % polygon.len())?;
        let len_cells = (cb.0 - ca.0).hypot(cb.1 - ca.1);
        let steps = ((len_cells * 4.0).ceil() as usize).clamp(1, MAX_STEPS_PER_EDGE);
        ring.push(ca);
        if steps > 1 {
            let ea = geodetic_to_ecef(a.lat_deg, a.lon_deg, 0.0);
            let eb = geodetic_to_ecef(b.lat_deg, b.lon_deg, 0.0);
            for s in 1..steps {
                let t = s as f64 / steps as f64;
                let (lat_deg, lon_deg, _) = ecef_to_geodetic(&(ea + (eb - ea) * t));
                ring.push(to_cells(georef, LatLon { lat_deg, lon_deg }, i)?);
            }
        }
    }
    Ok(ring)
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

/// Clamped cell-index range `floor(lo − ε) ..= floor(hi + ε)` within `0..n`, or `None` if it misses.
fn index_range(lo: f64, hi: f64, n: usize) -> Option<(usize, usize)> {
    let a = (lo - EPS_CELLS).floor();
    let b = (hi + EPS_CELLS).floor();
    if b < 0.0 || a >= n as f64 {
        return None;
    }
    Some((a.max(0.0) as usize, b.min(n as f64 - 1.0) as usize))
}

/// Marks every cell the closed segment `a`–`b` (row, col) touches.
fn mark_segment(hit: &mut [bool], rows: usize, cols: usize, a: (f64, f64), b: (f64, f64)) {
    let Some((r_lo, r_hi)) = index_range(a.0.min(b.0), a.0.max(b.0), rows) else {
        return;
    };
    for r in r_lo..=r_hi {
        // Part of the segment within the row band [r − ε, r + 1 + ε].
        let (band_lo, band_hi) = (r as f64 - EPS_CELLS, r as f64 + 1.0 + EPS_CELLS);
        let dr = b.0 - a.0;
        let (t0, t1) = if dr.abs() < 1e-15 {
            (0.0, 1.0)
        } else {
            let ta = (band_lo - a.0) / dr;
            let tb = (band_hi - a.0) / dr;
            (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
        };
        if t0 > t1 {
            continue;
        }
        let c0 = a.1 + (b.1 - a.1) * t0;
        let c1 = a.1 + (b.1 - a.1) * t1;
        if let Some((c_lo, c_hi)) = index_range(c0.min(c1), c0.max(c1), cols) {
            for c in c_lo..=c_hi {
                hit[r * cols + c] = true;
            }
        }
    }
}

/// Marks every cell whose centre is inside the ring (even-odd rule), row by row.
fn fill_interior(hit: &mut [bool], rows: usize, cols: usize, ring: &[(f64, f64)]) {
    let mut xs: Vec<f64> = Vec::new();
    for r in 0..rows {
        let y = r as f64 + 0.5;
        xs.clear();
        for (i, a) in ring.iter().enumerate() {
            let b = ring[(i + 1) % ring.len()];
            // Half-open rule so a vertex on the scan line counts once.
            if (a.0 <= y) != (b.0 <= y) {
                xs.push(a.1 + (y - a.0) / (b.0 - a.0) * (b.1 - a.1));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Centres c + 0.5 within [x0, x1].
            let first = (pair[0] - 0.5).ceil().max(0.0);
            let last = (pair[1] - 0.5).floor().min(cols as f64 - 1.0);
            if first > last {
                continue;
            }
            for c in first as usize..=last as usize {
                hit[r * cols + c] = true;
            }
        }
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
