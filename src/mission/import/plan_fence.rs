//! The `geoFence` and `rallyPoints` of a QGroundControl `.plan`, as QGC's
//! `GeoFenceController::load` and `RallyPointController::load` read them: `geoFence.version` 2
//! with `polygons` (`{inclusion, polygon: [[lat, lon], ...], version: 1}`), `circles`
//! (`{inclusion, circle: {center: [lat, lon], radius}, version: 1}`) and an optional `breachReturn`
//! `[lat, lon, alt]`; `rallyPoints.version` 2 with `points` `[[lat, lon, alt], ...]` (altitude above
//! home). A `geoFence` of version 1 or without a version is ignored, as QGC ignores it. The zones
//! must make a valid fence ([`FencePlan::validate_geometry`]).

use serde_json::{Map, Value};

use super::plan::{bad, kind, number, object};
use super::ImportError;
use crate::geo::LatLon;
use crate::mission::fence::{FencePlan, FenceShape, FenceZone, RallyPoint};
use crate::mission::{MAX_FENCE_RADIUS_M, MAX_FENCE_VERTICES, MAX_RALLY_POINTS};

/// Most zones read from one file (bounds the work of the checks).
const MAX_ZONES: usize = 1000;

fn array<'a>(v: &'a Value, key: &str) -> Result<&'a Vec<Value>, ImportError> {
    v.as_array()
        .ok_or_else(|| bad(key, format!("expected an array, found {}", kind(v))))
}

fn position(v: &Value, key: &str, with_alt: bool) -> Result<(LatLon, f64), ImportError> {
    let a = array(v, key)?;
    // [lat, lon] (a third value, an altitude, is allowed and ignored where none is needed).
    let ok = if with_alt {
        a.len() == 3
    } else {
        a.len() == 2 || a.len() == 3
    };
    if !ok {
        return Err(bad(
            key,
            format!(
                "expected [latitude, longitude{}]",
                if with_alt { ", altitude" } else { "" }
            ),
        ));
    }
    let lat = number(&a[0], key)?;
    let lon = number(&a[1], key)?;
    if !(lat.abs() <= 90.0 && lon.abs() <= 180.0) {
        return Err(bad(
            key,
            format!("({lat}, {lon}) is not a latitude and longitude"),
        ));
    }
    let alt = if with_alt { number(&a[2], key)? } else { 0.0 };
    if !alt.is_finite() {
        return Err(bad(key, "the altitude is not a number"));
    }
    Ok((
        LatLon {
            lat_deg: lat,
            lon_deg: lon,
        },
        alt,
    ))
}

fn inclusion(o: &Map<String, Value>, key: &str) -> Result<bool, ImportError> {
    match o.get("inclusion") {
        Some(Value::Bool(b)) => Ok(*b),
        Some(v) => Err(bad(
            format!("{key}.inclusion"),
            format!("expected a boolean, found {}", kind(v)),
        )),
        None => Err(bad(format!("{key}.inclusion"), "missing")),
    }
}

/// The fence and rally points of a `.plan`'s text, `None` when it has neither; `margin_m` is the
/// margin to check with (a `.plan` does not hold ArduPilot's FENCE_MARGIN).
pub fn parse_plan_fence(text: &str, margin_m: f64) -> Result<Option<FencePlan>, ImportError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let doc: Value = serde_json::from_str(text).map_err(|e| ImportError::Json(e.to_string()))?;
    let empty = Value::Array(Vec::new());
    let root = object(&doc, "(document)")?;
    let mut plan = FencePlan::empty(margin_m);
    if let Some(g) = root.get("geoFence") {
        let g = object(g, "geoFence")?;
        let version = g.get("version").and_then(Value::as_u64);
        if version.is_some_and(|v| v >= 2) {
            if version != Some(2) {
                return Err(bad("geoFence.version", "QGC writes version 2"));
            }
            let polys = array(g.get("polygons").unwrap_or(&empty), "geoFence.polygons")?;
            let circles = array(g.get("circles").unwrap_or(&empty), "geoFence.circles")?;
            if polys.len() + circles.len() > MAX_ZONES {
                return Err(bad("geoFence", format!("more than {MAX_ZONES} zones")));
            }
            for (i, p) in polys.iter().enumerate() {
                let key = format!("geoFence.polygons[{i}]");
                let o = object(p, &key)?;
                let inc = inclusion(o, &key)?;
                let vkey = format!("{key}.polygon");
                let verts = array(
                    o.get("polygon").ok_or_else(|| bad(&vkey, "missing"))?,
                    &vkey,
                )?;
                if verts.len() > MAX_FENCE_VERTICES + 1 {
                    return Err(bad(
                        &vkey,
                        format!(
                            "{} vertices: ArduPilot takes at most {MAX_FENCE_VERTICES}",
                            verts.len()
                        ),
                    ));
                }
                let vertices = verts
                    .iter()
                    .enumerate()
                    .map(|(k, v)| position(v, &format!("{vkey}[{k}]"), false).map(|p| p.0))
                    .collect::<Result<Vec<_>, _>>()?;
                plan.zones.push(FenceZone {
                    name: format!("polygons[{i}]"),
                    inclusion: inc,
                    shape: FenceShape::Polygon { vertices },
                });
            }
            for (i, c) in circles.iter().enumerate() {
                let key = format!("geoFence.circles[{i}]");
                let o = object(c, &key)?;
                let inc = inclusion(o, &key)?;
                let ckey = format!("{key}.circle");
                let circle = object(o.get("circle").ok_or_else(|| bad(&ckey, "missing"))?, &ckey)?;
                let center = position(
                    circle
                        .get("center")
                        .ok_or_else(|| bad(format!("{ckey}.center"), "missing"))?,
                    &format!("{ckey}.center"),
                    false,
                )?
                .0;
                let radius = number(
                    circle
                        .get("radius")
                        .ok_or_else(|| bad(format!("{ckey}.radius"), "missing"))?,
                    &format!("{ckey}.radius"),
                )?;
                if !(radius > 0.0 && radius <= MAX_FENCE_RADIUS_M) {
                    return Err(bad(
                        format!("{ckey}.radius"),
                        format!("{radius} m is not within 0 < radius ≤ {MAX_FENCE_RADIUS_M} m"),
                    ));
                }
                plan.zones.push(FenceZone {
                    name: format!("circles[{i}]"),
                    inclusion: inc,
                    shape: FenceShape::Circle {
                        center,
                        radius_m: radius,
                    },
                });
            }
            // Inclusion zones first, as the mission's own fence has them.
            plan.zones.sort_by_key(|z| !z.inclusion);
            if let Some(r) = g.get("breachReturn") {
                plan.return_point = Some(position(r, "geoFence.breachReturn", true)?.0);
            }
        }
    }
    if let Some(r) = root.get("rallyPoints") {
        let r = object(r, "rallyPoints")?;
        let pts = array(r.get("points").unwrap_or(&empty), "rallyPoints.points")?;
        if pts.len() > MAX_RALLY_POINTS {
            return Err(bad(
                "rallyPoints.points",
                format!("{} points: at most {MAX_RALLY_POINTS}", pts.len()),
            ));
        }
        for (i, p) in pts.iter().enumerate() {
            let (position, alt_m) = position(p, &format!("rallyPoints.points[{i}]"), true)?;
            plan.rally.push(RallyPoint {
                name: format!("points[{i}]"),
                position,
                alt_m,
            });
        }
    }
    if plan.zones.is_empty() && plan.rally.is_empty() && plan.return_point.is_none() {
        return Ok(None);
    }
    plan.validate_geometry()
        .map_err(|e| bad("geoFence", e.to_string()))?;
    Ok(Some(plan))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_what_qgc_writes_and_names_bad_keys() {
        let text = r#"{"fileType": "Plan", "geoFence": {"version": 2,
            "polygons": [{"inclusion": true, "version": 1, "polygon": [[47.0, 8.0], [47.0, 8.01], [47.01, 8.01], [47.01, 8.0]]}],
            "circles": [{"inclusion": false, "version": 1, "circle": {"center": [47.005, 8.005], "radius": 20}}],
            "breachReturn": [47.002, 8.002, 30]},
            "rallyPoints": {"version": 2, "points": [[47.003, 8.003, 40]]}}"#;
        let f = parse_plan_fence(text, 2.0).unwrap().unwrap();
        assert_eq!(f.zones.len(), 2);
        assert!(f.zones[0].inclusion && !f.zones[1].inclusion);
        assert_eq!(f.rally[0].alt_m, 40.0);
        assert!(f.return_point.is_some());
        let none = r#"{"fileType": "Plan", "geoFence": {"version": 2, "polygons": [], "circles": []}, "rallyPoints": {"version": 2, "points": []}}"#;
        assert_eq!(parse_plan_fence(none, 2.0).unwrap(), None);
        let bad_circle = r#"{"geoFence": {"version": 2, "polygons": [], "circles": [{"inclusion": true, "circle": {"center": [47, 8], "radius": -1}}]}}"#;
        let e = parse_plan_fence(bad_circle, 2.0).unwrap_err().to_string();
        assert!(e.starts_with("geoFence.circles[0].circle.radius: "), "{e}");
        let bad_poly = r#"{"geoFence": {"version": 2, "circles": [], "polygons": [{"inclusion": true, "polygon": [[47, 8], [47, 8.1]]}]}}"#;
        let e = parse_plan_fence(bad_poly, 2.0).unwrap_err().to_string();
        assert!(e.contains("has 2 vertices"), "{e}");
    }
}
