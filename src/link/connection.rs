//! The byte pipe under a [`super::Link`] and the simulated vehicle: the `mavlink` crate's UDP or
//! TCP connection, or our serial one ([`super::serial`]), opened from an [`Endpoint`] with our
//! protocol settings (MAVLink 2 out, v1 accepted in only unsigned, signing both ways).

use std::time::Duration;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::{MessageReadError, MessageWriteError};
use mavlink::{AsyncConnection, AsyncMavConnection, MAVLinkMessageRaw, MavHeader};

use super::endpoint::{Endpoint, Transport};
use super::error::LinkError;
use super::serial::SerialConnection;
use super::signing::SigningKey;

/// An open MAVLink connection.
pub(crate) enum Connection {
    /// UDP or TCP, by the `mavlink` crate.
    Net(AsyncConnection<MavMessage>),
    /// A serial port.
    Serial(SerialConnection),
}

impl Connection {
    /// A `mavlink` network connection with our protocol settings.
    pub(crate) fn net(mut conn: AsyncConnection<MavMessage>, signing: Option<&SigningKey>) -> Self {
        conn.set_protocol_version(mavlink::MavlinkVersion::V2);
        conn.set_allow_recv_any_version(signing.is_none());
        conn.setup_signing(signing.map(|k| k.config(0)));
        Connection::Net(conn)
    }

    /// The next frame (see [`AsyncMavConnection::recv_raw`]).
    pub(crate) async fn recv_raw(&self) -> Result<MAVLinkMessageRaw, MessageReadError> {
        match self {
            Connection::Net(c) => c.recv_raw().await,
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
            Connection::Net(c) => c.send(header, msg).await,
            Connection::Serial(c) => c.send(header, msg).await,
        }
    }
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
    let address = net.to_string();
    let open = mavlink::connect_async::<MavMessage>(&address);
    let result = match net.transport {
        // A TCP connect (or a tcpin waiting for its client) can hang: bound it.
        Transport::TcpOut | Transport::TcpIn => {
            match tokio::time::timeout(connect_timeout, open).await {
                Ok(r) => r,
                Err(_) => Err(std::io::Error::new(
                    std::io::ErrorKind::TimedOut,
                    format!(
                        "no TCP connection within {:.1} s",
                        connect_timeout.as_secs_f64()
                    ),
                )),
            }
        }
        Transport::UdpIn | Transport::UdpOut => open.await,
    };
    let conn = result.map_err(|source| LinkError::Open {
        endpoint: endpoint.clone(),
        source,
    })?;
    Ok(Connection::net(conn, signing))
}
