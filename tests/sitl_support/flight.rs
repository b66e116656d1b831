//! Flying a mission the way a ground station does: ask for the data streams, wait until the
//! vehicle's own pre-arm checks pass (SYS_STATUS's MAV_SYS_STATUS_PREARM_CHECK bit, a 3-D GPS fix,
//! a good EKF), switch to GUIDED, arm, MAV_CMD_MISSION_START (AUTO), then record
//! GLOBAL_POSITION_INT, MISSION_CURRENT, MISSION_ITEM_REACHED, the landed state and the armed
//! flag until it has landed and disarmed. No parameter is changed.
//!
//! Every wait is bounded; a failure panics with the last STATUSTEXTs the vehicle sent.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use antplan::link::{Link, Vehicle};
use mavlink::dialects::ardupilotmega::{
    EkfStatusFlags, GpsFixType, MavCmd, MavLandedState, MavMessage, MavModeFlag, MavResult,
    MavSysStatusSensor, COMMAND_LONG_DATA,
};
#[allow(deprecated)]
use mavlink::dialects::ardupilotmega::{MavDataStream, REQUEST_DATA_STREAM_DATA};

/// ArduCopter's flight modes (HEARTBEAT custom_mode).
pub const GUIDED: u32 = 4;
/// ArduCopter's AUTO mode.
pub const AUTO: u32 = 3;

/// One GLOBAL_POSITION_INT, with the mission item that was current when it came.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// The vehicle's clock, milliseconds since boot (simulated time).
    pub time_boot_ms: u32,
    /// Degrees.
    pub lat_deg: f64,
    /// Degrees.
    pub lon_deg: f64,
    /// Metres AMSL.
    pub alt_amsl_m: f64,
    /// Metres above home.
    pub rel_alt_m: f64,
    /// MISSION_CURRENT's seq at that time.
    pub current_seq: u16,
    /// Whether the vehicle was armed.
    pub armed: bool,
    /// HEARTBEAT's custom mode at that time.
    pub mode: u32,
    /// When the ground station received it (wall clock: a loaded SITL's clock runs slower).
    pub at: std::time::Instant,
}

/// What we know of the vehicle, from everything it sent.
#[derive(Debug, Default)]
pub struct Recorder {
    /// HEARTBEAT: armed.
    pub armed: bool,
    /// HEARTBEAT: custom mode.
    pub mode: u32,
    /// SYS_STATUS: the pre-arm checks pass.
    pub prearm_ok: bool,
    /// GPS_RAW_INT: a 3-D fix or better.
    pub gps_3d: bool,
    /// EKF_STATUS_REPORT flags.
    pub ekf: u16,
    /// EXTENDED_SYS_STATE.
    pub landed: Option<MavLandedState>,
    /// MISSION_CURRENT's seq.
    pub current_seq: u16,
    /// MISSION_CURRENT's seqs, each change once, while armed.
    pub currents: Vec<u16>,
    /// HEARTBEAT custom modes while armed, each change once.
    pub modes: Vec<u32>,
    /// MISSION_ITEM_REACHED seqs, in order.
    pub reached: Vec<u16>,
    /// Positions while armed.
    pub samples: Vec<Sample>,
    /// Whether the vehicle has been armed at all.
    pub was_armed: bool,
    /// Whether it has been in the air.
    pub was_in_air: bool,
    /// The last STATUSTEXTs.
    pub texts: VecDeque<String>,
    /// TERRAIN_REQUESTs received.
    pub terrain_requests: usize,
    /// The last TERRAIN_REPORT: (terrain height at the vehicle, pending blocks, loaded blocks).
    pub terrain_report: Option<(f32, u16, u16)>,
    /// TERRAIN_REPORT per position (1e-7°): its `spacing` (0 while the vehicle has no terrain
    /// there) and terrain height (metres AMSL).
    pub terrain_at: std::collections::HashMap<(i32, i32), (u16, f32)>,
}

impl Recorder {
    /// Takes in one message from the vehicle.
    pub fn observe(&mut self, vehicle: &Vehicle, system: u32, msg: &MavMessage) {
        if system != u32::from(vehicle.system) {
            return;
        }
        match msg {
            MavMessage::HEARTBEAT(hb)
                if Vehicle::from_heartbeat(vehicle.system, 1, hb).is_some() =>
            {
                self.armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                self.was_armed |= self.armed;
                self.mode = hb.custom_mode;
                if self.armed && self.modes.last() != Some(&self.mode) {
                    self.modes.push(self.mode);
                }
            }
            MavMessage::SYS_STATUS(s) => {
                self.prearm_ok = s
                    .onboard_control_sensors_health
                    .contains(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK);
            }
            MavMessage::GPS_RAW_INT(g) => {
                self.gps_3d = matches!(
                    g.fix_type,
                    GpsFixType::GPS_FIX_TYPE_3D_FIX
                        | GpsFixType::GPS_FIX_TYPE_DGPS
                        | GpsFixType::GPS_FIX_TYPE_RTK_FLOAT
                        | GpsFixType::GPS_FIX_TYPE_RTK_FIXED
                );
            }
            MavMessage::EKF_STATUS_REPORT(e) => self.ekf = e.flags.bits(),
            MavMessage::EXTENDED_SYS_STATE(e) => {
                self.landed = Some(e.landed_state);
                self.was_in_air |= e.landed_state == MavLandedState::MAV_LANDED_STATE_IN_AIR;
            }
            MavMessage::MISSION_CURRENT(m) => {
                self.current_seq = m.seq;
                if self.armed && self.currents.last() != Some(&m.seq) {
                    self.currents.push(m.seq);
                }
            }
            MavMessage::MISSION_ITEM_REACHED(r) => self.reached.push(r.seq),
            MavMessage::GLOBAL_POSITION_INT(p) if self.armed => self.samples.push(Sample {
                time_boot_ms: p.time_boot_ms,
                lat_deg: f64::from(p.lat) * 1e-7,
                lon_deg: f64::from(p.lon) * 1e-7,
                alt_amsl_m: f64::from(p.alt) * 1e-3,
                rel_alt_m: f64::from(p.relative_alt) * 1e-3,
                current_seq: self.current_seq,
                armed: self.armed,
                mode: self.mode,
                at: std::time::Instant::now(),
            }),
            MavMessage::STATUSTEXT(t) => {
                let text = String::from_utf8_lossy(&t.text[..])
                    .trim_end_matches('\0')
                    .to_string();
                eprintln!("  vehicle: {text}");
                if self.texts.len() == 30 {
                    self.texts.pop_front();
                }
                self.texts.push_back(text);
            }
            MavMessage::TERRAIN_REQUEST(_) => self.terrain_requests += 1,
            MavMessage::TERRAIN_REPORT(r) => {
                self.terrain_report = Some((r.terrain_height, r.pending, r.loaded));
                self.terrain_at
                    .insert((r.lat, r.lon), (r.spacing, r.terrain_height));
            }
            _ => {}
        }
    }

    /// Whether the EKF reports what arming in a GPS mode needs.
    pub fn ekf_ok(&self) -> bool {
        let need = EkfStatusFlags::EKF_ATTITUDE
            | EkfStatusFlags::EKF_VELOCITY_HORIZ
            | EkfStatusFlags::EKF_POS_HORIZ_ABS
            | EkfStatusFlags::EKF_PRED_POS_HORIZ_ABS;
        EkfStatusFlags::from_bits_truncate(self.ekf).contains(need)
    }

    /// What the vehicle last said, for failure messages.
    pub fn said(&self) -> String {
        let texts: Vec<&str> = self.texts.iter().map(String::as_str).collect();
        format!(
            "armed {}, mode {}, prearm {}, gps 3d {}, ekf {:#x}, landed {:?}, current {}; \
             STATUSTEXT: [{}]",
            self.armed,
            self.mode,
            self.prearm_ok,
            self.gps_3d,
            self.ekf,
            self.landed,
            self.current_seq,
            texts.join(" | ")
        )
    }
}

/// A ground station session with a vehicle: the link (whose responder, if any, answers the
/// vehicle's requests) and what the vehicle said.
pub struct Gcs<'a> {
    /// The link.
    pub link: &'a mut Link,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// What it said.
    pub rec: Recorder,
}

impl<'a> Gcs<'a> {
    /// A session over `link`.
    pub fn new(link: &'a mut Link, vehicle: Vehicle) -> Self {
        Gcs {
            link,
            vehicle,
            rec: Recorder::default(),
        }
    }

    /// Receives and records messages until `deadline`.
    pub async fn pump_until(&mut self, deadline: Instant) {
        while self.pump_until_one(deadline).await.is_some() {}
    }

    /// Waits (at most `timeout`) until `done` holds for what the vehicle said.
    pub async fn wait_for(
        &mut self,
        what: &str,
        timeout: Duration,
        done: impl Fn(&Recorder) -> bool,
    ) {
        let deadline = Instant::now() + timeout;
        while !done(&self.rec) {
            assert!(
                Instant::now() < deadline,
                "no {what} within {:.0} s: {}",
                timeout.as_secs_f64(),
                self.rec.said()
            );
            let step = (Instant::now() + Duration::from_millis(200)).min(deadline);
            self.pump_until_one(step).await;
        }
    }

    /// Handles messages until one arrives or `deadline`.
    async fn pump_until_one(&mut self, deadline: Instant) -> Option<MavMessage> {
        let got = self
            .link
            .recv_until(deadline)
            .await
            .unwrap_or_else(|e| panic!("link: {e}; {}", self.rec.said()));
        let (header, msg) = got?;
        self.rec.observe(&self.vehicle, header.system_id, &msg);
        Some(msg)
    }

    /// Sends COMMAND_LONG `command` and returns the vehicle's COMMAND_ACK result (resent every
    /// second, three times at most, while unanswered).
    pub async fn command(&mut self, command: MavCmd, params: [f32; 7]) -> MavResult {
        for confirmation in 0..3u8 {
            let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                target_system: self.vehicle.system,
                target_component: self.vehicle.component,
                command,
                confirmation,
                param1: params[0],
                param2: params[1],
                param3: params[2],
                param4: params[3],
                param5: params[4],
                param6: params[5],
                param7: params[6],
            });
            self.link.send(&msg).await.expect("send a command");
            let deadline = Instant::now() + Duration::from_secs(1);
            while let Some(msg) = self.pump_until_one(deadline).await {
                if let MavMessage::COMMAND_ACK(ack) = msg {
                    if ack.command == command {
                        return ack.result;
                    }
                }
            }
        }
        panic!("no COMMAND_ACK for {command:?}: {}", self.rec.said());
    }

    /// Asks for every data stream at 4 Hz (as MAVProxy and QGroundControl do: ArduPilot sends its
    /// TERRAIN_REQUESTs only then) and positions at 10 Hz, landed state at 2 Hz (simulated time).
    /// REQUEST_DATA_STREAM is deprecated in MAVLink but is what those ground stations send.
    #[allow(deprecated)]
    pub async fn request_streams(&mut self) {
        let msg = MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
            target_system: self.vehicle.system,
            target_component: self.vehicle.component,
            req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
            req_message_rate: 4,
            start_stop: 1,
        });
        self.link
            .send(&msg)
            .await
            .expect("send REQUEST_DATA_STREAM");
        for (id, interval_us) in [(33.0, 100_000.0), (245.0, 500_000.0)] {
            self.accepted(
                &format!("message interval of {id}"),
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [id, interval_us, 0.0, 0.0, 0.0, 0.0, 0.0],
            )
            .await;
        }
    }

    /// Sets an ArduCopter mode and waits for the heartbeat to show it.
    pub async fn set_mode(&mut self, mode: u32) {
        self.accepted(
            &format!("mode {mode}"),
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, mode as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
        .await;
        self.wait_for("mode change", Duration::from_secs(10), |r| r.mode == mode)
            .await;
    }

    /// Sends a command and asserts that the vehicle accepted it.
    pub async fn accepted(&mut self, what: &str, command: MavCmd, params: [f32; 7]) {
        let r = self.command(command, params).await;
        assert_eq!(
            r,
            MavResult::MAV_RESULT_ACCEPTED,
            "{what}: {}",
            self.rec.said()
        );
    }

    /// Waits for the pre-arm checks, GPS and EKF, switches to GUIDED, arms and starts the
    /// mission (MAV_CMD_MISSION_START switches to AUTO).
    pub async fn arm_and_start(&mut self) {
        self.wait_for("pre-arm checks passing", Duration::from_secs(120), |r| {
            r.prearm_ok && r.gps_3d && r.ekf_ok()
        })
        .await;
        self.set_mode(GUIDED).await;
        self.arm().await;
        self.accepted("mission start", MavCmd::MAV_CMD_MISSION_START, [0.0; 7])
            .await;
        self.wait_for("AUTO", Duration::from_secs(10), |r| r.mode == AUTO)
            .await;
    }

    /// Arms (retried for 60 s at most while refused) and waits for the armed heartbeat.
    pub async fn arm(&mut self) {
        // A check can still fail at the moment of arming (ArduCopter re-runs them; PX4 waits for
        // its estimator): try again for a while, as a pilot would.
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let r = self
                .command(
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                )
                .await;
            if r == MavResult::MAV_RESULT_ACCEPTED {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "arming refused ({r:?}): {}",
                self.rec.said()
            );
            self.pump_until(Instant::now() + Duration::from_secs(1))
                .await;
        }
        self.wait_for("armed heartbeat", Duration::from_secs(10), |r| r.armed)
            .await;
    }

    /// Sends `checks` (TERRAIN_CHECKs) every 2 s until the vehicle reports terrain at each of
    /// their positions (`timeout` at most): it then holds the terrain the mission flies over.
    pub async fn wait_for_terrain(&mut self, checks: &[MavMessage], timeout: Duration) {
        let deadline = Instant::now() + timeout;
        let positions: Vec<(i32, i32)> = checks
            .iter()
            .filter_map(|m| match m {
                MavMessage::TERRAIN_CHECK(c) => Some((c.lat, c.lon)),
                _ => None,
            })
            .collect();
        loop {
            let missing: Vec<_> = positions
                .iter()
                .filter(|p| {
                    self.rec
                        .terrain_at
                        .get(p)
                        .is_none_or(|(spacing, _)| *spacing == 0)
                })
                .collect();
            if missing.is_empty() {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "the vehicle has no terrain at {} of {} mission positions after {:.0} s \
                 ({} TERRAIN_REQUESTs; last report {:?}): {}",
                missing.len(),
                positions.len(),
                timeout.as_secs_f64(),
                self.rec.terrain_requests,
                self.rec.terrain_report,
                self.rec.said()
            );
            for check in checks {
                self.link.send(check).await.expect("send TERRAIN_CHECK");
            }
            self.pump_until(Instant::now() + Duration::from_secs(2))
                .await;
        }
    }

    /// Sends `checks` (TERRAIN_CHECKs) every second until a TERRAIN_REPORT says no terrain is
    /// pending (`timeout` at most): every block the vehicle wants is loaded.
    pub async fn wait_for_nothing_pending(&mut self, checks: &[MavMessage], timeout: Duration) {
        let deadline = Instant::now() + timeout;
        while self
            .rec
            .terrain_report
            .is_none_or(|(_, pending, _)| pending != 0)
        {
            assert!(
                Instant::now() < deadline,
                "terrain still pending after {:.0} s: {:?} (height, pending, loaded), {} TERRAIN_REQUESTs",
                timeout.as_secs_f64(),
                self.rec.terrain_report,
                self.rec.terrain_requests
            );
            for c in checks {
                self.link.send(c).await.expect("send TERRAIN_CHECK");
            }
            self.pump_until(Instant::now() + Duration::from_secs(1))
                .await;
        }
    }

    /// Records the flight until the vehicle has been in the air, landed and disarmed
    /// (`timeout` of wall time at most).
    pub async fn record_until_disarmed(&mut self, timeout: Duration) {
        self.wait_for("landing and disarm", timeout, |r| {
            r.was_armed && r.was_in_air && !r.armed
        })
        .await;
    }
}
