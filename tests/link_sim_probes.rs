//! The simulated vehicle and our ground station over real loopback UDP, probed with hand-built
//! MAVLink 2 frames: what a strict ground station or a vehicle outside our dialect would send
//! (commands, fences, items with a command no dialect defines).

use crate::link_support;

use std::time::Duration;

use antplan::link::ops;
use antplan::link::{Link, LinkConfig, TransferConfig, VehicleSelect};
use antplan::mission::Command;
use link_support::{sim_config, spawn};
use mavlink::dialects::ardupilotmega::*;
use mavlink::{MavlinkVersion, Message, MessageData};
use tokio::net::UdpSocket;

/// A MAVLink 2 frame from system `sys`/`comp` with `payload` of message `id` (CRC extra `extra`).
fn frame(sys: u8, comp: u8, id: u32, extra: u8, payload: &[u8]) -> Vec<u8> {
    let mut f = vec![0xFD, payload.len() as u8, 0, 0, 0, sys, comp];
    f.extend_from_slice(&id.to_le_bytes()[..3]);
    f.extend_from_slice(payload);
    let crc = mavlink::calculate_crc(&f[1..], extra);
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

fn encode<D: MessageData>(sys: u8, comp: u8, data: &D) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = data.ser(MavlinkVersion::V2, &mut payload);
    frame(sys, comp, D::ID, D::EXTRA_CRC, &payload[..n])
}

/// A MISSION_ITEM_INT whose command is `command`, even one outside the dialect.
fn item_with_command(sys: u8, comp: u8, data: &MISSION_ITEM_INT_DATA, command: u16) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = data.ser(MavlinkVersion::V2, &mut payload).max(32);
    payload[30..32].copy_from_slice(&command.to_le_bytes());
    frame(
        sys,
        comp,
        MISSION_ITEM_INT_DATA::ID,
        MISSION_ITEM_INT_DATA::EXTRA_CRC,
        &payload[..n],
    )
}

/// The next messages within `wait`, decoded (frames we cannot parse are skipped).
async fn receive(sock: &UdpSocket, wait: Duration) -> Vec<MavMessage> {
    let mut out = Vec::new();
    let mut buf = [0u8; 600];
    let deadline = tokio::time::Instant::now() + wait;
    while let Ok(Ok(n)) = tokio::time::timeout_at(deadline, sock.recv(&mut buf)).await {
        let b = &buf[..n];
        if n < 12 || b[0] != 0xFD {
            continue;
        }
        let len = usize::from(b[1]);
        let id = u32::from_le_bytes([b[7], b[8], b[9], 0]);
        if let Ok(m) = MavMessage::parse(MavlinkVersion::V2, id, &b[10..10 + len.min(n - 12)]) {
            if !matches!(m, MavMessage::HEARTBEAT(_)) {
                out.push(m);
            }
        }
    }
    out
}

async fn client(sim: &antplan::link::sim::SimHandle) -> UdpSocket {
    let sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    sock.connect(sim.address().expect("a UDP sim"))
        .await
        .unwrap();
    sock
}

fn command_long(command: MavCmd, param1: f32) -> COMMAND_LONG_DATA {
    COMMAND_LONG_DATA {
        command,
        param1,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }
}

#[tokio::test]
#[allow(deprecated)] // MISSION_SET_CURRENT is probed on purpose.
async fn every_command_gets_an_ack_and_set_current_gets_mission_current() {
    let sim = spawn(sim_config(0.0, 0)).await;
    let sock = client(&sim).await;
    let wait = Duration::from_millis(300);
    sock.send(&encode(
        255,
        190,
        &command_long(MavCmd::MAV_CMD_REQUEST_MESSAGE, 148.0),
    ))
    .await
    .unwrap();
    let out = receive(&sock, wait).await;
    assert!(
        out.iter()
            .any(|m| matches!(m, MavMessage::AUTOPILOT_VERSION(_))),
        "{out:?}"
    );
    assert!(out.iter().any(|m| matches!(m, MavMessage::COMMAND_ACK(a)
        if a.command == MavCmd::MAV_CMD_REQUEST_MESSAGE && a.result == MavResult::MAV_RESULT_ACCEPTED)));
    sock.send(&encode(
        255,
        190,
        &command_long(MavCmd::MAV_CMD_DO_SET_SERVO, 1.0),
    ))
    .await
    .unwrap();
    let out = receive(&sock, wait).await;
    assert!(
        out.iter().any(|m| matches!(m, MavMessage::COMMAND_ACK(a)
        if a.result == MavResult::MAV_RESULT_UNSUPPORTED)),
        "{out:?}"
    );
    let set = MISSION_SET_CURRENT_DATA {
        seq: 0,
        target_system: 1,
        target_component: 1,
    };
    sock.send(&encode(255, 190, &set)).await.unwrap();
    let out = receive(&sock, wait).await;
    assert!(
        out.iter()
            .any(|m| matches!(m, MavMessage::MISSION_CURRENT(_))),
        "{out:?}"
    );
}

#[tokio::test]
#[allow(deprecated)] // The sim asks with MISSION_REQUEST, as ArduPilot does.
async fn an_item_with_an_unknown_command_is_refused_not_ignored() {
    let sim = spawn(sim_config(0.0, 0)).await;
    let sock = client(&sim).await;
    let wait = Duration::from_millis(200);
    let count = MISSION_COUNT_DATA {
        count: 2,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    };
    sock.send(&encode(255, 190, &count)).await.unwrap();
    let out = receive(&sock, wait).await;
    assert!(
        out.iter()
            .any(|m| matches!(m, MavMessage::MISSION_REQUEST(r) if r.seq == 0)),
        "{out:?}"
    );
    let home = MISSION_ITEM_INT_DATA {
        seq: 0,
        target_system: 1,
        target_component: 1,
        x: 465_000_000,
        y: 82_500_000,
        ..Default::default()
    };
    sock.send(&encode(255, 190, &home)).await.unwrap();
    let odd = MISSION_ITEM_INT_DATA {
        seq: 1,
        ..home.clone()
    };
    sock.send(&item_with_command(255, 190, &odd, 65_000))
        .await
        .unwrap();
    let out = receive(&sock, wait).await;
    assert!(
        out.iter().any(|m| matches!(m, MavMessage::MISSION_ACK(a)
            if a.mavtype == MavMissionResult::MAV_MISSION_UNSUPPORTED)),
        "{out:?}"
    );
}

#[tokio::test]
async fn a_download_keeps_a_command_no_dialect_defines() {
    // A vehicle of our own making over raw UDP: heartbeat, then a 2-item mission whose item 1
    // has command 65000.
    let gcs_sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = gcs_sock.local_addr().unwrap().port();
    drop(gcs_sock);
    let endpoint = format!("udpin:127.0.0.1:{port}").parse().unwrap();
    let mut link = Link::connect(&endpoint, LinkConfig::default())
        .await
        .unwrap();
    let vehicle_sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    vehicle_sock.connect(("127.0.0.1", port)).await.unwrap();
    let vehicle = tokio::spawn(async move {
        let hb = HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            mavlink_version: 3,
            ..Default::default()
        };
        let item = |seq| MISSION_ITEM_INT_DATA {
            seq,
            target_system: 255,
            target_component: 190,
            x: 465_000_000 + i32::from(seq),
            y: 82_500_000,
            z: 50.0,
            autocontinue: 1,
            ..Default::default()
        };
        let mut buf = [0u8; 600];
        for _ in 0..200 {
            vehicle_sock.send(&encode(1, 1, &hb)).await.unwrap();
            let Ok(Ok(n)) =
                tokio::time::timeout(Duration::from_millis(50), vehicle_sock.recv(&mut buf)).await
            else {
                continue;
            };
            let b = &buf[..n];
            if n < 12 || b[0] != 0xFD {
                continue;
            }
            let id = u32::from_le_bytes([b[7], b[8], b[9], 0]);
            let len = usize::from(b[1]);
            let Ok(m) = MavMessage::parse(MavlinkVersion::V2, id, &b[10..10 + len]) else {
                continue;
            };
            let reply = match m {
                MavMessage::MISSION_REQUEST_LIST(_) => encode(
                    1,
                    1,
                    &MISSION_COUNT_DATA {
                        count: 2,
                        target_system: 255,
                        target_component: 190,
                        ..Default::default()
                    },
                ),
                MavMessage::MISSION_REQUEST_INT(r) if r.seq == 0 => encode(1, 1, &item(0)),
                MavMessage::MISSION_REQUEST_INT(r) if r.seq == 1 => {
                    item_with_command(1, 1, &item(1), 65_000)
                }
                MavMessage::MISSION_ACK(_) => return,
                _ => continue,
            };
            vehicle_sock.send(&reply).await.unwrap();
        }
    });
    let v = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(5))
        .await
        .unwrap();
    let got = ops::download(&mut link, &v, TransferConfig::default(), &mut |_, _| {})
        .await
        .unwrap();
    vehicle.await.unwrap();
    assert_eq!(got.items.len(), 2);
    assert_eq!(got.items[1].command, Command(65_000));
    assert_eq!(got.items[1].command.name(), "unknown command 65000");
    assert_eq!(got.items[1].lat_e7(), 465_000_001);
}
