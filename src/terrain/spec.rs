//! The terrain YAML schema ([`TerrainFile`]) and its validation. See the [`crate::terrain`] module docs
//! for the format with examples.

use serde::{Deserialize, Serialize};

use crate::geo::{Georef, LatLon};
use crate::terrain::bounds::{UTM_EASTING_RANGE_M, UTM_NORTHING_RANGE_M};
use crate::terrain::voids::VoidPolicy;
use crate::terrain::window::{CellWindow, LatLonBox};
use crate::terrain::{BlockError, Crs, TerrainError};

/// A terrain YAML file as written. Parse with [`TerrainFile::from_yaml`], which also validates it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TerrainFile {
    /// The grid's name; the file stem when absent.
    #[serde(default)]
    pub(crate) name: Option<String>,
    /// Local tangent plane georeference of a `heights_csv` grid: the outer north-west corner of cell
    /// (0,0); needs `cell_size_m`.
    #[serde(default)]
    origin: Option<LatLon>,
    /// Cell edge in metres of a `heights_csv` grid placed by `origin` or `utm`.
    #[serde(default)]
    cell_size_m: Option<f64>,
    /// UTM georeference of a `heights_csv` grid; needs `cell_size_m`.
    #[serde(default)]
    utm: Option<UtmPlacement>,
    /// Latitude/longitude georeference of a `heights_csv` grid.
    #[serde(default)]
    geographic: Option<GeographicPlacement>,
    /// Heights CSV, relative to the YAML: rows × cols numbers, metres AMSL, row 0 = north.
    #[serde(default)]
    heights_csv: Option<String>,
    /// Optional obstacle mask CSV of the final grid's size (after crop and downsample): 0/1, 1 = obstacle.
    #[serde(default)]
    pub(crate) obstacles_csv: Option<String>,
    /// A DEM file instead of `heights_csv`.
    #[serde(default)]
    pub(crate) source: Option<DemSource>,
    /// A folder of SRTM tiles instead of `heights_csv` or `source`, read for an area.
    #[serde(default)]
    tiles: Option<TileSetSource>,
    /// Optional crop window, applied to the source before downsampling.
    #[serde(default)]
    pub(crate) crop: Option<CropSpec>,
    /// Downsample factor (≥ 1): a cell becomes a block of `downsample²` source cells, with the block's
    /// highest elevation. Default 1.
    #[serde(default = "one")]
    pub(crate) downsample: usize,
    /// What source voids (NODATA) become: `obstacle` (default) or `fill`.
    #[serde(default)]
    pub(crate) voids: VoidPolicy,
    /// Permanent no-fly polygons of this terrain, rasterised as obstacles.
    #[serde(default)]
    pub(crate) no_fly: Vec<NoFlyPolygon>,
}

fn one() -> usize {
    1
}

/// Hemisphere of a UTM zone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum Hemisphere {
    /// Northern (no false northing).
    North,
    /// Southern (false northing 10 000 km).
    South,
}

/// `utm:` — a grid in a UTM zone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct UtmPlacement {
    /// Zone 1..=60.
    pub(crate) zone: u8,
    /// `north` or `south`.
    hemisphere: Hemisphere,
    /// Easting of the outer north-west corner of cell (0,0), metres.
    nw_easting_m: f64,
    /// Northing of the outer north-west corner of cell (0,0), metres.
    nw_northing_m: f64,
}

/// `geographic:` — a grid of degree cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GeographicPlacement {
    /// The outer north-west corner of cell (0,0).
    nw_corner: LatLon,
    /// Cell height, degrees of latitude.
    cell_lat_deg: f64,
    /// Cell width, degrees of longitude.
    cell_lon_deg: f64,
}

/// DEM file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum DemFormat {
    /// ESRI ASCII grid.
    Asc,
    /// SRTM `.hgt`.
    Hgt,
    /// GeoTIFF.
    Geotiff,
}

impl DemFormat {
    /// The format a file name's extension implies.
    pub(crate) fn from_name(name: &str) -> Option<DemFormat> {
        match extension(name).as_str() {
            "asc" => Some(DemFormat::Asc),
            "hgt" => Some(DemFormat::Hgt),
            "tif" | "tiff" => Some(DemFormat::Geotiff),
            _ => None,
        }
    }
}

/// The lower-case extension of a file name, or "".
pub(crate) fn extension(name: &str) -> String {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
    match base.rsplit_once('.') {
        Some((stem, ext)) if !stem.is_empty() => ext.to_ascii_lowercase(),
        _ => String::new(),
    }
}

/// `source:` — a DEM file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DemSource {
    /// `asc`, `hgt` or `geotiff`; from the path's extension when absent.
    #[serde(default)]
    format: Option<DemFormat>,
    /// The file, relative to the YAML.
    pub(crate) path: String,
    /// The CRS: required for `.asc` (which has none), optional for GeoTIFFs without GeoKeys (and then it
    /// must agree with the file's).
    #[serde(default)]
    crs: Option<CrsSpec>,
    /// For `.hgt` files not named like `N46E008`: the tile name giving its south-west corner.
    #[serde(default)]
    tile: Option<String>,
}

/// `tiles:` — a folder of SRTM `.hgt` tiles under their standard names (`N43E006.hgt`), read as one
/// terrain for an area: the terrain's `crop` box, or the area of the mission that loads it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TileSetSource {
    /// The folder, relative to the YAML.
    folder: String,
    /// `hgt` (default) or `geotiff` (`N43E006.tif` in the SRTM layout).
    #[serde(default)]
    pub(crate) format: crate::terrain::tileset::TileFormat,
}

/// `crs:` — `{utm_zone: 10, hemisphere: north}` or `{epsg: 26910}` (4326, 326zz, 327zz, 269zz).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CrsSpec {
    /// UTM zone 1..=60 (with `hemisphere`).
    #[serde(default)]
    utm_zone: Option<u8>,
    /// `north` or `south` (with `utm_zone`).
    #[serde(default)]
    hemisphere: Option<Hemisphere>,
    /// An EPSG code instead.
    #[serde(default)]
    epsg: Option<u32>,
}

impl CrsSpec {
    /// The CRS, or what is wrong with the block.
    fn crs(&self) -> Result<Crs, BlockError> {
        match (self.utm_zone, self.hemisphere, self.epsg) {
            (Some(zone), Some(h), None) => {
                if (1..=60).contains(&zone) {
                    Ok(Crs::Utm {
                        zone,
                        northern: h == Hemisphere::North,
                    })
                } else {
                    Err(BlockError::UtmZone(zone))
                }
            }
            (None, None, Some(code)) => Crs::from_epsg(code).ok_or(BlockError::Epsg(code)),
            _ => Err(BlockError::CrsKeys),
        }
    }
}

/// `crop:` — `{row, col, rows, cols}` in source cells, or a latitude/longitude box
/// `{north_lat_deg, south_lat_deg, west_lon_deg, east_lon_deg}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CropSpec {
    /// First source row (north edge).
    #[serde(default)]
    pub(crate) row: Option<usize>,
    /// First source column (west edge).
    #[serde(default)]
    pub(crate) col: Option<usize>,
    /// Rows kept.
    #[serde(default)]
    pub(crate) rows: Option<usize>,
    /// Columns kept.
    #[serde(default)]
    pub(crate) cols: Option<usize>,
    /// North edge of the box, degrees.
    #[serde(default)]
    north_lat_deg: Option<f64>,
    /// South edge of the box, degrees.
    #[serde(default)]
    south_lat_deg: Option<f64>,
    /// West edge of the box, degrees.
    #[serde(default)]
    west_lon_deg: Option<f64>,
    /// East edge of the box, degrees.
    #[serde(default)]
    east_lon_deg: Option<f64>,
}

/// A validated crop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Crop {
    /// Rows and columns of the source.
    Cells(CellWindow),
    /// A latitude/longitude box: every cell meeting it.
    Box(LatLonBox),
}

impl CropSpec {
    /// The crop, or what is wrong with the block.
    pub(crate) fn crop(&self) -> Result<Crop, BlockError> {
        let cells = [self.row, self.col, self.rows, self.cols];
        let deg = [
            self.north_lat_deg,
            self.south_lat_deg,
            self.west_lon_deg,
            self.east_lon_deg,
        ];
        let any_cells = cells.iter().any(Option::is_some);
        let any_deg = deg.iter().any(Option::is_some);
        match (any_cells, any_deg) {
            (true, false) => match cells {
                [Some(row), Some(col), Some(rows), Some(cols)] => Ok(Crop::Cells(CellWindow {
                    row,
                    col,
                    rows,
                    cols,
                })),
                _ => Err(BlockError::CropCellKeys),
            },
            (false, true) => match deg {
                [Some(n), Some(s), Some(w), Some(e)] => {
                    if [n, s, w, e].iter().any(|v| !v.is_finite())
                        || n.abs() > 90.0
                        || s.abs() > 90.0
                    {
                        return Err(BlockError::CropBoxRange);
                    }
                    Ok(Crop::Box(LatLonBox {
                        north_lat_deg: n,
                        south_lat_deg: s,
                        west_lon_deg: w,
                        east_lon_deg: e,
                    }))
                }
                _ => Err(BlockError::CropBoxKeys),
            },
            (true, true) => Err(BlockError::CropBoth),
            (false, false) => Err(BlockError::CropEmpty),
        }
    }
}

/// A permanent no-fly polygon of a terrain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct NoFlyPolygon {
    /// A name for messages.
    #[serde(default)]
    pub(crate) name: Option<String>,
    /// Vertices in order (at least three); the polygon closes itself.
    pub(crate) polygon: Vec<LatLon>,
}

/// Where the heights come from, validated.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum HeightsSource {
    /// Our CSV, with an optional georeference from `origin`/`utm`/`geographic`.
    Csv {
        /// The CSV path as written.
        path: String,
        /// Its georeference.
        georef: Option<Georef>,
    },
    /// A folder of SRTM tiles.
    Tiles {
        /// The folder as written.
        folder: String,
        /// Their format.
        format: crate::terrain::tileset::TileFormat,
    },
    /// A DEM file.
    Dem {
        /// The file as written.
        path: String,
        /// Its format.
        format: DemFormat,
        /// CRS from `crs:`.
        crs: Option<Crs>,
        /// Tile name override.
        tile: Option<String>,
    },
}

impl TerrainFile {
    /// Parses and validates a terrain YAML; `file` names it in errors.
    pub(crate) fn from_yaml(file: &str, text: &str) -> Result<TerrainFile, TerrainError> {
        let t: TerrainFile = serde_yaml::from_str(text).map_err(|source| TerrainError::Yaml {
            file: file.to_string(),
            source,
        })?;
        t.heights_source(file)?;
        t.crop(file)?;
        let config = |message: String| TerrainError::Config {
            file: file.to_string(),
            message,
        };
        if t.downsample == 0 || t.downsample > 1000 {
            return Err(config(format!(
                "downsample {} is not 1..=1000",
                t.downsample
            )));
        }
        for (i, z) in t.no_fly.iter().enumerate() {
            if z.polygon.len() < 3 {
                return Err(config(format!("no_fly[{i}] needs at least 3 vertices")));
            }
        }
        Ok(t)
    }

    /// The validated crop, if any.
    pub(crate) fn crop(&self, file: &str) -> Result<Option<Crop>, TerrainError> {
        self.crop
            .as_ref()
            .map(|c| c.crop())
            .transpose()
            .map_err(|e| TerrainError::Config {
                file: file.to_string(),
                message: e.to_string(),
            })
    }

    /// Where the heights come from, validated: exactly one of `heights_csv` and `source`, and a
    /// consistent georeference.
    pub(crate) fn heights_source(&self, file: &str) -> Result<HeightsSource, TerrainError> {
        let config = |message: &str| config_error(file, message);
        let placed = [
            self.origin.is_some(),
            self.utm.is_some(),
            self.geographic.is_some(),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if let Some(tiles) = &self.tiles {
            if self.heights_csv.is_some() || self.source.is_some() {
                return Err(config(
                    "give one of `heights_csv`, `source` and `tiles`, not several",
                ));
            }
            if placed > 0 || self.cell_size_m.is_some() {
                return Err(config(
                    "`origin`, `utm`, `geographic` and `cell_size_m` place a `heights_csv` grid; \
                     SRTM `tiles` are placed by their names",
                ));
            }
            if matches!(self.crop(file)?, Some(Crop::Cells(_))) {
                return Err(config(
                    "a tile set is cropped by a latitude/longitude box (north_lat_deg, ...), not by \
                     rows and columns",
                ));
            }
            return Ok(HeightsSource::Tiles {
                folder: tiles.folder.clone(),
                format: tiles.format,
            });
        }
        match (&self.heights_csv, &self.source) {
            (Some(_), Some(_)) => Err(config("give either `heights_csv` or `source`, not both")),
            (None, None) => Err(config(
                "no heights: give `heights_csv`, `source` or `tiles`",
            )),
            (None, Some(src)) => {
                if placed > 0 || self.cell_size_m.is_some() {
                    return Err(config(
                        "`origin`, `utm`, `geographic` and `cell_size_m` place a `heights_csv` grid; \
                         a DEM `source` carries its own placement (give an .asc its `source.crs`)",
                    ));
                }
                dem_source(src, file)
            }
            (Some(path), None) => {
                if placed > 1 {
                    return Err(config("give at most one of `origin`, `utm`, `geographic`"));
                }
                Ok(HeightsSource::Csv {
                    path: path.clone(),
                    georef: self.csv_georef(file)?,
                })
            }
        }
    }

    /// The georeference of a `heights_csv` grid (at most one of `origin`, `utm`, `geographic`).
    fn csv_georef(&self, file: &str) -> Result<Option<Georef>, TerrainError> {
        let config = |message: &str| config_error(file, message);
        let size = match self.cell_size_m {
            Some(s) if !(s.is_finite() && s > 0.0) => {
                return Err(config(&format!(
                    "cell_size_m {s} must be a positive number of metres"
                )))
            }
            s => s,
        };
        let georef = if let Some(o) = self.origin {
            let Some(cell_size_m) = size else {
                return Err(config("`origin` needs `cell_size_m`"));
            };
            if !(o.lat_deg.abs() < 90.0 && o.lon_deg.abs() <= 180.0) {
                return Err(config(
                    "origin: latitude must be within ±90 (exclusive), longitude ±180",
                ));
            }
            Some(Georef::LocalTangent {
                origin: o,
                cell_size_m,
            })
        } else if let Some(u) = self.utm {
            let Some(cell_size_m) = size else {
                return Err(config("`utm` needs `cell_size_m`"));
            };
            if !(1..=60).contains(&u.zone) {
                return Err(config(&format!("utm.zone {} is not 1..=60", u.zone)));
            }
            if !(u.nw_easting_m.is_finite() && u.nw_northing_m.is_finite()) {
                return Err(config("utm: easting and northing must be finite"));
            }
            if !UTM_EASTING_RANGE_M.contains(&u.nw_easting_m) {
                return Err(config(&format!(
                    "utm.nw_easting_m {} m is not a UTM easting ({} ..= {} m)",
                    u.nw_easting_m,
                    UTM_EASTING_RANGE_M.start(),
                    UTM_EASTING_RANGE_M.end()
                )));
            }
            if !UTM_NORTHING_RANGE_M.contains(&u.nw_northing_m) {
                return Err(config(&format!(
                    "utm.nw_northing_m {} m is not a UTM northing ({} ..= {} m)",
                    u.nw_northing_m,
                    UTM_NORTHING_RANGE_M.start(),
                    UTM_NORTHING_RANGE_M.end()
                )));
            }
            Some(Georef::Utm {
                zone: u.zone,
                northern: u.hemisphere == Hemisphere::North,
                nw_easting_m: u.nw_easting_m,
                nw_northing_m: u.nw_northing_m,
                cell_size_m,
            })
        } else if let Some(g) = self.geographic {
            if size.is_some() {
                return Err(config(
                    "`geographic` grids give `cell_lat_deg`/`cell_lon_deg`, not `cell_size_m`",
                ));
            }
            let ok = |v: f64| v.is_finite() && v > 0.0 && v <= 10.0;
            if !(ok(g.cell_lat_deg) && ok(g.cell_lon_deg)) {
                return Err(config(
                    "geographic: cell_lat_deg and cell_lon_deg must be in (0, 10]",
                ));
            }
            if !(g.nw_corner.lat_deg.abs() <= 90.0 && g.nw_corner.lon_deg.abs() <= 180.0) {
                return Err(config(
                    "geographic.nw_corner is not a valid latitude/longitude",
                ));
            }
            Some(Georef::Geographic {
                nw_corner: g.nw_corner,
                cell_lat_deg: g.cell_lat_deg,
                cell_lon_deg: g.cell_lon_deg,
            })
        } else {
            if size.is_some() {
                return Err(config("`cell_size_m` needs `origin` or `utm`"));
            }
            None
        };
        Ok(georef)
    }
}

/// A `TerrainError::Config` of `file`.
fn config_error(file: &str, message: &str) -> TerrainError {
    TerrainError::Config {
        file: file.to_string(),
        message: message.to_string(),
    }
}

/// A DEM `source:` validated: its format (given, or by the extension), its CRS and tile.
fn dem_source(src: &DemSource, file: &str) -> Result<HeightsSource, TerrainError> {
    let config = |message: &str| config_error(file, message);
    let format = match src.format.or_else(|| DemFormat::from_name(&src.path)) {
        Some(f) => f,
        None => {
            return Err(config(&format!(
                "source.path `{}`: cannot tell the format from the extension; set source.format \
                 (asc, hgt, geotiff)",
                src.path
            )))
        }
    };
    let crs = src
        .crs
        .as_ref()
        .map(|c| c.crs())
        .transpose()
        .map_err(|m| config(&format!("source.{m}")))?;
    match format {
        DemFormat::Hgt if crs.is_some() => {
            return Err(config(
                "source.crs: an .hgt tile is always WGS84 degrees; use `tile` to place it",
            ))
        }
        DemFormat::Asc | DemFormat::Geotiff if src.tile.is_some() => {
            return Err(config("source.tile is for .hgt files only"))
        }
        _ => {}
    }
    Ok(HeightsSource::Dem {
        path: src.path.clone(),
        format,
        crs,
        tile: src.tile.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(yaml: &str) -> String {
        TerrainFile::from_yaml("t.yaml", yaml)
            .unwrap_err()
            .full_message()
    }

    #[test]
    fn paper_format_parses() {
        let t = TerrainFile::from_yaml(
            "t.yaml",
            "name: paper-30x30\norigin: {lat_deg: 47.397742, lon_deg: 8.545594}\ncell_size_m: 10.0\n\
             heights_csv: h.csv\nobstacles_csv: o.csv\n",
        )
        .unwrap();
        assert_eq!(
            t.heights_source("t.yaml").unwrap(),
            HeightsSource::Csv {
                path: "h.csv".into(),
                georef: Some(Georef::LocalTangent {
                    origin: LatLon {
                        lat_deg: 47.397742,
                        lon_deg: 8.545594
                    },
                    cell_size_m: 10.0
                })
            }
        );
        assert_eq!(t.downsample, 1);
        assert_eq!(t.voids, VoidPolicy::Obstacle);
    }

    #[test]
    fn dem_source_parses() {
        let t = TerrainFile::from_yaml(
            "t.yaml",
            "source: {path: a.asc, crs: {utm_zone: 10, hemisphere: north}}\ncrop: {row: 1, col: 2, rows: 3, cols: 4}\n\
             downsample: 2\nvoids: fill\n",
        )
        .unwrap();
        assert!(matches!(
            t.heights_source("t.yaml").unwrap(),
            HeightsSource::Dem {
                format: DemFormat::Asc,
                crs: Some(Crs::Utm {
                    zone: 10,
                    northern: true
                }),
                ..
            }
        ));
        assert_eq!(
            t.crop("t.yaml").unwrap(),
            Some(Crop::Cells(CellWindow {
                row: 1,
                col: 2,
                rows: 3,
                cols: 4
            }))
        );
    }

    #[test]
    fn mistakes_are_named() {
        assert!(err("heights_csv: h.csv\nheight_csv: x\n").contains("unknown field `height_csv`"));
        assert!(
            err("heights_csv: h.csv\norigin: {lat_deg: 1, lon_deg: 2}\n")
                .contains("`origin` needs `cell_size_m`")
        );
        assert!(
            err("heights_csv: h.csv\ncell_size_m: -1\norigin: {lat_deg: 1, lon_deg: 2}\n")
                .contains("cell_size_m -1")
        );
        assert!(
            err("source: {path: a.asc}\ncell_size_m: 10\n").contains("carries its own placement")
        );
        assert!(err("source: {path: a.dem}\n").contains("cannot tell the format"));
        assert!(
            err("source: {path: a.asc, crs: {utm_zone: 61, hemisphere: north}}\n")
                .contains("not 1..=60")
        );
        assert!(err("source: {path: a.asc, crs: {epsg: 3857}}\n")
            .contains("epsg 3857 is not supported"));
        assert!(err("source: {path: a.hgt}\ncrop: {row: 1, col: 2}\n").contains("needs all of"));
        assert!(
            err("source: {path: a.hgt}\ncrop: {row: 1, north_lat_deg: 2}\n").contains("not both")
        );
        assert!(err("source: {path: a.hgt}\ndownsample: 0\n").contains("downsample 0"));
        assert!(err("source: {path: a.hgt}\nvoids: ignore\n").contains("unknown variant `ignore`"));
        assert!(err("name: x\n").contains("no heights"));
        assert!(err(
            "heights_csv: h.csv\ncell_size_m: 10\nutm: {zone: 11, hemisphere: north, nw_easting_m: 376313, nw_northing_m: 1e15}\n"
        )
        .contains("utm.nw_northing_m 1000000000000000 m is not a UTM northing"));
        assert!(err("heights_csv: a\nsource: {path: b.hgt}\n").contains("not both"));
    }
}
