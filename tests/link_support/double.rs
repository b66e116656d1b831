//! A scripted vehicle on 127.0.0.1 for hostile and broken vehicles: it heartbeats as system 1
//! component 1 to whoever wrote to it, and answers each message from the ground station with
//! what its script returns, sent as system 1 and the component it is given (a companion
//! computer answering for the autopilot sends as 190). It stops when dropped, or after 60 s.

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavMissionResult, MavMissionType, MavModeFlag, MavState, MavType,
    HEARTBEAT_DATA, MISSION_ACK_DATA, MISSION_REQUEST_INT_DATA,
};
use mavlink::{MavHeader, MavlinkVersion};

/// What a script answers to one message of the ground station (sent as from `from`).
pub type Script = Box<dyn FnMut(&MavHeader, &MavMessage) -> Vec<MavMessage> + Send>;

/// A running scripted vehicle.
pub struct Double {
    /// The `udpout:` endpoint a ground station reaches it on.
    pub endpoint: String,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Double {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn frame(system: u8, component: u8, msg: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: u32::from(system),
        component_id: component,
        sequence: 0,
    };
    let mut out = Vec::new();
    mavlink::write_versioned_msg(&mut out, MavlinkVersion::V2, header, msg).unwrap();
    out
}

/// An ArduPilot quadrotor's HEARTBEAT.
pub fn autopilot_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        system_status: MavState::MAV_STATE_STANDBY,
        mavlink_version: 3,
    })
}

/// Starts a vehicle whose mission replies come from component `reply_component`.
pub fn start(reply_component: u8, mut script: Script) -> Double {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(5)))
        .unwrap();
    let endpoint = format!("udpout:{}", socket.local_addr().unwrap());
    let stop = Arc::new(AtomicBool::new(false));
    let stopped = stop.clone();
    let thread = std::thread::spawn(move || {
        let hb = frame(1, 1, &autopilot_heartbeat());
        let end = Instant::now() + Duration::from_secs(60);
        let (mut gcs, mut next_hb) = (None, Instant::now());
        let mut buf = [0u8; 2048];
        while Instant::now() < end && !stopped.load(Ordering::Relaxed) {
            if let Some(to) = gcs {
                if Instant::now() >= next_hb {
                    let _ = socket.send_to(&hb, to);
                    next_hb += Duration::from_millis(100);
                }
            }
            let Ok((n, from)) = socket.recv_from(&mut buf) else {
                continue;
            };
            gcs = Some(from);
            let mut reader = mavlink::MavlinkReader::new(&buf[..n]);
            while let Ok((header, msg)) = reader.read_any_message::<MavMessage>() {
                for answer in script(&header, &msg) {
                    let _ = socket.send_to(&frame(1, reply_component, &answer), from);
                }
            }
        }
    });
    Double {
        endpoint,
        stop,
        thread: Some(thread),
    }
}

/// A MISSION_REQUEST_INT for `seq` of the mission, to 255/190.
pub fn request(seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 255,
        target_component: 190,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

/// A MISSION_ACK of the mission to `target_system`/`target_component`.
pub fn ack(result: MavMissionResult, target_system: u8, target_component: u8) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system,
        target_component,
        mavtype: result,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })
}

/// An upload server for the mission, as a script: MISSION_COUNT → request 0, item k → request
/// k + 1, the last item → ACCEPTED; `after_item(seq)` adds messages after the answer to item
/// `seq` (e.g. a DENIED meant for another ground station).
pub fn upload_server(
    mut after_item: impl FnMut(u16) -> Vec<MavMessage> + Send + 'static,
) -> Script {
    let mut count = 0u16;
    Box::new(move |_, msg| match msg {
        MavMessage::MISSION_COUNT(c) => {
            count = c.count;
            vec![request(0)]
        }
        MavMessage::MISSION_ITEM_INT(i) => {
            let mut out = if i.seq + 1 >= count {
                vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, 255, 190)]
            } else {
                vec![request(i.seq + 1)]
            };
            out.extend(after_item(i.seq));
            out
        }
        _ => Vec::new(),
    })
}
