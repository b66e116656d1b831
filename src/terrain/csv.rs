//! Our CSV layers: `rows` lines of `cols` comma-separated values, row 0 = north.
//!
//! Heights are numbers in metres AMSL; obstacle masks hold `0` (free) or `1` (obstacle). Values may be
//! padded with spaces or tabs. Blank lines and lines starting with `#` are skipped (but counted for
//! line numbers); a trailing comma is an error (it would be an empty value), so is any empty value.

use crate::escape::quote_input;
use crate::terrain::bounds::ELEVATION_RANGE_M;
use crate::terrain::raster::{check_size, MAX_CELLS};
use crate::terrain::TerrainError;

/// A parsed CSV layer.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CsvLayer<T> {
    /// Data lines.
    pub(crate) rows: usize,
    /// Values per line.
    pub(crate) cols: usize,
    /// Row-major values.
    pub(crate) values: Vec<T>,
}

/// Parses a heights CSV (`file` names it in errors). Every value must be a finite number within the
/// Earth's elevations ([`ELEVATION_RANGE_M`]).
pub(crate) fn parse_heights(file: &str, text: &str) -> Result<CsvLayer<f64>, TerrainError> {
    parse(file, text, |t| match t.parse::<f64>() {
        Ok(v) if ELEVATION_RANGE_M.contains(&v) => Ok(v),
        Ok(v) if v.is_finite() => Err("outside the Earth's elevations (-500 ..= 9000 m)"),
        Ok(_) => Err("not finite"),
        Err(_) => Err("not a number"),
    })
}

/// Parses an obstacle-mask CSV: `0` free, `1` obstacle.
pub(crate) fn parse_mask(file: &str, text: &str) -> Result<CsvLayer<bool>, TerrainError> {
    parse(file, text, |t| match t {
        "0" => Ok(false),
        "1" => Ok(true),
        _ => Err("not 0 or 1"),
    })
}

fn parse<T>(
    file: &str,
    text: &str,
    value: impl Fn(&str) -> Result<T, &'static str>,
) -> Result<CsvLayer<T>, TerrainError> {
    let mut values = Vec::new();
    let mut cols = 0;
    let mut rows = 0;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let mut n = 0;
        for (j, field) in trimmed.split(',').enumerate() {
            let t = field.trim();
            let v = value(t).map_err(|what| TerrainError::BadValue {
                file: file.to_string(),
                line: i + 1,
                column: j + 1,
                text: quote_input(t, 40),
                what: if t.is_empty() { "empty" } else { what },
            })?;
            values.push(v);
            n += 1;
            // Stop a huge file before it is all in memory, not after.
            if values.len() > MAX_CELLS {
                return Err(TerrainError::TooLarge {
                    file: file.to_string(),
                    rows: rows + 1,
                    cols: cols.max(n),
                    limit: MAX_CELLS,
                });
            }
        }
        if rows == 0 {
            cols = n;
        } else if n != cols {
            return Err(TerrainError::Ragged {
                file: file.to_string(),
                line: i + 1,
                found: n,
                expected: cols,
            });
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(TerrainError::Empty);
    }
    check_size(file, rows, cols)?;
    Ok(CsvLayer { rows, cols, values })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_heights_with_spaces_comments_and_blank_lines() {
        let l = parse_heights("h.csv", "# heights\n1, 2.5 ,3\n\n4,5,-6e1\n").unwrap();
        assert_eq!((l.rows, l.cols), (2, 3));
        assert_eq!(l.values, vec![1.0, 2.5, 3.0, 4.0, 5.0, -60.0]);
    }

    #[test]
    fn ragged_line_names_line_and_counts() {
        let e = parse_heights("h.csv", "1,2,3\n4,5,6\n7,8\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "h.csv line 3: 2 values, expected 3 (as on the first row)"
        );
    }

    #[test]
    fn bad_values_name_line_column_and_text() {
        let e = parse_heights("h.csv", "1,2\n3,abc\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "h.csv line 2, column 2: `abc` is not a number"
        );
        let e = parse_heights("h.csv", "1,NaN\n").unwrap_err();
        assert_eq!(e.to_string(), "h.csv line 1, column 2: `NaN` is not finite");
        let e = parse_heights("h.csv", "1,\n").unwrap_err();
        assert_eq!(e.to_string(), "h.csv line 1, column 2: `` is empty");
        let e = parse_heights("h.csv", "1,1e308\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "h.csv line 1, column 2: `1e308` is outside the Earth's elevations (-500 ..= 9000 m)"
        );
        let e = parse_heights("h.csv", "1,-1e300\n").unwrap_err();
        assert!(
            e.to_string().contains("outside the Earth's elevations"),
            "{e}"
        );
        let e = parse_heights("h.csv", "1,\u{1b}]0;pwned\u{7}\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "h.csv line 1, column 2: `\\u{1b}]0;pwned\\u{7}` is not a number"
        );
        let e = parse_mask("o.csv", "0,1\n1,2\n").unwrap_err();
        assert_eq!(e.to_string(), "o.csv line 2, column 2: `2` is not 0 or 1");
    }

    #[test]
    fn empty_is_an_error() {
        assert!(matches!(
            parse_heights("h.csv", "\n# x\n"),
            Err(TerrainError::Empty)
        ));
    }

    #[test]
    fn mask() {
        let l = parse_mask("o.csv", "0,1\n1,0\r\n").unwrap();
        assert_eq!(l.values, vec![false, true, true, false]);
    }
}
