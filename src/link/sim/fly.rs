//! The simulated vehicle flies: on MAV_CMD_MISSION_START (or once armed and in AUTO) it follows the
//! stored mission at the mission's cruise speed and reports GLOBAL_POSITION_INT, MISSION_CURRENT and
//! MISSION_ITEM_REACHED, then lands (NAV_LAND) or returns home (NAV_RETURN_TO_LAUNCH). In flight it
//! takes ArduCopter's modes (GUIDED, BRAKE, LOITER, RTL, LAND, back to AUTO) and reacts to mission
//! writes and current-item sets as ArduCopter 4.7 does (see [`Flyer`]).
//!
//! Two layers: [`FlightModel`] is the kinematics (pure: items in, `tick(dt)` → [`FlightEvent`]s),
//! [`Flyer`] is the sim [`Component`] that feeds it commands and wall-clock time and turns its
//! events into MAVLink messages.
//!
//! The model is a point mass flying straight legs at constant speed (horizontal and vertical
//! alike), with a flat-earth approximation around each leg: good enough to exercise a ground
//! station, not a flight dynamics model. Terrain-relative altitudes are flown as relative to home
//! (the sim has no terrain).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    EkfStatusFlags, GpsFixType, MavCmd, MavFrame, MavMessage, MavResult, MavSeverity, MissionState,
    PositionTargetTypemask, EKF_STATUS_REPORT_DATA, GLOBAL_POSITION_INT_DATA, GPS_RAW_INT_DATA,
    MISSION_CURRENT_DATA, MISSION_ITEM_REACHED_DATA, SET_POSITION_TARGET_GLOBAL_INT_DATA,
    STATUSTEXT_DATA,
};
use mavlink::MavHeader;

use super::vehicle::{Component, Ctx};
use crate::mission::{Command, Frame, MissionItem};

/// Metres per degree of latitude (spherical approximation, adequate over one leg).
const M_PER_DEG: f64 = 111_320.0;
/// ArduCopter's custom mode number of RTL.
pub(crate) const COPTER_RTL: u32 = 6;
/// ArduCopter's custom mode number of LAND.
const COPTER_LAND: u32 = 9;

/// Settings of the flying sim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlyConfig {
    /// Simulated seconds per wall-clock second (1 = real time).
    pub speedup: f64,
    /// Speed until a DO_CHANGE_SPEED sets one, m/s.
    pub default_speed_m_s: f64,
    /// Wall-clock period of GLOBAL_POSITION_INT and MISSION_CURRENT while flying.
    pub report_period: Duration,
}

impl Default for FlyConfig {
    fn default() -> Self {
        FlyConfig {
            speedup: 1.0,
            default_speed_m_s: 10.0,
            report_period: Duration::from_millis(200),
        }
    }
}

/// A position: degrees and metres above mean sea level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Position {
    /// Latitude, degrees.
    pub(crate) lat_deg: f64,
    /// Longitude, degrees.
    pub(crate) lon_deg: f64,
    /// Altitude, metres AMSL.
    pub(crate) alt_m: f64,
}

/// Something that happened during a [`FlightModel::tick`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FlightEvent {
    /// The vehicle now heads for this item.
    Current(u16),
    /// The vehicle reached this navigation item.
    Reached(u16),
    /// The mission is over (landed, or back home after RTL, or out of items).
    Finished,
}

/// One straight leg to a point; `seq` is reported reached when the last leg of an item ends.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Leg {
    to: Position,
    radius_m: f64,
    seq: Option<u16>,
}

/// The kinematics of a vehicle flying a mission (pure: no clock, no I/O).
#[derive(Debug, Clone)]
pub(crate) struct FlightModel {
    items: Vec<MissionItem>,
    home: Position,
    position: Position,
    speed_m_s: f64,
    next_item: usize,
    legs: VecDeque<Leg>,
    flying: bool,
    current: u16,
    /// Where the vehicle holds off the mission (GUIDED, BRAKE, LOITER): it flies there and stays.
    hold: Option<Position>,
}

fn resolve_alt(item: &MissionItem, home: &Position) -> f64 {
    let alt = f64::from(item.alt_m);
    match item.frame.canonical() {
        Frame::GLOBAL => alt,
        // Relative and terrain frames: above home (the sim knows no terrain).
        _ => home.alt_m + alt,
    }
}

fn has_position(item: &MissionItem) -> bool {
    item.lat_deg.is_finite()
        && item.lon_deg.is_finite()
        && !(item.lat_deg == 0.0 && item.lon_deg == 0.0)
}

/// Metres from `a` to `b`: (north, east, up).
fn offset(a: &Position, b: &Position) -> (f64, f64, f64) {
    let north = (b.lat_deg - a.lat_deg) * M_PER_DEG;
    let east = (b.lon_deg - a.lon_deg) * M_PER_DEG * a.lat_deg.to_radians().cos();
    (north, east, b.alt_m - a.alt_m)
}

impl FlightModel {
    /// A vehicle on the ground at home (seq 0 of `items`), ready to fly `items`.
    pub(crate) fn new(items: Vec<MissionItem>, default_speed_m_s: f64) -> FlightModel {
        let home = items
            .first()
            .map(|h| Position {
                lat_deg: h.lat_deg,
                lon_deg: h.lon_deg,
                alt_m: f64::from(h.alt_m),
            })
            .unwrap_or(Position {
                lat_deg: 0.0,
                lon_deg: 0.0,
                alt_m: 0.0,
            });
        FlightModel {
            items,
            home,
            position: home,
            speed_m_s: default_speed_m_s,
            next_item: 1,
            legs: VecDeque::new(),
            flying: false,
            current: 0,
            hold: None,
        }
    }

    /// Starts (or restarts) the mission at item `first` (1 = the first item after home).
    /// Returns the first event, or `None` when there is nothing to fly.
    pub(crate) fn start(&mut self, first: u16) -> Option<FlightEvent> {
        let first = usize::from(first.max(1));
        if first >= self.items.len() {
            return None;
        }
        self.next_item = first;
        self.legs.clear();
        self.hold = None;
        self.flying = true;
        let mut events = Vec::new();
        self.load_next(&mut events);
        events.into_iter().next()
    }

    /// The items the mission goes on with, from the next item loaded on (the legs being flown
    /// stay: ArduCopter keeps the command it has loaded until it restarts it).
    fn set_items(&mut self, items: Vec<MissionItem>) {
        self.items = items;
    }

    /// The items the vehicle flies.
    pub(crate) fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// Flies item `seq` (at least 1) from where the vehicle is, and the items after it: a
    /// restarted command, a resumed mission, a new current item.
    fn restart_at(&mut self, seq: u16) -> Vec<FlightEvent> {
        self.next_item = usize::from(seq.max(1));
        self.legs.clear();
        self.hold = None;
        self.flying = true;
        let mut events = Vec::new();
        self.load_next(&mut events);
        events
    }

    /// Leaves the mission and holds at `at` (flown to in a straight line, then kept).
    fn hold_at(&mut self, at: Position) {
        self.legs.clear();
        self.hold = Some(at);
        self.flying = true;
    }

    /// Where the vehicle holds, when it does.
    fn holding(&self) -> Option<Position> {
        self.hold
    }

    /// Whether the vehicle is flying the mission.
    pub(crate) fn is_flying(&self) -> bool {
        self.flying
    }

    /// Where the vehicle is.
    pub(crate) fn position(&self) -> Position {
        self.position
    }

    /// The item the vehicle heads for (0 before the start).
    pub(crate) fn current(&self) -> u16 {
        self.current
    }

    /// Home (seq 0).
    pub(crate) fn home(&self) -> Position {
        self.home
    }

    /// The current speed, m/s.
    #[cfg(test)]
    fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }

    /// Queues the legs of the next navigation item, applying the DO items before it.
    fn load_next(&mut self, events: &mut Vec<FlightEvent>) {
        while self.legs.is_empty() {
            let Some(item) = self.items.get(self.next_item).cloned() else {
                self.flying = false;
                events.push(FlightEvent::Finished);
                return;
            };
            let seq = item.seq;
            self.next_item += 1;
            let here = self.position;
            let alt = resolve_alt(&item, &self.home);
            let at = |lat: f64, lon: f64, alt: f64| Position {
                lat_deg: lat,
                lon_deg: lon,
                alt_m: alt,
            };
            match item.command {
                Command::DO_CHANGE_SPEED => {
                    let speed = f64::from(item.params[1]);
                    if speed.is_finite() && speed > 0.0 {
                        self.speed_m_s = speed;
                    }
                    continue;
                }
                Command::NAV_TAKEOFF => self.legs.push_back(Leg {
                    to: at(here.lat_deg, here.lon_deg, alt),
                    radius_m: 1.0,
                    seq: Some(seq),
                }),
                Command::NAV_WAYPOINT => {
                    let radius = f64::from(item.params[1]);
                    let to = if has_position(&item) {
                        at(item.lat_deg, item.lon_deg, alt)
                    } else {
                        at(here.lat_deg, here.lon_deg, alt)
                    };
                    self.legs.push_back(Leg {
                        to,
                        radius_m: if radius.is_finite() && radius > 0.5 {
                            radius
                        } else {
                            0.5
                        },
                        seq: Some(seq),
                    });
                }
                Command::NAV_LAND => {
                    let (lat, lon) = if has_position(&item) {
                        (item.lat_deg, item.lon_deg)
                    } else {
                        (here.lat_deg, here.lon_deg)
                    };
                    // Over the spot first, then straight down (to the item's altitude when it
                    // has one above home, else to home's: the sim has no ground).
                    let ground = if item.frame.canonical() == Frame::GLOBAL && alt > self.home.alt_m
                    {
                        alt
                    } else {
                        self.home.alt_m
                    };
                    self.legs.push_back(Leg {
                        to: at(lat, lon, here.alt_m),
                        radius_m: 0.5,
                        seq: None,
                    });
                    self.legs.push_back(Leg {
                        to: at(lat, lon, ground),
                        radius_m: 0.2,
                        seq: Some(seq),
                    });
                    // Nothing is flown after a landing.
                    self.next_item = self.items.len();
                }
                Command::NAV_RETURN_TO_LAUNCH => {
                    let home = self.home;
                    self.legs.push_back(Leg {
                        to: at(home.lat_deg, home.lon_deg, here.alt_m),
                        radius_m: 0.5,
                        seq: None,
                    });
                    self.legs.push_back(Leg {
                        to: home,
                        radius_m: 0.2,
                        seq: Some(seq),
                    });
                    self.next_item = self.items.len();
                }
                // Commands the sim does not fly are skipped, as ArduPilot skips unknown ones.
                _ => continue,
            }
            self.current = seq;
            events.push(FlightEvent::Current(seq));
        }
    }

    /// Abandons the mission and returns home: climbs to `rtl_alt_m` above home first when lower
    /// (ArduCopter's RTL_ALT), flies over home, descends and lands there.
    fn return_home(&mut self, rtl_alt_m: f64) {
        let here = self.position;
        let cruise = here.alt_m.max(self.home.alt_m + rtl_alt_m.max(0.0));
        let home = self.home;
        self.legs.clear();
        for to in [
            Position {
                alt_m: cruise,
                ..here
            },
            Position {
                alt_m: cruise,
                ..home
            },
            home,
        ] {
            self.legs.push_back(Leg {
                to,
                radius_m: 0.5,
                seq: None,
            });
        }
        self.next_item = self.items.len();
        self.hold = None;
        self.flying = true;
    }

    /// Abandons the mission and lands where the vehicle is (on home's altitude: the sim has no
    /// ground).
    fn land_here(&mut self) {
        let to = Position {
            alt_m: self.home.alt_m,
            ..self.position
        };
        self.legs.clear();
        self.legs.push_back(Leg {
            to,
            radius_m: 0.2,
            seq: None,
        });
        self.next_item = self.items.len();
        self.hold = None;
        self.flying = true;
    }

    /// Advances the simulation by `dt_s` simulated seconds.
    pub(crate) fn tick(&mut self, dt_s: f64) -> Vec<FlightEvent> {
        let mut events = Vec::new();
        if !(self.flying && dt_s.is_finite() && dt_s > 0.0) {
            return events;
        }
        let mut budget_m = self.speed_m_s * dt_s;
        if let Some(to) = self.hold {
            self.move_towards(to, budget_m);
            return events;
        }
        // Several short legs may end within one tick; the loop is bounded by the item count.
        for _ in 0..=self.items.len() * 2 + 2 {
            let Some(leg) = self.legs.front().copied() else {
                break;
            };
            let (n, e, u) = offset(&self.position, &leg.to);
            let dist = (n * n + e * e + u * u).sqrt();
            if dist <= budget_m || dist <= leg.radius_m {
                budget_m = (budget_m - dist).max(0.0);
                self.position = leg.to;
                self.legs.pop_front();
                if let Some(seq) = leg.seq {
                    events.push(FlightEvent::Reached(seq));
                }
                self.load_next(&mut events);
                if !self.flying {
                    break;
                }
                continue;
            }
            self.move_towards(leg.to, budget_m);
            break;
        }
        events
    }

    /// Moves at most `budget_m` straight towards `to`.
    fn move_towards(&mut self, to: Position, budget_m: f64) {
        let (n, e, u) = offset(&self.position, &to);
        let dist = (n * n + e * e + u * u).sqrt();
        if dist <= budget_m {
            self.position = to;
            return;
        }
        let f = budget_m / dist;
        self.position.alt_m += u * f;
        self.position.lat_deg += n * f / M_PER_DEG;
        let cos = self.position.lat_deg.to_radians().cos().max(1e-6);
        self.position.lon_deg += e * f / (M_PER_DEG * cos);
    }
}

/// Where the mission stands, as ArduPilot's `AP_Mission` state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Run {
    /// Never started.
    Idle,
    /// Flown in AUTO.
    Running,
    /// Left for another mode; AUTO resumes it.
    Stopped,
    /// Flown to its end.
    Complete,
}

/// ArduCopter's flight modes the sim flies (`Mode::Number`); any other is refused.
mod copter_mode {
    /// STABILIZE: the vehicle's mode at boot.
    pub(crate) const STABILIZE: u32 = 0;
    /// ALT_HOLD.
    pub(crate) const ALT_HOLD: u32 = 2;
    /// AUTO: flies the stored mission.
    pub(crate) const AUTO: u32 = 3;
    /// GUIDED: holds at its stopping point, or flies to a SET_POSITION_TARGET_GLOBAL_INT.
    pub(crate) const GUIDED: u32 = 4;
    /// LOITER.
    pub(crate) const LOITER: u32 = 5;
    /// RTL.
    pub(crate) const RTL: u32 = 6;
    /// LAND.
    pub(crate) const LAND: u32 = 9;
    /// POSHOLD.
    pub(crate) const POSHOLD: u32 = 16;
    /// BRAKE: stops and holds.
    pub(crate) const BRAKE: u32 = 17;
}

/// ArduCopter's text when a mission write changes the command it flies in AUTO
/// (`ModeAuto::run`, after `AP_Mission_ChangeDetector` saw the change).
const MISSION_CHANGED_TEXT: &str = "Auto mission changed, restarted command";

/// RTL_ALT's default, metres (a mode change to RTL; the fence failsafe reads the parameter).
const DEFAULT_RTL_ALT_M: f64 = 15.0;

/// The sim component that flies the stored mission, in ArduCopter's modes: AUTO flies the
/// mission (restarting the command it flies whenever a write changes the items from the current
/// one on, as ArduCopter does), GUIDED, BRAKE, LOITER, POSHOLD and ALT_HOLD hold where the vehicle
/// is (GUIDED also flies to a SET_POSITION_TARGET_GLOBAL_INT), RTL and LAND leave the mission.
/// Back in AUTO the mission resumes at its current item, or at item 1 after it completed or
/// after it changed to a mission without that item and no current item was set since
/// (DO_SET_MISSION_CURRENT).
#[derive(Debug)]
pub(crate) struct Flyer {
    cfg: FlyConfig,
    model: Option<FlightModel>,
    started_at: Instant,
    last_tick: Option<Instant>,
    next_report: Option<Instant>,
    armed: bool,
    /// ArduCopter's custom mode number.
    mode: u32,
    run: Run,
    /// Where AUTO resumes a stopped mission.
    resume_at: Option<u16>,
    /// The mission changed while stopped and no current item was set since: AUTO resumes at the
    /// same index if the new mission still has it, else starts over at item 1 (as ArduCopter 4.7
    /// SITL does: `tests/sitl_flight_diff.rs`).
    restart_from_first: bool,
    /// The store's counters last seen (its mission, its current item).
    seen_mission: u64,
    seen_current: u64,
}

impl Flyer {
    /// A vehicle on the ground, disarmed, in STABILIZE.
    pub(crate) fn new(cfg: FlyConfig, now: Instant) -> Flyer {
        Flyer {
            cfg,
            model: None,
            started_at: now,
            last_tick: None,
            next_report: None,
            armed: false,
            mode: copter_mode::STABILIZE,
            run: Run::Idle,
            resume_at: None,
            restart_from_first: false,
            seen_mission: 0,
            seen_current: 0,
        }
    }

    /// When the flight started (the vehicle's boot, for reports).
    pub(crate) fn started_at(&self) -> Instant {
        self.started_at
    }

    /// Switches to RTL (`rtl_alt_m` above home) or LAND, as ArduCopter does on a fence breach.
    pub(crate) fn failsafe(&mut self, action: super::fence_breach::FenceAction, rtl_alt_m: f64) {
        let Some(model) = self.model.as_mut().filter(|m| m.is_flying()) else {
            return;
        };
        match action {
            super::fence_breach::FenceAction::Rtl => {
                model.return_home(rtl_alt_m);
                self.mode = COPTER_RTL;
            }
            super::fence_breach::FenceAction::Land => {
                model.land_here();
                self.mode = COPTER_LAND;
            }
        }
        if self.run == Run::Running {
            self.run = Run::Stopped;
        }
    }

    /// The flight, once one was started.
    pub(crate) fn model(&self) -> Option<&FlightModel> {
        self.model.as_ref()
    }

    /// What the heartbeat reports: armed, and ArduCopter's `custom_mode`.
    pub(crate) fn heartbeat_state(&self) -> (bool, u32) {
        (self.armed, self.mode)
    }

    fn start(&mut self, ctx: &mut Ctx<'_>, first: u16) -> bool {
        let mut model = FlightModel::new(ctx.store.items().to_vec(), self.cfg.default_speed_m_s);
        let Some(event) = model.start(first) else {
            return false;
        };
        tracing::info!(items = ctx.store.len(), first, "sim: flying the mission");
        self.model = Some(model);
        self.run = Run::Running;
        self.resume_at = None;
        self.restart_from_first = false;
        self.last_tick = Some(ctx.now);
        self.next_report = Some(ctx.now);
        self.emit(ctx, event);
        true
    }

    fn emit(&mut self, ctx: &mut Ctx<'_>, event: FlightEvent) {
        match event {
            FlightEvent::Current(seq) => {
                // The store's current item is the one flown (downloads and MISSION_CURRENT
                // answers say so); not a ground station's set.
                ctx.store.set_current(seq);
                self.seen_current = ctx.store.current_sets();
                self.send_current(ctx)
            }
            FlightEvent::Reached(seq) => ctx.send(MavMessage::MISSION_ITEM_REACHED(
                MISSION_ITEM_REACHED_DATA { seq },
            )),
            FlightEvent::Finished => {
                tracing::info!("sim: mission complete");
                self.armed = false;
                self.run = Run::Complete;
                self.send_position(ctx);
                self.send_current(ctx);
                self.next_report = None;
            }
        }
    }

    fn emit_all(&mut self, ctx: &mut Ctx<'_>, events: Vec<FlightEvent>) {
        for e in events {
            self.emit(ctx, e);
        }
    }

    fn send_current(&self, ctx: &mut Ctx<'_>) {
        let Some(m) = &self.model else {
            return;
        };
        // A stopped mission reports where AUTO will resume it (ArduPilot's current command).
        let seq = match self.run {
            Run::Stopped => self.resume_at.unwrap_or(m.current()),
            _ => m.current(),
        };
        ctx.send(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq,
            total: u16::try_from(ctx.store.len().saturating_sub(1)).unwrap_or(u16::MAX),
            mission_state: match self.run {
                Run::Running => MissionState::MISSION_STATE_ACTIVE,
                Run::Stopped => MissionState::MISSION_STATE_PAUSED,
                Run::Complete => MissionState::MISSION_STATE_COMPLETE,
                Run::Idle => MissionState::MISSION_STATE_NOT_STARTED,
            },
            ..Default::default()
        }));
    }

    fn send_position(&self, ctx: &mut Ctx<'_>) {
        let Some(m) = &self.model else {
            return;
        };
        let p = m.position();
        let e7 = |deg: f64| (deg * 1e7).round() as i32;
        // The vehicle's clock runs at the speed-up, as SITL's does: positions and their
        // timestamps agree on the speed flown.
        let elapsed = ctx
            .now
            .saturating_duration_since(self.started_at)
            .mul_f64(self.cfg.speedup.max(0.0));
        ctx.send(MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: u32::try_from(elapsed.as_millis()).unwrap_or(u32::MAX),
            lat: e7(p.lat_deg),
            lon: e7(p.lon_deg),
            alt: (p.alt_m * 1000.0).round() as i32,
            relative_alt: ((p.alt_m - m.home().alt_m) * 1000.0).round() as i32,
            hdg: u16::MAX,
            ..Default::default()
        }));
        // A healthy navigation, as ArduCopter reports it in its EXTENDED_STATUS stream: a
        // ground station's in-flight checks want both before they trust the position.
        ctx.send(MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
            time_usec: elapsed.as_micros() as u64,
            fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
            lat: e7(p.lat_deg),
            lon: e7(p.lon_deg),
            alt: (p.alt_m * 1000.0).round() as i32,
            satellites_visible: 12,
            ..Default::default()
        }));
        ctx.send(MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
            flags: EkfStatusFlags::EKF_ATTITUDE
                | EkfStatusFlags::EKF_VELOCITY_HORIZ
                | EkfStatusFlags::EKF_VELOCITY_VERT
                | EkfStatusFlags::EKF_POS_HORIZ_REL
                | EkfStatusFlags::EKF_POS_HORIZ_ABS
                | EkfStatusFlags::EKF_POS_VERT_ABS
                | EkfStatusFlags::EKF_PRED_POS_HORIZ_REL
                | EkfStatusFlags::EKF_PRED_POS_HORIZ_ABS,
            ..Default::default()
        }));
    }

    fn ack(&self, ctx: &mut Ctx<'_>, from: &MavHeader, command: MavCmd, result: MavResult) {
        super::commands::command_ack(ctx, from, command, result);
    }

    fn flying(&self) -> bool {
        self.model.as_ref().is_some_and(FlightModel::is_flying)
    }

    fn maybe_auto_start(&mut self, ctx: &mut Ctx<'_>) {
        if self.armed && self.mode == copter_mode::AUTO && !self.flying() {
            self.start(ctx, 1);
        }
    }

    /// Reacts to what the mission server and the command component changed in the store: a
    /// mission write, a current item set by a ground station.
    fn watch_store(&mut self, ctx: &mut Ctx<'_>) {
        if ctx.store.mission_changes() != self.seen_mission {
            self.seen_mission = ctx.store.mission_changes();
            self.mission_changed(ctx);
        }
        if ctx.store.current_sets() != self.seen_current {
            self.seen_current = ctx.store.current_sets();
            if let Some(seq) = ctx.store.current() {
                self.current_set(ctx, seq);
            }
        }
    }

    /// ArduCopter in AUTO: a change of the items from the one flown on restarts that command,
    /// which flies whatever item sits at its index now; an index beyond the new mission keeps
    /// the old target. Off AUTO the mission does not run: AUTO will start it over unless a
    /// current item is set first.
    fn mission_changed(&mut self, ctx: &mut Ctx<'_>) {
        let running = self.run == Run::Running && self.mode == copter_mode::AUTO;
        let Some(model) = self.model.as_mut().filter(|m| m.is_flying() && running) else {
            if self.run != Run::Idle {
                self.restart_from_first = true;
            }
            return;
        };
        let new = ctx.store.items().to_vec();
        let at = usize::from(model.current());
        let changed = model.items().get(at..) != new.get(at..);
        let exists = at < new.len();
        model.set_items(new);
        if changed && exists {
            let events = model.restart_at(at as u16);
            ctx.send(MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity: MavSeverity::MAV_SEVERITY_CRITICAL,
                text: MISSION_CHANGED_TEXT.into(),
                ..Default::default()
            }));
            self.emit_all(ctx, events);
        }
    }

    /// DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT: in AUTO the vehicle flies to that item at
    /// once; otherwise AUTO resumes there (also after the mission completed or changed).
    fn current_set(&mut self, ctx: &mut Ctx<'_>, seq: u16) {
        let running = self.run == Run::Running && self.mode == copter_mode::AUTO;
        match self.model.as_mut().filter(|m| m.is_flying() && running) {
            Some(model) => {
                model.set_items(ctx.store.items().to_vec());
                let events = model.restart_at(seq);
                self.emit_all(ctx, events);
            }
            None => {
                self.resume_at = Some(seq);
                self.restart_from_first = false;
                if self.run == Run::Complete {
                    self.run = Run::Stopped;
                }
            }
        }
    }

    /// A mode change asked for by a ground station: the result to acknowledge.
    fn set_mode(&mut self, ctx: &mut Ctx<'_>, mode: u32) -> MavResult {
        use copter_mode::*;
        if ![
            STABILIZE, ALT_HOLD, AUTO, GUIDED, LOITER, RTL, LAND, POSHOLD, BRAKE,
        ]
        .contains(&mode)
        {
            return MavResult::MAV_RESULT_FAILED;
        }
        let airborne = self.flying();
        if !airborne {
            self.mode = mode;
            self.maybe_auto_start(ctx);
            return MavResult::MAV_RESULT_ACCEPTED;
        }
        if mode == AUTO && ctx.store.len() <= 1 {
            // ModeAuto::init: no mission beyond home, no AUTO.
            return MavResult::MAV_RESULT_FAILED;
        }
        let Some(model) = self.model.as_mut() else {
            return MavResult::MAV_RESULT_FAILED;
        };
        match mode {
            AUTO if self.mode != AUTO || self.run != Run::Running => {
                let first = match self.run {
                    Run::Stopped => {
                        let at = self.resume_at.unwrap_or(model.current());
                        let gone = usize::from(at) >= ctx.store.len();
                        if self.restart_from_first && gone {
                            1
                        } else {
                            at
                        }
                    }
                    _ => 1,
                };
                model.set_items(ctx.store.items().to_vec());
                let events = model.restart_at(first);
                self.mode = AUTO;
                self.run = Run::Running;
                self.resume_at = None;
                self.restart_from_first = false;
                self.emit_all(ctx, events);
                return MavResult::MAV_RESULT_ACCEPTED;
            }
            AUTO => {}
            RTL => model.return_home(DEFAULT_RTL_ALT_M),
            LAND => model.land_here(),
            // GUIDED's and BRAKE's stopping point: a point mass stops where it is.
            _ => {
                if model.holding().is_none() || mode != self.mode {
                    let here = model.position();
                    model.hold_at(here);
                }
            }
        }
        if mode != AUTO && self.run == Run::Running {
            self.run = Run::Stopped;
            self.resume_at = self.model.as_ref().map(FlightModel::current);
        }
        self.mode = mode;
        MavResult::MAV_RESULT_ACCEPTED
    }

    /// GUIDED's position target (ArduCopter ignores one outside GUIDED, or without a position).
    // MAV_FRAME_GLOBAL_INT is superseded by MAV_FRAME_GLOBAL, but ground stations still send it.
    #[allow(deprecated)]
    fn position_target(&mut self, m: &SET_POSITION_TARGET_GLOBAL_INT_DATA) {
        let ignore = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE;
        if self.mode != copter_mode::GUIDED || m.type_mask.intersects(ignore) {
            return;
        }
        let Some(model) = self.model.as_mut().filter(|m| m.is_flying()) else {
            return;
        };
        let here = model.position();
        let alt_m = if m
            .type_mask
            .contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE)
        {
            here.alt_m
        } else if m.coordinate_frame == MavFrame::MAV_FRAME_GLOBAL_INT
            || m.coordinate_frame == MavFrame::MAV_FRAME_GLOBAL
        {
            f64::from(m.alt)
        } else {
            // Relative and terrain frames: above home (the sim knows no terrain).
            model.home().alt_m + f64::from(m.alt)
        };
        model.hold_at(Position {
            lat_deg: f64::from(m.lat_int) / 1e7,
            lon_deg: f64::from(m.lon_int) / 1e7,
            alt_m,
        });
    }
}

impl Component for Flyer {
    // SET_MODE is deprecated, but MAVProxy and older ground stations still send it for AUTO.
    #[allow(deprecated)]
    fn handle(&mut self, ctx: &mut Ctx<'_>, from: &MavHeader, msg: &MavMessage) {
        self.watch_store(ctx);
        match msg {
            MavMessage::COMMAND_LONG(c) => {
                let ours = (c.target_system == 0 || c.target_system == ctx.system)
                    && (c.target_component == 0 || c.target_component == ctx.component);
                if !ours {
                    return;
                }
                match c.command {
                    MavCmd::MAV_CMD_MISSION_START => {
                        let first = if c.param1.is_finite() && c.param1 >= 1.0 {
                            c.param1 as u16
                        } else {
                            1
                        };
                        let started = if self.flying() && ctx.store.len() > 1 {
                            let items = ctx.store.items().to_vec();
                            let events = self.model.as_mut().map(|m| {
                                m.set_items(items);
                                m.restart_at(first)
                            });
                            self.run = Run::Running;
                            self.emit_all(ctx, events.unwrap_or_default());
                            true
                        } else {
                            self.start(ctx, first)
                        };
                        let result = if started {
                            // ArduCopter switches to AUTO and arms to start a mission.
                            self.armed = true;
                            self.mode = copter_mode::AUTO;
                            MavResult::MAV_RESULT_ACCEPTED
                        } else {
                            // No mission beyond home: nothing to fly.
                            MavResult::MAV_RESULT_DENIED
                        };
                        self.ack(ctx, from, c.command, result);
                    }
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                        let arm = c.param1 >= 0.5;
                        if !arm && self.flying() {
                            self.ack(ctx, from, c.command, MavResult::MAV_RESULT_DENIED);
                            return;
                        }
                        self.armed = arm;
                        self.ack(ctx, from, c.command, MavResult::MAV_RESULT_ACCEPTED);
                        self.maybe_auto_start(ctx);
                    }
                    MavCmd::MAV_CMD_DO_SET_MODE => {
                        let result = if c.param2.is_finite() && c.param2 >= 0.0 {
                            self.set_mode(ctx, c.param2 as u32)
                        } else {
                            MavResult::MAV_RESULT_FAILED
                        };
                        self.ack(ctx, from, c.command, result);
                    }
                    _ => {}
                }
            }
            MavMessage::SET_MODE(m) if m.target_system == ctx.system => {
                self.set_mode(ctx, m.custom_mode);
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m)
                if (m.target_system == 0 || m.target_system == ctx.system) =>
            {
                self.position_target(m);
            }
            _ => {}
        }
        // A command above may have set the current item or the mission changed meanwhile.
        self.watch_store(ctx);
    }

    fn tick(&mut self, ctx: &mut Ctx<'_>) {
        self.watch_store(ctx);
        let Some(next) = self.next_report else {
            return;
        };
        if ctx.now < next {
            return;
        }
        let dt = self
            .last_tick
            .map(|t| ctx.now.saturating_duration_since(t).as_secs_f64())
            .unwrap_or(0.0)
            * self.cfg.speedup;
        self.last_tick = Some(ctx.now);
        self.next_report = Some(ctx.now + self.cfg.report_period);
        let events = match self.model.as_mut() {
            Some(m) => m.tick(dt),
            None => Vec::new(),
        };
        let finished = events.contains(&FlightEvent::Finished);
        self.emit_all(ctx, events);
        if !finished {
            self.send_position(ctx);
            self.send_current(ctx);
        }
    }

    fn deadline(&self) -> Option<Instant> {
        self.next_report
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    fn item(seq: u16, command: Command, lat: f64, lon: f64, alt: f32) -> MissionItem {
        MissionItem {
            seq,
            frame: Frame::GLOBAL_RELATIVE_ALT,
            command,
            current: seq == 0,
            autocontinue: true,
            params: [0.0, 2.0, 0.0, 0.0],
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt,
        }
    }

    fn mission(finish: Command) -> Vec<MissionItem> {
        let mut home = item(0, Command::NAV_WAYPOINT, 46.0, 8.0, 500.0);
        home.frame = Frame::GLOBAL;
        let mut speed = item(1, Command::DO_CHANGE_SPEED, 0.0, 0.0, 0.0);
        speed.params = [1.0, 5.0, -1.0, 0.0];
        vec![
            home,
            speed,
            item(2, Command::NAV_TAKEOFF, 0.0, 0.0, 30.0),
            item(3, Command::NAV_WAYPOINT, 46.001, 8.0, 30.0),
            item(4, Command::NAV_WAYPOINT, 46.001, 8.001, 40.0),
            item(5, finish, 46.001, 8.001, 0.0),
        ]
    }

    fn fly(model: &mut FlightModel, dt: f64) -> Vec<FlightEvent> {
        let mut all = Vec::new();
        for _ in 0..100_000 {
            let e = model.tick(dt);
            let done = e.contains(&FlightEvent::Finished);
            all.extend(e);
            if done {
                return all;
            }
        }
        panic!("the flight never ended");
    }

    #[test]
    fn flies_every_nav_item_in_order_and_lands() {
        let mut m = FlightModel::new(mission(Command::NAV_LAND), 10.0);
        assert_eq!(m.start(1), Some(FlightEvent::Current(2)));
        assert_eq!(m.speed_m_s(), 5.0, "DO_CHANGE_SPEED applies before takeoff");
        let events = fly(&mut m, 0.5);
        let reached: Vec<u16> = events
            .iter()
            .filter_map(|e| match e {
                FlightEvent::Reached(s) => Some(*s),
                _ => None,
            })
            .collect();
        assert_eq!(reached, [2, 3, 4, 5]);
        let p = m.position();
        assert!((p.lat_deg - 46.001).abs() < 1e-9 && (p.lon_deg - 8.001).abs() < 1e-9);
        assert!((p.alt_m - 500.0).abs() < 1e-9, "landed at home altitude");
        assert!(!m.is_flying());
    }

    #[test]
    fn rtl_comes_home() {
        let mut m = FlightModel::new(mission(Command::NAV_RETURN_TO_LAUNCH), 10.0);
        m.start(1);
        fly(&mut m, 1.0);
        assert_eq!(m.position(), m.home());
    }

    #[test]
    fn speed_sets_the_flight_time() {
        // 111 m north at 5 m/s after a 30 m climb: more than 28 s of simulated time.
        let mut m = FlightModel::new(mission(Command::NAV_LAND), 10.0);
        m.start(1);
        let mut t = 0.0;
        while !m.tick(0.1).contains(&FlightEvent::Reached(3)) {
            t += 0.1;
            assert!(t < 1000.0);
        }
        assert!(t > 27.0 && t < 30.0, "{t}");
    }

    #[test]
    fn nothing_to_fly_without_items() {
        let mut m = FlightModel::new(mission(Command::NAV_LAND)[..1].to_vec(), 10.0);
        assert_eq!(m.start(1), None);
        assert!(m.tick(1.0).is_empty());
    }

    fn gcs() -> MavHeader {
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        }
    }

    /// A COMMAND_LONG to system 1, component 1.
    pub(crate) fn command(command: MavCmd, param1: f32, param2: f32) -> MavMessage {
        MavMessage::COMMAND_LONG(mavlink::dialects::ardupilotmega::COMMAND_LONG_DATA {
            target_system: 1,
            target_component: 1,
            command,
            param1,
            param2,
            ..Default::default()
        })
    }

    /// Feeds `msg` to a flyer over `store`; returns what it sent.
    fn feed(
        f: &mut Flyer,
        store: &mut crate::link::sim::MissionStore,
        now: Instant,
        msg: Option<&MavMessage>,
    ) -> Vec<MavMessage> {
        let mut out = VecDeque::new();
        let mut ctx = Ctx {
            now,
            system: 1,
            component: 1,
            store,
            out: &mut out,
        };
        match msg {
            Some(m) => f.handle(&mut ctx, &gcs(), m),
            None => f.tick(&mut ctx),
        }
        out.into_iter().collect()
    }

    fn ack_result(out: &[MavMessage]) -> Option<MavResult> {
        out.iter().find_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
    }

    #[test]
    fn mission_start_flies_and_reports_over_mavlink() {
        let t0 = Instant::now();
        let cfg = FlyConfig {
            speedup: 5.0,
            ..FlyConfig::default()
        };
        let mut f = Flyer::new(cfg, t0);
        let mut store = crate::link::sim::MissionStore::new(None);
        // Nothing but home: refused.
        let out = feed(
            &mut f,
            &mut store,
            t0,
            Some(&command(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0)),
        );
        assert_eq!(ack_result(&out), Some(MavResult::MAV_RESULT_DENIED));
        store.replace(mission(Command::NAV_LAND));
        let out = feed(
            &mut f,
            &mut store,
            t0,
            Some(&command(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0)),
        );
        assert_eq!(ack_result(&out), Some(MavResult::MAV_RESULT_ACCEPTED));
        assert!(out
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_CURRENT(c) if c.seq == 2)));
        let mut reached = Vec::new();
        let mut positions = 0;
        let mut now = t0;
        for _ in 0..10_000 {
            now += Duration::from_millis(200);
            for m in feed(&mut f, &mut store, now, None) {
                match m {
                    MavMessage::MISSION_ITEM_REACHED(r) => reached.push(r.seq),
                    MavMessage::GLOBAL_POSITION_INT(_) => positions += 1,
                    _ => {}
                }
            }
            if f.deadline().is_none() {
                break;
            }
        }
        assert_eq!(reached, [2, 3, 4, 5]);
        assert!(positions > 3);
        assert!(!f.model().unwrap().is_flying());
    }

    #[test]
    fn arm_and_auto_start_the_mission_too() {
        let t0 = Instant::now();
        let mut f = Flyer::new(FlyConfig::default(), t0);
        let mut store = crate::link::sim::MissionStore::new(None);
        store.replace(mission(Command::NAV_RETURN_TO_LAUNCH));
        let out = feed(
            &mut f,
            &mut store,
            t0,
            Some(&command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)),
        );
        assert_eq!(ack_result(&out), Some(MavResult::MAV_RESULT_ACCEPTED));
        assert!(
            f.model().is_none(),
            "armed but not in AUTO: still on the ground"
        );
        feed(
            &mut f,
            &mut store,
            t0,
            Some(&command(
                MavCmd::MAV_CMD_DO_SET_MODE,
                1.0,
                copter_mode::AUTO as f32,
            )),
        );
        assert!(f.model().is_some_and(FlightModel::is_flying));
        // Disarming in flight is refused.
        let out = feed(
            &mut f,
            &mut store,
            t0,
            Some(&command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0)),
        );
        assert_eq!(ack_result(&out), Some(MavResult::MAV_RESULT_DENIED));
    }

    /// A flyer flying `mission(NAV_LAND)` until it heads for item `seq`; returns the time then.
    fn flying_to(f: &mut Flyer, store: &mut crate::link::sim::MissionStore, seq: u16) -> Instant {
        let mut now = Instant::now();
        store.replace(mission(Command::NAV_LAND));
        feed(
            f,
            store,
            now,
            Some(&command(MavCmd::MAV_CMD_MISSION_START, 0.0, 0.0)),
        );
        for _ in 0..10_000 {
            if f.model().is_some_and(|m| m.current() == seq) {
                // Half a second into the leg.
                now += Duration::from_millis(500);
                feed(f, store, now, None);
                return now;
            }
            now += Duration::from_millis(200);
            feed(f, store, now, None);
        }
        panic!("never headed for item {seq}");
    }

    fn mode(custom_mode: u32) -> MavMessage {
        command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, custom_mode as f32)
    }

    fn current_of(out: &[MavMessage]) -> Option<u16> {
        out.iter().rev().find_map(|m| match m {
            MavMessage::MISSION_CURRENT(c) => Some(c.seq),
            _ => None,
        })
    }

    fn position(f: &Flyer) -> Position {
        f.model().unwrap().position()
    }

    fn metres(a: Position, b: Position) -> f64 {
        let (n, e, u) = offset(&a, &b);
        (n * n + e * e + u * u).sqrt()
    }

    #[test]
    fn guided_holds_flies_to_a_target_and_auto_resumes_at_the_current_item() {
        let mut f = Flyer::new(FlyConfig::default(), Instant::now());
        let mut store = crate::link::sim::MissionStore::new(None);
        let mut now = flying_to(&mut f, &mut store, 3);
        let out = feed(&mut f, &mut store, now, Some(&mode(copter_mode::GUIDED)));
        assert_eq!(ack_result(&out), Some(MavResult::MAV_RESULT_ACCEPTED));
        assert_eq!(f.heartbeat_state(), (true, copter_mode::GUIDED));
        let held = position(&f);
        for _ in 0..25 {
            now += Duration::from_millis(200);
            feed(&mut f, &mut store, now, None);
        }
        assert!(metres(held, position(&f)) < 1e-6, "GUIDED holds");
        // A position target 50 m east of home, 20 m up.
        let target =
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
                target_system: 1,
                target_component: 1,
                lat_int: 460_000_000,
                lon_int: 80_006_460,
                alt: 20.0,
                coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                type_mask: PositionTargetTypemask::empty(),
                ..Default::default()
            });
        feed(&mut f, &mut store, now, Some(&target));
        for _ in 0..200 {
            now += Duration::from_millis(200);
            feed(&mut f, &mut store, now, None);
        }
        let at = position(&f);
        assert!(
            (at.lon_deg - 8.000646).abs() < 1e-7 && (at.alt_m - 520.0).abs() < 1e-6,
            "{at:?}"
        );
        // BRAKE stops, AUTO goes on with item 3.
        feed(&mut f, &mut store, now, Some(&mode(copter_mode::BRAKE)));
        assert_eq!(f.heartbeat_state(), (true, copter_mode::BRAKE));
        let out = feed(&mut f, &mut store, now, Some(&mode(copter_mode::AUTO)));
        assert_eq!(ack_result(&out), Some(MavResult::MAV_RESULT_ACCEPTED));
        assert_eq!(current_of(&out), Some(3));
        assert_eq!(f.heartbeat_state(), (true, copter_mode::AUTO));
    }

    #[test]
    fn auto_after_a_mission_change_resumes_at_its_index_unless_the_new_mission_lacks_it() {
        // (items kept, current item set, first item flown): ArduCopter 4.7 SITL resumes at the
        // index it flew when the new mission still has it, else starts over
        // (tests/sitl_flight_diff.rs).
        for (keep, set_current, first) in [
            (None, None, 4),
            (None, Some(3), 3),
            // Item 1 is DO_CHANGE_SPEED: the first item flown from the start is the take-off.
            (Some(4), None, 2),
            (Some(4), Some(3), 3),
        ] {
            let mut f = Flyer::new(FlyConfig::default(), Instant::now());
            let mut store = crate::link::sim::MissionStore::new(None);
            let now = flying_to(&mut f, &mut store, 4);
            feed(&mut f, &mut store, now, Some(&mode(copter_mode::GUIDED)));
            let mut other = mission(Command::NAV_RETURN_TO_LAUNCH);
            other[3].lon_deg += 1e-3;
            if let Some(n) = keep {
                other.truncate(n);
            }
            store.replace(other);
            if let Some(seq) = set_current {
                assert!(store.set_current(seq));
            }
            feed(&mut f, &mut store, now, None);
            let out = feed(&mut f, &mut store, now, Some(&mode(copter_mode::AUTO)));
            assert_eq!(
                current_of(&out),
                Some(first),
                "{keep:?} items, current {set_current:?}"
            );
        }
    }

    #[test]
    fn a_write_in_auto_restarts_the_command_and_a_shorter_mission_keeps_the_target() {
        let mut f = Flyer::new(FlyConfig::default(), Instant::now());
        let mut store = crate::link::sim::MissionStore::new(None);
        let mut now = flying_to(&mut f, &mut store, 4);
        let restarted = |out: &[MavMessage]| {
            out.iter().any(|m| matches!(m, MavMessage::STATUSTEXT(t) if t.text.to_str().unwrap_or("") == MISSION_CHANGED_TEXT))
        };
        // Writing an item before the current one changes nothing flown.
        let mut earlier = store.items()[3].clone();
        earlier.alt_m += 5.0;
        store.write(crate::link::sim::List::Mission, earlier);
        now += Duration::from_millis(200);
        assert!(!restarted(&feed(&mut f, &mut store, now, None)));
        // Moving item 4 while it is flown: restarted, the vehicle heads for the new item 4.
        let mut moved = store.items()[4].clone();
        moved.lat_deg += 2e-3;
        let new_target = Position {
            lat_deg: moved.lat_deg,
            lon_deg: moved.lon_deg,
            alt_m: 540.0,
        };
        store.write(crate::link::sim::List::Mission, moved);
        now += Duration::from_millis(200);
        assert!(restarted(&feed(&mut f, &mut store, now, None)));
        let before = metres(position(&f), new_target);
        now += Duration::from_millis(1000);
        feed(&mut f, &mut store, now, None);
        assert!(metres(position(&f), new_target) < before - 5.0);
        // A mission shorter than the current index (MISSION_COUNT 3): no restart, same target.
        store.truncate(crate::link::sim::List::Mission, 3);
        now += Duration::from_millis(200);
        assert!(!restarted(&feed(&mut f, &mut store, now, None)));
        let before = metres(position(&f), new_target);
        now += Duration::from_millis(1000);
        feed(&mut f, &mut store, now, None);
        assert!(
            metres(position(&f), new_target) < before - 5.0,
            "still heading for the old item 4"
        );
        assert_eq!(f.model().unwrap().current(), 4);
    }
}
