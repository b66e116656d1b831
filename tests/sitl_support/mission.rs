//! A bundled mission as the SITL tests use it: its items as `antplan export` builds them (the
//! binary, so that the tests fly exactly what a user would upload), its terrain grid as the
//! library loads it, and what the flight checks need (clearance, no-fly zones).

use std::path::{Path, PathBuf};

use antplan::mission::{Command, MissionFile, MissionItem};
use antplan::terrain::Grid;

/// A planned mission.
pub struct Planned {
    /// The mission's name (file stem).
    pub name: String,
    /// The mission file.
    pub path: PathBuf,
    /// Its settings.
    pub file: MissionFile,
    /// The items, seq 0 = home (MAV_FRAME_GLOBAL, the start's terrain elevation).
    pub items: Vec<MissionItem>,
    /// The mission's terrain, heights as our grid has them (before obstacles are added).
    pub grid: Grid,
    /// The `.waypoints` file the items were read from.
    pub waypoints: PathBuf,
    /// The mission's flight time estimate, seconds from take-off to touch-down
    /// (`antplan plan --json`'s `flight.time_s`: cruise, climb and descent speeds, no acceleration).
    pub estimate_s: f64,
}

impl Planned {
    /// Home: (lat, lon, metres AMSL) of seq 0, the start at its terrain's elevation.
    pub fn home(&self) -> (f64, f64, f64) {
        let h = &self.items[0];
        (h.lat_deg, h.lon_deg, f64::from(h.alt_m))
    }

    /// The seqs of the navigation items after home (take-off, waypoints, landing), in order.
    pub fn nav_seqs(&self) -> Vec<u16> {
        self.items[1..]
            .iter()
            .filter(|i| is_nav(i.command))
            .map(|i| i.seq)
            .collect()
    }
}

/// Whether a command moves the vehicle (a NAV_* command with a position).
pub fn is_nav(c: Command) -> bool {
    matches!(
        c,
        Command::NAV_WAYPOINT
            | Command::NAV_TAKEOFF
            | Command::NAV_LAND
            | Command::NAV_RETURN_TO_LAUNCH
    )
}

/// The bundled missions (`missions/*.yaml`), sorted by name.
pub fn bundled() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(super::root().join("missions"))
        .expect("missions/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    out.sort();
    out
}

/// Plans `mission` with `antplan export` into `dir` and loads what the checks need.
pub fn plan(mission: &Path, dir: &Path) -> Planned {
    let name = mission
        .file_stem()
        .expect("a file name")
        .to_string_lossy()
        .into_owned();
    let waypoints = dir.join(format!("{name}.waypoints"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
        .arg("export")
        .arg(mission)
        .arg("-o")
        .arg(&waypoints)
        .arg("-q")
        .output()
        .expect("antplan export runs");
    assert!(
        out.status.success(),
        "antplan export {}: {}",
        mission.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&waypoints).expect("the exported file");
    let items = antplan::mission::import::parse_mission_file(&format!("{name}.waypoints"), &text)
        .expect("antplan reads what it wrote");
    let file = MissionFile::from_yaml(&std::fs::read_to_string(mission).expect("mission file"))
        .expect("a valid mission file");
    let grid = load_grid(
        &mission.parent().expect("a folder").join(&file.terrain),
        antplan::mission::area::terrain_area(&file).as_ref(),
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
        .arg("plan")
        .arg(mission)
        .arg("--json")
        .output()
        .expect("antplan plan runs");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("plan --json");
    let estimate_s = json["flight"]["time_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("no flight.time_s: {json}"));
    Planned {
        estimate_s,
        name,
        path: mission.to_path_buf(),
        file,
        items,
        grid,
        waypoints,
    }
}

/// Loads a terrain file (YAML or DEM) through the library; a tile set for the mission's `area`.
pub fn load_grid(path: &Path, area: Option<&antplan::terrain::window::LatLonBox>) -> Grid {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let dir = path.parent().expect("a folder").to_path_buf();
    let mut files = antplan::files::TerrainDir::new(&dir);
    antplan::terrain::load_for_area(&path.display().to_string(), &bytes, &mut files, area)
        .map(|(grid, _)| grid)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The alps-valley mission with its `terrain:` line naming `terrain` instead.
pub fn alps_valley_over(terrain: &str) -> String {
    let text = std::fs::read_to_string(super::root().join("missions/alps-valley.yaml"))
        .expect("missions/alps-valley.yaml");
    text.lines()
        .map(|l| {
            if l.starts_with("terrain:") {
                format!("terrain: {terrain}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Writes into `dir` a wider crop of alps-valley's SRTM tile (`alps-wide.yaml`, 46.65..46.85°N
/// 8.45..8.80°E, beside a copy of `N46E008.hgt`) and alps-valley over it
/// (`alps-wide-valley.yaml`); returns the mission's path. The bundled crop ends 400 m west of the
/// start, closer than the blocks ArduPilot reads and asks for around itself (2.8 × 3.2 km).
pub fn alps_wide_valley(dir: &Path) -> PathBuf {
    std::fs::copy(
        super::root().join("terrain/N46E008.hgt"),
        dir.join("N46E008.hgt"),
    )
    .expect("copy N46E008.hgt");
    std::fs::write(
        dir.join("alps-wide.yaml"),
        "name: alps-wide\nsource:\n  path: N46E008.hgt\n\
         crop: {north_lat_deg: 46.85, south_lat_deg: 46.65, west_lon_deg: 8.45, east_lon_deg: 8.80}\n\
         voids: obstacle\n",
    )
    .expect("write alps-wide.yaml");
    let mission = dir.join("alps-wide-valley.yaml");
    std::fs::write(&mission, alps_valley_over("alps-wide.yaml")).expect("write the mission");
    mission
}
