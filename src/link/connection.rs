//! The byte pipe under a [`super::Link`] and the simulated vehicle: the `mavlink` crate's TCP
//! connection, our UDP one ([`super::udp`], a datagram at a time) or our serial one
//! ([`super::serial`]), opened from an [`Endpoint`] with our
//! protocol settings (MAVLink 2 out, v1 accepted in only unsigned, signing both ways).

use std::time::Duration;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::{MessageReadError, MessageWriteError};
use mavlink::{AsyncConnection, AsyncMavConnection, MAVLinkMessageRaw, MavHeader};

use super::endpoint::{Endpoint, NetEndpoint, Transport};
use super::error::LinkError;
use super::serial::SerialConnection;
use super::signing::SigningKey;
use super::udp::UdpConnection;

/// An open MAVLink connection.
pub(crate) enum Connection {
    /// TCP, by the `mavlink` crate.
    Tcp(AsyncConnection<MavMessage>),
    /// UDP.
    Udp(UdpConnection),
    /// A serial port.
    Serial(SerialConnection),
}

impl Connection {
    /// A `mavlink` TCP connection with our protocol settings.
    pub(crate) fn tcp(mut conn: AsyncConnection<MavMessage>, signing: Option<&SigningKey>) -> Self {
        conn.set_protocol_version(mavlink::MavlinkVersion::V2);
        conn.set_allow_recv_any_version(signing.is_none());
        conn.setup_signing(signing.map(|k| k.config(0)));
        Connection::Tcp(conn)
    }

    /// The next frame (see [`AsyncMavConnection::recv_raw`]).
    pub(crate) async fn recv_raw(&self) -> Result<MAVLinkMessageRaw, MessageReadError> {
        match self {
            Connection::Tcp(c) => c.recv_raw().await,
            Connection::Udp(c) => c.recv_raw().await,
            Connection::Serial(c) => c.recv_raw().await,
        }
    }

    /// Sends one message.
    pub(crate) async fn send(
        &self,
        header: &MavHeader,
        msg: &MavMessage,
    ) -> Result<usize, MessageWriteError> {
        match self {
            Connection::Tcp(c) => c.send(header, msg).await,
            Connection::Udp(c) => c.send(header, msg).await,
            Connection::Serial(c) => c.send(header, msg).await,
        }
    }
}

/// The first address of a network endpoint's host.
pub(crate) async fn resolve(net: &NetEndpoint) -> std::io::Result<std::net::SocketAddr> {
    tokio::net::lookup_host(net.host_port())
        .await?
        .next()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "the host has no address"))
}

/// Opens a connection for an endpoint, with our protocol settings. `signing` applies to both
/// directions.
pub(crate) async fn open_connection(
    endpoint: &Endpoint,
    signing: Option<&SigningKey>,
    connect_timeout: Duration,
) -> Result<Connection, LinkError> {
    let net = match endpoint {
        Endpoint::Net(net) => net,
        Endpoint::Serial(serial) => {
            return Ok(Connection::Serial(SerialConnection::open(serial, signing)?));
        }
    };
    let open_err = |source: std::io::Error| LinkError::Open {
        endpoint: endpoint.clone(),
        source,
    };
    match net.transport {
        Transport::UdpIn => {
            let socket = std::net::UdpSocket::bind(net.host_port()).map_err(open_err)?;
            return Ok(Connection::Udp(
                UdpConnection::listen(socket, signing).map_err(open_err)?,
            ));
        }
        Transport::UdpOut => {
            let peer = resolve(net).await.map_err(open_err)?;
            return Ok(Connection::Udp(
                UdpConnection::to(peer, signing).map_err(open_err)?,
            ));
        }
        Transport::TcpOut | Transport::TcpIn => {}
    }
    // A TCP connect (or a tcpin waiting for its client) can hang: bound it.
    let address = net.to_string();
    let open = mavlink::connect_async::<MavMessage>(&address);
    let conn = match tokio::time::timeout(connect_timeout, open).await {
        Ok(r) => r,
        Err(_) => Err(std::io::Error::new(
            std::io::ErrorKind::TimedOut,
            format!(
                "no TCP connection within {:.1} s",
                connect_timeout.as_secs_f64()
            ),
        )),
    }
    .map_err(open_err)?;
    Ok(Connection::tcp(conn, signing))
}
