//! Crop windows: the part of a raster a terrain keeps, given as rows/columns or as a latitude/longitude
//! box.

use crate::geo::{Georef, LatLon};
use crate::terrain::raster::Raster;
use crate::terrain::TerrainError;

/// A window of a raster in cells: rows `row .. row + rows`, columns `col .. col + cols`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct CellWindow {
    /// First row (north edge of the window).
    pub(crate) row: usize,
    /// First column (west edge).
    pub(crate) col: usize,
    /// Number of rows.
    pub(crate) rows: usize,
    /// Number of columns.
    pub(crate) cols: usize,
}

pub use crate::geo::LatLonBox;

/// Tolerance in cells for a box edge that falls on a cell border (floating-point round-off).
const EPS_CELLS: f64 = 1e-6;

/// The smallest cell window of `raster` holding every cell whose area meets `b` (the box's edges are
/// sampled densely, so this holds on UTM grids where the box is curved). Errors when the box is
/// malformed, needs a georeference the raster lacks, or reaches beyond the raster.
pub(crate) fn window_of_box(raster: &Raster, b: &LatLonBox) -> Result<CellWindow, TerrainError> {
    let georef = raster
        .georef
        .as_ref()
        .ok_or_else(|| TerrainError::NoGeoreference {
            what: "a latitude/longitude crop box".into(),
        })?;
    window_in(georef, raster.rows, raster.cols, b)
}

/// [`window_of_box`] on a grid of `rows × cols` cells placed by `georef`.
pub(crate) fn window_in(
    georef: &Georef,
    rows: usize,
    cols: usize,
    b: &LatLonBox,
) -> Result<CellWindow, TerrainError> {
    let crop = |message: String| TerrainError::Crop { message };
    // Written so that NaN edges fail too.
    let ordered = b.north_lat_deg > b.south_lat_deg && b.east_lon_deg > b.west_lon_deg;
    if !ordered {
        return Err(crop(format!(
            "north_lat_deg ({}) must exceed south_lat_deg ({}) and east_lon_deg ({}) west_lon_deg ({})",
            b.north_lat_deg, b.south_lat_deg, b.east_lon_deg, b.west_lon_deg
        )));
    }
    let (mut r_lo, mut r_hi, mut c_lo, mut c_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    const STEPS: usize = 64;
    for k in 0..=STEPS {
        let t = k as f64 / STEPS as f64;
        let lat = b.south_lat_deg + t * (b.north_lat_deg - b.south_lat_deg);
        let lon = b.west_lon_deg + t * (b.east_lon_deg - b.west_lon_deg);
        for p in [
            LatLon {
                lat_deg: b.north_lat_deg,
                lon_deg: lon,
            },
            LatLon {
                lat_deg: b.south_lat_deg,
                lon_deg: lon,
            },
            LatLon {
                lat_deg: lat,
                lon_deg: b.west_lon_deg,
            },
            LatLon {
                lat_deg: lat,
                lon_deg: b.east_lon_deg,
            },
        ] {
            let (r, c) = georef.to_cell_coords(p);
            if !r.is_finite() || !c.is_finite() {
                return Err(crop("the box does not map onto the raster's grid".into()));
            }
            r_lo = r_lo.min(r);
            r_hi = r_hi.max(r);
            c_lo = c_lo.min(c);
            c_hi = c_hi.max(c);
        }
    }
    let (n_rows, n_cols) = (rows, cols);
    let (rows, cols) = (rows as f64, cols as f64);
    if r_lo < -EPS_CELLS || c_lo < -EPS_CELLS || r_hi > rows + EPS_CELLS || c_hi > cols + EPS_CELLS
    {
        let nw = georef.to_latlon(0.0, 0.0);
        let se = georef.to_latlon(rows, cols);
        return Err(crop(format!(
            "the box reaches beyond the source, which spans lat {:.6}..{:.6}, lon {:.6}..{:.6} \
             (box cells rows {:.1}..{:.1}, cols {:.1}..{:.1} of {}×{})",
            se.lat_deg, nw.lat_deg, nw.lon_deg, se.lon_deg, r_lo, r_hi, c_lo, c_hi, n_rows, n_cols
        )));
    }
    // At least one cell, inside the raster, even for a box that is a sliver on an edge.
    let row = ((r_lo + EPS_CELLS).floor().max(0.0) as usize).min(n_rows - 1);
    let col = ((c_lo + EPS_CELLS).floor().max(0.0) as usize).min(n_cols - 1);
    let row_end = ((r_hi - EPS_CELLS).ceil().max(0.0) as usize)
        .max(row + 1)
        .min(n_rows);
    let col_end = ((c_hi - EPS_CELLS).ceil().max(0.0) as usize)
        .max(col + 1)
        .min(n_cols);
    Ok(CellWindow {
        row,
        col,
        rows: row_end - row,
        cols: col_end - col,
    })
}

/// The part of `raster` inside `w`, with its georeference moved to the window's corner. Errors when the
/// window is empty or reaches beyond the raster.
pub(crate) fn crop(raster: &Raster, w: &CellWindow) -> Result<Raster, TerrainError> {
    if w.rows == 0 || w.cols == 0 {
        return Err(TerrainError::Crop {
            message: "the window has no rows or no columns".into(),
        });
    }
    let fits =
        |start: usize, len: usize, n: usize| start.checked_add(len).is_some_and(|end| end <= n);
    if !fits(w.row, w.rows, raster.rows) || !fits(w.col, w.cols, raster.cols) {
        return Err(TerrainError::Crop {
            message: format!(
                "rows {}..{} × cols {}..{} reach beyond the {}×{} source",
                w.row,
                w.row.saturating_add(w.rows),
                w.col,
                w.col.saturating_add(w.cols),
                raster.rows,
                raster.cols
            ),
        });
    }
    let heights = crop_values(&raster.heights_m, raster.cols, w);
    Ok(Raster {
        rows: w.rows,
        cols: w.cols,
        heights_m: heights,
        georef: raster.georef.as_ref().map(|g| g.shifted(w.row, w.col)),
    })
}

/// The values of a row-major layer with `cols` columns inside `w`; the caller has checked that `w` fits.
pub(crate) fn crop_values<T: Copy>(values: &[T], cols: usize, w: &CellWindow) -> Vec<T> {
    let mut out = Vec::with_capacity(w.rows * w.cols);
    for r in w.row..w.row + w.rows {
        let start = r * cols + w.col;
        out.extend_from_slice(&values[start..start + w.cols]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Georef;

    fn raster() -> Raster {
        Raster::new(
            "t",
            10,
            10,
            (0..100).map(f64::from).collect(),
            Some(Georef::Geographic {
                nw_corner: LatLon {
                    lat_deg: 1.0,
                    lon_deg: 0.0,
                },
                cell_lat_deg: 0.1,
                cell_lon_deg: 0.1,
            }),
        )
        .unwrap()
    }

    #[test]
    fn box_to_window_and_crop() {
        let r = raster();
        // Edges on cell borders select exactly those cells: lat 0.8..0.5 = rows 2..5, lon 0.2..0.45 = cols 2..5.
        let w = window_of_box(
            &r,
            &LatLonBox {
                north_lat_deg: 0.8,
                south_lat_deg: 0.5,
                west_lon_deg: 0.2,
                east_lon_deg: 0.45,
            },
        )
        .unwrap();
        assert_eq!(
            w,
            CellWindow {
                row: 2,
                col: 2,
                rows: 3,
                cols: 3
            }
        );
        let c = crop(&r, &w).unwrap();
        assert_eq!(
            c.heights_m,
            vec![22.0, 23.0, 24.0, 32.0, 33.0, 34.0, 42.0, 43.0, 44.0]
        );
        let nw = c.georef.unwrap().to_latlon(0.0, 0.0);
        assert!((nw.lat_deg - 0.8).abs() < 1e-12 && (nw.lon_deg - 0.2).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_windows_are_errors() {
        let r = raster();
        assert!(crop(
            &r,
            &CellWindow {
                row: 5,
                col: 0,
                rows: 6,
                cols: 1
            }
        )
        .is_err());
        assert!(crop(
            &r,
            &CellWindow {
                row: 0,
                col: 0,
                rows: 0,
                cols: 1
            }
        )
        .is_err());
        assert!(crop(
            &r,
            &CellWindow {
                row: usize::MAX,
                col: 0,
                rows: 2,
                cols: 1
            }
        )
        .is_err());
        let e = window_of_box(
            &r,
            &LatLonBox {
                north_lat_deg: 1.2,
                south_lat_deg: 0.5,
                west_lon_deg: 0.2,
                east_lon_deg: 0.4,
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("beyond the source"), "{e}");
        // A sliver on the south edge still selects the edge row.
        let w = window_of_box(
            &r,
            &LatLonBox {
                north_lat_deg: 1e-9,
                south_lat_deg: 0.0,
                west_lon_deg: 0.2,
                east_lon_deg: 0.3,
            },
        )
        .unwrap();
        assert_eq!((w.row, w.rows), (9, 1));
        assert!(window_of_box(
            &r,
            &LatLonBox {
                north_lat_deg: 0.5,
                south_lat_deg: 0.6,
                west_lon_deg: 0.2,
                east_lon_deg: 0.4
            },
        )
        .is_err());
    }
}
