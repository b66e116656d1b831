//! How a grid is tied to the Earth: the [`Georef`] of a terrain grid.

use serde::{Deserialize, Serialize};

/// A WGS84 geodetic position in degrees (latitude north positive, longitude east positive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatLon {
    /// Latitude in degrees, -90..=90.
    pub lat_deg: f64,
    /// Longitude in degrees, -180..=180.
    pub lon_deg: f64,
}

/// The georeference of a grid: where its north-west corner is and how big a cell is.
///
/// Row 0 is the north edge, column 0 the west edge; rows grow southwards, columns eastwards.
#[derive(Debug, Clone, PartialEq)]
pub enum Georef {
    /// A metre grid on the local east-north tangent plane whose origin is the north-west corner of
    /// cell (0,0). Cell (r, c) spans east `[c, c+1) * cell_size_m` and north `(-(r+1), -r] * cell_size_m`.
    LocalTangent {
        /// North-west corner of cell (0,0); also the tangent point of the plane.
        origin: LatLon,
        /// Cell edge in metres (square cells).
        cell_size_m: f64,
    },
    /// A metre grid in a UTM zone: the outer north-west corner of cell (0,0) in easting/northing.
    Utm {
        /// UTM zone number, 1..=60.
        zone: u8,
        /// `true` for the northern hemisphere (false northing 0), `false` for the southern (10 000 km).
        northern: bool,
        /// Easting of the north-west outer corner of cell (0,0), metres.
        nw_easting_m: f64,
        /// Northing of the north-west outer corner of cell (0,0), metres.
        nw_northing_m: f64,
        /// Cell edge in metres (square cells).
        cell_size_m: f64,
    },
    /// A geographic (degree) grid such as an SRTM tile.
    Geographic {
        /// Latitude/longitude of the outer north-west corner of cell (0,0).
        nw_corner: LatLon,
        /// Cell height in degrees of latitude (positive; rows go south).
        cell_lat_deg: f64,
        /// Cell width in degrees of longitude (positive; columns go east).
        cell_lon_deg: f64,
    },
}

impl Georef {
    /// The georeference of the sub-grid whose cell (0,0) is this grid's cell (`rows`, `cols`) — what a crop
    /// window starting there keeps.
    ///
    /// For a local tangent grid the new origin is the old plane's point at that corner and the new grid
    /// lies on the tangent plane there: the two planes differ by the Earth's curvature between the
    /// corners (sub-centimetre for shifts of a few kilometres).
    pub(crate) fn shifted(&self, rows: usize, cols: usize) -> Georef {
        let (r, c) = (rows as f64, cols as f64);
        match *self {
            Georef::LocalTangent { cell_size_m, .. } => Georef::LocalTangent {
                origin: self.to_latlon(r, c),
                cell_size_m,
            },
            Georef::Utm {
                zone,
                northern,
                nw_easting_m,
                nw_northing_m,
                cell_size_m,
            } => Georef::Utm {
                zone,
                northern,
                nw_easting_m: nw_easting_m + c * cell_size_m,
                nw_northing_m: nw_northing_m - r * cell_size_m,
                cell_size_m,
            },
            Georef::Geographic {
                cell_lat_deg,
                cell_lon_deg,
                ..
            } => Georef::Geographic {
                nw_corner: self.to_latlon(r, c),
                cell_lat_deg,
                cell_lon_deg,
            },
        }
    }

    /// The georeference of the grid whose cells are `factor × factor` blocks of this grid's cells, with
    /// the same north-west corner.
    pub(crate) fn coarsened(&self, factor: usize) -> Georef {
        let k = factor as f64;
        match *self {
            Georef::LocalTangent {
                origin,
                cell_size_m,
            } => Georef::LocalTangent {
                origin,
                cell_size_m: cell_size_m * k,
            },
            Georef::Utm {
                zone,
                northern,
                nw_easting_m,
                nw_northing_m,
                cell_size_m,
            } => Georef::Utm {
                zone,
                northern,
                nw_easting_m,
                nw_northing_m,
                cell_size_m: cell_size_m * k,
            },
            Georef::Geographic {
                nw_corner,
                cell_lat_deg,
                cell_lon_deg,
            } => Georef::Geographic {
                nw_corner,
                cell_lat_deg: cell_lat_deg * k,
                cell_lon_deg: cell_lon_deg * k,
            },
        }
    }
}
