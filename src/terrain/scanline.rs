//! Scanline rasterising of closed polygons given as straight segments in fractional cell
//! coordinates (row, col): which cells of a `rows × cols` grid a polygon meets.
//!
//! A cell counts when its closed square meets the closed polygon: every cell a segment touches
//! (even along a cell border or at a corner, within [`EPS_CELLS`]) and every cell whose centre is
//! inside (even-odd rule). Together these are exactly the cells meeting the polygon: a cell that
//! meets it without touching its boundary lies wholly inside (its centre is inside) or wholly holds
//! it (the segments touch the cell).
//!
//! Segments are fed one at a time, in any order, and never stored: a segment marks the cells it
//! touches and toggles, on each row whose centre line it crosses, the first cell whose centre lies
//! east of the crossing; [`Scanline::finish`] runs along each row turning toggles into inside
//! spans. Memory is two layers of the grid's size; the work is the cells touched plus the rows each
//! segment crosses, whatever the segment's length or how far it runs off the grid.

/// Tolerance in cells: a point this close to a cell border counts as touching both cells.
const EPS_CELLS: f64 = 1e-9;

/// What a piece of boundary in a box can change ([`Scanline::reach`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reach {
    /// No cell: the piece may be left out.
    Nothing,
    /// Whole rows only: the straight segment between its ends stands for it.
    WholeRows,
    /// Cells of the grid: it must be followed closely.
    Cells,
}

/// A grid being rasterised: the cells touched so far and the row crossings.
#[derive(Debug)]
pub(crate) struct Scanline {
    rows: usize,
    cols: usize,
    /// Cells a segment touches, row-major.
    touched: Vec<bool>,
    /// `rows × cols`: parity flips at (row, col): centres from col eastwards change inside-ness.
    flips: Vec<bool>,
}

impl Scanline {
    /// An empty raster of `rows × cols` cells (the caller's grid, so its size is already bounded).
    pub(super) fn new(rows: usize, cols: usize) -> Scanline {
        Scanline {
            rows,
            cols,
            touched: vec![false; rows * cols],
            flips: vec![false; rows * cols],
        }
    }

    /// Adds the closed segment `a`–`b` (row, col) of a polygon's boundary. The segments of every
    /// ring must be added, each once, for [`Scanline::finish`] to tell inside from outside.
    pub(crate) fn add_segment(&mut self, a: (f64, f64), b: (f64, f64)) {
        self.mark_touched(a, b);
        self.flip_crossings(a, b);
    }

    /// What a piece of boundary lying wholly within the box `lo`–`hi` (row, col corners) can
    /// change: a box more than a cell north, south or east of the grid touches no cell and
    /// crosses no row centre line west of a cell centre; one more than a cell west touches no
    /// cell, and its crossings flip whole rows, so that only which rows it crosses matters (any
    /// path between its ends crosses each row line as often, modulo 2, as the straight one).
    pub(super) fn reach(&self, lo: (f64, f64), hi: (f64, f64)) -> Reach {
        if hi.0 < -1.0 || lo.0 > self.rows as f64 + 1.0 || lo.1 > self.cols as f64 + 1.0 {
            Reach::Nothing
        } else if hi.1 < -1.0 {
            Reach::WholeRows
        } else {
            Reach::Cells
        }
    }

    /// Marks every cell the closed segment `a`–`b` touches.
    fn mark_touched(&mut self, a: (f64, f64), b: (f64, f64)) {
        let Some((r_lo, r_hi)) = index_range(a.0.min(b.0), a.0.max(b.0), self.rows) else {
            return;
        };
        let dr = b.0 - a.0;
        for r in r_lo..=r_hi {
            // Part of the segment within the row band [r − ε, r + 1 + ε].
            let (band_lo, band_hi) = (r as f64 - EPS_CELLS, r as f64 + 1.0 + EPS_CELLS);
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
            if let Some((c_lo, c_hi)) = index_range(c0.min(c1), c0.max(c1), self.cols) {
                self.touched[r * self.cols + c_lo..=r * self.cols + c_hi].fill(true);
            }
        }
    }

    /// On each row centre line `y = r + 0.5` the segment crosses (half-open, so that a vertex on
    /// the line counts once), flips the first cell whose centre is east of the crossing.
    fn flip_crossings(&mut self, a: (f64, f64), b: (f64, f64)) {
        let (lo, hi) = (a.0.min(b.0), a.0.max(b.0));
        // Some centre line y = r + 0.5 with lo <= y < hi?
        if !(hi > 0.5 && lo <= self.rows as f64 - 0.5) {
            return;
        }
        // First row with r + 0.5 >= lo (one early, then the exact test below decides).
        let mut r = ((lo - 0.5).ceil() - 1.0).max(0.0) as usize;
        while r < self.rows {
            let y = r as f64 + 0.5;
            if y >= hi {
                break;
            }
            if (a.0 <= y) != (b.0 <= y) {
                let x = a.1 + (y - a.0) / (b.0 - a.0) * (b.1 - a.1);
                // Centres c + 0.5 > x. A centre exactly on the crossing is on the segment, so
                // touched anyway: which side it falls on here does not matter.
                let first = (x - 0.5).floor() + 1.0;
                if first < self.cols as f64 {
                    self.flips[r * self.cols + first.max(0.0) as usize] ^= true;
                }
            }
            r += 1;
        }
    }

    /// The cells the polygon meets, row-major: touched, or centre inside.
    pub(super) fn finish(mut self) -> Vec<bool> {
        for row in 0..self.rows {
            let range = row * self.cols..(row + 1) * self.cols;
            let mut inside = false;
            for (t, f) in self.touched[range.clone()]
                .iter_mut()
                .zip(&self.flips[range])
            {
                inside ^= *f;
                *t |= inside;
            }
        }
        self.touched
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn raster(rows: usize, cols: usize, ring: &[(f64, f64)]) -> Vec<bool> {
        let mut s = Scanline::new(rows, cols);
        for (i, a) in ring.iter().enumerate() {
            s.add_segment(*a, ring[(i + 1) % ring.len()]);
        }
        s.finish()
    }

    // The oracle, written apart from the code above: a closed cell square meets a closed simple
    // polygon iff a square corner is in or on the polygon, a polygon vertex is in the square, or
    // an edge of one crosses an edge of the other. Exact for the quarter-cell coordinates below.
    fn cross(o: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    }

    fn on_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> bool {
        cross(a, b, p) == 0.0
            && p.0 >= a.0.min(b.0)
            && p.0 <= a.0.max(b.0)
            && p.1 >= a.1.min(b.1)
            && p.1 <= a.1.max(b.1)
    }

    fn segments_cross(p: (f64, f64), q: (f64, f64), a: (f64, f64), b: (f64, f64)) -> bool {
        let (d1, d2) = (cross(a, b, p), cross(a, b, q));
        let (d3, d4) = (cross(p, q, a), cross(p, q, b));
        (d1 * d2 < 0.0 && d3 * d4 < 0.0)
            || on_segment(p, a, b)
            || on_segment(q, a, b)
            || on_segment(a, p, q)
            || on_segment(b, p, q)
    }

    fn in_or_on_polygon(p: (f64, f64), ring: &[(f64, f64)]) -> bool {
        let n = ring.len();
        let mut inside = false;
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            if on_segment(p, a, b) {
                return true;
            }
            // Ray towards +col.
            if (a.0 > p.0) != (b.0 > p.0) {
                let x = a.1 + (p.0 - a.0) * (b.1 - a.1) / (b.0 - a.0);
                if x > p.1 {
                    inside = !inside;
                }
            }
        }
        inside
    }

    fn oracle(rows: usize, cols: usize, ring: &[(f64, f64)]) -> Vec<bool> {
        let mut out = vec![false; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                let (y0, x0, y1, x1) = (r as f64, c as f64, r as f64 + 1.0, c as f64 + 1.0);
                let corners = [(y0, x0), (y0, x1), (y1, x1), (y1, x0)];
                let meets = corners.iter().any(|p| in_or_on_polygon(*p, ring))
                    || ring
                        .iter()
                        .any(|v| v.0 >= y0 && v.0 <= y1 && v.1 >= x0 && v.1 <= x1)
                    || (0..ring.len()).any(|i| {
                        (0..4).any(|k| {
                            segments_cross(
                                ring[i],
                                ring[(i + 1) % ring.len()],
                                corners[k],
                                corners[(k + 1) % 4],
                            )
                        })
                    });
                out[r * cols + c] = meets;
            }
        }
        out
    }

    /// Whether the ring (no repeated vertices) is simple: no two edges meet but neighbours at
    /// their shared vertex, and neighbours do not fold back.
    fn simple(ring: &[(f64, f64)]) -> bool {
        let n = ring.len();
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (ring[i], ring[(i + 1) % n]);
                let (c, d) = (ring[j], ring[(j + 1) % n]);
                if j == i + 1 || (i == 0 && j == n - 1) {
                    let (shared, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                    if cross(shared, p, q) == 0.0
                        && (on_segment(p, shared, q) || on_segment(q, shared, p))
                    {
                        return false;
                    }
                } else if segments_cross(a, b, c, d) {
                    return false;
                }
            }
        }
        true
    }

    /// Star-shaped rings around a centre (simple by construction, mostly), on quarter cells,
    /// reaching past the grid on every side.
    fn ring_strategy() -> impl Strategy<Value = Vec<(f64, f64)>> {
        (3usize..12, -8i32..48, -8i32..48).prop_flat_map(|(n, cr, cc)| {
            proptest::collection::vec((0u32..360, 1i32..40), n).prop_map(move |mut spokes| {
                spokes.sort_by_key(|s| s.0);
                spokes.dedup_by_key(|s| s.0);
                spokes
                    .iter()
                    .map(|(deg, len)| {
                        let t = f64::from(*deg).to_radians();
                        let q = |v: f64| (v * 4.0).round() / 4.0;
                        (
                            q(f64::from(cr) / 4.0 + f64::from(*len) * t.sin() / 4.0 * 2.0),
                            q(f64::from(cc) / 4.0 + f64::from(*len) * t.cos() / 4.0 * 2.0),
                        )
                    })
                    .collect()
            })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

        #[test]
        fn scanline_equals_the_per_cell_oracle(ring in ring_strategy()) {
            let mut ring = ring;
            ring.dedup();
            while ring.len() > 1 && ring.first() == ring.last() {
                ring.pop();
            }
            prop_assume!(ring.len() >= 3 && simple(&ring));
            let area2: f64 = (0..ring.len())
                .map(|i| cross((0.0, 0.0), ring[i], ring[(i + 1) % ring.len()]))
                .sum();
            prop_assume!(area2 != 0.0);
            prop_assert_eq!(raster(9, 11, &ring), oracle(9, 11, &ring), "ring {:?}", ring);
        }
    }

    #[test]
    fn a_segment_far_west_flips_whole_rows() {
        // A tall thin triangle whose west edge is far off the grid: every row it spans is inside
        // from column 0 up to its east edge at column 2.5.
        let ring = [(-0.25, -1e6), (3.25, 2.5), (-0.25, 2.5)];
        let got = raster(3, 4, &ring);
        assert_eq!(got, oracle(3, 4, &ring));
        assert!(got[4] && got[5] && got[6] && !got[7]);
    }
}
