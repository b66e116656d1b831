//! The default (energy) altitude profile as a user gets it: every bundled mission, exported by the
//! binary with and without `max_agl_m: 120` (where the band is feasible), passes `antplan check` and
//! climbs at most 1.1 × the least climb any profile inside the same limits needs.
//!
//! The least climb is computed here independently of the profile code: the exported path (the same
//! horizontal legs) is sampled every 1/20 cell; at each sample the floor is `clearance_m` above the
//! highest terrain within half a cell (0.49 cell: the check's corridor, less its graze tolerance) and the top is `max_agl_m` above the cell directly below (and
//! the ceiling); a dynamic programme over an altitude lattice of 0.25 m finds the profile of least
//! total climb from home's ground. Sampling only drops constraints, so this least climb is never above
//! the true one: the bound is, if anything, stricter than stated.

use std::path::{Path, PathBuf};

use antplan::mission::import::parse_wpl;
use antplan::mission::{Command as Cmd, Frame};
use antplan::terrain::{Cell, Grid};

use crate::common::{antplan, root};

/// The mission's key `key` as a number, if the file has it at the top level.
fn key(text: &str, key: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{key}: ")))
        .and_then(|v| v.trim().parse().ok())
}

/// A copy of a bundled mission with its terrain path made absolute and `extra` appended; returns
/// the copy, its terrain file, its clearance and its ceiling.
fn mission(dir: &Path, name: &str, extra: &str) -> (PathBuf, PathBuf, f64, Option<f64>) {
    let text = std::fs::read_to_string(root().join(format!("missions/{name}.yaml"))).unwrap();
    let mut out = String::new();
    let mut terrain = PathBuf::new();
    for line in text.lines() {
        if let Some(t) = line.strip_prefix("terrain: ") {
            terrain = root().join("missions").join(t);
            out.push_str(&format!("terrain: {}\n", terrain.display()));
        } else {
            // A key that `extra` sets again is left out (YAML refuses duplicate keys).
            let k = line.split(':').next().unwrap_or("");
            if k.is_empty() || k.starts_with([' ', '#']) || !extra.contains(&format!("{k}:")) {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out.push_str(extra);
    let p = dir.join(format!("{name}.yaml"));
    std::fs::write(&p, out).unwrap();
    let clearance = key(extra, "clearance_m")
        .or(key(&text, "clearance_m"))
        .unwrap_or(30.0);
    (p, terrain, clearance, key(&text, "max_altitude_m"))
}

fn load_grid(path: &Path) -> Grid {
    let bytes = antplan::files::read_terrain(path).unwrap();
    let mut fetch = antplan::files::TerrainDir::new(path.parent().unwrap());
    antplan::terrain::load(&path.display().to_string(), &bytes, &mut fetch).unwrap()
}

/// The flown positions of a WPL file as (row, col, metres AMSL): home's ground first, then the
/// take-off and every waypoint.
fn flown(grid: &Grid, wpl: &str) -> Vec<(f64, f64, f64)> {
    let items = parse_wpl(wpl).unwrap();
    let georef = grid.georef().unwrap();
    let home_alt = f64::from(items[0].alt_m);
    let mut out = Vec::new();
    for (k, it) in items.iter().enumerate() {
        let (r, c) = georef.to_cell_coords(antplan::geo::LatLon {
            lat_deg: it.lat_deg,
            lon_deg: it.lon_deg,
        });
        let alt = f64::from(it.alt_m);
        let amsl = match it.frame {
            Frame::GLOBAL_RELATIVE_ALT => alt + home_alt,
            Frame::GLOBAL_TERRAIN_ALT => alt + grid.height_m(Cell::new(r as usize, c as usize)),
            _ => alt,
        };
        if k == 0 || it.command == Cmd::NAV_TAKEOFF || it.command == Cmd::NAV_WAYPOINT {
            out.push((r, c, amsl));
        }
    }
    out
}

/// Total climb of the flown altitudes, metres.
fn climb(path: &[(f64, f64, f64)]) -> f64 {
    path.windows(2).map(|w| (w[1].2 - w[0].2).max(0.0)).sum()
}

/// The least climb from home's ground of any profile over the horizontal path of `path` that stays
/// between the floor and the top at every sample (see the file's documentation).
fn least_climb(
    grid: &Grid,
    path: &[(f64, f64, f64)],
    clearance_m: f64,
    max_agl_m: Option<f64>,
    ceiling_m: Option<f64>,
) -> f64 {
    // (floor, top) at every sample after the take-off point.
    let mut bounds: Vec<(f64, f64)> = Vec::new();
    for w in path[1..].windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = (((b.0 - a.0).hypot(b.1 - a.1) * 20.0).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (r, c) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            let below = grid.height_m(Cell::new(r as usize, c as usize));
            let mut high = f64::NEG_INFINITY;
            for rr in (r as usize).saturating_sub(1)..=(r as usize + 1).min(grid.rows() - 1) {
                for cc in (c as usize).saturating_sub(1)..=(c as usize + 1).min(grid.cols() - 1) {
                    let dy = (rr as f64 - r).max(r - (rr as f64 + 1.0)).max(0.0);
                    let dx = (cc as f64 - c).max(c - (cc as f64 + 1.0)).max(0.0);
                    if dy.hypot(dx) < 0.49 {
                        high = high.max(grid.height_m(Cell::new(rr, cc)));
                    }
                }
            }
            let top = max_agl_m
                .map_or(f64::INFINITY, |m| below + m)
                .min(ceiling_m.unwrap_or(f64::INFINITY));
            bounds.push((high + clearance_m, top));
        }
    }
    let home = path[0].2;
    let lo = bounds.iter().map(|b| b.0).fold(home, f64::min);
    let hi = bounds.iter().map(|b| b.0).fold(f64::NEG_INFINITY, f64::max);
    let step = 0.25;
    let levels = ((hi - lo) / step).ceil() as usize + 2;
    let alt = |i: usize| lo + i as f64 * step;
    // cost[i]: least climb so far ending at level i; infinite where the box forbids it.
    let inf = f64::INFINITY;
    let in_box = |i: usize, (f, t): (f64, f64)| {
        let a = alt(i);
        // The lattice rounds: a level within one step of a thin box counts as inside.
        a >= f - step && a <= t + step
    };
    let mut cost: Vec<f64> = (0..levels)
        .map(|i| {
            if in_box(i, bounds[0]) {
                (alt(i) - home).max(0.0)
            } else {
                inf
            }
        })
        .collect();
    let mut next = vec![inf; levels];
    for &b in &bounds[1..] {
        // Descending is free: best from any level at or above; climbing costs the difference.
        let mut from_above = inf;
        for i in (0..levels).rev() {
            from_above = from_above.min(cost[i]);
            next[i] = from_above;
        }
        let mut from_below = inf; // min over j < i of cost[j] - alt(j)
        for i in 0..levels {
            next[i] = next[i].min(from_below + alt(i));
            from_below = from_below.min(cost[i] - alt(i));
        }
        for (i, v) in next.iter_mut().enumerate() {
            if !in_box(i, b) {
                *v = inf;
            }
        }
        std::mem::swap(&mut cost, &mut next);
    }
    let least = cost.iter().copied().fold(inf, f64::min);
    assert!(least.is_finite(), "no profile fits the sampled limits");
    least
}

fn check(wpl: &Path, terrain: &Path, clearance_m: f64, max_agl_m: Option<f64>) {
    let c = clearance_m.to_string();
    let mut args = vec![
        "check",
        wpl.to_str().unwrap(),
        "--terrain",
        terrain.to_str().unwrap(),
        "--clearance",
        &c,
    ];
    let agl = max_agl_m.map(|m| m.to_string());
    if let Some(a) = &agl {
        args.extend(["--max-agl", a]);
    }
    let out = antplan(&args);
    assert!(
        out.status.success(),
        "{}: {}{}",
        wpl.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn assert_near_least(name: &str, extra: &str, max_agl_m: Option<f64>) -> (f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let (m, terrain, clearance, ceiling) = mission(dir.path(), name, extra);
    let wpl = dir.path().join("out.waypoints");
    let out = antplan(&[
        "export",
        m.to_str().unwrap(),
        "-o",
        wpl.to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{name} {extra}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    check(&wpl, &terrain, clearance, max_agl_m);
    let grid = load_grid(&terrain);
    let path = flown(&grid, &std::fs::read_to_string(&wpl).unwrap());
    let up = climb(&path);
    let least = least_climb(&grid, &path, clearance, max_agl_m, ceiling);
    assert!(
        up <= 1.1 * least + 0.1,
        "{name} {extra}: climbs {up:.2} m, the least is {least:.2} m"
    );
    (up, least)
}

#[test]
fn every_bundled_mission_climbs_near_the_least_it_needs() {
    for name in [
        "alps-valley",
        "bigtujunga-200",
        "bigtujunga-valley",
        "paper-30x30",
        "paper-10x10",
        "trap-30x30",
    ] {
        let (up, least) = assert_near_least(name, "", None);
        eprintln!("{name}: climb {up:.1} m, least {least:.1} m");
    }
    // The terrain frame (MAV_FRAME_GLOBAL_TERRAIN_ALT) keeps working and is checked the same way.
    assert_near_least("alps-valley", "altitude: {mode: terrain}\n", None);
}

/// A vehicle that climbs and descends along its legs at 100 m per metre of cruise: the slope rule
/// (`antplan::mission::slope`) then raises nothing over these terrains, and the profiles are
/// compared alone.
const STEEP_VEHICLE: &str =
    "cruise_speed_m_s: 1\nspeeds: {climb_m_s: 100, descent_m_s: 100, leg_vertical_m_s: 100}\n";

#[test]
fn banded_missions_climb_near_the_least_the_band_allows() {
    // alps-valley and bigtujunga-valley are refused at 120 m (cliffs taller than the band: see
    // tests/band_cli.rs), so is bigtujunga-200 with its own 60 m clearance (its start is at the foot
    // of one); with 30 m it fits, in AMSL and in terrain-relative altitudes (checked the same way).
    // Inside a 120 m band over its cliffs no leg keeps a 1 m/s climb at 15 m/s (the band wins,
    // see `a_band_the_slope_rule_cannot_keep_is_built_as_profiled_with_a_warning`): the band is
    // compared with a vehicle that climbs steeply, whose rule raises nothing.
    for extra in [
        format!("max_agl_m: 120\nclearance_m: 30\n{STEEP_VEHICLE}"),
        format!("max_agl_m: 120\nclearance_m: 30\naltitude: {{mode: terrain}}\n{STEEP_VEHICLE}"),
    ] {
        let extra = extra.as_str();
        let (up, least) = assert_near_least("bigtujunga-200", extra, Some(120.0));
        eprintln!("bigtujunga-200 {extra:?}: climb {up:.1} m, least {least:.1} m");
    }
}

#[test]
fn a_band_the_slope_rule_cannot_keep_is_built_as_profiled_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (m, terrain, _, _) = mission(
        dir.path(),
        "bigtujunga-200",
        "max_agl_m: 120\nclearance_m: 30\n",
    );
    let wpl = dir.path().join("band.waypoints");
    let out = antplan(&["export", m.to_str().unwrap(), "-o", wpl.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(
            "warning: seq 1: keeping every leg within the vehicle's climb 1 m/s and descent 1 m/s at 15 m/s"
        ) && err.contains("above the max_agl_m")
            && err.contains("leg(s) stay steeper than that: seq "),
        "{err}"
    );
    // The band and the clearance hold all the same.
    check(&wpl, &terrain, 30.0, Some(120.0));
}

#[test]
fn the_lowest_profile_climbs_far_more_on_the_alps() {
    // The old profile, kept as `altitude: {profile: lowest}`, dives into the Reuss valley and
    // climbs back out: the measurement the energy profile is for.
    let dir = tempfile::tempdir().unwrap();
    // With the slope rule the lowest profile cannot dive as steeply (see STEEP_VEHICLE).
    let lowest = format!("altitude: {{profile: lowest}}\n{STEEP_VEHICLE}");
    let (m, terrain, _, _) = mission(dir.path(), "alps-valley", &lowest);
    let wpl = dir.path().join("low.waypoints");
    let out = antplan(&[
        "export",
        m.to_str().unwrap(),
        "-o",
        wpl.to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    check(&wpl, &terrain, 60.0, None);
    let grid = load_grid(&terrain);
    let low = climb(&flown(&grid, &std::fs::read_to_string(&wpl).unwrap()));
    let (energy, _) = assert_near_least("alps-valley", STEEP_VEHICLE, None);
    assert!(
        low > 3.0 * energy,
        "lowest {low:.0} m, energy {energy:.0} m"
    );
}
