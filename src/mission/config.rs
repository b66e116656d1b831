//! The mission file (`missions/*.yaml`): what to plan, over which terrain, and how to fly it.
//!
//! Units are in the key names (`clearance_m`, `lat_deg`). Unknown keys are an error. All paths are
//! relative to the mission file; resolving them is the caller's job (this module reads no files).
//!
//! ```yaml
//! name: paper-30x30
//! terrain: ../terrain/paper-30x30.yaml
//! start: {row: 0, col: 0}               # or {lat_deg: .., lon_deg: ..}
//! goal: {row: 29, col: 29}
//! planner: {algorithm: refined, ants: 50, iterations: 30, seed: 1}
//! clearance_m: 30
//! max_altitude_m: 2500                 # optional ceiling: higher terrain becomes an obstacle
//! max_agl_m: 120                       # optional: at most this high above the ground below
//! altitude: {mode: amsl, profile: energy} # amsl | relative | terrain; energy | lowest
//! speeds: {climb_m_s: 2.5, descent_m_s: 1.5, leg_vertical_m_s: 1} # optional: the vehicle's speeds (ArduCopter's defaults; legs at most 1 m/s up or down)
//! max_flight_time_s: 900               # optional: refuse longer missions
//! terrain_margin_m: 1000               # a tile-set terrain without crop: how far around the mission it reaches
//! smoothing: none                      # none | line-of-sight
//! finish: land                         # land | rtl
//! cruise_speed_m_s: 8                  # optional: adds DO_CHANGE_SPEED
//! hold_s: 0
//! acceptance_radius_m: 2              # 0: the autopilot's own (PX4 NAV_ACC_RAD, ArduCopter WPNAV_RADIUS)
//! no_fly:
//!   - name: school
//!     polygon: [{lat_deg: .., lon_deg: ..}, ...]
//! fence:                               # optional: geofence for the vehicle (see crate::mission::fence)
//!   enable: false                      # true: also set FENCE_* parameters on upload
//!   inclusion: {polygon: [...]}        # or {circle: {center: {lat_deg, lon_deg}, radius_m}}; default: the terrain
//!   exclude_no_fly: true               # every no_fly polygon is an exclusion polygon too
//!   exclusion_circles: [{center: {lat_deg: .., lon_deg: ..}, radius_m: 20}]
//!   margin_m: 2                        # ArduPilot FENCE_MARGIN
//!   return_point: {lat_deg: .., lon_deg: ..}
//! rally:                               # optional rally points, altitude above home
//!   - {name: field, lat_deg: .., lon_deg: .., alt_m: 40}
//! ```

use serde::{Deserialize, Serialize};

use crate::geo::LatLon;
use crate::planner::{PlannerConfig, StartPath};
use crate::terrain::Cell;

/// A start or goal: a grid cell, or a WGS84 position that the grid's georeference maps to a cell.
///
/// Written `{row: R, col: C}` or `{lat_deg: LAT, lon_deg: LON}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged, try_from = "PlaceRepr")]
pub enum Place {
    /// A cell given by row and column.
    Cell(CellRef),
    /// A position in degrees.
    LatLon(LatLon),
}

/// The keys a place may have; [`Place`] checks that exactly one pair is given.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlaceRepr {
    row: Option<usize>,
    col: Option<usize>,
    lat_deg: Option<f64>,
    lon_deg: Option<f64>,
}

/// A place with neither pair of keys complete, or both.
#[derive(Debug, thiserror::Error)]
#[error("a place is either {{row, col}} or {{lat_deg, lon_deg}}")]
struct PlaceKeys;

impl TryFrom<PlaceRepr> for Place {
    type Error = PlaceKeys;
    fn try_from(p: PlaceRepr) -> Result<Self, PlaceKeys> {
        match p {
            PlaceRepr {
                row: Some(row),
                col: Some(col),
                lat_deg: None,
                lon_deg: None,
            } => Ok(Place::Cell(CellRef { row, col })),
            PlaceRepr {
                row: None,
                col: None,
                lat_deg: Some(lat_deg),
                lon_deg: Some(lon_deg),
            } => Ok(Place::LatLon(LatLon { lat_deg, lon_deg })),
            _ => Err(PlaceKeys),
        }
    }
}

/// `{row, col}` in a mission file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellRef {
    /// Row, 0 = north edge.
    pub(crate) row: usize,
    /// Column, 0 = west edge.
    pub(crate) col: usize,
}

impl From<CellRef> for Cell {
    fn from(c: CellRef) -> Self {
        Cell::new(c.row, c.col)
    }
}

/// How waypoint altitudes are referenced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AltitudeMode {
    /// Metres above mean sea level (MAV_FRAME_GLOBAL), computed from our terrain.
    #[default]
    Amsl,
    /// Metres above home, the start cell's elevation (MAV_FRAME_GLOBAL_RELATIVE_ALT).
    Relative,
    /// Metres above the terrain under the vehicle (MAV_FRAME_GLOBAL_TERRAIN_ALT).
    Terrain,
}

/// How waypoint altitudes are chosen between the floor (`clearance_m` above the terrain within half
/// a cell) and the top (`max_altitude_m`, and the `max_agl_m` band when set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum ProfileKind {
    /// The least energy: climb once, as little as the path needs, never re-climb what was given
    /// away, descend towards the goal ([`crate::mission::energy`]).
    #[default]
    Energy,
    /// Every waypoint at its lowest safe altitude (the profile of antplan 0.x): follows the terrain
    /// up and down.
    Lowest,
}

/// The `altitude:` block.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AltitudeConfig {
    /// Altitude reference of the exported items.
    #[serde(default)]
    pub mode: AltitudeMode,
    /// How altitudes are chosen: `energy` (default) or `lowest`.
    #[serde(default)]
    pub(crate) profile: ProfileKind,
}

/// ArduCopter's default horizontal waypoint speed, m/s (AC_WPNav.cpp: `WPNAV_SPEED` 1000 cm/s).
const DEFAULT_HORIZONTAL_M_S: f64 = 10.0;
/// ArduCopter's default climb speed between waypoints, m/s (AC_WPNav.cpp: `WPNAV_SPEED_UP`
/// 250 cm/s); the auto take-off climbs at it too.
const DEFAULT_CLIMB_M_S: f64 = 2.5;
/// ArduCopter's default descent speed between waypoints, m/s (AC_WPNav.cpp: `WPNAV_SPEED_DN`
/// 150 cm/s); LAND descends at it down to `LAND_ALT_LOW`.
const DEFAULT_DESCENT_M_S: f64 = 1.5;
/// ArduCopter's final landing speed, m/s (`LAND_SPEED` 50 cm/s below `LAND_ALT_LOW`).
const DEFAULT_LAND_M_S: f64 = 0.5;
/// ArduCopter's `LAND_ALT_LOW` default, metres above the ground: where LAND slows to `LAND_SPEED`.
pub(crate) const LAND_ALT_LOW_M: f64 = 10.0;
/// The fastest a leg climbs or descends at the cruise speed by default, m/s (`speeds.leg_vertical_m_s`):
/// below both autopilots' own limits (ArduCopter 2.5 up / 1.5 down, PX4 `MPC_Z_V_AUTO_UP` 3 /
/// `MPC_Z_V_AUTO_DN` 1.5), because PX4 reaches a waypoint only within `NAV_MC_ALT_RAD` (0.8 m)
/// of its altitude and, measured on PX4 SIH at 8 m/s, overshoots it by about 0.75 s × the
/// vertical speed a climb ends with (1.6-1.8 m at 2.5 m/s: missed, and it flies on; 0.66 m at
/// 1 m/s: reached).
const DEFAULT_LEG_VERTICAL_M_S: f64 = 1.0;
/// The range of every `speeds:` value, m/s.
const SPEED_RANGE_M_S: std::ops::RangeInclusive<f64> = 0.05..=100.0;
/// Largest `max_flight_time_s`, seconds (a day).
const MAX_FLIGHT_TIME_S: f64 = 86_400.0;

/// The `speeds:` block: the vehicle's speeds for the flight time and the profile's gradients. Every
/// key optional; the defaults are ArduCopter's.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Speeds {
    /// Horizontal speed between waypoints, m/s, when `cruise_speed_m_s` is not set (the vehicle's
    /// `WPNAV_SPEED`). Default 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) horizontal_m_s: Option<f64>,
    /// Climb speed, m/s (`WPNAV_SPEED_UP`; the take-off too). Default 2.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) climb_m_s: Option<f64>,
    /// Descent speed, m/s (`WPNAV_SPEED_DN`; LAND above `LAND_ALT_LOW`). Default 1.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) descent_m_s: Option<f64>,
    /// Final landing speed, m/s, over the last `LAND_ALT_LOW` 10 m (`LAND_SPEED`). Default 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) land_m_s: Option<f64>,
    /// The fastest a leg between waypoints climbs or descends at the horizontal speed, m/s (the
    /// legs' slope, with `climb_m_s` and `descent_m_s` when lower; not the take-off's nor the
    /// landing's). Default [`DEFAULT_LEG_VERTICAL_M_S`], 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    leg_vertical_m_s: Option<f64>,
}

/// How the planned cells become legs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Smoothing {
    /// Keep the planned cells' turning points.
    #[default]
    None,
    /// Replace stair-steps with straight legs where the leg keeps the half-cell obstacle margin.
    LineOfSight,
}

/// What the vehicle does at the goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Finish {
    /// NAV_LAND at the goal.
    #[default]
    Land,
    /// NAV_RETURN_TO_LAUNCH after the goal waypoint.
    Rtl,
}

/// A no-fly zone: a simple polygon in WGS84 degrees, rasterised onto the grid as obstacles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoFlyZone {
    /// A name for messages.
    #[serde(default)]
    pub name: Option<String>,
    /// The vertices (at least three), in order; the polygon closes itself.
    pub polygon: Vec<LatLon>,
}

/// What the daemon does with a mission whose vehicle is armed (flying, or about to).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum InFlight {
    /// Wait (job `held`) until the vehicle disarms; never replace a mission being flown.
    #[default]
    Hold,
    /// Upload anyway, replacing the mission the vehicle may be flying.
    Replace,
}

/// A circle in a mission file: `{center: {lat_deg, lon_deg}, radius_m}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CircleConfig {
    /// The centre.
    pub(crate) center: LatLon,
    /// The radius, metres (0 < r ≤ [`MAX_FENCE_RADIUS_M`]).
    pub(crate) radius_m: f64,
}

/// The `fence.inclusion` key: exactly one of `polygon` or `circle`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct InclusionConfig {
    /// An inclusion polygon (3 ..= [`MAX_FENCE_VERTICES`] vertices, the polygon closes itself).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) polygon: Option<Vec<LatLon>>,
    /// An inclusion circle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) circle: Option<CircleConfig>,
}

fn default_true() -> bool {
    true
}
fn default_fence_margin_m() -> f64 {
    // ArduPilot's FENCE_MARGIN default (AC_Fence.cpp: AC_FENCE_MARGIN_DEFAULT 2.0f).
    2.0
}

/// The `fence:` block: the geofence the vehicle itself enforces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FenceConfig {
    /// Also set the vehicle's FENCE_* parameters (FENCE_ENABLE, FENCE_TYPE, FENCE_ALT_MAX from
    /// `max_altitude_m`, FENCE_MARGIN) on upload. Default false: a ground station does not change a
    /// vehicle's parameters unasked; the fence items are uploaded either way.
    #[serde(default)]
    pub(crate) enable: bool,
    /// The inclusion fence; default: the terrain's extent, up to a quarter cell inside its edge
    /// (less on cells under 10 m, so that the path stays `margin_m` inside it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) inclusion: Option<InclusionConfig>,
    /// Every `no_fly` polygon becomes an exclusion polygon too. Default true.
    #[serde(default = "default_true")]
    pub(crate) exclude_no_fly: bool,
    /// More exclusion zones, as circles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) exclusion_circles: Vec<CircleConfig>,
    /// How far the path must stay inside the inclusion fence and outside every exclusion zone,
    /// metres (ArduPilot FENCE_MARGIN; default 2).
    #[serde(default = "default_fence_margin_m")]
    pub(crate) margin_m: f64,
    /// Where the vehicle goes on a breach when FENCE_ACTION says so (MAV_CMD_NAV_FENCE_RETURN_POINT).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) return_point: Option<LatLon>,
}

impl FenceConfig {
    /// The `fence:` block with every default: the terrain's extent as the inclusion fence, the
    /// mission's no-fly zones as exclusions, not enabled, the default margin.
    pub(crate) fn defaults() -> FenceConfig {
        FenceConfig {
            enable: false,
            inclusion: None,
            exclude_no_fly: true,
            exclusion_circles: Vec::new(),
            margin_m: default_fence_margin_m(),
            return_point: None,
        }
    }
}

/// A rally point: `{name, lat_deg, lon_deg, alt_m}`, `alt_m` above home as ArduPilot keeps them
/// (AP_Rally stores rally altitudes relative to home unless a flag says otherwise).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RallyPointConfig {
    /// A name for messages.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) name: Option<String>,
    /// Latitude, degrees.
    pub(crate) lat_deg: f64,
    /// Longitude, degrees.
    pub(crate) lon_deg: f64,
    /// Altitude above home (the start's terrain), metres.
    pub(crate) alt_m: f64,
}

fn default_clearance_m() -> f64 {
    30.0
}
/// 2 m, ArduCopter's `WPNAV_RADIUS`: small enough that the vehicle follows the planned corners.
/// PX4's own radius (0 here: `NAV_ACC_RAD`, 10 m) cuts each corner by up to 7 m at a right angle,
/// over what the corner passes beside; at 2 m a PX4 needs `NAV_MC_ALT_RAD` of 4 m to reach the
/// waypoints ([`crate::mission::acceptance`], which `antplan upload` checks).
fn default_acceptance_radius_m() -> f64 {
    2.0
}

/// A parsed mission file. Use [`MissionFile::from_yaml`], which also validates it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionFile {
    /// A name for reports; defaults to the file stem.
    #[serde(default)]
    pub name: Option<String>,
    /// The terrain YAML (or a DEM file: `.asc`, `.hgt`, `.tif`), relative to the mission file.
    pub terrain: String,
    /// Where the path starts (take-off).
    pub start: Place,
    /// Where the path ends (landing).
    pub goal: Place,
    /// The planner block; every key optional.
    #[serde(default)]
    pub planner: PlannerConfig,
    /// Minimum height above the highest terrain under every leg, metres. Default 30.
    #[serde(default = "default_clearance_m")]
    pub clearance_m: f64,
    /// Ceiling, metres AMSL: terrain higher than `max_altitude_m - clearance_m` becomes an obstacle.
    #[serde(default)]
    pub max_altitude_m: Option<f64>,
    /// Optional top of the height band, metres above the ground directly below every point of every
    /// leg (EU open category: 120 m; FAA Part 107: 400 ft = 121.92 m, so write 121.9). Legs that cannot
    /// stay under it are split into waypoints that follow the terrain; a mission where the floor
    /// (`clearance_m` above the highest terrain within half a cell) is above it somewhere is refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) max_agl_m: Option<f64>,
    /// Altitude reference of the exported items.
    #[serde(default)]
    pub altitude: AltitudeConfig,
    /// How planned cells become legs.
    #[serde(default)]
    pub smoothing: Smoothing,
    /// What the vehicle does at the goal.
    #[serde(default)]
    pub finish: Finish,
    /// Cruise speed in m/s; when set the mission starts with DO_CHANGE_SPEED.
    #[serde(default)]
    pub(crate) cruise_speed_m_s: Option<f64>,
    /// Hold time at each waypoint, seconds (NAV_WAYPOINT param 1).
    #[serde(default)]
    pub(crate) hold_s: f64,
    /// Acceptance radius of each waypoint, metres (NAV_WAYPOINT param 2; 0: the autopilot's own,
    /// PX4 `NAV_ACC_RAD`). Default 2 (see `default_acceptance_radius_m`).
    #[serde(default = "default_acceptance_radius_m")]
    pub(crate) acceptance_radius_m: f64,
    /// No-fly zones, rasterised onto the grid as obstacles.
    #[serde(default)]
    pub no_fly: Vec<NoFlyZone>,
    /// The geofence the vehicle enforces (uploaded as MAV_MISSION_TYPE_FENCE); none by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) fence: Option<FenceConfig>,
    /// Rally points (uploaded as MAV_MISSION_TYPE_RALLY): where RTL goes instead of home.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) rally: Vec<RallyPointConfig>,
    /// The vehicle's speeds, for the flight time and the profile.
    #[serde(default)]
    pub(crate) speeds: Speeds,
    /// Optional limit on the flight time (take-off to touch-down), seconds: a longer mission is
    /// refused with its figures.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) max_flight_time_s: Option<f64>,
    /// For a terrain that is a tile set without a `crop`: how far around the mission's places,
    /// zones, fence and rally points the terrain reaches, metres (the planner's room to go around;
    /// [`crate::mission::area`]). Default [`DEFAULT_TERRAIN_MARGIN_M`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) terrain_margin_m: Option<f64>,
    /// The daemon's vehicle name that should fly this mission (ignored by the CLI).
    #[serde(default)]
    pub(crate) vehicle: Option<String>,
    /// The daemon's interlock: `hold` (default) or `replace` a mission an armed vehicle flies
    /// (`antplan upload` takes `--in-flight` instead).
    #[serde(default)]
    pub(crate) in_flight: InFlight,
}

/// `terrain_margin_m` when the mission does not set it, metres.
pub const DEFAULT_TERRAIN_MARGIN_M: f64 = 1000.0;
/// The range of `terrain_margin_m`, metres.
const TERRAIN_MARGIN_RANGE_M: std::ops::RangeInclusive<f64> = 0.0..=50_000.0;

/// Largest `clearance_m`, metres: more is a typo, not a clearance.
pub const MAX_CLEARANCE_M: f64 = 1000.0;
/// The range of `max_altitude_m`, metres AMSL: from the lowest dry land to far above any UAV's
/// ceiling.
const CEILING_RANGE_M: std::ops::RangeInclusive<f64> = -500.0..=20_000.0;
/// The range of `max_agl_m`, metres above ground (it must also exceed `clearance_m`).
const MAX_AGL_RANGE_M: std::ops::RangeInclusive<f64> = 1.0..=10_000.0;
/// Largest `cruise_speed_m_s`, metres per second.
const MAX_CRUISE_SPEED_M_S: f64 = 100.0;
/// Largest `hold_s`, seconds.
const MAX_HOLD_S: f64 = 3600.0;
/// Largest `acceptance_radius_m`, metres.
const MAX_ACCEPTANCE_RADIUS_M: f64 = 1000.0;
/// Most vertices of one fence polygon: ArduPilot stores a polygon's vertex count in one byte
/// (AC_PolyFence_loader.cpp: `fence_storage.write_uint8(offset, vertex_count)`).
pub(crate) const MAX_FENCE_VERTICES: usize = 255;
/// Largest fence circle radius, metres.
pub(crate) const MAX_FENCE_RADIUS_M: f64 = 100_000.0;
/// Most exclusion circles in `fence.exclusion_circles`.
const MAX_FENCE_CIRCLES: usize = 100;
/// Largest `fence.margin_m`, metres.
pub const MAX_FENCE_MARGIN_M: f64 = 1000.0;
/// Most rally points (ArduPilot's RALLY_TOTAL is bounded by its storage; 100 is far above any board's).
pub(crate) const MAX_RALLY_POINTS: usize = 100;
/// The range of a rally point's `alt_m`, metres above home.
const RALLY_ALT_RANGE_M: std::ops::RangeInclusive<f64> = -1000.0..=10_000.0;

/// A mission file that does not parse or does not make sense.
#[derive(Debug, thiserror::Error)]
pub enum MissionConfigError {
    /// Malformed YAML or an unknown key; the message carries line and column (control characters
    /// of the quoted input escaped).
    #[error("{}", crate::escape::escape_control(&.0.to_string()))]
    Yaml(serde_yaml::Error),
    /// Nested too deep to be parsed at all ([`crate::mission::nesting`]).
    #[error("{0}")]
    Nesting(#[from] super::nesting::TooDeep),
    /// A value out of range.
    #[error("{key}: {reason}")]
    Invalid {
        /// The key, e.g. `clearance_m` or `planner.ants`.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl MissionFile {
    /// Parses and validates a mission file's text, and resolves its defaults
    /// ([`MissionFile::resolve_defaults`]).
    pub fn from_yaml(text: &str) -> Result<Self, MissionConfigError> {
        super::nesting::check_nesting(text)?;
        let mut m: MissionFile = serde_yaml::from_str(text)?;
        m.validate()?;
        m.resolve_defaults();
        Ok(m)
    }

    /// Fills in the defaults that depend on other keys: with `smoothing: line-of-sight`, an unset
    /// `planner.start_path` becomes `none`, since line-of-sight flies a staircase of steps
    /// straighter than the fewest-turn L (see [`StartPath`]). [`MissionFile::from_yaml`] calls it.
    pub fn resolve_defaults(&mut self) {
        if self.smoothing == Smoothing::LineOfSight {
            self.planner.start_path.get_or_insert(StartPath::None);
        }
    }

    /// Checks the ranges that serde cannot: `0 < clearance_m ≤` [`MAX_CLEARANCE_M`], `max_altitude_m`
    /// within [`CEILING_RANGE_M`], speeds, hold times and radii within their bounds, no-fly polygons
    /// of 3 vertices or more, start and goal positions within ±90° / ±180°, and the planner block
    /// (see [`crate::planner::PlannerConfig::validate`]).
    pub(crate) fn validate(&self) -> Result<(), MissionConfigError> {
        self.validate_heights()?;
        self.validate_flight()?;
        for (i, z) in self.no_fly.iter().enumerate() {
            if z.polygon.len() < 3 {
                return bad(&format!("no_fly[{i}].polygon"), "needs at least 3 vertices");
            }
        }
        self.validate_fence()?;
        for place in [("start", &self.start), ("goal", &self.goal)] {
            if let Place::LatLon(p) = place.1 {
                if !valid_latlon(p) {
                    return bad(
                        place.0,
                        "latitude must be within ±90° and longitude within ±180°",
                    );
                }
            }
        }
        self.planner.validate().map_err(MissionConfigError::planner)
    }

    /// `clearance_m`, `max_altitude_m` and `max_agl_m` within their ranges.
    fn validate_heights(&self) -> Result<(), MissionConfigError> {
        if !(self.clearance_m > 0.0 && self.clearance_m <= MAX_CLEARANCE_M) {
            return bad(
                "clearance_m",
                &format!(
                    "{} m is not within 0 < clearance_m ≤ {MAX_CLEARANCE_M} m",
                    self.clearance_m
                ),
            );
        }
        if let Some(c) = self.max_altitude_m {
            if !CEILING_RANGE_M.contains(&c) {
                return bad(
                    "max_altitude_m",
                    &format!(
                        "{c} m AMSL is not within {} ..= {} m",
                        CEILING_RANGE_M.start(),
                        CEILING_RANGE_M.end()
                    ),
                );
            }
        }
        if let Some(m) = self.max_agl_m {
            if !(MAX_AGL_RANGE_M.contains(&m) && m > self.clearance_m) {
                return bad(
                    "max_agl_m",
                    &format!(
                        "{m} m is not within {} ..= {} m and above clearance_m {} m",
                        MAX_AGL_RANGE_M.start(),
                        MAX_AGL_RANGE_M.end(),
                        self.clearance_m
                    ),
                );
            }
        }
        Ok(())
    }

    /// Speeds, hold time, acceptance radius, terrain margin and flight time within their ranges.
    fn validate_flight(&self) -> Result<(), MissionConfigError> {
        if let Some(v) = self.cruise_speed_m_s {
            if !(v > 0.0 && v <= MAX_CRUISE_SPEED_M_S) {
                return bad(
                    "cruise_speed_m_s",
                    &format!("{v} is not within 0 < cruise_speed_m_s ≤ {MAX_CRUISE_SPEED_M_S}"),
                );
            }
        }
        if !(self.hold_s >= 0.0 && self.hold_s <= MAX_HOLD_S) {
            return bad(
                "hold_s",
                &format!("{} is not within 0 ..= {MAX_HOLD_S} s", self.hold_s),
            );
        }
        if !(self.acceptance_radius_m >= 0.0 && self.acceptance_radius_m <= MAX_ACCEPTANCE_RADIUS_M)
        {
            return bad(
                "acceptance_radius_m",
                &format!(
                    "{} is not within 0 ..= {MAX_ACCEPTANCE_RADIUS_M} m",
                    self.acceptance_radius_m
                ),
            );
        }
        for (key, v) in [
            ("speeds.horizontal_m_s", self.speeds.horizontal_m_s),
            ("speeds.climb_m_s", self.speeds.climb_m_s),
            ("speeds.descent_m_s", self.speeds.descent_m_s),
            ("speeds.land_m_s", self.speeds.land_m_s),
            ("speeds.leg_vertical_m_s", self.speeds.leg_vertical_m_s),
        ] {
            if let Some(v) = v.filter(|v| !SPEED_RANGE_M_S.contains(v)) {
                return bad(
                    key,
                    &format!(
                        "{v} m/s is not within {} ..= {} m/s",
                        SPEED_RANGE_M_S.start(),
                        SPEED_RANGE_M_S.end()
                    ),
                );
            }
        }
        if let Some(m) = self.terrain_margin_m {
            if !TERRAIN_MARGIN_RANGE_M.contains(&m) {
                return bad(
                    "terrain_margin_m",
                    &format!(
                        "{m} m is not within {} ..= {} m",
                        TERRAIN_MARGIN_RANGE_M.start(),
                        TERRAIN_MARGIN_RANGE_M.end()
                    ),
                );
            }
        }
        if let Some(t) = self.max_flight_time_s {
            if !(t > 0.0 && t <= MAX_FLIGHT_TIME_S) {
                return bad(
                    "max_flight_time_s",
                    &format!("{t} s is not within 0 < max_flight_time_s ≤ {MAX_FLIGHT_TIME_S} s"),
                );
            }
        }
        Ok(())
    }
}

/// The refusal of `key`'s value, for `reason`.
fn bad(key: &str, reason: &str) -> Result<(), MissionConfigError> {
    Err(MissionConfigError::Invalid {
        key: key.into(),
        reason: reason.into(),
    })
}

/// Whether a position is a valid WGS84 latitude/longitude.
fn valid_latlon(p: &LatLon) -> bool {
    p.lat_deg.abs() <= 90.0 && p.lon_deg.abs() <= 180.0
}

impl MissionFile {
    /// The ranges of the `fence:` and `rally:` keys (the geometry, such as a polygon that crosses
    /// itself, is checked when the fence is built: [`crate::mission::fence::FencePlan::from_mission`]).
    fn validate_fence(&self) -> Result<(), MissionConfigError> {
        let bad = |key: String, reason: String| Err(MissionConfigError::Invalid { key, reason });
        let circle = |key: &str, c: &CircleConfig| {
            if !valid_latlon(&c.center) {
                return bad(
                    format!("{key}.center"),
                    "latitude must be within ±90° and longitude within ±180°".into(),
                );
            }
            if !(c.radius_m > 0.0 && c.radius_m <= MAX_FENCE_RADIUS_M) {
                return bad(
                    format!("{key}.radius_m"),
                    format!(
                        "{} m is not within 0 < radius_m ≤ {MAX_FENCE_RADIUS_M} m",
                        c.radius_m
                    ),
                );
            }
            Ok(())
        };
        if let Some(f) = &self.fence {
            if !(f.margin_m >= 0.0 && f.margin_m <= MAX_FENCE_MARGIN_M) {
                return bad(
                    "fence.margin_m".into(),
                    format!(
                        "{} m is not within 0 ..= {MAX_FENCE_MARGIN_M} m",
                        f.margin_m
                    ),
                );
            }
            if let Some(inc) = &f.inclusion {
                match (&inc.polygon, &inc.circle) {
                    (Some(poly), None) => {
                        if !(3..=MAX_FENCE_VERTICES).contains(&poly.len()) {
                            return bad(
                                "fence.inclusion.polygon".into(),
                                format!(
                                    "has {} vertices: ArduPilot takes 3 ..= {MAX_FENCE_VERTICES}",
                                    poly.len()
                                ),
                            );
                        }
                        if let Some(i) = poly.iter().position(|p| !valid_latlon(p)) {
                            return bad(
                                format!("fence.inclusion.polygon[{i}]"),
                                "latitude must be within ±90° and longitude within ±180°".into(),
                            );
                        }
                    }
                    (None, Some(c)) => circle("fence.inclusion.circle", c)?,
                    _ => {
                        return bad(
                            "fence.inclusion".into(),
                            "give either {polygon: [...]} or {circle: {center, radius_m}}".into(),
                        )
                    }
                }
            }
            if f.exclusion_circles.len() > MAX_FENCE_CIRCLES {
                return bad(
                    "fence.exclusion_circles".into(),
                    format!(
                        "{} circles: at most {MAX_FENCE_CIRCLES}",
                        f.exclusion_circles.len()
                    ),
                );
            }
            for (i, c) in f.exclusion_circles.iter().enumerate() {
                circle(&format!("fence.exclusion_circles[{i}]"), c)?;
            }
            if let Some(p) = &f.return_point {
                if !valid_latlon(p) {
                    return bad(
                        "fence.return_point".into(),
                        "latitude must be within ±90° and longitude within ±180°".into(),
                    );
                }
            }
            if f.exclude_no_fly {
                for (i, z) in self.no_fly.iter().enumerate() {
                    if z.polygon.len() > MAX_FENCE_VERTICES {
                        return bad(
                            format!("no_fly[{i}].polygon"),
                            format!(
                                "has {} vertices: as a fence exclusion polygon ArduPilot takes at most {MAX_FENCE_VERTICES} (or set fence.exclude_no_fly: false)",
                                z.polygon.len()
                            ),
                        );
                    }
                }
            }
        }
        if self.rally.len() > MAX_RALLY_POINTS {
            return bad(
                "rally".into(),
                format!("{} points: at most {MAX_RALLY_POINTS}", self.rally.len()),
            );
        }
        for (i, r) in self.rally.iter().enumerate() {
            if !(r.lat_deg.abs() <= 90.0 && r.lon_deg.abs() <= 180.0) {
                return bad(
                    format!("rally[{i}]"),
                    "latitude must be within ±90° and longitude within ±180°".into(),
                );
            }
            if !RALLY_ALT_RANGE_M.contains(&r.alt_m) {
                return bad(
                    format!("rally[{i}].alt_m"),
                    format!(
                        "{} m is not within {} ..= {} m above home",
                        r.alt_m,
                        RALLY_ALT_RANGE_M.start(),
                        RALLY_ALT_RANGE_M.end()
                    ),
                );
            }
        }
        Ok(())
    }
}

impl MissionFile {
    /// The horizontal speed the flight time assumes, m/s: `cruise_speed_m_s`, else
    /// `speeds.horizontal_m_s`, else [`DEFAULT_HORIZONTAL_M_S`].
    pub(crate) fn horizontal_m_s(&self) -> f64 {
        self.cruise_speed_m_s
            .or(self.speeds.horizontal_m_s)
            .unwrap_or(DEFAULT_HORIZONTAL_M_S)
    }
    /// The speeds that bound a leg's slope ([`crate::mission::slope`]): [`Self::horizontal_m_s`],
    /// and [`Self::climb_m_s`] and [`Self::descent_m_s`] each at most `speeds.leg_vertical_m_s`
    /// ([`DEFAULT_LEG_VERTICAL_M_S`]). The flight time takes a leg at the slower of its horizontal
    /// and vertical times with the same speeds, so a leg within them takes its horizontal time.
    pub(crate) fn slope_limits(&self) -> crate::mission::slope::SlopeLimits {
        let leg_m_s = self
            .speeds
            .leg_vertical_m_s
            .unwrap_or(DEFAULT_LEG_VERTICAL_M_S);
        crate::mission::slope::SlopeLimits {
            horizontal_m_s: self.horizontal_m_s(),
            climb_m_s: self.climb_m_s().min(leg_m_s),
            descent_m_s: self.descent_m_s().min(leg_m_s),
        }
    }
    /// The climb speed, m/s (`speeds.climb_m_s` or [`DEFAULT_CLIMB_M_S`]).
    pub(crate) fn climb_m_s(&self) -> f64 {
        self.speeds.climb_m_s.unwrap_or(DEFAULT_CLIMB_M_S)
    }
    /// The descent speed, m/s (`speeds.descent_m_s` or [`DEFAULT_DESCENT_M_S`]).
    pub(crate) fn descent_m_s(&self) -> f64 {
        self.speeds.descent_m_s.unwrap_or(DEFAULT_DESCENT_M_S)
    }
    /// The final landing speed, m/s (`speeds.land_m_s` or [`DEFAULT_LAND_M_S`]).
    pub(crate) fn land_m_s(&self) -> f64 {
        self.speeds.land_m_s.unwrap_or(DEFAULT_LAND_M_S)
    }
}

impl From<serde_yaml::Error> for MissionConfigError {
    fn from(e: serde_yaml::Error) -> Self {
        MissionConfigError::Yaml(e)
    }
}

impl MissionConfigError {
    /// A planner parameter's error, keyed `planner.KEY`.
    pub(crate) fn planner(e: crate::planner::ParamError) -> Self {
        MissionConfigError::Invalid {
            key: format!("planner.{}", e.key),
            reason: e.reason,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_mission_takes_defaults() {
        let m = MissionFile::from_yaml(
            "terrain: t.yaml\nstart: {row: 0, col: 1}\ngoal: {lat_deg: 47.1, lon_deg: 8.5}\n",
        )
        .unwrap();
        assert_eq!(m.start, Place::Cell(CellRef { row: 0, col: 1 }));
        assert!(matches!(m.goal, Place::LatLon(_)));
        assert_eq!(m.clearance_m, 30.0);
        assert_eq!(m.finish, Finish::Land);
    }

    #[test]
    fn unknown_key_is_an_error_with_its_name() {
        let e = MissionFile::from_yaml(
            "terrain: t.yaml\nstart: {row: 0, col: 1}\ngoal: {row: 1, col: 1}\nclearence_m: 3\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("clearence_m"), "{e}");
    }

    #[test]
    fn a_place_needs_one_whole_pair() {
        for (bad, says) in [
            ("{rw: 1, col: 1}", "unknown field `rw`"),
            ("{row: 1}", "either {row, col} or {lat_deg, lon_deg}"),
            (
                "{row: 1, col: 1, lat_deg: 3}",
                "either {row, col} or {lat_deg, lon_deg}",
            ),
        ] {
            let e = MissionFile::from_yaml(&format!(
                "terrain: t.yaml\nstart: {{row: 0, col: 1}}\ngoal: {bad}\n"
            ))
            .unwrap_err()
            .to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn physical_values_are_range_checked() {
        for (extra, key) in [
            ("clearance_m: 1e9", "clearance_m"),
            ("clearance_m: 0", "clearance_m"),
            ("clearance_m: .nan", "clearance_m"),
            ("max_altitude_m: 1e308", "max_altitude_m"),
            ("max_altitude_m: -1e300", "max_altitude_m"),
            ("max_agl_m: 20", "max_agl_m"),
            ("max_agl_m: .nan", "max_agl_m"),
            ("max_agl_m: 1e9", "max_agl_m"),
            ("cruise_speed_m_s: 1e6", "cruise_speed_m_s"),
            ("hold_s: 1e12", "hold_s"),
            ("speeds: {climb_m_s: 0}", "speeds.climb_m_s"),
            ("speeds: {descent_m_s: .nan}", "speeds.descent_m_s"),
            ("terrain_margin_m: -1", "terrain_margin_m"),
            ("terrain_margin_m: 50001", "terrain_margin_m"),
            ("terrain_margin_m: .nan", "terrain_margin_m"),
            ("max_flight_time_s: -1", "max_flight_time_s"),
            ("max_flight_time_s: 1e9", "max_flight_time_s"),
            ("acceptance_radius_m: .inf", "acceptance_radius_m"),
            ("planner: {iterations: 1000000000}", "planner.iterations"),
            ("planner: {ants: 1000000000}", "planner.ants"),
        ] {
            let e = MissionFile::from_yaml(&format!(
                "terrain: t.yaml\nstart: {{row: 0, col: 1}}\ngoal: {{row: 1, col: 1}}\n{extra}\n"
            ))
            .unwrap_err()
            .to_string();
            assert!(e.starts_with(&format!("{key}: ")), "{extra}: {e}");
        }
    }

    #[test]
    fn a_quoted_key_is_escaped() {
        let e = MissionFile::from_yaml(
            "terrain: t.yaml\nstart: {row: 0, col: 1}\ngoal: {row: 1, col: 1}\n\"x\\e[2J\": 3\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("unknown field `x\\u{1b}[2J`"), "{e}");
        assert!(!e.contains('\u{1b}'), "{e}");
    }

    #[test]
    fn fence_keys_take_defaults_and_are_range_checked() {
        let base = "terrain: t.yaml\nstart: {row: 0, col: 1}\ngoal: {row: 1, col: 1}\n";
        let m = MissionFile::from_yaml(&format!(
            "{base}fence: {{}}\nrally: [{{lat_deg: 47, lon_deg: 8, alt_m: 30}}]\n"
        ))
        .unwrap();
        let f = m.fence.unwrap();
        assert!(!f.enable && f.exclude_no_fly && f.inclusion.is_none());
        assert_eq!(f.margin_m, 2.0);
        assert_eq!(m.rally.len(), 1);
        for (extra, key) in [
            ("fence: {margin_m: -1}", "fence.margin_m"),
            ("fence: {inclusion: {}}", "fence.inclusion"),
            (
                "fence: {inclusion: {polygon: [{lat_deg: 1, lon_deg: 1}]}}",
                "fence.inclusion.polygon",
            ),
            (
                "fence: {inclusion: {circle: {center: {lat_deg: 1, lon_deg: 1}, radius_m: 0}}}",
                "fence.inclusion.circle.radius_m",
            ),
            (
                "fence: {exclusion_circles: [{center: {lat_deg: 91, lon_deg: 1}, radius_m: 5}]}",
                "fence.exclusion_circles[0].center",
            ),
            (
                "fence: {return_point: {lat_deg: 1, lon_deg: 200}}",
                "fence.return_point",
            ),
            (
                "rally: [{lat_deg: 1, lon_deg: 1, alt_m: .nan}]",
                "rally[0].alt_m",
            ),
        ] {
            let e = MissionFile::from_yaml(&format!("{base}{extra}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("{key}: ")), "{extra}: {e}");
        }
        let e = MissionFile::from_yaml(&format!("{base}fence: {{margn_m: 3}}\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("margn_m"), "{e}");
    }

    #[test]
    fn negative_clearance_is_rejected() {
        let e = MissionFile::from_yaml(
            "terrain: t.yaml\nstart: {row: 0, col: 1}\ngoal: {row: 1, col: 1}\nclearance_m: -3\n",
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("clearance_m"), "{e}");
    }
}
