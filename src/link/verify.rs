//! Comparing an uploaded mission with what the vehicle reports back.
//!
//! Every item is compared field by field: command; frame, where an INT frame equals its non-INT
//! twin ([`Frame::canonical`]: ArduPilot reports the non-INT ones); params 1–4; latitude and
//! longitude to 1e-7° (one unit of MAVLink's integer field); altitude to 1 cm. A mismatch names
//! the item and the field, and what the rules would also have accepted ("uploaded 3.5,
//! ArduCopter stores 3, read back 2"). A param read back exactly as sent matches under every rule
//! set: a storage rule is an alternative, never a requirement (a vehicle that heartbeats as
//! ArduPilot may keep params as sent).
//!
//! Three rule sets, chosen from the vehicle's heartbeat ([`CompareRules::for_autopilot`]):
//!
//! * [`CompareRules::ardupilot`]: seq 0 is home, and ArduPilot overwrites it on upload with its own
//!   home, so only seq 0's command is compared. Every param is compared with what ArduPilot
//!   reads back for it (`super::ardupilot_storage`, from `AP_Mission`'s conversions): a kept
//!   float as sent, a kept integer truncated to its C type (NAV_LOITER_TIME's seconds, DO_JUMP's
//!   target and repeat count, DO_SET_SERVO's channel and PWM, ...), a direction as -1 or 1, a
//!   param it does not keep as 0. Only the params of commands outside that table are not compared
//!   (the report counts them). Frame and position are compared for the commands ArduPilot stores
//!   with a location (`AP_Mission::stored_in_location`); the others (NAV_RETURN_TO_LAUNCH,
//!   DO_JUMP, ...) come back in frame 0 at 0, 0, 0.
//! * `CompareRules::generic` (PX4 and others): every field of every item, params within a
//!   relative 1e-4 (PX4 converts yaw between degrees and radians).
//! * [`CompareRules::exact`] (a vehicle that stores items as received): every field, including
//!   seq 0 and the autocontinue flag, params bit for bit (NaN equals NaN).
//!
//! The geofence and the rally points ([`CompareRules::for_list`]) have no home at seq 0. Under the
//! ArduPilot rules they are compared as ArduPilot stores them:
//!
//! * Fence (`MissionItemProtocol_Fence::get_item_as_mission_item`, `AC_PolyFence_loader`): only
//!   the type, the position (1e-7°) and one number survive: a polygon vertex's vertex count
//!   (param 1, a `uint8_t`), a circle's radius (param 1, a float since 4.1; older versions, and
//!   `CIRCLE_*_INT` storage, keep whole metres). Every item comes back in frame 0 with altitude 0
//!   and params 2–4 zero, so frame, altitude and params 2–4 are not compared (the upload accepts
//!   the GLOBAL, RELATIVE_ALT and TERRAIN_ALT frames and their INT twins).
//! * Rally (`MissionItemProtocol_Rally`, `RallyLocation`): position, and the altitude as an
//!   `int16_t` of whole metres (the float is truncated); the frame is the one sent (relative to
//!   home unless the point's `alt_frame` says otherwise); params are not stored.

use std::fmt;

use super::ardupilot_storage::{stored_param, stores_location};
use super::list::MissionList;
use crate::mission::{Command, Frame, MissionItem};

/// How seq 0 is compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum HomeRule {
    /// Like every other item.
    Full,
    /// Only its command: the vehicle replaces home's position with its own (ArduPilot).
    CommandOnly,
}

/// How params 1–4 are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ParamRule {
    /// Bit for bit, NaN equal to NaN.
    Exact,
    /// Within a relative 1e-4 (at least 1e-4 absolute), NaN equal to NaN.
    Tolerant,
    /// As ArduPilot stores them (see the module documentation).
    ArduPilot {
        /// ArduPlane packs NAV_WAYPOINT's params differently from Copter and Rover.
        fixed_wing: bool,
    },
}

/// A rule set for [`compare`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CompareRules {
    /// How seq 0 is compared.
    pub(crate) home: HomeRule,
    /// How params are compared.
    pub(crate) params: ParamRule,
    /// Whether the autocontinue flag is compared (ArduPilot always reports 1).
    autocontinue: bool,
    /// The list compared (the fence and the rally points have no home, and ArduPilot stores
    /// their items differently).
    pub(crate) list: MissionList,
}

impl CompareRules {
    /// Every field, params bit for bit (a vehicle that stores what it receives).
    pub fn exact() -> CompareRules {
        CompareRules {
            home: HomeRule::Full,
            params: ParamRule::Exact,
            autocontinue: true,
            list: MissionList::Mission,
        }
    }

    /// Every field, params within a small tolerance (PX4 and other autopilots).
    fn generic() -> CompareRules {
        CompareRules {
            home: HomeRule::Full,
            params: ParamRule::Tolerant,
            autocontinue: true,
            list: MissionList::Mission,
        }
    }

    /// ArduPilot's storage: seq 0 by command only, params as stored.
    pub fn ardupilot(fixed_wing: bool) -> CompareRules {
        CompareRules {
            home: HomeRule::CommandOnly,
            params: ParamRule::ArduPilot { fixed_wing },
            autocontinue: false,
            list: MissionList::Mission,
        }
    }

    /// The rules for a vehicle's heartbeat: MAV_AUTOPILOT_ARDUPILOTMEGA (3) gets
    /// [`CompareRules::ardupilot`], with the fixed-wing packing for MAV_TYPE_FIXED_WING (1) and
    /// the VTOL types (19–25); every other autopilot gets `CompareRules::generic`.
    pub fn for_autopilot(autopilot: u8, mav_type: u8) -> CompareRules {
        if autopilot == 3 {
            CompareRules::ardupilot(mav_type == 1 || (19..=25).contains(&mav_type))
        } else {
            CompareRules::generic()
        }
    }

    /// The same rules for another of the vehicle's lists.
    pub fn for_list(self, list: MissionList) -> CompareRules {
        CompareRules { list, ..self }
    }

    fn stores_as_ardupilot(&self) -> bool {
        matches!(self.params, ParamRule::ArduPilot { .. })
    }

    /// One line describing the rules, for reports.
    pub(crate) fn describe(&self) -> String {
        if self.list != MissionList::Mission && self.stores_as_ardupilot() {
            return match self.list {
                MissionList::Fence => "fence as ArduPilot stores it: command, lat/lon to 1e-7°, \
                                       vertex count or radius (param 1)"
                    .to_string(),
                _ => "rally points as ArduPilot stores them: command, frame, lat/lon to 1e-7°, \
                      altitude in whole metres"
                    .to_string(),
            };
        }
        let home = match (self.list.has_home(), self.home) {
            (false, _) => "no home item",
            (true, HomeRule::Full) => "seq 0 compared in full",
            (true, HomeRule::CommandOnly) => "seq 0 (home) compared by command only",
        };
        let params = match self.params {
            ParamRule::Exact => "params exact",
            ParamRule::Tolerant => "params within 1e-4",
            ParamRule::ArduPilot { fixed_wing: false } => {
                "params as ArduPilot (copter/rover) stores them"
            }
            ParamRule::ArduPilot { fixed_wing: true } => "params as ArduPlane stores them",
        };
        format!("{home}, {params}, lat/lon to 1e-7°, altitude to 1 cm")
    }
}

/// A field of an item.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Field {
    /// The command.
    Command,
    /// The frame.
    Frame,
    /// Param 1–4 (the number).
    Param(u8),
    /// Latitude (param 5).
    Latitude,
    /// Longitude (param 6).
    Longitude,
    /// Altitude (param 7).
    Altitude,
    /// The autocontinue flag.
    Autocontinue,
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Command => write!(f, "command"),
            Field::Frame => write!(f, "frame"),
            Field::Param(n) => write!(f, "param {n}"),
            Field::Latitude => write!(f, "latitude"),
            Field::Longitude => write!(f, "longitude"),
            Field::Altitude => write!(f, "altitude"),
            Field::Autocontinue => write!(f, "autocontinue"),
        }
    }
}

/// One field that differs.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// The item.
    pub(crate) seq: u16,
    /// Its command as uploaded.
    command: Command,
    /// The field.
    pub(crate) field: Field,
    /// The value uploaded.
    sent: String,
    /// The value read back.
    got: String,
    /// Another value the rules would have accepted, with who would store it that way
    /// ("ArduCopter stores 3"), when the rules know one.
    alternative: Option<String>,
}

impl fmt::Display for Difference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "item {} ({}): {} uploaded {}, ",
            self.seq,
            self.command.name(),
            self.field,
            self.sent,
        )?;
        if let Some(alternative) = &self.alternative {
            write!(f, "{alternative}, ")?;
        }
        write!(f, "read back {}", self.got)
    }
}

/// The readback does not match.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// Items uploaded.
    sent_count: usize,
    /// Items read back.
    got_count: usize,
    /// The fields that differ, in item order.
    pub differences: Vec<Difference>,
    /// The mission checksums that differ (see [`compare_checksums`]): when the vehicle accepted
    /// the upload, and with the list read back.
    checksums: Option<(u32, u32)>,
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const SHOWN: usize = 5;
        let mut parts = Vec::new();
        if self.sent_count != self.got_count {
            parts.push(format!(
                "the vehicle holds {} items, {} were uploaded",
                self.got_count, self.sent_count
            ));
        }
        if let Some((accepted, read)) = self.checksums {
            parts.push(format!(
                "the vehicle reported mission checksum {accepted:#010x} when it accepted the \
                 upload and {read:#010x} with the list read back: its list changed in between"
            ));
        }
        parts.extend(self.differences.iter().take(SHOWN).map(|d| d.to_string()));
        if self.differences.len() > SHOWN {
            parts.push(format!(
                "and {} more differences",
                self.differences.len() - SHOWN
            ));
        }
        write!(f, "{}", parts.join("; "))
    }
}

/// What a successful comparison covered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VerifyReport {
    /// Items compared.
    pub items: usize,
    /// Params left out because the vehicle does not store them (ArduPilot rules).
    pub params_not_compared: usize,
    /// The rules, in words.
    pub rules: String,
    /// The vehicle's mission checksum, when it reported the same one at upload and readback.
    pub checksum: Option<u32>,
}

fn same_f32_exact(a: f32, b: f32) -> bool {
    (a.is_nan() && b.is_nan()) || a == b
}

fn same_f32_tolerant(a: f32, b: f32) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-4 * a.abs().max(1.0)
}

/// Who stores params by [`ParamRule::ArduPilot`], for mismatch messages.
fn ardupilot_name(fixed_wing: bool) -> &'static str {
    if fixed_wing {
        "ArduPlane"
    } else {
        "ArduCopter"
    }
}

/// The readback's position tolerance, for every list: latitude and longitude within 1e-7° (one
/// unit of the `_INT` encoding).
fn same_position(s: &MissionItem, g: &MissionItem) -> [bool; 2] {
    [
        (i64::from(s.lat_e7()) - i64::from(g.lat_e7())).abs() <= 1,
        (i64::from(s.lon_e7()) - i64::from(g.lon_e7())).abs() <= 1,
    ]
}

/// The readback's altitude tolerance, for every list: 1 cm, plus f32's rounding at high
/// altitudes.
fn same_alt(a: f32, b: f32) -> bool {
    (a.is_nan() && b.is_nan())
        || (f64::from(a) - f64::from(b)).abs() <= 0.01 + 1e-6 * f64::from(a.abs())
}

/// An item's latitude and longitude against the vehicle's copy ([`same_position`]).
fn compare_position(s: &MissionItem, g: &MissionItem, diff: &mut Diff<'_>) {
    let [same_lat, same_lon] = same_position(s, g);
    if !same_lat {
        diff(
            Field::Latitude,
            format!("{:.7}", s.lat_deg),
            format!("{:.7}", g.lat_deg),
            None,
        );
    }
    if !same_lon {
        diff(
            Field::Longitude,
            format!("{:.7}", s.lon_deg),
            format!("{:.7}", g.lon_deg),
            None,
        );
    }
}

/// A fence or rally item against ArduPilot's stored copy (see the module documentation); calls
/// `diff(field, sent, got, alternative)` for each difference and returns the params left out.
fn compare_stored_list(
    s: &MissionItem,
    g: &MissionItem,
    list: MissionList,
    diff: &mut Diff<'_>,
) -> usize {
    compare_position(s, g, diff);
    let (a, b) = (s.params[0], g.params[0]);
    let mut not_compared = 0;
    match (list, s.command.0) {
        // Polygon vertices: the vertex count, a uint8_t.
        (MissionList::Fence, 5001 | 5002) => {
            if !same_f32_exact(a, b) {
                diff(Field::Param(1), format!("{a}"), format!("{b}"), None);
            }
        }
        // Circles: the radius, a float (whole metres in older storage).
        (MissionList::Fence, 5003 | 5004) => {
            if !(same_f32_tolerant(a, b) || same_f32_exact(a.trunc(), b)) {
                diff(
                    Field::Param(1),
                    format!("{a} m"),
                    format!("{b} m"),
                    Some(format!("older ArduPilot stores {} m", a.trunc())),
                );
            }
        }
        (MissionList::Rally, _) => {
            if s.frame.canonical() != g.frame.canonical() {
                diff(
                    Field::Frame,
                    s.frame.0.to_string(),
                    g.frame.0.to_string(),
                    None,
                );
            }
            // RallyLocation::alt is an int16_t of metres: the float is truncated.
            let stored = s
                .alt_m
                .trunc()
                .clamp(f32::from(i16::MIN), f32::from(i16::MAX));
            if !(same_alt(s.alt_m, g.alt_m) || same_alt(stored, g.alt_m)) {
                diff(
                    Field::Altitude,
                    format!("{:.2} m", s.alt_m),
                    format!("{:.2} m", g.alt_m),
                    Some(format!("ArduPilot stores {stored} m")),
                );
            }
            not_compared += usize::from(!same_f32_exact(a, b));
        }
        _ => not_compared += usize::from(!same_f32_exact(a, b)),
    }
    not_compared
        + (1..4)
            .filter(|&i| !same_f32_exact(s.params[i], g.params[i]))
            .count()
}

/// Where an item's differences go: `diff(field, sent, got, alternative)`.
type Diff<'a> = dyn FnMut(Field, String, String, Option<String>) + 'a;

/// A mission item's frame, position and altitude against the vehicle's copy.
fn compare_location(s: &MissionItem, g: &MissionItem, ardupilot: bool, diff: &mut Diff<'_>) {
    let frame_sent = s.frame.canonical();
    let frame_got = g.frame.canonical();
    // ArduPilot stores a location sent in MISSION frame as absolute and reports GLOBAL; a vehicle
    // that keeps the frame as sent (our sim) is just as right.
    let same_frame = frame_sent == frame_got
        || (ardupilot && frame_sent == Frame::MISSION && frame_got == Frame::GLOBAL);
    if !same_frame {
        diff(
            Field::Frame,
            s.frame.0.to_string(),
            g.frame.0.to_string(),
            None,
        );
    }
    compare_position(s, g, diff);
    if !same_alt(s.alt_m, g.alt_m) {
        diff(
            Field::Altitude,
            format!("{:.2} m", s.alt_m),
            format!("{:.2} m", g.alt_m),
            None,
        );
    }
}

/// A mission item's four params against the vehicle's copy, by the rules; returns the params
/// the rules leave out (stored in a way we cannot predict).
fn compare_params(
    s: &MissionItem,
    g: &MissionItem,
    rules: &CompareRules,
    diff: &mut Diff<'_>,
) -> usize {
    let mut not_compared = 0;
    for i in 0..4 {
        let (a, b) = (s.params[i], g.params[i]);
        // A readback identical to what was sent is right under every rule: a vehicle that
        // heartbeats as ArduPilot may still keep params exactly as sent.
        if same_f32_exact(a, b) {
            continue;
        }
        let (same, alternative) = match rules.params {
            ParamRule::Exact => (false, None),
            ParamRule::Tolerant => (same_f32_tolerant(a, b), None),
            ParamRule::ArduPilot { fixed_wing } => {
                match stored_param(s.command.0, i, a, fixed_wing) {
                    Some(expected) => (
                        same_f32_tolerant(a, b) || same_f32_tolerant(expected, b),
                        Some(format!("{} stores {expected}", ardupilot_name(fixed_wing))),
                    ),
                    None => {
                        not_compared += 1;
                        (true, None)
                    }
                }
            }
        };
        if !same {
            diff(
                Field::Param(i as u8 + 1),
                format!("{a}"),
                format!("{b}"),
                alternative,
            );
        }
    }
    not_compared
}

/// One item against the vehicle's copy; returns the params the rules leave out.
fn compare_item(
    s: &MissionItem,
    g: &MissionItem,
    rules: &CompareRules,
    diff: &mut Diff<'_>,
) -> usize {
    if s.command != g.command {
        diff(Field::Command, s.command.name(), g.command.name(), None);
        return 0;
    }
    if s.seq == 0 && rules.home == HomeRule::CommandOnly && rules.list.has_home() {
        return 0;
    }
    let ardupilot = rules.stores_as_ardupilot();
    if ardupilot && rules.list != MissionList::Mission {
        return compare_stored_list(s, g, rules.list, diff);
    }
    if !ardupilot || stores_location(s.command.0) {
        compare_location(s, g, ardupilot, diff);
    }
    let not_compared = compare_params(s, g, rules, diff);
    if rules.autocontinue && s.autocontinue != g.autocontinue {
        diff(
            Field::Autocontinue,
            s.autocontinue.to_string(),
            g.autocontinue.to_string(),
            None,
        );
    }
    not_compared
}

/// Compares a list as uploaded with the vehicle's copy (the list is the rules' `CompareRules::list`).
pub fn compare(
    sent: &[MissionItem],
    got: &[MissionItem],
    rules: &CompareRules,
) -> Result<VerifyReport, Mismatch> {
    let mut differences = Vec::new();
    let mut params_not_compared = 0;
    for (s, g) in sent.iter().zip(got) {
        let mut diff = |field: Field, sent: String, got: String, alternative: Option<String>| {
            differences.push(Difference {
                seq: s.seq,
                command: s.command,
                field,
                sent,
                got,
                alternative,
            })
        };
        params_not_compared += compare_item(s, g, rules, &mut diff);
    }
    if differences.is_empty() && sent.len() == got.len() {
        Ok(VerifyReport {
            items: sent.len(),
            params_not_compared,
            rules: rules.describe(),
            checksum: None,
        })
    } else {
        Err(Mismatch {
            sent_count: sent.len(),
            got_count: got.len(),
            differences,
            checksums: None,
        })
    }
}

/// Adds the vehicle's mission checksums to a comparison: `accepted` from the MISSION_ACK that
/// accepted the upload, `read` from the MISSION_COUNT of the readback (MAVLink's `opaque_id`;
/// PX4 reports a CRC32 of the stored list, ArduPilot and the sim 0, "none"). Where both are
/// reported they must be equal, or the list read back is not the one the upload stored (another
/// ground station replaced it in between), however alike the items look.
pub(crate) fn compare_checksums(
    verdict: Result<VerifyReport, Mismatch>,
    accepted: u32,
    read: u32,
    sent_count: usize,
) -> Result<VerifyReport, Mismatch> {
    if accepted == 0 || read == 0 {
        return verdict;
    }
    match verdict {
        Ok(report) if accepted == read => Ok(VerifyReport {
            checksum: Some(read),
            ..report
        }),
        Ok(report) => Err(Mismatch {
            sent_count,
            got_count: report.items,
            differences: Vec::new(),
            checksums: Some((accepted, read)),
        }),
        Err(mismatch) if accepted != read => Err(Mismatch {
            checksums: Some((accepted, read)),
            ..mismatch
        }),
        Err(mismatch) => Err(mismatch),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::testutil::{fence, mission, rally};

    /// A fence item as ArduPilot reports it: frame 0, altitude 0, params 2–4 zero.
    fn as_ardupilot_fence(items: &[MissionItem]) -> Vec<MissionItem> {
        items
            .iter()
            .map(|i| MissionItem {
                frame: Frame::GLOBAL,
                alt_m: 0.0,
                params: [i.params[0], 0.0, 0.0, 0.0],
                autocontinue: false,
                ..i.clone()
            })
            .collect()
    }

    #[test]
    fn a_fence_is_compared_as_ardupilot_stores_it() {
        let mut sent = fence();
        for item in &mut sent {
            item.frame = Frame::GLOBAL_RELATIVE_ALT;
            item.alt_m = 25.0;
            item.params[2] = 7.0;
        }
        let rules = CompareRules::ardupilot(false).for_list(MissionList::Fence);
        let got = as_ardupilot_fence(&sent);
        let report = compare(&sent, &got, &rules).unwrap();
        assert_eq!(report.items, sent.len());
        assert!(report.rules.contains("fence"), "{}", report.rules);
        // Exact rules see the lost frame and altitude.
        assert!(compare(
            &sent,
            &got,
            &CompareRules::exact().for_list(MissionList::Fence)
        )
        .is_err());
        // Seq 0 is no home: a moved first vertex is caught.
        let mut moved = got.clone();
        moved[0].lat_deg += 1e-5;
        let err = compare(&sent, &moved, &rules).unwrap_err().to_string();
        assert!(
            err.contains("item 0 (NAV_FENCE_POLYGON_VERTEX_INCLUSION): latitude"),
            "{err}"
        );
        // A wrong vertex count and a wrong radius are caught; a truncated radius is not wrong.
        let mut bad = got.clone();
        bad[4].params[0] = 4.0;
        bad[7].params[0] = 12.0;
        let err = compare(&sent, &bad, &rules).unwrap_err();
        assert_eq!(err.differences.len(), 2, "{err}");
        let mut sent_frac = sent.clone();
        sent_frac[7].params[0] = 30.6;
        assert!(compare(&sent_frac, &got, &rules).is_ok());
        assert!(compare(&sent_frac, &bad, &rules).is_err());
    }

    #[test]
    fn rally_points_keep_whole_metres_and_their_frame() {
        let mut sent = rally();
        sent[0].alt_m = 40.7;
        sent[1].params = [1.0, 2.0, 3.0, 4.0];
        let rules = CompareRules::ardupilot(false).for_list(MissionList::Rally);
        let mut got = sent.clone();
        got[0].alt_m = 40.0;
        got[1].params = [0.0; 4];
        let report = compare(&sent, &got, &rules).unwrap();
        assert_eq!(report.params_not_compared, 4);
        got[0].alt_m = 39.0;
        got[1].frame = Frame::GLOBAL;
        let err = compare(&sent, &got, &rules).unwrap_err().to_string();
        assert!(
            err.contains("altitude uploaded 40.70 m, ArduPilot stores 40 m, read back 39.00 m"),
            "{err}"
        );
        assert!(err.contains("item 1 (NAV_RALLY_POINT): frame"), "{err}");
    }

    #[test]
    fn identical_missions_match_under_every_rule() {
        let m = mission(10);
        for rules in [
            CompareRules::exact(),
            CompareRules::generic(),
            CompareRules::ardupilot(false),
            CompareRules::ardupilot(true),
        ] {
            assert_eq!(compare(&m, &m, &rules).unwrap().items, 10);
        }
    }

    #[test]
    fn a_mismatch_names_the_item_and_the_field() {
        let sent = mission(5);
        let mut got = sent.clone();
        got[3].lat_deg += 2e-7;
        got[4].alt_m += 0.02;
        let err = compare(&sent, &got, &CompareRules::exact()).unwrap_err();
        assert_eq!(err.differences.len(), 2);
        let text = err.to_string();
        assert!(text.contains("item 3 (NAV_WAYPOINT): latitude"), "{text}");
        assert!(text.contains("item 4 (NAV_WAYPOINT): altitude"), "{text}");
    }

    #[test]
    fn tolerances_are_one_e7_unit_and_one_centimetre() {
        let sent = mission(3);
        let mut got = sent.clone();
        got[1].lat_deg += 1e-7;
        got[2].alt_m += 0.009;
        assert!(compare(&sent, &got, &CompareRules::exact()).is_ok());
        // Just past each: two units of 1e-7°, 1.2 cm (the f32 allowance at these altitudes is
        // 0.1 mm).
        let mut lat = sent.clone();
        lat[1].lat_deg += 2e-7;
        let m = compare(&sent, &lat, &CompareRules::exact()).unwrap_err();
        assert_eq!(m.differences[0].field, Field::Latitude, "{m}");
        let mut alt = sent.clone();
        alt[2].alt_m += 0.012;
        let m = compare(&sent, &alt, &CompareRules::exact()).unwrap_err();
        assert_eq!(m.differences[0].field, Field::Altitude, "{m}");
        // The fence and rally rules use the same tolerances.
        let rally_sent = rally();
        let mut rally_got = rally_sent.clone();
        rally_got[1].lat_deg += 2e-7;
        let rules = CompareRules::ardupilot(false).for_list(MissionList::Rally);
        assert!(compare(&rally_sent, &rally_got, &rules).is_err());
    }

    #[test]
    fn int_frames_equal_their_twins_and_counts_must_match() {
        let sent = mission(3);
        let mut got = sent.clone();
        got[1].frame = Frame::GLOBAL_RELATIVE_ALT_INT;
        assert!(compare(&sent, &got, &CompareRules::exact()).is_ok());
        got[2].frame = Frame::GLOBAL_TERRAIN_ALT;
        assert!(compare(&sent, &got, &CompareRules::exact()).is_err());
        let err = compare(&sent, &sent[..2], &CompareRules::exact()).unwrap_err();
        assert!(err.to_string().contains("holds 2 items, 3 were uploaded"));
    }

    #[test]
    fn ardupilot_home_is_compared_by_command_only() {
        let sent = mission(3);
        let mut got = sent.clone();
        got[0].lat_deg = -35.363_261_9;
        got[0].alt_m = 584.0;
        assert!(compare(&sent, &got, &CompareRules::ardupilot(false)).is_ok());
        assert!(compare(&sent, &got, &CompareRules::exact()).is_err());
        got[0].command = Command::NAV_TAKEOFF;
        assert!(compare(&sent, &got, &CompareRules::ardupilot(false)).is_err());
    }

    #[test]
    fn ardupilot_params_are_compared_as_stored() {
        let mut sent = mission(4);
        // Copter keeps NAV_WAYPOINT's hold time in whole seconds and drops the radius and yaw.
        sent[1].params = [2.7, 3.0, 0.0, 90.0];
        sent[2].command = Command::DO_CHANGE_SPEED;
        sent[2].frame = Frame::MISSION;
        sent[2].params = [1.0, 7.5, -1.0, 0.0];
        let mut got = sent.clone();
        got[1].params = [2.0, 0.0, 0.0, 0.0];
        got[1].autocontinue = true;
        // DO_CHANGE_SPEED comes back without a position, frame 0.
        got[2].frame = Frame::GLOBAL;
        got[2].lat_deg = 0.0;
        got[2].lon_deg = 0.0;
        got[2].alt_m = 0.0;
        assert!(compare(&sent, &got, &CompareRules::ardupilot(false)).is_ok());
        assert!(compare(&sent, &got, &CompareRules::generic()).is_err());
        // But a speed that changed is caught.
        got[2].params[1] = 5.0;
        let err = compare(&sent, &got, &CompareRules::ardupilot(false)).unwrap_err();
        assert!(
            err.to_string()
                .contains("item 2 (DO_CHANGE_SPEED): param 2"),
            "{err}"
        );
    }

    /// Issue 23's false "verified": ArduPilot keeps these params exactly, so a vehicle that
    /// reads back another value holds another mission.
    #[test]
    fn a_kept_param_read_back_changed_is_a_mismatch_under_the_ardupilot_rules() {
        for (command, index, sent, got) in [
            (19, 0, 129.0, 29.0), // NAV_LOITER_TIME seconds
            (18, 0, 3.0, 2.0),    // NAV_LOITER_TURNS turns
            (177, 0, 3.0, 2.0),   // DO_JUMP target
            (177, 1, 5.0, 1.0),   // DO_JUMP repeat count
            (112, 0, 12.0, 2.0),  // CONDITION_DELAY seconds
            (183, 0, 9.0, 8.0),   // DO_SET_SERVO channel
            (183, 1, 1900.0, 1100.0),
        ] {
            let mut items = mission(3);
            items[1].command = Command(command);
            items[1].params = [0.0; 4];
            items[1].params[index] = sent;
            let mut back = items.clone();
            back[1].params[index] = got;
            let err = compare(&items, &back, &CompareRules::ardupilot(false)).expect_err(&format!(
                "command {command} p{} {sent} read back {got}",
                index + 1
            ));
            assert!(
                err.to_string()
                    .contains(&format!("param {} uploaded {sent}", index + 1)),
                "{err}"
            );
            assert!(compare(&items, &items, &CompareRules::ardupilot(false)).is_ok());
        }
    }

    /// ArduPilot stores no frame or position for NAV_RETURN_TO_LAUNCH: uploaded in frame 3, it
    /// reads back in frame 0 at 0, 0, 0, and that is the same mission.
    #[test]
    fn rtl_in_a_relative_frame_verifies_against_ardupilots_frame_0() {
        let mut sent = mission(3);
        sent[2].command = Command::NAV_RETURN_TO_LAUNCH;
        sent[2].frame = Frame::GLOBAL_RELATIVE_ALT;
        let mut got = sent.clone();
        got[2].frame = Frame::GLOBAL;
        got[2].lat_deg = 0.0;
        got[2].lon_deg = 0.0;
        got[2].alt_m = 0.0;
        assert!(compare(&sent, &got, &CompareRules::ardupilot(false)).is_ok());
        assert!(compare(&sent, &got, &CompareRules::generic()).is_err());
    }

    #[test]
    fn an_exact_copy_verifies_under_every_rule_and_storage_rules_are_an_alternative() {
        let mut sent = mission(3);
        // A 3.5 s hold: ArduCopter keeps 3, a vehicle that stores what it gets keeps 3.5.
        sent[1].params = [3.5, 2.0, 0.0, 45.0];
        for rules in [
            CompareRules::exact(),
            CompareRules::generic(),
            CompareRules::ardupilot(false),
            CompareRules::ardupilot(true),
        ] {
            assert!(compare(&sent, &sent, &rules).is_ok(), "{rules:?}");
        }
        let mut stored = sent.clone();
        stored[1].params = [3.0, 0.0, 0.0, 0.0];
        assert!(compare(&sent, &stored, &CompareRules::ardupilot(false)).is_ok());
        let mut wrong = sent.clone();
        wrong[1].params[0] = 2.0;
        let err = compare(&sent, &wrong, &CompareRules::ardupilot(false)).unwrap_err();
        assert!(
            err.to_string().contains(
                "item 1 (NAV_WAYPOINT): param 1 uploaded 3.5, ArduCopter stores 3, read back 2"
            ),
            "{err}"
        );
    }

    #[test]
    fn command_names_come_from_the_dialect() {
        let sent = mission(2);
        let mut got = sent.clone();
        got[1].command = Command(19);
        let err = compare(&sent, &got, &CompareRules::exact()).unwrap_err();
        assert!(
            err.to_string().contains("read back NAV_LOITER_TIME"),
            "{err}"
        );
        assert!(!err.to_string().contains("MAV_CMD_19"), "{err}");
    }

    #[test]
    fn rules_follow_the_autopilot() {
        assert_eq!(
            CompareRules::for_autopilot(3, 2),
            CompareRules::ardupilot(false)
        );
        assert_eq!(
            CompareRules::for_autopilot(3, 1),
            CompareRules::ardupilot(true)
        );
        assert_eq!(CompareRules::for_autopilot(12, 2), CompareRules::generic());
    }

    #[test]
    fn reported_checksums_must_agree() {
        let items = mission(4);
        let same = || compare(&items, &items, &CompareRules::exact());
        // None reported (ArduPilot): the items decide.
        assert!(compare_checksums(same(), 0, 0, 4).is_ok());
        assert!(compare_checksums(same(), 0x1234, 0, 4).is_ok());
        // Equal: verified, and said.
        let report = compare_checksums(same(), 0xdead_beef, 0xdead_beef, 4).unwrap();
        assert_eq!(report.checksum, Some(0xdead_beef));
        // One bit apart: the list read back is not the one accepted, whatever the items say.
        let err = compare_checksums(same(), 0xdead_beef, 0xdead_beee, 4).unwrap_err();
        assert_eq!(err.checksums, Some((0xdead_beef, 0xdead_beee)));
        assert!(err.to_string().contains("0xdeadbeef"), "{err}");
        assert!(err.to_string().contains("changed in between"), "{err}");
    }
}
