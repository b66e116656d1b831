//! MAVLink endpoint strings in the grammar rust-mavlink and MAVProxy share: `udpin:HOST:PORT`,
//! `udpout:HOST:PORT`, `tcpout:HOST:PORT` and `tcpin:HOST:PORT`.
//!
//! Parsing is pure; resolving the host and opening sockets happens in the driver.

use std::fmt;
use std::str::FromStr;

/// How a link reaches its peer.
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
    pub fn scheme(self) -> &'static str {
        match self {
            Transport::UdpIn => "udpin",
            Transport::UdpOut => "udpout",
            Transport::TcpOut => "tcpout",
            Transport::TcpIn => "tcpin",
        }
    }

    /// Whether this side binds a local address (and so may use port 0 for "any free port").
    pub fn binds(self) -> bool {
        matches!(self, Transport::UdpIn | Transport::TcpIn)
    }
}

/// A parsed endpoint: a transport, a host (name or IP address) and a port.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Endpoint {
    /// The transport.
    pub transport: Transport,
    /// Host name or IP address; IPv6 addresses are kept without their brackets.
    pub host: String,
    /// UDP or TCP port; 0 only for the binding transports (the OS picks a free port).
    pub port: u16,
}

/// Why an endpoint string was refused. Every message repeats the grammar.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EndpointError {
    /// No `scheme:` prefix.
    #[error("endpoint `{0}` has no scheme; {GRAMMAR}")]
    MissingScheme(String),
    /// A scheme we do not speak (serial, file, udpbcast are not supported for missions).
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
}

const GRAMMAR: &str =
    "expected udpin:HOST:PORT, udpout:HOST:PORT, tcpout:HOST:PORT or tcpin:HOST:PORT \
                       (e.g. udpin:0.0.0.0:14550, tcpout:127.0.0.1:5760)";

impl Endpoint {
    /// Builds an endpoint; see [`FromStr`] for the string form.
    pub fn new(transport: Transport, host: impl Into<String>, port: u16) -> Endpoint {
        Endpoint {
            transport,
            host: host.into(),
            port,
        }
    }

    /// `HOST:PORT` with brackets around IPv6 addresses, as socket APIs expect.
    pub fn host_port(&self) -> String {
        if self.host.contains(':') {
            format!("[{}]:{}", self.host, self.port)
        } else {
            format!("{}:{}", self.host, self.port)
        }
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.transport.scheme(), self.host_port())
    }
}

impl FromStr for Endpoint {
    type Err = EndpointError;

    fn from_str(input: &str) -> Result<Self, Self::Err> {
        let s = input.trim();
        let Some((scheme, rest)) = s.split_once(':') else {
            return Err(EndpointError::MissingScheme(input.to_string()));
        };
        let transport = match scheme.to_ascii_lowercase().as_str() {
            "udpin" => Transport::UdpIn,
            "udpout" | "udp" => Transport::UdpOut,
            "tcpout" | "tcp" => Transport::TcpOut,
            "tcpin" => Transport::TcpIn,
            _ => {
                return Err(EndpointError::UnknownScheme {
                    input: input.to_string(),
                    scheme: scheme.to_string(),
                })
            }
        };
        let Some((host, port_text)) = rest.rsplit_once(':') else {
            return Err(EndpointError::MissingPort(input.to_string()));
        };
        // `[::1]:14550` → `::1`; a bare IPv6 address without brackets is ambiguous and refused
        // by the port check below unless its last group happens to be a port.
        let host = host
            .strip_prefix('[')
            .and_then(|h| h.strip_suffix(']'))
            .unwrap_or(host);
        if host.is_empty() {
            return Err(EndpointError::EmptyHost(input.to_string()));
        }
        let port: u16 = port_text.parse().map_err(|_| EndpointError::BadPort {
            input: input.to_string(),
            port: port_text.to_string(),
        })?;
        if port == 0 && !transport.binds() {
            return Err(EndpointError::ZeroPort(input.to_string()));
        }
        Ok(Endpoint::new(transport, host, port))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_usual_endpoints() {
        let e: Endpoint = "udpin:0.0.0.0:14550".parse().unwrap();
        assert_eq!(e, Endpoint::new(Transport::UdpIn, "0.0.0.0", 14550));
        let e: Endpoint = "tcpout:127.0.0.1:5760".parse().unwrap();
        assert_eq!(e.transport, Transport::TcpOut);
        assert_eq!(e.to_string(), "tcpout:127.0.0.1:5760");
        let e: Endpoint = "udpout:localhost:14550".parse().unwrap();
        assert_eq!(e.host, "localhost");
        let e: Endpoint = "udpin:[::1]:0".parse().unwrap();
        assert_eq!(e.host, "::1");
        assert_eq!(e.to_string(), "udpin:[::1]:0");
    }

    #[test]
    fn refuses_malformed_strings_with_the_grammar() {
        for (s, what) in [
            ("127.0.0.1", "no scheme"),
            ("serial:/dev/ttyACM0:57600", "unknown scheme"),
            ("udpin::14550", "empty host"),
            ("udpin:14550", "no port"),
            ("udpout:", "no port"),
            ("tcpout:host:99999", "port"),
            ("tcpout:host:abc", "port"),
            ("udpout:127.0.0.1:0", "port 0"),
        ] {
            let err = s.parse::<Endpoint>().unwrap_err().to_string();
            assert!(err.contains(what), "{s}: {err}");
        }
        let err = "bogus".parse::<Endpoint>().unwrap_err().to_string();
        assert!(err.contains("udpin:HOST:PORT"), "{err}");
    }
}
