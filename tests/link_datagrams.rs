//! UDP keeps datagram boundaries and MAVLink puts whole frames in a datagram: junk before a
//! frame (a stray 0xFD whose length byte claims 255 payload bytes) must cost only its own
//! datagram, never hold back the frame after it or the datagrams that follow until enough bytes
//! arrive to refute it.

use std::time::Duration;

use antplan::link::{Endpoint, Link, LinkConfig, VehicleSelect};
use mavlink::{MavHeader, MavlinkVersion};

fn heartbeat_frame() -> Vec<u8> {
    let mut out = Vec::new();
    let hb = crate::link_support::double::autopilot_heartbeat();
    let header = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    mavlink::write_versioned_msg(&mut out, MavlinkVersion::V2, header, &hb).unwrap();
    out
}

/// A false MAVLink 2 start: STX, length 255, then header-looking junk.
const JUNK: [u8; 12] = [0xFD, 0xFF, 0, 0, 7, 1, 1, 0, 0, 0, 0xAA, 0x55];

/// A "vehicle" that waits for our first datagram, then sends `datagrams` to us, once.
async fn vehicle_sending(datagrams: Vec<Vec<u8>>) -> Endpoint {
    let socket = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let endpoint = format!("udpout:{}", socket.local_addr().unwrap())
        .parse()
        .unwrap();
    tokio::spawn(async move {
        let mut buf = [0u8; 512];
        let Ok((_, gcs)) = socket.recv_from(&mut buf).await else {
            return;
        };
        for d in datagrams {
            let _ = socket.send_to(&d, gcs).await;
        }
        // Keep the socket (and so the port) until the test ends.
        tokio::time::sleep(Duration::from_secs(10)).await;
    });
    endpoint
}

async fn heard_within_2_s(endpoint: &Endpoint) -> bool {
    let cfg = LinkConfig {
        heartbeat_period: Duration::from_millis(50),
        ..LinkConfig::default()
    };
    let mut link = Link::connect(endpoint, cfg).await.unwrap();
    link.wait_for_vehicle(VehicleSelect::First, Duration::from_secs(2))
        .await
        .is_ok()
}

#[tokio::test]
async fn a_frame_after_junk_in_its_own_datagram_is_decoded_at_once() {
    let mut d = JUNK.to_vec();
    d.extend(heartbeat_frame());
    let endpoint = vehicle_sending(vec![d]).await;
    assert!(
        heard_within_2_s(&endpoint).await,
        "the heartbeat behind the junk was held back"
    );
}

#[tokio::test]
async fn a_junk_datagram_never_swallows_the_next_one() {
    let endpoint = vehicle_sending(vec![JUNK.to_vec(), heartbeat_frame()]).await;
    assert!(
        heard_within_2_s(&endpoint).await,
        "the heartbeat after a junk datagram was held back"
    );
}
