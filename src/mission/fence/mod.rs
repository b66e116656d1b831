//! The geofence and the rally points a vehicle enforces: built from the mission file and its
//! terrain ([`FencePlan::from_mission`]), written as MAVLink items (`FencePlan::fence_items`,
//! `FencePlan::rally_items`) and checked against the planned path ([`check`]).
//!
//! The encoding follows the MAVLink spec (common.xml, MAV_CMD 5000-5004 and 5100) and ArduPilot's
//! loader (libraries/AC_Fence/AC_PolyFence_loader.cpp, `validate_fence`):
//!
//! * MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION (5001) / _EXCLUSION (5002): one item per vertex,
//!   param1 the polygon's vertex count on every vertex (ArduPilot refuses a vertex whose count
//!   differs from its polygon's first: "Unexpected vertex count"), param2 the inclusion group (0;
//!   inclusion only). The vertices of a polygon are consecutive items and the polygon closes itself
//!   (the first vertex is not repeated). At least 3 vertices ("Invalid vertex count") and at most
//!   255 (the count is stored in one byte). ArduPilot accepts either winding (its crossing-number
//!   test, `Polygon_outside`, does not care); it does not look for crossing edges, but the inside
//!   of a polygon that crosses itself is not what its author meant, so we refuse one.
//! * MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION (5003) / _EXCLUSION (5004): param1 the radius in metres
//!   (positive: "Non-positive circle radius"), param2 the inclusion group (0).
//! * MAV_CMD_NAV_FENCE_RETURN_POINT (5000): at most one ("Multiple return points").
//! * Fence items are in MAV_FRAME_GLOBAL with altitude 0 (altitude limits are parameters,
//!   FENCE_ALT_MAX/FENCE_ALT_MIN), `current` and `autocontinue` 0, as pymavlink's fence loader
//!   (mavwp.py `MissionItemProtocol_Fence`) writes them; seq counts from 0 (no home item).
//! * MAV_CMD_NAV_RALLY_POINT (5100) items are in MAV_FRAME_GLOBAL_RELATIVE_ALT: ArduPilot keeps
//!   rally altitudes above home (AP_Rally).
//! * Several inclusion zones are intersected (ArduPilot's default; FENCE_OPTIONS bit 1 makes it a
//!   union): a position is inside the fence when it is inside every inclusion zone and outside every
//!   exclusion zone.

pub mod check;
pub mod geometry;
pub mod keep_out;
pub mod px4;

use serde::Serialize;

use crate::geo::LatLon;
use crate::mission::list_size::{list_count, number_items, ListTooLong};
use crate::mission::{Command, Frame, MissionFile, MissionItem};
use crate::terrain::Grid;
use geometry::{Projection, Xy};

/// The fence's name in size errors.
const FENCE_LIST: &str = "fence";
/// The rally points' name in size errors.
const RALLY_LIST: &str = "rally point list";

pub use check::FenceReport;
use check::FenceViolation;

/// MAV_CMD_NAV_FENCE_RETURN_POINT.
const FENCE_RETURN_POINT: Command = Command(5000);
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION.
const FENCE_POLYGON_VERTEX_INCLUSION: Command = Command(5001);
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION.
pub const FENCE_POLYGON_VERTEX_EXCLUSION: Command = Command(5002);
/// MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION.
const FENCE_CIRCLE_INCLUSION: Command = Command(5003);
/// MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION.
const FENCE_CIRCLE_EXCLUSION: Command = Command(5004);
/// MAV_CMD_NAV_RALLY_POINT.
const NAV_RALLY_POINT: Command = Command(5100);

/// The shape of a fence zone.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum FenceShape {
    /// A simple polygon, closed implicitly, in the order given.
    Polygon {
        /// The vertices (3 ..= 255).
        vertices: Vec<LatLon>,
    },
    /// A circle.
    Circle {
        /// The centre.
        center: LatLon,
        /// The radius, metres.
        radius_m: f64,
    },
}

/// One inclusion or exclusion zone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FenceZone {
    /// A name for messages: `terrain`, `inclusion`, a no-fly zone's name, `exclusion_circles[i]`.
    pub(crate) name: String,
    /// Inclusion (stay inside) or exclusion (stay outside).
    pub(crate) inclusion: bool,
    /// Where the zone lies: a polygon's vertices or a circle's centre and radius.
    #[serde(flatten)]
    pub shape: FenceShape,
}

/// A place the vehicle may return to instead of home (the mission's `rally:`, MAVLink's rally
/// list).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RallyPoint {
    /// A name for messages (`rally[i]` when the file gives none).
    pub(crate) name: String,
    /// Its latitude and longitude, WGS84 degrees.
    pub position: LatLon,
    /// Altitude above home, metres.
    pub(crate) alt_m: f64,
}

/// A mission's fence and rally points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FencePlan {
    /// Whether the mission asks for the FENCE_* parameters to be set (`fence.enable`).
    pub(crate) enable: bool,
    /// How far the path must stay from every boundary, metres (ArduPilot FENCE_MARGIN).
    pub(crate) margin_m: f64,
    /// The zones: inclusion first, then exclusions.
    pub zones: Vec<FenceZone>,
    /// The breach return point.
    pub return_point: Option<LatLon>,
    /// The rally points.
    pub rally: Vec<RallyPoint>,
}

/// Why a fence could not be built or does not fit the mission.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FenceError {
    /// More fence items (or rally points) than a MAVLink list can hold.
    #[error("{0}")]
    TooLong(#[from] ListTooLong),
    /// The default inclusion fence is the terrain's extent, which needs positions.
    #[error("fence: the terrain has no georeference, so its extent cannot be the inclusion fence (give fence.inclusion, or georeference the terrain)")]
    NoGeoreference,
    /// A polygon whose edges cross or touch.
    #[error("fence zone `{zone}`: edges {first} and {second} cross or touch: a fence polygon must be simple (ArduPilot would take it, but its inside is not what was meant)")]
    SelfCrossing {
        /// The zone.
        zone: String,
        /// First edge (edge i runs from vertex i to vertex i + 1), from 0.
        first: usize,
        /// Second edge.
        second: usize,
    },
    /// A polygon of no area.
    #[error("fence zone `{zone}` has no area (its vertices are in one line)")]
    ZeroArea {
        /// The zone.
        zone: String,
    },
    /// A polygon of fewer than 3 or more than 255 distinct vertices.
    #[error("fence zone `{zone}` has {count} vertices: ArduPilot takes 3 ..= 255")]
    VertexCount {
        /// The zone.
        zone: String,
        /// Its distinct vertices.
        count: usize,
    },
    /// A fence or rally item that ArduPilot would refuse (AC_PolyFence_loader.cpp `validate_fence`).
    #[error("fence item seq {seq}: {reason}")]
    BadItem {
        /// The item's seq.
        seq: u16,
        /// What is wrong.
        reason: String,
    },
    /// The path, a rally point or the return point conflicts with the fence.
    #[error("{}", check::describe(.0))]
    Conflicts(Vec<FenceViolation>),
}

fn circle_zone(name: String, inclusion: bool, c: &crate::mission::CircleConfig) -> FenceZone {
    FenceZone {
        name,
        inclusion,
        shape: FenceShape::Circle {
            center: c.center,
            radius_m: c.radius_m,
        },
    }
}

fn polygon_zone(name: String, inclusion: bool, mut vertices: Vec<LatLon>) -> FenceZone {
    // A repeated first vertex at the end (GeoJSON style) is dropped: fence polygons close themselves.
    if vertices.len() > 3 && vertices.first() == vertices.last() {
        vertices.pop();
    }
    FenceZone {
        name,
        inclusion,
        shape: FenceShape::Polygon { vertices },
    }
}

/// The terrain's extent, inset from its outer edge by up to a quarter cell, counter-clockwise: a
/// vehicle that breaches it is still over known terrain. The path keeps half a cell (less the
/// corridor's 1 % graze tolerance) from the edge, so the inset is at most what leaves the path
/// `margin_m` inside the fence: a quarter cell on cells of 10 m with the default 2 m margin, less on
/// smaller cells, none on cells under about 4 margins.
fn terrain_extent(grid: &Grid, margin_m: f64) -> Option<Vec<LatLon>> {
    let g = grid.georef()?;
    let cell_m = grid.cell_size_m().map_or(f64::NAN, |(ew, ns)| ew.min(ns));
    let inset = ((0.49 * cell_m - margin_m) / cell_m).clamp(0.0, 0.25);
    let inset = if inset.is_finite() { inset } else { 0.0 };
    let (r, c) = (grid.rows() as f64 - inset, grid.cols() as f64 - inset);
    Some(vec![
        g.to_latlon(r, inset),
        g.to_latlon(r, c),
        g.to_latlon(inset, c),
        g.to_latlon(inset, inset),
    ])
}

impl FencePlan {
    /// No zones, no return point, no rally points, not enabled; `margin_m` to check with.
    pub fn empty(margin_m: f64) -> FencePlan {
        FencePlan {
            enable: false,
            margin_m,
            zones: Vec::new(),
            return_point: None,
            rally: Vec::new(),
        }
    }

    /// The fence and rally points of `file` over `grid`, `None` when the file has neither a `fence:`
    /// block nor rally points. The zones' geometry is checked here (simple polygons of 3 ..= 255
    /// vertices with an area); how the path, the rally points and the return point sit in it is
    /// `FencePlan::check_points`'s and [`FencePlan::check_path`]'s job.
    pub fn from_mission(file: &MissionFile, grid: &Grid) -> Result<Option<FencePlan>, FenceError> {
        if file.fence.is_none() && file.rally.is_empty() {
            return Ok(None);
        }
        let mut zones = Vec::new();
        let mut plan = FencePlan::empty(2.0);
        if let Some(f) = &file.fence {
            plan.enable = f.enable;
            plan.margin_m = f.margin_m;
            plan.return_point = f.return_point;
            match &f.inclusion {
                Some(inc) => {
                    if let Some(poly) = &inc.polygon {
                        zones.push(polygon_zone("inclusion".into(), true, poly.clone()));
                    } else if let Some(c) = &inc.circle {
                        zones.push(circle_zone("inclusion".into(), true, c));
                    }
                }
                None => zones.push(polygon_zone(
                    "terrain".into(),
                    true,
                    terrain_extent(grid, f.margin_m).ok_or(FenceError::NoGeoreference)?,
                )),
            }
            if f.exclude_no_fly {
                for (i, z) in file.no_fly.iter().enumerate() {
                    let name = z.name.clone().unwrap_or_else(|| format!("no_fly[{i}]"));
                    zones.push(polygon_zone(name, false, z.polygon.clone()));
                }
            }
            for (i, c) in f.exclusion_circles.iter().enumerate() {
                zones.push(circle_zone(format!("exclusion_circles[{i}]"), false, c));
            }
        }
        plan.zones = zones;
        plan.rally = file
            .rally
            .iter()
            .enumerate()
            .map(|(i, r)| RallyPoint {
                name: r.name.clone().unwrap_or_else(|| format!("rally[{i}]")),
                position: LatLon {
                    lat_deg: r.lat_deg,
                    lon_deg: r.lon_deg,
                },
                alt_m: r.alt_m,
            })
            .collect();
        plan.validate_geometry()?;
        Ok(Some(plan))
    }

    /// Checks every polygon: 3 ..= 255 vertices, an area, no crossing edges.
    pub(crate) fn validate_geometry(&self) -> Result<(), FenceError> {
        // First the sizes: cheap, and nothing else is worth checking on a fence that cannot be sent.
        list_count(FENCE_LIST, self.fence_item_count())?;
        list_count(RALLY_LIST, self.rally.len())?;
        let pr = self.projection();
        for z in &self.zones {
            if let FenceShape::Polygon { vertices } = &z.shape {
                if !(3..=crate::mission::MAX_FENCE_VERTICES).contains(&vertices.len()) {
                    return Err(FenceError::VertexCount {
                        zone: z.name.clone(),
                        count: vertices.len(),
                    });
                }
                let xy: Vec<Xy> = vertices.iter().map(|p| pr.xy(*p)).collect();
                if let Some((first, second)) = geometry::self_crossing(&xy) {
                    return Err(FenceError::SelfCrossing {
                        zone: z.name.clone(),
                        first,
                        second,
                    });
                }
                if geometry::signed_area2(&xy).abs() < 1e-6 {
                    return Err(FenceError::ZeroArea {
                        zone: z.name.clone(),
                    });
                }
            }
        }
        Ok(())
    }

    /// The plane the fence is checked on: around the first zone's first position (or the first
    /// rally point), as ArduPilot projects around its EKF origin.
    pub(crate) fn projection(&self) -> Projection {
        let first = self
            .zones
            .iter()
            .find_map(|z| match &z.shape {
                FenceShape::Polygon { vertices } => vertices.first().copied(),
                FenceShape::Circle { center, .. } => Some(*center),
            })
            .or_else(|| self.rally.first().map(|r| r.position))
            .or(self.return_point)
            .unwrap_or(LatLon {
                lat_deg: 0.0,
                lon_deg: 0.0,
            });
        Projection::new(first)
    }

    /// Vertices of every fence polygon.
    fn vertex_count(&self) -> usize {
        self.zones
            .iter()
            .map(|z| match &z.shape {
                FenceShape::Polygon { vertices } => vertices.len(),
                FenceShape::Circle { .. } => 0,
            })
            .sum()
    }

    /// Fence polygons.
    fn polygon_count(&self) -> usize {
        self.zones
            .iter()
            .filter(|z| matches!(z.shape, FenceShape::Polygon { .. }))
            .count()
    }

    /// Fence circles.
    fn circle_count(&self) -> usize {
        self.zones.len() - self.polygon_count()
    }

    /// How many MAV_MISSION_TYPE_FENCE items [`FencePlan::fence_items`] gives: one per polygon
    /// vertex and circle, one for the return point.
    fn fence_item_count(&self) -> usize {
        self.vertex_count() + self.circle_count() + usize::from(self.return_point.is_some())
    }

    /// The fence as MAV_MISSION_TYPE_FENCE items, seq from 0: the return point, then every polygon's
    /// vertices (inclusion first, in the zones' order), then the circles. Refused when there are
    /// more than a MAVLink list holds (a plan built here was checked already).
    pub(crate) fn fence_items(&self) -> Result<Vec<MissionItem>, ListTooLong> {
        list_count(FENCE_LIST, self.fence_item_count())?;
        let mut items = Vec::with_capacity(self.fence_item_count());
        let item = |command: Command, params: [f32; 4], p: LatLon| MissionItem {
            seq: 0,
            frame: Frame::GLOBAL,
            command,
            current: false,
            autocontinue: false,
            params,
            lat_deg: crate::mission::round_e7(p.lat_deg),
            lon_deg: crate::mission::round_e7(p.lon_deg),
            alt_m: 0.0,
        };
        if let Some(r) = self.return_point {
            items.push(item(FENCE_RETURN_POINT, [0.0; 4], r));
        }
        for z in &self.zones {
            if let FenceShape::Polygon { vertices } = &z.shape {
                let cmd = if z.inclusion {
                    FENCE_POLYGON_VERTEX_INCLUSION
                } else {
                    FENCE_POLYGON_VERTEX_EXCLUSION
                };
                let n = vertices.len() as f32;
                for v in vertices {
                    items.push(item(cmd, [n, 0.0, 0.0, 0.0], *v));
                }
            }
        }
        for z in &self.zones {
            if let FenceShape::Circle { center, radius_m } = &z.shape {
                let cmd = if z.inclusion {
                    FENCE_CIRCLE_INCLUSION
                } else {
                    FENCE_CIRCLE_EXCLUSION
                };
                items.push(item(cmd, [*radius_m as f32, 0.0, 0.0, 0.0], *center));
            }
        }
        number_items(FENCE_LIST, &mut items)?;
        Ok(items)
    }

    /// A fence read back from MAV_MISSION_TYPE_FENCE and MAV_MISSION_TYPE_RALLY items (a vehicle's
    /// download, or a MAVProxy fence file), checked as ArduPilot's `validate_fence` checks an upload:
    /// a polygon's vertices are consecutive items of one command carrying the same count (≥ 3) in
    /// param1, circles have a positive radius, at most one return point. Rally items must be
    /// NAV_RALLY_POINT in MAV_FRAME_GLOBAL_RELATIVE_ALT (altitude above home). Zones are named
    /// `fence item N` after their first item's seq.
    pub fn from_items(
        fence: &[MissionItem],
        rally: &[MissionItem],
        margin_m: f64,
    ) -> Result<FencePlan, FenceError> {
        let bad = |seq: u16, reason: String| FenceError::BadItem { seq, reason };
        let pos = |it: &MissionItem| LatLon {
            lat_deg: it.lat_deg,
            lon_deg: it.lon_deg,
        };
        let mut plan = FencePlan::empty(margin_m);
        let mut k = 0;
        while k < fence.len() {
            let it = &fence[k];
            if !(it.lat_deg.abs() <= 90.0 && it.lon_deg.abs() <= 180.0) {
                return Err(bad(it.seq, "bad latitude or longitude".into()));
            }
            match it.command {
                FENCE_POLYGON_VERTEX_INCLUSION | FENCE_POLYGON_VERTEX_EXCLUSION => {
                    let n = it.params[0];
                    if !(n >= 3.0
                        && n <= crate::mission::MAX_FENCE_VERTICES as f32
                        && n.fract() == 0.0)
                    {
                        return Err(bad(
                            it.seq,
                            format!("invalid vertex count {n} in param1 (3 ..= 255)"),
                        ));
                    }
                    let n = n as usize;
                    let group = fence.get(k..k + n).ok_or_else(|| {
                        bad(
                            it.seq,
                            format!(
                                "a polygon of {n} vertices, but only {} items follow",
                                fence.len() - k
                            ),
                        )
                    })?;
                    if let Some(g) = group
                        .iter()
                        .find(|g| g.command != it.command || g.params[0] != it.params[0])
                    {
                        return Err(bad(
                            g.seq,
                            format!("expected vertex {} of the {n}-vertex polygon that starts at seq {}", g.seq - it.seq + 1, it.seq),
                        ));
                    }
                    plan.zones.push(FenceZone {
                        name: format!("fence item {}", it.seq),
                        inclusion: it.command == FENCE_POLYGON_VERTEX_INCLUSION,
                        shape: FenceShape::Polygon {
                            vertices: group.iter().map(pos).collect(),
                        },
                    });
                    k += n;
                    continue;
                }
                FENCE_CIRCLE_INCLUSION | FENCE_CIRCLE_EXCLUSION => {
                    let r = f64::from(it.params[0]);
                    if !(r > 0.0 && r <= crate::mission::MAX_FENCE_RADIUS_M) {
                        return Err(bad(
                            it.seq,
                            format!(
                                "circle radius {r} m in param1 is not positive (or above 100 km)"
                            ),
                        ));
                    }
                    plan.zones.push(FenceZone {
                        name: format!("fence item {}", it.seq),
                        inclusion: it.command == FENCE_CIRCLE_INCLUSION,
                        shape: FenceShape::Circle {
                            center: pos(it),
                            radius_m: r,
                        },
                    });
                }
                FENCE_RETURN_POINT => {
                    if plan.return_point.is_some() {
                        return Err(bad(
                            it.seq,
                            "a second return point (ArduPilot takes one)".into(),
                        ));
                    }
                    plan.return_point = Some(pos(it));
                }
                c => {
                    return Err(bad(it.seq, format!("{} is not a fence command", c.name())));
                }
            }
            k += 1;
        }
        plan.zones.sort_by_key(|z| !z.inclusion);
        for it in rally {
            if it.command != NAV_RALLY_POINT || it.frame.canonical() != Frame::GLOBAL_RELATIVE_ALT {
                return Err(bad(
                    it.seq,
                    format!("rally items are NAV_RALLY_POINT in MAV_FRAME_GLOBAL_RELATIVE_ALT, not {} in frame {}", it.command.name(), it.frame.0),
                ));
            }
            plan.rally.push(RallyPoint {
                name: format!("rally item {}", it.seq),
                position: pos(it),
                alt_m: f64::from(it.alt_m),
            });
        }
        plan.validate_geometry()?;
        Ok(plan)
    }

    /// The rally points as MAV_MISSION_TYPE_RALLY items, seq from 0, altitudes above home; refused
    /// when there are more than a MAVLink list holds.
    pub(crate) fn rally_items(&self) -> Result<Vec<MissionItem>, ListTooLong> {
        list_count(RALLY_LIST, self.rally.len())?;
        let mut items: Vec<MissionItem> = self
            .rally
            .iter()
            .map(|r| MissionItem {
                seq: 0,
                frame: Frame::GLOBAL_RELATIVE_ALT,
                command: NAV_RALLY_POINT,
                current: false,
                autocontinue: false,
                params: [0.0; 4],
                lat_deg: crate::mission::round_e7(r.position.lat_deg),
                lon_deg: crate::mission::round_e7(r.position.lon_deg),
                alt_m: r.alt_m as f32,
            })
            .collect();
        number_items(RALLY_LIST, &mut items)?;
        Ok(items)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Georef;

    pub(crate) fn grid() -> Grid {
        Grid::new(
            "t",
            10,
            10,
            vec![100.0; 100],
            vec![false; 100],
            Some(Georef::LocalTangent {
                origin: LatLon {
                    lat_deg: 47.0,
                    lon_deg: 8.0,
                },
                cell_size_m: 10.0,
            }),
        )
        .unwrap()
    }

    fn file(extra: &str) -> MissionFile {
        MissionFile::from_yaml(&format!(
            "terrain: t\nstart: {{row: 0, col: 0}}\ngoal: {{row: 9, col: 9}}\n{extra}"
        ))
        .unwrap()
    }

    #[test]
    fn no_fence_no_plan() {
        assert_eq!(FencePlan::from_mission(&file(""), &grid()).unwrap(), None);
    }

    #[test]
    fn the_default_inclusion_is_the_terrain_and_no_fly_zones_are_exclusions() {
        let g = grid();
        let c = g.georef().unwrap();
        let tri = [(2.0, 2.0), (2.0, 4.0), (4.0, 3.0)]
            .map(|(r, c2)| c.to_latlon(r, c2))
            .map(|p| format!("{{lat_deg: {}, lon_deg: {}}}", p.lat_deg, p.lon_deg))
            .join(", ");
        let f = file(&format!(
            "no_fly: [{{name: school, polygon: [{tri}]}}]\nfence: {{return_point: {{lat_deg: 46.9999, lon_deg: 8.0002}}, exclusion_circles: [{{center: {{lat_deg: 46.9996, lon_deg: 8.0008}}, radius_m: 5}}]}}\nrally: [{{lat_deg: 46.9997, lon_deg: 8.0004, alt_m: 40}}]\n"
        ));
        let plan = FencePlan::from_mission(&f, &g).unwrap().unwrap();
        assert_eq!(plan.zones.len(), 3);
        assert_eq!(plan.zones[0].name, "terrain");
        assert!(plan.zones[0].inclusion && !plan.zones[1].inclusion);
        assert_eq!(plan.zones[1].name, "school");
        let items = plan.fence_items().unwrap();
        // return point + 4 terrain vertices + 3 school vertices + 1 circle
        assert_eq!(items.len(), 9);
        assert_eq!(items[0].command, FENCE_RETURN_POINT);
        assert!(items[1..5]
            .iter()
            .all(|i| i.command == FENCE_POLYGON_VERTEX_INCLUSION && i.params[0] == 4.0));
        assert!(items[5..8]
            .iter()
            .all(|i| i.command == FENCE_POLYGON_VERTEX_EXCLUSION && i.params[0] == 3.0));
        assert_eq!(items[8].command, FENCE_CIRCLE_EXCLUSION);
        assert_eq!(items[8].params[0], 5.0);
        assert!(items
            .iter()
            .enumerate()
            .all(|(i, it)| it.seq as usize == i && it.frame == Frame::GLOBAL));
        let r = plan.rally_items().unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].frame, Frame::GLOBAL_RELATIVE_ALT);
        assert_eq!(r[0].command, NAV_RALLY_POINT);
        assert_eq!(r[0].alt_m, 40.0);
        // The terrain extent runs counter-clockwise (east → north).
        let pr = plan.projection();
        if let FenceShape::Polygon { vertices } = &plan.zones[0].shape {
            let xy: Vec<_> = vertices.iter().map(|p| pr.xy(*p)).collect();
            assert!(geometry::signed_area2(&xy) > 0.0);
        }
    }

    #[test]
    fn the_terrain_inset_leaves_the_path_the_margin() {
        let g = grid();
        let plan = FencePlan::from_mission(&file("fence: {}\n"), &g)
            .unwrap()
            .unwrap();
        let FenceShape::Polygon { vertices } = &plan.zones[0].shape else {
            panic!()
        };
        // 10 m cells, 2 m margin: a quarter cell.
        assert_eq!(vertices[3], g.georef().unwrap().to_latlon(0.25, 0.25));
        // 4 m cells: half a cell less the tolerance is under the margin, no inset at all.
        let mut small = g.clone();
        small.set_georef(Some(Georef::LocalTangent {
            origin: LatLon {
                lat_deg: 47.0,
                lon_deg: 8.0,
            },
            cell_size_m: 4.0,
        }));
        let plan = FencePlan::from_mission(&file("fence: {}\n"), &small)
            .unwrap()
            .unwrap();
        let FenceShape::Polygon { vertices } = &plan.zones[0].shape else {
            panic!()
        };
        assert_eq!(vertices[3], small.georef().unwrap().to_latlon(0.0, 0.0));
    }

    #[test]
    fn items_read_back_give_the_same_fence_and_bad_items_are_named() {
        let g = grid();
        let c = g.georef().unwrap();
        let tri = [(2.0, 2.0), (2.0, 4.0), (4.0, 3.0)]
            .map(|(r, c2)| c.to_latlon(r, c2))
            .map(|p| format!("{{lat_deg: {}, lon_deg: {}}}", p.lat_deg, p.lon_deg))
            .join(", ");
        let f = file(&format!(
            "no_fly: [{{name: school, polygon: [{tri}]}}]\nfence: {{return_point: {{lat_deg: 46.9999, lon_deg: 8.0002}}, exclusion_circles: [{{center: {{lat_deg: 46.9996, lon_deg: 8.0008}}, radius_m: 5}}]}}\nrally: [{{lat_deg: 46.9997, lon_deg: 8.0004, alt_m: 40}}]\n"
        ));
        let plan = FencePlan::from_mission(&f, &g).unwrap().unwrap();
        let back = FencePlan::from_items(
            &plan.fence_items().unwrap(),
            &plan.rally_items().unwrap(),
            2.0,
        )
        .unwrap();
        assert_eq!(back.fence_items().unwrap(), plan.fence_items().unwrap());
        assert_eq!(back.rally_items().unwrap(), plan.rally_items().unwrap());
        let mut items = plan.fence_items().unwrap();
        items[6].params[0] = 4.0;
        let e = FencePlan::from_items(&items, &[], 2.0).unwrap_err();
        assert!(
            e.to_string().starts_with(
                "fence item seq 6: expected vertex 2 of the 3-vertex polygon that starts at seq 5"
            ),
            "{e}"
        );
        let mut items = plan.fence_items().unwrap();
        items[8].params[0] = 0.0;
        let e = FencePlan::from_items(&items, &[], 2.0).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("fence item seq 8: circle radius 0 m"),
            "{e}"
        );
        let mut items = plan.fence_items().unwrap();
        items.push(items[0].clone());
        let e = FencePlan::from_items(&items, &[], 2.0).unwrap_err();
        assert!(e.to_string().contains("a second return point"), "{e}");
    }

    #[test]
    fn a_crossing_inclusion_polygon_is_refused() {
        let f = file("fence: {inclusion: {polygon: [{lat_deg: 47, lon_deg: 8}, {lat_deg: 47.001, lon_deg: 8.001}, {lat_deg: 47, lon_deg: 8.001}, {lat_deg: 47.001, lon_deg: 8}]}}\n");
        let e = FencePlan::from_mission(&f, &grid()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "fence zone `inclusion`: edges 0 and 2 cross or touch: a fence polygon must be simple (ArduPilot would take it, but its inside is not what was meant)"
        );
    }
}
