//! Export → parse gives back the very same items (WPL and .plan), for every altitude mode, finish and
//! georeference kind; the GeoJSON and CSV exports agree with the items.

use antplan::geo::{Georef, LatLon};
use antplan::mission::export::{self, Format, CSV_HEADER};
use antplan::mission::import::{parse_plan, parse_wpl};
use antplan::mission::{
    build, AltitudeMode, BuiltMission, Command, Finish, MissionFile, Smoothing,
};
use antplan::planner::astar;
use antplan::terrain::{Cell, Grid};

/// A 40 × 40 grid of hills and a wall of obstacles with a gap, under `georef`.
fn hills(georef: Georef) -> Grid {
    let (rows, cols) = (40, 40);
    let mut h = Vec::with_capacity(rows * cols);
    let mut blocked = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (c as f64 / 6.0, r as f64 / 5.0);
            h.push(1200.0 + 180.0 * x.sin() * y.cos() + 4.0 * (r * 7 + c * 3) as f64 % 11.0);
            blocked.push(c == 20 && !(30..34).contains(&r));
        }
    }
    Grid::new("hills", rows, cols, h, blocked, Some(georef)).unwrap()
}

fn georefs() -> Vec<Georef> {
    vec![
        Georef::LocalTangent {
            origin: LatLon {
                lat_deg: 46.55,
                lon_deg: 8.35,
            },
            cell_size_m: 30.0,
        },
        Georef::Utm {
            zone: 11,
            northern: true,
            nw_easting_m: 385_000.0,
            nw_northing_m: 3_800_000.0,
            cell_size_m: 30.0,
        },
        Georef::Geographic {
            nw_corner: LatLon {
                lat_deg: -33.2,
                lon_deg: 149.1,
            },
            cell_lat_deg: 1.0 / 1200.0,
            cell_lon_deg: 1.0 / 1200.0,
        },
    ]
}

fn missions() -> Vec<MissionFile> {
    let mut out = Vec::new();
    for mode in ["amsl", "relative", "terrain"] {
        for finish in ["land", "rtl"] {
            for extra in ["", "cruise_speed_m_s: 7.5\nhold_s: 1.5\nacceptance_radius_m: 2.5\nsmoothing: line-of-sight\n"] {
                let yaml = format!(
                    "terrain: t.yaml\nstart: {{row: 2, col: 3}}\ngoal: {{row: 37, col: 36}}\n\
                     clearance_m: 45\naltitude: {{mode: {mode}}}\nfinish: {finish}\n{extra}"
                );
                out.push(MissionFile::from_yaml(&yaml).unwrap());
            }
        }
    }
    out
}

fn built_missions() -> Vec<BuiltMission> {
    let mut out = Vec::new();
    for georef in georefs() {
        let grid = hills(georef);
        let (path, _) = astar::shortest_path(&grid, Cell::new(2, 3), Cell::new(37, 36)).unwrap();
        for m in missions() {
            out.push(build(&grid, &path, &m).unwrap());
        }
    }
    out
}

fn export_text(format: Format, m: &BuiltMission) -> String {
    let mut buf = Vec::new();
    export::write(format, m, &mut buf).unwrap();
    String::from_utf8(buf).unwrap()
}

#[test]
fn wpl_round_trip_gives_the_same_items() {
    for m in built_missions() {
        let text = export_text(Format::Wpl, &m);
        assert_eq!(parse_wpl(&text).unwrap(), m.items, "{text}");
        // Mission Planner on Windows writes CRLF: the same file with CRLF reads the same.
        assert_eq!(parse_wpl(&text.replace('\n', "\r\n")).unwrap(), m.items);
    }
}

#[test]
fn plan_round_trip_gives_the_same_items() {
    for m in built_missions() {
        let text = export_text(Format::Plan, &m);
        assert_eq!(parse_plan(&text).unwrap(), m.items, "{text}");
    }
}

#[test]
fn wpl_lines_have_twelve_tab_separated_columns_and_eight_decimals() {
    let m = &built_missions()[0];
    let text = export_text(Format::Wpl, m);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("QGC WPL 110"));
    for (k, line) in lines.enumerate() {
        let cols: Vec<&str> = line.split('\t').collect();
        assert_eq!(cols.len(), 12, "{line}");
        assert_eq!(cols[0], k.to_string());
        for c in &cols[8..10] {
            assert_eq!(c.split('.').nth(1).map(str::len), Some(8), "{line}");
        }
    }
}

#[test]
fn mission_layout_follows_the_spec() {
    for m in built_missions() {
        let cmds: Vec<Command> = m.items.iter().map(|i| i.command).collect();
        assert_eq!(cmds[0], Command::NAV_WAYPOINT, "home first");
        assert!(m.items[0].current);
        assert_eq!(cmds[1], Command::NAV_TAKEOFF);
        let has_speed = m.cruise_speed_m_s.is_some();
        assert_eq!(cmds[2] == Command::DO_CHANGE_SPEED, has_speed);
        let last = *cmds.last().unwrap();
        assert!(last == Command::NAV_LAND || last == Command::NAV_RETURN_TO_LAUNCH);
        let wps = cmds.iter().filter(|c| **c == Command::NAV_WAYPOINT).count() - 1;
        assert_eq!(
            wps,
            m.waypoints.len() - 1,
            "one NAV_WAYPOINT per waypoint after the start"
        );
        assert!(
            m.waypoints.len() >= m.counts.smoothed,
            "the profile only adds waypoints"
        );
        assert!(
            m.counts.turning_points < m.counts.cells / 2,
            "{:?}",
            m.counts
        );
        assert!(m.counts.smoothed <= m.counts.turning_points);
        for (k, it) in m.items.iter().enumerate() {
            assert_eq!(usize::from(it.seq), k);
        }
        assert!(m.lowest_leg().unwrap().min_clearance_m >= 45.0 - 1e-6);
    }
}

#[test]
fn csv_and_geojson_agree_with_the_items() {
    for m in built_missions().iter().step_by(5) {
        let csv = export_text(Format::Csv, m);
        let mut rows = csv.lines();
        assert_eq!(rows.next(), Some(CSV_HEADER));
        let rows: Vec<Vec<&str>> = rows.map(|r| r.split(',').collect()).collect();
        assert_eq!(rows.len(), m.items.len());
        let mut elapsed = 0.0;
        for (row, (it, info)) in rows.iter().zip(m.items.iter().zip(&m.info)) {
            assert_eq!(row.len(), 12);
            // The flight so far: time never goes back; the last row is the whole flight.
            if let Ok(t) = row[8].parse::<f64>() {
                assert!(t >= elapsed, "{row:?}");
                elapsed = t;
            } else {
                assert_eq!(it.command, Command::DO_CHANGE_SPEED, "{row:?}");
            }
            assert_eq!(row[0], it.seq.to_string());
            assert_eq!(row[1], it.command.0.to_string());
            if info.position.is_some() {
                assert_eq!(row[3].parse::<f64>().unwrap(), it.lat_deg);
                assert_eq!(row[5].parse::<f32>().unwrap(), it.alt_m);
            } else {
                assert_eq!(&row[3..8], ["", "", "", "", ""]);
            }
            if let Some(c) = info.clearance_m {
                let shown: f64 = row[7].parse().unwrap();
                assert!(shown <= c + 1e-6 && c - shown < 0.011, "{shown} vs {c}");
            }
        }
        assert!(
            (elapsed - m.flight.total_s).abs() < 0.051,
            "{elapsed} vs {:?}",
            m.flight
        );

        let gj: serde_json::Value = serde_json::from_str(&export_text(Format::GeoJson, m)).unwrap();
        assert_eq!(gj["type"], "FeatureCollection");
        let features = gj["features"].as_array().unwrap();
        assert_eq!(features.len(), m.items.len() + 1);
        let line = &features[0]["geometry"];
        assert_eq!(line["type"], "LineString");
        let coords = line["coordinates"].as_array().unwrap();
        assert_eq!(coords.len(), m.flown_path().len());
        for c in coords {
            assert_eq!(c.as_array().unwrap().len(), 3, "[lon, lat, alt]");
        }
        // [lon, lat]: the first point is home.
        assert_eq!(coords[0][0].as_f64().unwrap(), m.home.0.lon_deg);
        for (f, it) in features[1..].iter().zip(&m.items) {
            assert_eq!(f["properties"]["seq"], it.seq);
            assert_eq!(f["properties"]["command"], it.command.0);
            for key in ["alt_m", "terrain_m", "clearance_m"] {
                assert!(f["properties"].get(key).is_some(), "{key}");
            }
        }
    }
}

#[test]
fn finish_and_modes_change_what_they_should() {
    let grid = hills(georefs().remove(0));
    let (path, _) = astar::shortest_path(&grid, Cell::new(2, 3), Cell::new(37, 36)).unwrap();
    let mut m = missions().remove(0);
    m.finish = Finish::Rtl;
    m.smoothing = Smoothing::None;
    m.altitude.mode = AltitudeMode::Terrain;
    let b = build(&grid, &path, &m).unwrap();
    assert_eq!(
        b.items.last().unwrap().command,
        Command::NAV_RETURN_TO_LAUNCH
    );
    assert!(b.warnings.iter().any(|w| w.contains("RTL_ALT")));
    assert!(b
        .warnings
        .iter()
        .any(|w| w.contains("PX4 does not support")));
}
