//! The simulated vehicle's parameters: a small table with ArduCopter 4.x defaults (the fence, the
//! waypoint speeds, the RTL altitude), served as ArduPilot serves its parameters
//! (`GCS_MAVLINK::handle_param_request_read`, `_set`, `_request_list`):
//!
//! * PARAM_REQUEST_READ by name (`param_index` -1) or by index → PARAM_VALUE; an unknown name or
//!   index gets no answer.
//! * PARAM_SET of a known name stores the value as the parameter's type keeps it (an integer
//!   parameter truncates toward zero and saturates, as C's conversion does) and answers with
//!   PARAM_VALUE of the stored value; an unknown name, or a value that is not finite, is ignored.
//! * PARAM_REQUEST_LIST → every parameter, in index order, with the count.
//!
//! Values travel as plain floats (ArduPilot does not use MAVLink's byte-wise encoding), or, for
//! the PX4 personality, integers bytewise (their bits in `param_value`), as PX4 sends them.

use mavlink::dialects::ardupilotmega::{MavMessage, MavParamType, PARAM_VALUE_DATA};
use mavlink::MavHeader;

use super::vehicle::{Component, Ctx};
use crate::link::params::id_text;

/// One parameter: name, type, value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Param {
    /// The name (at most 16 characters).
    pub(crate) name: &'static str,
    /// How the vehicle stores it.
    pub(crate) param_type: MavParamType,
    /// The value.
    pub(crate) value: f32,
}

const fn param(name: &'static str, param_type: MavParamType, value: f32) -> Param {
    Param {
        name,
        param_type,
        value,
    }
}

/// ArduCopter 4.x defaults (`AC_Fence.cpp`, `AC_WPNav.cpp`, `Parameters.cpp`): the fence off,
/// FENCE_TYPE 7 (altitude, circle, polygon), FENCE_ACTION 1 (RTL or land), a 100 m ceiling, a
/// 300 m circle; waypoint speeds in cm/s; RTL_ALT 15 m in cm; FS_GCS_ENABLE 0 (the GCS
/// failsafe off).
pub(crate) fn ardu_copter_defaults() -> Vec<Param> {
    use MavParamType::{
        MAV_PARAM_TYPE_INT32 as I32, MAV_PARAM_TYPE_INT8 as I8, MAV_PARAM_TYPE_REAL32 as F,
    };
    vec![
        param("FENCE_ENABLE", I8, 0.0),
        param("FENCE_TYPE", I8, 7.0),
        param("FENCE_ACTION", I8, 1.0),
        param("FENCE_ALT_MAX", F, 100.0),
        param("FENCE_ALT_MIN", F, -10.0),
        param("FENCE_MARGIN", F, 2.0),
        param("FENCE_RADIUS", F, 300.0),
        param("WPNAV_SPEED", F, 1000.0),
        param("WPNAV_SPEED_UP", F, 250.0),
        param("WPNAV_SPEED_DN", F, 150.0),
        param("RTL_ALT", I32, 1500.0),
        param("FS_GCS_ENABLE", I8, 0.0),
    ]
}

/// A value as a parameter of type `t` keeps it.
fn stored(t: MavParamType, value: f32) -> f32 {
    match t {
        MavParamType::MAV_PARAM_TYPE_INT8 => f32::from(value as i8),
        MavParamType::MAV_PARAM_TYPE_INT16 => f32::from(value as i16),
        MavParamType::MAV_PARAM_TYPE_INT32 => (value as i32) as f32,
        _ => value,
    }
}

/// The parameter table and its protocol component.
#[derive(Debug, Clone)]
pub(crate) struct ParamServer {
    params: Vec<Param>,
    /// Integer values sent as their bits (PX4's MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).
    bytewise: bool,
    /// PARAM_SETs that changed a value.
    sets: u64,
}

impl Default for ParamServer {
    fn default() -> Self {
        ParamServer::new(ardu_copter_defaults())
    }
}

impl ParamServer {
    /// A table holding `params`.
    pub(crate) fn new(params: Vec<Param>) -> ParamServer {
        ParamServer {
            params,
            bytewise: false,
            sets: 0,
        }
    }

    /// The same, sending integer values bytewise (their bits in `param_value`) as PX4 does, or
    /// as plain floats as ArduPilot does.
    pub(crate) fn bytewise(self, bytewise: bool) -> ParamServer {
        ParamServer { bytewise, ..self }
    }

    /// A parameter's value by name.
    pub(crate) fn get(&self, name: &str) -> Option<f32> {
        self.params.iter().find(|p| p.name == name).map(|p| p.value)
    }

    /// Sets a known parameter as PARAM_SET would; returns the stored value.
    fn set(&mut self, name: &str, value: f32) -> Option<f32> {
        if !value.is_finite() {
            return None;
        }
        let p = self.params.iter_mut().find(|p| p.name == name)?;
        p.value = stored(p.param_type, value);
        self.sets += 1;
        Some(p.value)
    }

    /// Every parameter, in index order.
    pub(crate) fn all(&self) -> &[Param] {
        &self.params
    }

    /// PARAM_SETs applied.
    pub(crate) fn sets(&self) -> u64 {
        self.sets
    }

    fn value_msg(&self, index: usize) -> Option<MavMessage> {
        let p = self.params.get(index)?;
        let mut id = [0u8; 16];
        for (d, s) in id.iter_mut().zip(p.name.bytes()) {
            *d = s;
        }
        let param_value = match p.param_type {
            MavParamType::MAV_PARAM_TYPE_INT32 if self.bytewise => {
                f32::from_bits(p.value as i32 as u32)
            }
            MavParamType::MAV_PARAM_TYPE_INT16 if self.bytewise => {
                f32::from_bits(u32::from(p.value as i16 as u16))
            }
            MavParamType::MAV_PARAM_TYPE_INT8 if self.bytewise => {
                f32::from_bits(u32::from(p.value as i8 as u8))
            }
            _ => p.value,
        };
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value,
            param_count: self.params.len() as u16,
            param_index: index as u16,
            param_id: id.into(),
            param_type: p.param_type,
        }))
    }

    fn index_of(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }
}

/// The value of a bytewise `param_value` of type `t` (an integer's bits; a float as it is).
fn from_bytewise(t: MavParamType, v: f32) -> f32 {
    let bits = v.to_bits();
    match t {
        MavParamType::MAV_PARAM_TYPE_INT32 => bits as i32 as f32,
        MavParamType::MAV_PARAM_TYPE_UINT32 => bits as f32,
        MavParamType::MAV_PARAM_TYPE_INT16 => f32::from(bits as u16 as i16),
        MavParamType::MAV_PARAM_TYPE_UINT16 => f32::from(bits as u16),
        MavParamType::MAV_PARAM_TYPE_INT8 => f32::from(bits as u8 as i8),
        MavParamType::MAV_PARAM_TYPE_UINT8 => f32::from(bits as u8),
        _ => v,
    }
}

fn for_vehicle(ctx: &Ctx<'_>, system: u8, component: u8) -> bool {
    (system == 0 || system == ctx.system) && (component == 0 || component == ctx.component)
}

impl Component for ParamServer {
    fn handle(&mut self, ctx: &mut Ctx<'_>, _from: &MavHeader, msg: &MavMessage) {
        let answer: Vec<MavMessage> = match msg {
            MavMessage::PARAM_REQUEST_READ(r)
                if for_vehicle(ctx, r.target_system, r.target_component) =>
            {
                let index = if r.param_index >= 0 {
                    Some(r.param_index as usize)
                } else {
                    self.index_of(&id_text(&r.param_id[..]))
                };
                index.and_then(|i| self.value_msg(i)).into_iter().collect()
            }
            MavMessage::PARAM_SET(s) if for_vehicle(ctx, s.target_system, s.target_component) => {
                let name = id_text(&s.param_id[..]);
                let value = if self.bytewise {
                    from_bytewise(s.param_type, s.param_value)
                } else {
                    s.param_value
                };
                match self.set(&name, value) {
                    Some(value) => {
                        tracing::info!(%name, value, "sim: parameter set");
                        self.index_of(&name)
                            .and_then(|i| self.value_msg(i))
                            .into_iter()
                            .collect()
                    }
                    None => Vec::new(),
                }
            }
            MavMessage::PARAM_REQUEST_LIST(l)
                if for_vehicle(ctx, l.target_system, l.target_component) =>
            {
                (0..self.params.len())
                    .filter_map(|i| self.value_msg(i))
                    .collect()
            }
            _ => Vec::new(),
        };
        for m in answer {
            ctx.send(m);
        }
    }

    fn tick(&mut self, _ctx: &mut Ctx<'_>) {}

    fn deadline(&self) -> Option<std::time::Instant> {
        None
    }
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;
    use std::time::Instant;

    use mavlink::dialects::ardupilotmega::{
        PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
    };

    use super::*;
    use crate::link::sim::MissionStore;
    use crate::link::testutil::gcs_header;

    fn feed(p: &mut ParamServer, msg: MavMessage) -> Vec<MavMessage> {
        let mut store = MissionStore::new(None);
        let mut out = VecDeque::new();
        let mut ctx = Ctx {
            now: Instant::now(),
            system: 1,
            component: 1,
            store: &mut store,
            out: &mut out,
        };
        p.handle(&mut ctx, &gcs_header(), &msg);
        out.into_iter().collect()
    }

    fn id(name: &str) -> mavlink::types::CharArray<16> {
        name.into()
    }

    fn values(out: &[MavMessage]) -> Vec<(String, f32, u16)> {
        out.iter()
            .filter_map(|m| match m {
                MavMessage::PARAM_VALUE(v) => {
                    Some((id_text(&v.param_id[..]), v.param_value, v.param_index))
                }
                _ => None,
            })
            .collect()
    }

    #[test]
    fn bytewise_integers_travel_as_their_bits_both_ways() {
        let mut p = ParamServer::new(vec![param(
            "GF_ACTION",
            MavParamType::MAV_PARAM_TYPE_INT32,
            2.0,
        )])
        .bytewise(true);
        let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: id("GF_ACTION"),
        });
        let got = values(&feed(&mut p, read));
        assert_eq!(got[0].1.to_bits(), 2, "GF_ACTION 2 sent as the bits of 2");
        let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: f32::from_bits(1),
            target_system: 1,
            target_component: 1,
            param_id: id("GF_ACTION"),
            param_type: MavParamType::MAV_PARAM_TYPE_INT32,
        });
        let got = values(&feed(&mut p, set));
        assert_eq!(p.get("GF_ACTION"), Some(1.0));
        assert_eq!(got[0].1.to_bits(), 1);
    }

    #[test]
    fn reads_sets_and_lists_as_ardupilot_does() {
        let mut p = ParamServer::default();
        let read = |name: &str, index: i16| {
            MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: index,
                target_system: 1,
                target_component: 1,
                param_id: id(name),
            })
        };
        assert_eq!(
            values(&feed(&mut p, read("FENCE_MARGIN", -1))),
            [("FENCE_MARGIN".to_string(), 2.0, 5)]
        );
        assert_eq!(values(&feed(&mut p, read("", 3)))[0].0, "FENCE_ALT_MAX");
        // Unknown names and indexes get no answer.
        assert!(feed(&mut p, read("NO_SUCH_PARAM", -1)).is_empty());
        assert!(feed(&mut p, read("", 99)).is_empty());
        let set = |name: &str, v: f32| {
            MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: v,
                target_system: 1,
                target_component: 1,
                param_id: id(name),
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            })
        };
        assert_eq!(
            values(&feed(&mut p, set("FENCE_ALT_MAX", 120.0))),
            [("FENCE_ALT_MAX".to_string(), 120.0, 3)]
        );
        // An INT8 keeps the integer part.
        assert_eq!(values(&feed(&mut p, set("FENCE_TYPE", 5.7)))[0].1, 5.0);
        assert!(feed(&mut p, set("NO_SUCH_PARAM", 1.0)).is_empty());
        assert!(feed(&mut p, set("FENCE_ENABLE", f32::NAN)).is_empty());
        assert_eq!(p.get("FENCE_ENABLE"), Some(0.0));
        let list = MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        });
        let all = values(&feed(&mut p, list));
        assert_eq!(all.len(), 12);
        assert!(all.iter().enumerate().all(|(i, v)| usize::from(v.2) == i));
        assert!(all.iter().any(|v| v.0 == "WPNAV_SPEED_UP" && v.1 == 250.0));
    }
}
