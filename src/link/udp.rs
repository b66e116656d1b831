//! Our UDP connection (in place of the `mavlink` crate's, which feeds datagrams into one byte
//! stream): each datagram is decoded on its own ([`super::framing`]), so junk in one never holds
//! back the frames of the next.
//!
//! `udpin` binds and answers the address that sent the last MAVLink frame (as the crate and
//! MAVProxy do, who also follow junk); `udpout`
//! sends to its peer from an ephemeral port and takes datagrams from anyone.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::Mutex as StdMutex;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::{MessageReadError, MessageWriteError};
use mavlink::{MAVLinkMessageRaw, MavHeader};
use tokio::net::UdpSocket;
use tokio::sync::Mutex;

use super::framing::Framer;
use super::signing::SigningKey;

/// The largest UDP payload (IPv4: 65 535 − 8 − 20).
const MAX_DATAGRAM: usize = 65_507;

/// A MAVLink connection over one UDP socket.
pub(crate) struct UdpConnection {
    socket: UdpSocket,
    /// Where we send: fixed for udpout, the last sender for udpin (`None` until one is heard).
    peer: StdMutex<Option<SocketAddr>>,
    /// Whether the peer is learnt from what arrives (udpin).
    learns_peer: bool,
    /// Frames of the last datagram not yet handed out, and the receive buffer.
    inbox: Mutex<(VecDeque<MAVLinkMessageRaw>, Vec<u8>)>,
    framer: Framer,
}

impl UdpConnection {
    /// Listens on a bound socket (udpin): replies go to whoever sent last.
    pub(crate) fn listen(
        socket: std::net::UdpSocket,
        signing: Option<&SigningKey>,
    ) -> std::io::Result<UdpConnection> {
        UdpConnection::new(socket, None, signing)
    }

    /// Sends to `peer` from an ephemeral port of the same address family (udpout).
    pub(crate) fn to(
        peer: SocketAddr,
        signing: Option<&SigningKey>,
    ) -> std::io::Result<UdpConnection> {
        let any: SocketAddr = if peer.is_ipv6() {
            "[::]:0".parse().expect("an address")
        } else {
            "0.0.0.0:0".parse().expect("an address")
        };
        UdpConnection::new(std::net::UdpSocket::bind(any)?, Some(peer), signing)
    }

    fn new(
        socket: std::net::UdpSocket,
        peer: Option<SocketAddr>,
        signing: Option<&SigningKey>,
    ) -> std::io::Result<UdpConnection> {
        socket.set_nonblocking(true)?;
        Ok(UdpConnection {
            socket: UdpSocket::from_std(socket)?,
            learns_peer: peer.is_none(),
            peer: StdMutex::new(peer),
            inbox: Mutex::new((VecDeque::new(), vec![0; MAX_DATAGRAM])),
            framer: Framer::new(signing),
        })
    }

    /// The bound local address.
    pub(crate) fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The next acceptable frame; datagrams without one are skipped whole.
    pub(crate) async fn recv_raw(&self) -> Result<MAVLinkMessageRaw, MessageReadError> {
        let mut inbox = self.inbox.lock().await;
        let (queue, buf) = &mut *inbox;
        loop {
            if let Some(frame) = queue.pop_front() {
                return Ok(frame);
            }
            let (n, from) = self.socket.recv_from(buf).await?;
            let (frames, valid) = self.framer.frames(&buf[..n]);
            // Any MAVLink sender is answered (a wrongly signed one too, so that it hears our
            // signed traffic and its user learns the key is wrong); junk is not.
            if self.learns_peer && valid {
                if let Ok(mut peer) = self.peer.lock() {
                    *peer = Some(from);
                }
            }
            queue.extend(frames);
        }
    }

    /// Sends one message in one datagram; nothing (0 bytes) while a udpin has heard no one.
    pub(crate) async fn send(
        &self,
        header: &MavHeader,
        msg: &MavMessage,
    ) -> Result<usize, MessageWriteError> {
        let Some(peer) = self.peer.lock().ok().and_then(|p| *p) else {
            return Ok(0);
        };
        let bytes = self.framer.encode(header, msg)?;
        Ok(self.socket.send_to(&bytes, peer).await?)
    }
}
