//! MAVLink endpoint strings in the grammar rust-mavlink and MAVProxy share: `udpin:HOST:PORT`,
//! `udpout:HOST:PORT`, `tcpout:HOST:PORT`, `tcpin:HOST:PORT` and `serial:PATH:BAUD` (the serial
//! grammar is [`super::serial_endpoint`]'s).
//!
//! Parsing is pure; resolving the host and opening sockets and ports happens in the driver.

use std::fmt;
use std::str::FromStr;

pub use super::serial_endpoint::{FlowControl, SerialEndpoint, SerialEndpointError};

/// How a network link reaches its peer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transport {
    /// Bind HOST:PORT and answer whoever sends to it (the peer is learnt from the first packet).
    UdpIn,
    /// Send to HOST:PORT from an ephemeral port.
    UdpOut,
    /// Connect to a TCP server at HOST:PORT (ArduPilot SITL listens on 5760 and 5762).
    TcpOut,
    /// Listen on HOST:PORT for one TCP client at a time.
    TcpIn,
}

impl Transport {
    /// The scheme as written in an endpoint string.
    fn scheme(self) -> &'static str {
        match self {
            Transport::UdpIn => "udpin",
            Transport::UdpOut => "udpout",
            Transport::TcpOut => "tcpout",
            Transport::TcpIn => "tcpin",
        }
    }

    /// Whether this side binds a local address (and so may use port 0 for "any free port").
    fn binds(self) -> bool {
        matches!(self, Transport::UdpIn | Transport::TcpIn)
    }
}

/// A parsed endpoint: a network address or a serial port.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Endpoint {
    /// UDP or TCP.
    Net(NetEndpoint),
    /// A serial port (a telemetry radio, a flight controller's USB port).
    Serial(SerialEndpoint),
}

/// A network endpoint: a transport, a host (name or IP address) and a port.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct NetEndpoint {
    /// The transport.
    pub(crate) transport: Transport,
    /// Host name or IP address; IPv6 addresses are kept without their brackets.
    pub host: String,
    /// UDP or TCP port; 0 only for the binding transports (the OS picks a free port).
    pub(crate) port: u16,
}

/// Why an endpoint string was refused. Every message repeats the grammar.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EndpointError {
    /// No `scheme:` prefix.
    #[error("endpoint `{0}` has no scheme; {GRAMMAR}")]
    MissingScheme(String),
    /// A scheme we do not speak (file, udpbcast are not supported for missions).
    #[error("endpoint `{input}`: unknown scheme `{scheme}`; {GRAMMAR}")]
    UnknownScheme {
        /// The whole string.
        input: String,
        /// The scheme found.
        scheme: String,
    },
    /// `HOST:PORT` lacks the `:PORT`.
    #[error("endpoint `{0}` has no port; {GRAMMAR}")]
    MissingPort(String),
    /// The host part is empty.
    #[error("endpoint `{0}` has an empty host; {GRAMMAR}")]
    EmptyHost(String),
    /// The port is not a number in 0..=65535.
    #[error("endpoint `{input}`: port `{port}` is not a number from 1 to 65535")]
    BadPort {
        /// The whole string.
        input: String,
        /// The port text.
        port: String,
    },
    /// Port 0 on a transport that sends to its peer.
    #[error("endpoint `{0}`: port 0 only makes sense for udpin/tcpin (any free port)")]
    ZeroPort(String),
    /// A malformed `serial:` endpoint.
    #[error(transparent)]
    Serial(#[from] SerialEndpointError),
    /// A host that is neither a host name, an IPv4 address nor a bracketed IPv6 address.
    #[error("endpoint `{input}`: host `{host}` {why}; {GRAMMAR}")]
    BadHost {
        /// The whole string.
        input: String,
        /// The host text.
        host: String,
        /// What is wrong with it.
        why: &'static str,
    },
}

const GRAMMAR: &str =
    "expected udpin:HOST:PORT, udpout:HOST:PORT, tcpout:HOST:PORT, tcpin:HOST:PORT or \
     serial:PATH:BAUD (e.g. udpin:0.0.0.0:14550, tcpout:127.0.0.1:5760, serial:/dev/ttyUSB0:57600)";

impl Endpoint {
    /// Builds a network endpoint; see [`FromStr`] for the string form.
    pub fn new(transport: Transport, host: impl Into<String>, port: u16) -> Endpoint {
        Endpoint::Net(NetEndpoint {
            transport,
            host: host.into(),
            port,
        })
    }

    /// The network transport, `None` for a serial port.
    pub fn transport(&self) -> Option<Transport> {
        match self {
            Endpoint::Net(n) => Some(n.transport),
            Endpoint::Serial(_) => None,
        }
    }
}

impl NetEndpoint {
    /// `HOST:PORT` with brackets around IPv6 addresses, as socket APIs expect.
    pub fn host_port(&self) -> String {
        if self.host.contains(':') {
            format!("[{}]:{}", self.host, self.port)
        } else {
            format!("{}:{}", self.host, self.port)
        }
    }
}

impl fmt::Display for NetEndpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.transport.scheme(), self.host_port())
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Endpoint::Net(n) => n.fmt(f),
            Endpoint::Serial(s) => s.fmt(f),
        }
    }
}

/// The user's text as an error quotes it: cut to 120 characters, control characters escaped.
fn quoted(text: &str) -> String {
    crate::escape::quote_input(text, 120)
}

/// Longest host name (RFC 1035: 253 characters written out).
const MAX_HOST_CHARS: usize = 253;

/// Splits `HOST:PORT` (the part after the scheme) into a host, brackets taken off an IPv6
/// address, and the port text; refuses an unclosed bracket, a bare IPv6 address, an empty host
/// and characters no host name or address has.
fn split_host_port<'a>(input: &str, rest: &'a str) -> Result<(&'a str, &'a str), EndpointError> {
    let bad = |host: &str, why| EndpointError::BadHost {
        input: quoted(input),
        host: quoted(host),
        why,
    };
    if let Some(bracketed) = rest.strip_prefix('[') {
        let Some((host, after)) = bracketed.split_once(']') else {
            return Err(bad(rest, "opens `[` and never closes it"));
        };
        let Some(port_text) = after.strip_prefix(':') else {
            return Err(EndpointError::MissingPort(quoted(input)));
        };
        if host.is_empty() {
            return Err(EndpointError::EmptyHost(quoted(input)));
        }
        if host.parse::<std::net::Ipv6Addr>().is_err() {
            return Err(bad(host, "in brackets is not an IPv6 address"));
        }
        return Ok((host, port_text));
    }
    let Some((host, port_text)) = rest.rsplit_once(':') else {
        return Err(EndpointError::MissingPort(quoted(input)));
    };
    if host.is_empty() {
        return Err(EndpointError::EmptyHost(quoted(input)));
    }
    if host.contains(':') {
        return Err(bad(
            host,
            "holds `:`: write an IPv6 address in brackets, e.g. [::1]:14550",
        ));
    }
    if host.chars().count() > MAX_HOST_CHARS {
        return Err(bad(host, "is longer than 253 characters"));
    }
    if !host
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'))
    {
        return Err(bad(
            host,
            "holds characters no host name or address has (letters, digits, `.`, `-`, `_`)",
        ));
    }
    Ok((host, port_text))
}

impl FromStr for Endpoint {
    type Err = EndpointError;

    fn from_str(input: &str) -> Result<Self, Self::Err> {
        let s = input.trim();
        let Some((scheme, rest)) = s.split_once(':') else {
            return Err(EndpointError::MissingScheme(quoted(input)));
        };
        let transport = match scheme.to_ascii_lowercase().as_str() {
            "serial" => return Ok(Endpoint::Serial(SerialEndpoint::parse(input, rest)?)),
            "udpin" => Transport::UdpIn,
            "udpout" | "udp" => Transport::UdpOut,
            "tcpout" | "tcp" => Transport::TcpOut,
            "tcpin" => Transport::TcpIn,
            _ => {
                return Err(EndpointError::UnknownScheme {
                    input: quoted(input),
                    scheme: quoted(scheme),
                })
            }
        };
        let (host, port_text) = split_host_port(input, rest)?;
        let port: u16 = port_text.parse().map_err(|_| EndpointError::BadPort {
            input: quoted(input),
            port: quoted(port_text),
        })?;
        if port == 0 && !transport.binds() {
            return Err(EndpointError::ZeroPort(quoted(input)));
        }
        Ok(Endpoint::new(transport, host, port))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_usual_endpoints() {
        let net = |s: &str| match s.parse::<Endpoint>().unwrap() {
            Endpoint::Net(n) => n,
            other => panic!("{s}: {other:?}"),
        };
        let e: Endpoint = "udpin:0.0.0.0:14550".parse().unwrap();
        assert_eq!(e, Endpoint::new(Transport::UdpIn, "0.0.0.0", 14550));
        let e: Endpoint = "tcpout:127.0.0.1:5760".parse().unwrap();
        assert_eq!(e.transport(), Some(Transport::TcpOut));
        assert_eq!(e.to_string(), "tcpout:127.0.0.1:5760");
        assert_eq!(net("udpout:localhost:14550").host, "localhost");
        let e = net("udpin:[::1]:0");
        assert_eq!(e.host, "::1");
        assert_eq!(e.to_string(), "udpin:[::1]:0");
        let e: Endpoint = "SERIAL:/dev/ttyUSB0:57600:rtscts".parse().unwrap();
        assert_eq!(e.transport(), None);
        assert_eq!(e.to_string(), "serial:/dev/ttyUSB0:57600:rtscts");
    }

    #[test]
    fn refuses_malformed_strings_with_the_grammar() {
        for (s, what) in [
            ("127.0.0.1", "no scheme"),
            ("serial:/dev/ttyACM0:57601", "not a standard rate"),
            ("udpin::14550", "empty host"),
            ("udpin:14550", "no port"),
            ("udpout:", "no port"),
            ("tcpout:host:99999", "port"),
            ("tcpout:host:abc", "port"),
            ("udpout:127.0.0.1:0", "port 0"),
            ("udpout:[::1", "never closes"),
            ("udpout:[::1:14550", "never closes"),
            ("udpout:[]:14550", "empty host"),
            ("udpout:[::1]", "no port"),
            ("udpout:[::1]14550", "no port"),
            ("udpout:[nonsense]:14550", "not an IPv6 address"),
            ("udpout:::1:14550", "holds `:`"),
            ("udpout:a b:14550", "characters no host name"),
            ("udpout::14550", "empty host"),
            ("udpout:host:65536", "port `65536`"),
            ("udpout:host:-1", "port `-1`"),
            ("udpout:host:", "port ``"),
            ("tcpout:host:0", "port 0"),
            ("ftp:host:21", "unknown scheme `ftp`"),
        ] {
            let err = s.parse::<Endpoint>().unwrap_err().to_string();
            assert!(err.contains(what), "{s}: {err}");
        }
        // The input is quoted in the message, escaped.
        let err = "udpout:[::1".parse::<Endpoint>().unwrap_err().to_string();
        assert!(
            err.starts_with("endpoint `udpout:[::1`: host `[::1` "),
            "{err}"
        );
        let err = "udpout:\u{1b}[31m:1"
            .parse::<Endpoint>()
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`udpout:\\u{1b}[31m:1`") && !err.contains('\u{1b}'),
            "{err}"
        );
        let long = format!("udpout:{}:14550", "a".repeat(254));
        let err = long.parse::<Endpoint>().unwrap_err().to_string();
        assert!(err.contains("longer than 253"), "{err}");
        let ok = format!("udpout:{}:14550", "a".repeat(253));
        assert!(ok.parse::<Endpoint>().is_ok());
        let err = "bogus".parse::<Endpoint>().unwrap_err().to_string();
        assert!(err.contains("udpin:HOST:PORT"), "{err}");
    }
}
