//! Colours: the hypsometric ramp for elevations, hill shading, and one colour per algorithm.

use crate::planner::Algorithm;
use crate::terrain::Grid;

/// An sRGB colour, 8 bits per channel.
type Rgb = [u8; 3];

/// Stops of the elevation ramp (fraction of the grid's height range, colour): lowland green, tan,
/// brown, then snow, in the manner of a topographic map.
const RAMP: [(f64, Rgb); 6] = [
    (0.00, [38, 115, 77]),
    (0.20, [120, 170, 90]),
    (0.45, [222, 214, 145]),
    (0.70, [176, 130, 85]),
    (0.88, [150, 120, 110]),
    (1.00, [245, 245, 245]),
];

/// Obstacles are drawn in this dark grey.
pub(crate) const OBSTACLE: Rgb = [40, 40, 46];

/// The colour of elevation fraction `t` (0 = lowest cell, 1 = highest); clamped.
pub(crate) fn ramp(t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    for w in RAMP.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
            let mix =
                |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
            return [mix(c0[0], c1[0]), mix(c0[1], c1[1]), mix(c0[2], c1[2])];
        }
    }
    RAMP[RAMP.len() - 1].1
}

/// `c` as `#rrggbb`.
pub(crate) fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The colour of an algorithm's path: strong hues that stand apart from the terrain ramp.
pub(crate) fn algorithm_colour(a: Algorithm) -> Rgb {
    match a {
        Algorithm::Improved => [214, 39, 40],
        Algorithm::Baseline => [31, 119, 180],
        Algorithm::Refined => [255, 127, 14],
        Algorithm::Astar => [148, 40, 189],
    }
}

/// The lowest and highest elevation of the free cells, metres AMSL (of all cells when every cell is
/// an obstacle): obstacles are drawn in their own colour, so the ramp spans the ground one can fly over.
pub(crate) fn height_range_m(grid: &Grid) -> (f64, f64) {
    let fold = |free_only: bool| {
        grid.heights()
            .iter()
            .zip(grid.obstacles())
            .filter(|(_, &b)| !(free_only && b))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (&h, _)| {
                (lo.min(h), hi.max(h))
            })
    };
    let free = fold(true);
    if free.0.is_finite() {
        free
    } else {
        fold(false)
    }
}

/// Lambertian hill shade of every cell in 0..=1 (light from the north-west, 45° up), from the
/// elevation gradient over cells of `cell_m` (east-west, north-south) metres. Flat ground is ~0.71.
fn hillshade(grid: &Grid, cell_m: (f64, f64)) -> Vec<f64> {
    let (rows, cols) = (grid.rows(), grid.cols());
    let h = grid.heights();
    let at = |r: usize, c: usize| h[r * cols + c];
    let (az, alt) = (315f64.to_radians(), 45f64.to_radians());
    // Light direction in (east, north, up).
    let light = (alt.cos() * az.sin(), alt.cos() * az.cos(), alt.sin());
    let mut out = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let (cw, ce) = (c.saturating_sub(1), (c + 1).min(cols - 1));
            let (rn, rs) = (r.saturating_sub(1), (r + 1).min(rows - 1));
            let dx = ((ce - cw) as f64 * cell_m.0).max(f64::MIN_POSITIVE);
            let dy = ((rs - rn) as f64 * cell_m.1).max(f64::MIN_POSITIVE);
            let dz_east = if ce > cw {
                (at(r, ce) - at(r, cw)) / dx
            } else {
                0.0
            };
            // Row numbers grow southwards: north gradient is (north - south).
            let dz_north = if rs > rn {
                (at(rn, c) - at(rs, c)) / dy
            } else {
                0.0
            };
            let n = (-dz_east, -dz_north, 1.0);
            let len = (n.0 * n.0 + n.1 * n.1 + n.2 * n.2).sqrt();
            let d = (n.0 * light.0 + n.1 * light.1 + n.2 * light.2) / len;
            out.push(d.clamp(0.0, 1.0));
        }
    }
    out
}

/// The terrain picture at one pixel per cell (row 0 on top), straight RGBA: the ramp colour of each
/// cell shaded by [`hillshade`], obstacles in [`OBSTACLE`].
pub(crate) fn terrain_rgba(grid: &Grid, cell_m: (f64, f64)) -> Vec<u8> {
    let (lo, hi) = height_range_m(grid);
    let span = hi - lo;
    let shade = hillshade(grid, cell_m);
    let mut out = Vec::with_capacity(grid.len() * 4);
    for (i, (&h, &blocked)) in grid.heights().iter().zip(grid.obstacles()).enumerate() {
        let rgb = if blocked {
            OBSTACLE
        } else {
            let base = ramp(if span > 0.0 { (h - lo) / span } else { 0.0 });
            // Flat ground (shade ~0.71) keeps its ramp colour; slopes lighten or darken.
            let k = (0.55 + 0.63 * shade[i]).clamp(0.5, 1.15);
            base.map(|v| (f64::from(v) * k).round().clamp(0.0, 255.0) as u8)
        };
        out.extend_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::Cell;

    #[test]
    fn the_ramp_runs_from_green_to_snow() {
        assert_eq!(ramp(0.0), RAMP[0].1);
        assert_eq!(ramp(1.0), [245, 245, 245]);
        assert_eq!(ramp(-3.0), ramp(0.0));
        assert_eq!(ramp(f64::NAN), ramp(0.0));
        assert_eq!(hex([255, 0, 16]), "#ff0010");
    }

    #[test]
    fn slopes_facing_the_light_are_brighter() {
        // Ground rising eastwards faces west, towards the north-west light: brighter than flat
        // ground, which is brighter than ground rising westwards.
        let rising_east = Grid::new(
            "e",
            3,
            3,
            vec![0., 10., 20., 0., 10., 20., 0., 10., 20.],
            vec![false; 9],
            None,
        )
        .unwrap();
        let rising_west = Grid::new(
            "w",
            3,
            3,
            vec![20., 10., 0., 20., 10., 0., 20., 10., 0.],
            vec![false; 9],
            None,
        )
        .unwrap();
        let flat = Grid::flat(3, 3);
        let e = hillshade(&rising_east, (10.0, 10.0))[4];
        let w = hillshade(&rising_west, (10.0, 10.0))[4];
        let f = hillshade(&flat, (10.0, 10.0))[4];
        assert!(e > f && f > w, "east-rising {e}, flat {f}, west-rising {w}");
    }

    #[test]
    fn the_range_ignores_obstacles() {
        let mut g = Grid::new("r", 1, 3, vec![100.0, 200.0, 900.0], vec![false; 3], None).unwrap();
        assert_eq!(height_range_m(&g), (100.0, 900.0));
        g.set_blocked(Cell::new(0, 2), true);
        assert_eq!(height_range_m(&g), (100.0, 200.0));
        for c in 0..3 {
            g.set_blocked(Cell::new(0, c), true);
        }
        assert_eq!(height_range_m(&g), (100.0, 900.0));
    }

    #[test]
    fn obstacles_are_dark_and_every_pixel_is_opaque() {
        let mut g = Grid::flat(2, 3);
        g.set_blocked(Cell::new(1, 2), true);
        let px = terrain_rgba(&g, (1.0, 1.0));
        assert_eq!(px.len(), 2 * 3 * 4);
        assert_eq!(&px[20..24], &[OBSTACLE[0], OBSTACLE[1], OBSTACLE[2], 255]);
        assert!(px.chunks(4).all(|p| p[3] == 255));
    }
}
