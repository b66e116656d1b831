//! A mission's geofence and rally points on the vehicle: after the mission, the fence
//! (MAV_MISSION_TYPE_FENCE) and the rally points (MAV_MISSION_TYPE_RALLY) are uploaded and each
//! verified by reading it back, exactly as the mission is ([`ops::upload_list`]); then, only when
//! the mission says `fence: {enable: true}`, the FENCE_* parameters that make ArduPilot enforce
//! it are set and confirmed by their PARAM_VALUE echo (`params::fence_enable_params`).
//!
//! What is uploaded follows the mission file: the fence list when it has a `fence:` block (it then
//! always has an inclusion zone), the rally list when it has rally points. A list the mission says
//! nothing of is left as the vehicle holds it.
//!
//! PX4 has no FENCE_* parameters: it enforces an uploaded fence by GF_ACTION, which is read and
//! reported instead. It acknowledges and reads back a fence it then drops ("Geofence invalid,
//! doesn't contain Home position"), so after a fence upload to PX4 its STATUSTEXT is watched for
//! `PX4_STATUS_WAIT`: a fence stored but not used fails with PX4's words.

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
    /// The FENCE_* parameters set, as the vehicle confirmed them (empty unless `enable: true`
    /// on ArduPilot).
    pub params: Vec<ParamReport>,
    /// PX4's GF_ACTION after a fence upload to PX4 (`None`: not PX4, no fence, or unreadable).
    gf_action: Option<f32>,
    /// What PX4 said about the fence after its upload (STATUSTEXT naming the geofence or RTL).
    pub px4_said: Vec<String>,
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
        if let Some(a) = self.gf_action {
            out.push(format!(
                "fence: PX4 enforces it by GF_ACTION={a} ({})",
                gf_action_name(a)
            ));
        }
        for text in &self.px4_said {
            out.push(format!("PX4 says: {text}"));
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
    /// PX4 stored the fence and said it does not use it.
    #[error("the fence was uploaded and read back, but PX4 does not use it: \"{0}\"")]
    NotLive(String),
    /// The fence or the rally points do not fit a MAVLink list ([`FenceToUpload::check_sizes`]
    /// refuses this before the mission goes).
    #[error("the mission was uploaded, but {0}")]
    TooLong(#[from] ListTooLong),
}

impl FenceUploadError {
    /// Whether the link closed (the caller reopens it).
    pub(crate) fn is_closed(&self) -> bool {
        matches!(
            self,
            FenceUploadError::List {
                error: LinkError::Closed { .. },
                ..
            } | FenceUploadError::Params(LinkError::Closed { .. })
        )
    }
}

/// How long PX4's STATUSTEXT is watched after a fence upload (it validates the fence when its
/// navigator reloads it, within a second in the SIH).
const PX4_STATUS_WAIT: std::time::Duration = std::time::Duration::from_secs(3);

/// PX4's GF_ACTION in words (0 none, 1 warning, 2 Hold, 3 Return, 4 terminate, 5 land).
fn gf_action_name(value: f32) -> &'static str {
    match value.round() as i32 {
        0 => "none: PX4 does not act on a breach",
        1 => "warning only",
        2 => "Hold mode",
        3 => "Return mode",
        4 => "flight termination",
        5 => "Land mode",
        _ => "a value this version does not know",
    }
}

/// Whether a PX4 STATUSTEXT says the fence is not used ("Geofence invalid, ...").
fn says_fence_not_used(text: &str) -> bool {
    text.to_ascii_lowercase().contains("geofence invalid")
}

/// Whether a PX4 STATUSTEXT is about the geofence (kept for the report).
fn about_fence(text: &str) -> bool {
    let t = text.to_ascii_lowercase();
    t.contains("geofence") || t.contains("fence")
}

/// The STATUSTEXTs `vehicle` sends within `wait` that are about the fence.
async fn px4_fence_statustext(
    link: &mut Link,
    vehicle: &Vehicle,
    wait: std::time::Duration,
) -> Result<Vec<String>, LinkError> {
    let deadline = std::time::Instant::now() + wait;
    let mut said = Vec::new();
    while let Some((header, msg)) = link.recv_until(deadline).await? {
        if let mavlink::dialects::ardupilotmega::MavMessage::STATUSTEXT(t) = msg {
            let text = t.text.to_str().unwrap_or("").trim().to_string();
            if header.system_id == u32::from(vehicle.system) && about_fence(&text) {
                said.push(text);
            }
        }
    }
    Ok(said)
}

/// FENCE_ALT_MAX for a ceiling: ArduPilot measures it above home, which the mission takes at the
/// start cell's elevation. `None` without a ceiling.
fn alt_max_above_home_m(max_altitude_m: Option<f64>, home_elevation_m: f64) -> Option<f32> {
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
    observe: &mut (dyn FnMut(Phase, Progress) + Send),
) -> Result<FenceUploadReport, FenceUploadError> {
    let FenceToUpload { plan, alt_max_m } = fence;
    let alt_max_m = *alt_max_m;
    let mut report = FenceUploadReport {
        fence: None,
        rally: None,
        params: Vec::new(),
        gf_action: None,
        px4_said: Vec::new(),
    };
    let px4 = vehicle.is_px4();
    if !plan.zones.is_empty() {
        let items = plan.fence_items()?;
        let r = ops::upload_list(link, vehicle, MissionList::Fence, &items, opts, observe)
            .await
            .map_err(|error| FenceUploadError::List {
                list: MissionList::Fence,
                error,
            })?;
        report.fence = Some(r);
        if px4 {
            let said = px4_fence_statustext(link, vehicle, PX4_STATUS_WAIT)
                .await
                .map_err(|error| FenceUploadError::List {
                    list: MissionList::Fence,
                    error,
                })?;
            if let Some(t) = said.iter().find(|t| says_fence_not_used(t)) {
                return Err(FenceUploadError::NotLive(t.clone()));
            }
            report.px4_said = said;
            // Unreadable is not fatal: the fence is stored; the line is then left out.
            report.gf_action = ops::read_params(link, vehicle, &["GF_ACTION"], opts.transfer)
                .await
                .ok()
                .and_then(|p| p.first().map(|p| p.bytewise_value() as f32));
        }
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
    // ArduPilot's switches; PX4 enforces an uploaded fence by GF_ACTION (read above).
    if plan.enable && !px4 {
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
    fn px4s_words_for_a_fence_it_drops_are_recognised() {
        assert!(says_fence_not_used(
            "Geofence invalid, doesn't contain Home position"
        ));
        assert!(!says_fence_not_used(
            "RTL destination breaches geofence, will fly directly"
        ));
        assert!(gf_action_name(0.0).starts_with("none"));
        assert_eq!(gf_action_name(2.0), "Hold mode");
    }

    #[test]
    fn the_altitude_fence_is_measured_above_home() {
        assert_eq!(alt_max_above_home_m(Some(1400.0), 1250.5), Some(149.5));
        assert_eq!(alt_max_above_home_m(None, 1250.5), None);
    }
}
