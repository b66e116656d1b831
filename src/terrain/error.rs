//! Errors of the terrain layer. Every variant names what is wrong and where: the file, the line and
//! column of a text format, the cell of a grid, the byte size of a binary file.
//!
//! Variants that wrap another error (`Yaml`, `Fetch`) expose it as their `source()` and leave it out of
//! their own message, so that printing the error chain joined by ": " says everything once. Use
//! [`TerrainError::full_message`] for the whole chain as one string.

use crate::terrain::Cell;

/// Everything that can go wrong while loading or building a terrain grid.
#[derive(Debug, thiserror::Error)]
pub enum TerrainError {
    /// A grid with no cells.
    #[error("the grid has no cells")]
    Empty,
    /// A layer whose value count disagrees with `rows × cols`.
    #[error("the {layer} layer has {found} values, expected {expected}")]
    LayerSize {
        /// Which layer (heights, obstacles).
        layer: &'static str,
        /// `rows × cols`.
        expected: usize,
        /// What the layer holds.
        found: usize,
    },
    /// A NaN or infinite elevation.
    #[error("height at {cell} is not a finite number")]
    NonFiniteHeight {
        /// The offending cell.
        cell: Cell,
    },
    /// A CSV or ASCII-grid row with the wrong number of values.
    #[error("{file} line {line}: {found} values, expected {expected} (as on the first row)")]
    Ragged {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// Values on that line.
        found: usize,
        /// Values on the first data line (or the header's `ncols`).
        expected: usize,
    },
    /// A value that is not a finite number (or not 0/1 in an obstacle mask).
    #[error("{file} line {line}, column {column}: `{text}` is {what}")]
    BadValue {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// 1-based value (column) number on the line.
        column: usize,
        /// The text found.
        text: String,
        /// What is wrong with it: "not a number", "not finite", "not 0 or 1".
        what: &'static str,
    },
    /// Too few or too many data rows.
    #[error("{file}: {found} rows of values, expected {expected}")]
    RowCount {
        /// The file.
        file: String,
        /// Rows found.
        found: usize,
        /// Rows expected.
        expected: usize,
    },
    /// Two layers of one terrain (heights and obstacles) that disagree in size.
    #[error("{second} is {second_rows}×{second_cols} but {first} is {first_rows}×{first_cols} (rows×cols)")]
    LayersDisagree {
        /// The reference layer's file.
        first: String,
        /// Its rows.
        first_rows: usize,
        /// Its columns.
        first_cols: usize,
        /// The other layer's file.
        second: String,
        /// Its rows.
        second_rows: usize,
        /// Its columns.
        second_cols: usize,
    },
    /// A terrain YAML that does not parse or names unknown keys (the source's message has line and
    /// column).
    #[error("{file}: not a valid terrain YAML")]
    Yaml {
        /// The YAML file.
        file: String,
        /// The parser's error.
        #[source]
        source: serde_yaml::Error,
    },
    /// A terrain YAML whose values are inconsistent or out of range.
    #[error("{file}: {message}")]
    Config {
        /// The YAML file.
        file: String,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A file named by a terrain YAML that could not be read.
    #[error("cannot read `{path}` (named by {by})")]
    Fetch {
        /// The path as the YAML wrote it.
        path: String,
        /// The YAML file that names it.
        by: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file whose extension names no format we read.
    #[error("{name}: unknown terrain format (expected .yaml/.yml, .csv, .asc, .hgt, .tif/.tiff)")]
    UnknownFormat {
        /// The file name.
        name: String,
    },
    /// A text file that is not UTF-8.
    #[error("{file}: not UTF-8 text (at byte {offset})")]
    NotText {
        /// The file.
        file: String,
        /// Byte offset of the first invalid byte.
        offset: usize,
    },
    /// An SRTM `.hgt` file of the wrong size.
    #[error("{file}: {size} bytes, expected 2 × 1201² = 2884802 (SRTM3) or 2 × 3601² = 25934402 (SRTM1): truncated or not an .hgt")]
    HgtSize {
        /// The file.
        file: String,
        /// Its size in bytes.
        size: usize,
    },
    /// An SRTM `.hgt` file whose name is not a tile name like `N46E008`.
    #[error("{file}: the name does not give the tile's south-west corner (like N46E008.hgt or S33W071.hgt); set `tile:` in the terrain YAML")]
    HgtName {
        /// The file.
        file: String,
    },
    /// A malformed ESRI ASCII grid header.
    #[error("{file} line {line}: {message}")]
    AscHeader {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A TIFF that the decoder rejects.
    #[error("{file}: cannot decode the TIFF: {message}")]
    Tiff {
        /// The file.
        file: String,
        /// The decoder's message.
        message: String,
    },
    /// A TIFF layout, sample type or coordinate system we do not read.
    #[error("{file}: unsupported GeoTIFF: {what}")]
    TiffUnsupported {
        /// The file.
        file: String,
        /// What is not supported.
        what: String,
    },
    /// A raster larger than we are willing to allocate.
    #[error("{file}: {rows}×{cols} cells is more than the {limit} cells a terrain may hold; crop or downsample it")]
    TooLarge {
        /// The file.
        file: String,
        /// Rows declared.
        rows: usize,
        /// Columns declared.
        cols: usize,
        /// The limit on rows × cols.
        limit: usize,
    },
    /// An operation that needs a georeference on a grid without one.
    #[error("{what} needs a georeferenced terrain, and this one has none")]
    NoGeoreference {
        /// What needed it.
        what: String,
    },
    /// A crop window that does not overlap the source grid or is empty.
    #[error("crop window: {message}")]
    Crop {
        /// What is wrong.
        message: String,
    },
    /// Void cells that cannot be filled because the whole raster is void.
    #[error("{file}: every cell is a void (NODATA), nothing to fill from")]
    AllVoid {
        /// The file.
        file: String,
    },
    /// An elevation outside the Earth's (`crate::terrain::bounds::ELEVATION_RANGE_M`).
    #[error("{file}: the elevation at {cell} is {value_m} m, outside the Earth's elevations ({} ..= {} m): a corrupt or misread file (mark voids as NODATA)", crate::terrain::bounds::ELEVATION_RANGE_M.start(), crate::terrain::bounds::ELEVATION_RANGE_M.end())]
    Elevation {
        /// The file.
        file: String,
        /// The cell (of the source raster, before crop and downsample).
        cell: Cell,
        /// The value found, metres.
        value_m: f64,
    },
    /// A georeference that is not valid for its coordinate system.
    #[error("{file}: {message}")]
    Georef {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// Tiles of a tile set that the area needs and the folder lacks.
    #[error("the tile set `{folder}` lacks {} tile(s) that the area (lat {south_lat_deg:.5}..{north_lat_deg:.5}, lon {west_lon_deg:.5}..{east_lon_deg:.5}) needs: {}", missing.len(), missing.join(", "))]
    MissingTiles {
        /// The folder as the terrain YAML names it.
        folder: String,
        /// The file names looked for, like `N43E007.hgt`.
        missing: Vec<String>,
        /// South edge of the area, degrees.
        south_lat_deg: f64,
        /// North edge of the area, degrees.
        north_lat_deg: f64,
        /// West edge of the area, degrees.
        west_lon_deg: f64,
        /// East edge of the area, degrees.
        east_lon_deg: f64,
    },
    /// Tiles of one set at different resolutions (SRTM3 beside SRTM1).
    #[error("the tile set mixes resolutions: {first} has {first_side}² samples, {second} {second_side}²; a set is all SRTM3 (1201²) or all SRTM1 (3601²)")]
    TileResolutions {
        /// A tile.
        first: String,
        /// Its samples per side.
        first_side: usize,
        /// A tile of another resolution.
        second: String,
        /// Its samples per side.
        second_side: usize,
    },
    /// A GeoTIFF tile of a set that is not in the SRTM layout its name implies.
    #[error("{file}: not a tile of the set: {what}")]
    TileLayout {
        /// The tile.
        file: String,
        /// What differs.
        what: String,
    },
    /// An area that spans more tiles than a terrain may hold.
    #[error("the area spans {tiles} tiles of `{folder}`; a terrain may span at most {limit}: give the terrain a smaller `crop` (or the mission a smaller `terrain_margin_m`)")]
    TooManyTiles {
        /// The folder.
        folder: String,
        /// Tiles the area meets.
        tiles: usize,
        /// The limit.
        limit: usize,
    },
    /// A tile set loaded with no area to cut from it.
    #[error("{file}: a tile set is read for an area: give the terrain a `crop` box, or load it for a mission whose start and goal are by lat_deg/lon_deg (the area is then the mission's, plus its terrain_margin_m)")]
    TileSetNeedsArea {
        /// The terrain YAML.
        file: String,
    },
    /// A no-fly polygon that cannot be rasterised.
    #[error("no-fly polygon: {message}")]
    NoFly {
        /// What is wrong.
        message: String,
    },
    /// Rasterising a no-fly polygon ran past the planning budget (its time limit or stop flag).
    #[error("no-fly polygon: {0}")]
    Stopped(#[from] crate::planner::budget::Stopped),
}

impl TerrainError {
    /// This error and its sources, joined by ": " (what the CLI prints).
    pub fn full_message(&self) -> String {
        let mut out = self.to_string();
        let mut src = std::error::Error::source(self);
        while let Some(e) = src {
            out.push_str(": ");
            out.push_str(&e.to_string());
            src = e.source();
        }
        out
    }
}

/// What is wrong with a terrain YAML's `crs:` or `crop:` block (the caller adds the file).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum BlockError {
    /// A UTM zone outside 1..=60.
    #[error("crs.utm_zone {0} is not 1..=60")]
    UtmZone(u8),
    /// An EPSG code the converter does not know.
    #[error("crs.epsg {0} is not supported (4326, 326zz, 327zz, 269zz)")]
    Epsg(u32),
    /// Neither (or a mix) of the two ways to name a CRS.
    #[error("crs needs either `utm_zone` and `hemisphere`, or `epsg`")]
    CrsKeys,
    /// Some but not all of the cell keys.
    #[error("crop by cells needs all of `row`, `col`, `rows`, `cols`")]
    CropCellKeys,
    /// Some but not all of the box keys.
    #[error("crop by a box needs all of `north_lat_deg`, `south_lat_deg`, `west_lon_deg`, `east_lon_deg`")]
    CropBoxKeys,
    /// A box edge that is not finite, or a latitude beyond ±90°.
    #[error("crop box edges must be finite, latitudes within ±90")]
    CropBoxRange,
    /// Cell keys and box keys together.
    #[error(
        "crop is either by cells (row/col/rows/cols) or by a box (…_lat_deg/…_lon_deg), not both"
    )]
    CropBoth,
    /// A `crop:` with no key.
    #[error("crop is empty")]
    CropEmpty,
}
