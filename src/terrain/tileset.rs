//! Tile sets: a folder of SRTM tiles under their standard names (`N43E006.hgt`, or GeoTIFFs of the
//! same layout, `N43E006.tif`), read as one raster for a latitude/longitude area.
//!
//! Only the tiles the area meets are opened, and of each `.hgt` only the rows the area (plus a
//! margin for void filling) needs: a route over the corners of four tiles reads four corners, not
//! four tiles. A GeoTIFF is compressed, so it is decoded whole, one tile at a time.
//! The tiles are placed on one lattice of samples (`1 / 1200`° for SRTM3, `1 / 3600`° for SRTM1)
//! whose rows and columns on whole degrees are the tiles' shared edges: each appears once, its value
//! by [`seam_value`](crate::terrain::seam::seam_value).

use crate::geo::{Georef, LatLon};
use crate::terrain::fetch::TerrainFiles;
use crate::terrain::hgt::VOID;
use crate::terrain::raster::{check_size, Raster};
use crate::terrain::seam::SeamReport;
use crate::terrain::window::{window_in, CellWindow, LatLonBox};
use crate::terrain::TerrainError;

/// The most tiles an area may meet (an SRTM3 terrain of [`crate::terrain::raster::MAX_CELLS`] cells
/// spans about 28 tiles; this bounds the files looked for before the cells are counted).
const MAX_TILES: usize = 64;

/// Samples read around the area where the set has them, so that voids at the area's edge are
/// filled from their true neighbours (as a single tile is filled over the whole tile).
const FILL_MARGIN_SAMPLES: usize = 64;

/// How far (degrees) beyond the area the tiles are looked at: more than half a sample, so that a
/// cell centred on a whole degree, which the area's edge meets, finds its tiles.
const EDGE_SLACK_DEG: f64 = 1e-3;

/// The formats of a tile set's tiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum TileFormat {
    /// SRTM `.hgt` (the default): read in the rows needed.
    #[default]
    Hgt,
    /// GeoTIFFs in the SRTM layout (`(n + 1)²` samples in EPSG:4326, the edge samples on the
    /// whole degrees, as `terrain/N46E008.tif`), named `N43E006.tif`: decoded whole.
    Geotiff,
}

impl TileFormat {
    /// The file extension of its tiles.
    pub(crate) fn extension(self) -> &'static str {
        match self {
            TileFormat::Hgt => "hgt",
            TileFormat::Geotiff => "tif",
        }
    }
}

/// The standard file name of the SRTM tile whose south-west sample is at (`lat`, `lon`) degrees,
/// e.g. `N43E006.hgt`, `S33W071.hgt`.
#[cfg(test)]
fn tile_name(lat: i32, lon: i32) -> String {
    tile_file_name(lat, lon, TileFormat::Hgt)
}

/// [`tile_name`] with the extension of `format`.
fn tile_file_name(lat: i32, lon: i32, format: TileFormat) -> String {
    format!(
        "{}{:02}{}{:03}.{}",
        if lat < 0 { 'S' } else { 'N' },
        lat.unsigned_abs(),
        if lon < 0 { 'W' } else { 'E' },
        lon.unsigned_abs(),
        format.extension()
    )
}

/// An area of a tile set as one raster.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TileArea {
    /// The area and up to [`FILL_MARGIN_SAMPLES`] around it; samples no tile holds are voids.
    pub(crate) raster: Raster,
    /// The area's cells in `raster`: every cell the area meets.
    pub(crate) window: CellWindow,
    /// The tiles read, as looked up in the folder.
    pub(crate) tiles_read: Vec<String>,
    /// What the seams inside `raster` held.
    pub(crate) seams: SeamReport,
}

/// One tile the area meets: its place on the lattice and its file, if the folder has it.
struct Tile {
    /// Tile row on the lattice, from the north.
    row: usize,
    /// Tile column on the lattice, from the west.
    col: usize,
    /// The standard name, for messages.
    name: String,
    /// Its file, when the folder has it.
    file: Option<TileFile>,
}

/// A tile's file in the folder.
struct TileFile {
    /// The path read.
    path: String,
    /// Samples per side, from the size of a `.hgt` (a GeoTIFF tells only when decoded).
    side: Option<usize>,
}

/// Reads `area` of the tile set in `folder` (a path as the terrain YAML `by` writes it) through
/// `files`. Errors name the tiles the area needs and the folder lacks, tiles of the wrong size or of
/// mixed resolutions, and an area of more than [`MAX_TILES`] tiles or
/// [`crate::terrain::raster::MAX_CELLS`] cells.
pub(crate) fn read_area(
    folder: &str,
    format: TileFormat,
    by: &str,
    area: &LatLonBox,
    files: &mut dyn TerrainFiles,
) -> Result<TileArea, TerrainError> {
    let edges = [
        area.south_lat_deg,
        area.north_lat_deg,
        area.west_lon_deg,
        area.east_lon_deg,
    ];
    if edges.iter().any(|e| !e.is_finite()) {
        return Err(TerrainError::Crop {
            message: format!("the area's edges must be finite degrees, not {edges:?}"),
        });
    }
    let floor = |deg: f64| deg.floor() as i32;
    let lats = floor(area.south_lat_deg - EDGE_SLACK_DEG).max(-90)
        ..=floor(area.north_lat_deg + EDGE_SLACK_DEG).min(89);
    let lons = floor(area.west_lon_deg - EDGE_SLACK_DEG).max(-180)
        ..=floor(area.east_lon_deg + EDGE_SLACK_DEG).min(179);
    let count = lats.clone().count() * lons.clone().count();
    if count > MAX_TILES {
        return Err(TerrainError::TooManyTiles {
            folder: folder.to_string(),
            tiles: count,
            limit: MAX_TILES,
        });
    }
    let mut set = Set {
        folder,
        format,
        by,
        files,
        tiles: Vec::with_capacity(count),
        decoded: None,
    };
    set.look_up(&lats, &lons)?;
    let side = set.samples_per_side()?;
    let n = side - 1;
    let step = 1.0 / n as f64;
    // The lattice's north-west sample: the northernmost tiles' north edge, the westernmost's west.
    let lattice = Georef::Geographic {
        nw_corner: LatLon {
            lat_deg: f64::from(*lats.end() + 1) + step / 2.0,
            lon_deg: f64::from(*lons.start()) - step / 2.0,
        },
        cell_lat_deg: step,
        cell_lon_deg: step,
    };
    let (rows, cols) = (lats.count() * n + 1, lons.count() * n + 1);
    let window = window_in(&lattice, rows, cols, area)?;
    check_size(folder, window.rows, window.cols)?;
    set.check_present(&window, n, area)?;

    let padded = pad(&window, FILL_MARGIN_SAMPLES, rows, cols);
    let mut heights = vec![f64::NAN; padded.rows * padded.cols];
    let mut seams = SeamReport::default();
    let mut tiles_read = Vec::new();
    for i in 0..set.tiles.len() {
        let Some(part) = intersect(&footprint(&set.tiles[i], n), &padded) else {
            continue;
        };
        let Some((path, values)) = set.part_of(i, &part, side)? else {
            continue;
        };
        for (r, line) in values.chunks_exact(part.cols).enumerate() {
            let out = (part.row + r - padded.row) * padded.cols + (part.col - padded.col);
            for (kept, v) in heights[out..out + part.cols].iter_mut().zip(line) {
                seams.merge(kept, *v);
            }
        }
        tiles_read.push(path);
    }
    let raster = Raster::new(
        folder,
        padded.rows,
        padded.cols,
        heights,
        Some(lattice.shifted(padded.row, padded.col)),
    )?;
    Ok(TileArea {
        raster,
        window: CellWindow {
            row: window.row - padded.row,
            col: window.col - padded.col,
            ..window
        },
        tiles_read,
        seams,
    })
}

/// The tiles an area meets, looked up in their folder, and the files that reach them.
struct Set<'a> {
    folder: &'a str,
    format: TileFormat,
    /// The terrain YAML naming the folder, for errors.
    by: &'a str,
    files: &'a mut dyn TerrainFiles,
    /// Row-major from the north-west.
    tiles: Vec<Tile>,
    /// The first GeoTIFF, decoded to learn the resolution: (its index, its raster).
    decoded: Option<(usize, Raster)>,
}

impl Set<'_> {
    fn fetch_error(&self, path: &str, source: std::io::Error) -> TerrainError {
        TerrainError::Fetch {
            path: path.to_string(),
            by: self.by.to_string(),
            source,
        }
    }

    /// Finds each tile of `lats` × `lons` (south-west corners) under its name or in lower case.
    fn look_up(
        &mut self,
        lats: &std::ops::RangeInclusive<i32>,
        lons: &std::ops::RangeInclusive<i32>,
    ) -> Result<(), TerrainError> {
        for (row, lat) in lats.clone().rev().enumerate() {
            for (col, lon) in lons.clone().enumerate() {
                let name = tile_file_name(lat, lon, self.format);
                let mut file = None;
                for candidate in [name.clone(), name.to_ascii_lowercase()] {
                    let path = join(self.folder, &candidate);
                    let size = self
                        .files
                        .size(&path)
                        .map_err(|e| self.fetch_error(&path, e))?;
                    if let Some(size) = size {
                        let side = match self.format {
                            TileFormat::Hgt => Some(side_of(&path, size)?),
                            TileFormat::Geotiff => None,
                        };
                        file = Some(TileFile { path, side });
                        break;
                    }
                }
                self.tiles.push(Tile {
                    row,
                    col,
                    name,
                    file,
                });
            }
        }
        Ok(())
    }

    /// Samples per tile side, the same for every tile present (a GeoTIFF tells by decoding: the
    /// first is kept for [`Set::part_of`]); SRTM3 when none is present (the error then lists them).
    fn samples_per_side(&mut self) -> Result<usize, TerrainError> {
        let Some(first) = self.tiles.iter().position(|t| t.file.is_some()) else {
            return Ok(1201);
        };
        let side = match self.format {
            TileFormat::Hgt => self.tiles[first].file.as_ref().and_then(|f| f.side),
            TileFormat::Geotiff => None,
        };
        let side = match side {
            Some(s) => s,
            None => {
                let raster = self.decode(first)?;
                let side = raster.rows;
                self.decoded = Some((first, raster));
                side
            }
        };
        let other = self.tiles.iter().find_map(|t| match &t.file {
            Some(TileFile {
                path,
                side: Some(s),
            }) if *s != side => Some((path.clone(), *s)),
            _ => None,
        });
        match other {
            Some((path, s)) => Err(self.resolutions(&path, side, s)),
            None => Ok(side),
        }
    }

    fn resolutions(&self, path: &str, side: usize, other: usize) -> TerrainError {
        let first = self.tiles.iter().find_map(|t| t.file.as_ref());
        TerrainError::TileResolutions {
            first: first.map(|f| f.path.clone()).unwrap_or_default(),
            first_side: side,
            second: path.to_string(),
            second_side: other,
        }
    }

    /// Refuses an area that needs a tile the folder lacks, naming every such tile.
    fn check_present(
        &self,
        window: &CellWindow,
        n: usize,
        area: &LatLonBox,
    ) -> Result<(), TerrainError> {
        let missing: Vec<String> = self
            .tiles
            .iter()
            .filter(|t| t.file.is_none() && needed(t, &self.tiles, window, n))
            .map(|t| t.name.clone())
            .collect();
        if missing.is_empty() {
            return Ok(());
        }
        Err(TerrainError::MissingTiles {
            folder: join(self.folder, ""),
            missing,
            south_lat_deg: area.south_lat_deg,
            north_lat_deg: area.north_lat_deg,
            west_lon_deg: area.west_lon_deg,
            east_lon_deg: area.east_lon_deg,
        })
    }

    /// The values of tile `i` in `part` (lattice samples, row-major), with its path; `None` for a
    /// tile the folder lacks.
    fn part_of(
        &mut self,
        i: usize,
        part: &CellWindow,
        side: usize,
    ) -> Result<Option<(String, Vec<f64>)>, TerrainError> {
        let tile = &self.tiles[i];
        let Some(path) = tile.file.as_ref().map(|f| f.path.clone()) else {
            return Ok(None);
        };
        let n = side - 1;
        let (first_row, first_col) = (part.row - tile.row * n, part.col - tile.col * n);
        let values = match self.format {
            TileFormat::Hgt => {
                // The tile's rows that the part covers, whole: one contiguous read.
                let row_bytes = side * 2;
                let bytes = self
                    .files
                    .read_range(&path, (first_row * row_bytes) as u64, part.rows * row_bytes)
                    .map_err(|e| self.fetch_error(&path, e))?;
                hgt_part(&bytes, side, first_col, part.cols)
            }
            TileFormat::Geotiff => {
                let raster = match self.decoded.take() {
                    Some((j, r)) if j == i => r,
                    _ => self.decode(i)?,
                };
                if raster.rows != side {
                    return Err(self.resolutions(&path, side, raster.rows));
                }
                let w = CellWindow {
                    row: first_row,
                    col: first_col,
                    ..*part
                };
                crate::terrain::window::crop_values(&raster.heights_m, side, &w)
            }
        };
        Ok(Some((path, values)))
    }

    /// Tile `i`'s GeoTIFF, decoded whole and checked by [`decode_tiff`].
    fn decode(&mut self, i: usize) -> Result<Raster, TerrainError> {
        let tile = &self.tiles[i];
        let path = tile
            .file
            .as_ref()
            .map(|f| f.path.clone())
            .unwrap_or_default();
        let bytes = self
            .files
            .read(&path)
            .map_err(|e| self.fetch_error(&path, e))?;
        decode_tiff(&path, &self.tiles[i].name, &bytes)
    }
}

/// The samples `first_col .. first_col + cols` of each row of an `.hgt` tile's `bytes` (whole rows
/// of `side` samples), metres, voids as NaN.
fn hgt_part(bytes: &[u8], side: usize, first_col: usize, cols: usize) -> Vec<f64> {
    bytes
        .chunks_exact(side * 2)
        .flat_map(|line| line[first_col * 2..(first_col + cols) * 2].chunks_exact(2))
        .map(|b| match i16::from_be_bytes([b[0], b[1]]) {
            VOID => f64::NAN,
            v => f64::from(v),
        })
        .collect()
}

/// Decodes the GeoTIFF tile `bytes` (at `path`, named `name`) and checks that it has the SRTM
/// layout where its name puts it: `(n + 1)²` samples of `1 / n`° (n = 1200 or 3600) in EPSG:4326, centred on the whole
/// degrees at its edges.
fn decode_tiff(path: &str, name: &str, bytes: &[u8]) -> Result<Raster, TerrainError> {
    let raster = crate::terrain::geotiff::parse(path, bytes, None)?.raster;
    let layout = |what: String| TerrainError::TileLayout {
        file: path.to_string(),
        what,
    };
    let side = raster.rows;
    if raster.cols != side || !(side == 1201 || side == 3601) {
        return Err(layout(format!(
            "{}×{} samples, not 1201² or 3601²",
            raster.rows, raster.cols
        )));
    }
    let step = 1.0 / (side - 1) as f64;
    let Some(Georef::Geographic {
        nw_corner,
        cell_lat_deg,
        cell_lon_deg,
    }) = raster.georef
    else {
        return Err(layout(
            "not in latitude/longitude degrees (EPSG:4326)".into(),
        ));
    };
    let (lat, lon) = crate::terrain::hgt::tile_corner(name).unwrap_or((0, 0));
    let want = (
        f64::from(lat) + 1.0 + step / 2.0,
        f64::from(lon) - step / 2.0,
    );
    const TOLERANCE_DEG: f64 = 1e-6;
    let off = (nw_corner.lat_deg - want.0)
        .abs()
        .max((nw_corner.lon_deg - want.1).abs());
    if (cell_lat_deg - step).abs() > 1e-9
        || (cell_lon_deg - step).abs() > 1e-9
        || off > TOLERANCE_DEG
    {
        return Err(layout(format!(
            "samples of {cell_lat_deg:.7}° × {cell_lon_deg:.7}° from the outer corner {:.7}, {:.7}; \
             its name needs 1/{}° from {:.7}, {:.7} (samples centred on the whole degrees at its edges)",
            nw_corner.lat_deg,
            nw_corner.lon_deg,
            side - 1,
            want.0,
            want.1
        )));
    }
    Ok(raster)
}

/// `folder/name`, or `name` when the folder is the YAML's own (`.` when the name is empty too).
fn join(folder: &str, name: &str) -> String {
    match (folder.trim_end_matches(['/', '\\']), name) {
        ("" | ".", "") => ".".to_string(),
        ("" | ".", _) => name.to_string(),
        (f, "") => f.to_string(),
        (f, _) => format!("{f}/{name}"),
    }
}

/// Samples per side of an `.hgt` tile of `size` bytes.
fn side_of(path: &str, size: u64) -> Result<usize, TerrainError> {
    match size {
        2_884_802 => Ok(1201),
        25_934_402 => Ok(3601),
        _ => Err(TerrainError::HgtSize {
            file: path.to_string(),
            size: usize::try_from(size).unwrap_or(usize::MAX),
        }),
    }
}

/// The lattice samples a tile holds: `n + 1` rows and columns, sharing its edges with its neighbours.
fn footprint(tile: &Tile, n: usize) -> CellWindow {
    CellWindow {
        row: tile.row * n,
        col: tile.col * n,
        rows: n + 1,
        cols: n + 1,
    }
}

/// The samples two windows share, if any.
fn intersect(a: &CellWindow, b: &CellWindow) -> Option<CellWindow> {
    let row = a.row.max(b.row);
    let col = a.col.max(b.col);
    let row_end = (a.row + a.rows).min(b.row + b.rows);
    let col_end = (a.col + a.cols).min(b.col + b.cols);
    (row < row_end && col < col_end).then(|| CellWindow {
        row,
        col,
        rows: row_end - row,
        cols: col_end - col,
    })
}

/// `w` grown by `margin` on every side, within a lattice of `rows × cols`.
fn pad(w: &CellWindow, margin: usize, rows: usize, cols: usize) -> CellWindow {
    let row = w.row.saturating_sub(margin);
    let col = w.col.saturating_sub(margin);
    CellWindow {
        row,
        col,
        rows: (w.row + w.rows + margin).min(rows) - row,
        cols: (w.col + w.cols + margin).min(cols) - col,
    }
}

/// Whether the area's `window` needs `tile`: it holds a sample of the window that no other tile
/// present holds. Only a tile whose part of the window is one edge row or column can be spared (a
/// part of two rows and columns holds a sample of the tile's interior).
fn needed(tile: &Tile, tiles: &[Tile], window: &CellWindow, n: usize) -> bool {
    let Some(part) = intersect(&footprint(tile, n), window) else {
        return false;
    };
    if part.rows > 1 && part.cols > 1 {
        return true;
    }
    let holds = |t: &Tile, r: usize, c: usize| {
        (t.row * n..=t.row * n + n).contains(&r) && (t.col * n..=t.col * n + n).contains(&c)
    };
    (part.row..part.row + part.rows).any(|r| {
        (part.col..part.col + part.cols).any(|c| {
            !tiles
                .iter()
                .any(|t| t.file.is_some() && !std::ptr::eq(t, tile) && holds(t, r, c))
        })
    })
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::io;

    use super::*;

    /// A folder of synthetic SRTM3 tiles whose samples are computed, not stored: `height(tile,
    /// row, col)`; counts the bytes read.
    struct Synthetic {
        /// Tile file name → samples per side.
        tiles: BTreeMap<String, usize>,
        /// Bytes handed out by ranged reads.
        bytes_read: usize,
    }

    /// The sample of `name` at (row, col): the tile's own value, so that a mosaic's sample tells
    /// which tile it came from. N43E006 holds 1000 + row, N43E007 2000 + col, the others 3000.
    fn sample(name: &str, row: usize, col: usize) -> i16 {
        match name {
            "N43E006.hgt" => 1000 + row as i16,
            "N43E007.hgt" => 2000 + col as i16,
            _ => 3000,
        }
    }

    fn base(path: &str) -> &str {
        path.rsplit('/').next().unwrap_or(path)
    }

    impl Synthetic {
        fn new(names: &[&str]) -> Self {
            Self {
                tiles: names.iter().map(|n| (n.to_string(), 1201)).collect(),
                bytes_read: 0,
            }
        }
    }

    impl TerrainFiles for Synthetic {
        fn read(&mut self, path: &str) -> io::Result<Vec<u8>> {
            let side = self.tiles[base(path)];
            self.read_range(path, 0, side * side * 2)
        }
        fn size(&mut self, path: &str) -> io::Result<Option<u64>> {
            Ok(self.tiles.get(base(path)).map(|s| (s * s * 2) as u64))
        }
        fn read_range(&mut self, path: &str, offset: u64, len: usize) -> io::Result<Vec<u8>> {
            let path = base(path);
            let side = self.tiles[path];
            let first = offset as usize / 2;
            self.bytes_read += len;
            Ok((first..first + len / 2)
                .flat_map(|i| sample(path, i / side, i % side).to_be_bytes())
                .collect())
        }
    }

    /// `area` of the `.hgt` set in `folder` of `set`.
    fn read(set: &mut Synthetic, folder: &str, area: &LatLonBox) -> Result<TileArea, TerrainError> {
        read_area(folder, TileFormat::Hgt, "t.yaml", area, set)
    }

    fn area(south: f64, north: f64, west: f64, east: f64) -> LatLonBox {
        LatLonBox {
            north_lat_deg: north,
            south_lat_deg: south,
            west_lon_deg: west,
            east_lon_deg: east,
        }
    }

    #[test]
    fn tile_names_are_srtm_names() {
        assert_eq!(tile_name(43, 6), "N43E006.hgt");
        assert_eq!(tile_name(-33, -71), "S33W071.hgt");
        assert_eq!(tile_name(0, -1), "N00W001.hgt");
        assert_eq!(tile_name(-1, 0), "S01E000.hgt");
        assert_eq!(join("tiles/", "N43E006.hgt"), "tiles/N43E006.hgt");
        assert_eq!(join(".", "N43E006.hgt"), "N43E006.hgt");
    }

    #[test]
    fn the_seam_column_is_one_column_with_the_higher_value() {
        let mut set = Synthetic::new(&["N43E006.hgt", "N43E007.hgt"]);
        // 0.1° either side of 7°E: 120 samples west of the seam, the seam, 120 east.
        let t = read(&mut set, "", &area(43.5, 43.6, 6.9, 7.1)).unwrap();
        let w = t.window;
        // 0.2° of samples and both edge samples: no second copy of the seam.
        assert_eq!(w.cols, 241, "one seam column");
        let at = |r: usize, c: usize| t.raster.get(w.row + r, w.col + c).unwrap();
        let seam = (0..w.cols)
            .find(|&c| at(0, c) >= 2000.0 && at(0, c - 1) < 2000.0)
            .unwrap();
        // West of the seam N43E006's rows, on it the higher value (N43E007's 2000 + col 0), east of
        // it N43E007's columns: no step, no shift, no copy.
        // The area's first row in N43E006: from the latitude of its cell centre.
        let g = t.raster.georef.as_ref().unwrap();
        let row = ((44.0 - g.to_latlon(w.row as f64 + 0.5, 0.0).lat_deg) * 1200.0).round() as i16;
        assert_eq!(row, 480, "43.6°N is row 480 of N43E006");
        assert_eq!(at(0, seam - 1), f64::from(1000 + row));
        assert_eq!(at(0, seam), 2000.0);
        assert_eq!(at(0, seam + 1), 2001.0);
        assert_eq!(at(0, seam + 120), 2120.0);
        assert_eq!(t.tiles_read, ["N43E006.hgt", "N43E007.hgt"]);
        assert_eq!(
            t.seams.compared, t.raster.rows,
            "every row of the seam, compared once"
        );
        // The seam is on 7°E: the georeference puts its cell centre there.
        let centre = g.to_latlon(0.5, (w.col + seam) as f64 + 0.5);
        assert!((centre.lon_deg - 7.0).abs() < 1e-9, "{centre:?}");
    }

    #[test]
    fn a_corner_of_each_of_four_tiles_reads_four_corners() {
        let names = ["N43E006.hgt", "N43E007.hgt", "N44E006.hgt", "N44E007.hgt"];
        let mut set = Synthetic::new(&names);
        let t = read(&mut set, "", &area(43.95, 44.05, 6.95, 7.05)).unwrap();
        assert_eq!(t.tiles_read.len(), 4);
        assert_eq!((t.window.rows, t.window.cols), (121, 121));
        // Each tile read in its rows the area (and the fill margin) needs, whole rows: about
        // (60 + 64) rows of 2402 bytes per tile, far from 4 × 2.9 MB.
        let rows_per_tile = 60 + 1 + FILL_MARGIN_SAMPLES + 1;
        assert!(
            set.bytes_read <= 4 * rows_per_tile * 1201 * 2,
            "{} bytes read",
            set.bytes_read
        );
    }

    #[test]
    fn missing_tiles_are_named_and_an_edge_alone_needs_none() {
        let mut set = Synthetic::new(&["N43E006.hgt"]);
        let e = read(&mut set, "srtm", &area(43.5, 43.6, 6.9, 7.1)).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(&e, TerrainError::MissingTiles { missing, .. } if missing == &["N43E007.hgt"]),
            "{msg}"
        );
        assert!(msg.contains("`srtm` lacks 1 tile(s)"), "{msg}");
        // An area whose east edge is the seam meets N43E007 only in the column N43E006 holds too.
        let mut set = Synthetic::new(&["N43E006.hgt"]);
        let t = read(&mut set, "", &area(43.5, 43.6, 6.9, 7.0)).unwrap();
        assert_eq!(t.tiles_read, ["N43E006.hgt"]);
        // Every tile of an area in none of them, named.
        let mut empty = Synthetic::new(&[]);
        let e = read(&mut empty, "", &area(10.5, 11.5, 20.5, 20.6)).unwrap_err();
        assert!(e.to_string().contains("N11E020.hgt, N10E020.hgt"), "{e}");
    }

    #[test]
    fn lower_case_names_mixed_resolutions_and_bad_sizes() {
        let mut set = Synthetic::new(&["n43e006.hgt"]);
        assert!(read(&mut set, "", &area(43.5, 43.6, 6.5, 6.6)).is_ok());
        let mut set = Synthetic::new(&["N43E006.hgt", "N43E007.hgt"]);
        set.tiles.insert("N43E007.hgt".into(), 3601);
        let e = read(&mut set, "", &area(43.5, 43.6, 6.9, 7.1)).unwrap_err();
        assert!(matches!(e, TerrainError::TileResolutions { .. }), "{e}");
        set.tiles.insert("N43E007.hgt".into(), 1000);
        let e = read(&mut set, "", &area(43.5, 43.6, 6.9, 7.1)).unwrap_err();
        assert!(e.to_string().contains("N43E007.hgt: 2000000 bytes"), "{e}");
    }

    #[test]
    fn areas_too_wide_or_not_boxes_are_refused_before_a_tile_is_opened() {
        let mut set = Synthetic::new(&[]);
        let e = read(&mut set, "", &area(0.5, 8.5, 0.5, 8.5)).unwrap_err();
        assert!(
            matches!(e, TerrainError::TooManyTiles { tiles: 81, .. }),
            "{e}"
        );
        for bad in [
            area(43.6, 43.5, 6.9, 7.1),
            area(f64::NAN, 43.5, 6.9, 7.1),
            area(43.5, f64::INFINITY, 6.9, 7.1),
        ] {
            assert!(read(&mut set, "", &bad).is_err(), "{bad:?}");
        }
        // 6 × 5 SRTM3 tiles are more cells than a terrain holds.
        let names: Vec<String> = (40..46)
            .flat_map(|lat| (0..5).map(move |lon| tile_name(lat, lon)))
            .collect();
        let mut big = Synthetic::new(&names.iter().map(String::as_str).collect::<Vec<_>>());
        let e = read(&mut big, "", &area(40.0, 45.9, 0.1, 4.9)).unwrap_err();
        assert!(matches!(e, TerrainError::TooLarge { .. }), "{e}");
        assert_eq!(big.bytes_read, 0);
    }
}
