//! Turning a planned path into mission items at a safe altitude: [`build`].
//!
//! 1. The planned cells are reduced to their turning points, then optionally smoothed by line of sight
//!    ([`crate::mission::waypoints`]).
//! 2. Each waypoint is the centre of its cell, rounded to MAVLink's 1e-7° (what MISSION_ITEM_INT and the
//!    autopilot store), so every export and the vehicle hold the very same positions.
//! 3. Altitudes come from [`crate::mission::profile::safe_altitudes`] on those rounded positions, then
//!    are converted to the mission's altitude frame and rounded *up* to the centimetre
//!    ([`alt_up_f32`]): files show two decimals at most and never fly below the profile.
//! 4. The items are checked again by [`crate::mission::check::check_items`], the code that checks other
//!    tools' files, whose report gives the per-item terrain and clearance figures.
//!
//! Items: seq 0 home (the start, MAV_FRAME_GLOBAL at the start cell's elevation), NAV_TAKEOFF to the
//! first leg's altitude, DO_CHANGE_SPEED when `cruise_speed_m_s` is set, a NAV_WAYPOINT per waypoint
//! after the start (hold time and acceptance radius from the mission file), then NAV_LAND at the goal
//! or NAV_RETURN_TO_LAUNCH. Yaw parameters are 0 (ArduPilot ignores them on multicopter waypoints;
//! this is ArduPilot's home-at-seq-0 layout). DO_CHANGE_SPEED (ground speed, throttle unchanged) comes
//! right after the take-off so that it covers the first leg; ArduCopter before 4.5 drops a speed change
//! made during take-off (ArduPilot issue 21080, fixed in 4.5): on older firmware set WPNAV_SPEED.

use serde::Serialize;

use crate::geo::LatLon;
use crate::mission::any_angle::smooth_any_angle;
use crate::mission::band::{band_profile, BandError, BandPoint};
use crate::mission::check::AGL_TOLERANCE_M;
use crate::mission::check::{check_items, CheckReport, ItemCheck, LegCheck, RtlCheck};
use crate::mission::corridor::{corridor, GridPoint};
use crate::mission::energy::energy_profile;
use crate::mission::flight_time::{flight_time, horizontal_m, FlightEnd, FlightSpeeds, FlightTime};
use crate::mission::profile::{safe_altitudes, ProfileError};
use crate::mission::slope::{raise_to_slopes, SlopeLimits, SteepLeg};
use crate::mission::waypoints::{dedup, turning_points};
use crate::mission::{
    AltitudeMode, Command, Finish, Frame, MissionError, MissionFile, MissionItem, ProfileKind,
    Smoothing,
};
use crate::terrain::{Cell, Grid};

/// How many points the path had at each stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct WaypointCounts {
    /// Cells the planner returned.
    pub cells: usize,
    /// Turning points (collinear runs merged), start and goal included.
    pub turning_points: usize,
    /// Waypoints after smoothing (equal to `turning_points` without smoothing), start and goal included.
    pub smoothed: usize,
}

/// One waypoint of the built mission.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Waypoint {
    /// The item that flies to it (the take-off for the start).
    pub seq: u16,
    /// The path's grid cell it stands for (`position` is this cell's centre).
    pub cell: Cell,
    /// Its position (cell centre, rounded to 1e-7°).
    pub position: LatLon,
    /// Terrain elevation of its cell, metres AMSL.
    pub terrain_m: f64,
    /// Its altitude, metres AMSL, as written (after rounding up).
    pub alt_amsl_m: f64,
}

/// A mission built from a planned path: the items and what they fly over.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BuiltMission {
    /// The items, seq 0 = home.
    pub items: Vec<MissionItem>,
    /// Per item (same order): position, terrain, AMSL altitude, clearance of the leg ending there.
    pub info: Vec<ItemCheck>,
    /// Every leg with its lowest clearance.
    pub(crate) legs: Vec<LegCheck>,
    /// The waypoints, start first, goal last.
    pub waypoints: Vec<Waypoint>,
    /// Path sizes at each stage.
    pub counts: WaypointCounts,
    /// The altitude reference of the items.
    pub(crate) altitude_mode: AltitudeMode,
    /// The clearance the mission asked for, metres.
    pub(crate) clearance_m: f64,
    /// Home (the start): position and terrain elevation, metres AMSL.
    pub home: (LatLon, f64),
    /// What a straight return to launch needs, for `finish: rtl`.
    rtl: Option<RtlCheck>,
    /// The cruise speed, when the mission sets one.
    pub cruise_speed_m_s: Option<f64>,
    /// Things the operator must know before flying.
    pub warnings: Vec<String>,
    /// Distance, climb, descent and time, per leg and in total.
    pub flight: FlightTime,
    /// The height band's top above ground, when the mission sets one, metres.
    pub max_agl_m: Option<f64>,
}

impl BuiltMission {
    /// The leg with the lowest clearance.
    pub fn lowest_leg(&self) -> Option<&LegCheck> {
        self.legs
            .iter()
            .min_by(|a, b| a.min_clearance_m.total_cmp(&b.min_clearance_m))
    }

    /// The 3-D path the vehicle flies, as (position, metres AMSL): up from home's ground, through
    /// every waypoint, and down to the goal's ground when it lands there.
    pub fn flown_path(&self) -> Vec<(LatLon, f64)> {
        let mut out = vec![self.home];
        out.extend(self.waypoints.iter().map(|w| (w.position, w.alt_amsl_m)));
        let lands = self
            .items
            .last()
            .is_some_and(|i| i.command == Command::NAV_LAND);
        if let (true, Some(goal)) = (lands, self.waypoints.last()) {
            out.push((goal.position, goal.terrain_m));
        }
        out
    }
}

/// Rounds degrees to MAVLink's integer 1e-7° (dividing, so that the value is the `f64` nearest to the
/// decimal that an 8-decimal export writes).
pub(crate) fn round_e7(deg: f64) -> f64 {
    (deg * 1e7).round() / 1e7
}

/// The altitude to write for a profile altitude `alt_m`: the `f32` nearest to the first whole
/// centimetre at or above `alt_m` whose `f32` is not below `alt_m` (at most one centimetre more), so
/// that files show at most two decimals, read back as the same `f32`, and never fly lower than the
/// profile.
pub(crate) fn alt_up_f32(alt_m: f64) -> f32 {
    let mut cm = (alt_m * 100.0).ceil();
    for _ in 0..64 {
        let f = (cm / 100.0) as f32;
        let back = format!("{f}").parse::<f64>().map(|v| v as f32) == Ok(f);
        if f64::from(f) >= alt_m && back {
            return if f == 0.0 { 0.0 } else { f };
        }
        cm += 1.0;
    }
    // Beyond f32's centimetre range (over 100 km): still never round down.
    let mut f = alt_m as f32;
    while f64::from(f) < alt_m {
        f = f.next_up();
    }
    f
}

/// Item count and the seq of the item that flies to each of `n` waypoints. Layout: 0 home, 1 take-off
/// (the start waypoint), [2 speed], then waypoints 1.., then the finish.
fn layout(n: usize, mission: &MissionFile) -> Result<(usize, Vec<u16>), MissionError> {
    let speed_items = usize::from(mission.cruise_speed_m_s.is_some());
    let count = 2 + speed_items + (n - 1) + 1;
    let too_many = || MissionError::TooManyItems { count };
    crate::mission::list_size::list_count("mission", count).map_err(|_| too_many())?;
    let first_wp_seq = 2 + speed_items;
    let seqs = (0..n)
        .map(|k| u16::try_from(if k == 0 { 1 } else { first_wp_seq + k - 1 }))
        .collect::<Result<_, _>>()
        .map_err(|_| too_many())?;
    Ok((count, seqs))
}

/// A waypoint placed on the grid, before its altitude: its cell, its position as written (the cell
/// centre rounded to 1e-7°) and where that position falls on the grid.
#[derive(Debug, Clone, Copy)]
struct Placed {
    cell: Cell,
    position: LatLon,
    point: GridPoint,
}

/// A waypoint with its profile altitude: what the items are written from.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ProfiledWaypoint {
    /// Its cell (a cut's: the cell its position falls in).
    cell: Cell,
    /// Its position, rounded to 1e-7°.
    position: LatLon,
    /// The profile's altitude, metres AMSL (before rounding up to the centimetre).
    alt_m: f64,
}

/// How the altitudes are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Profile {
    /// `lowest` without `max_agl_m`: the lowest safe altitude at each waypoint, no cuts
    /// ([`safe_altitudes`]).
    Lowest,
    /// `lowest` with `max_agl_m`: a height band, with cuts where the band must step
    /// ([`band_profile`]).
    Band,
    /// `energy`: climbs and descents within the vehicle's gradients, with cuts
    /// ([`energy_profile`]).
    Energy,
}

impl Profile {
    fn of(mission: &MissionFile) -> Profile {
        match (mission.altitude.profile, mission.max_agl_m) {
            (ProfileKind::Lowest, None) => Profile::Lowest,
            (ProfileKind::Lowest, Some(_)) => Profile::Band,
            (ProfileKind::Energy, _) => Profile::Energy,
        }
    }

    /// The waypoints with their altitudes (and, for a band or an energy profile, the cuts it
    /// adds). `seqs` are the items of the waypoints as placed, for the errors.
    fn apply(
        self,
        grid: &Grid,
        mission: &MissionFile,
        placed: &[Placed],
        seqs: &[u16],
    ) -> Result<Vec<ProfiledWaypoint>, MissionError> {
        let points: Vec<GridPoint> = placed.iter().map(|p| p.point).collect();
        let band = match self {
            Profile::Lowest => {
                let alts =
                    safe_altitudes(grid, &points, mission.clearance_m, mission.max_altitude_m)
                        .map_err(|e| profile_error(e, mission, seqs))?;
                return Ok(placed
                    .iter()
                    .zip(alts)
                    .map(|(p, alt_m)| ProfiledWaypoint {
                        cell: p.cell,
                        position: p.position,
                        alt_m,
                    })
                    .collect());
            }
            Profile::Band => band_profile(
                grid,
                &points,
                mission.clearance_m,
                mission.max_agl_m.unwrap_or(f64::INFINITY),
                mission.max_altitude_m,
            ),
            Profile::Energy => energy_profile(
                grid,
                &points,
                mission.clearance_m,
                mission.max_agl_m,
                mission.max_altitude_m,
                grid.cell_size_m().ok_or(MissionError::NoGeoreference)?,
                mission.slope_limits().gradients(),
            ),
        }
        .map_err(|e| band_error(e, mission, placed))?;
        with_cuts(grid, placed, &band)
    }
}

/// Raises the profile's altitudes until no leg is steeper than the vehicle climbs or descends at
/// its cruise speed ([`raise_to_slopes`]; raising keeps the clearance), and refuses a raise above
/// the ceiling or the `max_agl_m` band at a waypoint. `seqs` are the waypoints' items. Returns
/// whether any altitude was raised.
fn within_slopes(
    grid: &Grid,
    mission: &MissionFile,
    route: &mut [ProfiledWaypoint],
    seqs: &[u16],
) -> Result<bool, MissionError> {
    let limits = mission.slope_limits();
    let legs: Vec<f64> = route
        .windows(2)
        .map(|w| horizontal_m(w[0].position, w[1].position))
        .collect();
    let mut alt: Vec<f64> = route.iter().map(|w| w.alt_m).collect();
    raise_to_slopes(&mut alt, &legs, limits.gradients());
    let mut raised = false;
    for ((w, a), &seq) in route.iter_mut().zip(alt).zip(seqs) {
        let ceiling = mission.max_altitude_m.map(|c| (c, "max_altitude_m"));
        let band = mission
            .max_agl_m
            .map(|m| (grid.height_m(w.cell) + m, "max_agl_m"));
        for (top_m, what) in ceiling.into_iter().chain(band) {
            // Only a raise can break a top the profile kept.
            if a > w.alt_m && a > top_m + AGL_TOLERANCE_M {
                return Err(MissionError::SlopeAboveTop {
                    seq,
                    needed_m: a,
                    top_m,
                    what,
                    horizontal_m_s: limits.horizontal_m_s,
                    climb_m_s: limits.climb_m_s,
                    descent_m_s: limits.descent_m_s,
                });
            }
        }
        raised |= a > w.alt_m;
        w.alt_m = a;
    }
    Ok(raised)
}

/// The route's items and their independent check, with the slope rule kept where it could be.
struct Sloped {
    route: Vec<ProfiledWaypoint>,
    items: Vec<MissionItem>,
    report: CheckReport,
    /// Why the slope rule could not be kept, and the legs steeper than it (a warning).
    steep: Option<String>,
}

/// The items of `profiled` raised to the slope rule ([`within_slopes`]) and checked
/// ([`self_check`]; a built leg still steeper than the rule is a bug). Where the raise would
/// leave the mission's ceiling or `max_agl_m` band (a band over cliffs at cruise speed), the
/// tops win: the items are built as profiled and the steeper legs come back as a warning, since
/// ArduPilot slows down along such a leg and flies it straight, and a PX4 is refused them at
/// upload (`antplan upload` checks every file's slopes against the vehicle's speeds).
fn sloped(
    grid: &Grid,
    mission: &MissionFile,
    profiled: Vec<ProfiledWaypoint>,
    seqs: &[u16],
    count: usize,
    home_terrain: f64,
) -> Result<Sloped, MissionError> {
    let limits = mission.slope_limits();
    let mut route = profiled.clone();
    let conflict = match within_slopes(grid, mission, &mut route, seqs) {
        Ok(raised) => {
            let items = items(grid, mission, &route, seqs, count, home_terrain)?;
            let report = check_items(grid, &items, mission.clearance_m)?;
            match self_check(&report, mission.max_agl_m) {
                // Above the band between waypoints only because the slope rule raised them.
                Err(MissionError::SelfCheckAgl {
                    leg,
                    from_seq,
                    to_seq,
                    agl_m,
                }) if raised => MissionError::SlopeAboveBand {
                    leg,
                    from_seq,
                    to_seq,
                    agl_m,
                    horizontal_m_s: limits.horizontal_m_s,
                    climb_m_s: limits.climb_m_s,
                    descent_m_s: limits.descent_m_s,
                },
                Err(e) => return Err(e),
                Ok(()) => {
                    if let Some(steep) = steep_legs(&items, &report, limits).first() {
                        return Err(MissionError::SelfCheckSlope(*steep));
                    }
                    return Ok(Sloped {
                        route,
                        items,
                        report,
                        steep: None,
                    });
                }
            }
        }
        Err(e @ MissionError::SlopeAboveTop { .. }) => e,
        Err(e) => return Err(e),
    };
    let items = items(grid, mission, &profiled, seqs, count, home_terrain)?;
    let report = check_items(grid, &items, mission.clearance_m)?;
    self_check(&report, mission.max_agl_m)?;
    let steep: Vec<String> = steep_legs(&items, &report, limits)
        .iter()
        .map(ToString::to_string)
        .collect();
    // The first few legs with their figures, and how many more: a band over a ridge line makes
    // dozens.
    const SHOWN: usize = 5;
    let steep = (!steep.is_empty()).then(|| {
        let more = steep.len().saturating_sub(SHOWN);
        format!(
            "{conflict}; so {} leg(s) stay steeper than that: {}{} (ArduPilot slows down along \
             them; `antplan upload` refuses them for a PX4, which would miss such a waypoint): \
             lower cruise_speed_m_s, or give the vehicle's real speeds in speeds:",
            steep.len(),
            steep[..steep.len().min(SHOWN)].join("; "),
            if more > 0 {
                format!("; and {more} more")
            } else {
                String::new()
            }
        )
    });
    Ok(Sloped {
        route: profiled,
        items,
        report,
        steep,
    })
}

/// The legs of the built `items` (checked in `report`) that break the slope rule of `limits`.
fn steep_legs(items: &[MissionItem], report: &CheckReport, limits: SlopeLimits) -> Vec<SteepLeg> {
    let at = |seq: u16| {
        let i = &items[usize::from(seq)];
        LatLon {
            lat_deg: i.lat_deg,
            lon_deg: i.lon_deg,
        }
    };
    report
        .legs
        .iter()
        .filter_map(|l| {
            limits.steep_leg(
                (l.from_seq, l.to_seq),
                horizontal_m(at(l.from_seq), at(l.to_seq)),
                l.to_alt_amsl_m - l.from_alt_amsl_m,
            )
        })
        .collect()
}

/// A [`safe_altitudes`] error as the mission's: legs from 1, with the items they join.
fn profile_error(e: ProfileError, mission: &MissionFile, seqs: &[u16]) -> MissionError {
    match e {
        ProfileError::LeavesGrid { leg } => {
            let (from_seq, to_seq) = leg_seqs(seqs, leg);
            MissionError::LegLeavesGrid {
                leg: leg + 1,
                from_seq,
                to_seq,
            }
        }
        ProfileError::AboveCeiling {
            leg,
            needed_m,
            terrain_m,
        } => {
            let (from_seq, to_seq) = leg_seqs(seqs, leg);
            MissionError::AboveCeiling {
                leg: leg + 1,
                from_seq,
                to_seq,
                needed_m,
                terrain_m,
                ceiling_m: mission.max_altitude_m.unwrap_or(f64::INFINITY),
            }
        }
    }
}

/// A band's or an energy profile's error as the mission's: legs from 1, with the items or cells
/// they join.
fn band_error(e: BandError, mission: &MissionFile, placed: &[Placed]) -> MissionError {
    let seqs = layout(placed.len(), mission)
        .map(|l| l.1)
        .unwrap_or_default();
    match e {
        BandError::LeavesGrid { leg } => {
            let (from_seq, to_seq) = leg_seqs(&seqs, leg);
            MissionError::LegLeavesGrid {
                leg: leg + 1,
                from_seq,
                to_seq,
            }
        }
        BandError::NoRoom { leg, conflict } if mission.max_agl_m.is_none() => {
            let (from_seq, to_seq) = leg_seqs(&seqs, leg);
            MissionError::AboveCeiling {
                leg: leg + 1,
                from_seq,
                to_seq,
                needed_m: conflict.floor_m,
                terrain_m: conflict.high_terrain_m,
                ceiling_m: mission.max_altitude_m.unwrap_or(f64::INFINITY),
            }
        }
        BandError::NoRoom { leg, conflict } => MissionError::OutOfBand {
            leg: leg + 1,
            from: placed[leg].cell,
            to: placed[leg + 1].cell,
            conflict,
            max_agl_m: mission.max_agl_m.unwrap_or(f64::INFINITY),
        },
    }
}

/// The waypoints of a profile with cuts: corners keep their cell and position; a cut is rounded
/// to 1e-7° and takes the cell its position falls in.
fn with_cuts(
    grid: &Grid,
    placed: &[Placed],
    band: &[BandPoint],
) -> Result<Vec<ProfiledWaypoint>, MissionError> {
    let georef = grid.georef().ok_or(MissionError::NoGeoreference)?;
    let last = band.len() - 1;
    Ok(band
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let input = if k == last { placed.len() - 1 } else { b.leg };
            let (cell, position) = if b.corner {
                (placed[input].cell, placed[input].position)
            } else {
                let p = rounded(georef.to_latlon(b.point.row, b.point.col));
                // A cut is on the leg, inside the grid; its cell is where the check will place it.
                (grid.cell_of(p).unwrap_or(placed[b.leg].cell), p)
            };
            ProfiledWaypoint {
                cell,
                position,
                alt_m: b.alt_m,
            }
        })
        .collect())
}

/// A position rounded to MAVLink's 1e-7°.
fn rounded(p: LatLon) -> LatLon {
    LatLon {
        lat_deg: round_e7(p.lat_deg),
        lon_deg: round_e7(p.lon_deg),
    }
}

/// The seqs of the items leg `leg` (0-based) joins; (0, 0) for a leg the layout does not have.
fn leg_seqs(seqs: &[u16], leg: usize) -> (u16, u16) {
    match (seqs.get(leg), seqs.get(leg + 1)) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (0, 0),
    }
}

/// The waypoint cells of a path: its turning points, smoothed as the mission asks, with the
/// path's sizes at each stage.
fn waypoint_cells(
    grid: &Grid,
    cells: &[Cell],
    mission: &MissionFile,
) -> Result<(Vec<Cell>, WaypointCounts), MissionError> {
    for (index, &cell) in cells.iter().enumerate() {
        if !grid.contains(cell) {
            return Err(MissionError::CellOffGrid {
                index,
                cell,
                rows: grid.rows(),
                cols: grid.cols(),
            });
        }
    }
    let distinct = dedup(cells);
    if distinct.len() < 2 {
        return Err(MissionError::PathTooShort {
            distinct: distinct.len(),
        });
    }
    grid.georef().ok_or(MissionError::NoGeoreference)?;
    let turns = turning_points(&distinct);
    let wps = match mission.smoothing {
        Smoothing::None => turns.clone(),
        Smoothing::LineOfSight => turning_points(&smooth_any_angle(grid, &distinct)),
    };
    let counts = WaypointCounts {
        cells: cells.len(),
        turning_points: turns.len(),
        smoothed: wps.len(),
    };
    Ok((wps, counts))
}

/// Places the waypoint cells (positions as written, and where they fall on the grid) and checks
/// that every leg keeps the half-cell margin from obstacles.
fn place(grid: &Grid, wps: &[Cell], seqs: &[u16]) -> Result<Vec<Placed>, MissionError> {
    let georef = grid.georef().ok_or(MissionError::NoGeoreference)?;
    let placed: Vec<Placed> = wps
        .iter()
        .map(|&cell| {
            let position = rounded(georef.to_latlon(cell.row as f64 + 0.5, cell.col as f64 + 0.5));
            let (row, col) = georef.to_cell_coords(position);
            Placed {
                cell,
                position,
                point: GridPoint { row, col },
            }
        })
        .collect();
    for (i, w) in placed.windows(2).enumerate() {
        let cor = corridor(w[0].point, w[1].point, grid.rows(), grid.cols());
        let (from_seq, to_seq) = leg_seqs(seqs, i);
        if cor.leaves_grid {
            return Err(MissionError::LegLeavesGrid {
                leg: i + 1,
                from_seq,
                to_seq,
            });
        }
        if let Some(cc) = cor.cells.iter().find(|cc| grid.is_blocked(cc.cell)) {
            return Err(MissionError::LegCrossesObstacle {
                leg: i + 1,
                from_seq,
                to_seq,
                from: w[0].cell,
                to: w[1].cell,
                obstacle: cc.cell,
            });
        }
    }
    Ok(placed)
}

/// Builds the mission for the planned `cells` (start first, goal last) over `grid` with the options
/// of `mission` (clearance, ceiling, altitude mode, smoothing, finish, speed, hold time, acceptance
/// radius). See the module documentation.
pub fn build(
    grid: &Grid,
    cells: &[Cell],
    mission: &MissionFile,
) -> Result<BuiltMission, MissionError> {
    let (wps, counts) = waypoint_cells(grid, cells, mission)?;
    let (_, placed_seqs) = layout(wps.len(), mission)?;
    let placed = place(grid, &wps, &placed_seqs)?;
    let profiled = Profile::of(mission).apply(grid, mission, &placed, &placed_seqs)?;
    let (count, seqs) = layout(profiled.len(), mission)?;
    let home_terrain = grid.height_m(profiled[0].cell);
    let Sloped {
        route,
        items,
        report,
        steep,
    } = sloped(grid, mission, profiled, &seqs, count, home_terrain)?;
    if let Some(leg) = report.legs.iter().find(|l| !l.obstacle_cells.is_empty()) {
        let k = seqs.iter().position(|&s| s == leg.from_seq).unwrap_or(0);
        return Err(MissionError::LegCrossesObstacle {
            leg: leg.leg,
            from_seq: leg.from_seq,
            to_seq: leg.to_seq,
            from: route[k].cell,
            to: route[(k + 1).min(route.len() - 1)].cell,
            obstacle: leg.obstacle_cells[0],
        });
    }

    let waypoints: Vec<Waypoint> = route
        .iter()
        .zip(&seqs)
        .map(|(w, &seq)| Waypoint {
            seq,
            cell: w.cell,
            position: w.position,
            terrain_m: grid.height_m(w.cell),
            alt_amsl_m: report.items[usize::from(seq)].alt_amsl_m.unwrap_or(w.alt_m),
        })
        .collect();
    let mut warnings = warnings(mission, home_terrain, &report);
    warnings.extend(steep);
    let home = (route[0].position, home_terrain);
    let goal_terrain_m = grid.height_m(route[route.len() - 1].cell);
    let flight = flight(mission, home, goal_terrain_m, &report, &waypoints)?;

    Ok(BuiltMission {
        flight,
        max_agl_m: mission.max_agl_m,
        items,
        info: report.items,
        legs: report.legs,
        waypoints,
        counts,
        altitude_mode: mission.altitude.mode,
        clearance_m: mission.clearance_m,
        home,
        rtl: report.rtl,
        cruise_speed_m_s: mission.cruise_speed_m_s,
        warnings,
    })
}

/// The items of `route` (home, take-off, the speed change, the waypoints, the finish) at `seqs`,
/// altitudes in the mission's frame and never below the profile.
fn items(
    grid: &Grid,
    mission: &MissionFile,
    route: &[ProfiledWaypoint],
    seqs: &[u16],
    count: usize,
    home_terrain: f64,
) -> Result<Vec<MissionItem>, MissionError> {
    let frame = match mission.altitude.mode {
        AltitudeMode::Amsl => Frame::GLOBAL,
        AltitudeMode::Relative => Frame::GLOBAL_RELATIVE_ALT,
        AltitudeMode::Terrain => Frame::GLOBAL_TERRAIN_ALT,
    };
    // The item altitude of waypoint `w` in the mission's frame, never below the profile.
    let item_alt = |w: &ProfiledWaypoint| -> f32 {
        match mission.altitude.mode {
            AltitudeMode::Amsl => alt_up_f32(w.alt_m),
            AltitudeMode::Relative => alt_up_f32(w.alt_m - home_terrain),
            AltitudeMode::Terrain => alt_up_f32(w.alt_m - grid.height_m(w.cell)),
        }
    };
    let positional =
        |seq: u16, command: Command, params: [f32; 4], p: LatLon, alt_m: f32| MissionItem {
            seq,
            frame,
            command,
            current: false,
            autocontinue: true,
            params,
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            alt_m,
        };
    let unplaced = |seq: u16, command: Command, params: [f32; 4]| MissionItem {
        seq,
        frame: Frame::MISSION,
        command,
        current: false,
        autocontinue: true,
        params,
        lat_deg: 0.0,
        lon_deg: 0.0,
        alt_m: 0.0,
    };
    let start = &route[0];
    let mut items = Vec::with_capacity(count);
    items.push(MissionItem::home(
        start.position.lat_deg,
        start.position.lon_deg,
        home_terrain as f32,
    ));
    items.push(positional(
        1,
        Command::NAV_TAKEOFF,
        [0.0; 4],
        start.position,
        item_alt(start),
    ));
    if let Some(v) = mission.cruise_speed_m_s {
        // Ground speed, the speed, throttle unchanged, absolute.
        items.push(unplaced(
            2,
            Command::DO_CHANGE_SPEED,
            [1.0, v as f32, -1.0, 0.0],
        ));
    }
    let wp_params = [
        mission.hold_s as f32,
        mission.acceptance_radius_m as f32,
        0.0,
        0.0,
    ];
    for (w, &seq) in route.iter().zip(seqs).skip(1) {
        items.push(positional(
            seq,
            Command::NAV_WAYPOINT,
            wp_params,
            w.position,
            item_alt(w),
        ));
    }
    let last = route[route.len() - 1].position;
    let finish_seq = u16::try_from(items.len()).map_err(|_| MissionError::TooManyItems {
        count: items.len() + 1,
    })?;
    items.push(match mission.finish {
        Finish::Land => positional(finish_seq, Command::NAV_LAND, [0.0; 4], last, 0.0),
        Finish::Rtl => unplaced(finish_seq, Command::NAV_RETURN_TO_LAUNCH, [0.0; 4]),
    });
    Ok(items)
}

/// What the operator must know before flying: the altitude reference's caveat and, for
/// `finish: rtl`, the RTL altitude the return needs.
fn warnings(mission: &MissionFile, home_terrain: f64, report: &CheckReport) -> Vec<String> {
    let mut warnings = Vec::new();
    match mission.altitude.mode {
        AltitudeMode::Amsl => {}
        AltitudeMode::Relative => warnings.push(format!(
            "altitudes are relative to home, taken as the start cell's elevation {home_terrain:.1} m AMSL: \
             arm the vehicle at the start, or the whole profile shifts by the difference"
        )),
        AltitudeMode::Terrain => warnings.push(
            "altitudes are above terrain (MAV_FRAME_GLOBAL_TERRAIN_ALT): ArduPilot then needs terrain data on \
             board (TERRAIN_ENABLE=1, tiles sent by the ground station or on its SD card) and follows its own \
             terrain between waypoints, which this tool cannot check; PX4 does not support this frame"
                .to_string(),
        ),
    }
    if mission.finish == Finish::Rtl {
        match &report.rtl {
            Some(rtl) => {
                let mut w = format!(
                    "finish: rtl flies home at the autopilot's RTL altitude: the straight return needs {:.1} m AMSL, \
                     {:.1} m above home: set ArduCopter's RTL_ALT to at least {:.0} cm",
                    rtl.needed_amsl_m,
                    rtl.needed_above_home_m,
                    (rtl.needed_above_home_m * 100.0).ceil(),
                );
                if let Some(c) = mission.max_altitude_m.filter(|&c| rtl.needed_amsl_m > c) {
                    w.push_str(&format!(", above max_altitude_m {c:.1} m"));
                }
                if rtl.obstacle_cells > 0 {
                    w.push_str(&format!(
                        "; the straight return passes within half a cell of {} obstacle cell(s) (ground above the \
                         ceiling, voids or no-fly zones) that the mission avoids: prefer finish: land",
                        rtl.obstacle_cells
                    ));
                }
                warnings.push(w);
            }
            None => warnings.push("finish: rtl: the return home was not checked".into()),
        }
    }
    warnings
}

/// Distance, climb, descent and time of the flight from `home` (position, terrain metres AMSL)
/// through `waypoints`; a flight over `max_flight_time_s` is refused with its figures.
fn flight(
    mission: &MissionFile,
    home: (LatLon, f64),
    goal_terrain_m: f64,
    report: &CheckReport,
    waypoints: &[Waypoint],
) -> Result<FlightTime, MissionError> {
    let speeds = FlightSpeeds {
        horizontal_m_s: mission.horizontal_m_s(),
        climb_m_s: mission.climb_m_s(),
        descent_m_s: mission.descent_m_s(),
        land_m_s: mission.land_m_s(),
    };
    let (position, terrain_m) = home;
    let end = match (&mission.finish, &report.rtl) {
        (Finish::Rtl, rtl) => FlightEnd::Rtl {
            home: position,
            terrain_m,
            rtl_amsl_m: rtl.as_ref().map_or(f64::NEG_INFINITY, |r| r.needed_amsl_m),
        },
        (Finish::Land, _) => FlightEnd::Land {
            terrain_m: goal_terrain_m,
        },
    };
    let flown: Vec<(u16, LatLon, f64)> = waypoints
        .iter()
        .map(|w| (w.seq, w.position, w.alt_amsl_m))
        .collect();
    let flight = flight_time(terrain_m, &flown, mission.hold_s, end, speeds);
    if let Some(max_s) = mission.max_flight_time_s.filter(|&m| flight.total_s > m) {
        return Err(MissionError::TooLong {
            time_s: flight.total_s,
            max_s,
            horizontal_m: flight.horizontal_m,
            climb_m: flight.climb_m,
            descent_m: flight.descent_m,
            horizontal_m_s: speeds.horizontal_m_s,
            climb_m_s: speeds.climb_m_s,
            descent_m_s: speeds.descent_m_s,
        });
    }
    Ok(flight)
}

/// The build's last guard: the items it made, checked by [`check_items`] (the code that checks
/// other tools' files), must keep the clearance on every leg and, with a `max_agl_m` ceiling in
/// metres, stay under it. The rules themselves are [`LegCheck::is_too_low`] and
/// [`LegCheck::is_too_high`]; a failure here is a planner or profile bug, never a user's input.
fn self_check(report: &CheckReport, max_agl_m: Option<f64>) -> Result<(), MissionError> {
    if let Some(leg) = report.too_low().next() {
        return Err(MissionError::SelfCheck {
            leg: leg.leg,
            from_seq: leg.from_seq,
            to_seq: leg.to_seq,
            clearance_m: leg.min_clearance_m,
        });
    }
    if let Some(leg) = max_agl_m.and_then(|m| report.too_high(m).next()) {
        return Err(MissionError::SelfCheckAgl {
            leg: leg.leg,
            from_seq: leg.from_seq,
            to_seq: leg.to_seq,
            agl_m: leg.max_agl_m,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A report of one leg with `min_clearance_m` and `max_agl_m`, asked for 30 m.
    fn one_leg(min_clearance_m: f64, max_agl_m: f64) -> CheckReport {
        CheckReport {
            clearance_m: 30.0,
            items: vec![],
            legs: vec![LegCheck {
                leg: 1,
                from_seq: 1,
                to_seq: 2,
                from_alt_amsl_m: 100.0,
                to_alt_amsl_m: 100.0,
                min_clearance_m,
                worst_cell: Cell::new(0, 0),
                worst_terrain_m: 0.0,
                worst_alt_amsl_m: 100.0,
                obstacle_cells: vec![],
                max_agl_m,
                max_agl_cell: Cell::new(0, 0),
            }],
            rtl: None,
            notes: vec![],
        }
    }

    #[test]
    fn the_self_check_refuses_a_leg_just_under_the_clearance_or_over_the_ceiling() {
        assert!(self_check(&one_leg(30.0, 120.0), Some(120.0)).is_ok());
        assert!(matches!(
            self_check(&one_leg(29.99, 50.0), None),
            Err(MissionError::SelfCheck { to_seq: 2, .. })
        ));
        assert!(matches!(
            self_check(&one_leg(40.0, 120.01), Some(120.0)),
            Err(MissionError::SelfCheckAgl { to_seq: 2, .. })
        ));
        assert!(
            self_check(&one_leg(40.0, 500.0), None).is_ok(),
            "no ceiling asked"
        );
    }
    use crate::geo::Georef;
    use crate::mission::AltitudeConfig;

    #[test]
    fn the_profile_is_lowest_only_without_a_band() {
        let of = |yaml: &str| Profile::of(&mission(yaml));
        assert_eq!(of(""), Profile::Energy);
        assert_eq!(of("max_agl_m: 120\n"), Profile::Energy);
        assert_eq!(of("altitude: {profile: lowest}\n"), Profile::Lowest);
        assert_eq!(
            of("altitude: {profile: lowest}\nmax_agl_m: 120\n"),
            Profile::Band
        );
    }

    fn mission(yaml: &str) -> MissionFile {
        MissionFile::from_yaml(&format!(
            "terrain: t.yaml\nstart: {{row: 0, col: 0}}\ngoal: {{row: 0, col: 9}}\n{yaml}"
        ))
        .unwrap()
    }

    /// 3 × 10 cells of 10 m near Zürich at 400 m, a 600 m ridge cell at (1, 5).
    fn grid() -> Grid {
        let mut h = vec![400.0; 30];
        h[15] = 600.0;
        let georef = Georef::LocalTangent {
            origin: LatLon {
                lat_deg: 47.397742,
                lon_deg: 8.545594,
            },
            cell_size_m: 10.0,
        };
        Grid::new("t", 3, 10, h, vec![false; 30], Some(georef)).unwrap()
    }

    fn straight() -> Vec<Cell> {
        (0..10).map(|c| Cell::new(1, c)).collect()
    }

    #[test]
    fn rounding_never_goes_down() {
        for x in [
            0.0,
            0.004,
            12.3456,
            2612.37,
            2612.3700001,
            8848.86,
            -3.2,
            430.0,
        ] {
            let f = alt_up_f32(x);
            assert!(f64::from(f) >= x, "{x} → {f}");
            assert!(f64::from(f) - x < 0.02, "{x} → {f}");
            let s = format!("{f}");
            assert!(s.split('.').nth(1).is_none_or(|d| d.len() <= 2), "{s}");
        }
        assert_eq!(round_e7(47.123456789), 47.1234568);
    }

    #[test]
    fn straight_mission_layout() {
        let m = mission(
            "cruise_speed_m_s: 8\nhold_s: 2\nacceptance_radius_m: 3\naltitude: {profile: lowest}\n",
        );
        let b = build(&grid(), &straight(), &m).unwrap();
        let cmds: Vec<u16> = b.items.iter().map(|i| i.command.0).collect();
        assert_eq!(cmds, vec![16, 22, 178, 16, 21]);
        assert_eq!(
            b.counts,
            WaypointCounts {
                cells: 10,
                turning_points: 2,
                smoothed: 2
            }
        );
        let seqs: Vec<u16> = b.items.iter().map(|i| i.seq).collect();
        assert_eq!(seqs, vec![0, 1, 2, 3, 4]);
        assert!(b.items[0].current && !b.items[1].current);
        assert_eq!(b.items[3].params, [2.0, 3.0, 0.0, 0.0]);
        assert_eq!(b.items[2].params[1], 8.0);
        // The ridge in the middle of the only leg lifts both of its ends.
        assert!(
            b.items[1].alt_m >= 630.0 && b.items[3].alt_m >= 630.0,
            "{:?}",
            b.items
        );
        assert!(b.lowest_leg().unwrap().min_clearance_m >= 30.0);
        assert_eq!(b.legs[0].worst_cell, Cell::new(1, 5));
        assert_eq!(b.home.1, 400.0);
    }

    #[test]
    fn the_energy_profile_climbs_over_the_ridge_and_comes_down_to_the_goal() {
        let m = mission("cruise_speed_m_s: 8\n");
        let b = build(&grid(), &straight(), &m).unwrap();
        let alts: Vec<f64> = b.waypoints.iter().map(|w| w.alt_amsl_m).collect();
        // Over the ridge cell (1, 5) and its half-cell neighbours at 630 m, not at both ends.
        assert!(b.waypoints.len() > 2, "{alts:?}");
        assert!(
            alts.iter().all(|a| (430.0..=630.01).contains(a)),
            "{alts:?}"
        );
        assert!(
            *alts.last().unwrap() < 630.0,
            "comes down towards the goal: {alts:?}"
        );
        assert!(b.lowest_leg().unwrap().min_clearance_m >= 30.0 - 1e-6);
        // The least climb: from home's ground (400 m) to the ridge's floor (630 m), once.
        assert!((b.flight.climb_m - 230.0).abs() < 0.02, "{:?}", b.flight);
        assert_eq!(b.flight.speeds.horizontal_m_s, 8.0);
        assert_eq!(b.flight.speeds.climb_m_s, 2.5);
    }

    #[test]
    fn a_flight_over_max_flight_time_is_refused_with_its_figures() {
        let m = mission("max_flight_time_s: 30\n");
        let e = build(&grid(), &straight(), &m).unwrap_err();
        assert!(
            matches!(e, MissionError::TooLong { max_s: 30.0, .. }),
            "{e:?}"
        );
        let text = e.to_string();
        assert!(text.contains("more than max_flight_time_s 30 s"), "{text}");
        assert!(text.contains("climb 2.5 m/s"), "{text}");
        let m = mission("max_flight_time_s: 3600\n");
        assert!(build(&grid(), &straight(), &m).is_ok());
    }

    #[test]
    fn relative_and_terrain_modes_shift_by_home_and_ground() {
        let g = grid();
        let mut m = mission("");
        let amsl = build(&g, &straight(), &m).unwrap();
        m.altitude = AltitudeConfig {
            mode: AltitudeMode::Relative,
            ..AltitudeConfig::default()
        };
        let rel = build(&g, &straight(), &m).unwrap();
        m.altitude.mode = AltitudeMode::Terrain;
        let ter = build(&g, &straight(), &m).unwrap();
        assert_eq!(rel.items[1].frame, Frame::GLOBAL_RELATIVE_ALT);
        assert_eq!(ter.items[1].frame, Frame::GLOBAL_TERRAIN_ALT);
        assert!(
            (f64::from(amsl.items[1].alt_m) - 400.0 - f64::from(rel.items[1].alt_m)).abs() < 0.02
        );
        assert!(
            (f64::from(amsl.items[1].alt_m) - 400.0 - f64::from(ter.items[1].alt_m)).abs() < 0.02
        );
        assert!(ter.warnings.iter().any(|w| w.contains("PX4")));
        assert!(rel.warnings.iter().any(|w| w.contains("home")));
        for b in [&rel, &ter] {
            assert!(b.lowest_leg().unwrap().min_clearance_m >= 30.0 - 1e-6);
        }
    }

    #[test]
    fn rtl_finish_and_smoothing() {
        let g = grid();
        let m = mission("finish: rtl\nsmoothing: line-of-sight\n");
        let path = vec![
            Cell::new(0, 0),
            Cell::new(0, 1),
            Cell::new(1, 2),
            Cell::new(1, 3),
            Cell::new(2, 4),
            Cell::new(2, 5),
            Cell::new(2, 6),
            Cell::new(1, 7),
            Cell::new(0, 8),
            Cell::new(0, 9),
        ];
        let b = build(&g, &path, &m).unwrap();
        assert!(
            b.counts.smoothed < b.counts.turning_points,
            "{:?}",
            b.counts
        );
        assert_eq!(
            b.items.last().unwrap().command,
            Command::NAV_RETURN_TO_LAUNCH
        );
        assert!(b.rtl.is_some());
        assert!(b.warnings.iter().any(|w| w.contains("RTL_ALT")));
    }

    #[test]
    fn errors_name_what_is_wrong() {
        let g = grid();
        let m = mission("max_altitude_m: 550\n");
        match build(&g, &straight(), &m) {
            Err(MissionError::AboveCeiling {
                leg: 1,
                from_seq: 1,
                to_seq: 2,
                ..
            }) => {}
            other => panic!("{other:?}"),
        }
        let m = mission("");
        assert!(matches!(
            build(&g, &[Cell::new(1, 1)], &m),
            Err(MissionError::PathTooShort { distinct: 1 })
        ));
        assert!(matches!(
            build(&g, &[Cell::new(1, 1), Cell::new(7, 1)], &m),
            Err(MissionError::CellOffGrid { index: 1, .. })
        ));
        assert_eq!(
            build(&Grid::flat(2, 2), &[Cell::new(0, 0), Cell::new(0, 1)], &m),
            Err(MissionError::NoGeoreference)
        );
        let mut blocked = g.clone();
        blocked.set_blocked(Cell::new(0, 1), true);
        // A diagonal step that cuts the corner of an obstacle.
        assert!(matches!(
            build(&blocked, &[Cell::new(0, 0), Cell::new(1, 1)], &m),
            Err(MissionError::LegCrossesObstacle { leg: 1, obstacle, .. }) if obstacle == Cell::new(0, 1)
        ));
    }
}
