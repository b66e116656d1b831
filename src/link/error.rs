//! Errors of the link layer: transfers that failed ([`TransferError`], raised by the sans-IO
//! machines) and everything around them ([`LinkError`]: endpoints, sockets, heartbeats, keys,
//! verification).

use std::fmt;
use std::time::Duration;

use mavlink::dialects::ardupilotmega::MavMissionResult;

use super::convert::{result_meaning, result_name, EncodeError};
use super::endpoint::{Endpoint, EndpointError};
use super::serial::SerialError;
use super::signing::KeyError;
use super::verify::Mismatch;
use crate::mission::Command;

/// What a vehicle's error ACK answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AckContext {
    /// A request message of ours (MISSION_COUNT, MISSION_REQUEST_LIST, ...).
    Request(&'static str),
    /// The item we sent last.
    Item {
        /// Its sequence number.
        seq: u16,
        /// Its command.
        command: Command,
    },
    /// A download, while we requested item `seq`.
    Download {
        /// The item requested.
        seq: u16,
    },
}

impl fmt::Display for AckContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AckContext::Request(name) => write!(f, "in answer to {name}"),
            AckContext::Item { seq, command } => {
                write!(f, "at item {seq} ({})", command.name())
            }
            AckContext::Download { seq } => write!(f, "while downloading item {seq}"),
        }
    }
}

/// A mission transfer that did not complete.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransferError {
    /// A request was sent `attempts` times without an answer.
    #[error(
        "no answer to {request} after {attempts} attempts {timeout:?} apart (is the vehicle there?)"
    )]
    NoAnswer {
        /// The message we sent (MISSION_COUNT, MISSION_REQUEST_LIST, MISSION_CLEAR_ALL).
        request: &'static str,
        /// How many times it was sent.
        attempts: u32,
        /// The wait after each.
        timeout: Duration,
    },
    /// The vehicle stopped sending mission messages in the middle of an upload.
    #[error(
        "the vehicle stopped answering mid-upload: no mission message for {waited:?} after \
         {delivered} of {total} items"
    )]
    VehicleSilent {
        /// The silence that ended the transfer.
        waited: Duration,
        /// Distinct items sent at least once.
        delivered: usize,
        /// Items in the mission.
        total: usize,
    },
    /// The vehicle kept the upload going without asking for any new item for the whole window
    /// (e.g. requesting item 0 forever): it will not get further, and starting again cannot
    /// help.
    #[error(
        "the vehicle made no progress for {waited:?}: it kept asking for items already sent \
         (last item {seq}, sent {sends} times) after {delivered} of {total} items"
    )]
    UploadStalled {
        /// The time without a new item asked for.
        waited: Duration,
        /// The item it asked for last.
        seq: u16,
        /// How many times that item was sent.
        sends: u32,
        /// Distinct items sent at least once.
        delivered: usize,
        /// Items in the mission.
        total: usize,
    },
    /// The vehicle asked for an item beyond the count of the upload it was serving.
    #[error(
        "the vehicle asked for item {seq} of a {count}-item upload (a vehicle bug: starting \
         again cannot help)"
    )]
    BeyondCount {
        /// The item asked for.
        seq: u16,
        /// The count we announced.
        count: usize,
    },
    /// The vehicle acknowledged the upload (ACCEPTED) before asking for every item.
    #[error(
        "the vehicle acknowledged the upload after asking for only {delivered} of {total} items: \
         it cannot hold the mission sent (a vehicle bug: starting again cannot help)"
    )]
    EarlyAccept {
        /// Distinct items asked for.
        delivered: usize,
        /// Items in the mission.
        total: usize,
    },
    /// A download's vehicle kept answering without ever sending the item requested.
    #[error(
        "the vehicle made no progress for {waited:?}: it answers, but not with item {seq} of \
         {total} ({attempts} requests)"
    )]
    DownloadStalled {
        /// The item.
        seq: u16,
        /// The mission's length.
        total: u16,
        /// Requests sent for it.
        attempts: u32,
        /// The time without a new item.
        waited: Duration,
    },
    /// A download's item requests went unanswered.
    #[error(
        "no MISSION_ITEM_INT for item {seq} of {total} after {attempts} requests, and no mission \
         message from the vehicle for {waited:?}"
    )]
    ItemTimeout {
        /// The item.
        seq: u16,
        /// The mission's length.
        total: u16,
        /// Requests sent.
        attempts: u32,
        /// How long the vehicle had been silent.
        waited: Duration,
    },
    /// The vehicle answered with an error MISSION_ACK.
    #[error("the vehicle rejected the transfer {context}: {} ({})", result_name(*result), result_meaning(*result))]
    Rejected {
        /// The MAV_MISSION_RESULT.
        result: MavMissionResult,
        /// What it answered.
        context: AckContext,
    },
    /// The vehicle reported two different counts in one download.
    #[error(
        "the vehicle's mission changed during the download (MISSION_COUNT {first}, then {then})"
    )]
    CountChanged {
        /// The first count.
        first: u16,
        /// The later one.
        then: u16,
    },
    /// An item cannot be encoded (unknown command or frame, coordinates out of range).
    #[error(transparent)]
    Encode(#[from] EncodeError),
    /// The mission's sequence numbers are not 0, 1, 2, ...
    #[error("item at position {index} has seq {seq}; a mission's seq must be 0, 1, 2, ...")]
    BadSequence {
        /// Position in the list.
        index: usize,
        /// The seq found there.
        seq: u16,
    },
    /// Every attempt of an upload ended with the vehicle giving up.
    #[error("{last} (the upload was tried {attempts} times)")]
    Exhausted {
        /// Attempts made.
        attempts: u32,
        /// How the last one ended.
        last: Box<TransferError>,
    },
    /// More than 65535 items.
    #[error("a mission holds at most 65535 items, this one has {0}")]
    TooLong(usize),
    /// A parameter operation got no PARAM_VALUE with its name.
    #[error(
        "no PARAM_VALUE for {name} after {attempts} {request}s {timeout:?} apart (does the \
         vehicle have this parameter?)"
    )]
    ParamNoAnswer {
        /// The parameter.
        name: String,
        /// PARAM_SET or PARAM_REQUEST_READ.
        request: &'static str,
        /// How many times it was sent.
        attempts: u32,
        /// The wait after each.
        timeout: Duration,
    },
    /// The vehicle kept another value than the one set.
    #[error("{name} was set to {requested}, but the vehicle holds {got}")]
    ParamNotSet {
        /// The parameter.
        name: String,
        /// The value sent.
        requested: f32,
        /// The value the vehicle reported.
        got: f32,
    },
    /// A parameter name MAVLink cannot carry (empty, over 16 bytes, not ASCII).
    #[error("{0:?} is not a parameter name (1 to 16 ASCII characters)")]
    BadParamName(String),
    /// A value that is not a finite number.
    #[error("{name}: {value} is not a value a parameter can take")]
    BadParamValue {
        /// The parameter.
        name: String,
        /// The value.
        value: f32,
    },
}

impl TransferError {
    /// Whether this looks like silence from the vehicle, the symptom of a wrong signing key.
    pub(crate) fn is_silence(&self) -> bool {
        if let TransferError::Exhausted { last, .. } = self {
            return last.is_silence();
        }
        matches!(
            self,
            TransferError::NoAnswer { .. }
                | TransferError::VehicleSilent { .. }
                | TransferError::ItemTimeout { .. }
        )
    }
}

/// Failures of the link layer around a transfer.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The endpoint string is malformed (bad input, exit status 2).
    #[error(transparent)]
    Endpoint(#[from] EndpointError),
    /// The signing key file is unusable (bad input).
    #[error(transparent)]
    Key(#[from] KeyError),
    /// The socket could not be opened or connected.
    #[error("cannot open {endpoint}: {source}")]
    Open {
        /// The endpoint.
        endpoint: Endpoint,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The serial port could not be opened (the message says what to do).
    #[error(transparent)]
    Serial(#[from] SerialError),
    /// No autopilot heartbeat within the timeout.
    #[error("{}", no_heartbeat_message(endpoint, *waited, *target_system, *signed, *other_heartbeats))]
    NoHeartbeat {
        /// The endpoint listened on.
        endpoint: Endpoint,
        /// How long we waited.
        waited: Duration,
        /// The system id asked for, if any.
        target_system: Option<u8>,
        /// Whether we sign (then a wrong key looks exactly like this).
        signed: bool,
        /// Heartbeats seen that did not qualify (other systems, ground stations).
        other_heartbeats: usize,
    },
    /// The peer closed the connection or the socket failed.
    #[error("the link to {endpoint} closed: {reason}")]
    Closed {
        /// The endpoint.
        endpoint: Endpoint,
        /// What happened.
        reason: String,
    },
    /// A message could not be sent.
    #[error("cannot send on {endpoint}: {reason}")]
    Send {
        /// The endpoint.
        endpoint: Endpoint,
        /// The error.
        reason: String,
    },
    /// The transfer failed.
    #[error("{error}{}", if *signed && error.is_silence() { " — signing is in use on this link: a missing or wrong signing key (--signing-key) looks exactly like this: check that the vehicle uses the same key" } else { "" })]
    Transfer {
        /// What failed.
        error: TransferError,
        /// Whether signing is in use (we sign, or the vehicle does).
        signed: bool,
    },
    /// An upload failed; `holds` says what the vehicle's mission is now (read back after the
    /// failure).
    #[error("{error}; {holds}")]
    UploadFailed {
        /// Why the upload failed.
        error: Box<LinkError>,
        /// What the vehicle holds now, in words.
        holds: String,
    },
    /// The mission read back differs from the one uploaded.
    #[error("verification failed: {0}")]
    Verify(Mismatch),
}

fn no_heartbeat_message(
    endpoint: &Endpoint,
    waited: Duration,
    target_system: Option<u8>,
    signed: bool,
    other: usize,
) -> String {
    let mut s = match target_system {
        Some(n) => format!(
            "no heartbeat from system {n} on {endpoint} within {:.1} s",
            waited.as_secs_f64()
        ),
        None => format!(
            "no autopilot heartbeat on {endpoint} within {:.1} s",
            waited.as_secs_f64()
        ),
    };
    if other > 0 {
        s.push_str(&format!(
            " ({other} heartbeats from other systems, from components that are not an autopilot \
             (gimbals, cameras: --target-component picks one) or from ground stations were ignored)"
        ));
    }
    if signed {
        s.push_str(
            "; with --signing-key, a wrong key looks exactly like this: check that the vehicle uses \
             the same key",
        );
    } else {
        s.push_str("; check the endpoint, that the vehicle is running, and --heartbeat-timeout");
    }
    if let Endpoint::Net(net) = endpoint {
        if net.transport == super::endpoint::Transport::UdpOut {
            s.push_str(
                "; over udpout: PX4 answers only the first address that writes to it, so a second \
                 client (another ground station, or an earlier run from another port) gets no \
                 heartbeat: listen where the vehicle sends instead, with udpin: (PX4 SITL instance \
                 N sends to udpin:127.0.0.1:14550+N), as QGroundControl does",
            );
        }
    }
    if let Endpoint::Serial(serial) = endpoint {
        s.push_str(&format!(
            "; on a serial line, check that the radio or autopilot port runs at {} baud \
             (ArduPilot: SERIALn_BAUD) and speaks MAVLink (SERIALn_PROTOCOL = 2)",
            serial.baud
        ));
    }
    s
}

impl LinkError {
    /// The transfer error inside, if this is one (also under [`LinkError::UploadFailed`]).
    pub fn transfer_error(&self) -> Option<&TransferError> {
        match self {
            LinkError::Transfer { error, .. } => Some(error),
            LinkError::UploadFailed { error, .. } => error.transfer_error(),
            _ => None,
        }
    }

    /// Whether the error is bad input (endpoint, key file) rather than a job that ran and failed.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, LinkError::Endpoint(_) | LinkError::Key(_))
            || matches!(self, LinkError::Serial(e) if e.is_bad_input())
            || matches!(
                self,
                LinkError::Transfer {
                    error: TransferError::Encode(_)
                        | TransferError::BadSequence { .. }
                        | TransferError::TooLong(_)
                        | TransferError::BadParamName(_)
                        | TransferError::BadParamValue { .. },
                    ..
                }
            )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_silent_udpout_suggests_udpin_for_px4() {
        let msg = |e: &str| {
            no_heartbeat_message(&e.parse().unwrap(), Duration::from_secs(10), None, false, 0)
        };
        let out = msg("udpout:127.0.0.1:18570");
        assert!(out.contains("PX4 answers only the first address"), "{out}");
        assert!(out.contains("udpin:127.0.0.1:14550+N"), "{out}");
        assert!(!msg("udpin:127.0.0.1:14550").contains("PX4 answers"));
        assert!(!msg("tcpout:127.0.0.1:5760").contains("PX4 answers"));
    }
}
