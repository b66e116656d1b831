//! SRTM `.hgt` tiles: a square of big-endian `i16` metres with no header, 1201² samples (3 arc-seconds,
//! SRTM3) or 3601² (1 arc-second, SRTM1), row 0 = north. `-32768` marks a void.
//!
//! The file name gives the tile's south-west sample, e.g. `N46E008` → 46° N, 8° E. Sample centres lie on
//! whole degrees at the tile edges: the north-west sample is centred at (LAT0 + 1, LON0), so the outer
//! corner of cell (0,0) is half a sample further north and west. Each sample is the cell around it.

use crate::geo::{Georef, LatLon};
use crate::terrain::raster::Raster;
use crate::terrain::TerrainError;

/// The SRTM void value.
pub(crate) const VOID: i16 = -32768;

/// The south-west corner (LAT0, LON0), whole degrees, of a tile name like `N46E008` or `s33w071`;
/// the name may carry a path, an extension or a suffix after the seven tile characters
/// (`N46E008.SRTMGL1.hgt`).
pub(crate) fn tile_corner(name: &str) -> Option<(i32, i32)> {
    let base = name.rsplit(['/', '\\']).next()?;
    let b = base.as_bytes();
    if b.len() < 7 {
        return None;
    }
    let lat_sign = match b[0].to_ascii_uppercase() {
        b'N' => 1,
        b'S' => -1,
        _ => return None,
    };
    let lon_sign = match b[3].to_ascii_uppercase() {
        b'E' => 1,
        b'W' => -1,
        _ => return None,
    };
    let digits = |s: &[u8]| -> Option<i32> {
        s.iter().try_fold(0i32, |acc, d| {
            d.is_ascii_digit().then(|| acc * 10 + i32::from(d - b'0'))
        })
    };
    let lat = digits(&b[1..3])?;
    let lon = digits(&b[4..7])?;
    if b.get(7).is_some_and(|c| c.is_ascii_digit()) || lat > 89 || lon > 180 {
        return None;
    }
    Some((lat_sign * lat, lon_sign * lon))
}

/// Parses an `.hgt` tile. `file` names it in errors; `corner` is the tile's south-west corner, usually
/// [`tile_corner`] of its name.
pub(crate) fn parse(file: &str, bytes: &[u8], corner: (i32, i32)) -> Result<Raster, TerrainError> {
    let side = match bytes.len() {
        2_884_802 => 1201,
        25_934_402 => 3601,
        size => {
            return Err(TerrainError::HgtSize {
                file: file.to_string(),
                size,
            })
        }
    };
    let heights: Vec<f64> = bytes
        .chunks_exact(2)
        .map(|b| match i16::from_be_bytes([b[0], b[1]]) {
            VOID => f64::NAN,
            v => f64::from(v),
        })
        .collect();
    let step = 1.0 / (side - 1) as f64;
    let georef = Georef::Geographic {
        nw_corner: LatLon {
            lat_deg: f64::from(corner.0) + 1.0 + step / 2.0,
            lon_deg: f64::from(corner.1) - step / 2.0,
        },
        cell_lat_deg: step,
        cell_lon_deg: step,
    };
    Raster::new(file, side, side, heights, Some(georef))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tile_names() {
        assert_eq!(tile_corner("N46E008.hgt"), Some((46, 8)));
        assert_eq!(tile_corner("terrain/s33w071.hgt"), Some((-33, -71)));
        assert_eq!(tile_corner("N00W180.SRTMGL1.hgt"), Some((0, -180)));
        assert_eq!(tile_corner("N46E0080.hgt"), None);
        assert_eq!(tile_corner("X46E008.hgt"), None);
        assert_eq!(tile_corner("N4xE008.hgt"), None);
        assert_eq!(tile_corner("N46"), None);
        assert_eq!(tile_corner("N95E008.hgt"), None);
    }

    #[test]
    fn parses_a_synthetic_tile() {
        let mut bytes = vec![0u8; 2 * 1201 * 1201];
        // Row 0, col 1 = 1234; row 1200, col 1200 = void; row 600, col 0 = -5.
        bytes[2..4].copy_from_slice(&1234i16.to_be_bytes());
        let last = 2 * (1201 * 1201 - 1);
        bytes[last..last + 2].copy_from_slice(&VOID.to_be_bytes());
        let i = 2 * 600 * 1201;
        bytes[i..i + 2].copy_from_slice(&(-5i16).to_be_bytes());
        let r = parse("N46E008.hgt", &bytes, (46, 8)).unwrap();
        assert_eq!((r.rows, r.cols), (1201, 1201));
        assert_eq!(r.get(0, 1), Some(1234.0));
        assert_eq!(r.get(600, 0), Some(-5.0));
        assert!(r.get(1200, 1200).unwrap().is_nan());
        // The NW sample's centre is at 47° N, 8° E.
        let g = r.georef.unwrap();
        let c = g.to_latlon(0.5, 0.5);
        assert!((c.lat_deg - 47.0).abs() < 1e-12 && (c.lon_deg - 8.0).abs() < 1e-12);
        let c = g.to_latlon(1200.5, 1200.5);
        assert!((c.lat_deg - 46.0).abs() < 1e-12 && (c.lon_deg - 9.0).abs() < 1e-12);
    }

    #[test]
    fn one_arc_second_tiles() {
        let r = parse("S33W071.hgt", &vec![0u8; 2 * 3601 * 3601], (-33, -71)).unwrap();
        assert_eq!((r.rows, r.cols), (3601, 3601));
        let g = r.georef.unwrap();
        let c = g.to_latlon(3600.5, 3600.5);
        assert!((c.lat_deg + 33.0).abs() < 1e-12 && (c.lon_deg + 70.0).abs() < 1e-12);
    }

    #[test]
    fn truncated_tile_names_its_size() {
        let e = parse("N46E008.hgt", &[0u8; 1000], (46, 8)).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("N46E008.hgt: 1000 bytes, expected"),
            "{e}"
        );
    }
}
