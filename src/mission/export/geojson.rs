//! GeoJSON (RFC 7946): the flown path as a 3-D LineString and a feature per item.
//!
//! Coordinates are `[lon, lat, alt]` with the altitude in metres **AMSL** (the DEM's vertical datum),
//! not above the WGS84 ellipsoid as RFC 7946 would have it: the difference (the geoid undulation,
//! about 50 m in the Alps and −35 m in California) is stated in the path's `altitude_reference`.
//! Items without a position (DO_CHANGE_SPEED, RTL) are features with a `null` geometry. Metres are
//! given to the millimetre, clearances rounded down.

use std::io::{self, Write};

use serde_json::{json, Value};

use super::plan::f32_json;
use super::{mm, mm_down};
use crate::mission::BuiltMission;

/// Writes the mission as a GeoJSON FeatureCollection.
pub fn write_geojson<W: Write + ?Sized>(w: &mut W, m: &BuiltMission) -> io::Result<()> {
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
    let doc = json!({"type": "FeatureCollection", "features": features});
    serde_json::to_writer_pretty(&mut *w, &doc).map_err(io::Error::other)?;
    w.write_all(b"\n")
}
