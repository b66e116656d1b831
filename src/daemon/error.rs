//! The daemon's errors: everything that stops it from starting or serving.

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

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
    #[error("terrain `{name}` ({}): {message}", path.display())]
    Terrain {
        /// Its name in the configuration.
        name: String,
        /// Its file.
        path: PathBuf,
        /// What went wrong.
        message: String,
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
