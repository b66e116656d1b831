//! Fence breaches of the flying sim, as ArduCopter detects and answers them (`AC_Fence::check`,
//! `Copter::fence_check`): with FENCE_ENABLE 1, the vehicle breaches when it climbs above
//! FENCE_ALT_MAX over home (FENCE_TYPE bit 1), leaves the FENCE_RADIUS circle around home (bit 2),
//! or (bit 4) leaves an inclusion polygon or circle of the stored fence, or enters an exclusion
//! one. A new breach sends STATUSTEXT "Fence Breached" (severity NOTICE, as ArduCopter) and, by
//! FENCE_ACTION, makes the vehicle return (1, and 3–5, which the sim flies as RTL), land (2), or
//! only report (0). FENCE_STATUS goes out once a second while the fence is enabled.
//! FENCE_MARGIN is not part of the breach test (ArduPilot uses it for avoidance and recovery).
//!
//! Positions are compared on a flat-earth approximation around each point: good to a few
//! centimetres over a fence a few kilometres across.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    FenceBreach, FenceMitigate, MavMessage, MavSeverity, FENCE_STATUS_DATA, STATUSTEXT_DATA,
};

use super::fly::Position;
use super::params::ParamServer;
use super::vehicle::Ctx;
use crate::mission::MissionItem;

const M_PER_DEG: f64 = 111_320.0;
const STATUS_PERIOD: Duration = Duration::from_secs(1);

/// What the vehicle does about a new breach.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FenceAction {
    /// Return to launch (ArduCopter mode 6).
    Rtl,
    /// Land where it is (mode 9).
    Land,
}

/// The fence parameters the breach test reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FenceParams {
    /// FENCE_ENABLE ≠ 0.
    enabled: bool,
    /// FENCE_TYPE bits.
    kinds: u8,
    /// FENCE_ALT_MAX, metres above home.
    alt_max_m: f64,
    /// FENCE_RADIUS, metres.
    pub(crate) radius_m: f64,
    /// FENCE_ACTION.
    action: u8,
}

impl FenceParams {
    /// Reads them from the table (ArduCopter defaults where one is missing).
    pub(crate) fn from_table(p: &ParamServer) -> FenceParams {
        let get = |name: &str, default: f32| f64::from(p.get(name).unwrap_or(default));
        FenceParams {
            enabled: get("FENCE_ENABLE", 0.0) != 0.0,
            kinds: get("FENCE_TYPE", 7.0) as u8,
            alt_max_m: get("FENCE_ALT_MAX", 100.0),
            radius_m: get("FENCE_RADIUS", 300.0),
            action: get("FENCE_ACTION", 1.0) as u8,
        }
    }
}

/// (north, east) metres of `p` from (`lat0`, `lon0`).
fn local(lat0: f64, lon0: f64, lat: f64, lon: f64) -> (f64, f64) {
    (
        (lat - lat0) * M_PER_DEG,
        (lon - lon0) * M_PER_DEG * lat0.to_radians().cos(),
    )
}

/// Whether (`lat`, `lon`) is inside the polygon `vertices` (even-odd rule).
fn inside_polygon(vertices: &[MissionItem], lat: f64, lon: f64) -> bool {
    let pts: Vec<(f64, f64)> = vertices
        .iter()
        .map(|v| local(lat, lon, v.lat_deg, v.lon_deg))
        .collect();
    let mut inside = false;
    let n = pts.len();
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + n - 1) % n]);
        if (a.1 > 0.0) != (b.1 > 0.0) {
            let north_at_crossing = a.0 + (0.0 - a.1) * (b.0 - a.0) / (b.1 - a.1);
            if north_at_crossing > 0.0 {
                inside = !inside;
            }
        }
    }
    inside
}

fn distance_m(lat0: f64, lon0: f64, lat: f64, lon: f64) -> f64 {
    let (n, e) = local(lat0, lon0, lat, lon);
    n.hypot(e)
}

/// The breach at `at` (AMSL) for a vehicle whose home is `home`, or `None`. Altitude first, as
/// ArduPilot reports it.
fn breach(
    params: &FenceParams,
    fence: &[MissionItem],
    at: Position,
    home: Position,
) -> Option<FenceBreach> {
    if !params.enabled {
        return None;
    }
    if params.kinds & 1 != 0 && at.alt_m - home.alt_m > params.alt_max_m {
        return Some(FenceBreach::FENCE_BREACH_MAXALT);
    }
    if params.kinds & 2 != 0
        && distance_m(home.lat_deg, home.lon_deg, at.lat_deg, at.lon_deg) > params.radius_m
    {
        return Some(FenceBreach::FENCE_BREACH_BOUNDARY);
    }
    if params.kinds & 4 == 0 {
        return None;
    }
    let mut i = 0;
    // Bounded by the fence's length: every step consumes at least one item.
    while i < fence.len() {
        let item = &fence[i];
        let (lat, lon) = (at.lat_deg, at.lon_deg);
        match item.command.0 {
            5001 | 5002 => {
                let n = (item.params[0].max(1.0) as usize).min(fence.len() - i);
                let inside = inside_polygon(&fence[i..i + n], lat, lon);
                if inside == (item.command.0 == 5002) {
                    return Some(FenceBreach::FENCE_BREACH_BOUNDARY);
                }
                i += n;
            }
            5003 | 5004 => {
                let inside =
                    distance_m(item.lat_deg, item.lon_deg, lat, lon) <= f64::from(item.params[0]);
                if inside == (item.command.0 == 5004) {
                    return Some(FenceBreach::FENCE_BREACH_BOUNDARY);
                }
                i += 1;
            }
            _ => i += 1,
        }
    }
    None
}

/// Watches the flight for breaches and reports them (see the module documentation).
#[derive(Debug, Default)]
pub(crate) struct FenceMonitor {
    current: Option<FenceBreach>,
    last: Option<FenceBreach>,
    count: u16,
    breach_time_ms: u32,
    next_status: Option<Instant>,
}

impl FenceMonitor {
    /// Breaches so far.
    pub(crate) fn count(&self) -> u16 {
        self.count
    }

    /// Looks at the vehicle at `at` (flying when `airborne`); returns the action for a new
    /// breach. `boot` is when the vehicle started (for FENCE_STATUS's breach time).
    pub(crate) fn check(
        &mut self,
        ctx: &mut Ctx<'_>,
        params: &FenceParams,
        at: Position,
        home: Position,
        airborne: bool,
        boot: Instant,
    ) -> Option<FenceAction> {
        let now_ms =
            u32::try_from(ctx.now.saturating_duration_since(boot).as_millis()).unwrap_or(u32::MAX);
        let found = if airborne {
            breach(params, ctx.store.list(super::List::Fence), at, home)
        } else {
            None
        };
        let new = found.is_some() && self.current.is_none();
        self.current = found;
        let mut action = None;
        if let Some(kind) = found.filter(|_| new) {
            self.count = self.count.saturating_add(1);
            self.breach_time_ms = now_ms;
            self.last = Some(kind);
            tracing::info!(?kind, "sim: fence breached");
            ctx.send(MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity: MavSeverity::MAV_SEVERITY_NOTICE,
                text: "Fence Breached".into(),
                ..Default::default()
            }));
            action = match params.action {
                0 => None,
                2 => Some(FenceAction::Land),
                _ => Some(FenceAction::Rtl),
            };
            self.next_status = Some(ctx.now);
        }
        if params.enabled && self.next_status.is_none_or(|t| ctx.now >= t) {
            self.next_status = Some(ctx.now + STATUS_PERIOD);
            ctx.send(MavMessage::FENCE_STATUS(FENCE_STATUS_DATA {
                breach_time: self.breach_time_ms,
                breach_count: self.count,
                breach_status: u8::from(self.current.is_some()),
                breach_type: self.last.unwrap_or(FenceBreach::FENCE_BREACH_NONE),
                breach_mitigation: FenceMitigate::FENCE_MITIGATE_NONE,
            }));
        }
        action
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::testutil::fence;

    fn at(lat_deg: f64, lon_deg: f64, alt_m: f64) -> Position {
        Position {
            lat_deg,
            lon_deg,
            alt_m,
        }
    }

    fn enabled(kinds: u8) -> FenceParams {
        FenceParams {
            enabled: true,
            kinds,
            alt_max_m: 100.0,
            radius_m: 300.0,
            action: 1,
        }
    }

    #[test]
    fn each_kind_of_fence_is_breached_where_it_should_be() {
        let f = fence();
        let home = at(46.5, 8.25, 500.0);
        let p = enabled(4);
        // Inside the inclusion polygon, outside the exclusion zones: fine.
        assert_eq!(breach(&p, &f, at(46.505, 8.245, 550.0), home), None);
        // Outside the inclusion polygon (0.01° around home).
        assert_eq!(
            breach(&p, &f, at(46.512, 8.25, 550.0), home),
            Some(FenceBreach::FENCE_BREACH_BOUNDARY)
        );
        // Inside the exclusion triangle (0.001..0.003 north-east of home).
        assert_eq!(
            breach(&p, &f, at(46.5018, 8.252, 550.0), home),
            Some(FenceBreach::FENCE_BREACH_BOUNDARY)
        );
        // Inside the 30 m exclusion circle, then just outside it.
        assert!(breach(&p, &f, at(46.496, 8.246, 550.0), home).is_some());
        assert_eq!(breach(&p, &f, at(46.4963, 8.2465, 550.0), home), None);
        // The ceiling needs bit 1; the home circle bit 2; nothing without FENCE_ENABLE.
        assert_eq!(breach(&p, &f, at(46.5, 8.25, 650.0), home), None);
        assert_eq!(
            breach(&enabled(1), &f, at(46.5, 8.25, 650.0), home),
            Some(FenceBreach::FENCE_BREACH_MAXALT)
        );
        assert_eq!(
            breach(&enabled(2), &f, at(46.505, 8.25, 550.0), home),
            Some(FenceBreach::FENCE_BREACH_BOUNDARY)
        );
        let off = FenceParams {
            enabled: false,
            ..enabled(7)
        };
        assert_eq!(breach(&off, &f, at(46.6, 8.25, 9000.0), home), None);
    }
}
