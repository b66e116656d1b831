//! Our UDP connection (in place of the `mavlink` crate's, which feeds datagrams into one byte
//! stream): each datagram is decoded on its own ([`super::framing`]), so junk in one never holds
//! back the frames of the next.
//!
//! `udpin` binds and keeps one reply address per system/component heard ([`super::udp_routes`]):
//! each message goes to the address of the system/component it targets, broadcasts to all (the
//! crate and MAVProxy answer whoever sent last, so two autopilots or a camera on one port got
//! each other's messages). `udpout` sends to its peer from an ephemeral port and takes
//! datagrams from anyone.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::Mutex as StdMutex;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::{MessageReadError, MessageWriteError};
use mavlink::{MAVLinkMessageRaw, MavHeader, Message};
use tokio::net::UdpSocket;
use tokio::sync::Mutex;

use super::framing::Framer;
use super::signing::SigningKey;
use super::udp_routes::Routes;

/// The largest UDP payload (IPv4: 65 535 − 8 − 20).
const MAX_DATAGRAM: usize = 65_507;

/// Where a connection sends.
enum Peer {
    /// Always there (udpout).
    Fixed(SocketAddr),
    /// Where each target was heard (udpin; nowhere until someone is).
    Learnt(StdMutex<Routes>),
}

/// A MAVLink connection over one UDP socket.
pub(crate) struct UdpConnection {
    socket: UdpSocket,
    peer: Peer,
    /// Frames of the last datagram not yet handed out, and the receive buffer.
    inbox: Mutex<(VecDeque<MAVLinkMessageRaw>, Vec<u8>)>,
    framer: Framer,
}

impl UdpConnection {
    /// Listens on a bound socket (udpin): each message goes where its target was heard.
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
            peer: match peer {
                Some(addr) => Peer::Fixed(addr),
                None => Peer::Learnt(StdMutex::new(Routes::default())),
            },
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
            let (frames, senders) = self.framer.frames(&buf[..n]);
            // Any MAVLink sender is answered (a wrongly signed one too, so that it hears our
            // signed traffic and its user learns the key is wrong); junk is not.
            if let Peer::Learnt(routes) = &self.peer {
                if let Ok(mut routes) = routes.lock() {
                    for (system, component) in senders {
                        routes.learn(system, component, from);
                    }
                }
            }
            queue.extend(frames);
        }
    }

    /// Sends one message in one datagram to each of its destinations; nothing (0 bytes) while a
    /// udpin has heard no one. Returns the bytes of one datagram.
    pub(crate) async fn send(
        &self,
        header: &MavHeader,
        msg: &MavMessage,
    ) -> Result<usize, MessageWriteError> {
        let destinations = match &self.peer {
            Peer::Fixed(addr) => vec![*addr],
            Peer::Learnt(routes) => routes
                .lock()
                .map(|r| {
                    r.destinations(
                        msg.target_system_id().unwrap_or(0),
                        msg.target_component_id().unwrap_or(0),
                    )
                })
                .unwrap_or_default(),
        };
        if destinations.is_empty() {
            return Ok(0);
        }
        let bytes = self.framer.encode(header, msg)?;
        for addr in destinations {
            self.socket.send_to(&bytes, addr).await?;
        }
        Ok(bytes.len())
    }
}
