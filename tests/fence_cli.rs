//! Geofence and rally points through the binary: the bundled `fenced-30x30` mission (two no-fly
//! zones, an inclusion polygon, an exclusion circle, a return point, two rally points) exports a
//! `.plan` whose geoFence/rallyPoints re-import and pass `check`, GeoJSON whose fence, no-fly and
//! rally features follow RFC 7946, and MAVProxy fence/rally files beside a `.waypoints`; a path or
//! a rally point in conflict with the fence is refused naming it; `check --fence` fails a path
//! that crosses another file's fence.

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

use crate::common::{antplan, stderr};

fn export(mission: &str, out: &Path) -> Output {
    antplan(&["export", mission, "-o", out.to_str().unwrap()])
}

/// Twice the signed area of a `[[lon, lat], ...]` ring (positive: counter-clockwise).
fn ring_area2(ring: &[Value]) -> f64 {
    let p: Vec<(f64, f64)> = ring
        .iter()
        .map(|v| (v[0].as_f64().unwrap(), v[1].as_f64().unwrap()))
        .collect();
    (0..p.len() - 1)
        .map(|i| p[i].0 * p[i + 1].1 - p[i + 1].0 * p[i].1)
        .sum()
}

#[test]
fn the_fenced_mission_exports_a_plan_that_reimports_and_checks() {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("f.plan");
    let out = export("missions/fenced-30x30.yaml", &plan);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary = stderr(&out);
    assert!(
        summary.contains(
            "fence 3 polygon(s) (13 vertices), 1 circle(s), 2 rally point(s); closest approach "
        ),
        "{summary}"
    );
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let gf = &v["geoFence"];
    assert_eq!(gf["version"], 2);
    let polys = gf["polygons"].as_array().unwrap();
    assert_eq!(polys.len(), 3);
    assert_eq!(polys[0]["inclusion"], true);
    assert_eq!(polys[0]["version"], 1);
    assert_eq!(polys[0]["polygon"].as_array().unwrap().len(), 6);
    assert!(polys[1..].iter().all(|p| p["inclusion"] == false));
    let circles = gf["circles"].as_array().unwrap();
    assert_eq!(circles.len(), 1);
    assert_eq!(circles[0]["circle"]["radius"], 15.0);
    assert_eq!(circles[0]["inclusion"], false);
    assert_eq!(gf["breachReturn"].as_array().unwrap().len(), 3);
    let rally = v["rallyPoints"]["points"].as_array().unwrap();
    assert_eq!(rally.len(), 2);
    assert_eq!(rally[0][2], 80.0);

    // The .plan re-imports: `check` reads its own geoFence and rallyPoints and passes.
    let out = antplan(&[
        "check",
        plan.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let c: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(c["passed"], true);
    assert_eq!(c["fence_violations"], 0);
    assert_eq!(c["fence"]["vertices"], 13);
    assert_eq!(c["fence"]["rally_points"], 2);
    let closest = c["fence"]["closest"]["distance_m"].as_f64().unwrap();
    assert!(closest >= 2.0, "{closest}");
}

#[test]
fn geojson_has_counter_clockwise_closed_fence_no_fly_and_rally_features() {
    let dir = tempfile::tempdir().unwrap();
    let gj = dir.path().join("f.geojson");
    let out = export("missions/fenced-30x30.yaml", &gj);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&gj).unwrap()).unwrap();
    assert_eq!(v["type"], "FeatureCollection");
    let features = v["features"].as_array().unwrap();
    let kind = |k: &str| -> Vec<&Value> {
        features
            .iter()
            .filter(|f| f["properties"]["kind"] == k)
            .collect()
    };
    assert_eq!(kind("fence-inclusion").len(), 1);
    assert_eq!(
        kind("fence-exclusion").len(),
        3,
        "two no-fly polygons and a circle"
    );
    assert_eq!(kind("no-fly").len(), 2);
    assert_eq!(kind("rally").len(), 2);
    assert_eq!(kind("fence-return-point").len(), 1);
    for f in features
        .iter()
        .filter(|f| f["geometry"]["type"] == "Polygon")
    {
        let ring = f["geometry"]["coordinates"][0].as_array().unwrap();
        assert!(ring.len() >= 4, "{f}");
        assert_eq!(ring.first(), ring.last(), "RFC 7946: a closed ring: {f}");
        assert!(
            ring_area2(ring) > 0.0,
            "RFC 7946: exterior counter-clockwise: {f}"
        );
    }
    let circle = kind("fence-exclusion")
        .into_iter()
        .find(|f| f["properties"]["radius_m"] == 15.0)
        .expect("the circle");
    assert_eq!(
        circle["geometry"]["coordinates"][0]
            .as_array()
            .unwrap()
            .len(),
        65
    );
    assert_eq!(kind("rally")[0]["geometry"]["type"], "Point");
}

#[test]
fn wpl_export_writes_mavproxy_fence_and_rally_files_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let wp = dir.path().join("f.waypoints");
    let out = export("missions/fenced-30x30.yaml", &wp);
    assert!(out.status.success(), "{}", stderr(&out));
    let fence = std::fs::read_to_string(dir.path().join("f.fence.txt")).unwrap();
    let rally = std::fs::read_to_string(dir.path().join("f.rally.txt")).unwrap();
    assert!(stderr(&out).contains("fence to "), "{}", stderr(&out));
    let rows = |t: &str| -> Vec<Vec<String>> {
        t.lines()
            .skip(1)
            .map(|l| l.split('\t').map(String::from).collect())
            .collect()
    };
    assert!(fence.starts_with("QGC WPL 110\n"));
    let f = rows(&fence);
    // return point, 6 + 4 + 3 polygon vertices, one circle
    assert_eq!(f.len(), 15);
    assert_eq!(f[0][3], "5000");
    assert!(f[1..7].iter().all(|r| r[3] == "5001" && r[4] == "6"));
    assert!(f[7..11].iter().all(|r| r[3] == "5002" && r[4] == "4"));
    assert!(f[11..14].iter().all(|r| r[3] == "5002" && r[4] == "3"));
    assert_eq!((f[14][3].as_str(), f[14][4].as_str()), ("5004", "15"));
    assert!(f
        .iter()
        .enumerate()
        .all(|(i, r)| r.len() == 12 && r[0] == i.to_string()));
    let r = rows(&rally);
    assert_eq!(r.len(), 2);
    assert!(r
        .iter()
        .all(|r| r[2] == "3" && r[3] == "5100" && r[10] == "80"));
}

/// The fenced mission with `edit` applied to its text, written to `dir`.
fn edited(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("missions/fenced-30x30.yaml")).unwrap();
    let text = text.replace(
        "terrain: ../terrain/paper-30x30.yaml",
        &format!(
            "terrain: {}",
            root.join("terrain/paper-30x30.yaml").display()
        ),
    );
    let p = dir.join("m.yaml");
    std::fs::write(&p, edit(text)).unwrap();
    p
}

#[test]
fn a_path_or_rally_point_in_conflict_with_the_fence_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    // A circular inclusion fence around the start only: the path must leave it.
    let m = edited(dir.path(), |t| {
        let start = t.find("  inclusion:\n").unwrap();
        let end = t.find("  exclude_no_fly").unwrap();
        let t = format!(
            "{}  inclusion: {{circle: {{center: {{lat_deg: 47.3977, lon_deg: 8.5456}}, radius_m: 80}}}}\n{}",
            &t[..start],
            &t[end..]
        );
        // Without the return point and the rally points, which would be outside it too.
        t.lines()
            .filter(|l| {
                !["return_point", "rally:", "name: meadow", "name: car-park"]
                    .iter()
                    .any(|k| l.contains(k))
            })
            .map(|l| format!("{l}\n"))
            .collect()
    });
    let out = antplan(&[
        "export",
        m.to_str().unwrap(),
        "-o",
        dir.path().join("x.plan").to_str().unwrap(),
    ]);
    assert_ne!(out.status.code(), Some(0));
    let e = stderr(&out);
    assert!(
        e.contains("fence conflict: leg ")
            && e.contains("goes outside the inclusion fence `inclusion`"),
        "{e}"
    );
    assert!(!dir.path().join("x.plan").exists());

    // A rally point inside the school: refused before planning, naming both.
    let m = edited(dir.path(), |t| {
        t.replace(
            "{name: meadow, lat_deg: 47.3967976, lon_deg: 8.5489719",
            "{name: meadow, lat_deg: 47.3960780, lon_deg: 8.5480447",
        )
    });
    let out = antplan(&["plan", m.to_str().unwrap()]);
    assert_ne!(out.status.code(), Some(0));
    let e = stderr(&out);
    assert!(
        e.contains("rally point `meadow` enters exclusion zone `school`"),
        "{e}"
    );
}

#[test]
fn check_with_another_files_fence_fails_a_path_that_crosses_it() {
    let dir = tempfile::tempdir().unwrap();
    let fence = dir.path().join("fence.plan");
    assert!(export("missions/fenced-30x30.yaml", &fence)
        .status
        .success());
    // The plain paper mission's path crosses the heliport and the school.
    let wp = dir.path().join("paper.waypoints");
    assert!(export("missions/paper-30x30.yaml", &wp).status.success());
    let out = antplan(&[
        "check",
        wp.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
        "--fence",
        fence.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(e.contains("fence conflict: leg "), "{e}");
    assert!(e.contains("exclusion zone `polygons["), "{e}");
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("FENCE: leg "), "{table}");
    // The same fence as MAVProxy's fence file (QGC WPL 110 fence items) says the same.
    let fwp = dir.path().join("fence.waypoints");
    assert!(export("missions/fenced-30x30.yaml", &fwp).status.success());
    let out = antplan(&[
        "check",
        wp.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
        "--fence",
        dir.path().join("fence.fence.txt").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("enters exclusion zone `fence item 7`"),
        "{}",
        stderr(&out)
    );
    // A wider margin than any approach fails the fenced mission's own .plan too.
    let out = antplan(&[
        "check",
        fence.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
        "--fence-margin",
        "50",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("closer than the fence margin 50 m"),
        "{}",
        stderr(&out)
    );
    // A --fence without a fence is bad input.
    let out = antplan(&[
        "check",
        wp.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
        "--fence",
        wp.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}
