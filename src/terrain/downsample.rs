//! Downsampling by an integer factor: a coarse cell is a `factor × factor` block of source cells and
//! takes the **highest** elevation in it, so clearance planned over the coarse grid holds over every
//! source cell. A block holding an obstacle (or, under the obstacle void policy, a void) is an obstacle.
//!
//! When the source's size is not a multiple of the factor, the last coarse row/column covers the
//! remaining source cells only (its georeferenced area reaches past the source's edge); nothing of the
//! source is dropped.

use crate::terrain::raster::Raster;

/// Downsamples `raster` (heights without voids) and its row-major `blocked` mask by `factor` ≥ 1.
pub(crate) fn downsample_max(
    raster: &Raster,
    blocked: &[bool],
    factor: usize,
) -> (Raster, Vec<bool>) {
    let k = factor.max(1);
    if k == 1 {
        return (raster.clone(), blocked.to_vec());
    }
    let rows = raster.rows.div_ceil(k);
    let cols = raster.cols.div_ceil(k);
    let mut heights = vec![f64::NEG_INFINITY; rows * cols];
    let mut mask = vec![false; rows * cols];
    for r in 0..raster.rows {
        let out_row = (r / k) * cols;
        for c in 0..raster.cols {
            let i = r * raster.cols + c;
            let o = out_row + c / k;
            heights[o] = heights[o].max(raster.heights_m[i]);
            mask[o] |= blocked.get(i).copied().unwrap_or(false);
        }
    }
    (
        Raster {
            rows,
            cols,
            heights_m: heights,
            georef: raster.georef.as_ref().map(|g| g.coarsened(k)),
        },
        mask,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takes_the_block_maximum_and_any_obstacle() {
        // 3 × 5 → 2 × 3 with factor 2 (partial last row and column).
        let r = Raster::new(
            "t",
            3,
            5,
            vec![
                1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
            ],
            None,
        )
        .unwrap();
        let mut blocked = vec![false; 15];
        blocked[13] = true;
        let (d, m) = downsample_max(&r, &blocked, 2);
        assert_eq!((d.rows, d.cols), (2, 3));
        assert_eq!(d.heights_m, vec![7.0, 9.0, 10.0, 12.0, 14.0, 15.0]);
        assert_eq!(m, vec![false, false, false, false, true, false]);
    }
}
