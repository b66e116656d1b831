//! The serial endpoint grammar, `serial:PATH:BAUD[:rtscts]` (MAVProxy's and rust-mavlink's
//! `serial:PORT:BAUD`, with hardware flow control as an option), and the rule of which baud
//! rates a ground station accepts.
//!
//! Parsing is pure; opening the port happens in [`super::serial`].

use std::fmt;

/// Whether the port uses hardware flow control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FlowControl {
    /// No flow control (a SiK radio as shipped, a flight controller's USB port).
    #[default]
    None,
    /// RTS/CTS, for radios and UARTs with those lines wired (ArduPilot's BRD_SERn_RTSCTS).
    RtsCts,
}

/// A serial port, its baud rate and its flow control.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct SerialEndpoint {
    /// The device path, e.g. `/dev/ttyUSB0` or `/dev/serial/by-id/usb-...` (may hold `:`).
    pub(crate) path: String,
    /// Bits per second, one of `STANDARD_BAUDS`.
    pub baud: u32,
    /// Hardware flow control.
    pub flow_control: FlowControl,
}

/// The option word that turns RTS/CTS on (MAVProxy's `--rtscts`).
const RTSCTS: &str = "rtscts";

/// The rates ArduPilot's SERIALn_BAUD offers (and PX4's, and every USB serial adapter's), in
/// bits per second. Anything else is almost always a typo (`5760`, `115000`) that would open the
/// port at a rate no autopilot talks at and then just time out.
const STANDARD_BAUDS: [u32; 16] = [
    1200, 2400, 4800, 9600, 19200, 38400, 57600, 111100, 115200, 230400, 256000, 460800, 500000,
    921600, 1500000, 2000000,
];

/// Longest device path accepted (Linux's PATH_MAX).
const MAX_PATH_BYTES: usize = 4096;

/// Why a serial endpoint was refused. Every message repeats the grammar.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SerialEndpointError {
    /// No `:BAUD` after the path.
    #[error("endpoint `{0}` has no baud rate; {GRAMMAR}")]
    MissingBaud(String),
    /// The path is empty.
    #[error("endpoint `{0}` has no device path; {GRAMMAR}")]
    EmptyPath(String),
    /// A relative path, a path with control characters or one longer than PATH_MAX.
    #[error("endpoint `{input}`: device path `{path}` {why}; {GRAMMAR}")]
    BadPath {
        /// The whole string.
        input: String,
        /// The path text.
        path: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// A word after the baud rate other than `rtscts`.
    #[error("endpoint `{input}`: unknown option `{option}` (the only one is rtscts, for RTS/CTS flow control); {GRAMMAR}")]
    UnknownOption {
        /// The whole string.
        input: String,
        /// The option text.
        option: String,
    },
    /// The baud rate is not a number, or not a standard rate.
    #[error(
        "endpoint `{input}`: baud `{baud}` is not a standard rate; use one of {} (a SiK \
         telemetry radio: 57600; a flight controller's USB port: 115200)",
        standard_bauds()
    )]
    BadBaud {
        /// The whole string.
        input: String,
        /// The baud text.
        baud: String,
    },
}

const GRAMMAR: &str = "expected serial:PATH:BAUD or serial:PATH:BAUD:rtscts \
                       (e.g. serial:/dev/ttyUSB0:57600)";

fn standard_bauds() -> String {
    STANDARD_BAUDS
        .iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The user's text as an error quotes it: cut to 120 characters, control characters escaped.
fn quoted(text: &str) -> String {
    crate::escape::quote_input(text, 120)
}

/// The baud rate rule: a number that is one of [`STANDARD_BAUDS`].
fn parse_baud(input: &str, text: &str) -> Result<u32, SerialEndpointError> {
    text.parse::<u32>()
        .ok()
        .filter(|b| STANDARD_BAUDS.contains(b))
        .ok_or_else(|| SerialEndpointError::BadBaud {
            input: quoted(input),
            baud: quoted(text),
        })
}

/// The device path rule: absolute, at most PATH_MAX bytes, no control characters (a NUL would
/// cut the path short at the system call).
fn check_path(input: &str, path: &str) -> Result<(), SerialEndpointError> {
    let bad = |why| SerialEndpointError::BadPath {
        input: quoted(input),
        path: quoted(path),
        why,
    };
    if path.is_empty() {
        return Err(SerialEndpointError::EmptyPath(quoted(input)));
    }
    if path.chars().any(char::is_control) {
        return Err(bad("holds control characters"));
    }
    if path.len() > MAX_PATH_BYTES {
        return Err(bad("is longer than 4096 bytes"));
    }
    if !path.starts_with('/') {
        return Err(bad(
            "is not absolute: write the whole path, e.g. /dev/ttyUSB0",
        ));
    }
    Ok(())
}

impl SerialEndpoint {
    /// Parses what follows `serial:` in `input` (the whole string, quoted in errors). The path
    /// may hold `:` (`/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0-port0`), so the baud and
    /// the option are taken from the right.
    pub(crate) fn parse(input: &str, rest: &str) -> Result<SerialEndpoint, SerialEndpointError> {
        let (rest, flow_control) = match rest.rsplit_once(':') {
            Some((before, option)) if option.eq_ignore_ascii_case(RTSCTS) => {
                (before, FlowControl::RtsCts)
            }
            _ => (rest, FlowControl::None),
        };
        let Some((path, baud_text)) = rest.rsplit_once(':') else {
            return Err(if rest.starts_with('/') {
                SerialEndpointError::MissingBaud(quoted(input))
            } else {
                SerialEndpointError::EmptyPath(quoted(input))
            });
        };
        let is_number = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
        if !is_number(baud_text) && path.rsplit_once(':').is_some_and(|(_, b)| is_number(b)) {
            return Err(SerialEndpointError::UnknownOption {
                input: quoted(input),
                option: quoted(baud_text),
            });
        }
        check_path(input, path)?;
        let baud = parse_baud(input, baud_text)?;
        Ok(SerialEndpoint {
            path: path.to_string(),
            baud,
            flow_control,
        })
    }
}

impl fmt::Display for SerialEndpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "serial:{}:{}", self.path, self.baud)?;
        if self.flow_control == FlowControl::RtsCts {
            write!(f, ":{RTSCTS}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<SerialEndpoint, SerialEndpointError> {
        let rest = s.strip_prefix("serial:").unwrap();
        SerialEndpoint::parse(s, rest)
    }

    #[test]
    fn parses_ports_bauds_and_flow_control() {
        let e = parse("serial:/dev/ttyUSB0:57600").unwrap();
        assert_eq!(e.path, "/dev/ttyUSB0");
        assert_eq!(e.baud, 57600);
        assert_eq!(e.flow_control, FlowControl::None);
        assert_eq!(e.to_string(), "serial:/dev/ttyUSB0:57600");
        let e = parse("serial:/dev/ttyAMA0:921600:rtscts").unwrap();
        assert_eq!(e.flow_control, FlowControl::RtsCts);
        assert_eq!(e.to_string(), "serial:/dev/ttyAMA0:921600:rtscts");
        let by_path = "/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0-port0";
        let e = parse(&format!("serial:{by_path}:115200")).unwrap();
        assert_eq!(e.path, by_path);
        assert_eq!(e.baud, 115200);
    }

    #[test]
    fn the_baud_rule_takes_standard_rates_only() {
        for baud in STANDARD_BAUDS {
            assert!(
                parse(&format!("serial:/dev/ttyUSB0:{baud}")).is_ok(),
                "{baud}"
            );
        }
        // Just off a standard rate either way, a typo, zero, overflow and words are refused.
        for bad in [
            "57599",
            "57601",
            "5760",
            "0",
            "4294967296",
            "fast",
            "",
            "-57600",
        ] {
            let err = parse(&format!("serial:/dev/ttyUSB0:{bad}"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(&format!("baud `{bad}` is not a standard rate"))
                    && err.contains("57600, 111100, 115200"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn the_path_rule_refuses_what_no_device_is() {
        for (s, what) in [
            ("serial:", "no device path"),
            ("serial:57600", "no device path"),
            ("serial:/dev/ttyUSB0", "no baud rate"),
            ("serial::57600", "no device path"),
            ("serial:ttyUSB0:57600", "is not absolute"),
            ("serial:/dev/tty\u{0}USB0:57600", "control characters"),
            (
                "serial:/dev/ttyUSB0:57600:xonxoff",
                "unknown option `xonxoff`",
            ),
        ] {
            let err = parse(s).unwrap_err().to_string();
            assert!(err.contains(what), "{s}: {err}");
            assert!(!err.contains('\u{0}'), "{err}");
        }
        let at = format!("serial:/{}:57600", "d".repeat(MAX_PATH_BYTES - 1));
        assert!(parse(&at).is_ok());
        let over = format!("serial:/{}:57600", "d".repeat(MAX_PATH_BYTES));
        let err = parse(&over).unwrap_err().to_string();
        assert!(err.contains("longer than 4096"), "{err}");
    }
}
