//! antplan: a ground-station mission planner for UAVs.
//!
//! The crate is layered so that the planning core never touches the outside world:
//!
//! * [`terrain`] loads elevation grids (our YAML/CSV grids, ESRI ASCII, SRTM `.hgt`, GeoTIFF) from bytes
//!   and marks obstacles;
//! * [`planner`] finds a path over a grid with the paper's improved ant colony algorithm, its baseline,
//!   the product's refined colony, or A*;
//! * [`geo`] turns grid cells into WGS84 coordinates and back;
//! * [`mission`] holds the mission file schema, turns a path into mission items at a safe altitude and
//!   writes them in ground-station formats;
//! * [`link`] speaks the MAVLink 2 mission protocol (a sans-IO state machine plus a tokio driver) and
//!   hosts the simulated vehicle;
//! * [`render`] draws missions and benchmark charts as SVG and PNG (pure: strings and bytes);
//! * [`daemon`] is the long-running service: vehicle links, the HTTP control API, the watch
//!   folder and persisted job records;
//! * [`files`] reads input files at the edge (regular files only, with size limits);
//! * [`escape`] makes quoted input safe to print in error messages.
//!
//! [`mission::pipeline`] is the one way from a mission file and its terrain to a planned, built
//! mission, used by the CLI, the daemon and the demo alike.
//!
//! Only `link`, `daemon`, `files` and the binary's `cli` do I/O.

#![warn(missing_docs)]

pub mod daemon;
pub mod escape;
pub mod files;
pub mod geo;
pub mod link;
pub mod mission;
pub mod planner;
pub mod render;
pub mod terrain;
