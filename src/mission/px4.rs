//! What a PX4 would refuse, store but not use, or fly other than planned of a mission: every PX4
//! rule in one list, decided from PX4's parameters, which [`crate::link::preflight`] reads over
//! the link before an upload, and which `antplan check --autopilot px4` and `antplan export
//! --autopilot px4` take from PX4's defaults (or the values given) before any link exists.
//!
//! Each rule is decided in one function, in the module that owns its subject:
//!
//! * items PX4 refuses whatever its parameters (`unsupported_items`, here): frames other than
//!   GLOBAL, GLOBAL_RELATIVE_ALT and MISSION (the terrain frame is UNSUPPORTED_FRAME, and PX4
//!   sends no TERRAIN_REQUEST), and the commands it answers UNSUPPORTED (LOITER_TURNS,
//!   SPLINE_WAYPOINT, CONDITION_YAW, DO_SET_SERVO), as PX4 SIH of August 2026 answers them;
//! * legs steeper than it climbs or descends at its cruise speed
//!   (`crate::mission::slope::steep_item_legs`);
//! * its fence rules ([`crate::mission::fence::px4::refusals`]);
//! * waypoints it would miss at their acceptance radius
//!   (`crate::mission::acceptance::px4_would_miss`).

use super::acceptance::{px4_would_miss, MissedWaypoints, Px4Acceptance};
use super::fence::px4::{self as px4_fence, Px4FenceRefusal};
use super::fence::FencePlan;
use super::slope::{steep_item_legs, SlopeLimits, SteepLeg};
use super::{Command, Frame, MissionItem};

/// The mission commands PX4 answers MAV_MISSION_UNSUPPORTED (measured on PX4 SIH of August
/// 2026): NAV_LOITER_TURNS (18), NAV_SPLINE_WAYPOINT (82), CONDITION_YAW (115), DO_SET_SERVO (183).
pub const UNSUPPORTED_COMMANDS: [Command; 4] =
    [Command(18), Command(82), Command(115), Command(183)];

/// PX4's defaults of the parameters its rules read (PX4 main of August 2026).
pub(crate) mod defaults {
    /// `MPC_XY_CRUISE`, m/s.
    pub(crate) const MPC_XY_CRUISE_M_S: f64 = 5.0;
    /// `MPC_Z_V_AUTO_UP`, m/s.
    pub(crate) const MPC_Z_V_AUTO_UP_M_S: f64 = 3.0;
    /// `MPC_Z_V_AUTO_DN`, m/s.
    pub(crate) const MPC_Z_V_AUTO_DN_M_S: f64 = 1.5;
    /// `NAV_ACC_RAD`, metres.
    pub(crate) const NAV_ACC_RAD_M: f64 = super::px4_fence::DEFAULT_NAV_ACC_RAD_M;
    /// `NAV_MC_ALT_RAD`, metres.
    pub(crate) const NAV_MC_ALT_RAD_M: f64 = 0.8;
}

/// The parameters PX4's rules need; `None` where they are not known (not readable over the
/// link): that rule is then left undone, except the fence margin, which takes 2 ×
/// `defaults::NAV_ACC_RAD_M`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4Params {
    /// `MPC_XY_CRUISE`, `MPC_Z_V_AUTO_UP`, `MPC_Z_V_AUTO_DN` (m/s).
    pub(crate) speeds: Option<SlopeLimits>,
    /// `NAV_ACC_RAD` and `NAV_MC_ALT_RAD` (metres).
    pub(crate) acceptance: Option<Px4Acceptance>,
}

/// PX4's default speeds ([`defaults`]).
const DEFAULT_SPEEDS: SlopeLimits = SlopeLimits {
    horizontal_m_s: defaults::MPC_XY_CRUISE_M_S,
    climb_m_s: defaults::MPC_Z_V_AUTO_UP_M_S,
    descent_m_s: defaults::MPC_Z_V_AUTO_DN_M_S,
};

/// PX4's default acceptance ([`defaults`]).
const DEFAULT_ACCEPTANCE: Px4Acceptance = Px4Acceptance {
    nav_acc_rad_m: defaults::NAV_ACC_RAD_M,
    nav_mc_alt_rad_m: defaults::NAV_MC_ALT_RAD_M,
};

impl Px4Params {
    /// PX4's own defaults (`defaults`): what a PX4 nobody has tuned does.
    pub const DEFAULTS: Px4Params = Px4Params {
        speeds: Some(DEFAULT_SPEEDS),
        acceptance: Some(DEFAULT_ACCEPTANCE),
    };

    /// The parameter names this module reads, in the order of [`Px4Params::set`]'s names.
    const NAMES: [&'static str; 5] = [
        "MPC_XY_CRUISE",
        "MPC_Z_V_AUTO_UP",
        "MPC_Z_V_AUTO_DN",
        "NAV_ACC_RAD",
        "NAV_MC_ALT_RAD",
    ];

    /// Sets the parameter `name` (one of `Px4Params::NAMES`, in PX4's units) to `value`; an
    /// unknown name is an error that lists the known ones. A parameter of a group not yet known
    /// starts the group from PX4's defaults.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), String> {
        let speeds = self.speeds.get_or_insert(DEFAULT_SPEEDS);
        let acceptance = self.acceptance.get_or_insert(DEFAULT_ACCEPTANCE);
        match name {
            "MPC_XY_CRUISE" => speeds.horizontal_m_s = value,
            "MPC_Z_V_AUTO_UP" => speeds.climb_m_s = value,
            "MPC_Z_V_AUTO_DN" => speeds.descent_m_s = value,
            "NAV_ACC_RAD" => acceptance.nav_acc_rad_m = value,
            "NAV_MC_ALT_RAD" => acceptance.nav_mc_alt_rad_m = value,
            _ => {
                return Err(format!(
                    "`{name}` is not a parameter PX4's rules read (known: {})",
                    Px4Params::NAMES.join(", ")
                ))
            }
        }
        Ok(())
    }

    /// The margin PX4 keeps a multicopter inside an inclusion fence, from `NAV_ACC_RAD` (its
    /// default where unknown).
    fn nav_acc_rad_m(&self) -> f64 {
        self.acceptance
            .map_or(defaults::NAV_ACC_RAD_M, |a| a.nav_acc_rad_m)
    }
}

/// What of an item PX4 refuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Unsupported {
    /// A frame other than GLOBAL, GLOBAL_RELATIVE_ALT, MISSION (and the two `_INT` forms).
    Frame(Frame),
    /// A command of [`UNSUPPORTED_COMMANDS`].
    Command(Command),
}

/// Items PX4 refuses for the same reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnsupportedItems {
    /// What PX4 refuses of them.
    what: Unsupported,
    /// Their seqs in the file (0 = home), in order.
    seqs: Vec<u16>,
}

impl std::fmt::Display for UnsupportedItems {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let shown: Vec<String> = self.seqs.iter().take(8).map(u16::to_string).collect();
        let more = if self.seqs.len() > shown.len() {
            format!(", ... ({} items)", self.seqs.len())
        } else {
            String::new()
        };
        write!(f, "seq {}{more}: ", shown.join(", "))?;
        match self.what {
            Unsupported::Frame(frame) if frame.canonical() == Frame::GLOBAL_TERRAIN_ALT => write!(
                f,
                "frame {} (terrain-relative): PX4 refuses it (UNSUPPORTED_FRAME) and answers no \
                 terrain; plan with `altitude: {{mode: amsl}}` or `relative`",
                frame.0
            ),
            Unsupported::Frame(frame) => write!(
                f,
                "frame {}: PX4 takes only GLOBAL, GLOBAL_RELATIVE_ALT and MISSION \
                 (UNSUPPORTED_FRAME)",
                frame.0
            ),
            Unsupported::Command(command) => write!(
                f,
                "{} ({}): PX4 answers UNSUPPORTED",
                command.name(),
                command.0
            ),
        }
    }
}

/// Why a PX4 would not fly a mission as planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Px4Refusal {
    /// Items PX4 refuses whatever its parameters.
    #[error("{} item(s) PX4 refuses: {}", .0.iter().map(|u| u.seqs.len()).sum::<usize>(), join(.0))]
    Unsupported(Vec<UnsupportedItems>),
    /// Legs steeper than it flies at its cruise speed.
    #[error(
        "{} leg(s) steeper than it flies (MPC_XY_CRUISE {}, MPC_Z_V_AUTO_UP {}, MPC_Z_V_AUTO_DN {} \
         m/s): {}; PX4 would reach such a waypoint outside its NAV_MC_ALT_RAD and fly on past it \
         (plan the mission with these speeds in its `speeds:`)",
        .legs.len(),
        .speeds.horizontal_m_s,
        .speeds.climb_m_s,
        .speeds.descent_m_s,
        join(.legs)
    )]
    Steep {
        /// The vehicle's speeds.
        speeds: SlopeLimits,
        /// The legs.
        legs: Vec<SteepLeg>,
    },
    /// A fence or rally list it would refuse or store but not use.
    #[error("{0}")]
    Fence(Px4FenceRefusal),
    /// Waypoints it would miss at their acceptance radius.
    #[error("{0}")]
    Missed(MissedWaypoints),
}

fn join<T: std::fmt::Display>(xs: &[T]) -> String {
    xs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// What PX4 refuses of one item, the one place it is decided: its frame first (PX4's
/// UNSUPPORTED_FRAME: only GLOBAL, GLOBAL_RELATIVE_ALT, MISSION and the two `_INT` forms), then
/// its command ([`UNSUPPORTED_COMMANDS`]: UNSUPPORTED). The simulated vehicle's PX4 personality
/// answers by this rule, and the PX4 tier compares it with PX4's own answers.
pub(crate) fn refused(item: &MissionItem) -> Vec<Unsupported> {
    let mut out = Vec::new();
    let frame_ok = matches!(
        item.frame.canonical(),
        Frame::GLOBAL | Frame::GLOBAL_RELATIVE_ALT | Frame::MISSION
    );
    if !frame_ok {
        out.push(Unsupported::Frame(item.frame));
    }
    if UNSUPPORTED_COMMANDS.contains(&item.command) {
        out.push(Unsupported::Command(item.command));
    }
    out
}

/// The items of `items` (seq 0 = home) that PX4 refuses ([`refused`]), grouped by what it
/// refuses, in order of the first. Home's frame is not checked: PX4 is sent no home item.
fn unsupported_items(items: &[MissionItem]) -> Vec<UnsupportedItems> {
    let mut out: Vec<UnsupportedItems> = Vec::new();
    let mut add = |what: Unsupported, seq: u16| match out.iter_mut().find(|u| u.what == what) {
        Some(u) => u.seqs.push(seq),
        None => out.push(UnsupportedItems {
            what,
            seqs: vec![seq],
        }),
    };
    for it in items.iter().skip(1) {
        for what in refused(it) {
            add(what, it.seq);
        }
    }
    out
}

/// Every PX4 rule for `items` (seq 0 = home) and, when given, the mission's `fence`, with the
/// vehicle's `params`: empty when a PX4 with those parameters flies the mission as planned.
pub fn refusals(
    items: &[MissionItem],
    fence: Option<&FencePlan>,
    params: &Px4Params,
) -> Vec<Px4Refusal> {
    let mut out = Vec::new();
    let unsupported = unsupported_items(items);
    if !unsupported.is_empty() {
        out.push(Px4Refusal::Unsupported(unsupported));
    }
    if let Some(speeds) = params.speeds {
        let legs = steep_item_legs(items, speeds);
        if !legs.is_empty() {
            out.push(Px4Refusal::Steep { speeds, legs });
        }
    }
    if let Some(plan) = fence {
        let home = super::import::home_of(items);
        let legs = px4_fence::path_legs(items);
        out.extend(
            px4_fence::refusals(plan, home, &legs, params.nav_acc_rad_m())
                .into_iter()
                .map(Px4Refusal::Fence),
        );
    }
    if let Some(acceptance) = params.acceptance {
        out.extend(px4_would_miss(items, acceptance).map(Px4Refusal::Missed));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(seq: u16, frame: Frame, command: Command) -> MissionItem {
        MissionItem {
            seq,
            frame,
            command,
            current: false,
            autocontinue: true,
            params: [0.0, 10.0, 0.0, 0.0],
            lat_deg: 47.3977 + f64::from(seq) * 1e-3,
            lon_deg: 8.5457,
            alt_m: 450.0,
        }
    }

    fn home() -> MissionItem {
        MissionItem::home(47.3977, 8.5457, 420.0)
    }

    #[test]
    fn only_global_relative_and_mission_frames_pass() {
        for (frame, refused) in [
            (Frame::GLOBAL, false),
            (Frame::GLOBAL_INT, false),
            (Frame::GLOBAL_RELATIVE_ALT, false),
            (Frame::GLOBAL_RELATIVE_ALT_INT, false),
            (Frame::MISSION, false),
            (Frame::GLOBAL_TERRAIN_ALT, true),
            (Frame::GLOBAL_TERRAIN_ALT_INT, true),
            (Frame(1), true),
        ] {
            let items = [home(), item(1, frame, Command::NAV_WAYPOINT)];
            let got = unsupported_items(&items);
            assert_eq!(!got.is_empty(), refused, "frame {frame:?}: {got:?}");
        }
    }

    #[test]
    fn each_unsupported_command_is_refused_and_its_neighbours_are_not() {
        for c in UNSUPPORTED_COMMANDS {
            let items = [home(), item(1, Frame::GLOBAL, c)];
            assert_eq!(
                unsupported_items(&items),
                [UnsupportedItems {
                    what: Unsupported::Command(c),
                    seqs: vec![1],
                }]
            );
            let next = Command(c.0 + 1);
            assert!(unsupported_items(&[home(), item(1, Frame::GLOBAL, next)]).is_empty());
        }
        let loiter = item(1, Frame::GLOBAL, Command(18));
        assert_eq!(
            unsupported_items(&[home(), loiter])[0].to_string(),
            "seq 1: NAV_LOITER_TURNS (18): PX4 answers UNSUPPORTED"
        );
        // Grouped by what is refused, each with its seqs, in order.
        let terrain = |seq| item(seq, Frame::GLOBAL_TERRAIN_ALT, Command::NAV_WAYPOINT);
        let items = [
            home(),
            terrain(1),
            item(2, Frame::GLOBAL, Command(18)),
            terrain(3),
        ];
        let got = unsupported_items(&items);
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(got[0].seqs, [1, 3]);
        assert!(got[0]
            .to_string()
            .starts_with("seq 1, 3: frame 10 (terrain-relative)"));
        assert_eq!(got[1].seqs, [2]);
    }

    #[test]
    fn home_is_not_checked_it_is_not_sent() {
        let mut h = home();
        h.frame = Frame::GLOBAL_TERRAIN_ALT;
        assert!(unsupported_items(&[h]).is_empty());
    }

    #[test]
    fn the_defaults_refuse_a_two_metre_radius_and_a_set_nav_mc_alt_rad_lifts_it() {
        let mut wp = item(1, Frame::GLOBAL, Command::NAV_WAYPOINT);
        wp.params[1] = 2.0;
        wp.alt_m = 420.0;
        let items = [home(), wp];
        let got = refusals(&items, None, &Px4Params::DEFAULTS);
        assert!(matches!(got.as_slice(), [Px4Refusal::Missed(_)]), "{got:?}");
        let mut params = Px4Params::DEFAULTS;
        params.set("NAV_MC_ALT_RAD", 8.0).unwrap();
        assert!(refusals(&items, None, &params).is_empty());
        assert!(params
            .set("NAV_RADIUS", 1.0)
            .unwrap_err()
            .contains("known: MPC_XY_CRUISE"));
    }

    #[test]
    fn unknown_parameters_leave_their_rules_undone() {
        let mut low = item(1, Frame::GLOBAL, Command::NAV_WAYPOINT);
        low.params[1] = 2.0;
        let mut high = item(2, Frame::GLOBAL, Command::NAV_WAYPOINT);
        high.params[1] = 2.0;
        high.alt_m = 930.0; // 480 m up over 111 m: steep for any PX4
        let items = [home(), low, high];
        let unknown = Px4Params {
            speeds: None,
            acceptance: None,
        };
        assert!(refusals(&items, None, &unknown).is_empty());
        let got = refusals(&items, None, &Px4Params::DEFAULTS);
        assert!(
            matches!(
                got.as_slice(),
                [Px4Refusal::Steep { .. }, Px4Refusal::Missed(_)]
            ),
            "{got:?}"
        );
        assert!(
            got[0].to_string().contains("MPC_Z_V_AUTO_UP 3"),
            "{}",
            got[0]
        );
    }
}
