//! ArduPilot's terrain files (AP_Terrain's SD-card format, as Mission Planner and MAVProxy write
//! them): the block layout and its CRC, the block positions ArduPilot computes, a writer of one
//! `NxxEyyy.DAT` file to any [`Write`], a reader, and the blocks of an area sampled from a [`Grid`].
//! No filesystem here: the CLI's `export-terrain` does the disk side.
//!
//! # The format (libraries/AP_Terrain: AP_Terrain.h, TerrainUtil.cpp, TerrainIO.cpp)
//!
//! A file holds the blocks of one whole degree of latitude and longitude, named by its south-west
//! corner (`N46E008.DAT`, `S35E149.DAT`). A block is 2048 bytes: a packed little-endian
//! `struct grid_block` of 1821 bytes, then zeros:
//!
//! | offset | field | |
//! | --- | --- | --- |
//! | 0 | `u64 bitmap` | which of the 7 × 8 sub-blocks of 4 × 4 points hold data (56 bits) |
//! | 8, 12 | `i32 lat, lon` | the block's south-west corner, 1e-7° |
//! | 16 | `u16 crc` | CRC-16/CCITT (XMODEM: polynomial 0x1021, initial 0) of the 1821 bytes with `crc` = 0 |
//! | 18 | `u16 version` | 1 |
//! | 20 | `u16 spacing` | metres between points (`TERRAIN_SPACING`; a block of another spacing is ignored) |
//! | 22 | `i16 height[28][32]` | metres AMSL; `height[x][y]`, x north (28), y east (32) |
//! | 1814, 1816 | `u16 grid_idx_x, grid_idx_y` | the block's index north and east within its degree |
//! | 1818, 1820 | `i16 lon_degrees`, `i8 lat_degrees` | the degree |
//!
//! Point (x, y) of block (`grid_idx_x`, `grid_idx_y`) lies `(24 grid_idx_x + x) × spacing` metres
//! north and `(28 grid_idx_y + y) × spacing` east of the degree's corner: blocks step 24 × 28
//! points, so neighbours share a 4-point band and a position's four surrounding points are always
//! in one block. "Metres" are ArduPilot's flat earth (`Location::offset` and `get_distance_NE`:
//! 1e-7° = 0.011131884502145034 m, longitude scaled by the cosine of the mid latitude), which is
//! what the vehicle measures in when it looks a height up (`calculate_grid_info`), so it is what we
//! compute too, operation for operation. A block sits at byte `2048 × (east_blocks × grid_idx_x +
//! grid_idx_y)` of its file, `east_blocks` being the degree's width in blocks plus two
//! (`AP_Terrain::east_blocks`); the slots of blocks not written are zeros, which ArduPilot reads as
//! "not on the card" and asks a ground station for.
//!
//! # Heights
//!
//! A point's height is the height of the grid cell under it, rounded to the metre: the cell value
//! the planner flew over, by the rule `link::terrain_server` answers TERRAIN_REQUESTs with (no
//! interpolation: ArduPilot interpolates between the points itself). The server places a point
//! from the block's corner, as MAVProxy does; here it is placed from the degree's corner, as the
//! vehicle reads it: the two differ east–west by up to about 25 m at 46°N. A block is written only when
//! every one of its 896 points is on the grid; one that is not is left out, never filled in.

use std::collections::BTreeMap;
use std::io::Write;

use crate::geo::{LatLon, LatLonBox};
use crate::terrain::Grid;

/// Bytes per block on the card.
const BLOCK_BYTES: usize = 2048;
/// Bytes of the packed `grid_block` (the rest of a block is zeros); the CRC covers these.
const DATA_BYTES: usize = 1821;
/// Points per block north–south (`TERRAIN_GRID_BLOCK_SIZE_X`).
pub const POINTS_NORTH: usize = 28;
/// Points per block west–east (`TERRAIN_GRID_BLOCK_SIZE_Y`).
pub const POINTS_EAST: usize = 32;
/// Points from one block's corner to the next one's, north (`TERRAIN_GRID_BLOCK_SPACING_X`).
const STEP_NORTH: u32 = 24;
/// Points from one block's corner to the next one's, east (`TERRAIN_GRID_BLOCK_SPACING_Y`).
const STEP_EAST: u32 = 28;
/// `TERRAIN_GRID_FORMAT_VERSION`.
const FORMAT_VERSION: u16 = 1;
/// The bitmap of a block whose 56 sub-blocks all hold data.
const FULL_BITMAP: u64 = (1 << 56) - 1;
/// At most this many blocks for one area (256 MiB): bounds what an area and a margin can ask for.
const MAX_BLOCKS: usize = 131_072;

/// Metres per 1e-7° on ArduPilot's sphere (`LOCATION_SCALING_FACTOR`).
const LATLON_TO_M: f64 = 0.011131884502145034;
/// 1e-7° per metre (`LOCATION_SCALING_FACTOR_INV`).
const LATLON_TO_M_INV: f64 = 89.83204953368922;
/// 1e7: 1e-7° per degree.
const E7: i32 = 10_000_000;

/// What can be wrong with a terrain file or an export.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DatError {
    /// The spacing is 0.
    #[error("a terrain spacing of 0 m")]
    ZeroSpacing,
    /// The area would need more than `MAX_BLOCKS` blocks.
    #[error("the area needs {blocks} terrain blocks at {spacing_m} m, more than {MAX_BLOCKS}: give a smaller margin or a coarser spacing")]
    TooManyBlocks {
        /// Blocks the area needs.
        blocks: u64,
        /// Metres between points.
        spacing_m: u16,
    },
    /// The area is not a box of valid latitudes and longitudes.
    #[error("the area {0} is not within latitudes ±89° and longitudes ±180°")]
    BadArea(String),
    /// The file's length is not a whole number of blocks.
    #[error("{len} bytes: not a whole number of {BLOCK_BYTES}-byte blocks")]
    Length {
        /// The file's length, bytes.
        len: usize,
    },
    /// A block does not hold what its place in the file says.
    #[error("block {index} (byte {}): {what}", index * BLOCK_BYTES)]
    Block {
        /// Its index in the file.
        index: usize,
        /// What is wrong.
        what: String,
    },
    /// Two blocks for one place of a file.
    #[error("two blocks for grid index ({0}, {1})")]
    Duplicate(u16, u16),
}

// ---------------------------------------------------------------------------------------------
// ArduPilot's flat earth, as AP_Common/Location.cpp computes it (double `ftype`, as SITL and
// boards with a double-precision FPU build it).

/// `Location::longitude_scale`: the cosine of a latitude (1e-7°), at least 0.01. ArduPilot's
/// `DEG_TO_RAD` is the single-precision `M_PI / 180.0f`.
fn longitude_scale(lat_e7: i32) -> f64 {
    let deg_to_rad = f64::from(std::f32::consts::PI / 180.0f32);
    (f64::from(lat_e7) * (1.0e-7 * deg_to_rad)).cos().max(0.01)
}

/// `wrap_longitude`: into −180° ..= 180° (1e-7°).
fn wrap_longitude(lon_e7: i64) -> i32 {
    let mut lon = lon_e7;
    if lon > 1_800_000_000 {
        lon -= 3_600_000_000;
    } else if lon < -1_800_000_000 {
        lon += 3_600_000_000;
    }
    lon as i32
}

/// `limit_lattitude`: a latitude past a pole folds back (1e-7°).
fn limit_latitude(lat_e7: i32) -> i32 {
    if lat_e7 > 900_000_000 {
        1_800_000_000 - lat_e7
    } else if lat_e7 < -900_000_000 {
        -1_800_000_000 - lat_e7
    } else {
        lat_e7
    }
}

/// `Location::offset_latlng`: the position `north_m`, `east_m` from (`lat_e7`, `lon_e7`).
pub(crate) fn offset(lat_e7: i32, lon_e7: i32, north_m: f64, east_m: f64) -> (i32, i32) {
    // C's float-to-integer conversions truncate towards zero, as Rust's `as` does.
    let dlat = (north_m * LATLON_TO_M_INV) as i32;
    let dlng = ((east_m * LATLON_TO_M_INV) / longitude_scale(lat_e7 + dlat / 2)) as i64;
    let lat = limit_latitude(lat_e7 + dlat);
    (lat, wrap_longitude(dlng + i64::from(lon_e7)))
}

/// `diff_longitude(lon1, lon2)`: `lon1 − lon2` the short way round (1e-7°).
fn diff_longitude(lon1: i32, lon2: i32) -> i64 {
    let d = i64::from(lon1) - i64::from(lon2);
    if d > 1_800_000_000 {
        d - 3_600_000_000
    } else if d < -1_800_000_000 {
        d + 3_600_000_000
    } else {
        d
    }
}

/// `Location::get_distance_NE` from `a` to `b` (1e-7°): metres north and east, in single
/// precision as its `Vector2f`.
fn distance_ne(a: (i32, i32), b: (i32, i32)) -> (f32, f32) {
    let north = f64::from(b.0 - a.0) * LATLON_TO_M;
    let mid = ((i64::from(a.0) + i64::from(b.0)) / 2) as i32;
    let east = diff_longitude(b.1, a.1) as f64 * LATLON_TO_M * longitude_scale(mid);
    (north as f32, east as f32)
}

/// The whole degree a coordinate (1e-7°) is in, rounded down (`calculate_grid_info`).
fn degree_of(v_e7: i32) -> i32 {
    (if v_e7 < 0 { v_e7 - (E7 - 1) } else { v_e7 }) / E7
}

// ---------------------------------------------------------------------------------------------

/// Which block of which file: a degree and the block's indices north and east within it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BlockId {
    /// The file's latitude, whole degrees (its south edge).
    pub lat_degrees: i8,
    /// The file's longitude, whole degrees (its west edge).
    pub lon_degrees: i16,
    /// The block's index north within the degree (24 points a step).
    pub grid_idx_x: u16,
    /// The block's index east within the degree (28 points a step).
    pub grid_idx_y: u16,
}

impl BlockId {
    /// The block ArduPilot reads the height at (`lat_e7`, `lon_e7`) from, at `spacing_m`
    /// (`calculate_grid_info`); `None` for a spacing of 0 or a position off the Earth.
    fn containing(lat_e7: i32, lon_e7: i32, spacing_m: u16) -> Option<BlockId> {
        if spacing_m == 0 || !(-900_000_000..900_000_000).contains(&lat_e7) {
            return None;
        }
        let (lat_degrees, lon_degrees) = (degree_of(lat_e7), degree_of(lon_e7));
        let (north, east) = distance_ne((lat_degrees * E7, lon_degrees * E7), (lat_e7, lon_e7));
        let spacing = f32::from(spacing_m);
        let (idx_x, idx_y) = ((north / spacing) as u32, (east / spacing) as u32);
        Some(BlockId {
            lat_degrees: i8::try_from(lat_degrees).ok()?,
            lon_degrees: i16::try_from(lon_degrees).ok()?,
            grid_idx_x: u16::try_from(idx_x / STEP_NORTH).ok()?,
            grid_idx_y: u16::try_from(idx_y / STEP_EAST).ok()?,
        })
    }

    fn degree_corner(&self) -> (i32, i32) {
        (
            i32::from(self.lat_degrees) * E7,
            i32::from(self.lon_degrees) * E7,
        )
    }

    /// The block's south-west corner (1e-7°), as ArduPilot stores and matches it.
    pub fn corner(&self, spacing_m: u16) -> (i32, i32) {
        self.point(0, 0, spacing_m)
    }

    /// The position (1e-7°) of point `x` north, `y` east of the block's corner: where ArduPilot
    /// takes that height to be.
    pub(crate) fn point(&self, x: usize, y: usize, spacing_m: u16) -> (i32, i32) {
        let spacing = f64::from(spacing_m);
        let (lat, lon) = self.degree_corner();
        let north = f64::from(u32::from(self.grid_idx_x) * STEP_NORTH + x as u32) * spacing;
        let east = f64::from(u32::from(self.grid_idx_y) * STEP_EAST + y as u32) * spacing;
        offset(lat, lon, north, east)
    }

    /// The block's byte offset in its file.
    fn file_offset(&self, spacing_m: u16) -> u64 {
        let stride = u64::from(east_blocks(self.lat_degrees, self.lon_degrees, spacing_m));
        (stride * u64::from(self.grid_idx_x) + u64::from(self.grid_idx_y)) * BLOCK_BYTES as u64
    }

    /// The name of the block's file: `N46E008.DAT`.
    fn file_name(&self) -> String {
        file_name(self.lat_degrees, self.lon_degrees)
    }
}

/// The file of a degree: `N46E008.DAT`, `S35W071.DAT` (AP_Terrain's `open_file`).
pub fn file_name(lat_degrees: i8, lon_degrees: i16) -> String {
    format!(
        "{}{:02}{}{:03}.DAT",
        if lat_degrees < 0 { 'S' } else { 'N' },
        lat_degrees.unsigned_abs(),
        if lon_degrees < 0 { 'W' } else { 'E' },
        lon_degrees.unsigned_abs()
    )
}

/// `AP_Terrain::east_blocks`: blocks per row of a degree's file, its width in blocks plus two
/// (0 for a spacing of 0).
fn east_blocks(lat_degrees: i8, lon_degrees: i16, spacing_m: u16) -> u32 {
    if spacing_m == 0 {
        return 0;
    }
    let lat = i32::from(lat_degrees) * E7;
    let west = (lat, i32::from(lon_degrees) * E7);
    let east = offset(
        lat,
        (i32::from(lon_degrees) + 1) * E7,
        0.0,
        2.0 * f64::from(spacing_m) * POINTS_EAST as f64,
    );
    let (_, metres) = distance_ne(west, east);
    (metres / (f32::from(spacing_m) * STEP_EAST as f32)) as u32
}

/// CRC-16/CCITT as ArduPilot's `crc16_ccitt(buf, len, 0)` (XMODEM: polynomial 0x1021, initial 0,
/// no reflection).
fn crc16_ccitt(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// One 28 × 32-point block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block {
    /// Where it goes.
    pub id: BlockId,
    /// Metres between points.
    pub spacing_m: u16,
    /// The sub-blocks holding data (`FULL_BITMAP` for ours).
    pub bitmap: u64,
    /// Heights, metres AMSL: `heights_m[x][y]`, x north, y east of the corner.
    pub heights_m: [[i16; POINTS_EAST]; POINTS_NORTH],
}

impl Block {
    /// The block's 2048 bytes, its CRC computed.
    pub fn encode(&self) -> [u8; BLOCK_BYTES] {
        let mut b = [0u8; BLOCK_BYTES];
        let (lat, lon) = self.id.corner(self.spacing_m);
        b[0..8].copy_from_slice(&self.bitmap.to_le_bytes());
        b[8..12].copy_from_slice(&lat.to_le_bytes());
        b[12..16].copy_from_slice(&lon.to_le_bytes());
        b[18..20].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        b[20..22].copy_from_slice(&self.spacing_m.to_le_bytes());
        for (i, h) in self.heights_m.iter().flatten().enumerate() {
            b[22 + 2 * i..24 + 2 * i].copy_from_slice(&h.to_le_bytes());
        }
        b[1814..1816].copy_from_slice(&self.id.grid_idx_x.to_le_bytes());
        b[1816..1818].copy_from_slice(&self.id.grid_idx_y.to_le_bytes());
        b[1818..1820].copy_from_slice(&self.id.lon_degrees.to_le_bytes());
        b[1820] = self.id.lat_degrees.to_le_bytes()[0];
        let crc = crc16_ccitt(&b[..DATA_BYTES]);
        b[16..18].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Decodes the block in slot `index` of a file, checking it as ArduPilot's `read_block` does
    /// (version, spacing, CRC, corner) and that its place in the file is its own. `Ok(None)` for
    /// an empty slot (bitmap 0: ArduPilot's "not on the card").
    fn decode(bytes: &[u8; BLOCK_BYTES], index: usize) -> Result<Option<Block>, DatError> {
        let bad = |what: String| DatError::Block { index, what };
        let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
        let i32_at =
            |i: usize| i32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let mut word = [0u8; 8];
        word.copy_from_slice(&bytes[0..8]);
        let bitmap = u64::from_le_bytes(word);
        if bitmap == 0 {
            return Ok(None);
        }
        if bitmap & !FULL_BITMAP != 0 {
            return Err(bad(format!(
                "bitmap {bitmap:#x} has bits past the 56 sub-blocks"
            )));
        }
        let version = u16_at(18);
        if version != FORMAT_VERSION {
            return Err(bad(format!("version {version}, not {FORMAT_VERSION}")));
        }
        let spacing_m = u16_at(20);
        if spacing_m == 0 {
            return Err(bad("spacing 0".into()));
        }
        let mut zeroed = *bytes;
        zeroed[16..18].fill(0);
        let (crc, want) = (u16_at(16), crc16_ccitt(&zeroed[..DATA_BYTES]));
        if crc != want {
            return Err(bad(format!("CRC {crc:#06x}, the bytes give {want:#06x}")));
        }
        let id = BlockId {
            lat_degrees: bytes[1820] as i8,
            lon_degrees: i16::from_le_bytes([bytes[1818], bytes[1819]]),
            grid_idx_x: u16_at(1814),
            grid_idx_y: u16_at(1816),
        };
        let corner = (i32_at(8), i32_at(12));
        if corner != id.corner(spacing_m) {
            return Err(bad(format!(
                "corner {corner:?}, ArduPilot puts block ({}, {}) at {:?}",
                id.grid_idx_x,
                id.grid_idx_y,
                id.corner(spacing_m)
            )));
        }
        let mut heights_m = [[0i16; POINTS_EAST]; POINTS_NORTH];
        for (i, h) in heights_m.iter_mut().flatten().enumerate() {
            *h = i16::from_le_bytes([bytes[22 + 2 * i], bytes[23 + 2 * i]]);
        }
        Ok(Some(Block {
            id,
            spacing_m,
            bitmap,
            heights_m,
        }))
    }
}

/// Writes one file's blocks (all of one degree and one spacing) at their places, zeros in the
/// slots between; returns the bytes written. Errors on blocks of another degree or spacing and on
/// two blocks for one place, before a byte is written.
pub fn write_file(blocks: &[Block], out: &mut impl Write) -> std::io::Result<u64> {
    let mut placed: BTreeMap<u64, &Block> = BTreeMap::new();
    if let Some(first) = blocks.first() {
        for b in blocks {
            let same = (b.id.lat_degrees, b.id.lon_degrees, b.spacing_m)
                == (first.id.lat_degrees, first.id.lon_degrees, first.spacing_m);
            let fits = u32::from(b.id.grid_idx_y)
                < east_blocks(b.id.lat_degrees, b.id.lon_degrees, b.spacing_m);
            if !same || !fits {
                return Err(std::io::Error::other(format!(
                    "block {:?} does not belong in {} at {} m",
                    b.id,
                    first.id.file_name(),
                    first.spacing_m
                )));
            }
            if placed.insert(b.id.file_offset(b.spacing_m), b).is_some() {
                return Err(std::io::Error::other(
                    DatError::Duplicate(b.id.grid_idx_x, b.id.grid_idx_y).to_string(),
                ));
            }
        }
    }
    let zeros = [0u8; BLOCK_BYTES];
    let mut at = 0u64;
    for (offset, block) in placed {
        while at < offset {
            out.write_all(&zeros)?;
            at += BLOCK_BYTES as u64;
        }
        out.write_all(&block.encode())?;
        at += BLOCK_BYTES as u64;
    }
    Ok(at)
}

/// Reads a file back: its blocks, each checked and in its own place. Empty slots are skipped.
pub fn read_file(bytes: &[u8]) -> Result<Vec<Block>, DatError> {
    if !bytes.len().is_multiple_of(BLOCK_BYTES) {
        return Err(DatError::Length { len: bytes.len() });
    }
    let mut out: Vec<Block> = Vec::new();
    for (index, chunk) in bytes.chunks_exact(BLOCK_BYTES).enumerate() {
        let mut b = [0u8; BLOCK_BYTES];
        b.copy_from_slice(chunk);
        let Some(block) = Block::decode(&b, index)? else {
            continue;
        };
        if let Some(first) = out.first() {
            if (block.id.lat_degrees, block.id.lon_degrees)
                != (first.id.lat_degrees, first.id.lon_degrees)
            {
                return Err(DatError::Block {
                    index,
                    what: format!(
                        "of {}, in a file of {}",
                        block.id.file_name(),
                        first.id.file_name()
                    ),
                });
            }
        }
        let place = block.id.file_offset(block.spacing_m);
        if place != (index * BLOCK_BYTES) as u64 {
            return Err(DatError::Block {
                index,
                what: format!(
                    "block ({}, {}) belongs at byte {place}",
                    block.id.grid_idx_x, block.id.grid_idx_y
                ),
            });
        }
        out.push(block);
    }
    Ok(out)
}

/// The height a point gets: the grid cell under it, rounded to the metre; `None` off the grid.
fn height_at(grid: &Grid, lat_e7: i32, lon_e7: i32) -> Option<i16> {
    let cell = grid.cell_of(LatLon {
        lat_deg: f64::from(lat_e7) * 1e-7,
        lon_deg: f64::from(lon_e7) * 1e-7,
    })?;
    let h = grid.height_m(cell).round();
    (f64::from(i16::MIN)..=f64::from(i16::MAX))
        .contains(&h)
        .then_some(h as i16)
}

/// The points of `block` whose height is not `height_at` its position on `grid`: (x, y, in the
/// block, grid's height or `None` off the grid).
pub fn mismatches(grid: &Grid, block: &Block) -> Vec<(usize, usize, i16, Option<i16>)> {
    let mut out = Vec::new();
    for x in 0..POINTS_NORTH {
        for y in 0..POINTS_EAST {
            let (lat, lon) = block.id.point(x, y, block.spacing_m);
            let want = height_at(grid, lat, lon);
            if want != Some(block.heights_m[x][y]) {
                out.push((x, y, block.heights_m[x][y], want));
            }
        }
    }
    out
}

/// The blocks of an area, by file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AreaBlocks {
    /// Per degree (lat, lon), its blocks wholly on the grid, by grid index.
    pub files: BTreeMap<(i8, i16), Vec<Block>>,
    /// Blocks the area needs that are not wholly on the grid, so not written.
    pub left_out: Vec<BlockId>,
}

impl AreaBlocks {
    /// Blocks written.
    pub fn written(&self) -> usize {
        self.files.values().map(Vec::len).sum()
    }

    /// Whether ArduPilot would find the height at `p` in a written block.
    pub fn covers(&self, p: LatLon, spacing_m: u16) -> bool {
        let (lat, lon) = (
            (p.lat_deg * 1e7).round() as i32,
            (p.lon_deg * 1e7).round() as i32,
        );
        BlockId::containing(lat, lon, spacing_m).is_some_and(|id| {
            self.files
                .get(&(id.lat_degrees, id.lon_degrees))
                .is_some_and(|blocks| blocks.iter().any(|b| b.id == id))
        })
    }
}

/// Every block ArduPilot would read a height of `area` from at `spacing_m`, each sampled from
/// `grid` (`height_at`) when all its points are on it and left out otherwise.
pub fn blocks_for_area(
    grid: &Grid,
    area: &LatLonBox,
    spacing_m: u16,
) -> Result<AreaBlocks, DatError> {
    if spacing_m == 0 {
        return Err(DatError::ZeroSpacing);
    }
    let finite = [
        area.south_lat_deg,
        area.north_lat_deg,
        area.west_lon_deg,
        area.east_lon_deg,
    ]
    .iter()
    .all(|v| v.is_finite());
    if !finite
        || area.south_lat_deg > area.north_lat_deg
        || area.west_lon_deg > area.east_lon_deg
        || area.south_lat_deg < -89.0
        || area.north_lat_deg > 89.0
        || area.west_lon_deg < -180.0
        || area.east_lon_deg >= 180.0
    {
        return Err(DatError::BadArea(area.to_string()));
    }
    let to_e7 = |v: f64| (v * 1e7).round() as i32;
    let (south, north, west, east) = (
        to_e7(area.south_lat_deg),
        to_e7(area.north_lat_deg),
        to_e7(area.west_lon_deg),
        to_e7(area.east_lon_deg),
    );
    // Per degree square the area meets: the range of block indices at its clipped corners (north
    // grows with latitude; east with longitude and, for a given longitude, is extreme at a corner).
    let mut ids = Vec::new();
    let mut count = 0u64;
    for lat_deg in degree_of(south)..=degree_of(north) {
        for lon_deg in degree_of(west)..=degree_of(east) {
            let s = south.max(lat_deg * E7);
            let n = north.min((lat_deg + 1) * E7 - 1);
            let w = west.max(lon_deg * E7);
            let e = i64::from(east).min(i64::from(lon_deg + 1) * i64::from(E7) - 1) as i32;
            let corners: Vec<BlockId> = [(s, w), (s, e), (n, w), (n, e)]
                .iter()
                .filter_map(|&(lat, lon)| BlockId::containing(lat, lon, spacing_m))
                .collect();
            let Some(first) = corners.first().copied() else {
                continue;
            };
            let (x0, x1, y0, y1) = corners.iter().fold(
                (
                    first.grid_idx_x,
                    first.grid_idx_x,
                    first.grid_idx_y,
                    first.grid_idx_y,
                ),
                |(x0, x1, y0, y1), c| {
                    (
                        x0.min(c.grid_idx_x),
                        x1.max(c.grid_idx_x),
                        y0.min(c.grid_idx_y),
                        y1.max(c.grid_idx_y),
                    )
                },
            );
            count += (u64::from(x1 - x0) + 1) * (u64::from(y1 - y0) + 1);
            if count > MAX_BLOCKS as u64 {
                return Err(DatError::TooManyBlocks {
                    blocks: count,
                    spacing_m,
                });
            }
            for grid_idx_x in x0..=x1 {
                for grid_idx_y in y0..=y1 {
                    ids.push(BlockId {
                        lat_degrees: first.lat_degrees,
                        lon_degrees: first.lon_degrees,
                        grid_idx_x,
                        grid_idx_y,
                    });
                }
            }
        }
    }
    let mut out = AreaBlocks::default();
    for id in ids {
        match sample(grid, id, spacing_m) {
            Some(block) => out
                .files
                .entry((id.lat_degrees, id.lon_degrees))
                .or_default()
                .push(block),
            None => out.left_out.push(id),
        }
    }
    Ok(out)
}

/// Block `id` with every point's height from `grid`, or `None` when a point is off it.
fn sample(grid: &Grid, id: BlockId, spacing_m: u16) -> Option<Block> {
    let mut heights_m = [[0i16; POINTS_EAST]; POINTS_NORTH];
    for (x, row) in heights_m.iter_mut().enumerate() {
        for (y, h) in row.iter_mut().enumerate() {
            let (lat, lon) = id.point(x, y, spacing_m);
            *h = height_at(grid, lat, lon)?;
        }
    }
    Some(Block {
        id,
        spacing_m,
        bitmap: FULL_BITMAP,
        heights_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Georef;

    /// CRC-16/XMODEM's published check value, and a bit-at-a-time reference on a block.
    #[test]
    fn crc_is_xmodem() {
        assert_eq!(crc16_ccitt(b"123456789"), 0x31C3);
        assert_eq!(crc16_ccitt(&[]), 0);
    }

    fn block_at(lat_deg: f64, lon_deg: f64, spacing_m: u16) -> Block {
        let id =
            BlockId::containing((lat_deg * 1e7) as i32, (lon_deg * 1e7) as i32, spacing_m).unwrap();
        let mut heights_m = [[0i16; POINTS_EAST]; POINTS_NORTH];
        for (x, row) in heights_m.iter_mut().enumerate() {
            for (y, h) in row.iter_mut().enumerate() {
                *h = (100 * x + y) as i16 - 500;
            }
        }
        Block {
            id,
            spacing_m,
            bitmap: FULL_BITMAP,
            heights_m,
        }
    }

    #[test]
    fn a_block_is_2048_bytes_laid_out_as_grid_block() {
        let block = block_at(46.75, 8.6, 100);
        let b = block.encode();
        assert_eq!(b.len(), 2048);
        assert_eq!(&b[0..8], &FULL_BITMAP.to_le_bytes());
        let (lat, lon) = block.id.corner(100);
        assert_eq!(&b[8..12], &lat.to_le_bytes());
        assert_eq!(&b[12..16], &lon.to_le_bytes());
        assert_eq!(&b[18..20], &1u16.to_le_bytes());
        assert_eq!(&b[20..22], &100u16.to_le_bytes());
        // height[0][0], then east first: height[0][1] at 24, height[1][0] at 22 + 64.
        assert_eq!(&b[22..24], &(-500i16).to_le_bytes());
        assert_eq!(&b[24..26], &(-499i16).to_le_bytes());
        assert_eq!(&b[86..88], &(-400i16).to_le_bytes());
        assert_eq!(&b[1812..1814], &(2700i16 + 31 - 500).to_le_bytes());
        assert_eq!(&b[1814..1816], &block.id.grid_idx_x.to_le_bytes());
        assert_eq!(&b[1816..1818], &block.id.grid_idx_y.to_le_bytes());
        assert_eq!(&b[1818..1820], &8i16.to_le_bytes());
        assert_eq!(b[1820], 46);
        assert!(b[1821..].iter().all(|&v| v == 0));
        // The CRC is over the 1821 bytes with the CRC field zero (a bit-at-a-time reference).
        let mut zeroed = b;
        zeroed[16..18].fill(0);
        let mut crc = 0u32;
        for &byte in &zeroed[..1821] {
            for bit in (0..8).rev() {
                let top = (crc >> 15) & 1 != 0;
                let inb = (byte >> bit) & 1 != 0;
                crc = (crc << 1) & 0xFFFF;
                if top ^ inb {
                    crc ^= 0x1021;
                }
            }
        }
        assert_eq!(u16::from_le_bytes([b[16], b[17]]), crc as u16);
        assert_eq!(Block::decode(&b, 0).unwrap().as_ref(), Some(&block));
    }

    /// ArduPilot's `calculate_grid_info`, worked by hand at 46.75°N 8.6°E, 100 m: 0.75° north is
    /// 7.5e6 × 0.0111318845 m = 83 489.1 m → point 834 → block 834 / 24 = 34; 0.6° east at the
    /// mid latitude 46.375° is 6e6 × 0.0111318845 × cos(46.375°) = 46 082 m → point 460 → block
    /// 460 / 28 = 16.
    #[test]
    fn block_indices_follow_calculate_grid_info() {
        let id = BlockId::containing(467_500_000, 86_000_000, 100).unwrap();
        assert_eq!(
            id,
            BlockId {
                lat_degrees: 46,
                lon_degrees: 8,
                grid_idx_x: 34,
                grid_idx_y: 16
            }
        );
        let east = 6e6 * 0.011131884502145034 * (46.375f64).to_radians().cos();
        assert!((east - 46_082.0).abs() < 1.0, "{east}");
        // Southern and western hemispheres round down to the degree: -35.36, 149.16 is in S36E149,
        // 0.64° north of -36°.
        let id = BlockId::containing(-353_632_610, 1_491_652_300, 100).unwrap();
        assert_eq!((id.lat_degrees, id.lon_degrees), (-36, 149));
        assert_eq!(
            id.grid_idx_x,
            (0.636_739 * 1e7 * 0.011131884502145034 / 100.0) as u16 / 24
        );
        assert_eq!(id.file_name(), "S36E149.DAT");
        let id = BlockId::containing(10, -10, 100).unwrap();
        assert_eq!((id.lat_degrees, id.lon_degrees), (0, -1));
        assert_eq!(id.file_name(), "N00W001.DAT");
        // The corner of block (34, 16) is 34 × 24 × 100 m north and 16 × 28 × 100 m east of
        // 46°N 8°E, the longitude scaled at the mid latitude (Location::offset).
        let (lat, lon) = BlockId {
            grid_idx_x: 34,
            grid_idx_y: 16,
            lat_degrees: 46,
            lon_degrees: 8,
        }
        .corner(100);
        let dlat = (81_600.0 * 89.83204953368922) as i32;
        assert_eq!(lat, 460_000_000 + dlat);
        let mid = (460_000_000 + dlat / 2) as f64 * 1e-7;
        let want = 80_000_000 + (44_800.0 * 89.83204953368922 / mid.to_radians().cos()) as i32;
        assert!((lon - want).abs() <= 1, "{lon} {want}");
    }

    /// ArduPilot's `DEG_TO_RAD` is `M_PI / 180.0f` in single precision (AP_Math/definitions.h):
    /// the cosine of the mid latitude with it puts block (39, 26) of N46E008 one 1e-7° west of
    /// where a double-precision conversion would (…711); 50 of the degree's 1 288 corners at
    /// 100 m differ so.
    #[test]
    fn the_longitude_scale_uses_ardupilots_single_precision_deg_to_rad() {
        let id = BlockId {
            lat_degrees: 46,
            lon_degrees: 8,
            grid_idx_x: 39,
            grid_idx_y: 26,
        };
        assert_eq!(id.corner(100), (468_408_279, 89_486_710));
        let dlat = (93_600.0 * LATLON_TO_M_INV) as i32;
        let mid = f64::from(460_000_000 + dlat / 2) * 1e-7;
        let dlon = (72_800.0 * LATLON_TO_M_INV / mid.to_radians().cos()) as i32;
        assert_eq!(80_000_000 + dlon, 89_486_711);
    }

    /// `east_blocks` by hand: at 46°N one degree of longitude is 1e7 × 0.0111318845 ×
    /// cos(46°) = 77 327 m, plus the two blocks' 6 400 m = 83 727 m over 2 800 m → 29; at the
    /// equator 111 319 + 6 400 m → 42.
    #[test]
    fn east_blocks_is_the_degree_width_plus_two_blocks() {
        assert_eq!(east_blocks(46, 8, 100), 29);
        assert_eq!(east_blocks(0, 8, 100), 42);
        assert_eq!(
            east_blocks(-36, 149, 100),
            (((1e7 * 0.011131884502145034 * (36f64).to_radians().cos()) + 6400.0) / 2800.0) as u32
        );
        let id = BlockId {
            lat_degrees: 46,
            lon_degrees: 8,
            grid_idx_x: 34,
            grid_idx_y: 16,
        };
        assert_eq!(id.file_offset(100), (29 * 34 + 16) * 2048);
    }

    fn grid_around(lat_deg: f64, lon_deg: f64, size_m: f64) -> Grid {
        let cell = 50.0;
        let n = (size_m / cell) as usize;
        let heights = (0..n * n)
            .map(|i| 300.0 + (i % n) as f64 + 0.25 * (i / n) as f64)
            .collect();
        Grid::new(
            "test",
            n,
            n,
            heights,
            vec![false; n * n],
            Some(Georef::LocalTangent {
                origin: LatLon { lat_deg, lon_deg },
                cell_size_m: cell,
            }),
        )
        .unwrap()
    }

    #[test]
    fn an_area_gives_whole_blocks_and_leaves_out_those_off_the_grid() {
        // 12 km from 46.80°N 8.55°E south-east; a 1 km box in its middle.
        let grid = grid_around(46.80, 8.55, 12_000.0);
        let area = LatLonBox {
            south_lat_deg: 46.75,
            north_lat_deg: 46.76,
            west_lon_deg: 8.60,
            east_lon_deg: 8.61,
        };
        let blocks = blocks_for_area(&grid, &area, 100).unwrap();
        assert!(blocks.written() >= 1);
        assert!(blocks.left_out.is_empty(), "{:?}", blocks.left_out);
        for b in blocks.files.values().flatten() {
            assert!(mismatches(&grid, b).is_empty());
        }
        for p in [(46.75, 8.60), (46.76, 8.61), (46.755, 8.605)] {
            assert!(
                blocks.covers(
                    LatLon {
                        lat_deg: p.0,
                        lon_deg: p.1
                    },
                    100
                ),
                "{p:?}"
            );
        }
        // Grown past the grid's west edge (8.55°): the blocks there are left out, not filled.
        let wide = area.grown(5_000.0);
        let blocks = blocks_for_area(&grid, &wide, 100).unwrap();
        assert!(!blocks.left_out.is_empty());
        for b in blocks.files.values().flatten() {
            assert!(mismatches(&grid, b).is_empty());
        }
        let mut bytes = Vec::new();
        let blocks_46_8 = &blocks.files[&(46, 8)];
        let len = write_file(blocks_46_8, &mut bytes).unwrap();
        assert_eq!(len as usize, bytes.len());
        let back = read_file(&bytes).unwrap();
        let mut want = blocks_46_8.clone();
        want.sort_by_key(|b| b.id.file_offset(100));
        assert_eq!(back, want);
    }

    #[test]
    fn a_point_off_the_grid_leaves_its_block_out() {
        let grid = grid_around(46.80, 8.55, 12_000.0);
        let area = LatLonBox {
            south_lat_deg: 46.75,
            north_lat_deg: 46.75,
            west_lon_deg: 8.60,
            east_lon_deg: 8.60,
        };
        let id = BlockId::containing(467_500_000, 86_000_000, 100).unwrap();
        assert!(sample(&grid, id, 100).is_some());
        // The same block over a grid that ends one cell short of its north-east point.
        let (lat, lon) = id.point(POINTS_NORTH - 1, POINTS_EAST - 1, 100);
        let georef = grid.georef().unwrap();
        let (r, c) = georef.to_cell_coords(LatLon {
            lat_deg: f64::from(lat) * 1e-7,
            lon_deg: f64::from(lon) * 1e-7,
        });
        let cols = c as usize; // the point's column is the first one off the grid
        let rows = grid.rows();
        let heights = (0..rows * cols)
            .map(|i| grid.heights()[(i / cols) * grid.cols() + i % cols])
            .collect();
        let short = Grid::new(
            "short",
            rows,
            cols,
            heights,
            vec![false; rows * cols],
            grid.georef().cloned(),
        )
        .unwrap();
        assert!(r >= 0.0);
        assert!(sample(&short, id, 100).is_none());
        let blocks = blocks_for_area(&short, &area, 100).unwrap();
        assert_eq!(blocks.left_out, vec![id]);
        assert_eq!(blocks.written(), 0);
    }

    #[test]
    fn the_reader_refuses_what_ardupilot_would_not_read() {
        let block = block_at(46.75, 8.6, 100);
        let mut bytes = Vec::new();
        write_file(std::slice::from_ref(&block), &mut bytes).unwrap();
        assert_eq!(bytes.len() as u64, block.id.file_offset(100) + 2048);
        assert_eq!(read_file(&bytes).unwrap(), vec![block.clone()]);
        let at = block.id.file_offset(100) as usize;
        let mut bad = bytes.clone();
        bad[at + 100] ^= 1;
        assert!(
            matches!(read_file(&bad), Err(DatError::Block { what, .. }) if what.contains("CRC"))
        );
        assert!(matches!(
            read_file(&bytes[..bytes.len() - 1]),
            Err(DatError::Length { .. })
        ));
        // One slot early: not its place.
        assert!(
            matches!(read_file(&bytes[2048..]), Err(DatError::Block { what, .. }) if what.contains("belongs"))
        );
        // Two blocks for one place are refused before writing.
        assert!(write_file(&[block.clone(), block], &mut Vec::new()).is_err());
    }
}
