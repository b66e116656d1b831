//! Before a mission goes up: what the connected autopilot would refuse, store but not use, or fly
//! other than planned, by its own parameters read over the link. The one home of these checks
//! for `antplan upload` and the daemon's vehicle task; the rules themselves are pure and live in
//! the mission layer:
//!
//! * for a PX4, every rule of [`crate::mission::px4`] (items it refuses, legs steeper than
//!   `MPC_XY_CRUISE`, `MPC_Z_V_AUTO_UP`, `MPC_Z_V_AUTO_DN` allow, its fence rules with
//!   `NAV_ACC_RAD`, waypoints it would miss with `NAV_ACC_RAD` and `NAV_MC_ALT_RAD`): refused,
//!   with every rule broken;
//! * for ArduPilot, the legs' slopes against `WPNAV_SPEED`, `WPNAV_SPEED_UP`, `WPNAV_SPEED_DN`
//!   ([`crate::mission::slope`]): it slows down along such a leg (a warning).
//!
//! A parameter the vehicle does not answer leaves its check undone, with a warning: the mission
//! then goes as it is.

use crate::mission::acceptance::Px4Acceptance;
use crate::mission::fence::FencePlan;
use crate::mission::px4::{self, Px4Params, Px4Refusal};
use crate::mission::slope::{steep_item_legs, SlopeLimits};
use crate::mission::MissionItem;

use super::machine::TransferConfig;
use super::ops;
use super::{Link, Vehicle};

/// A refused upload: nothing was sent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("refused for {vehicle}: {}; nothing was uploaded", join(.reasons))]
pub struct Refused {
    /// The vehicle, described.
    pub(crate) vehicle: String,
    /// Why, every rule it breaks (at least one).
    reasons: Vec<Px4Refusal>,
}

fn join<T: std::fmt::Display>(xs: &[T]) -> String {
    xs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Runs every check that applies to `vehicle` for `items` (seq 0 = home) and, when given, the
/// mission's `fence`. Returns the warnings (checks left undone, legs ArduPilot flies slower than
/// planned), or the refusal with every PX4 rule the mission breaks ([`px4::refusals`]).
pub async fn check(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    fence: Option<&FencePlan>,
    transfer: TransferConfig,
) -> Result<Vec<String>, Refused> {
    let mut warnings = Vec::new();
    let speeds = speeds(link, vehicle, transfer, &mut warnings).await;
    if !vehicle.is_px4() {
        if let Some(limits) = speeds {
            ardupilot_slopes(vehicle, items, limits, &mut warnings);
        }
        return Ok(warnings);
    }
    let names = ["NAV_ACC_RAD", "NAV_MC_ALT_RAD"];
    let read = ops::read_params(link, vehicle, &names, transfer).await;
    let acceptance = match read.as_deref() {
        Ok([acc, alt]) => Some(Px4Acceptance {
            nav_acc_rad_m: acc.bytewise_value(),
            nav_mc_alt_rad_m: alt.bytewise_value(),
        }),
        _ => {
            warnings.push(format!(
                "{} could not be read from {}: PX4's fence margin taken as 2 × {} m, and whether it \
                 reaches the waypoints was not checked",
                names.join(", "),
                vehicle.describe(),
                px4::defaults::NAV_ACC_RAD_M
            ));
            None
        }
    };
    let params = Px4Params { speeds, acceptance };
    let reasons = px4::refusals(items, fence, &params);
    if reasons.is_empty() {
        Ok(warnings)
    } else {
        Err(Refused {
            vehicle: vehicle.describe(),
            reasons,
        })
    }
}

/// The vehicle's cruise, climb and descent speed parameters, and the factor that makes each m/s:
/// PX4's in m/s, ArduPilot's in cm/s.
fn speed_params(vehicle: &Vehicle) -> Option<([&'static str; 3], f64)> {
    if vehicle.is_px4() {
        Some((["MPC_XY_CRUISE", "MPC_Z_V_AUTO_UP", "MPC_Z_V_AUTO_DN"], 1.0))
    } else if vehicle.is_ardupilot() {
        Some((["WPNAV_SPEED", "WPNAV_SPEED_UP", "WPNAV_SPEED_DN"], 0.01))
    } else {
        None
    }
}

/// The vehicle's cruise, climb and descent speeds, m/s; `None` (with a warning) where they cannot
/// be read or are not all positive: the legs' slopes then go unchecked.
async fn speeds(
    link: &mut Link,
    vehicle: &Vehicle,
    transfer: TransferConfig,
    warnings: &mut Vec<String>,
) -> Option<SlopeLimits> {
    let (names, per_m_s) = speed_params(vehicle)?;
    let read = ops::read_params(link, vehicle, &names, transfer).await;
    let speeds: Vec<f64> = match read.as_deref() {
        Ok(got) if got.len() == 3 => got.iter().map(|p| p.bytewise_value() * per_m_s).collect(),
        _ => {
            warnings.push(format!(
                "{} could not be read from {}: the legs' slopes were not checked against the vehicle's speeds",
                names.join(", "),
                vehicle.describe()
            ));
            return None;
        }
    };
    let limits = SlopeLimits {
        horizontal_m_s: speeds[0],
        climb_m_s: speeds[1],
        descent_m_s: speeds[2],
    };
    if !(limits.horizontal_m_s > 0.0 && limits.climb_m_s > 0.0 && limits.descent_m_s > 0.0) {
        warnings.push(format!(
            "{} reports {} = {speeds:?}: the legs' slopes were not checked",
            vehicle.describe(),
            names.join(", ")
        ));
        return None;
    }
    Some(limits)
}

/// The legs steeper than an ArduPilot climbs or descends at the mission's cruise speed (its
/// DO_CHANGE_SPEED, else the vehicle's cruise): a warning, as it slows down along them.
fn ardupilot_slopes(
    vehicle: &Vehicle,
    items: &[MissionItem],
    limits: SlopeLimits,
    warnings: &mut Vec<String>,
) {
    let legs = steep_item_legs(items, limits);
    if legs.is_empty() {
        return;
    }
    warnings.push(format!(
        "{} leg(s) steeper than {} flies (WPNAV_SPEED {}, WPNAV_SPEED_UP {}, WPNAV_SPEED_DN {} m/s): \
         {}; it slows down along them, so the flight takes longer than planned",
        legs.len(),
        vehicle.describe(),
        limits.horizontal_m_s,
        limits.climb_m_s,
        limits.descent_m_s,
        join(&legs)
    ));
}
