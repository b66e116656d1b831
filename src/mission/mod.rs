//! Missions: the mission file schema and the mission items built from a planned path.

mod config;
mod item;

pub use config::{
    AltitudeConfig, AltitudeMode, CellRef, Finish, MissionConfigError, MissionFile, NoFlyZone, Place,
    Smoothing,
};
pub use item::{Command, Frame, MissionItem};
