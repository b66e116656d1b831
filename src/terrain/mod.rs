//! Terrain grids: elevations in metres AMSL, obstacle masks and georeference, loaded from bytes.
//!
//! Everything here is pure: parsers take bytes or text, and [`load`] reads the files a terrain YAML
//! names through a caller-supplied `fetch` (the CLI's `terrain_file` does the disk side).
//!
//! # Formats
//!
//! [`load`] picks the format by the file name's extension:
//!
//! | extension | format | georeference |
//! | --- | --- | --- |
//! | `.yaml`, `.yml` | terrain YAML (below) | as the YAML says |
//! | `.csv` | heights CSV (`csv`) | none |
//! | `.asc` | ESRI ASCII grid (`asc`) | none (give a YAML with `source.crs`) |
//! | `.hgt` | SRTM tile (`hgt`), named like `N46E008.hgt` | WGS84 degrees |
//! | `.tif`, `.tiff` | GeoTIFF DEM ([`geotiff`]) | EPSG:4326, UTM 326zz/327zz/269zz |
//!
//! A bare DEM loads whole, voids as obstacles. A terrain YAML adds cropping, downsampling, void policy,
//! obstacle masks and no-fly polygons; or names a folder of SRTM tiles (`tileset`) read as one
//! terrain for an area, across the tiles' shared edges (`seam`).
//!
//! ```yaml
//! tiles: {folder: srtm3-provence}   # N43E006.hgt, N43E007.hgt, ...; format: geotiff for N43E006.tif
//! # crop: {north_lat_deg: .., ...}  # the area; without it, the mission's (see `load_for_area`)
//! ```
//!
//! The other way, [`dat`] writes a grid's heights as ArduPilot's SD-card terrain files (`NxxEyyy.DAT`).
//!
//! # Terrain YAML
//!
//! Paths are relative to the YAML; unknown keys are an error.
//!
//! ```yaml
//! # A CSV grid on the local tangent plane at its north-west corner:
//! name: paper-30x30                                   # optional, default: the file stem
//! origin: {lat_deg: 47.397742, lon_deg: 8.545594}     # outer north-west corner of cell (0,0)
//! cell_size_m: 10.0
//! heights_csv: paper-30x30.heights.csv   # rows × cols numbers, metres AMSL, row 0 = north; comma-separated
//! obstacles_csv: paper-30x30.obstacles.csv   # optional, rows × cols of 0/1 (1 = obstacle)
//! ```
//!
//! Instead of `origin`, a CSV grid may be placed in a UTM zone (`cell_size_m` still gives the cell
//! size) or on a degree grid:
//!
//! ```yaml
//! utm: {zone: 11, hemisphere: north, nw_easting_m: 376313.655, nw_northing_m: 3807917.828}
//! geographic: {nw_corner: {lat_deg: 47.0, lon_deg: 8.0}, cell_lat_deg: 0.000833333, cell_lon_deg: 0.000833333}
//! ```
//!
//! A DEM source instead of `heights_csv`, with optional crop, downsample and void policy:
//!
//! ```yaml
//! source:
//!   path: N46E008.hgt
//!   format: hgt              # optional: asc | hgt | geotiff, default from the extension
//!   tile: N46E008            # optional, .hgt only: when the file name is not the tile name
//!   crs: {utm_zone: 10, hemisphere: north}   # .asc: required for a georeference; or {epsg: 26910}
//! crop: {north_lat_deg: 46.70, south_lat_deg: 46.60, west_lon_deg: 8.10, east_lon_deg: 8.25}
//! # or crop: {row: 300, col: 120, rows: 100, cols: 100}   (source cells)
//! downsample: 2              # a cell = 2×2 source cells, with their highest elevation
//! voids: obstacle            # obstacle (default) | fill: voids take their nearest valid neighbours' highest value
//! obstacles_csv: mask.csv    # optional, of the final (cropped, downsampled) size
//! no_fly:                    # optional permanent no-fly polygons (WGS84), rasterised conservatively
//!   - name: heliport
//!     polygon: [{lat_deg: 46.65, lon_deg: 8.15}, {lat_deg: 46.66, lon_deg: 8.15}, {lat_deg: 46.66, lon_deg: 8.16}]
//! ```
//!
//! The order is: read → fill voids (over the whole source, so that voids at a crop edge take their real
//! neighbours' heights) → crop (a lat/lon box keeps every cell it meets) → downsample (block maximum; a
//! block with a void is an obstacle under `voids: obstacle`) → obstacle mask → no-fly polygons. Void
//! cells always get a finite height: never −32768 m.
//!
//! # Bounds
//!
//! Elevations must be within −500 ..= 9 000 m (`bounds::ELEVATION_RANGE_M`; voids are not
//! elevations), and a georeference must be valid for its CRS (latitudes within ±90°, UTM eastings
//! 0 ..= 1 000 000 m and northings 0 ..= 10 000 000 m at every edge of the grid, cells of at most
//! 100 km): `bounds`. A raster holds at most `raster::MAX_CELLS` cells.
//!
//! # Datums
//!
//! Heights are what the source holds (SRTM: metres above the EGM96 geoid). Horizontal positions are
//! WGS84; NAD83 grids are taken as WGS84 (about 1–2 m apart, see [`crate::geo::wgs84`]).

mod asc;
pub(crate) mod bounds;
mod crs;
mod csv;
pub mod dat;
pub(crate) mod downsample;
mod error;
mod fetch;
pub mod geotiff;
mod grid;
mod hgt;
mod load;
mod nofly;
mod raster;
mod scanline;
mod seam;
mod spec;
mod tileset;
pub(crate) mod voids;
pub mod window;

pub use crs::Crs;
pub(crate) use error::BlockError;
pub use error::TerrainError;
pub use fetch::TerrainFiles;
pub use grid::{Cell, Grid};
pub use load::{load, load_for_area, load_with_report, LoadReport};
pub use nofly::rasterise_no_fly;
pub(crate) use nofly::rasterise_no_fly_within;
pub use raster::Raster;
