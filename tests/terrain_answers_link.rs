//! A link with a terrain responder answers a vehicle's TERRAIN_REQUEST with TERRAIN_DATA from the
//! grid (the hook `antplan upload` uses while linked), over real loopback sockets; without one it
//! sends nothing. No SITL needed: the vehicle side is a second link that sends the request.

use std::time::{Duration, Instant};

use antplan::geo::{Georef, LatLon};
use antplan::link::{terrain_server, Identity, Link, LinkConfig};
use antplan::terrain::Grid;
use mavlink::dialects::ardupilotmega::{MavMessage, TERRAIN_REQUEST_DATA};

/// 200 × 200 cells of 10 m, height 1000 + col − row.
fn grid() -> Grid {
    let n = 200;
    Grid::new(
        "slope",
        n,
        n,
        (0..n * n)
            .map(|i| 1000.0 + (i % n) as f64 - (i / n) as f64)
            .collect(),
        vec![false; n * n],
        Some(Georef::LocalTangent {
            origin: LatLon {
                lat_deg: 46.76,
                lon_deg: 8.58,
            },
            cell_size_m: 10.0,
        }),
    )
    .unwrap()
}

/// Sends a TERRAIN_REQUEST from a "vehicle" to a ground-station link and returns the
/// TERRAIN_DATA gridbits that come back within 3 s.
async fn request_through(responder: bool) -> (Vec<u8>, Vec<MavMessage>) {
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut vehicle = Link::connect(
        &format!("udpin:127.0.0.1:{port}").parse().unwrap(),
        LinkConfig {
            identity: Identity {
                system: 1,
                component: 1,
            },
            ..LinkConfig::default()
        },
    )
    .await
    .unwrap();
    let mut gcs = Link::connect(
        &format!("udpout:127.0.0.1:{port}").parse().unwrap(),
        LinkConfig::default(),
    )
    .await
    .unwrap();
    let g = grid();
    // 1.5 km south and 300 m east of the grid's north-west corner: sub-blocks of 4 × 4 points
    // 30 m apart, bits 0..8 well inside the 2 km grid.
    let (lat, lon) = terrain_server::offset_e7(467_600_000, 85_800_000, -1500.0, 300.0);
    let request = TERRAIN_REQUEST_DATA {
        lat: lat as i32,
        lon: lon as i32,
        grid_spacing: 30,
        mask: 0b1_0000_0011,
    };
    let expected = terrain_server::answer_request(&request, &g, terrain_server::OffGrid::Skip);
    if responder {
        gcs.set_responder(Some(Box::new(move |m| {
            terrain_server::answer(m, &g, terrain_server::OffGrid::Skip)
        })));
    }
    let pump = tokio::spawn(async move {
        let end = Instant::now() + Duration::from_secs(4);
        while Instant::now() < end {
            if gcs.recv_until(end).await.is_err() {
                break;
            }
        }
    });
    // The vehicle learns our address from our first heartbeat.
    let end = Instant::now() + Duration::from_secs(3);
    assert!(
        vehicle.recv_until(end).await.unwrap().is_some(),
        "no heartbeat"
    );
    vehicle
        .send(&MavMessage::TERRAIN_REQUEST(request))
        .await
        .unwrap();
    let mut bits = Vec::new();
    let end = Instant::now() + Duration::from_secs(3);
    while bits.len() < expected.len() || !responder {
        match vehicle.recv_until(end).await.unwrap() {
            Some((_, MavMessage::TERRAIN_DATA(d))) => {
                assert!(
                    expected.contains(&MavMessage::TERRAIN_DATA(d.clone())),
                    "unexpected {d:?}"
                );
                bits.push(d.gridbit);
            }
            Some(_) => {}
            None => break,
        }
    }
    pump.abort();
    (bits, expected)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_terrain_request_is_answered_from_the_grid_while_linked() {
    let (bits, expected) = request_through(true).await;
    assert_eq!(expected.len(), 3, "bits 0, 1 and 8 lie on the grid");
    assert_eq!(bits, [0, 1, 8]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_a_responder_nothing_is_answered() {
    let (bits, _) = request_through(false).await;
    assert!(bits.is_empty(), "{bits:?}");
}
