//! Before a mission goes up: what the connected autopilot would refuse, store but not use, or fly
//! other than planned, by its own parameters read over the link. The one home of these checks
//! for `antplan upload` and the daemon's vehicle task; the rules themselves are pure and live in
//! the mission layer:
//!
//! * the legs' slopes against the vehicle's cruise, climb and descent speeds
//!   ([`crate::mission::slope`]; PX4 `MPC_XY_CRUISE`, `MPC_Z_V_AUTO_UP`, `MPC_Z_V_AUTO_DN`,
//!   ArduPilot `WPNAV_SPEED`, `WPNAV_SPEED_UP`, `WPNAV_SPEED_DN`): a PX4 misses such a waypoint and
//!   flies on (refused); ArduPilot slows down along the leg (a warning);
//! * a PX4's fence rules ([`crate::mission::fence::px4`], with its `NAV_ACC_RAD`): refused;
//! * the waypoints a PX4 would miss at their acceptance radius
//!   ([`crate::mission::acceptance`], with its `NAV_ACC_RAD` and `NAV_MC_ALT_RAD`): refused.
//!
//! A parameter the vehicle does not answer leaves its check undone, with a warning: the mission
//! then goes as it is.

use crate::mission::acceptance::{px4_would_miss, MissedWaypoints, Px4Acceptance};
use crate::mission::fence::px4::{self as px4_fence, Px4FenceRefusal};
use crate::mission::fence::FencePlan;
use crate::mission::slope::{steep_item_legs, SlopeLimits, SteepLeg};
use crate::mission::MissionItem;

use super::machine::TransferConfig;
use super::ops;
use super::{Link, Vehicle};

/// Why a mission does not go up to this vehicle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Reason {
    /// Legs steeper than a PX4 flies at its cruise speed.
    #[error(
        "{} leg(s) steeper than it flies ({speeds}): {}; PX4 would reach such a waypoint outside \
         its NAV_MC_ALT_RAD and fly on past it (plan the mission with these speeds in its `speeds:`)",
        .legs.len(),
        join(.legs)
    )]
    Steep {
        /// The vehicle's speeds, as read (`MPC_XY_CRUISE 5, ...`).
        speeds: String,
        /// The legs.
        legs: Vec<SteepLeg>,
    },
    /// A fence or rally list a PX4 would refuse or store but not use.
    #[error("{}", join(.0))]
    Fence(Vec<Px4FenceRefusal>),
    /// Waypoints a PX4 would miss at their acceptance radius.
    #[error("{0}")]
    Missed(MissedWaypoints),
}

/// A refused upload: nothing was sent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("refused for {vehicle}: {reason}; nothing was uploaded")]
pub struct Refused {
    /// The vehicle, described.
    pub vehicle: String,
    /// Why.
    pub reason: Reason,
}

fn join<T: std::fmt::Display>(xs: &[T]) -> String {
    xs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Runs every check that applies to `vehicle` for `items` (seq 0 = home) and, when given, the
/// mission's `fence`. Returns the warnings (checks left undone, legs ArduPilot flies slower than
/// planned), or the first refusal.
pub async fn check(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    fence: Option<&FencePlan>,
    transfer: TransferConfig,
) -> Result<Vec<String>, Refused> {
    let mut warnings = Vec::new();
    let refused = |reason| Refused {
        vehicle: vehicle.describe(),
        reason,
    };
    if let Some(reason) = slopes(link, vehicle, items, transfer, &mut warnings).await {
        return Err(refused(reason));
    }
    if !vehicle.is_px4() {
        return Ok(warnings);
    }
    let names = ["NAV_ACC_RAD", "NAV_MC_ALT_RAD"];
    let read = ops::read_params(link, vehicle, &names, transfer).await;
    let (nav_acc_rad_m, nav_mc_alt_rad_m) = match read.as_deref() {
        Ok([acc, alt]) => (Some(acc.bytewise_value()), Some(alt.bytewise_value())),
        _ => {
            warnings.push(format!(
                "{} could not be read from {}: PX4's fence margin taken as 2 × {} m, and whether it \
                 reaches the waypoints was not checked",
                names.join(", "),
                vehicle.describe(),
                px4_fence::DEFAULT_NAV_ACC_RAD_M
            ));
            (None, None)
        }
    };
    if let Some(plan) = fence {
        let home = crate::mission::import::home_of(items);
        let acc = nav_acc_rad_m.unwrap_or(px4_fence::DEFAULT_NAV_ACC_RAD_M);
        let fence_refusals = px4_fence::refusals(plan, home, &px4_fence::path_legs(items), acc);
        if !fence_refusals.is_empty() {
            return Err(refused(Reason::Fence(fence_refusals)));
        }
    }
    if let (Some(nav_acc_rad_m), Some(nav_mc_alt_rad_m)) = (nav_acc_rad_m, nav_mc_alt_rad_m) {
        let px4 = Px4Acceptance {
            nav_acc_rad_m,
            nav_mc_alt_rad_m,
        };
        if let Some(missed) = px4_would_miss(items, px4) {
            return Err(refused(Reason::Missed(missed)));
        }
    }
    Ok(warnings)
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

/// The legs steeper than the vehicle climbs or descends at the mission's cruise speed (its
/// DO_CHANGE_SPEED, else the vehicle's cruise): a refusal for a PX4, a warning for ArduPilot.
async fn slopes(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    transfer: TransferConfig,
    warnings: &mut Vec<String>,
) -> Option<Reason> {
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
    let legs = steep_item_legs(items, limits);
    if legs.is_empty() {
        return None;
    }
    let speeds = format!(
        "{} {}, {} {}, {} {} m/s",
        names[0], limits.horizontal_m_s, names[1], limits.climb_m_s, names[2], limits.descent_m_s
    );
    if vehicle.is_px4() {
        return Some(Reason::Steep { speeds, legs });
    }
    warnings.push(format!(
        "{} leg(s) steeper than {} flies ({speeds}): {}; it slows down along them, so the flight \
         takes longer than planned",
        legs.len(),
        vehicle.describe(),
        join(&legs)
    ));
    None
}
