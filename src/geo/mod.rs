//! WGS84 georeference: grid cells to latitude/longitude and back.
//!
//! * [`wgs84`]: the ellipsoid's constants and radii of curvature;
//! * [`ecef`]: geodetic ↔ Earth-centred Earth-fixed coordinates;
//! * [`enu`]: local east-north-up tangent frames (the frame of [`Georef::LocalTangent`] grids);
//! * [`utm`]: Universal Transverse Mercator (Krüger series), the frame of [`Georef::Utm`] grids;
//! * [`LatLonBox`]: an area in degrees, and the one way to grow it by metres;
//! * `convert`: [`Georef::to_latlon`], [`Georef::to_cell_coords`] (a cell's ground size is
//!   [`crate::terrain::Grid::cell_size_m`]).
//!
//! All of it is pure arithmetic on `f64`: degrees for angles in public APIs, metres for lengths.

pub(crate) mod convert;
pub mod ecef;
pub mod enu;
mod georef;
mod latlon_box;
pub mod utm;
pub mod wgs84;

pub use georef::{Georef, LatLon};
pub use latlon_box::LatLonBox;
