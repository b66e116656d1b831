//! `--autopilot` and `--param` of `antplan check` and `antplan export`: what an autopilot would
//! refuse or fly other than planned, said before any link exists (the same rules `antplan upload`
//! applies with the parameters it reads from the vehicle: [`antplan::mission::px4`]).

use antplan::mission::fence::FencePlan;
use antplan::mission::px4::{self, Px4Params, Px4Refusal};
use antplan::mission::MissionItem;
use anyhow::{bail, Context};

/// The autopilots whose rules are known without a link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Autopilot {
    /// PX4: the items it refuses, legs steeper than it flies, its fence rules and the waypoints it
    /// would miss.
    Px4,
}

/// The autopilot to check for, and its parameters where they are not its defaults.
#[derive(Debug, Clone, clap::Args)]
pub struct AutopilotArgs {
    /// Also say what this autopilot would refuse, store but not use, or fly other than planned,
    /// with its default parameters or those given by --param (px4: the checks `upload` makes on a
    /// PX4 with the parameters it reads from it).
    #[arg(long, value_enum, value_name = "AUTOPILOT")]
    pub autopilot: Option<Autopilot>,
    /// One of the vehicle's parameters, where it is not the autopilot's default, NAME=VALUE in the
    /// autopilot's units (px4: MPC_XY_CRUISE, MPC_Z_V_AUTO_UP, MPC_Z_V_AUTO_DN in m/s,
    /// NAV_ACC_RAD, NAV_MC_ALT_RAD in m); repeat for several.
    #[arg(long = "param", value_name = "NAME=VALUE", requires = "autopilot")]
    pub params: Vec<String>,
}

/// What the autopilot of `--autopilot` would refuse, and the parameters taken.
pub struct AutopilotFindings {
    /// The autopilot and its parameters, described (`PX4 (defaults; NAV_MC_ALT_RAD 8)`).
    pub vehicle: String,
    /// Every rule the mission breaks; empty when it flies as planned.
    pub refusals: Vec<Px4Refusal>,
}

impl AutopilotArgs {
    /// The PX4 parameters of `--param` over PX4's defaults; an error names a bad one.
    fn px4_params(&self) -> anyhow::Result<Px4Params> {
        let mut params = Px4Params::DEFAULTS;
        for p in &self.params {
            let (name, value) = p
                .split_once('=')
                .with_context(|| format!("--param {p}: give NAME=VALUE, e.g. NAV_MC_ALT_RAD=8"))?;
            let value: f64 = value
                .trim()
                .parse()
                .with_context(|| format!("--param {p}: `{value}` is not a number"))?;
            if !(value.is_finite() && value > 0.0 && value <= 1000.0) {
                bail!("--param {p}: must be within 0 < VALUE ≤ 1000");
            }
            params
                .set(name.trim(), value)
                .map_err(|e| anyhow::anyhow!("--param {p}: {e}"))?;
        }
        Ok(params)
    }

    /// The MAV_AUTOPILOT of `--autopilot` (PX4: 12), for a `.plan`'s `firmwareType`.
    pub fn firmware_type(&self) -> Option<u8> {
        self.autopilot.map(|Autopilot::Px4| 12)
    }

    /// Checks `--param` before any work starts (a bad one is an error, exit status 2).
    pub fn validate(&self) -> anyhow::Result<()> {
        self.px4_params().map(|_| ())
    }

    /// The rules of `--autopilot` for `items` (seq 0 = home) and `fence`; `None` without it.
    pub fn check(
        &self,
        items: &[MissionItem],
        fence: Option<&FencePlan>,
    ) -> anyhow::Result<Option<AutopilotFindings>> {
        let Some(Autopilot::Px4) = self.autopilot else {
            return Ok(None);
        };
        let params = self.px4_params()?;
        let given = if self.params.is_empty() {
            "its default parameters".to_string()
        } else {
            format!("its defaults but {}", self.params.join(", "))
        };
        Ok(Some(AutopilotFindings {
            vehicle: format!("PX4 with {given}"),
            refusals: px4::refusals(items, fence, &params),
        }))
    }
}

impl AutopilotFindings {
    /// One line: flown as planned, or every refusal.
    pub fn summary(&self) -> String {
        if self.refusals.is_empty() {
            format!("{} would fly it as planned", self.vehicle)
        } else {
            format!(
                "{} would refuse it: {}",
                self.vehicle,
                self.refusals
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        }
    }
}
