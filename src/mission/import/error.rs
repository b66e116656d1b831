//! Errors of the mission file parsers.

/// A mission file that cannot be read. Each says where: the line of a WPL file, the item and key of a
/// `.plan`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// Something wrong on a line of a QGC WPL file (lines count from 1, the header being line 1).
    #[error("line {line}: {reason}")]
    Wpl {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// Not JSON at all; the message carries line and column.
    #[error("not valid JSON: {0}")]
    Json(String),
    /// A `.plan` key that is missing or wrong, e.g. `mission.items[3].params`.
    #[error("{key}: {reason}")]
    Plan {
        /// Where in the document, e.g. `mission.items[3].params`.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// A file without a single item.
    #[error("the file holds no mission items")]
    Empty,
    /// Neither a WPL nor a `.plan` file.
    #[error("cannot tell the file's format: expected a QGC WPL 110 `.waypoints` or a QGroundControl `.plan` file")]
    UnknownFormat,
}
