//! Why a planned path could not become a mission.

use crate::mission::band::BandConflict;
use crate::mission::check::CheckError;
use crate::terrain::Cell;

/// Errors of [`crate::mission::build`]. Legs are numbered from 1 (leg 1 leaves the take-off point);
/// `seq` numbers are those of the mission items (seq 0 is home).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// Waypoints need latitude and longitude.
    #[error("the terrain has no georeference: mission items need latitude and longitude (give the terrain an origin, a UTM or a degree georeference)")]
    NoGeoreference,
    /// Fewer than two distinct cells.
    #[error(
        "the path has {distinct} distinct cell(s): a mission needs a start and a goal that differ"
    )]
    PathTooShort {
        /// Distinct consecutive cells in the path.
        distinct: usize,
    },
    /// A path cell that is not on the grid.
    #[error("path cell {index} {cell} is outside the {rows}×{cols} grid")]
    CellOffGrid {
        /// Position in the path, 0-based.
        index: usize,
        /// The cell.
        cell: Cell,
        /// Grid rows.
        rows: usize,
        /// Grid columns.
        cols: usize,
    },
    /// A leg that passes within half a cell of an obstacle (the path the planner gave is not legal).
    #[error("leg {leg} (seq {from_seq} → seq {to_seq}, {from} → {to}) passes within half a cell of obstacle cell {obstacle}")]
    LegCrossesObstacle {
        /// Leg number, from 1.
        leg: usize,
        /// Item the leg leaves.
        from_seq: u16,
        /// Item the leg reaches.
        to_seq: u16,
        /// Cell the leg leaves.
        from: Cell,
        /// Cell the leg reaches.
        to: Cell,
        /// The obstacle cell.
        obstacle: Cell,
    },
    /// A leg whose half-cell corridor reaches beyond the terrain.
    #[error("leg {leg} (seq {from_seq} → seq {to_seq}) comes within half a cell of the terrain's edge, where the terrain is unknown")]
    LegLeavesGrid {
        /// Leg number, from 1.
        leg: usize,
        /// Item the leg leaves.
        from_seq: u16,
        /// Item the leg reaches.
        to_seq: u16,
    },
    /// The terrain under a leg needs more altitude than the ceiling allows.
    #[error("leg {leg} (seq {from_seq} → seq {to_seq}) cannot clear the terrain under max_altitude_m {ceiling_m:.1} m: it needs {needed_m:.1} m AMSL (terrain {terrain_m:.1} m + clearance)")]
    AboveCeiling {
        /// Leg number, from 1.
        leg: usize,
        /// Item the leg leaves.
        from_seq: u16,
        /// Item the leg reaches.
        to_seq: u16,
        /// Altitude the leg needs somewhere, metres AMSL.
        needed_m: f64,
        /// Highest terrain under the leg, metres AMSL.
        terrain_m: f64,
        /// The ceiling, metres AMSL.
        ceiling_m: f64,
    },
    /// No altitude is both `clearance_m` above the highest terrain within half a cell and at most
    /// `max_agl_m` above the ground directly below (a cliff taller than the band).
    #[error(
        "leg {leg} ({from} → {to}) cannot stay in the band: {:.1} m AMSL is needed to clear cell {} (terrain {:.1} m + clearance) but max_agl_m {max_agl_m:.1} m above cell {} (terrain {:.1} m) allows at most {:.1} m AMSL",
        .conflict.floor_m, .conflict.high_cell, .conflict.high_terrain_m, .conflict.low_cell,
        .conflict.low_terrain_m, .conflict.top_m
    )]
    OutOfBand {
        /// Leg number of the planned path, from 1.
        leg: usize,
        /// The cell the leg leaves.
        from: Cell,
        /// The cell the leg reaches.
        to: Cell,
        /// The ground that sets the floor and the top where they cross.
        conflict: BandConflict,
        /// The mission's `max_agl_m`, metres.
        max_agl_m: f64,
    },
    /// The flight takes longer than the mission's `max_flight_time_s`.
    #[error("the flight takes {time_s:.0} s ({horizontal_m:.0} m, climb {climb_m:.0} m, descent {descent_m:.0} m at {horizontal_m_s} m/s, climb {climb_m_s} m/s, descent {descent_m_s} m/s), more than max_flight_time_s {max_s:.0} s")]
    TooLong {
        /// The flight time, seconds.
        time_s: f64,
        /// The limit, seconds.
        max_s: f64,
        /// Horizontal distance, metres.
        horizontal_m: f64,
        /// Total climb, metres.
        climb_m: f64,
        /// Total descent, metres.
        descent_m: f64,
        /// Horizontal speed assumed, m/s.
        horizontal_m_s: f64,
        /// Climb speed assumed, m/s.
        climb_m_s: f64,
        /// Descent speed assumed, m/s.
        descent_m_s: f64,
    },
    /// More items than MAVLink's 16-bit sequence numbers can count.
    #[error("the mission would have {count} items, more than MAVLink's 65535")]
    TooManyItems {
        /// Items that would be needed.
        count: usize,
    },
    /// The items failed the independent clearance check (a bug: please report it).
    #[error("internal error: the built mission fails its own clearance check on leg {leg} (seq {from_seq} → seq {to_seq}): {clearance_m:.3} m")]
    SelfCheck {
        /// Leg number, from 1.
        leg: usize,
        /// Item the leg leaves.
        from_seq: u16,
        /// Item the leg reaches.
        to_seq: u16,
        /// The clearance found, metres.
        clearance_m: f64,
    },
    /// The items failed the independent height-band check (a bug: please report it).
    #[error("internal error: the built mission fails its own max_agl_m check on leg {leg} (seq {from_seq} → seq {to_seq}): {agl_m:.3} m above the ground")]
    SelfCheckAgl {
        /// Leg number, from 1.
        leg: usize,
        /// Item the leg leaves.
        from_seq: u16,
        /// Item the leg reaches.
        to_seq: u16,
        /// The height above ground found, metres.
        agl_m: f64,
    },
    /// Keeping every leg within the vehicle's climb and descent at its cruise speed needs a
    /// waypoint above the ceiling (`max_altitude_m`, or `max_agl_m` above its ground): the build
    /// keeps the tops and reports this, with the steeper legs, as a warning.
    #[error("seq {seq}: keeping every leg within the vehicle's climb {climb_m_s} m/s and descent {descent_m_s} m/s at {horizontal_m_s} m/s needs {needed_m:.1} m AMSL, above the {what} {top_m:.1} m")]
    SlopeAboveTop {
        /// The waypoint's item.
        seq: u16,
        /// The altitude the slope rule needs there, metres AMSL.
        needed_m: f64,
        /// The highest it may fly there, metres AMSL.
        top_m: f64,
        /// Which limit that is (`max_altitude_m` or `max_agl_m`).
        what: &'static str,
        /// The horizontal speed, m/s.
        horizontal_m_s: f64,
        /// The climb speed, m/s.
        climb_m_s: f64,
        /// The descent speed, m/s.
        descent_m_s: f64,
    },
    /// Keeping every leg within the vehicle's climb and descent took leg `leg` above `max_agl_m`
    /// between its waypoints: a warning, as [`MissionError::SlopeAboveTop`].
    #[error("leg {leg} (seq {from_seq} → seq {to_seq}): keeping every leg within the vehicle's climb {climb_m_s} m/s and descent {descent_m_s} m/s at {horizontal_m_s} m/s takes it {agl_m:.1} m above the ground, above max_agl_m")]
    SlopeAboveBand {
        /// Leg number, from 1.
        leg: usize,
        /// Item the leg leaves.
        from_seq: u16,
        /// Item the leg reaches.
        to_seq: u16,
        /// The height above ground it would fly, metres.
        agl_m: f64,
        /// The horizontal speed, m/s.
        horizontal_m_s: f64,
        /// The climb speed, m/s.
        climb_m_s: f64,
        /// The descent speed, m/s.
        descent_m_s: f64,
    },
    /// A leg of the built items is steeper than the slope rule allows (a bug: please report it).
    #[error("internal error: the built mission fails its own slope check: {0}")]
    SelfCheckSlope(crate::mission::slope::SteepLeg),
    /// The independent clearance check could not run on the built items (a bug: please report it).
    #[error("internal error: checking the built mission failed: {0}")]
    Check(CheckError),
}

// By hand rather than `#[from]`: the message already holds the check's, so it is not also a
// `source()` (a printed chain would say it twice).
impl From<CheckError> for MissionError {
    fn from(e: CheckError) -> Self {
        MissionError::Check(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_check_error_is_said_once() {
        let e = MissionError::from(CheckError::Empty);
        assert!(std::error::Error::source(&e).is_none());
        assert_eq!(
            e.to_string(),
            "internal error: checking the built mission failed: the mission has no items"
        );
    }
}
