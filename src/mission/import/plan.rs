//! The QGroundControl `.plan` parser.
//!
//! Reads `fileType: "Plan"` documents: `mission.plannedHomePosition` (`[lat, lon, alt]`) becomes item 0
//! (MAV_FRAME_GLOBAL NAV_WAYPOINT, current), `mission.items[k]` becomes seq `k + 1`. Items must be
//! `SimpleItem`s with `command`, `frame` and `params` (7 numbers or `null` for NaN; QGC's older form
//! with 4 params and a `coordinate` array is accepted); `autoContinue` defaults to true. Complex items
//! (surveys, corridor scans, landing patterns) are refused with their index: QGC must expand them first
//! (upload the plan, or save it as `.waypoints`). Geofence and rally points are read by
//! [`super::parse_plan_fence`].

use serde_json::{Map, Value};

use super::ImportError;
use crate::escape::quote_input;
use crate::mission::validate::{has_location, nan_means_default, validate_item, Field};
use crate::mission::{Command, Frame, MissionItem};

pub(super) fn bad(key: impl Into<String>, reason: impl Into<String>) -> ImportError {
    ImportError::Plan {
        key: key.into(),
        reason: reason.into(),
    }
}

pub(super) fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn get<'a>(obj: &'a Map<String, Value>, path: &str, key: &str) -> Result<&'a Value, ImportError> {
    obj.get(key)
        .ok_or_else(|| bad(format!("{path}.{key}"), "missing"))
}

pub(super) fn object<'a>(v: &'a Value, key: &str) -> Result<&'a Map<String, Value>, ImportError> {
    v.as_object()
        .ok_or_else(|| bad(key, format!("expected an object, found {}", kind(v))))
}

pub(super) fn number(v: &Value, key: &str) -> Result<f64, ImportError> {
    v.as_f64()
        .ok_or_else(|| bad(key, format!("expected a number, found {}", kind(v))))
}

/// A number, or `None` for `null` (QGC writes NaN as `null`).
fn number_or_null(v: &Value, key: &str) -> Result<Option<f64>, ImportError> {
    match v {
        Value::Null => Ok(None),
        _ => number(v, key).map(Some),
    }
}

const PARAM_NAMES: [&str; 7] = [
    "param 1",
    "param 2",
    "param 3",
    "param 4",
    "latitude (param 5)",
    "longitude (param 6)",
    "altitude (param 7)",
];

/// What a `null` param `i` (0-based) of `command` stands for: NaN where MAVLink gives NaN a
/// meaning, 0 in the unused position fields of a command without a position (MAVLink carries 0
/// there); anywhere else it is an error, never a silent zero.
fn null_param(command: Command, i: usize, key: &str) -> Result<f64, ImportError> {
    if nan_means_default(command, i + 1) {
        return Ok(f64::NAN);
    }
    if i >= 4 && !has_location(command) {
        return Ok(0.0);
    }
    let why = if i >= 4 {
        format!(
            "{} is null, but {} needs a position: give latitude, longitude and altitude",
            PARAM_NAMES[i],
            command.name()
        )
    } else {
        format!(
            "{} is null (NaN), which has no meaning for {}",
            PARAM_NAMES[i],
            command.name()
        )
    };
    Err(bad(key, why))
}

fn integer<T: TryFrom<u64>>(v: &Value, key: &str, what: &str) -> Result<T, ImportError> {
    v.as_u64()
        .and_then(|n| T::try_from(n).ok())
        .ok_or_else(|| bad(key, format!("expected {what}, found {v}")))
}

fn triple(v: &Value, key: &str) -> Result<[f64; 3], ImportError> {
    let a = v.as_array().ok_or_else(|| {
        bad(
            key,
            format!(
                "expected [latitude, longitude, altitude], found {}",
                kind(v)
            ),
        )
    })?;
    if a.len() != 3 {
        return Err(bad(
            key,
            format!(
                "expected [latitude, longitude, altitude], found {} values",
                a.len()
            ),
        ));
    }
    Ok([
        number(&a[0], &format!("{key}[0]"))?,
        number(&a[1], &format!("{key}[1]"))?,
        number(&a[2], &format!("{key}[2]"))?,
    ])
}

/// Parses a QGroundControl `.plan` into items (seq 0 = home from `plannedHomePosition`).
pub fn parse_plan(text: &str) -> Result<Vec<MissionItem>, ImportError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let doc: Value = serde_json::from_str(text).map_err(|e| ImportError::Json(e.to_string()))?;
    let root = object(&doc, "(document)")?;
    match root.get("fileType") {
        Some(Value::String(s)) if s == "Plan" => {}
        Some(v) => return Err(bad("fileType", format!("expected \"Plan\", found {v}"))),
        None => return Err(bad("fileType", "missing: not a QGroundControl plan")),
    }
    let mission = object(get(root, "(document)", "mission")?, "mission")?;
    let home = triple(
        get(mission, "mission", "plannedHomePosition")?,
        "mission.plannedHomePosition",
    )?;
    let home_item = MissionItem::home(home[0], home[1], home[2] as f32);
    validate_item(&home_item).map_err(|r| bad("mission.plannedHomePosition", r.to_string()))?;
    let list = get(mission, "mission", "items")?;
    let list = list.as_array().ok_or_else(|| {
        bad(
            "mission.items",
            format!("expected an array, found {}", kind(list)),
        )
    })?;
    if list.len() >= usize::from(u16::MAX) {
        return Err(bad(
            "mission.items",
            format!("{} items: more than MAVLink can count", list.len()),
        ));
    }

    let mut items = Vec::with_capacity(list.len() + 1);
    items.push(home_item);
    for (k, v) in list.iter().enumerate() {
        items.push(plan_item(k, v)?);
    }
    Ok(items)
}

/// Item `k` of `mission.items` (seq `k + 1`), validated as an upload would.
fn plan_item(k: usize, v: &Value) -> Result<MissionItem, ImportError> {
    let path = format!("mission.items[{k}]");
    let obj = object(v, &path)?;
    match obj.get("type") {
        Some(Value::String(t)) if t == "SimpleItem" => {}
        Some(Value::String(t)) if t == "ComplexItem" => {
            let which = obj
                .get("complexItemType")
                .and_then(Value::as_str)
                .unwrap_or("unknown");
            return Err(bad(
                format!("{path}.type"),
                format!("complex item `{}` is not supported: let QGroundControl expand it (save the plan as .waypoints)", quote_input(which, 40)),
            ));
        }
        Some(t) => {
            return Err(bad(
                format!("{path}.type"),
                format!("expected \"SimpleItem\", found {t}"),
            ))
        }
        None => return Err(bad(format!("{path}.type"), "missing")),
    }
    let command = Command(integer(
        get(obj, &path, "command")?,
        &format!("{path}.command"),
        "a MAV_CMD number",
    )?);
    let frame = Frame(integer(
        get(obj, &path, "frame")?,
        &format!("{path}.frame"),
        "a MAV_FRAME number",
    )?);
    let autocontinue = match obj.get("autoContinue") {
        None => true,
        Some(Value::Bool(b)) => *b,
        Some(v) => {
            return Err(bad(
                format!("{path}.autoContinue"),
                format!("expected true or false, found {v}"),
            ))
        }
    };
    let pkey = format!("{path}.params");
    let (p, with_coordinate) = params(obj, &path, &pkey, command)?;
    let item = MissionItem {
        seq: u16::try_from(k + 1).map_err(|_| {
            bad(
                "mission.items",
                format!("item {k}: more than MAVLink can count"),
            )
        })?,
        frame,
        command,
        current: false,
        autocontinue,
        params: [p[0] as f32, p[1] as f32, p[2] as f32, p[3] as f32],
        lat_deg: p[4],
        lon_deg: p[5],
        alt_m: p[6] as f32,
    };
    if let Err(problem) = validate_item(&item) {
        let key = match problem.field() {
            Field::Frame => format!("{path}.frame"),
            Field::Command => format!("{path}.command"),
            Field::Param(i) if with_coordinate && i >= 5 => {
                format!("{path}.coordinate[{}]", i - 5)
            }
            Field::Param(i) => format!("{pkey}[{}]", i - 1),
        };
        return Err(bad(key, problem.to_string()));
    }
    Ok(item)
}

/// An item's seven params (param 1-4, latitude, longitude, altitude; a null where MAVLink gives
/// it a meaning), and whether they came as four params and a `coordinate`.
fn params(
    obj: &serde_json::Map<String, Value>,
    path: &str,
    pkey: &str,
    command: Command,
) -> Result<([f64; 7], bool), ImportError> {
    let params = get(obj, path, "params")?;
    let params = params.as_array().ok_or_else(|| {
        bad(
            pkey,
            format!("expected an array of 7 numbers, found {}", kind(params)),
        )
    })?;
    let mut given: [Option<f64>; 7] = [None; 7];
    let with_coordinate = params.len() == 4;
    match params.len() {
        7 => {
            for (i, v) in params.iter().enumerate() {
                given[i] = number_or_null(v, &format!("{pkey}[{i}]"))?;
            }
        }
        // QGC's older items: 4 params and a coordinate.
        4 if obj.contains_key("coordinate") => {
            for (i, v) in params.iter().enumerate() {
                given[i] = number_or_null(v, &format!("{pkey}[{i}]"))?;
            }
            let c = triple(get(obj, path, "coordinate")?, &format!("{path}.coordinate"))?;
            for (g, v) in given[4..].iter_mut().zip(c) {
                *g = Some(v);
            }
        }
        n => {
            return Err(bad(
                pkey,
                format!("expected 7 values (param 1-4, latitude, longitude, altitude), found {n}"),
            ))
        }
    }
    let mut p = [0f64; 7];
    for (i, g) in given.iter().enumerate() {
        p[i] = match g {
            Some(v) => *v,
            None => null_param(command, i, &format!("{pkey}[{i}]"))?,
        };
    }
    Ok((p, with_coordinate))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const QGC: &str = r#"{
        "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
        "mission": {
            "cruiseSpeed": 15, "firmwareType": 3, "hoverSpeed": 5, "vehicleType": 2, "version": 2,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [47.3977419, 8.5455938, 488.1],
            "items": [
                {"AMSLAltAboveTerrain": null, "Altitude": 50, "AltitudeMode": 1, "autoContinue": true,
                 "command": 22, "doJumpId": 1, "frame": 3,
                 "params": [0, 0, 0, null, 47.3977419, 8.5455938, 50], "type": "SimpleItem"},
                {"autoContinue": true, "command": 178, "doJumpId": 2, "frame": 2,
                 "params": [1, 8, -1, 0, 0, 0, 0], "type": "SimpleItem"},
                {"autoContinue": true, "command": 16, "frame": 3, "coordinate": [47.398, 8.546, 60],
                 "params": [0, 0, 0, 0], "type": "SimpleItem"}
            ]
        }
    }"#;

    #[test]
    fn reads_qgc_plans() {
        let items = parse_plan(QGC).unwrap();
        assert_eq!(items.len(), 4);
        assert_eq!(
            (items[0].seq, items[0].frame, items[0].current),
            (0, Frame::GLOBAL, true)
        );
        assert_eq!(items[0].alt_m, 488.1);
        assert_eq!(items[1].command, Command::NAV_TAKEOFF);
        assert!(items[1].params[3].is_nan());
        assert_eq!(items[2].params, [1.0, 8.0, -1.0, 0.0]);
        assert_eq!(
            (items[3].seq, items[3].lat_deg, items[3].alt_m),
            (3, 47.398, 60.0)
        );
    }

    #[test]
    fn errors_name_the_item_and_key() {
        let e = parse_plan(&QGC.replace("\"command\": 178", "\"command\": \"speed\"")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "mission.items[1].command: expected a MAV_CMD number, found \"speed\""
        );
        let e = parse_plan(&QGC.replace("[1, 8, -1, 0, 0, 0, 0]", "[1, 8]")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("mission.items[1].params: expected 7 values"),
            "{e}"
        );
        let e = parse_plan(&QGC.replace(
            "\"SimpleItem\"}",
            "\"ComplexItem\", \"complexItemType\": \"survey\"}",
        ))
        .unwrap_err();
        assert!(e.to_string().contains("complex item `survey`"), "{e}");
        let e = parse_plan(&QGC.replace("\"Plan\"", "\"Mission\"")).unwrap_err();
        assert!(e.to_string().starts_with("fileType"), "{e}");
        let e =
            parse_plan(&QGC.replace("[47.3977419, 8.5455938, 488.1]", "[47.3977419, 8.5455938]"))
                .unwrap_err();
        assert!(
            e.to_string().starts_with("mission.plannedHomePosition"),
            "{e}"
        );
        let e = parse_plan("{\"fileType\": \"Plan\",").unwrap_err();
        assert!(
            matches!(e, ImportError::Json(ref m) if m.contains("line 1")),
            "{e}"
        );
        let e = parse_plan(&QGC.replace("47.398, 8.546", "147.398, 8.546")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("mission.items[2].coordinate[0]: latitude"),
            "{e}"
        );
    }

    #[test]
    fn a_null_position_is_an_error_naming_the_param() {
        let e = parse_plan(&QGC.replace(
            "[0, 0, 0, null, 47.3977419, 8.5455938, 50]",
            "[0, 0, 0, null, null, 8.5455938, 50]",
        ))
        .unwrap_err()
        .to_string();
        assert_eq!(e, "mission.items[0].params[4]: latitude (param 5) is null, but NAV_TAKEOFF needs a position: give latitude, longitude and altitude");
        let e = parse_plan(&QGC.replace(
            "[0, 0, 0, null, 47.3977419, 8.5455938, 50]",
            "[0, 0, 0, null, 47.3977419, 8.5455938, null]",
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("mission.items[0].params[6]: altitude (param 7) is null"),
            "{e}"
        );
        // A null where MAVLink gives NaN no meaning (DO_CHANGE_SPEED's speed).
        let e = parse_plan(&QGC.replace("[1, 8, -1, 0, 0, 0, 0]", "[1, null, -1, 0, 0, 0, 0]"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "mission.items[1].params[1]: param 2 is null (NaN), which has no meaning for DO_CHANGE_SPEED"
        );
        // Unused coordinates of a command without a position carry 0.
        let items =
            parse_plan(&QGC.replace("[1, 8, -1, 0, 0, 0, 0]", "[1, 8, -1, 0, null, null, null]"))
                .unwrap();
        assert_eq!(
            (items[2].lat_deg, items[2].lon_deg, items[2].alt_m),
            (0.0, 0.0, 0.0)
        );
    }

    #[test]
    fn what_upload_refuses_the_parser_refuses() {
        let e = parse_plan(&QGC.replace("[1, 8, -1, 0, 0, 0, 0]", "[1, 8, -1, 0, 0, 400, 0]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("mission.items[1].params[5]: longitude 400"),
            "{e}"
        );
        let e = parse_plan(&QGC.replace("\"frame\": 2", "\"frame\": 99"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "mission.items[1].frame: frame 99 is not a MAV_FRAME");
    }

    #[test]
    fn quoted_input_is_escaped() {
        let e = parse_plan(&QGC.replace(
            "\"SimpleItem\"}",
            "\"ComplexItem\", \"complexItemType\": \"\\u001b[31mred\"}",
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("complex item `\\u{1b}[31mred`"), "{e}");
        assert!(!e.contains('\u{1b}'));
    }

    proptest! {
        #[test]
        fn never_panics(s in "\\PC*") {
            let _ = parse_plan(&s);
        }

        /// Random JSON values in the item slot.
        #[test]
        fn never_panics_on_odd_items(n in any::<i64>(), f in any::<f64>(), b in any::<bool>(), s in "\\PC{0,8}") {
            for item in [
                format!("{{\"type\": \"SimpleItem\", \"command\": {n}, \"frame\": {n}, \"params\": [{n}, 0, 0, 0, 0, 0, 0]}}"),
                format!("{{\"type\": \"SimpleItem\", \"command\": 16, \"frame\": 0, \"params\": [0, 0, 0, 0, {}, 0, 0], \"autoContinue\": {b}}}", if f.is_finite() { f } else { 0.0 }),
                format!("{{\"type\": {:?}, \"command\": 16}}", s),
                format!("[{n}]"),
            ] {
                let doc = format!("{{\"fileType\": \"Plan\", \"mission\": {{\"plannedHomePosition\": [0, 0, 0], \"items\": [{item}]}}}}");
                let _ = parse_plan(&doc);
            }
        }
    }
}
