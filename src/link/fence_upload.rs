//! A mission's geofence and rally points on the vehicle: after the mission, the fence
//! (MAV_MISSION_TYPE_FENCE) and the rally points (MAV_MISSION_TYPE_RALLY) are uploaded and each
//! verified by reading it back, exactly as the mission is ([`ops::upload_list`]); then, only when
//! the mission says `fence: {enable: true}`, the FENCE_* parameters that make ArduPilot enforce
//! it are set and confirmed by their PARAM_VALUE echo ([`params::fence_enable_params`]).
//!
//! What is uploaded follows the mission file: the fence list when it has a `fence:` block (it then
//! always has an inclusion zone), the rally list when it has rally points. A list the mission says
//! nothing of is left as the vehicle holds it.

use crate::mission::fence::FencePlan;
use crate::mission::list_size::ListTooLong;

use super::list::MissionList;
use super::machine::Progress;
use super::ops::{self, Phase, UploadOptions, UploadReport};
use super::params::{self, ParamReport};
use super::{Link, LinkError, Vehicle};

/// What [`upload_fence_and_rally`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct FenceUploadReport {
    /// The fence upload (`None`: the mission has no `fence:` block).
    pub fence: Option<UploadReport>,
    /// The rally upload (`None`: the mission has no rally points).
    pub rally: Option<UploadReport>,
    /// The FENCE_* parameters set, as the vehicle confirmed them (empty unless `enable: true`).
    pub params: Vec<ParamReport>,
}

impl FenceUploadReport {
    /// One line per list and one for the parameters, for a summary.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (list, r) in [
            (MissionList::Fence, &self.fence),
            (MissionList::Rally, &self.rally),
        ] {
            if let Some(r) = r {
                out.push(match &r.verified {
                    Some(v) => format!(
                        "{}: {} items uploaded and verified ({})",
                        list.name(),
                        v.items,
                        v.rules
                    ),
                    None => format!(
                        "{}: {} items uploaded, not verified",
                        list.name(),
                        r.items.len()
                    ),
                });
            }
        }
        if !self.params.is_empty() {
            let set: Vec<String> = self
                .params
                .iter()
                .map(|p| format!("{}={}", p.name, p.value))
                .collect();
            out.push(format!(
                "fence enabled: {} (each confirmed by the vehicle)",
                set.join(", ")
            ));
        }
        out
    }
}

/// Why the fence or rally points did not reach the vehicle. The mission was uploaded (and verified)
/// before; the vehicle's fence and rally lists are in the state the error describes.
#[derive(Debug, thiserror::Error)]
pub enum FenceUploadError {
    /// The fence or rally upload failed or did not verify.
    #[error("the mission was uploaded, but the {} upload failed: {error}", list.name())]
    List {
        /// Which list.
        list: MissionList,
        /// Why.
        error: LinkError,
    },
    /// The fence and rally points were uploaded, but the vehicle did not confirm a FENCE_*
    /// parameter (the fence may be off).
    #[error(
        "the mission, fence and rally points were uploaded, but switching the fence on failed \
         (the vehicle may not enforce it): {0}"
    )]
    Params(LinkError),
    /// The fence or the rally points do not fit a MAVLink list ([`FenceToUpload::check_sizes`]
    /// refuses this before the mission goes).
    #[error("the mission was uploaded, but {0}")]
    TooLong(#[from] ListTooLong),
}

impl FenceUploadError {
    /// Whether the link closed (the caller reopens it).
    pub fn is_closed(&self) -> bool {
        matches!(
            self,
            FenceUploadError::List {
                error: LinkError::Closed { .. },
                ..
            } | FenceUploadError::Params(LinkError::Closed { .. })
        )
    }
}

/// FENCE_ALT_MAX for a ceiling: ArduPilot measures it above home, which the mission takes at the
/// start cell's elevation. `None` without a ceiling.
pub fn alt_max_above_home_m(max_altitude_m: Option<f64>, home_elevation_m: f64) -> Option<f32> {
    max_altitude_m.map(|c| (c - home_elevation_m) as f32)
}

/// What goes to the vehicle after a mission: its fence and rally points, and the altitude fence
/// for `fence: {enable: true}`.
#[derive(Debug, Clone, PartialEq)]
pub struct FenceToUpload {
    /// The fence and rally points.
    pub plan: FencePlan,
    /// FENCE_ALT_MAX, metres above home (`None`: no ceiling, or a file that holds none).
    pub alt_max_m: Option<f32>,
}

impl FenceToUpload {
    /// For a mission built over its terrain: `None` when it has neither fence nor rally points.
    pub fn for_mission(
        plan: Option<&FencePlan>,
        max_altitude_m: Option<f64>,
        home_elevation_m: f64,
    ) -> Option<FenceToUpload> {
        plan.map(|plan| FenceToUpload {
            plan: plan.clone(),
            alt_max_m: alt_max_above_home_m(max_altitude_m, home_elevation_m),
        })
    }

    /// Refuses a fence or rally list longer than MAVLink can count: called before the mission is
    /// sent, so that a mission never goes without the fence that must follow it.
    pub fn check_sizes(&self) -> Result<(), ListTooLong> {
        self.plan.fence_items()?;
        self.plan.rally_items()?;
        Ok(())
    }
}

/// Uploads `fence.plan`'s fence and rally points (each verified by readback with `opts`), then,
/// when `plan.enable`, sets FENCE_ALT_MAX (`alt_max_m` above home, when given), FENCE_TYPE and
/// FENCE_ENABLE. Stops at the first failure.
pub async fn upload_fence_and_rally(
    link: &mut Link,
    vehicle: &Vehicle,
    fence: &FenceToUpload,
    opts: &UploadOptions,
    observe: &mut dyn FnMut(Phase, Progress),
) -> Result<FenceUploadReport, FenceUploadError> {
    let FenceToUpload { plan, alt_max_m } = fence;
    let alt_max_m = *alt_max_m;
    let mut report = FenceUploadReport {
        fence: None,
        rally: None,
        params: Vec::new(),
    };
    if !plan.zones.is_empty() {
        let items = plan.fence_items()?;
        let r = ops::upload_list(link, vehicle, MissionList::Fence, &items, opts, observe)
            .await
            .map_err(|error| FenceUploadError::List {
                list: MissionList::Fence,
                error,
            })?;
        report.fence = Some(r);
    }
    if !plan.rally.is_empty() {
        let items = plan.rally_items()?;
        let r = ops::upload_list(link, vehicle, MissionList::Rally, &items, opts, observe)
            .await
            .map_err(|error| FenceUploadError::List {
                list: MissionList::Rally,
                error,
            })?;
        report.rally = Some(r);
    }
    if plan.enable {
        let wanted = params::fence_enable_params(alt_max_m);
        report.params = ops::set_params(link, vehicle, &wanted, opts.transfer)
            .await
            .map_err(FenceUploadError::Params)?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_altitude_fence_is_measured_above_home() {
        assert_eq!(alt_max_above_home_m(Some(1400.0), 1250.5), Some(149.5));
        assert_eq!(alt_max_above_home_m(None, 1250.5), None);
    }
}
