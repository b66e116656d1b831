//! `max_agl_m` as a user runs it: a bundled real-terrain mission exported with `max_agl_m: 120` stays in
//! the band on every leg, by `antplan check --max-agl 120` and by an independent dense sampler of this
//! file; without the key the same mission fails `check --max-agl 120`; a start at the foot of a cliff
//! taller than the band is refused with the numbers.

use std::path::{Path, PathBuf};
use std::process::Output;

use antplan::mission::import::parse_wpl;
use antplan::mission::Command as Cmd;
use antplan::terrain::{Cell, Grid};

use crate::common::{antplan, root};

/// A copy of a bundled mission with its terrain path made absolute and the `clearance_m` and
/// `extra` keys given.
fn mission(dir: &Path, name: &str, clearance_m: f64, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join(format!("missions/{name}.yaml"))).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if let Some(t) = line.strip_prefix("terrain: ") {
            out.push_str(&format!(
                "terrain: {}\n",
                root().join("missions").join(t).display()
            ));
        } else if !line.starts_with("clearance_m:") {
            out.push_str(line);
            out.push('\n');
        }
    }
    out.push_str(&format!("clearance_m: {clearance_m}\n{extra}"));
    let p = dir.join(format!("{name}.yaml"));
    std::fs::write(&p, out).unwrap();
    p
}

fn export(m: &Path, out_file: &Path) -> Output {
    antplan(&[
        "export",
        m.to_str().unwrap(),
        "-o",
        out_file.to_str().unwrap(),
        "-q",
    ])
}

fn load_grid(path: &Path) -> Grid {
    let bytes = antplan::files::read_terrain(path).unwrap();
    let mut fetch = antplan::files::TerrainDir::new(path.parent().unwrap());
    antplan::terrain::load(&path.display().to_string(), &bytes, &mut fetch).unwrap()
}

/// Samples every leg of an AMSL WPL file every 1/50 cell: returns the lowest clearance over the cells
/// within 0.49 cell and the highest height above the cell directly below.
fn sample(grid: &Grid, wpl: &str) -> (f64, f64) {
    let items = parse_wpl(wpl).unwrap();
    let georef = grid.georef().unwrap();
    // (row, col, alt) of every position flown after the take-off.
    let mut path: Vec<(f64, f64, f64)> = Vec::new();
    for it in &items[1..] {
        let (r, c) = georef.to_cell_coords(antplan::geo::LatLon {
            lat_deg: it.lat_deg,
            lon_deg: it.lon_deg,
        });
        if it.command == Cmd::NAV_TAKEOFF || it.command == Cmd::NAV_WAYPOINT {
            path.push((r, c, f64::from(it.alt_m)));
        } else if it.command == Cmd::NAV_LAND {
            let alt = path.last().unwrap().2;
            path.push((r, c, alt));
        }
    }
    assert!(path.len() > 2, "{path:?}");
    let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = ((len * 50.0).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (r, c) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            let alt = a.2 + (b.2 - a.2) * t;
            high = high.max(alt - grid.height_m(Cell::new(r as usize, c as usize)));
            for rr in (r as usize).saturating_sub(1)..=(r as usize + 1).min(grid.rows() - 1) {
                for cc in (c as usize).saturating_sub(1)..=(c as usize + 1).min(grid.cols() - 1) {
                    let dy = (rr as f64 - r).max(r - (rr as f64 + 1.0)).max(0.0);
                    let dx = (cc as f64 - c).max(c - (cc as f64 + 1.0)).max(0.0);
                    if dy.hypot(dx) < 0.49 {
                        low = low.min(alt - grid.height_m(Cell::new(rr, cc)));
                    }
                }
            }
        }
    }
    (low, high)
}

#[test]
fn a_real_terrain_mission_stays_in_the_band_on_every_leg() {
    let dir = tempfile::tempdir().unwrap();
    let terrain = root().join("terrain/bigtujunga-200.yaml");
    let grid = load_grid(&terrain);

    // Without the key the profile climbs far above the ground, and check --max-agl says so.
    let plain = mission(dir.path(), "bigtujunga-200", 30.0, "");
    let plain_out = dir.path().join("plain.waypoints");
    assert!(export(&plain, &plain_out).status.success());
    let out = antplan(&[
        "check",
        plain_out.to_str().unwrap(),
        "--terrain",
        terrain.to_str().unwrap(),
        "--clearance",
        "30",
        "--max-agl",
        "120",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("above 120 m over the ground"), "{err}");

    for mode in ["amsl", "terrain"] {
        let m = mission(
            dir.path(),
            "bigtujunga-200",
            30.0,
            &format!("max_agl_m: 120\naltitude: {{mode: {mode}}}\n"),
        );
        let wpl = dir.path().join(format!("band-{mode}.waypoints"));
        let out = export(&m, &wpl);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let out = antplan(&[
            "check",
            wpl.to_str().unwrap(),
            "--terrain",
            terrain.to_str().unwrap(),
            "--clearance",
            "30",
            "--max-agl",
            "120",
        ]);
        assert!(
            out.status.success(),
            "{mode}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        if mode == "amsl" {
            let (low, high) = sample(&grid, &std::fs::read_to_string(&wpl).unwrap());
            assert!(low >= 30.0 - 1e-3, "lowest clearance {low}");
            assert!(high <= 120.0 + 1e-3, "highest above ground {high}");
        }
    }
}

#[test]
fn a_start_at_the_foot_of_a_cliff_taller_than_the_band_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = mission(dir.path(), "alps-valley", 60.0, "max_agl_m: 120\n");
    let out = export(&m, &dir.path().join("alps.waypoints"));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("start (row 60, col 6) is on an obstacle")
            && err.contains("max_agl_m (120.0 m) less clearance_m (60.0 m)"),
        "{err}"
    );
    assert!(!dir.path().join("alps.waypoints").exists());
}

#[test]
fn the_export_summary_counts_the_waypoints_the_band_adds() {
    let dir = tempfile::tempdir().unwrap();
    let m = mission(dir.path(), "bigtujunga-200", 30.0, "max_agl_m: 120\n");
    let wpl = dir.path().join("band.waypoints");
    let out = antplan(&["export", m.to_str().unwrap(), "-o", wpl.to_str().unwrap()]);
    assert!(out.status.success(), "{out:?}");
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let added: usize = said
        .split(" where the height band follows the terrain")
        .next()
        .and_then(|s| s.rsplit("(+").next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no band count in: {said}"));
    // Home, take-off, the speed item and the landing come on top of the waypoints after the first.
    let text = std::fs::read_to_string(&wpl).unwrap();
    let items = text.lines().count() - 1;
    assert!(
        added > 0 && items > added,
        "{added} added, {items} items: {said}"
    );
}
