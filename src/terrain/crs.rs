//! [`Crs`]: the coordinate reference systems our DEM readers understand, and how a raster's
//! outer corner and cell size in that CRS become a [`Georef`].

use crate::geo::{Georef, LatLon};

/// A horizontal coordinate reference system of a DEM.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crs {
    /// WGS84 latitude/longitude in degrees (EPSG:4326).
    Geographic,
    /// UTM on WGS84 (EPSG:326zz north, 327zz south) or NAD83 (EPSG:269zz, taken as WGS84: see
    /// [`crate::geo::wgs84`]).
    Utm {
        /// Zone 1..=60.
        zone: u8,
        /// Northern hemisphere (no false northing).
        northern: bool,
    },
}

impl Crs {
    /// The CRS of an EPSG code: 4326, 326zz, 327zz or 269zz (zones 1..=23, NAD83 UTM north); `None` for
    /// any other code.
    pub(crate) fn from_epsg(code: u32) -> Option<Crs> {
        match code {
            4326 => Some(Crs::Geographic),
            32601..=32660 => Some(Crs::Utm {
                zone: (code - 32600) as u8,
                northern: true,
            }),
            32701..=32760 => Some(Crs::Utm {
                zone: (code - 32700) as u8,
                northern: false,
            }),
            26901..=26923 => Some(Crs::Utm {
                zone: (code - 26900) as u8,
                northern: true,
            }),
            _ => None,
        }
    }

    /// The georeference of a raster whose outer north-west corner is at (`west`, `north`) in this CRS's
    /// units (easting/northing metres, or longitude/latitude degrees), with cells `cell_x` wide and
    /// `cell_y` high in those units.
    ///
    /// UTM grids need square cells; `None` otherwise.
    pub(crate) fn georef(&self, west: f64, north: f64, cell_x: f64, cell_y: f64) -> Option<Georef> {
        match *self {
            Crs::Geographic => Some(Georef::Geographic {
                nw_corner: LatLon {
                    lat_deg: north,
                    lon_deg: west,
                },
                cell_lat_deg: cell_y,
                cell_lon_deg: cell_x,
            }),
            Crs::Utm { zone, northern } => {
                // Square to a part in a billion: GDAL writes pixel scales as doubles with round-off.
                if (cell_x - cell_y).abs() > 1e-9 * cell_x.abs().max(1.0) {
                    return None;
                }
                Some(Georef::Utm {
                    zone,
                    northern,
                    nw_easting_m: west,
                    nw_northing_m: north,
                    cell_size_m: cell_x,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsg_codes() {
        assert_eq!(Crs::from_epsg(4326), Some(Crs::Geographic));
        assert_eq!(
            Crs::from_epsg(32611),
            Some(Crs::Utm {
                zone: 11,
                northern: true
            })
        );
        assert_eq!(
            Crs::from_epsg(32719),
            Some(Crs::Utm {
                zone: 19,
                northern: false
            })
        );
        assert_eq!(
            Crs::from_epsg(26910),
            Some(Crs::Utm {
                zone: 10,
                northern: true
            })
        );
        assert_eq!(Crs::from_epsg(32600), None);
        assert_eq!(Crs::from_epsg(3857), None);
        assert_eq!(Crs::from_epsg(2056), None);
    }

    #[test]
    fn utm_needs_square_cells() {
        let c = Crs::Utm {
            zone: 10,
            northern: true,
        };
        assert!(c.georef(0.0, 0.0, 10.0, 20.0).is_none());
        assert!(c.georef(0.0, 0.0, 10.0, 10.0).is_some());
    }
}
