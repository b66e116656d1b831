//! Re-planning a mission in flight around new no-fly zones (and/or to a new goal): the request,
//! the leg the vehicle flies, the commit point ([`commit`]) and the new mission from it.
//!
//! The new mission is planned from the commit point C over the mission's own terrain with every
//! constraint of the original file (clearance, ceiling, height band, fence, speeds), its no-fly
//! zones and the new ones. Its items are `[home, C, the path after the take-off, the landing or
//! RTL]`: no NAV_TAKEOFF (the vehicle is airborne). Before anything goes to the vehicle, the whole
//! way the vehicle will fly, from where it is through C to the end, is checked again by
//! [`check_items`] (every leg keeps `clearance_m`) and against the new zones by the margin
//! (`commit::keeps_margin`). Pure: the caller reads the vehicle and talks to it
//! (`crate::link::replan`).

pub mod commit;

use serde::{Deserialize, Serialize};

use crate::geo::LatLon;
use crate::mission::check::{check_items, CheckError};
use crate::mission::fence::FencePlan;
use crate::mission::pipeline::{self, PipelineError, PlannedMission};
use crate::mission::{
    Command, FenceConfig, Frame, MissionConfigError, MissionFile, MissionItem, NoFlyZone, Place,
};
use crate::planner::Budget;
use crate::terrain::Grid;

pub(crate) use commit::{commit_point, Leg};
pub use commit::{Commit, CommitPoint, StopModel};

/// Margin kept from a new zone when neither the request nor the mission's fence sets one, metres
/// (a GPS's horizontal error is a few metres).
const DEFAULT_MARGIN_M: f64 = 5.0;

/// Most new zones in one request.
const MAX_NEW_ZONES: usize = 100;

/// What a re-plan asks for: new no-fly zones and/or a new goal (a YAML or JSON body; the same for
/// `antplan replan --request` and `POST /vehicles/NAME/replan`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplanRequest {
    /// New no-fly zones, as the mission file's `no_fly` entries.
    #[serde(default)]
    pub no_fly: Vec<NoFlyZone>,
    /// A new goal; default the mission's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<Place>,
    /// How far every leg from the vehicle on stays outside the new zones, metres; default the
    /// mission's `fence.margin_m`, else `DEFAULT_MARGIN_M`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_m: Option<f64>,
    /// Also add the new zones to the vehicle's fence as exclusion polygons: the mission's fence
    /// (its inclusion, its no-fly zones, rally points) with the new zones, uploaded and read back
    /// while the vehicle holds at C in GUIDED, before the new mission. A mission without a
    /// `fence:` gets the default one (the terrain's extent, the no-fly zones as exclusions),
    /// stored but not enabled (FENCE_ENABLE stays as the vehicle has it). Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub add_to_fence: bool,
}

impl ReplanRequest {
    /// Parses a request (YAML or JSON text) and checks it asks for something.
    pub fn from_yaml(text: &str) -> Result<Self, MissionConfigError> {
        crate::mission::nesting::check_nesting(text)?;
        let r: ReplanRequest = serde_yaml::from_str(text)?;
        let invalid = |key: &str, reason: String| MissionConfigError::Invalid {
            key: key.into(),
            reason,
        };
        if r.no_fly.is_empty() && r.goal.is_none() {
            return Err(invalid(
                "no_fly",
                "a re-plan needs new no_fly zones, a new goal, or both".into(),
            ));
        }
        if r.no_fly.len() > MAX_NEW_ZONES {
            return Err(invalid(
                "no_fly",
                format!("{} zones, at most {MAX_NEW_ZONES}", r.no_fly.len()),
            ));
        }
        if let Some(m) = r.margin_m {
            if !(0.0..=crate::mission::MAX_FENCE_MARGIN_M).contains(&m) {
                return Err(invalid(
                    "margin_m",
                    format!("{m} is outside 0..={}", crate::mission::MAX_FENCE_MARGIN_M),
                ));
            }
        }
        Ok(r)
    }

    /// The margin for `file`: the request's, the fence's, or `DEFAULT_MARGIN_M`.
    pub fn margin_for(&self, file: &MissionFile) -> f64 {
        self.margin_m
            .or(file.fence.as_ref().map(|f| f.margin_m))
            .unwrap_or(DEFAULT_MARGIN_M)
    }
}

/// Why a re-plan cannot go ahead.
#[derive(Debug, thiserror::Error)]
pub enum ReplanError {
    /// The vehicle's mission cannot be flown over the terrain (no position, no georeference).
    #[error("the vehicle's mission: {0}")]
    Check(CheckError),
    /// The current item is not a leg that can be left for a commit point.
    #[error("{0}")]
    NotOnLeg(String),
    /// The new mission cannot be planned or built.
    #[error("the new mission from the commit point: {0}")]
    Plan(PipelineError),
    /// The new mission's way from the vehicle fails a check.
    #[error("the new mission fails its check: {0}")]
    Unsafe(String),
}

/// The leg the vehicle flies towards item `current` of `items` (seq 0 = home), with altitudes
/// resolved over `grid`. Refused on the take-off, the landing, an RTL or an item without a
/// position: no commit point there.
pub(crate) fn current_leg(
    grid: &Grid,
    items: &[MissionItem],
    current: u16,
) -> Result<Leg, ReplanError> {
    let not = |why: String| Err(ReplanError::NotOnLeg(why));
    let Some(item) = items.get(usize::from(current)) else {
        return not(format!(
            "the vehicle flies item {current}, beyond its {} items",
            items.len()
        ));
    };
    match item.command {
        Command::NAV_TAKEOFF => {
            return not(format!(
                "the vehicle is taking off (item {current}): re-plan once it flies a leg"
            ))
        }
        Command::NAV_LAND | Command::NAV_RETURN_TO_LAUNCH => {
            return not(format!(
                "the vehicle is landing or returning (item {current}): nothing to re-plan"
            ))
        }
        _ => {}
    }
    let report = check_items(grid, items, 0.0).map_err(ReplanError::Check)?;
    let spot = |seq: usize| {
        let c = report.items.get(seq)?;
        Some((c.position?, c.alt_amsl_m?))
    };
    let Some((to, to_alt)) = spot(usize::from(current)) else {
        return not(format!(
            "item {current}, the one the vehicle flies, has no position and altitude over the terrain"
        ));
    };
    let from = (1..usize::from(current)).rev().find_map(spot);
    let Some((from, from_alt)) = from else {
        return not(format!(
            "item {current} has no positioned item before it: re-plan once the vehicle flies a leg"
        ));
    };
    // The way on, up to the landing or return (the vehicle does not fly past it).
    let then = items
        .iter()
        .skip(usize::from(current) + 1)
        .take_while(|i| {
            i.command != Command::NAV_LAND && i.command != Command::NAV_RETURN_TO_LAUNCH
        })
        .filter_map(|i| spot(usize::from(i.seq)))
        .collect();
    Ok(Leg {
        to_seq: current,
        from,
        from_alt_amsl_m: from_alt,
        to,
        to_alt_amsl_m: to_alt,
        then,
    })
}

/// Where the vehicle is, for the check of its way to the commit point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleAt {
    /// Position.
    pub(crate) position: LatLon,
    /// Altitude, metres AMSL.
    pub(crate) alt_amsl_m: f64,
}

/// Most C may be raised above the path for the straight way to it to keep the clearance, metres.
const MAX_COMMIT_RAISE_M: f64 = 30.0;

/// The vehicle's straight way to C (GUIDED flies it, cutting the corner when C lies past a turn)
/// checked for `clearance_m` and the terrain's obstacles over `grid`, before the vehicle is sent
/// there; C raised (by the
/// shortfall, at most [`MAX_COMMIT_RAISE_M`], never above `ceiling_m`) when the straight way
/// would fly lower than the path. `home` is the mission's seq 0. Returns C as it is to be flown.
pub(crate) fn way_to_commit(
    grid: &Grid,
    home: &MissionItem,
    vehicle: VehicleAt,
    c: &CommitPoint,
    clearance_m: f64,
    ceiling_m: Option<f64>,
) -> Result<CommitPoint, ReplanError> {
    let point = |seq: u16, p: LatLon, alt_m: f64| MissionItem {
        seq,
        frame: Frame::GLOBAL,
        command: Command::NAV_WAYPOINT,
        current: false,
        autocontinue: true,
        params: [0.0; 4],
        lat_deg: p.lat_deg,
        lon_deg: p.lon_deg,
        alt_m: alt_m as f32,
    };
    let mut first = home.clone();
    first.seq = 0;
    let mut c = *c;
    let path_alt = c.alt_amsl_m;
    for _ in 0..4 {
        let way = [
            first.clone(),
            point(1, vehicle.position, vehicle.alt_amsl_m),
            point(2, c.position, c.alt_amsl_m),
        ];
        let report = check_items(grid, &way, clearance_m).map_err(ReplanError::Check)?;
        if let Some(leg) = report.over_obstacles().next() {
            return Err(ReplanError::Unsafe(format!(
                "the straight way from the vehicle to the commit point passes within half a cell \
                 of the obstacle {}",
                leg.obstacle_cells[0]
            )));
        }
        let Some(short) = report
            .too_low()
            .next()
            .map(|l| (clearance_m - l.min_clearance_m, l.worst_cell))
        else {
            return Ok(c);
        };
        // The shortfall at a point of the way grows by the share of C's raise there: at least
        // the shortfall itself at C, more nearer the vehicle; raise, then look again.
        let raised = c.alt_amsl_m + 2.0 * short.0 + 0.5;
        let too_high = ceiling_m.is_some_and(|top| raised > top);
        if raised - path_alt > MAX_COMMIT_RAISE_M || too_high {
            return Err(ReplanError::Unsafe(format!(
                "the straight way from the vehicle to the commit point is {:.1} m short of the \
                 clearance {clearance_m} m above {}, and C cannot be raised enough (at most \
                 {MAX_COMMIT_RAISE_M} m, under the ceiling)",
                short.0, short.1
            )));
        }
        c.alt_amsl_m = raised;
    }
    Err(ReplanError::Unsafe(format!(
        "the straight way from the vehicle to the commit point keeps short of the clearance \
         {clearance_m} m after raising C by {:.1} m",
        c.alt_amsl_m - path_alt
    )))
}

/// A new mission from the commit point.
#[derive(Debug)]
pub struct Replanned {
    /// The items to upload: `[home, C, path, landing or RTL]`.
    pub items: Vec<MissionItem>,
    /// The mission file it was planned from (the original with start C, the new zones and goal).
    pub(crate) file: MissionFile,
    /// The planning and build behind it.
    pub(crate) planned: PlannedMission,
    /// The closest any leg from the vehicle on comes to a new zone: its label and metres.
    pub closest_zone: Option<(String, f64)>,
    /// Things the operator must know (a lost-link return through a new zone, the fence).
    pub warnings: Vec<String>,
    /// With `add_to_fence`: the fence to upload before the new mission (the new zones among its
    /// exclusions).
    pub(crate) fence: Option<FencePlan>,
}

/// The mission file to plan from C: the original with start C, the new zones added, the goal
/// replaced when the request has one.
fn replanned_file(original: &MissionFile, c: &CommitPoint, req: &ReplanRequest) -> MissionFile {
    let mut file = original.clone();
    file.start = Place::LatLon(c.position);
    if let Some(goal) = req.goal {
        file.goal = goal;
    }
    file.no_fly.extend(req.no_fly.iter().cloned());
    if req.add_to_fence && !req.no_fly.is_empty() {
        file.fence = Some(match file.fence.take() {
            Some(f) => FenceConfig {
                exclude_no_fly: true,
                ..f
            },
            None => FenceConfig::defaults(),
        });
    }
    file
}

/// The mission a re-plan starts from: its file, the vehicle's home item (seq 0) and the ground
/// the original mission's relative altitudes are measured from (its start cell's terrain).
#[derive(Debug, Clone, Copy)]
pub struct Origin<'a> {
    /// The mission file the vehicle flies.
    pub file: &'a MissionFile,
    /// Seq 0.
    pub home: &'a MissionItem,
    /// Metres AMSL.
    pub home_ground_m: f64,
}

/// Plans the new mission from `c` and checks the vehicle's whole way (see the module
/// documentation).
pub fn replan(
    origin: Origin<'_>,
    grid: Grid,
    vehicle: VehicleAt,
    c: &CommitPoint,
    req: &ReplanRequest,
    budget: &Budget,
) -> Result<Replanned, ReplanError> {
    let Origin {
        file: original,
        home,
        home_ground_m,
    } = origin;
    let file = replanned_file(original, c, req);
    let margin_m = req.margin_for(original);
    let terrain = grid.clone();
    let planned = pipeline::run_within(&file, grid, budget).map_err(ReplanError::Plan)?;
    let items = items_from_commit(&planned, home, home_ground_m, c, &file);

    // The way as flown: the vehicle's position first (not uploaded), then C and the rest.
    let mut way = items.clone();
    let mut here = way[1].clone();
    here.lat_deg = vehicle.position.lat_deg;
    here.lon_deg = vehicle.position.lon_deg;
    here.alt_m = vehicle.alt_amsl_m as f32;
    here.frame = Frame::GLOBAL;
    way.insert(1, here);
    renumber(&mut way);
    let report = check_items(&terrain, &way, file.clearance_m).map_err(ReplanError::Check)?;
    if let Some(leg) = report.too_low().next() {
        return Err(ReplanError::Unsafe(format!(
            "leg {} → {} (counting the vehicle's way to C as leg 1) is {:.1} m above {} , less than \
             the clearance {} m",
            leg.from_seq, leg.to_seq, leg.min_clearance_m, leg.worst_cell, file.clearance_m
        )));
    }
    if let Some(leg) = report.over_obstacles().next() {
        return Err(ReplanError::Unsafe(format!(
            "leg {} → {} passes within half a cell of the obstacle {}",
            leg.from_seq, leg.to_seq, leg.obstacle_cells[0]
        )));
    }
    let points: Vec<LatLon> = report
        .items
        .iter()
        .skip(1)
        .filter_map(|i| i.position)
        .collect();
    let mut closest_zone: Option<(String, f64)> = None;
    for w in points.windows(2) {
        if let Some((i, d)) = commit::closest_zone(&req.no_fly, w[0], w[1]) {
            if !commit::keeps_margin(d, margin_m) {
                return Err(ReplanError::Unsafe(format!(
                    "a leg comes {d:.1} m from the new zone `{}`, less than the margin {margin_m} m",
                    commit::zone_label(&req.no_fly, i)
                )));
            }
            if closest_zone.as_ref().is_none_or(|(_, c)| d < *c) {
                closest_zone = Some((commit::zone_label(&req.no_fly, i), d));
            }
        }
    }
    let warnings = warnings(req, home, &points[1..], margin_m, original);
    let fence = if req.add_to_fence && !req.no_fly.is_empty() {
        planned.fence.clone()
    } else {
        None
    };
    Ok(Replanned {
        items,
        file,
        planned,
        closest_zone,
        warnings,
        fence,
    })
}

/// `[home, C, the built items after its take-off]`, renumbered; relative altitudes measured from
/// the original home's ground again.
fn items_from_commit(
    planned: &PlannedMission,
    home: &MissionItem,
    home_ground_m: f64,
    c: &CommitPoint,
    file: &MissionFile,
) -> Vec<MissionItem> {
    let built = &planned.built;
    let takeoff = built
        .items
        .iter()
        .position(|i| i.command == Command::NAV_TAKEOFF);
    let takeoff_alt = takeoff
        .and_then(|t| built.info.get(t))
        .and_then(|i| i.alt_amsl_m)
        .unwrap_or(c.alt_amsl_m);
    let mut first = home.clone();
    first.seq = 0;
    first.current = true;
    let commit = MissionItem {
        seq: 1,
        frame: Frame::GLOBAL,
        command: Command::NAV_WAYPOINT,
        current: false,
        autocontinue: true,
        params: [0.0, file.acceptance_radius_m as f32, 0.0, 0.0],
        lat_deg: crate::mission::round_e7(c.position.lat_deg),
        lon_deg: crate::mission::round_e7(c.position.lon_deg),
        // Never below the leg (it holds the clearance there) nor below where the new path starts.
        alt_m: crate::mission::alt_up_f32(c.alt_amsl_m.max(takeoff_alt)),
    };
    let shift = built.home.1 - home_ground_m;
    let mut items = vec![first, commit];
    for item in built.items.iter().skip(takeoff.map_or(1, |t| t + 1)) {
        let mut item = item.clone();
        if item.frame.canonical() == Frame::GLOBAL_RELATIVE_ALT && item.command != Command::NAV_LAND
        {
            item.alt_m = crate::mission::alt_up_f32(f64::from(item.alt_m) + shift);
        }
        items.push(item);
    }
    renumber(&mut items);
    items
}

fn renumber(items: &mut [MissionItem]) {
    for (seq, item) in items.iter_mut().enumerate() {
        item.seq = seq as u16;
        item.current = seq == 0;
    }
}

/// A lost-link return (ArduCopter's FS_GCS_ENABLE RTL flies straight home, climbing to RTL_ALT
/// first) from a point of the new path through a new zone; and the fence, which does not hold the
/// new zones.
fn warnings(
    req: &ReplanRequest,
    home: &MissionItem,
    points: &[LatLon],
    margin_m: f64,
    original: &MissionFile,
) -> Vec<String> {
    let zones = &req.no_fly[..];
    let mut out = Vec::new();
    let home_at = LatLon {
        lat_deg: home.lat_deg,
        lon_deg: home.lon_deg,
    };
    let through: Vec<(usize, usize)> = points
        .iter()
        .enumerate()
        .filter_map(|(k, &p)| {
            let (i, d) = commit::closest_zone(zones, p, home_at)?;
            (!commit::keeps_margin(d, margin_m)).then_some((k, i))
        })
        .collect();
    if let Some(&(k, i)) = through.first() {
        out.push(format!(
            "a lost-link return to launch (FS_GCS_ENABLE RTL flies straight home) from {} of the \
             new path's {} points, the first at point {}, would cross or pass within {margin_m} m \
             of the new zone `{}`: keep the link, or set FS_GCS_ENABLE to land or SmartRTL \
             (which flies back along the path) for this flight",
            through.len(),
            points.len(),
            k + 1,
            commit::zone_label(zones, i)
        ));
    }
    if !zones.is_empty() && req.add_to_fence {
        out.push(match &original.fence {
            Some(f) if f.enable => "the new zones go to the vehicle's fence as exclusions, \
                uploaded and read back before the new mission; the mission's fence parameters \
                (FENCE_ENABLE, FENCE_TYPE) are set again"
                .into(),
            _ => "the new zones go to the vehicle's fence as exclusions, uploaded and read back \
                before the new mission, but the mission does not enable the fence (`fence: \
                {enable: true}`): they hold only if FENCE_ENABLE and FENCE_TYPE on the vehicle \
                already say so"
                .into(),
        });
    } else if !zones.is_empty() {
        let fenced = original.fence.as_ref().is_some_and(|f| f.exclude_no_fly);
        out.push(if fenced {
            "the vehicle's fence does not hold the new zones: re-plan with `add_to_fence: true` \
             to upload them as exclusions, or add them to the mission file's no_fly and upload \
             its fence once landed"
                .into()
        } else {
            "the new zones are avoided by the path only, not by a fence on the vehicle (re-plan \
             with `add_to_fence: true` to upload them as exclusions)"
                .into()
        });
    }
    out
}

#[cfg(test)]
mod tests;
