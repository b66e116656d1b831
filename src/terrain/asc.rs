//! ESRI ASCII grid (`.asc`, "Arc/Info ASCII Grid") reader.
//!
//! ```text
//! ncols         303
//! nrows         442
//! xllcorner     561194.9985      (or xllcenter: the centre of the south-west cell)
//! yllcorner     5115054.9889     (or yllcenter)
//! cellsize      10
//! NODATA_value  -9999            (optional)
//! 1361.796 1362.02 ...           nrows lines of ncols values, the first line is the north row
//! ```
//!
//! Header keys are case-insensitive and may come in any order. Values are separated by spaces or tabs; a
//! row may wrap over several lines as long as the total is `nrows × ncols`. NODATA cells become voids
//! (NaN). The format carries no CRS: [`AscGrid::georef`] ties it to one (a UTM zone or geographic degrees).

use crate::escape::quote_input;
use crate::geo::Georef;
use crate::terrain::bounds::ELEVATION_RANGE_M;
use crate::terrain::raster::{check_size, Raster};
use crate::terrain::{Crs, TerrainError};

/// A parsed ASCII grid: its raster (without georeference) and its header's placement.
#[derive(Debug, Clone, PartialEq)]
pub struct AscGrid {
    /// Heights (NaN for NODATA), no georeference.
    pub raster: Raster,
    /// x of the outer west edge (easting metres or longitude degrees, per the CRS).
    pub west: f64,
    /// y of the outer south edge.
    pub south: f64,
    /// Cell size in CRS units.
    pub cell_size: f64,
}

impl AscGrid {
    /// The georeference of the grid in `crs`; `None` if the CRS cannot hold it.
    pub fn georef(&self, crs: Crs) -> Option<Georef> {
        let north = self.south + self.raster.rows as f64 * self.cell_size;
        crs.georef(self.west, north, self.cell_size, self.cell_size)
    }
}

#[derive(Default)]
struct Header {
    ncols: Option<usize>,
    nrows: Option<usize>,
    x: Option<(f64, bool)>,
    y: Option<(f64, bool)>,
    cellsize: Option<f64>,
    nodata: Option<f64>,
}

/// Parses an ESRI ASCII grid; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<AscGrid, TerrainError> {
    let err = |line: usize, message: String| TerrainError::AscHeader {
        file: file.to_string(),
        line,
        message,
    };
    let mut h = Header::default();
    let mut lines = text.lines().enumerate().peekable();
    // Header: lines whose first token is a key (starts with a letter).
    while let Some(&(i, line)) = lines.peek() {
        let mut it = line.split_whitespace();
        let Some(key) = it.next() else {
            lines.next();
            continue;
        };
        if !key.starts_with(|c: char| c.is_ascii_alphabetic()) {
            break;
        }
        lines.next();
        let shown_key = quote_input(key, 40);
        let Some(val) = it.next() else {
            return Err(err(i + 1, format!("`{shown_key}` has no value")));
        };
        if it.next().is_some() {
            return Err(err(i + 1, format!("`{shown_key}` has more than one value")));
        }
        let shown_val = quote_input(val, 40);
        let num = || {
            val.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        i + 1,
                        format!("`{shown_key}` value `{shown_val}` is not a number"),
                    )
                })
        };
        let count = || {
            val.parse::<usize>().ok().filter(|v| *v > 0).ok_or_else(|| {
                err(
                    i + 1,
                    format!("`{shown_key}` value `{shown_val}` is not a positive integer"),
                )
            })
        };
        let dup = |set: bool| {
            if set {
                Err(err(i + 1, format!("`{shown_key}` given twice")))
            } else {
                Ok(())
            }
        };
        match key.to_ascii_lowercase().as_str() {
            "ncols" => {
                dup(h.ncols.is_some())?;
                h.ncols = Some(count()?)
            }
            "nrows" => {
                dup(h.nrows.is_some())?;
                h.nrows = Some(count()?)
            }
            "xllcorner" | "xllcenter" => {
                dup(h.x.is_some())?;
                h.x = Some((num()?, key.eq_ignore_ascii_case("xllcenter")))
            }
            "yllcorner" | "yllcenter" => {
                dup(h.y.is_some())?;
                h.y = Some((num()?, key.eq_ignore_ascii_case("yllcenter")))
            }
            "cellsize" => {
                dup(h.cellsize.is_some())?;
                let v = num()?;
                if v <= 0.0 {
                    return Err(err(
                        i + 1,
                        format!("cellsize `{shown_val}` must be positive"),
                    ));
                }
                h.cellsize = Some(v)
            }
            "nodata_value" => {
                dup(h.nodata.is_some())?;
                h.nodata = Some(num()?)
            }
            "dx" | "dy" => {
                return Err(err(
                    i + 1,
                    "non-square cells (dx/dy) are not supported; resample to square cells".into(),
                ))
            }
            _ => return Err(err(i + 1, format!("unknown header key `{shown_key}`"))),
        }
    }
    let first_data_line = lines
        .peek()
        .map_or(text.lines().count() + 1, |(i, _)| i + 1);
    let missing = |k: &str| err(first_data_line, format!("the header has no `{k}`"));
    let ncols = h.ncols.ok_or_else(|| missing("ncols"))?;
    let nrows = h.nrows.ok_or_else(|| missing("nrows"))?;
    let (x, x_centre) = h.x.ok_or_else(|| missing("xllcorner or xllcenter"))?;
    let (y, y_centre) = h.y.ok_or_else(|| missing("yllcorner or yllcenter"))?;
    let cell = h.cellsize.ok_or_else(|| missing("cellsize"))?;
    check_size(file, nrows, ncols)?;
    let expected = nrows * ncols;

    let mut heights = Vec::with_capacity(expected.min(text.len() / 2 + 1));
    let mut row_per_line = true;
    let mut first_odd_line: Option<(usize, usize)> = None;
    let mut data_lines = 0usize;
    for (i, line) in lines {
        let mut n = 0;
        for (j, tok) in line.split_whitespace().enumerate() {
            let v: f64 = tok.parse().map_err(|_| TerrainError::BadValue {
                file: file.to_string(),
                line: i + 1,
                column: j + 1,
                text: quote_input(tok, 40),
                what: "not a number",
            })?;
            if heights.len() == expected {
                return Err(TerrainError::BadValue {
                    file: file.to_string(),
                    line: i + 1,
                    column: j + 1,
                    text: quote_input(tok, 40),
                    what: "beyond the nrows × ncols values the header declares",
                });
            }
            let v = if h.nodata == Some(v) {
                f64::NAN
            } else if !v.is_finite() {
                return Err(TerrainError::BadValue {
                    file: file.to_string(),
                    line: i + 1,
                    column: j + 1,
                    text: quote_input(tok, 40),
                    what: "not finite",
                });
            } else if !ELEVATION_RANGE_M.contains(&v) {
                return Err(TerrainError::BadValue {
                    file: file.to_string(),
                    line: i + 1,
                    column: j + 1,
                    text: quote_input(tok, 40),
                    what: "outside the Earth's elevations (-500 ..= 9000 m)",
                });
            } else {
                v
            };
            heights.push(v);
            n += 1;
        }
        if n > 0 {
            data_lines += 1;
            if n != ncols {
                row_per_line = false;
                first_odd_line.get_or_insert((i + 1, n));
            }
        }
    }
    if heights.len() != expected {
        // One row per line except one: name that line; otherwise count rows.
        return Err(match first_odd_line {
            Some((line, found)) if data_lines <= nrows => TerrainError::Ragged {
                file: file.to_string(),
                line,
                found,
                expected: ncols,
            },
            _ if row_per_line => TerrainError::RowCount {
                file: file.to_string(),
                found: data_lines,
                expected: nrows,
            },
            _ => TerrainError::LayerSize {
                layer: "heights",
                expected,
                found: heights.len(),
            },
        });
    }
    let west = if x_centre { x - cell / 2.0 } else { x };
    let south = if y_centre { y - cell / 2.0 } else { y };
    Ok(AscGrid {
        raster: Raster::new(file, nrows, ncols, heights, None)?,
        west,
        south,
        cell_size: cell,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str =
        "ncols 3\nnrows 2\nxllcorner 1000\nyllcorner 2000\ncellsize 10\nNODATA_value -9999\n\
                         1 2 3\n4 -9999 6\n";

    #[test]
    fn parses_header_values_and_nodata() {
        let g = parse("a.asc", SMALL).unwrap();
        assert_eq!((g.raster.rows, g.raster.cols), (2, 3));
        assert_eq!(g.raster.heights_m[..4], [1.0, 2.0, 3.0, 4.0]);
        assert!(g.raster.heights_m[4].is_nan());
        assert_eq!((g.west, g.south, g.cell_size), (1000.0, 2000.0, 10.0));
        let geo = g
            .georef(Crs::Utm {
                zone: 10,
                northern: true,
            })
            .unwrap();
        assert_eq!(
            geo,
            Georef::Utm {
                zone: 10,
                northern: true,
                nw_easting_m: 1000.0,
                nw_northing_m: 2020.0,
                cell_size_m: 10.0
            }
        );
    }

    #[test]
    fn centre_registration_shifts_half_a_cell() {
        let text = SMALL
            .replace("xllcorner", "XLLCENTER")
            .replace("yllcorner", "yllcenter");
        let g = parse("a.asc", &text).unwrap();
        assert_eq!((g.west, g.south), (995.0, 1995.0));
    }

    #[test]
    fn wrapped_rows_are_accepted() {
        let text = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3 4\n5 6\n";
        let g = parse("a.asc", text).unwrap();
        assert_eq!(g.raster.heights_m, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("a.asc", &SMALL.replace("nrows 2", "nrows two")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.asc line 2: `nrows` value `two` is not a positive integer"
        );
        let e = parse("a.asc", &SMALL.replace("cellsize 10\n", "")).unwrap_err();
        assert_eq!(e.to_string(), "a.asc line 6: the header has no `cellsize`");
        let e = parse("a.asc", &SMALL.replace("4 -9999 6", "4 x 6")).unwrap_err();
        assert_eq!(e.to_string(), "a.asc line 8, column 2: `x` is not a number");
        let e = parse("a.asc", &SMALL.replace("4 -9999 6", "4 5")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.asc line 8: 2 values, expected 3 (as on the first row)"
        );
        let e = parse("a.asc", &SMALL.replace("4 -9999 6\n", "")).unwrap_err();
        assert_eq!(e.to_string(), "a.asc: 1 rows of values, expected 2");
        let e = parse("a.asc", &format!("{SMALL}7 8 9\n")).unwrap_err();
        assert!(e.to_string().contains("line 9, column 1"), "{e}");
        let e = parse("a.asc", &SMALL.replace("cellsize", "cellsz")).unwrap_err();
        assert_eq!(e.to_string(), "a.asc line 5: unknown header key `cellsz`");
    }
}
