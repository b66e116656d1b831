//! Answering an autopilot's terrain requests from a mission's terrain grid (the MAVLink Terrain
//! Protocol): pure functions from a TERRAIN_REQUEST and a [`Grid`] to TERRAIN_DATA messages, and
//! the TERRAIN_CHECKs that ask the vehicle whether it holds terrain under a mission's items.
//!
//! ArduPilot (AP_Terrain) keeps its terrain in grid blocks of 28 × 32 points `grid_spacing`
//! metres apart (`TERRAIN_SPACING`, 100 m by default), made of 7 × 8 sub-blocks of 4 × 4 points.
//! A TERRAIN_REQUEST names a block by its south-west corner (`lat`, `lon`, 1e-7°) and asks for
//! the sub-blocks whose bit is set in `mask`; bit `b` is the sub-block `b / 8` steps of 4 points
//! north and `b % 8` steps east of the corner. Each TERRAIN_DATA carries one sub-block:
//! `data[x * 4 + y]` is the height (metres AMSL) of the point `x` points north and `y` points east
//! of the sub-block's corner. Point positions follow ArduPilot's `Location::offset` (a flat earth
//! with its 6378100 m radius, longitude scaled at the mid latitude), as MAVProxy's terrain module
//! does.
//!
//! By default ([`OffGrid::Skip`]) a sub-block with any point off the grid is not answered: the
//! vehicle then knows it has no data there, which is safer than an invented height. ArduPilot
//! asks for its current block's missing sub-blocks before anything else, though, so a vehicle
//! near the grid's edge keeps asking for those and never gets to the rest: [`OffGrid::NearestEdge`]
//! answers them with the nearest edge cell's height, for tests on a simulator. A height is the
//! grid's cell value under the point (obstacle cells included: an obstacle is still ground),
//! rounded to the metre.

use mavlink::dialects::ardupilotmega::{
    MavMessage, TERRAIN_CHECK_DATA, TERRAIN_DATA_DATA, TERRAIN_REQUEST_DATA,
};

use crate::geo::LatLon;
use crate::mission::MissionItem;
use crate::terrain::Grid;

/// Sub-blocks per grid block north–south (AP_Terrain's `TERRAIN_GRID_BLOCK_MUL_X`).
const BLOCKS_NORTH: u8 = 7;
/// Sub-blocks per grid block west–east (`TERRAIN_GRID_BLOCK_MUL_Y`).
const BLOCKS_EAST: u8 = 8;
/// Points per sub-block side (`TERRAIN_GRID_MAVLINK_SIZE`).
const SUB_BLOCK: u8 = 4;
/// The bits a TERRAIN_REQUEST mask can carry (7 × 8 = 56).
const MASK_BITS: u8 = BLOCKS_NORTH * BLOCKS_EAST;

/// What to answer for points off the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OffGrid {
    /// Leave the sub-block unanswered (the vehicle keeps no height it was not given).
    #[default]
    Skip,
    /// Use the nearest edge cell's height: only for simulators, whose ground then continues the
    /// grid's edge.
    NearestEdge,
}

/// The cell under `p`, or with [`OffGrid::NearestEdge`] the nearest one.
fn cell_for(grid: &Grid, p: LatLon, off_grid: OffGrid) -> Option<crate::terrain::Cell> {
    match off_grid {
        OffGrid::Skip => grid.cell_of(p),
        OffGrid::NearestEdge => {
            let (r, c) = grid.georef()?.to_cell_coords(p);
            if !(r.is_finite() && c.is_finite()) {
                return None;
            }
            let clamp = |v: f64, n: usize| v.max(0.0).min(n as f64 - 1.0) as usize;
            Some(crate::terrain::Cell::new(
                clamp(r, grid.rows()),
                clamp(c, grid.cols()),
            ))
        }
    }
}

/// 1e-7° per metre on ArduPilot's sphere (`LOCATION_SCALING_FACTOR_INV`).
const E7_PER_M: f64 = 89.832_049_533_689_22;

/// The position of the point `north_m`, `east_m` from (`lat_e7`, `lon_e7`), as ArduPilot's
/// `Location::offset` computes it (1e-7°).
pub fn offset_e7(lat_e7: i32, lon_e7: i32, north_m: f64, east_m: f64) -> (i64, i64) {
    let dlat = (north_m * E7_PER_M) as i64;
    let mid_lat_deg = (f64::from(lat_e7) + dlat as f64 / 2.0) * 1e-7;
    let scale = mid_lat_deg.to_radians().cos().max(0.01);
    let dlon = (east_m * E7_PER_M / scale) as i64;
    (i64::from(lat_e7) + dlat, i64::from(lon_e7) + dlon)
}

/// The 16 heights (metres AMSL) of sub-block `bit` of the block at (`lat_e7`, `lon_e7`) with
/// `spacing_m` between points, or `None` when a point is off the grid under [`OffGrid::Skip`]
/// (or `bit` ≥ 56, or the spacing is 0).
fn sub_block_heights(
    grid: &Grid,
    lat_e7: i32,
    lon_e7: i32,
    spacing_m: u16,
    bit: u8,
    off_grid: OffGrid,
) -> Option<[i16; 16]> {
    if bit >= MASK_BITS || spacing_m == 0 {
        return None;
    }
    let spacing = f64::from(spacing_m);
    let block = f64::from(SUB_BLOCK) * spacing;
    let (lat0, lon0) = offset_e7(
        lat_e7,
        lon_e7,
        block * f64::from(bit / BLOCKS_EAST),
        block * f64::from(bit % BLOCKS_EAST),
    );
    let lat0 = i32::try_from(lat0).ok()?;
    let lon0 = i32::try_from(lon0).ok()?;
    let mut data = [0i16; 16];
    for x in 0..SUB_BLOCK {
        for y in 0..SUB_BLOCK {
            let (lat, lon) = offset_e7(lat0, lon0, f64::from(x) * spacing, f64::from(y) * spacing);
            let p = LatLon {
                lat_deg: lat as f64 * 1e-7,
                lon_deg: lon as f64 * 1e-7,
            };
            let h = grid.height_m(cell_for(grid, p, off_grid)?).round();
            if !(f64::from(i16::MIN)..=f64::from(i16::MAX)).contains(&h) {
                return None;
            }
            data[usize::from(x * SUB_BLOCK + y)] = h as i16;
        }
    }
    Some(data)
}

/// The TERRAIN_DATA answers to a TERRAIN_REQUEST: one per requested sub-block that lies wholly
/// on `grid`, or every requested one with [`OffGrid::NearestEdge`] (at most 56).
pub fn answer_request(
    request: &TERRAIN_REQUEST_DATA,
    grid: &Grid,
    off_grid: OffGrid,
) -> Vec<MavMessage> {
    (0..MASK_BITS)
        .filter(|bit| request.mask & (1u64 << bit) != 0)
        .filter_map(|bit| {
            let data = sub_block_heights(
                grid,
                request.lat,
                request.lon,
                request.grid_spacing,
                bit,
                off_grid,
            )?;
            Some(MavMessage::TERRAIN_DATA(TERRAIN_DATA_DATA {
                lat: request.lat,
                lon: request.lon,
                grid_spacing: request.grid_spacing,
                data,
                gridbit: bit,
            }))
        })
        .collect()
}

/// The answers to any message from the vehicle: TERRAIN_DATA for a TERRAIN_REQUEST, nothing for
/// every other message.
pub fn answer(msg: &MavMessage, grid: &Grid, off_grid: OffGrid) -> Vec<MavMessage> {
    match msg {
        MavMessage::TERRAIN_REQUEST(request) => answer_request(request, grid, off_grid),
        _ => Vec::new(),
    }
}

/// TERRAIN_CHECKs for the positions of `items` (those with one), each position once: the vehicle
/// answers each with a TERRAIN_REPORT whose `spacing` is 0 while it has no terrain there.
pub fn checks_for(items: &[MissionItem]) -> Vec<MavMessage> {
    let mut seen = Vec::new();
    for item in items {
        let (lat, lon) = (item.lat_e7(), item.lon_e7());
        if (lat, lon) != (0, 0) && !seen.contains(&(lat, lon)) {
            seen.push((lat, lon));
        }
    }
    seen.into_iter()
        .map(|(lat, lon)| MavMessage::TERRAIN_CHECK(TERRAIN_CHECK_DATA { lat, lon }))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Georef;

    /// A 100 × 100 grid of 10 m cells with height 500 + 2 × col − row (metres), so that north
    /// and east are told apart.
    fn sloped() -> Grid {
        let (rows, cols) = (100, 100);
        let heights = (0..rows * cols)
            .map(|i| 500.0 + 2.0 * (i % cols) as f64 - (i / cols) as f64)
            .collect();
        Grid::new(
            "sloped",
            rows,
            cols,
            heights,
            vec![false; rows * cols],
            Some(Georef::LocalTangent {
                origin: LatLon {
                    lat_deg: 46.75,
                    lon_deg: 8.6,
                },
                cell_size_m: 10.0,
            }),
        )
        .unwrap()
    }

    fn corner_e7(grid: &Grid, row: usize, col: usize) -> (i32, i32) {
        let p = grid
            .cell_centre(crate::terrain::Cell::new(row, col))
            .unwrap();
        (
            (p.lat_deg * 1e7).round() as i32,
            (p.lon_deg * 1e7).round() as i32,
        )
    }

    #[test]
    fn data_index_is_north_times_four_plus_east() {
        let grid = sloped();
        // A block corner at the centre of cell (90, 10) (rows grow southwards), 10 m spacing:
        // one point per cell, so x north is one row up, y east one column right.
        let (lat, lon) = corner_e7(&grid, 90, 10);
        let data = sub_block_heights(&grid, lat, lon, 10, 0, OffGrid::Skip).expect("on the grid");
        for x in 0..4usize {
            for y in 0..4usize {
                let want = 500 + 2 * (10 + y as i16) - (90 - x as i16);
                assert_eq!(data[x * 4 + y], want, "x {x} y {y}");
            }
        }
        // Bit 9 = one sub-block north (9 / 8) and one east (9 % 8): 4 rows up, 4 columns right.
        let data = sub_block_heights(&grid, lat, lon, 10, 9, OffGrid::Skip).expect("on the grid");
        assert_eq!(data[0], 500 + 2 * 14 - 86);
    }

    #[test]
    fn a_request_is_answered_bit_by_bit_and_never_off_the_grid() {
        let grid = sloped();
        let (lat, lon) = corner_e7(&grid, 90, 10);
        let request = TERRAIN_REQUEST_DATA {
            lat,
            lon,
            grid_spacing: 10,
            // Bits 0, 1 on the grid; bit 7 is 7 × 40 m = 280 m east of column 10: on the grid
            // (columns up to 99 → 890 m); bit 55 is 6 × 40 m north and 280 m east: on the grid;
            // bit 63 is outside the 56 bits a request can hold.
            mask: 1 | 2 | (1 << 7) | (1 << 55) | (1 << 63),
        };
        let answers = answer_request(&request, &grid, OffGrid::Skip);
        let bits: Vec<u8> = answers
            .iter()
            .map(|m| match m {
                MavMessage::TERRAIN_DATA(d) => {
                    assert_eq!((d.lat, d.lon, d.grid_spacing), (lat, lon, 10));
                    d.gridbit
                }
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(bits, [0, 1, 7, 55]);
        // 100 m spacing from the same corner runs off the 1 km grid: bit 0 (0..300 m) is on it,
        // bit 3 (1200 m east) is not and gets no answer.
        let far = TERRAIN_REQUEST_DATA {
            grid_spacing: 100,
            mask: 1 | (1 << 3),
            ..request
        };
        let bits = |off_grid| -> Vec<u8> {
            answer_request(&far, &grid, off_grid)
                .iter()
                .map(|m| match m {
                    MavMessage::TERRAIN_DATA(d) => d.gridbit,
                    _ => unreachable!(),
                })
                .collect()
        };
        assert_eq!(bits(OffGrid::Skip), [0]);
        // Nearest edge answers it too, with the east edge's heights (column 99).
        assert_eq!(bits(OffGrid::NearestEdge), [0, 3]);
        let edge = sub_block_heights(&grid, lat, lon, 100, 3, OffGrid::NearestEdge).unwrap();
        assert_eq!(edge[0], 500 + 2 * 99 - 90);
        // No spacing, no answer.
        assert!(answer_request(
            &TERRAIN_REQUEST_DATA {
                grid_spacing: 0,
                ..request
            },
            &grid,
            OffGrid::NearestEdge
        )
        .is_empty());
        let all = answer(&MavMessage::TERRAIN_REQUEST(request), &grid, OffGrid::Skip);
        assert_eq!(all.len(), 4);
    }

    #[test]
    fn offsets_match_ardupilot_location_offset() {
        // 1000 m north is 1000 × 89.832... 1e-7° on ArduPilot's sphere; 1000 m east at 46.75°
        // is that divided by cos(46.75°).
        let (lat, lon) = offset_e7(467_500_000, 86_000_000, 1000.0, 1000.0);
        assert_eq!(lat, 467_500_000 + 89_832);
        let scale = ((467_500_000.0 + 89_832.0 / 2.0) * 1e-7f64)
            .to_radians()
            .cos();
        assert_eq!(lon, 86_000_000 + (1000.0 * E7_PER_M / scale) as i64);
    }

    #[test]
    fn checks_cover_each_position_once() {
        let mut items = crate::link::testutil::mission(5);
        items[3] = items[2].clone();
        items[3].seq = 3;
        let checks = checks_for(&items);
        let positions: std::collections::HashSet<_> = items
            .iter()
            .map(|i| (i.lat_e7(), i.lon_e7()))
            .filter(|p| *p != (0, 0))
            .collect();
        assert_eq!(checks.len(), positions.len());
    }
}
