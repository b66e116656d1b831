//! Errors of the planning layer.

use crate::planner::budget::Stopped;
use crate::planner::ParamError;
use crate::terrain::Cell;

/// Why a plan could not be made. Every variant but [`PlanError::Stopped`] is checked before any
/// ant walks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Start or goal off the grid.
    #[error("{what} {cell} is outside the {rows}×{cols} grid")]
    Outside {
        /// `start` or `goal`.
        what: &'static str,
        /// The cell asked for.
        cell: Cell,
        /// Grid rows.
        rows: usize,
        /// Grid columns.
        cols: usize,
    },
    /// Start or goal on an obstacle.
    #[error("{what} {cell} is on an obstacle")]
    OnObstacle {
        /// `start` or `goal`.
        what: &'static str,
        /// The cell asked for.
        cell: Cell,
    },
    /// Obstacles separate the goal from the start under the move rules.
    #[error("the goal {goal} cannot be reached from the start {start}: obstacles (or corners they forbid cutting) wall it off")]
    Unreachable {
        /// The start cell.
        start: Cell,
        /// The goal cell.
        goal: Cell,
    },
    /// A planner parameter out of range.
    #[error("planner.{0}")]
    Params(#[from] ParamError),
    /// The planner's [`crate::planner::Budget`] ran out (time limit) or was cancelled.
    #[error("{0}")]
    Stopped(#[from] Stopped),
}
