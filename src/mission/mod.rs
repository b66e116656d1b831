//! Missions: the mission file schema, mission items, and everything between a planned path and a
//! file a ground station or an autopilot reads.
//!
//! * [`config`](MissionFile): the mission file (`missions/*.yaml`);
//! * [`area`]: the area of its terrain a mission needs (a tile set is read for it);
//! * [`item`](MissionItem): MAVLink mission items;
//! * [`waypoints`]: planned cells → turning points → line-of-sight smoothing;
//! * [`any_angle`]: the `line-of-sight` smoothing's any-angle pass (legs off the planned cells);
//! * [`corridor`]: the cells a leg flies over, with the paper's half-cell margin;
//! * `profile`: waypoint altitudes that keep every point of every leg clear of the terrain;
//! * [`band`]: the same inside a height band above the ground (`max_agl_m`), splitting legs;
//! * `energy`: the default profile, the least climb and time inside the same boxes;
//! * [`flight_time`]: distance, climb, descent and time per leg and in total;
//! * [`acceptance`]: whether a PX4 reaches the waypoints at their acceptance radius;
//! * [`slope`]: the steepest leg the vehicle flies at its cruise speed, and the raise that keeps it;
//! * [`build()`]: all of it together, a planned path → [`BuiltMission`];
//! * [`fence`]: the geofence and rally points the vehicle enforces, and their check against the path;
//! * [`check`]: the clearance of any mission (ours or another tool's) over a terrain;
//! * [`export`]: QGC WPL 110, QGroundControl `.plan`, GeoJSON and CSV writers (to `impl Write`);
//! * [`import`]: WPL and `.plan` parsers (from `&str`);
//! * [`nesting`]: the nesting bound every mission and daemon configuration text passes first;
//! * [`validate`]: the one validation of mission items (used by the parsers, `check`, `upload` and
//!   the daemon);
//! * [`pipeline`]: mission file + terrain grid → validated, planned, built mission, the one path the
//!   CLI, the daemon and the demo take.
//!
//! Pure and synchronous: no files, no sockets.

pub mod acceptance;
pub mod any_angle;
pub mod area;
pub mod band;
mod build;
pub mod check;
mod config;
pub mod corridor;
mod energy;
mod error;
pub mod export;
pub mod fence;
pub mod flight_time;
pub mod import;
mod item;
pub mod list_size;
pub mod nesting;
pub mod pipeline;
pub(crate) mod profile;
pub mod px4;
pub mod replan;
pub mod slope;
pub mod validate;
pub mod waypoints;

pub(crate) use build::{alt_up_f32, round_e7};
pub use build::{build, BuiltMission, Waypoint, WaypointCounts};
pub use config::{
    AltitudeConfig, AltitudeMode, CellRef, Finish, MissionConfigError, MissionFile, NoFlyZone,
    Place, Smoothing, DEFAULT_TERRAIN_MARGIN_M, MAX_CLEARANCE_M, MAX_FENCE_MARGIN_M,
};
pub(crate) use config::{
    CircleConfig, FenceConfig, InFlight, ProfileKind, LAND_ALT_LOW_M, MAX_FENCE_RADIUS_M,
    MAX_FENCE_VERTICES, MAX_RALLY_POINTS,
};
pub use error::MissionError;
pub use item::{Command, Frame, MissionItem};
