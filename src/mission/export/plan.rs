//! QGroundControl's `.plan` (JSON), as QGC's `PlanMasterController`, `MissionController`,
//! `SimpleMissionItem` and `MissionItem` save it.
//!
//! ```json
//! {"fileType": "Plan", "version": 1, "groundStation": "antplan",
//!  "mission": {"version": 2, "firmwareType": 3, "vehicleType": 2, "globalPlanAltitudeMode": 2,
//!              "cruiseSpeed": 15, "hoverSpeed": 5, "plannedHomePosition": [lat, lon, alt],
//!              "items": [{"type": "SimpleItem", "command": 22, "frame": 0, "autoContinue": true,
//!                         "doJumpId": 1, "params": [0, 0, 0, 0, lat, lon, alt],
//!                         "Altitude": alt, "AltitudeMode": 2, "AMSLAltAboveTerrain": alt}, ...]},
//!  "geoFence": {"version": 2,
//!               "polygons": [{"inclusion": true, "polygon": [[lat, lon], ...], "version": 1}],
//!               "circles": [{"inclusion": false, "circle": {"center": [lat, lon], "radius": r},
//!                            "version": 1}],
//!               "breachReturn": [lat, lon, alt]},
//!  "rallyPoints": {"version": 2, "points": [[lat, lon, alt], ...]}}
//! ```
//!
//! The fence and rally keys are those QGC's `GeoFenceController::save` (`breachReturn` only when
//! there is a return point), `QGCFencePolygon`/`QGCMapPolygon::saveToJson`,
//! `QGCFenceCircle`/`QGCMapCircle::saveToJson` and `RallyPointController::save` write; rally
//! altitudes are above home, as QGC and ArduPilot keep them.
//!
//! * Home (seq 0) is `plannedHomePosition`, not an item; item `k` of `items` is seq `k + 1`, which is
//!   also its `doJumpId`.
//! * `params` always has 7 entries (param 1-4, latitude, longitude, altitude); NaN is `null`.
//! * Items that carry an altitude also get QGC's `Altitude`, `AltitudeMode` (QGC's `AltMode` enum:
//!   1 relative, 2 absolute, 4 terrain frame) and `AMSLAltAboveTerrain` (the AMSL altitude when known).
//! * `firmwareType` 3 is MAV_AUTOPILOT_ARDUPILOTMEGA, `vehicleType` 2 MAV_TYPE_QUADROTOR.

use std::io::{self, Write};

use serde_json::{json, Value};

use crate::mission::fence::{FencePlan, FenceShape};
use crate::mission::{BuiltMission, Frame, MissionItem};

/// The mission-level fields of a `.plan`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PlanOptions {
    /// MAV_AUTOPILOT of the vehicle (3 = ArduPilot).
    pub(crate) firmware_type: u8,
    /// MAV_TYPE of the vehicle (2 = quadrotor).
    pub(crate) vehicle_type: u8,
    /// QGC's cruise speed (fixed wing), m/s, used for its time estimates.
    pub(crate) cruise_speed_m_s: f64,
    /// QGC's hover speed (multirotor), m/s, used for its time estimates.
    pub(crate) hover_speed_m_s: f64,
    /// Per item (same order as the items), its altitude in metres AMSL when known.
    pub(crate) amsl_alt_m: Vec<Option<f64>>,
    /// The fence and rally points for `geoFence` and `rallyPoints` (empty lists without).
    pub(crate) fence: Option<FencePlan>,
}

impl Default for PlanOptions {
    fn default() -> Self {
        Self {
            firmware_type: 3,
            vehicle_type: 2,
            cruise_speed_m_s: 15.0,
            hover_speed_m_s: 5.0,
            amsl_alt_m: Vec::new(),
            fence: None,
        }
    }
}

impl PlanOptions {
    /// Options for a built mission: its cruise speed (QGC's defaults of 15 and 5 m/s otherwise) and the
    /// AMSL altitude of each item.
    pub(crate) fn for_mission(m: &BuiltMission) -> Self {
        Self {
            cruise_speed_m_s: m.cruise_speed_m_s.unwrap_or(15.0),
            hover_speed_m_s: m.cruise_speed_m_s.unwrap_or(5.0),
            amsl_alt_m: m.info.iter().map(|i| i.alt_amsl_m).collect(),
            ..Self::default()
        }
    }
}

/// A `f32` as the JSON number of its shortest decimal (NaN and infinities as `null`).
pub(crate) fn f32_json(x: f32) -> Value {
    let x = super::no_neg_zero(x);
    format!("{x}")
        .parse::<f64>()
        .ok()
        .and_then(serde_json::Number::from_f64)
        .map_or(Value::Null, Value::Number)
}

fn f64_json(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// QGC's AltMode for an item frame, `None` for frames that are not global.
fn qgc_alt_mode(frame: Frame) -> Option<u8> {
    match frame.canonical() {
        Frame::GLOBAL_RELATIVE_ALT => Some(1),
        Frame::GLOBAL => Some(2),
        Frame::GLOBAL_TERRAIN_ALT => Some(4),
        _ => None,
    }
}

/// `[lat, lon]`.
fn latlon(p: crate::geo::LatLon) -> Value {
    json!([f64_json(p.lat_deg), f64_json(p.lon_deg)])
}

/// The `geoFence` object.
fn geo_fence(f: Option<&FencePlan>) -> Value {
    let mut polygons = Vec::new();
    let mut circles = Vec::new();
    for z in f.map_or(&[][..], |f| &f.zones) {
        match &z.shape {
            FenceShape::Polygon { vertices } => polygons.push(json!({
                "inclusion": z.inclusion,
                "polygon": vertices.iter().map(|v| latlon(*v)).collect::<Vec<_>>(),
                "version": 1,
            })),
            FenceShape::Circle { center, radius_m } => circles.push(json!({
                "circle": {"center": latlon(*center), "radius": f64_json(*radius_m)},
                "inclusion": z.inclusion,
                "version": 1,
            })),
        }
    }
    let mut v = json!({"version": 2, "circles": circles, "polygons": polygons});
    if let Some(r) = f.and_then(|f| f.return_point) {
        // QGC requires an altitude here; ArduPilot's return point has none (FENCE_RET_ALT).
        v["breachReturn"] = json!([f64_json(r.lat_deg), f64_json(r.lon_deg), 0.0]);
    }
    v
}

/// The `rallyPoints` object.
fn rally_points(f: Option<&FencePlan>) -> Value {
    let points: Vec<Value> = f
        .map_or(&[][..], |f| &f.rally)
        .iter()
        .map(|r| {
            json!([
                f64_json(r.position.lat_deg),
                f64_json(r.position.lon_deg),
                f64_json(r.alt_m)
            ])
        })
        .collect();
    json!({"version": 2, "points": points})
}

/// Writes `items` (seq 0 = home) as a QGroundControl `.plan`.
pub(crate) fn write_plan<W: Write + ?Sized>(
    w: &mut W,
    items: &[MissionItem],
    opts: &PlanOptions,
) -> io::Result<()> {
    let (home, rest) = match items.split_first() {
        Some((h, r)) => (
            json!([f64_json(h.lat_deg), f64_json(h.lon_deg), f32_json(h.alt_m)]),
            r,
        ),
        None => (json!([0.0, 0.0, 0.0]), items),
    };
    let mut modes = Vec::new();
    let json_items: Vec<Value> = rest
        .iter()
        .enumerate()
        .map(|(k, it)| {
            let mut params: Vec<Value> = it.params.iter().map(|&p| f32_json(p)).collect();
            params.extend([
                f64_json(it.lat_deg),
                f64_json(it.lon_deg),
                f32_json(it.alt_m),
            ]);
            let mut obj = json!({
                "type": "SimpleItem",
                "command": it.command.0,
                "frame": it.frame.0,
                "autoContinue": it.autocontinue,
                "doJumpId": it.seq,
                "params": params,
            });
            // Items that fly somewhere carry QGC's altitude keys.
            if let (Some(mode), true) = (qgc_alt_mode(it.frame), it.command.0 < 100) {
                modes.push(mode);
                let amsl = opts.amsl_alt_m.get(k + 1).copied().flatten();
                obj["Altitude"] = f32_json(it.alt_m);
                obj["AltitudeMode"] = json!(mode);
                obj["AMSLAltAboveTerrain"] = amsl.map_or(Value::Null, |a| f64_json(super::mm(a)));
            }
            obj
        })
        .collect();
    // QGC's global mode: the items' common mode, or 0 (mixed).
    let global_mode = match modes.split_first() {
        Some((m, others)) if others.iter().all(|o| o == m) => *m,
        Some(_) => 0,
        None => 1,
    };
    let doc = json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "antplan",
        "mission": {
            "version": 2,
            "firmwareType": opts.firmware_type,
            "vehicleType": opts.vehicle_type,
            "globalPlanAltitudeMode": global_mode,
            "cruiseSpeed": f64_json(opts.cruise_speed_m_s),
            "hoverSpeed": f64_json(opts.hover_speed_m_s),
            "plannedHomePosition": home,
            "items": json_items,
        },
        "geoFence": geo_fence(opts.fence.as_ref()),
        "rallyPoints": rally_points(opts.fence.as_ref()),
    });
    serde_json::to_writer_pretty(&mut *w, &doc).map_err(io::Error::other)?;
    w.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_matches_qgc() {
        let home = MissionItem::home(47.1, 8.2, 400.0);
        let wp = MissionItem {
            seq: 1,
            frame: Frame::GLOBAL_RELATIVE_ALT,
            params: [f32::NAN, 2.0, 0.0, 0.0],
            alt_m: 50.3,
            current: false,
            ..home.clone()
        };
        let mut buf = Vec::new();
        write_plan(&mut buf, &[home, wp], &PlanOptions::default()).unwrap();
        let v: Value = serde_json::from_slice(&buf).unwrap();
        assert_eq!(v["fileType"], "Plan");
        assert_eq!(
            v["mission"]["plannedHomePosition"],
            json!([47.1, 8.2, 400.0])
        );
        let it = &v["mission"]["items"][0];
        assert_eq!(it["type"], "SimpleItem");
        assert_eq!(it["doJumpId"], 1);
        assert_eq!(it["params"], json!([null, 2.0, 0.0, 0.0, 47.1, 8.2, 50.3]));
        assert_eq!(it["AltitudeMode"], 1);
        assert_eq!(it["Altitude"], json!(50.3));
        assert_eq!(v["mission"]["globalPlanAltitudeMode"], 1);
    }
}
