//! GeoJSON (RFC 7946): the flown path as a 3-D LineString and a feature per item.
//!
//! Coordinates are `[lon, lat, alt]` with the altitude in metres **AMSL** (the DEM's vertical datum),
//! not above the WGS84 ellipsoid as RFC 7946 would have it: the difference (the geoid undulation,
//! about 50 m in the Alps and −35 m in California) is stated in the path's `altitude_reference`.
//! Items without a position (DO_CHANGE_SPEED, RTL) are features with a `null` geometry. Metres are
//! given to the millimetre, clearances rounded down.
//!
//! With a fence, no-fly zones or rally points ([`super::Extras`]) these follow the path and the
//! items: a 2-D `Polygon` per fence zone (`kind` `fence-inclusion` / `fence-exclusion`, circles
//! as 64-gons with `circle_center` and `radius_m` in their properties) and per no-fly zone
//! (`kind` `no-fly`), exterior rings counter-clockwise and closed as RFC 7946 § 3.1.6 asks (the
//! right-hand rule), and a `Point` per rally point (`kind` `rally`, `alt_m` above home).

use std::io::{self, Write};

use serde_json::{json, Value};

use super::plan::f32_json;
use super::{mm, mm_down, Extras};
use crate::geo::LatLon;
use crate::mission::fence::geometry::{signed_area2, Projection, Xy};
use crate::mission::fence::FenceShape;
use crate::mission::BuiltMission;

/// Vertices of the polygon that stands for a fence circle.
const CIRCLE_VERTICES: usize = 64;

/// A closed ring `[[lon, lat], ...]`, counter-clockwise (RFC 7946's right-hand rule for exteriors).
fn ring(vertices: &[LatLon]) -> Value {
    let Some(first) = vertices.first() else {
        return json!([]);
    };
    let pr = Projection::new(*first);
    let xy: Vec<Xy> = vertices.iter().map(|p| pr.xy(*p)).collect();
    let mut v: Vec<LatLon> = vertices.to_vec();
    if signed_area2(&xy) < 0.0 {
        v.reverse();
    }
    if v.first() != v.last() {
        v.push(v[0]);
    }
    json!(v
        .iter()
        .map(|p| json!([p.lon_deg, p.lat_deg]))
        .collect::<Vec<_>>())
}

/// A circle as a counter-clockwise polygon of [`CIRCLE_VERTICES`] vertices on it.
pub(crate) fn circle_vertices(center: LatLon, radius_m: f64) -> Vec<LatLon> {
    let pr = Projection::new(center);
    (0..CIRCLE_VERTICES)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / CIRCLE_VERTICES as f64;
            pr.latlon(Xy {
                x: radius_m * a.cos(),
                y: radius_m * a.sin(),
            })
        })
        .collect()
}

/// Writes the mission as a GeoJSON FeatureCollection, with the fence, no-fly zones and rally
/// points of `extras`.
pub(crate) fn write_geojson<W: Write + ?Sized>(
    w: &mut W,
    m: &BuiltMission,
    extras: &Extras<'_>,
) -> io::Result<()> {
    let num = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
    let path: Vec<Value> = m
        .flown_path()
        .iter()
        .map(|(p, alt)| json!([num(p.lon_deg), num(p.lat_deg), num(mm(*alt))]))
        .collect();
    let lowest = m.lowest_leg();
    let mut features = vec![json!({
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": path},
        "properties": {
            "kind": "flown-path",
            "altitude_reference": "metres above mean sea level (the terrain's vertical datum), not the WGS84 ellipsoid",
            "altitude_mode": match m.altitude_mode {
                crate::mission::AltitudeMode::Amsl => "amsl",
                crate::mission::AltitudeMode::Relative => "relative",
                crate::mission::AltitudeMode::Terrain => "terrain",
            },
            "clearance_m": num(m.clearance_m),
            "lowest_clearance_m": lowest.map_or(Value::Null, |l| num(mm_down(l.min_clearance_m))),
            "lowest_clearance_leg": lowest.map_or(Value::Null, |l| json!(l.leg)),
            "cells": m.counts.cells,
            "turning_points": m.counts.turning_points,
            "smoothed": m.counts.smoothed,
            "warnings": m.warnings,
        },
    })];
    for (it, info) in m.items.iter().zip(&m.info) {
        let geometry = match (info.position, info.alt_amsl_m) {
            (Some(p), alt) => json!({
                "type": "Point",
                "coordinates": [num(p.lon_deg), num(p.lat_deg), alt.map_or(Value::Null, |a| num(mm(a)))],
            }),
            (None, _) => Value::Null,
        };
        features.push(json!({
            "type": "Feature",
            "geometry": geometry,
            "properties": {
                "seq": it.seq,
                "command": it.command.0,
                "command_name": it.command.name(),
                "frame": it.frame.0,
                "alt_m": f32_json(it.alt_m),
                "alt_amsl_m": info.alt_amsl_m.map_or(Value::Null, |a| num(mm(a))),
                "terrain_m": info.terrain_m.map_or(Value::Null, |t| num(mm(t))),
                "clearance_m": info.clearance_m.map_or(Value::Null, |c| num(mm_down(c))),
            },
        }));
    }
    if let Some(f) = extras.fence {
        for z in &f.zones {
            let kind = if z.inclusion {
                "fence-inclusion"
            } else {
                "fence-exclusion"
            };
            let (verts, mut props) = match &z.shape {
                FenceShape::Polygon { vertices } => (vertices.clone(), json!({})),
                FenceShape::Circle { center, radius_m } => (
                    circle_vertices(*center, *radius_m),
                    json!({"circle_center": [num(center.lon_deg), num(center.lat_deg)], "radius_m": num(*radius_m)}),
                ),
            };
            props["kind"] = json!(kind);
            props["name"] = json!(z.name);
            props["margin_m"] = num(f.margin_m);
            features.push(json!({
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [ring(&verts)]},
                "properties": props,
            }));
        }
        if let Some(r) = f.return_point {
            features.push(json!({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [num(r.lon_deg), num(r.lat_deg)]},
                "properties": {"kind": "fence-return-point"},
            }));
        }
        for r in &f.rally {
            features.push(json!({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [num(r.position.lon_deg), num(r.position.lat_deg)]},
                "properties": {"kind": "rally", "name": r.name, "alt_m": num(r.alt_m), "altitude_reference": "metres above home"},
            }));
        }
    }
    for (i, z) in extras.no_fly.iter().enumerate() {
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring(&z.polygon)]},
            "properties": {"kind": "no-fly", "name": z.name.clone().unwrap_or_else(|| format!("no_fly[{i}]"))},
        }));
    }
    let doc = json!({"type": "FeatureCollection", "features": features});
    serde_json::to_writer_pretty(&mut *w, &doc).map_err(io::Error::other)?;
    w.write_all(b"\n")
}
