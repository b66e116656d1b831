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
pub(crate) struct AscGrid {
    /// Heights (NaN for NODATA), no georeference.
    pub(crate) raster: Raster,
    /// x of the outer west edge (easting metres or longitude degrees, per the CRS).
    west: f64,
    /// y of the outer south edge.
    south: f64,
    /// Cell size in CRS units.
    cell_size: f64,
}

impl AscGrid {
    /// The georeference of the grid in `crs`; `None` if the CRS cannot hold it.
    pub(crate) fn georef(&self, crs: Crs) -> Option<Georef> {
        let north = self.south + self.raster.rows as f64 * self.cell_size;
        crs.georef(self.west, north, self.cell_size, self.cell_size)
    }
}

/// The header's keys as read (each at most once).
#[derive(Default)]
struct Header {
    ncols: Option<usize>,
    nrows: Option<usize>,
    /// The x value and whether it is a cell centre (`xllcenter`).
    x: Option<(f64, bool)>,
    /// The y value and whether it is a cell centre (`yllcenter`).
    y: Option<(f64, bool)>,
    cellsize: Option<f64>,
    nodata: Option<f64>,
}

/// The ASCII grid's lines, numbered from 0, with look-ahead (the header ends at the first line
/// whose first token is not a key).
type Lines<'t> = std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'t>>>;

/// A header error at a 1-based line.
fn header_error(file: &str, line: usize, message: String) -> TerrainError {
    TerrainError::AscHeader {
        file: file.to_string(),
        line,
        message,
    }
}

impl Header {
    /// Reads the header lines (those whose first token starts with a letter), leaving `lines`
    /// at the first data line.
    fn read(file: &str, lines: &mut Lines<'_>) -> Result<Header, TerrainError> {
        let mut h = Header::default();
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
                return Err(header_error(
                    file,
                    i + 1,
                    format!("`{shown_key}` has no value"),
                ));
            };
            if it.next().is_some() {
                let message = format!("`{shown_key}` has more than one value");
                return Err(header_error(file, i + 1, message));
            }
            h.set(key, val)
                .map_err(|message| header_error(file, i + 1, message))?;
        }
        Ok(h)
    }

    /// Sets one key from its value; the error is the message for the key's line.
    fn set(&mut self, key: &str, val: &str) -> Result<(), String> {
        let shown_key = quote_input(key, 40);
        let shown_val = quote_input(val, 40);
        let num = || {
            val.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{shown_key}` value `{shown_val}` is not a number"))
        };
        let count = || {
            val.parse::<usize>().ok().filter(|v| *v > 0).ok_or_else(|| {
                format!("`{shown_key}` value `{shown_val}` is not a positive integer")
            })
        };
        let once = |set: bool| {
            if set {
                Err(format!("`{shown_key}` given twice"))
            } else {
                Ok(())
            }
        };
        match key.to_ascii_lowercase().as_str() {
            "ncols" => {
                once(self.ncols.is_some())?;
                self.ncols = Some(count()?)
            }
            "nrows" => {
                once(self.nrows.is_some())?;
                self.nrows = Some(count()?)
            }
            "xllcorner" | "xllcenter" => {
                once(self.x.is_some())?;
                self.x = Some((num()?, key.eq_ignore_ascii_case("xllcenter")))
            }
            "yllcorner" | "yllcenter" => {
                once(self.y.is_some())?;
                self.y = Some((num()?, key.eq_ignore_ascii_case("yllcenter")))
            }
            "cellsize" => {
                once(self.cellsize.is_some())?;
                let v = num()?;
                if v <= 0.0 {
                    return Err(format!("cellsize `{shown_val}` must be positive"));
                }
                self.cellsize = Some(v)
            }
            "nodata_value" => {
                once(self.nodata.is_some())?;
                self.nodata = Some(num()?)
            }
            "dx" | "dy" => {
                return Err(
                    "non-square cells (dx/dy) are not supported; resample to square cells".into(),
                )
            }
            _ => return Err(format!("unknown header key `{shown_key}`")),
        }
        Ok(())
    }
}

/// One data token: a height in metres, NaN for NODATA; anything else is refused with its place.
fn height(
    file: &str,
    (line, column): (usize, usize),
    tok: &str,
    nodata: Option<f64>,
) -> Result<f64, TerrainError> {
    let bad = |what| TerrainError::BadValue {
        file: file.to_string(),
        line,
        column,
        text: quote_input(tok, 40),
        what,
    };
    let v: f64 = tok.parse().map_err(|_| bad("not a number"))?;
    if nodata == Some(v) {
        Ok(f64::NAN)
    } else if !v.is_finite() {
        Err(bad("not finite"))
    } else if !ELEVATION_RANGE_M.contains(&v) {
        Err(bad("outside the Earth's elevations (-500 ..= 9000 m)"))
    } else {
        Ok(v)
    }
}

/// Reads the `nrows × ncols` heights after the header; a count that differs names the odd
/// line (one row per line but one), the row count, or the value count.
fn read_heights(
    file: &str,
    lines: Lines<'_>,
    (nrows, ncols): (usize, usize),
    nodata: Option<f64>,
    size_hint: usize,
) -> Result<Vec<f64>, TerrainError> {
    let expected = nrows * ncols;
    let mut heights = Vec::with_capacity(expected.min(size_hint));
    let mut row_per_line = true;
    let mut first_odd_line: Option<(usize, usize)> = None;
    let mut data_lines = 0usize;
    for (i, line) in lines {
        let mut n = 0;
        for (j, tok) in line.split_whitespace().enumerate() {
            let v = height(file, (i + 1, j + 1), tok, nodata)?;
            if heights.len() == expected {
                return Err(TerrainError::BadValue {
                    file: file.to_string(),
                    line: i + 1,
                    column: j + 1,
                    text: quote_input(tok, 40),
                    what: "beyond the nrows × ncols values the header declares",
                });
            }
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
    if heights.len() == expected {
        return Ok(heights);
    }
    Err(match first_odd_line {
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
    })
}

/// Parses an ESRI ASCII grid; `file` names it in errors.
pub(crate) fn parse(file: &str, text: &str) -> Result<AscGrid, TerrainError> {
    let mut lines = text.lines().enumerate().peekable();
    let h = Header::read(file, &mut lines)?;
    let first_data_line = lines
        .peek()
        .map_or(text.lines().count() + 1, |(i, _)| i + 1);
    let missing = |k: &str| header_error(file, first_data_line, format!("the header has no `{k}`"));
    let ncols = h.ncols.ok_or_else(|| missing("ncols"))?;
    let nrows = h.nrows.ok_or_else(|| missing("nrows"))?;
    let (x, x_centre) = h.x.ok_or_else(|| missing("xllcorner or xllcenter"))?;
    let (y, y_centre) = h.y.ok_or_else(|| missing("yllcorner or yllcenter"))?;
    let cell = h.cellsize.ok_or_else(|| missing("cellsize"))?;
    check_size(file, nrows, ncols)?;
    // A value takes at least two bytes ("1 "): no larger allocation than the text can fill.
    let heights = read_heights(file, lines, (nrows, ncols), h.nodata, text.len() / 2 + 1)?;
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
