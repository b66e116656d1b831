//! MAVLink 2 link to a vehicle: endpoints, signing, the sans-IO mission transfer state machines
//! (upload, download, clear), the readback comparison, the tokio driver that runs them over the
//! `mavlink` crate's async connection, and the embedded simulated vehicle.
//!
//! Layering: [`upload`], [`download`], `clear` and [`verify`] are pure (messages and instants
//! in, messages and deadlines out) and tested without sockets; `driver` owns the sockets and
//! the clock; [`ops`] composes both into what a ground station does; [`sim`] is the vehicle side,
//! sans-IO too (`sim::SimVehicle`) with its own thin runner.

mod ardupilot_storage;
mod clear;
pub mod commit;
mod connection;
pub mod convert;
pub mod download;
mod driver;
mod endpoint;
pub mod error;
pub mod fence_upload;
mod flight_state;
mod framing;
pub mod home_row;
pub mod inflight;
pub mod list;
mod machine;
pub mod modes;
pub mod ops;
pub mod params;
pub mod preflight;
pub(crate) mod readback;
pub mod replan;
pub mod serial;
mod serial_endpoint;
mod signing;
pub mod sim;
pub mod snapshot;
pub mod terrain_server;
mod udp;
mod udp_routes;
pub mod upload;
mod upload_verify;
mod vehicle;
pub mod verify;

#[cfg(test)]
mod testutil;

pub use driver::{Link, LinkConfig};
pub use endpoint::{
    Endpoint, EndpointError, FlowControl, NetEndpoint, SerialEndpoint, SerialEndpointError,
    Transport,
};
pub use error::{LinkError, TransferError};
pub use flight_state::FlightState;
pub use list::MissionList;
pub use machine::{Peers, Progress, TransferConfig};
pub use ops::HomeItem;
pub use signing::{KeyError, SigningKey};
pub use vehicle::{Identity, Vehicle, VehicleSelect};
pub use verify::CompareRules;
