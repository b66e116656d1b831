//! SITL tier: the sim against the real thing. The same protocol probes, sent as raw MAVLink 2
//! frames over TCP, to `antplan sim` (the binary) and to a fresh ArduCopter SITL: the mission
//! protocol (uploads, the legacy MISSION_REQUEST, partial lists, an abandoned upload and what the
//! vehicle holds after its timeout, NO_SPACE, an item with a command no dialect defines,
//! CLEAR_ALL by type, fence and rally lists), MISSION_SET_CURRENT and COMMAND_ACKs. Each answer is
//! reduced to what ArduPilot makes deterministic (message type, result codes, seq, counts,
//! commands, mission type; not timing, nor how often an item is re-requested) and compared.
//!
//! The probes whose answers differ must be exactly those docs/sitl.md's "Known differences of the sim"
//! lists (one `probe` name in backticks at the start of each bullet), so that list cannot go
//! stale.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set; `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::sitl_support;

use std::collections::BTreeSet;
use std::time::Duration;

use mavlink::dialects::ardupilotmega::*;
use mavlink::{MavlinkVersion, Message, MessageData};
use sitl_support::{sitl_bin, Sitl, SitlOptions};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::time::Instant;

/// Our ids: a ground station.
const GCS: (u8, u8) = (255, 190);

/// A MAVLink 2 frame from us with `payload` of message `id` (CRC extra `extra`).
fn frame(id: u32, extra: u8, payload: &[u8]) -> Vec<u8> {
    let mut f = vec![0xFD, payload.len() as u8, 0, 0, 0, GCS.0, GCS.1];
    f.extend_from_slice(&id.to_le_bytes()[..3]);
    f.extend_from_slice(payload);
    let crc = mavlink::calculate_crc(&f[1..], extra);
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

fn encode<D: MessageData>(data: &D) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = data.ser(MavlinkVersion::V2, &mut payload);
    frame(D::ID, D::EXTRA_CRC, &payload[..n])
}

/// A MISSION_ITEM_INT frame whose command is `command`, even one outside the dialect.
fn item_frame(data: &MISSION_ITEM_INT_DATA, command: u16) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = data.ser(MavlinkVersion::V2, &mut payload).max(38);
    payload[30..32].copy_from_slice(&command.to_le_bytes());
    frame(
        MISSION_ITEM_INT_DATA::ID,
        MISSION_ITEM_INT_DATA::EXTRA_CRC,
        &payload[..n],
    )
}

/// One item for `mission_type`: `command` at a position near Zürich, `param1`.
fn item(seq: u16, command: u16, param1: f32, mission_type: MavMissionType) -> Vec<u8> {
    let data = MISSION_ITEM_INT_DATA {
        seq,
        target_system: 1,
        target_component: 1,
        frame: if seq == 0 {
            MavFrame::MAV_FRAME_GLOBAL
        } else {
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
        },
        param1,
        x: 473_976_970 + i32::from(seq) * 1000,
        y: 85_456_600 + i32::from(seq) * 1000,
        z: if seq == 0 { 0.0 } else { 30.0 },
        autocontinue: 1,
        mission_type,
        ..Default::default()
    };
    item_frame(&data, command)
}

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;

/// Home, take-off, a waypoint, a landing.
fn four_items() -> Vec<Vec<u8>> {
    vec![
        item(0, 16, 0.0, MISSION),
        item(1, 22, 0.0, MISSION),
        item(2, 16, 0.0, MISSION),
        item(3, 21, 0.0, MISSION),
    ]
}

/// What a message says that ArduPilot makes deterministic; `None` for messages no probe is
/// about (telemetry).
fn describe(m: &MavMessage) -> Option<String> {
    Some(match m {
        MavMessage::MISSION_REQUEST_INT(r) => {
            format!("REQUEST_INT {} {:?}", r.seq, r.mission_type)
        }
        #[allow(deprecated)]
        MavMessage::MISSION_REQUEST(r) => format!("REQUEST {} {:?}", r.seq, r.mission_type),
        MavMessage::MISSION_ACK(a) => format!("ACK {:?} {:?}", a.mavtype, a.mission_type),
        MavMessage::MISSION_COUNT(c) => format!("COUNT {} {:?}", c.count, c.mission_type),
        MavMessage::MISSION_ITEM_INT(i) => format!(
            "ITEM_INT {} cmd {} {:?}",
            i.seq, i.command as u16, i.mission_type
        ),
        #[allow(deprecated)]
        MavMessage::MISSION_ITEM(i) => format!(
            "ITEM {} cmd {} {:?}",
            i.seq, i.command as u16, i.mission_type
        ),
        MavMessage::MISSION_CURRENT(c) => format!("CURRENT {}", c.seq),
        MavMessage::COMMAND_ACK(a) => format!("COMMAND_ACK {:?} {:?}", a.command, a.result),
        MavMessage::AUTOPILOT_VERSION(_) => "AUTOPILOT_VERSION".into(),
        _ => return None,
    })
}

/// A raw MAVLink 2 connection to a vehicle.
struct Peer {
    stream: TcpStream,
    buf: Vec<u8>,
}

impl Peer {
    async fn connect(addr: &str) -> Peer {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            match TcpStream::connect(addr).await {
                Ok(stream) => {
                    return Peer {
                        stream,
                        buf: Vec::new(),
                    }
                }
                Err(e) => {
                    assert!(Instant::now() < deadline, "{addr}: {e}");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
        }
    }

    async fn send(&mut self, frame: &[u8]) {
        self.stream.write_all(frame).await.expect("send");
    }

    /// The next whole, valid frame already in the buffer, decoded.
    fn next_buffered(&mut self) -> Option<Option<MavMessage>> {
        loop {
            let start = self.buf.iter().position(|&b| b == 0xFD)?;
            self.buf.drain(..start);
            if self.buf.len() < 10 {
                return None;
            }
            let len = usize::from(self.buf[1]);
            let signed = self.buf[2] & 1 != 0;
            let total = 12 + len + if signed { 13 } else { 0 };
            if self.buf.len() < total {
                return None;
            }
            let id = u32::from_le_bytes([self.buf[7], self.buf[8], self.buf[9], 0]);
            let crc = u16::from_le_bytes([self.buf[10 + len], self.buf[11 + len]]);
            let ok = MavMessage::extra_crc(id) != 0
                && mavlink::calculate_crc(&self.buf[1..10 + len], MavMessage::extra_crc(id)) == crc;
            if !ok {
                self.buf.drain(..1);
                continue;
            }
            let msg = MavMessage::parse(MavlinkVersion::V2, id, &self.buf[10..10 + len]).ok();
            let from_vehicle = self.buf[5] == 1;
            self.buf.drain(..total);
            return Some(msg.filter(|_| from_vehicle));
        }
    }

    /// The next message from the vehicle before `deadline`.
    async fn recv(&mut self, deadline: Instant) -> Option<MavMessage> {
        loop {
            while let Some(m) = self.next_buffered() {
                if m.is_some() {
                    return m;
                }
            }
            let mut chunk = [0u8; 4096];
            match tokio::time::timeout_at(deadline, self.stream.read(&mut chunk)).await {
                Ok(Ok(0)) | Ok(Err(_)) | Err(_) => return None,
                Ok(Ok(n)) => self.buf.extend_from_slice(&chunk[..n]),
            }
        }
    }

    /// Sends `first`, then answers each item request of `mission_type` from `items` (when
    /// given), and returns what the vehicle said until `quiet` passed without a word about the
    /// probe (`max` at most). Repeats of the same answer (re-requests) count once.
    #[allow(deprecated)] // MISSION_REQUEST is answered on purpose.
    async fn probe(
        &mut self,
        first: &[u8],
        items: Option<(&[Vec<u8>], MavMissionType)>,
        quiet: Duration,
        max: Duration,
    ) -> Vec<String> {
        // What came before the probe is not its answer.
        while self
            .recv(Instant::now() + Duration::from_millis(50))
            .await
            .is_some()
        {}
        self.send(first).await;
        let end = Instant::now() + max;
        let mut out: Vec<String> = Vec::new();
        let mut last = Instant::now();
        while let Some(m) = self.recv((last + quiet).min(end)).await {
            let Some(d) = describe(&m) else { continue };
            if let (Some((items, t)), MavMessage::MISSION_REQUEST_INT(r)) = (items, &m) {
                if r.mission_type == t {
                    if let Some(f) = items.get(usize::from(r.seq)) {
                        self.send(f).await;
                    }
                }
            }
            if let (Some((items, t)), MavMessage::MISSION_REQUEST(r)) = (items, &m) {
                if r.mission_type == t {
                    if let Some(f) = items.get(usize::from(r.seq)) {
                        self.send(f).await;
                    }
                }
            }
            last = Instant::now();
            if !out.contains(&d) {
                out.push(d);
            }
        }
        out
    }
}

fn count(n: u16, t: MavMissionType) -> Vec<u8> {
    encode(&MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        mission_type: t,
        ..Default::default()
    })
}

fn request_list(t: MavMissionType) -> Vec<u8> {
    encode(&MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: t,
    })
}

fn request_int(seq: u16, t: MavMissionType) -> Vec<u8> {
    encode(&MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 1,
        target_component: 1,
        mission_type: t,
    })
}

fn clear_all(t: MavMissionType) -> Vec<u8> {
    encode(&MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: t,
    })
}

fn command(command: MavCmd, param1: f32) -> Vec<u8> {
    encode(&COMMAND_LONG_DATA {
        command,
        param1,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

/// Runs every probe against `peer`, in order: (probe name, what the vehicle answered).
#[allow(deprecated)] // MISSION_REQUEST, MISSION_SET_CURRENT and the partial lists on purpose.
async fn probes(peer: &mut Peer) -> Vec<(&'static str, Vec<String>)> {
    let q = Duration::from_millis(250);
    let max = Duration::from_secs(3);
    let mut out = Vec::new();
    let mission = four_items();
    out.push((
        "upload",
        peer.probe(&count(4, MISSION), Some((&mission, MISSION)), q, max)
            .await,
    ));
    out.push((
        "request_list",
        peer.probe(&request_list(MISSION), None, q, max).await,
    ));
    out.push((
        "request_int",
        peer.probe(&request_int(1, MISSION), None, q, max).await,
    ));
    let legacy = encode(&MISSION_REQUEST_DATA {
        seq: 1,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    });
    out.push(("legacy_request", peer.probe(&legacy, None, q, max).await));
    out.push((
        "request_past_the_end",
        peer.probe(&request_int(9, MISSION), None, q, max).await,
    ));
    let set_current = |seq| {
        encode(&MISSION_SET_CURRENT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
        })
    };
    out.push((
        "set_current",
        peer.probe(&set_current(2), None, q, max)
            .await
            .into_iter()
            .filter(|d| d != "CURRENT 0" && d != "CURRENT 1")
            .collect(),
    ));
    out.push((
        "set_current_past_the_end",
        peer.probe(&set_current(40), None, q, max)
            .await
            .into_iter()
            .filter(|d| !d.starts_with("CURRENT"))
            .collect(),
    ));
    for (name, cmd, p1) in [
        (
            "command_request_message",
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            148.0,
        ),
        ("command_unknown", MavCmd::MAV_CMD_USER_1, 0.0),
        (
            "command_set_mission_current",
            MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
            3.0,
        ),
        (
            "command_disarm_when_disarmed",
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            0.0,
        ),
        (
            "command_mission_start_disarmed",
            MavCmd::MAV_CMD_MISSION_START,
            0.0,
        ),
    ] {
        let answer = peer.probe(&command(cmd, p1), None, q, max).await;
        out.push((
            name,
            answer
                .into_iter()
                .filter(|d| !d.starts_with("CURRENT"))
                .collect(),
        ));
    }
    let partial_write = encode(&MISSION_WRITE_PARTIAL_LIST_DATA {
        start_index: 2,
        end_index: 2,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    });
    out.push((
        "write_partial_list",
        peer.probe(&partial_write, Some((&mission, MISSION)), q, max)
            .await,
    ));
    let partial_read = encode(&MISSION_REQUEST_PARTIAL_LIST_DATA {
        start_index: 1,
        end_index: 2,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    });
    out.push((
        "request_partial_list",
        peer.probe(&partial_read, None, q, max).await,
    ));
    let odd = vec![item(0, 16, 0.0, MISSION), item(1, 65_000, 0.0, MISSION)];
    out.push((
        "unknown_command_item",
        peer.probe(&count(2, MISSION), Some((&odd, MISSION)), q, max)
            .await,
    ));
    out.push((
        "count_after_unknown_command_item",
        peer.probe(&request_list(MISSION), None, q, max).await,
    ));
    out.push((
        "no_space",
        peer.probe(&count(60_000, MISSION), None, q, max).await,
    ));
    // An abandoned upload over a stored mission of four: the count, then silence until the
    // vehicle gives up (ArduPilot: 8 s of its clock; at speed-up 10, under a second).
    peer.probe(&count(4, MISSION), Some((&mission, MISSION)), q, max)
        .await;
    out.push((
        "abandoned_upload",
        peer.probe(
            &count(3, MISSION),
            None,
            Duration::from_secs(3),
            Duration::from_secs(15),
        )
        .await,
    ));
    out.push((
        "count_after_abandoned_upload",
        peer.probe(&request_list(MISSION), None, q, max).await,
    ));
    out.push((
        "clear_fence",
        peer.probe(&clear_all(FENCE), None, q, max).await,
    ));
    out.push((
        "clear_rally",
        peer.probe(&clear_all(RALLY), None, q, max).await,
    ));
    out.push((
        "count_after_clearing_fence_and_rally",
        peer.probe(&request_list(MISSION), None, q, max).await,
    ));
    out.push((
        "clear_mission",
        peer.probe(&clear_all(MISSION), None, q, max).await,
    ));
    out.push((
        "count_after_clear",
        peer.probe(&request_list(MISSION), None, q, max).await,
    ));
    out.push((
        "fence_count_empty",
        peer.probe(&request_list(FENCE), None, q, max).await,
    ));
    // An inclusion polygon of four vertices (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 5001,
    // param1 = the vertex count).
    let fence: Vec<Vec<u8>> = (0..4).map(|s| item(s, 5001, 4.0, FENCE)).collect();
    out.push((
        "fence_upload",
        peer.probe(&count(4, FENCE), Some((&fence, FENCE)), q, max)
            .await,
    ));
    out.push((
        "fence_count",
        peer.probe(&request_list(FENCE), None, q, max).await,
    ));
    out.push((
        "fence_request",
        peer.probe(&request_int(0, FENCE), None, q, max).await,
    ));
    out.push((
        "rally_count_empty",
        peer.probe(&request_list(RALLY), None, q, max).await,
    ));
    let rally = vec![item(0, 5100, 0.0, RALLY)];
    out.push((
        "rally_upload",
        peer.probe(&count(1, RALLY), Some((&rally, RALLY)), q, max)
            .await,
    ));
    out.push((
        "rally_count",
        peer.probe(&request_list(RALLY), None, q, max).await,
    ));
    out.push((
        "rally_request",
        peer.probe(&request_int(0, RALLY), None, q, max).await,
    ));
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn the_sim_answers_the_protocol_probes_as_arducopter_sitl_does() {
    let bin = sitl_bin();
    let sim = sitl_support::SimProcess::start(&[]);
    let mut peer = Peer::connect(sim.endpoint.trim_start_matches("tcpout:")).await;
    let sim_answers = probes(&mut peer).await;
    drop(peer);
    let (sitl, link, _vehicle) =
        Sitl::start(&bin, &SitlOptions::at(47.397697, 8.54566, 418.9)).await;
    // Our probes speak raw frames on SERIAL0 itself.
    drop(link);
    let mut peer = Peer::connect(&sitl.serial0().to_string().replace("tcpout:", "")).await;
    let sitl_answers = probes(&mut peer).await;
    let mut differ = BTreeSet::new();
    for ((name, sim), (_, real)) in sim_answers.iter().zip(&sitl_answers) {
        let same = sim == real;
        eprintln!(
            "{} {name}\n    sitl: {}\n    sim:  {}",
            if same { "  " } else { "≠ " },
            real.join(", "),
            sim.join(", ")
        );
        if !same {
            differ.insert(name.to_string());
        }
    }
    // Every probe got an answer from ArduCopter except those it ignores on purpose.
    let silent: Vec<_> = sitl_answers
        .iter()
        .filter(|(_, a)| a.is_empty())
        .map(|(n, _)| *n)
        .collect();
    eprintln!("probes ArduCopter leaves unanswered: {silent:?}");
    assert_eq!(
        differ,
        sitl_support::known_sim_differences(false),
        "the probes whose answers differ (left) are not those docs/sitl.md lists under \
         \"Known differences of the sim\" (right)\n{}",
        sitl.log_tail()
    );
}
