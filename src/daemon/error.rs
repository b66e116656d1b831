//! The daemon's errors: everything that stops it from starting or serving, and why a terrain file,
//! a job or a vehicle command failed (each message is the text a job's `reason` or an API answer
//! shows).

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use super::paths::Refused;
use crate::link::fence_upload::FenceUploadError;
use crate::link::inflight::{describe_steps, InFlightError, InFlightFailure, StepRecord};
use crate::link::LinkError;
use crate::mission::pipeline::PipelineError;
use crate::terrain::TerrainError;

/// Why the daemon could not start, or stopped.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The configuration does not parse or does not make sense.
    #[error("daemon configuration: {0}")]
    Config(String),
    /// A public bind without a bearer token.
    #[error(
        "daemon configuration: listen {0} is not a loopback address; set bearer_token to expose \
         the API beyond this machine (or listen on 127.0.0.1)"
    )]
    UnsafeBind(IpAddr),
    /// A terrain of the configuration did not load.
    #[error("terrain `{name}` ({}): {error}", path.display())]
    Terrain {
        /// Its name in the configuration.
        name: String,
        /// Its file.
        path: PathBuf,
        /// What went wrong (its whole message: not a `source()` to print again).
        error: Box<TerrainFileError>,
    },
    /// A vehicle's signing key did not load.
    #[error("vehicle `{vehicle}`: {message}")]
    Vehicle {
        /// The vehicle's name.
        vehicle: String,
        /// What went wrong.
        message: String,
    },
    /// A folder the daemon needs could not be created or read.
    #[error("{}: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The state folder exists but does not take new files.
    #[error(
        "state folder {} is not writable ({source}): job records could not be saved; make it \
         writable by the daemon's user, or set state_dir to a writable folder",
        path.display()
    )]
    StateNotWritable {
        /// The folder (`state_dir/jobs`).
        path: PathBuf,
        /// The I/O error of the probe.
        source: std::io::Error,
    },
    /// The API's address could not be bound.
    #[error("cannot listen on {address}: {source}")]
    Bind {
        /// The address.
        address: SocketAddr,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The HTTP server failed.
    #[error("HTTP server: {0}")]
    Server(std::io::Error),
}

/// Why a terrain file (a configured one, or one a mission names) did not load.
#[derive(Debug, thiserror::Error)]
pub enum TerrainFileError {
    /// Refused by the path rule, without reading it (`file`: its name only).
    #[error("{file}: {refused}")]
    Refused {
        /// The file's name, without its folder.
        file: String,
        /// The path rule's refusal.
        refused: Refused,
    },
    /// Not read (missing, not a regular file, too large).
    #[error(transparent)]
    Read(#[from] crate::files::FileError),
    /// Read but not a terrain (its whole chain, as the CLI prints it).
    #[error("{}", .0.full_message())]
    Load(TerrainError),
}

/// Why a mission's `terrain:` names nothing the daemon may load.
#[derive(Debug, thiserror::Error)]
pub(crate) enum UnknownTerrain {
    /// Not a configured name, and `terrain_files` is off.
    #[error(
        "terrain `{terrain}` is not a configured terrain ({names}); this daemon takes configured \
         terrain names only"
    )]
    NamesOnly {
        /// The mission's `terrain:`.
        terrain: String,
        /// The configured names, comma separated.
        names: String,
    },
    /// Not a configured name, and the path rule refuses it as a file.
    #[error("terrain `{terrain}`: {refused}, nor a configured terrain ({names})")]
    Refused {
        /// The mission's `terrain:`.
        terrain: String,
        /// The configured names, comma separated.
        names: String,
        /// The path rule's refusal.
        refused: Refused,
    },
}

/// Why a job's planning failed.
#[derive(Debug, thiserror::Error)]
pub(crate) enum PlanningError {
    /// Its terrain file did not load.
    #[error(transparent)]
    Terrain(#[from] TerrainFileError),
    /// The pipeline refused the mission.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}

/// A job's task that did not finish: it panicked or was cancelled.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub(crate) enum TaskEnded {
    /// It panicked, with this message.
    #[error("the job panicked: {0}")]
    Panicked(String),
    /// It was cancelled (the runtime stopped).
    #[error("the job's task ended early: {0}")]
    Early(String),
}

/// Why a vehicle task did not do what it was asked (an upload, a start).
#[derive(Debug, thiserror::Error)]
pub(crate) enum VehicleError {
    /// No heartbeat within the wait.
    #[error("no heartbeat from system {system} on {endpoint} within {wait_s} s")]
    NoHeartbeat {
        /// The vehicle's MAVLink system id.
        system: u8,
        /// Its endpoint.
        endpoint: crate::link::Endpoint,
        /// The wait, seconds.
        wait_s: u64,
    },
    /// The link is down (the command was not started).
    #[error("the vehicle's link is down")]
    LinkDown,
    /// No heartbeat seen on the open link yet.
    #[error("the vehicle is not connected")]
    NotConnected,
    /// The daemon stops.
    #[error("the daemon is shutting down")]
    ShuttingDown,
    /// The link failed, or the mission's transfer did.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// What the autopilot would refuse, not use, or miss (nothing was sent).
    #[error(transparent)]
    Refused(#[from] crate::link::preflight::Refused),
    /// The fence or rally transfer failed (after the mission verified).
    #[error(transparent)]
    Fence(#[from] FenceUploadError),
    /// An armed vehicle the in-flight sequence does not apply to.
    #[error("in flight: {0}")]
    InFlightRefused(InFlightError),
    /// The in-flight sequence failed, with the steps it had confirmed.
    #[error("in flight: {0}{steps}", steps = steps_done(&.0.steps))]
    InFlight(InFlightFailure),
    /// MISSION_START answered with a refusal.
    #[error("the vehicle refused MISSION_START: {0:?}")]
    StartRefused(mavlink::dialects::ardupilotmega::MavResult),
    /// No COMMAND_ACK for MISSION_START.
    #[error("no COMMAND_ACK for MISSION_START after {tries} tries")]
    NoStartAck {
        /// COMMAND_LONGs sent.
        tries: u8,
    },
}

impl VehicleError {
    /// Whether the link closed (the vehicle task then reopens it).
    pub(crate) fn link_closed(&self) -> bool {
        match self {
            VehicleError::Link(e) => matches!(e, LinkError::Closed { .. }),
            VehicleError::Fence(e) => e.is_closed(),
            _ => false,
        }
    }
}

/// The steps an in-flight failure had confirmed, for the job's reason.
fn steps_done(steps: &[StepRecord]) -> String {
    if steps.is_empty() {
        return " (no step confirmed)".into();
    }
    format!(" (steps confirmed: {})", describe_steps(steps))
}
