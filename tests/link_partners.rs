//! Who is taken for the vehicle on a crowded link: a gimbal's (or camera's, or any non-autopilot
//! component's) heartbeat heard first is never the vehicle, `--target-component` picks a
//! component that is not the autopilot's 1, and a second autopilot heard on the link is warned
//! about; over `udpin`, two vehicles and a camera streaming to one port each get only their own
//! messages. The "vehicles" here are raw UDP sockets sending heartbeats, and simulated vehicles.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use antplan::link::{Endpoint, Link, LinkConfig, VehicleSelect};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use mavlink::{MavHeader, MavlinkVersion};

use crate::link_support::{antplan, fast_transfer, mission, sim_config, spawn};

fn heartbeat(system: u8, component: u8, mavtype: MavType) -> Vec<u8> {
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        system_status: MavState::MAV_STATE_STANDBY,
        mavlink_version: 3,
    });
    let header = MavHeader {
        system_id: u32::from(system),
        component_id: component,
        sequence: 0,
    };
    let mut out = Vec::new();
    mavlink::write_versioned_msg(&mut out, MavlinkVersion::V2, header, &hb).unwrap();
    out
}

/// A socket that, once it hears a ground station, sends it `heartbeats` in order every 100 ms
/// for `for_s` seconds. Returns the `udpout:` endpoint that reaches it.
fn components(heartbeats: Vec<Vec<u8>>, for_s: u64) -> String {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let endpoint = format!("udpout:{}", socket.local_addr().unwrap());
    std::thread::spawn(move || {
        let end = Instant::now() + Duration::from_secs(for_s);
        let mut gcs = None;
        let mut next = Instant::now();
        let mut buf = [0u8; 600];
        while Instant::now() < end {
            if let Ok((_, from)) = socket.recv_from(&mut buf) {
                gcs = Some(from);
            }
            let Some(to) = gcs else { continue };
            if Instant::now() >= next {
                for hb in &heartbeats {
                    let _ = socket.send_to(hb, to);
                }
                next += Duration::from_millis(100);
            }
        }
    });
    endpoint
}

#[tokio::test]
async fn a_gimbal_or_camera_heard_first_is_not_the_vehicle() {
    let endpoint: Endpoint = components(
        vec![
            heartbeat(1, 154, MavType::MAV_TYPE_GIMBAL),
            heartbeat(1, 100, MavType::MAV_TYPE_CAMERA),
            // A component that is not the autopilot, claiming a vehicle type.
            heartbeat(1, 154, MavType::MAV_TYPE_QUADROTOR),
            heartbeat(1, 1, MavType::MAV_TYPE_QUADROTOR),
        ],
        5,
    )
    .parse()
    .unwrap();
    let mut link = Link::connect(&endpoint, LinkConfig::default())
        .await
        .unwrap();
    let vehicle = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(3))
        .await
        .unwrap();
    assert_eq!((vehicle.system, vehicle.component), (1, 1));
    assert_eq!(vehicle.mav_type, 2);
}

#[test]
fn target_component_picks_a_component_that_is_not_the_autopilot() {
    let only_154 = || components(vec![heartbeat(1, 154, MavType::MAV_TYPE_QUADROTOR)], 5);
    let (code, _, err) = antplan(&[
        "download",
        "--from",
        &only_154(),
        "--heartbeat-timeout",
        "1",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("no autopilot heartbeat") && err.contains("--target-component picks one"),
        "{err}"
    );
    let (code, _, err) = antplan(&[
        "download",
        "--from",
        &only_154(),
        "--target-component",
        "154",
        "--heartbeat-timeout",
        "2",
        "--timeout",
        "0.2",
        "--retries",
        "1",
    ]);
    // Found, and asked for its mission (which this component does not answer).
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no answer to MISSION_REQUEST_LIST"), "{err}");
    // Nobody signs here: the error does not send the user after a key.
    assert!(!err.contains("signing"), "{err}");
}

#[test]
fn a_second_autopilot_on_the_link_is_warned_about() {
    let two = components(
        vec![
            heartbeat(1, 1, MavType::MAV_TYPE_QUADROTOR),
            heartbeat(2, 1, MavType::MAV_TYPE_HEXAROTOR),
        ],
        5,
    );
    let (code, _, err) = antplan(&[
        "download",
        "--from",
        &two,
        "--heartbeat-timeout",
        "2",
        "--timeout",
        "0.3",
        "--retries",
        "1",
        "--log-level",
        "warn",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("a second autopilot is on")
            && err.contains("ArduPilot hexarotor (system 2, component 1)")
            && err.contains("talking to system 1 component 1"),
        "{err}"
    );
    assert_eq!(err.matches("a second autopilot").count(), 1, "{err}");
}

/// A camera (system 1, component 100) streaming heartbeats to `port` every 2 ms until `stop`;
/// returns how many messages it received that target the autopilot (system 1, component 1).
fn streaming_camera(
    port: u16,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> std::thread::JoinHandle<usize> {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(2)))
        .unwrap();
    let hb = heartbeat(1, 100, MavType::MAV_TYPE_CAMERA);
    std::thread::spawn(move || {
        use mavlink::Message;
        let end = Instant::now() + Duration::from_secs(30);
        let mut for_the_autopilot = 0;
        let mut buf = [0u8; 600];
        while Instant::now() < end && !stop.load(std::sync::atomic::Ordering::Relaxed) {
            let _ = socket.send_to(&hb, ("127.0.0.1", port));
            if let Ok((n, _)) = socket.recv_from(&mut buf) {
                let mut reader = mavlink::MavlinkReader::new(&buf[..n]);
                if let Ok((_, msg)) = reader.read_any_message::<MavMessage>() {
                    if (msg.target_system_id(), msg.target_component_id()) == (Some(1), Some(1)) {
                        for_the_autopilot += 1;
                    }
                }
            }
        }
        for_the_autopilot
    })
}

#[tokio::test]
async fn two_vehicles_and_a_camera_on_one_udpin_port_each_get_their_own_messages() {
    use antplan::link::ops::{self, HomeItem, UploadOptions};
    use antplan::link::verify::CompareRules;
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint: Endpoint = format!("udpin:127.0.0.1:{port}").parse().unwrap();
    let mut link = Link::connect(&endpoint, LinkConfig::default())
        .await
        .unwrap();
    let to_us: Endpoint = format!("udpout:127.0.0.1:{port}").parse().unwrap();
    let mut vehicles = Vec::new();
    for system in [1, 2] {
        let mut cfg = sim_config(0.0, 0);
        cfg.listen = to_us.clone();
        cfg.vehicle.system = system;
        vehicles.push(spawn(cfg).await);
    }
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let camera = streaming_camera(port, stop.clone());
    let options = UploadOptions {
        transfer: fast_transfer(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: Some(CompareRules::exact()),
    };
    for (system, n) in [(1u8, 40), (2, 30)] {
        let vehicle = link
            .wait_for_vehicle(VehicleSelect::System(system), Duration::from_secs(5))
            .await
            .unwrap();
        let started = Instant::now();
        ops::upload(&mut link, &vehicle, &mission(n), &options, &mut |_, _| {})
            .await
            .unwrap_or_else(|e| panic!("system {system}: {e}"));
        // Loopback: a few milliseconds when every message reaches its vehicle.
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "system {system}"
        );
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    assert_eq!(
        camera.join().unwrap(),
        0,
        "the camera got the autopilot's messages"
    );
    for (sim, n) in vehicles.iter().zip([40, 30]) {
        antplan::link::verify::compare(
            &mission(n),
            &sim.snapshot().mission,
            &CompareRules::exact(),
        )
        .expect("each vehicle holds its own mission");
    }
}
