//! Checking a mission's clearance over a terrain: ours or another tool's items, leg by leg.
//!
//! The items are flown as an ArduPilot multicopter flies them:
//!
//! * seq 0 is home. Relative-altitude items (MAV_FRAME_GLOBAL_RELATIVE_ALT) are resolved against the
//!   terrain elevation at home's position, terrain-altitude items (MAV_FRAME_GLOBAL_TERRAIN_ALT)
//!   against the terrain at the item's own position, AMSL items (MAV_FRAME_GLOBAL) as they are.
//! * NAV_TAKEOFF climbs vertically at its position (home when it gives 0, 0); the climb from the
//!   ground is not a leg.
//! * Every positional NAV command (waypoint, spline waypoint, loiters, loiter-to-alt) ends a leg from
//!   the previous position and altitude; the altitude changes linearly along the leg. A position of
//!   0, 0 means "here" (ArduPilot's convention).
//! * NAV_LAND flies to its position at the current altitude, then descends (the descent is not a leg);
//!   NAV_RETURN_TO_LAUNCH flies home at the autopilot's RTL altitude, which the file does not hold:
//!   we report the altitude that straight return needs instead. Either ends the mission.
//! * DO_JUMP loops are not followed (legs are checked in file order, with a note); other commands do
//!   not move the vehicle.
//!
//! Each leg is sampled over every cell of its half-cell `corridor`: the lowest clearance of a leg
//! is the lowest `altitude − terrain` over those cells while the vehicle is over them. A leg is too
//! low when that is below the wanted clearance by more than `CLEARANCE_TOLERANCE_M`. Legs that pass
//! within half a cell of an obstacle cell of the terrain are reported too.
//!
//! Items are first validated as `upload` validates them ([`crate::mission::validate`]): a mission
//! that cannot be sent is not checked.

use serde::Serialize;

use crate::geo::LatLon;
use crate::mission::corridor::{corridor, corridor_with_radius, GridPoint};
use crate::mission::validate::{validate_items, ItemError};
use crate::mission::{Command, Frame, MissionItem};
use crate::terrain::{Cell, Grid};

/// Floating-point slack when comparing a clearance with the wanted one, metres (far below the
/// centimetre resolution at which autopilots store altitudes).
const CLEARANCE_TOLERANCE_M: f64 = 1e-6;

/// Why a mission could not be checked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// Items carry latitude and longitude; the terrain must be georeferenced.
    #[error("the terrain has no georeference: cannot place the mission's latitudes and longitudes on it")]
    NoGeoreference,
    /// No items at all.
    #[error("the mission has no items")]
    Empty,
    /// A relative-altitude item, but home has no position on the terrain.
    #[error("seq {seq} uses a relative altitude, but home (seq 0) has no position on the terrain to resolve it against")]
    NoHome {
        /// The item that needs home.
        seq: u16,
    },
    /// An item's position is not on the terrain.
    #[error("seq {seq} at ({lat_deg:.7}, {lon_deg:.7}) is outside the terrain")]
    OffTerrain {
        /// The item.
        seq: u16,
        /// Its latitude, degrees.
        lat_deg: f64,
        /// Its longitude, degrees.
        lon_deg: f64,
    },
    /// A leg whose corridor reaches beyond the terrain.
    #[error("the leg seq {from_seq} → seq {to_seq} comes within half a cell of the terrain's edge, where the terrain is unknown")]
    LegOffTerrain {
        /// Item the leg leaves.
        from_seq: u16,
        /// Item the leg reaches.
        to_seq: u16,
    },
    /// A position or altitude that is not a number or out of range.
    #[error("seq {seq}: {what} is not a valid number ({value})")]
    BadValue {
        /// The item.
        seq: u16,
        /// Which field.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A positional command in a frame we cannot place on the terrain.
    #[error("seq {seq}: frame {frame} is not a global frame (expected 0 AMSL, 3 relative or 10 terrain, or their _INT twins 5, 6, 11)")]
    UnsupportedFrame {
        /// The item.
        seq: u16,
        /// Its MAV_FRAME.
        frame: u8,
    },
    /// An item that fails `crate::mission::validate::validate_items` (what `upload` refuses).
    #[error("{0}")]
    Item(ItemError),
}

impl From<ItemError> for CheckError {
    fn from(e: ItemError) -> Self {
        CheckError::Item(e)
    }
}

/// What the check found at one item.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ItemCheck {
    /// The item's seq.
    pub(crate) seq: u16,
    /// Where the vehicle is at this item, if the item has a position.
    pub position: Option<LatLon>,
    /// The terrain cell under it.
    pub(crate) cell: Option<crate::terrain::Cell>,
    /// Terrain elevation under it, metres AMSL.
    pub terrain_m: Option<f64>,
    /// Its altitude resolved to metres AMSL.
    pub alt_amsl_m: Option<f64>,
    /// The lowest clearance of the leg that ends at this item (for a take-off, of its own spot),
    /// metres above the highest terrain within half a cell.
    pub clearance_m: Option<f64>,
}

/// The clearance of one leg.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LegCheck {
    /// Leg number, from 1 (leg 1 leaves the take-off point).
    pub leg: usize,
    /// Item the leg leaves.
    pub from_seq: u16,
    /// Item the leg reaches.
    pub to_seq: u16,
    /// Altitude at the start, metres AMSL.
    pub from_alt_amsl_m: f64,
    /// Altitude at the end, metres AMSL.
    pub to_alt_amsl_m: f64,
    /// The lowest clearance over the leg, metres.
    pub min_clearance_m: f64,
    /// The cell where it is lowest.
    pub worst_cell: Cell,
    /// Terrain elevation of that cell, metres AMSL.
    pub worst_terrain_m: f64,
    /// The vehicle's altitude there, metres AMSL.
    pub(crate) worst_alt_amsl_m: f64,
    /// Obstacle cells of the terrain within half a cell of the leg.
    pub obstacle_cells: Vec<Cell>,
    /// The highest height above the ground directly below the leg, metres (where the leg runs along
    /// a cell edge or through a corner, above the lowest cell it touches).
    pub max_agl_m: f64,
    /// The cell under the leg where it is highest above the ground.
    pub max_agl_cell: Cell,
}

/// Slack when comparing a height above ground with a `max_agl_m`, metres (as
/// [`CLEARANCE_TOLERANCE_M`]).
pub(crate) const AGL_TOLERANCE_M: f64 = CLEARANCE_TOLERANCE_M;

impl LegCheck {
    /// The clearance rule, the one place it is decided (the build's self-check, `antplan check`
    /// and the reports all ask here): the leg is too low when its lowest clearance is below
    /// `clearance_m` metres by more than `CLEARANCE_TOLERANCE_M`.
    pub fn is_too_low(&self, clearance_m: f64) -> bool {
        self.min_clearance_m < clearance_m - CLEARANCE_TOLERANCE_M
    }

    /// The ceiling rule: the leg is too high when it flies more than `max_agl_m` metres above the
    /// ground directly below it, by more than `AGL_TOLERANCE_M`.
    pub fn is_too_high(&self, max_agl_m: f64) -> bool {
        self.max_agl_m > max_agl_m + AGL_TOLERANCE_M
    }
}

/// What a straight return to launch from the last position would need.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RtlCheck {
    /// The NAV_RETURN_TO_LAUNCH item.
    pub(crate) seq: u16,
    /// Altitude the straight return needs, metres AMSL (highest terrain under it + clearance).
    pub(crate) needed_amsl_m: f64,
    /// The same above home's terrain: set the autopilot's RTL altitude (ArduPilot RTL_ALT) to at least this.
    pub needed_above_home_m: f64,
    /// Obstacle cells the straight return passes within half a cell of.
    pub(crate) obstacle_cells: usize,
}

/// The result of [`check_items`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// The clearance asked for, metres.
    pub clearance_m: f64,
    /// One entry per item, in order.
    pub items: Vec<ItemCheck>,
    /// Every leg flown, in order.
    pub legs: Vec<LegCheck>,
    /// The return to launch, when the mission ends with one.
    pub rtl: Option<RtlCheck>,
    /// Things the check assumed or could not follow.
    pub notes: Vec<String>,
}

impl CheckReport {
    /// The leg with the lowest clearance.
    pub fn lowest(&self) -> Option<&LegCheck> {
        self.legs
            .iter()
            .min_by(|a, b| a.min_clearance_m.total_cmp(&b.min_clearance_m))
    }
    /// Legs below the clearance asked for.
    pub fn too_low(&self) -> impl Iterator<Item = &LegCheck> {
        self.legs.iter().filter(|l| l.is_too_low(self.clearance_m))
    }
    /// Legs that pass within half a cell of an obstacle.
    pub fn over_obstacles(&self) -> impl Iterator<Item = &LegCheck> {
        self.legs.iter().filter(|l| !l.obstacle_cells.is_empty())
    }
    /// Legs higher than `max_agl_m` above the ground directly below them.
    pub fn too_high(&self, max_agl_m: f64) -> impl Iterator<Item = &LegCheck> {
        self.legs.iter().filter(move |l| l.is_too_high(max_agl_m))
    }
    /// The leg highest above the ground.
    pub fn highest(&self) -> Option<&LegCheck> {
        self.legs
            .iter()
            .max_by(|a, b| a.max_agl_m.total_cmp(&b.max_agl_m))
    }
    /// Whether every leg keeps the clearance and avoids obstacles.
    pub fn passed(&self) -> bool {
        self.too_low().next().is_none() && self.over_obstacles().next().is_none()
    }
}

/// A position on the terrain.
#[derive(Debug, Clone, Copy)]
struct Spot {
    pos: LatLon,
    point: GridPoint,
    cell: Cell,
    terrain_m: f64,
}

struct Checker<'a> {
    grid: &'a Grid,
}

impl Checker<'_> {
    fn spot(&self, seq: u16, pos: LatLon) -> Result<Spot, CheckError> {
        let georef = self.grid.georef().ok_or(CheckError::NoGeoreference)?;
        let off = CheckError::OffTerrain {
            seq,
            lat_deg: pos.lat_deg,
            lon_deg: pos.lon_deg,
        };
        let cell = self.grid.cell_of(pos).ok_or(off.clone())?;
        let (row, col) = georef.to_cell_coords(pos);
        let point = GridPoint { row, col };
        if !point.is_finite() {
            return Err(off);
        }
        Ok(Spot {
            pos,
            point,
            cell,
            terrain_m: self.grid.height_m(cell),
        })
    }

    /// The lowest clearance over the leg and where it is.
    fn leg(
        &self,
        from: (u16, &Spot, f64),
        to: (u16, &Spot, f64),
        leg: usize,
    ) -> Result<LegCheck, CheckError> {
        let cor = corridor(from.1.point, to.1.point, self.grid.rows(), self.grid.cols());
        if cor.leaves_grid {
            return Err(CheckError::LegOffTerrain {
                from_seq: from.0,
                to_seq: to.0,
            });
        }
        let (a, b) = (from.2, to.2);
        let mut out = LegCheck {
            leg,
            from_seq: from.0,
            to_seq: to.0,
            from_alt_amsl_m: a,
            to_alt_amsl_m: b,
            min_clearance_m: f64::INFINITY,
            worst_cell: from.1.cell,
            worst_terrain_m: from.1.terrain_m,
            worst_alt_amsl_m: a,
            obstacle_cells: Vec::new(),
            max_agl_m: f64::NEG_INFINITY,
            max_agl_cell: from.1.cell,
        };
        // Directly below: the cells the leg itself touches.
        let under = corridor_with_radius(
            from.1.point,
            to.1.point,
            self.grid.rows(),
            self.grid.cols(),
            0.0,
        );
        for cc in &under.cells {
            let h = self.grid.height_m(cc.cell);
            for t in [cc.t_enter, cc.t_exit] {
                let agl = (1.0 - t) * a + t * b - h;
                if agl > out.max_agl_m {
                    out.max_agl_m = agl;
                    out.max_agl_cell = cc.cell;
                }
            }
        }
        for cc in &cor.cells {
            let h = self.grid.height_m(cc.cell);
            for t in [cc.t_enter, cc.t_exit] {
                let alt = (1.0 - t) * a + t * b;
                if alt - h < out.min_clearance_m {
                    out.min_clearance_m = alt - h;
                    out.worst_cell = cc.cell;
                    out.worst_terrain_m = h;
                    out.worst_alt_amsl_m = alt;
                }
            }
            if self.grid.is_blocked(cc.cell) {
                out.obstacle_cells.push(cc.cell);
            }
        }
        Ok(out)
    }

    /// Highest terrain within half a cell of the straight line between two spots, and obstacles there.
    fn highest_between(&self, from: &Spot, to: &Spot) -> Option<(f64, usize)> {
        let cor = corridor(from.point, to.point, self.grid.rows(), self.grid.cols());
        if cor.leaves_grid {
            return None;
        }
        let high = cor
            .cells
            .iter()
            .map(|c| self.grid.height_m(c.cell))
            .fold(f64::NEG_INFINITY, f64::max);
        let obstacles = cor
            .cells
            .iter()
            .filter(|c| self.grid.is_blocked(c.cell))
            .count();
        Some((high, obstacles))
    }

    fn point_clearance(&self, spot: &Spot, alt: f64) -> f64 {
        let cor = corridor(spot.point, spot.point, self.grid.rows(), self.grid.cols());
        cor.cells
            .iter()
            .map(|c| alt - self.grid.height_m(c.cell))
            .fold(f64::INFINITY, f64::min)
    }
}

/// MAV_CMDs that fly to a position and end a leg there.
fn flies_to_position(cmd: Command) -> bool {
    // NAV_WAYPOINT, LOITER_UNLIM, LOITER_TURNS, LOITER_TIME, LOITER_TO_ALT, SPLINE_WAYPOINT.
    matches!(cmd.0, 16 | 17 | 18 | 19 | 31 | 82)
}
fn is_takeoff(cmd: Command) -> bool {
    matches!(cmd.0, 22 | 84) // NAV_TAKEOFF, NAV_VTOL_TAKEOFF
}
fn is_land(cmd: Command) -> bool {
    matches!(cmd.0, 21 | 85) // NAV_LAND, NAV_VTOL_LAND
}
const DO_JUMP: u16 = 177;

fn position_of(item: &MissionItem) -> Result<Option<LatLon>, CheckError> {
    let (lat, lon) = (item.lat_deg, item.lon_deg);
    if !(lat.is_finite() && lat.abs() <= 90.0) {
        return Err(CheckError::BadValue {
            seq: item.seq,
            what: "latitude",
            value: lat,
        });
    }
    if !(lon.is_finite() && lon.abs() <= 180.0) {
        return Err(CheckError::BadValue {
            seq: item.seq,
            what: "longitude",
            value: lon,
        });
    }
    Ok((lat != 0.0 || lon != 0.0).then_some(LatLon {
        lat_deg: lat,
        lon_deg: lon,
    }))
}

/// Checks `items` (seq 0 = home, then the mission) against `grid`: the lowest clearance of every leg,
/// the legs below `clearance_m`, the legs near obstacles. See the module documentation for the rules.
pub fn check_items(
    grid: &Grid,
    items: &[MissionItem],
    clearance_m: f64,
) -> Result<CheckReport, CheckError> {
    validate_items(items)?;
    if grid.georef().is_none() {
        return Err(CheckError::NoGeoreference);
    }
    let (home_item, rest) = items.split_first().ok_or(CheckError::Empty)?;
    let mut walk = Walk::start(Checker { grid }, home_item, clearance_m)?;
    for item in rest {
        walk.item(item)?;
    }
    Ok(walk.report)
}

/// The vehicle's way through a mission's items, in file order, and the report so far.
struct Walk<'a> {
    ck: Checker<'a>,
    report: CheckReport,
    home: Option<Spot>,
    /// Where the vehicle is (home before the take-off).
    here: Option<Spot>,
    /// The item that put the vehicle where it is and its altitude, m AMSL; `None` on the ground.
    airborne: Option<(u16, f64)>,
    /// The item that ends the mission (a landing, an RTL), once reached.
    finished: Option<u16>,
    noted_loiter: bool,
}

impl<'a> Walk<'a> {
    /// The walk at home (seq 0): its position and altitude, when it has them.
    fn start(
        ck: Checker<'a>,
        home_item: &MissionItem,
        clearance_m: f64,
    ) -> Result<Self, CheckError> {
        let home = match position_of(home_item)? {
            Some(p) => Some(ck.spot(home_item.seq, p)?),
            None => None,
        };
        let home_alt = match (home, home_item.frame.canonical()) {
            (Some(h), f) if f == Frame::GLOBAL_RELATIVE_ALT || f == Frame::GLOBAL_TERRAIN_ALT => {
                Some(h.terrain_m + f64::from(home_item.alt_m))
            }
            (Some(_), f) if f == Frame::GLOBAL => Some(f64::from(home_item.alt_m)),
            _ => None,
        };
        let mut report = CheckReport {
            clearance_m,
            items: Vec::new(),
            legs: Vec::new(),
            rtl: None,
            notes: Vec::new(),
        };
        report.items.push(ItemCheck {
            seq: home_item.seq,
            position: home.map(|h| h.pos),
            cell: home.map(|h| h.cell),
            terrain_m: home.map(|h| h.terrain_m),
            alt_amsl_m: home_alt,
            clearance_m: None,
        });
        if home.is_none() {
            report
                .notes
                .push("home (seq 0) has no position: take-offs at 0, 0 and relative altitudes cannot be placed".into());
        }
        Ok(Walk {
            ck,
            report,
            home,
            here: home,
            airborne: None,
            finished: None,
            noted_loiter: false,
        })
    }

    /// One item after home.
    fn item(&mut self, item: &MissionItem) -> Result<(), CheckError> {
        let seq = item.seq;
        let mut entry = ItemCheck {
            seq,
            position: None,
            cell: None,
            terrain_m: None,
            alt_amsl_m: None,
            clearance_m: None,
        };
        let cmd = item.command;
        if let Some(end) = self.finished {
            if self.report.items.last().is_some_and(|l| l.seq == end) {
                self.report.notes.push(format!(
                    "items after seq {end} are never reached: the mission ends there"
                ));
            }
        } else if is_takeoff(cmd) || flies_to_position(cmd) || is_land(cmd) {
            self.positional(item, &mut entry)?;
        } else if cmd == Command::NAV_RETURN_TO_LAUNCH {
            self.rtl(seq);
        } else if cmd.0 == DO_JUMP {
            self.report.notes.push(format!(
                "seq {seq}: DO_JUMP is not followed: legs are checked in file order only"
            ));
        } else if cmd.0 < 100 {
            self.report.notes.push(format!(
                "seq {seq}: {} is not modelled: the check assumes the vehicle stays where it is",
                cmd.name()
            ));
        }
        self.report.items.push(entry);
        Ok(())
    }

    /// A take-off, a landing or an item that flies to a position (at 0, 0: where the vehicle is).
    fn positional(&mut self, item: &MissionItem, entry: &mut ItemCheck) -> Result<(), CheckError> {
        let (seq, cmd) = (item.seq, item.command);
        let target = match position_of(item)? {
            Some(p) => self.ck.spot(seq, p)?,
            None => self.here.ok_or(CheckError::NoHome { seq })?,
        };
        entry.position = Some(target.pos);
        entry.cell = Some(target.cell);
        entry.terrain_m = Some(target.terrain_m);
        if is_land(cmd) {
            // Flies to the landing spot at the current altitude, then descends.
            if let Some((from_seq, alt)) = self.airborne {
                if let Some(from) = self.here {
                    let leg = self.leg((from_seq, &from, alt), (seq, &target, alt))?;
                    entry.clearance_m = Some(leg);
                }
                entry.alt_amsl_m = Some(alt);
            }
            self.finished = Some(seq);
            return Ok(());
        }
        let alt = resolve_alt(item, &target, self.home.as_ref())?;
        entry.alt_amsl_m = Some(alt);
        match (self.airborne, self.here) {
            (Some((from_seq, from_alt)), Some(from)) if !is_takeoff(cmd) => {
                entry.clearance_m =
                    Some(self.leg((from_seq, &from, from_alt), (seq, &target, alt))?);
            }
            _ => {
                if !is_takeoff(cmd) && self.airborne.is_none() {
                    self.report.notes.push(format!(
                        "seq {seq}: no NAV_TAKEOFF before it: the mission is taken to start there"
                    ));
                }
                if is_takeoff(cmd) && self.airborne.is_some() {
                    self.report.notes.push(format!(
                        "seq {seq}: a second take-off, taken as a vertical climb in place"
                    ));
                }
                entry.clearance_m = Some(self.ck.point_clearance(&target, alt));
            }
        }
        if matches!(cmd.0, 17..=19 | 31) && !self.noted_loiter {
            self.report.notes.push(
                "loiter radii are not checked: loiters are taken as their centre point".into(),
            );
            self.noted_loiter = true;
        }
        self.airborne = Some((seq, alt));
        self.here = Some(target);
        Ok(())
    }

    /// The leg from `from` to `to` (seq, spot, m AMSL) into the report; its lowest clearance.
    fn leg(&mut self, from: (u16, &Spot, f64), to: (u16, &Spot, f64)) -> Result<f64, CheckError> {
        let leg = self.ck.leg(from, to, self.report.legs.len() + 1)?;
        let lowest = leg.min_clearance_m;
        self.report.legs.push(leg);
        Ok(lowest)
    }

    /// NAV_RETURN_TO_LAUNCH at `seq`: the altitude a straight return home needs, as a note.
    fn rtl(&mut self, seq: u16) {
        let notes = &mut self.report.notes;
        if let (Some(h), Some(from), Some(_)) = (self.home, self.here, self.airborne) {
            match self.ck.highest_between(&from, &h) {
                Some((high, obstacles)) => {
                    let needed = high + self.report.clearance_m;
                    self.report.rtl = Some(RtlCheck {
                        seq,
                        needed_amsl_m: needed,
                        needed_above_home_m: needed - h.terrain_m,
                        obstacle_cells: obstacles,
                    });
                    notes.push(format!(
                        "seq {seq}: RTL flies home at the autopilot's RTL altitude, which the file does not hold: \
                         a straight return needs {needed:.1} m AMSL, {:.1} m above home (ArduPilot RTL_ALT ≥ {:.0} cm){}",
                        needed - h.terrain_m,
                        ((needed - h.terrain_m) * 100.0).ceil(),
                        if obstacles > 0 {
                            format!("; it passes within half a cell of {obstacles} obstacle cell(s)")
                        } else {
                            String::new()
                        }
                    ));
                }
                None => notes.push(format!(
                    "seq {seq}: the straight return home leaves the terrain and was not checked"
                )),
            }
        } else {
            notes.push(format!(
                "seq {seq}: RTL without a known home or before take-off: not checked"
            ));
        }
        self.finished = Some(seq);
    }
}

/// An item's altitude in metres AMSL.
fn resolve_alt(item: &MissionItem, at: &Spot, home: Option<&Spot>) -> Result<f64, CheckError> {
    let alt = f64::from(item.alt_m);
    if !alt.is_finite() {
        return Err(CheckError::BadValue {
            seq: item.seq,
            what: "altitude",
            value: alt,
        });
    }
    match item.frame.canonical() {
        Frame::GLOBAL => Ok(alt),
        Frame::GLOBAL_RELATIVE_ALT => home
            .map(|h| h.terrain_m + alt)
            .ok_or(CheckError::NoHome { seq: item.seq }),
        Frame::GLOBAL_TERRAIN_ALT => Ok(at.terrain_m + alt),
        f => Err(CheckError::UnsupportedFrame {
            seq: item.seq,
            frame: f.0,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Georef;

    /// A 1 × 10 grid of 10 m cells near Zürich, flat at 400 m with a 500 m cell at column 5.
    fn grid() -> Grid {
        let mut h = vec![400.0; 10];
        h[5] = 500.0;
        let georef = Georef::LocalTangent {
            origin: LatLon {
                lat_deg: 47.4,
                lon_deg: 8.5,
            },
            cell_size_m: 10.0,
        };
        Grid::new("t", 1, 10, h, vec![false; 10], Some(georef)).unwrap()
    }

    fn at(g: &Grid, col: usize) -> LatLon {
        g.cell_centre(Cell::new(0, col)).unwrap()
    }

    fn item(seq: u16, frame: Frame, command: Command, p: Option<LatLon>, alt: f32) -> MissionItem {
        let p = p.unwrap_or(LatLon {
            lat_deg: 0.0,
            lon_deg: 0.0,
        });
        MissionItem {
            seq,
            frame,
            command,
            current: seq == 0,
            autocontinue: true,
            params: [0.0; 4],
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            alt_m: alt,
        }
    }

    /// A leg from col 0 to col 9 of [`grid`] at `alt_m` AMSL all along (frame GLOBAL).
    fn level_leg(alt_m: f32) -> CheckReport {
        let g = grid();
        let items = vec![
            item(
                0,
                Frame::GLOBAL,
                Command::NAV_WAYPOINT,
                Some(at(&g, 0)),
                alt_m,
            ),
            item(
                1,
                Frame::GLOBAL,
                Command::NAV_WAYPOINT,
                Some(at(&g, 0)),
                alt_m,
            ),
            item(
                2,
                Frame::GLOBAL,
                Command::NAV_WAYPOINT,
                Some(at(&g, 9)),
                alt_m,
            ),
        ];
        check_items(&g, &items, 30.0).unwrap()
    }

    #[test]
    fn the_clearance_rule_at_its_boundary() {
        // The ridge of `grid` peaks at 500 m: 530 m AMSL is exactly the 30 m asked for.
        let highest = grid().heights().iter().copied().fold(f64::MIN, f64::max);
        assert_eq!(highest, 500.0);
        let at = level_leg(530.0);
        assert!(at.passed(), "{:?}", at.legs);
        let under = level_leg(529.99);
        let low: Vec<_> = under.too_low().map(|l| l.to_seq).collect();
        assert_eq!(low, [2], "{:?}", under.legs);
        assert!(!under.passed());
    }

    #[test]
    fn the_leg_predicates_at_their_boundaries() {
        let mut leg = level_leg(530.0).legs[0].clone();
        leg.min_clearance_m = 30.0;
        assert!(!leg.is_too_low(30.0));
        leg.min_clearance_m = 30.0 - 0.01;
        assert!(leg.is_too_low(30.0));
        leg.max_agl_m = 120.0;
        assert!(!leg.is_too_high(120.0));
        leg.max_agl_m = 120.01;
        assert!(leg.is_too_high(120.0));
    }

    #[test]
    fn a_leg_over_a_ridge_is_too_low_in_the_middle_not_at_the_ends() {
        let g = grid();
        let items = vec![
            item(
                0,
                Frame::GLOBAL,
                Command::NAV_WAYPOINT,
                Some(at(&g, 0)),
                400.0,
            ),
            item(
                1,
                Frame::GLOBAL_RELATIVE_ALT,
                Command::NAV_TAKEOFF,
                None,
                50.0,
            ),
            item(
                2,
                Frame::GLOBAL_RELATIVE_ALT,
                Command::NAV_WAYPOINT,
                Some(at(&g, 9)),
                50.0,
            ),
            item(3, Frame::GLOBAL_RELATIVE_ALT, Command::NAV_LAND, None, 0.0),
        ];
        let r = check_items(&g, &items, 30.0).unwrap();
        assert_eq!(r.legs.len(), 2, "{r:?}"); // the leg and the (zero-length) landing approach
        let leg = &r.legs[0];
        assert_eq!((leg.from_seq, leg.to_seq), (1, 2));
        assert!((leg.min_clearance_m - (-50.0)).abs() < 1e-9, "{leg:?}");
        assert_eq!(leg.worst_cell, Cell::new(0, 5));
        assert_eq!(r.too_low().count(), 1);
        assert!(!r.passed());
        assert_eq!(r.items[2].clearance_m, Some(leg.min_clearance_m));
    }

    #[test]
    fn terrain_frame_is_resolved_at_the_point_and_amsl_as_is() {
        let g = grid();
        let items = vec![
            item(
                0,
                Frame::GLOBAL,
                Command::NAV_WAYPOINT,
                Some(at(&g, 0)),
                400.0,
            ),
            item(
                1,
                Frame::GLOBAL,
                Command::NAV_TAKEOFF,
                Some(at(&g, 0)),
                560.0,
            ),
            item(
                2,
                Frame::GLOBAL_TERRAIN_ALT_INT,
                Command::NAV_WAYPOINT,
                Some(at(&g, 9)),
                160.0,
            ),
        ];
        let r = check_items(&g, &items, 30.0).unwrap();
        assert_eq!(r.items[2].alt_amsl_m, Some(560.0));
        assert!((r.legs[0].min_clearance_m - 60.0).abs() < 1e-9);
        assert!(r.passed());
        // Highest above the ground directly below: over the flat cells, not the ridge.
        assert!(
            (r.legs[0].max_agl_m - 160.0).abs() < 1e-9,
            "{:?}",
            r.legs[0]
        );
        assert_ne!(r.legs[0].max_agl_cell, Cell::new(0, 5));
        assert_eq!(r.too_high(150.0).count(), 1);
        assert_eq!(r.too_high(160.0).count(), 0);
    }

    #[test]
    fn rtl_reports_what_the_return_needs() {
        let g = grid();
        let items = vec![
            item(
                0,
                Frame::GLOBAL,
                Command::NAV_WAYPOINT,
                Some(at(&g, 0)),
                400.0,
            ),
            item(
                1,
                Frame::GLOBAL_RELATIVE_ALT,
                Command::NAV_TAKEOFF,
                None,
                150.0,
            ),
            item(
                2,
                Frame::GLOBAL_RELATIVE_ALT,
                Command::NAV_WAYPOINT,
                Some(at(&g, 9)),
                150.0,
            ),
            item(3, Frame::MISSION, Command::NAV_RETURN_TO_LAUNCH, None, 0.0),
            item(
                4,
                Frame::GLOBAL_RELATIVE_ALT,
                Command::NAV_WAYPOINT,
                Some(at(&g, 3)),
                150.0,
            ),
        ];
        let r = check_items(&g, &items, 30.0).unwrap();
        let rtl = r.rtl.as_ref().unwrap();
        assert_eq!(rtl.needed_amsl_m, 530.0);
        assert_eq!(rtl.needed_above_home_m, 130.0);
        assert_eq!(r.legs.len(), 1);
        assert!(
            r.notes.iter().any(|n| n.contains("never reached")),
            "{:?}",
            r.notes
        );
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let g = grid();
        let home = item(
            0,
            Frame::GLOBAL,
            Command::NAV_WAYPOINT,
            Some(at(&g, 0)),
            400.0,
        );
        let far = LatLon {
            lat_deg: 10.0,
            lon_deg: 10.0,
        };
        let off = vec![
            home.clone(),
            item(1, Frame::GLOBAL, Command::NAV_WAYPOINT, Some(far), 10.0),
        ];
        assert!(matches!(
            check_items(&g, &off, 30.0),
            Err(CheckError::OffTerrain { seq: 1, .. })
        ));
        let local = vec![
            home.clone(),
            item(1, Frame(1), Command::NAV_WAYPOINT, Some(at(&g, 2)), 10.0),
        ];
        assert!(matches!(
            check_items(&g, &local, 30.0),
            Err(CheckError::UnsupportedFrame { seq: 1, frame: 1 })
        ));
        let mut nan = item(
            1,
            Frame::GLOBAL,
            Command::NAV_WAYPOINT,
            Some(at(&g, 2)),
            10.0,
        );
        nan.lat_deg = f64::NAN;
        assert!(matches!(
            check_items(&g, &[home.clone(), nan], 30.0),
            Err(CheckError::Item(_))
        ));
        // What upload refuses, check refuses: a DO_CHANGE_SPEED with a NaN latitude, longitude 400
        // or frame 99.
        for (frame, lat, lon) in [(2, f64::NAN, 0.0), (2, 0.0, 400.0), (99, 0.0, 0.0)] {
            let mut speed = item(1, Frame(frame), Command::DO_CHANGE_SPEED, None, 0.0);
            speed.lat_deg = lat;
            speed.lon_deg = lon;
            let e = check_items(&g, &[home.clone(), speed], 30.0).unwrap_err();
            assert!(
                matches!(e, CheckError::Item(_)) && e.to_string().starts_with("seq 1: "),
                "{e}"
            );
        }
        assert_eq!(check_items(&g, &[], 30.0), Err(CheckError::Empty));
        let no_home = vec![
            item(0, Frame::GLOBAL, Command::NAV_WAYPOINT, None, 0.0),
            item(
                1,
                Frame::GLOBAL_RELATIVE_ALT,
                Command::NAV_WAYPOINT,
                Some(at(&g, 2)),
                10.0,
            ),
        ];
        assert_eq!(
            check_items(&g, &no_home, 30.0),
            Err(CheckError::NoHome { seq: 1 })
        );
        assert_eq!(
            check_items(&Grid::flat(2, 2), &[home], 30.0),
            Err(CheckError::NoGeoreference)
        );
    }
}
