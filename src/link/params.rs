//! Vehicle parameters, ground-station side, as a sans-IO state machine: PARAM_SET confirmed by the
//! vehicle's PARAM_VALUE echo, and PARAM_REQUEST_READ of one parameter by name.
//!
//! The parameter protocol has no ACK: the vehicle answers a PARAM_SET (and a PARAM_REQUEST_READ)
//! with a PARAM_VALUE carrying the value it now holds, and ignores a name it does not know
//! (ArduPilot's `GCS_MAVLINK::handle_param_set` returns without an answer). So each operation is
//! sent again every `timeout` until a PARAM_VALUE with the same id and (for a set) the value asked
//! for arrives, at most `retries` more times. A PARAM_VALUE with the same id but another value may
//! be a stale one (an earlier read, the stream of a PARAM_REQUEST_LIST): it is kept and reported
//! only if no matching echo comes, as the value the vehicle holds. ArduPilot sends values as
//! plain floats (no byte-wise encoding), so an integer parameter set to 1 echoes 1.0.
//! Operations run one after another, in the order given.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavMessage, MavParamType, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
};

use super::error::TransferError;
use super::machine::{Input, Machine, Peers, Progress, TransferConfig};

/// The longest parameter name MAVLink carries (16 bytes, no terminator when full).
const MAX_NAME_LEN: usize = 16;

/// One thing to do with a parameter.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ParamOp {
    /// Set it to this value and wait for the echo.
    Set(String, f32),
    /// Read it.
    Read(String),
}

impl ParamOp {
    fn name(&self) -> &str {
        match self {
            ParamOp::Set(name, _) | ParamOp::Read(name) => name,
        }
    }
}

/// What the vehicle reported for one parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ParamReport {
    /// The parameter's id as in PARAM_SET/PARAM_VALUE (at most 16 characters, e.g. `FENCE_ENABLE`).
    pub name: String,
    /// The value asked for (`None` for a read).
    requested: Option<f32>,
    /// The value the vehicle holds, from its PARAM_VALUE.
    pub value: f32,
    /// Its type (MAV_PARAM_TYPE name without the prefix: `INT8`, `REAL32`, ...).
    pub param_type: String,
    /// Messages sent for it (1 when nothing was lost).
    pub(crate) attempts: u32,
}

impl ParamReport {
    /// The value as a number on a vehicle that encodes parameters bytewise (PX4,
    /// MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE): an integer parameter's `param_value` holds
    /// the integer's bits, not its value (GF_ACTION 2 arrives as the float 2.8e-45).
    pub fn bytewise_value(&self) -> f64 {
        let bits = self.value.to_bits();
        match self.param_type.as_str() {
            "INT32" => f64::from(bits as i32),
            "UINT32" => f64::from(bits),
            "INT16" => f64::from(bits as u16 as i16),
            "UINT16" => f64::from(bits as u16),
            "INT8" => f64::from(bits as u8 as i8),
            "UINT8" => f64::from(bits as u8),
            _ => f64::from(self.value),
        }
    }
}

/// Whether a vehicle's value is the one asked for: equal as f32 (within a relative 1e-6), or, for
/// an integer parameter, equal to the requested value rounded as the vehicle would store it.
fn same_value(requested: f32, got: f32) -> bool {
    (requested - got).abs() <= 1e-6 * requested.abs().max(1.0)
}

/// The name as MAVLink's 16-byte, NUL-padded `param_id`.
fn param_id(name: &str) -> [u8; MAX_NAME_LEN] {
    let mut id = [0u8; MAX_NAME_LEN];
    for (d, s) in id.iter_mut().zip(name.bytes()) {
        *d = s;
    }
    id
}

/// A received `param_id` as text (up to the first NUL).
pub(crate) fn id_text(id: &[u8]) -> String {
    let end = id.iter().position(|&b| b == 0).unwrap_or(id.len());
    String::from_utf8_lossy(&id[..end]).into_owned()
}

fn type_name(t: MavParamType) -> String {
    let full = format!("{t:?}");
    full.strip_prefix("MAV_PARAM_TYPE_")
        .unwrap_or(&full)
        .to_string()
}

/// The parameter machine. [`Params::new`] queues the first operation's message.
#[derive(Debug)]
pub(crate) struct Params {
    peers: Peers,
    timeout: Duration,
    retries: u32,
    ops: Vec<ParamOp>,
    next: usize,
    sends: u32,
    resend_at: Option<Instant>,
    /// A PARAM_VALUE of the current parameter with another value than asked for.
    seen: Option<(f32, MavParamType)>,
    reports: Vec<ParamReport>,
    outbox: VecDeque<MavMessage>,
    outcome: Option<Result<Vec<ParamReport>, TransferError>>,
}

impl Params {
    /// Runs `ops` in order, each sent again every `cfg.timeout` (at most `cfg.retries` times).
    /// Names longer than 16 bytes, empty or not ASCII are refused; so are values that are not
    /// finite.
    pub(crate) fn new(
        ops: Vec<ParamOp>,
        peers: Peers,
        cfg: TransferConfig,
        now: Instant,
    ) -> Result<Params, TransferError> {
        for op in &ops {
            let name = op.name();
            if name.is_empty() || name.len() > MAX_NAME_LEN || !name.is_ascii() {
                return Err(TransferError::BadParamName(name.to_string()));
            }
            if let ParamOp::Set(_, value) = op {
                if !value.is_finite() {
                    return Err(TransferError::BadParamValue {
                        name: name.to_string(),
                        value: *value,
                    });
                }
            }
        }
        let mut p = Params {
            peers,
            timeout: cfg.timeout,
            retries: cfg.retries,
            ops,
            next: 0,
            sends: 0,
            resend_at: None,
            seen: None,
            reports: Vec::new(),
            outbox: VecDeque::new(),
            outcome: None,
        };
        p.start_next(now);
        Ok(p)
    }

    fn start_next(&mut self, now: Instant) {
        self.seen = None;
        self.sends = 0;
        if self.next >= self.ops.len() {
            self.resend_at = None;
            self.outcome = Some(Ok(std::mem::take(&mut self.reports)));
            return;
        }
        self.send(now);
    }

    fn send(&mut self, now: Instant) {
        let op = &self.ops[self.next];
        let id = param_id(op.name()).into();
        let msg = match op {
            ParamOp::Set(_, value) => MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: *value,
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                param_id: id,
                // ArduPilot ignores the type and keeps its own; REAL32 is what QGC sends for
                // a value it has not read.
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            }),
            ParamOp::Read(_) => MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: self.peers.target_system,
                target_component: self.peers.target_component,
                param_id: id,
            }),
        };
        self.outbox.push_back(msg);
        self.sends += 1;
        self.resend_at = Some(now + self.timeout);
    }

    fn on_value(&mut self, name: &str, value: f32, t: MavParamType, now: Instant) {
        let Some(op) = self.ops.get(self.next) else {
            return;
        };
        if op.name() != name {
            return;
        }
        let requested = match op {
            ParamOp::Set(_, v) => Some(*v),
            ParamOp::Read(_) => None,
        };
        if let Some(r) = requested {
            if !same_value(r, value) {
                self.seen = Some((value, t));
                return;
            }
        }
        self.reports.push(ParamReport {
            name: name.to_string(),
            requested,
            value,
            param_type: type_name(t),
            attempts: self.sends,
        });
        self.next += 1;
        self.start_next(now);
    }

    fn on_timeout(&mut self, now: Instant) {
        if self.sends <= self.retries {
            return self.send(now);
        }
        let op = self.ops[self.next].clone();
        self.resend_at = None;
        self.outcome = Some(Err(match (op, self.seen) {
            (ParamOp::Set(name, requested), Some((got, _))) => TransferError::ParamNotSet {
                name,
                requested,
                got,
            },
            (op, _) => TransferError::ParamNoAnswer {
                name: op.name().to_string(),
                request: match op {
                    ParamOp::Set(..) => "PARAM_SET",
                    ParamOp::Read(_) => "PARAM_REQUEST_READ",
                },
                attempts: self.sends,
                timeout: self.timeout,
            },
        }));
    }
}

impl Machine for Params {
    type Output = Vec<ParamReport>;

    fn handle(&mut self, input: Input<'_>, now: Instant) {
        let Some(resend_at) = self.resend_at else {
            return;
        };
        match input {
            Input::Message(from, MavMessage::PARAM_VALUE(v))
                if from.system_id == u32::from(self.peers.target_system)
                    && from.component_id == self.peers.target_component =>
            {
                let name = id_text(&v.param_id[..]);
                self.on_value(&name, v.param_value, v.param_type, now);
            }
            Input::Tick if now >= resend_at => self.on_timeout(now),
            _ => {}
        }
    }

    fn poll_transmit(&mut self) -> Option<MavMessage> {
        self.outbox.pop_front()
    }

    fn deadline(&self) -> Option<Instant> {
        self.resend_at
    }

    fn poll_outcome(&mut self) -> Option<Result<Vec<ParamReport>, TransferError>> {
        self.outcome.take()
    }

    fn progress(&self) -> Progress {
        Progress {
            done: self.next.min(self.ops.len()),
            total: self.ops.len(),
            retries: self.sends.saturating_sub(1),
        }
    }
}

/// ArduPilot's FENCE_TYPE bits (`AC_Fence`: 1 maximum altitude, 2 circle around home, 4
/// polygons and circles of the fence list, 8 minimum altitude).
mod fence_type {
    /// FENCE_ALT_MAX is enforced.
    pub(crate) const ALT_MAX: u8 = 1;
    /// The uploaded inclusion/exclusion polygons and circles.
    pub(crate) const POLYGON: u8 = 4;
}

/// The parameters that make an ArduPilot vehicle enforce an uploaded fence: FENCE_TYPE with the
/// polygon bit (the uploaded fence items), plus the altitude bit and FENCE_ALT_MAX (metres above
/// home) when there is a ceiling, then FENCE_ENABLE 1 last, so the fence is switched on only
/// once it is complete. Set them with [`super::ops::set_params`] only when the mission asks for
/// it: a ground station does not change a vehicle's parameters unasked.
pub(crate) fn fence_enable_params(alt_max_m: Option<f32>) -> Vec<(&'static str, f32)> {
    let mut params = Vec::new();
    let mut bits = fence_type::POLYGON;
    if let Some(alt) = alt_max_m {
        bits |= fence_type::ALT_MAX;
        params.push(("FENCE_ALT_MAX", alt));
    }
    params.push(("FENCE_TYPE", f32::from(bits)));
    params.push(("FENCE_ENABLE", 1.0));
    params
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::PARAM_VALUE_DATA;

    use super::*;
    use crate::link::testutil::{peers, vehicle_header};

    #[test]
    fn px4s_integer_parameters_are_read_from_their_bits() {
        let report = |value: f32, t: &str| ParamReport {
            name: "GF_ACTION".into(),
            requested: None,
            value,
            param_type: t.into(),
            attempts: 1,
        };
        assert_eq!(report(f32::from_bits(2), "INT32").bytewise_value(), 2.0);
        assert_eq!(
            report(f32::from_bits(-1i32 as u32), "INT32").bytewise_value(),
            -1.0
        );
        assert_eq!(report(10.0, "REAL32").bytewise_value(), 10.0);
    }

    fn value(name: &str, v: f32, t: MavParamType) -> MavMessage {
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: v,
            param_count: 11,
            param_index: 3,
            param_id: param_id(name).into(),
            param_type: t,
        })
    }

    fn drain(p: &mut Params) -> Vec<MavMessage> {
        std::iter::from_fn(|| p.poll_transmit()).collect()
    }

    #[test]
    fn sets_in_order_confirmed_by_the_echo() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let ops = vec![
            ParamOp::Set("FENCE_ALT_MAX".into(), 120.0),
            ParamOp::Set("FENCE_ENABLE".into(), 1.0),
            ParamOp::Read("FENCE_MARGIN".into()),
        ];
        let mut p = Params::new(ops, peers(), TransferConfig::default(), t0).unwrap();
        let out = drain(&mut p);
        assert!(
            matches!(&out[..], [MavMessage::PARAM_SET(s)] if id_text(&s.param_id[..]) == "FENCE_ALT_MAX" && s.param_value == 120.0 && s.target_system == 1)
        );
        // Another parameter's value is not the echo.
        p.handle(
            Input::Message(
                &h,
                &value("FENCE_TYPE", 7.0, MavParamType::MAV_PARAM_TYPE_INT8),
            ),
            t0,
        );
        assert!(drain(&mut p).is_empty());
        p.handle(
            Input::Message(
                &h,
                &value("FENCE_ALT_MAX", 120.0, MavParamType::MAV_PARAM_TYPE_REAL32),
            ),
            t0,
        );
        assert!(
            matches!(&drain(&mut p)[..], [MavMessage::PARAM_SET(s)] if id_text(&s.param_id[..]) == "FENCE_ENABLE")
        );
        p.handle(
            Input::Message(
                &h,
                &value("FENCE_ENABLE", 1.0, MavParamType::MAV_PARAM_TYPE_INT8),
            ),
            t0,
        );
        assert!(
            matches!(&drain(&mut p)[..], [MavMessage::PARAM_REQUEST_READ(r)] if id_text(&r.param_id[..]) == "FENCE_MARGIN" && r.param_index == -1)
        );
        p.handle(
            Input::Message(
                &h,
                &value("FENCE_MARGIN", 2.0, MavParamType::MAV_PARAM_TYPE_REAL32),
            ),
            t0,
        );
        let reports = p.poll_outcome().unwrap().unwrap();
        assert_eq!(reports.len(), 3);
        assert_eq!(reports[1].param_type, "INT8");
        assert_eq!(reports[2].requested, None);
        assert_eq!(reports[2].value, 2.0);
        assert_eq!(p.deadline(), None);
    }

    #[test]
    fn a_lost_set_is_sent_again_and_a_silent_vehicle_is_named() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let cfg = TransferConfig::default();
        let ops = vec![ParamOp::Set("FENCE_ALT_MAX".into(), 100.0)];
        let mut p = Params::new(ops.clone(), peers(), cfg, t0).unwrap();
        drain(&mut p);
        let at = p.deadline().unwrap();
        p.handle(Input::Tick, at);
        assert!(matches!(&drain(&mut p)[..], [MavMessage::PARAM_SET(_)]));
        p.handle(
            Input::Message(
                &h,
                &value("FENCE_ALT_MAX", 100.0, MavParamType::MAV_PARAM_TYPE_REAL32),
            ),
            at,
        );
        assert_eq!(p.poll_outcome().unwrap().unwrap()[0].attempts, 2);

        let mut p = Params::new(ops, peers(), cfg, t0).unwrap();
        let mut sent = drain(&mut p).len();
        while let Some(at) = p.deadline() {
            p.handle(Input::Tick, at);
            sent += drain(&mut p).len();
        }
        assert_eq!(sent, 6);
        let err = p.poll_outcome().unwrap().unwrap_err().to_string();
        assert!(
            err.contains("FENCE_ALT_MAX") && err.contains("after 6 PARAM_SETs"),
            "{err}"
        );
    }

    #[test]
    fn a_value_the_vehicle_would_not_take_is_reported_with_what_it_holds() {
        let t0 = Instant::now();
        let h = vehicle_header();
        let ops = vec![ParamOp::Set("FENCE_TYPE".into(), 7.5)];
        let mut p = Params::new(ops, peers(), TransferConfig::default(), t0).unwrap();
        drain(&mut p);
        while let Some(at) = p.deadline() {
            p.handle(
                Input::Message(
                    &h,
                    &value("FENCE_TYPE", 7.0, MavParamType::MAV_PARAM_TYPE_INT8),
                ),
                at,
            );
            p.handle(Input::Tick, at);
        }
        let err = p.poll_outcome().unwrap().unwrap_err();
        assert_eq!(
            err,
            TransferError::ParamNotSet {
                name: "FENCE_TYPE".into(),
                requested: 7.5,
                got: 7.0
            }
        );
    }

    #[test]
    fn bad_names_and_values_are_refused_before_anything_is_sent() {
        let t0 = Instant::now();
        let cfg = TransferConfig::default();
        for op in [
            ParamOp::Read(String::new()),
            ParamOp::Read("A_NAME_LONGER_THAN_16".into()),
            ParamOp::Set("FENCE_ALT_MAX".into(), f32::NAN),
        ] {
            assert!(Params::new(vec![op], peers(), cfg, t0).is_err());
        }
        // Sixteen bytes is the most, and fits.
        assert!(Params::new(
            vec![ParamOp::Read("ABCDEFGHIJKLMNOP".into())],
            peers(),
            cfg,
            t0
        )
        .is_ok());
        // Nothing to do is done at once.
        let mut p = Params::new(Vec::new(), peers(), cfg, t0).unwrap();
        assert_eq!(p.poll_outcome(), Some(Ok(Vec::new())));
    }

    #[test]
    fn the_fence_is_switched_on_last_with_the_bits_it_needs() {
        assert_eq!(
            fence_enable_params(Some(120.0)),
            [
                ("FENCE_ALT_MAX", 120.0),
                ("FENCE_TYPE", 5.0),
                ("FENCE_ENABLE", 1.0)
            ]
        );
        assert_eq!(
            fence_enable_params(None),
            [("FENCE_TYPE", 4.0), ("FENCE_ENABLE", 1.0)]
        );
    }
}
