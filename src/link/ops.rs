//! The operations a ground station runs over a [`Link`]: upload with verification, download,
//! clear, for each of the vehicle's lists (mission, fence, rally points), and parameters
//! ([`set_params`], [`read_params`]). Each one composes the sans-IO machines; the CLI and the tests call these.

use std::time::{Duration, Instant};

use crate::mission::list_size::{number_items, ListTooLong};

use super::clear::Clear;
use super::download::{Download, Downloaded};
use super::driver::Link;

use super::error::LinkError;
use super::home_row::{self, HomePosition, HomeRowSource};
use super::inflight::{Hold, InFlightConfig, InFlightFailure, InFlightReplace, StepRecord};
use super::list::MissionList;
use super::machine::{Machine, Progress, TransferConfig};
use super::params::{ParamOp, ParamReport, Params};
use super::upload::UploadOutcome;
use super::upload_verify::{RestartPolicy, Stage, UploadVerify, Verification};
use super::vehicle::Vehicle;
use super::verify::{compare, CompareRules, VerifyReport};
use crate::mission::MissionItem;

/// Whether seq 0 (home, as in the WPL format) is sent to the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HomeItem {
    /// Send it to ArduPilot (which expects home at seq 0), strip it for every other autopilot
    /// (PX4 has no home item: seq 0 is its first mission item), as QGroundControl does.
    #[default]
    Auto,
    /// Always send it.
    Send,
    /// Never send it: the mission starts at what was seq 1.
    Strip,
}

/// The phase of an operation, for progress displays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Sending the mission.
    Upload,
    /// Reading it back to compare.
    Verify,
    /// Reading the mission.
    Download,
    /// Clearing it.
    Clear,
}

/// How [`upload`] uploads: its timeouts and retries, whether it reads the mission back and by
/// which rules it compares, and whether home goes too.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UploadOptions {
    /// Timeouts and retries.
    pub transfer: TransferConfig,
    /// Read the mission back and compare (the upload succeeds only if it matches).
    pub verify: bool,
    /// Whether home goes to the vehicle.
    pub home_item: HomeItem,
    /// Comparison rules; `None` picks them from the vehicle's heartbeat.
    pub rules: Option<CompareRules>,
}

/// What an upload did.
#[derive(Debug, Clone, PartialEq)]
pub struct UploadReport {
    /// The items sent to the vehicle (after home was stripped, if it was).
    pub items: Vec<MissionItem>,
    /// Whether seq 0 (home) was left out.
    pub home_stripped: bool,
    /// The transfer's outcome (counters of every attempt added up).
    pub outcome: UploadOutcome,
    /// Upload attempts (1 when the vehicle never gave up).
    pub attempts: u32,
    /// The readback's retries, when verified.
    pub verify_retries: u32,
    /// The comparison, when verified.
    pub verified: Option<VerifyReport>,
    /// Time spent uploading.
    pub upload_time: Duration,
    /// Time spent reading back.
    pub verify_time: Duration,
    /// The in-flight sequence's steps, when the mission replaced the one a vehicle flew
    /// ([`replace_in_flight`]); empty for an ordinary upload.
    pub in_flight: Vec<StepRecord>,
}

impl UploadReport {
    /// Retries of the whole operation: repeated requests answered, COUNT resent, readback
    /// requests resent.
    pub fn retries(&self) -> u32 {
        self.outcome.repeats + self.outcome.count_resends + self.verify_retries
    }
}

/// Whether `vehicle` keeps no home item at seq 0 under `home_item` (PX4 under
/// [`HomeItem::Auto`], any vehicle under [`HomeItem::Strip`]): uploads leave home out, downloads
/// make the file's home row ([`super::home_row`]).
pub fn strips_home(vehicle: &Vehicle, home_item: HomeItem) -> bool {
    match home_item {
        HomeItem::Auto => !vehicle.is_ardupilot(),
        HomeItem::Send => false,
        HomeItem::Strip => true,
    }
}

/// The items as they go to `vehicle`: home stripped (and the rest renumbered from 0) when
/// `home_item` says so. Returns the items and whether home was stripped.
pub(crate) fn items_for_vehicle(
    items: &[MissionItem],
    vehicle: &Vehicle,
    home_item: HomeItem,
) -> (Vec<MissionItem>, bool) {
    if !strips_home(vehicle, home_item) || items.is_empty() {
        return (items.to_vec(), false);
    }
    let rest = items[1..]
        .iter()
        .enumerate()
        .map(|(i, item)| MissionItem {
            seq: i as u16,
            current: i == 0,
            ..item.clone()
        })
        .collect();
    (rest, true)
}

/// The inverse of `items_for_vehicle` for a download, as a QGC WPL file holds it: the frames a
/// WPL file uses (`home_row::wpl_frames`), and for a vehicle without a home item
/// ([`strips_home`]) a home row at seq 0 made from `home` (the vehicle's HOME_POSITION) or the
/// first item with a position (`home_row::home_row`). Returns where seq 0 came from.
pub fn items_from_vehicle(
    mut items: Vec<MissionItem>,
    vehicle: &Vehicle,
    home_item: HomeItem,
    home: Option<HomePosition>,
) -> Result<(Vec<MissionItem>, HomeRowSource), ListTooLong> {
    home_row::wpl_frames(&mut items);
    if !strips_home(vehicle, home_item) {
        return Ok((items, HomeRowSource::Vehicle));
    }
    let (home, source) = home_row::home_row(home, &items);
    let mut out: Vec<MissionItem> = std::iter::once(home)
        .chain(items.into_iter().map(|item| MissionItem {
            current: false,
            ..item
        }))
        .collect();
    number_items("mission", &mut out)?;
    Ok((out, source))
}

/// Uploads `items` (seq 0 = home) to `vehicle`, then, with `verify`, reads the mission back and
/// compares it. Succeeds only when the vehicle acknowledged the upload (without `verify`) or when
/// the readback matches (with it; a lost final ACK does not matter then). An upload the vehicle
/// gave up on starts again (`UploadVerify`, with `RestartPolicy::default`). When the upload
/// fails in the end, the vehicle's mission is read once more and the error says what it now
/// holds ([`LinkError::UploadFailed`]): ArduPilot overwrites its mission item by item, so a
/// failed upload may leave a mix of old and new items.
pub async fn upload(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    opts: &UploadOptions,
    observe: &mut (dyn FnMut(Phase, Progress) + Send),
) -> Result<UploadReport, LinkError> {
    upload_list(link, vehicle, MissionList::Mission, items, opts, observe).await
}

/// Uploads `items` as the vehicle's `list` (mission, fence or rally points) exactly as
/// [`upload`] uploads the mission: restarts, readback and comparison (the rules of
/// [`UploadOptions::rules`], or the vehicle's, for that list: see
/// [`CompareRules::for_list`]), and on failure what the vehicle now holds of that list. Only the
/// mission has a home item: `opts.home_item` applies to it alone.
pub async fn upload_list(
    link: &mut Link,
    vehicle: &Vehicle,
    list: MissionList,
    items: &[MissionItem],
    opts: &UploadOptions,
    observe: &mut (dyn FnMut(Phase, Progress) + Send),
) -> Result<UploadReport, LinkError> {
    let (to_send, home_stripped) = if list.has_home() {
        items_for_vehicle(items, vehicle, opts.home_item)
    } else {
        (items.to_vec(), false)
    };
    let peers = link.peers(vehicle);
    let rules = opts
        .rules
        .unwrap_or_else(|| CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type))
        .for_list(list);
    let mut machine = UploadVerify::of_list(
        list,
        to_send.clone(),
        peers,
        opts.transfer.for_autopilot(vehicle.autopilot),
        opts.verify.then_some(rules),
        RestartPolicy::default(),
        Instant::now(),
    )
    .map_err(|error| LinkError::Transfer {
        error,
        signed: link.signing_in_use(),
    })?;
    let result = link
        .run_with(&mut machine, &mut |m: &UploadVerify| {
            let phase = match m.stage() {
                Stage::Upload => Phase::Upload,
                Stage::Verify => Phase::Verify,
            };
            observe(phase, m.progress())
        })
        .await;
    let done = match result {
        Ok(done) => done,
        Err(e) => return Err(with_holdings(link, vehicle, list, &to_send, &rules, opts, e).await),
    };
    let verified = match done.verified {
        Verification::NotRead => None,
        Verification::Verified(report) => Some(report),
        Verification::Mismatched(mismatch) => {
            // The readback is what the vehicle holds: say so without reading it again.
            return Err(LinkError::Verify(mismatch));
        }
    };
    Ok(UploadReport {
        items: to_send,
        home_stripped,
        outcome: done.outcome,
        attempts: done.attempts,
        verify_retries: done.verify_retries,
        verified,
        upload_time: done.upload_time,
        verify_time: done.verify_time,
        in_flight: Vec::new(),
    })
}

/// Replaces the mission of an armed vehicle without writing one item while it is in AUTO: the
/// sequence of [`super::inflight`] (GUIDED or PX4's Hold, upload, readback, current item, AUTO or
/// AUTO.MISSION; or, for [`Hold::Keep`], the same without the mode changes). `observe` sees every step confirmed, as it
/// is, and the transfer's progress. `Ok(Err(failure))`: a step failed, and the failure says where
/// that leaves the vehicle; `Err`: the link itself failed (the vehicle then holds in GUIDED or Hold
/// if the sequence got that far, see the last step observed).
pub async fn replace_in_flight(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    opts: &UploadOptions,
    hold: Hold,
    observe: &mut (dyn FnMut(&[StepRecord], Progress) + Send),
) -> Result<Result<UploadReport, InFlightFailure>, LinkError> {
    let (to_send, home_stripped) = items_for_vehicle(items, vehicle, opts.home_item);
    let rules = opts
        .rules
        .unwrap_or_else(|| CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type));
    let cfg = InFlightConfig {
        transfer: opts.transfer.for_autopilot(vehicle.autopilot),
        ..InFlightConfig::default()
    };
    let peers = link.peers(vehicle);
    let mut machine = match InFlightReplace::new(
        to_send.clone(),
        !home_stripped,
        peers,
        cfg,
        rules,
        hold,
        Instant::now(),
    ) {
        Ok(m) => m,
        Err(error) => {
            return Ok(Err(InFlightFailure {
                error,
                steps: Vec::new(),
                left: "nothing was sent to the vehicle".into(),
            }))
        }
    };
    let mut seen = 0;
    let outcome = link
        .run_with(&mut machine, &mut |m: &InFlightReplace| {
            if m.steps().len() != seen || m.step().is_some() {
                seen = m.steps().len();
                observe(m.steps(), m.progress());
            }
        })
        .await?;
    Ok(outcome.map(|done| {
        observe(&done.steps, Progress::default());
        UploadReport {
            items: to_send,
            home_stripped,
            outcome: done.upload.outcome,
            attempts: done.upload.attempts,
            verify_retries: done.upload.verify_retries,
            verified: Some(done.verified),
            upload_time: done.upload.upload_time,
            verify_time: done.upload.verify_time,
            in_flight: done.steps,
        }
    }))
}

/// Wraps an upload's failure with what the vehicle holds now, read back (bounded by the usual
/// timeouts). A closed link or bad input is returned as it is.
async fn with_holdings(
    link: &mut Link,
    vehicle: &Vehicle,
    list: MissionList,
    sent: &[MissionItem],
    rules: &CompareRules,
    opts: &UploadOptions,
    error: LinkError,
) -> LinkError {
    if error.is_bad_input() || !matches!(error, LinkError::Transfer { .. }) {
        return error;
    }
    let holds = match download_list(link, vehicle, list, opts.transfer, &mut |_, _| {}).await {
        Ok(d) if list.has_home() => describe_holdings(sent, &d.items, rules),
        Ok(d) => describe_list_holdings(list, sent, &d.items, rules),
        Err(e) => format!(
            "what the vehicle holds now could not be read back ({e}): do not assume its previous \
             mission is intact"
        ),
    };
    LinkError::UploadFailed {
        error: Box::new(error),
        holds,
    }
}

/// How many of the first items the vehicle holds (`got`) are the uploaded ones (`sent`), by the
/// readback's rules.
fn same_first_items(sent: &[MissionItem], got: &[MissionItem], rules: &CompareRules) -> usize {
    sent.iter()
        .zip(got)
        .take_while(|(s, g)| {
            compare(std::slice::from_ref(*s), std::slice::from_ref(*g), rules).is_ok()
        })
        .count()
}

/// What a vehicle holds after a failed upload, in words: how many items, and how many of the
/// first ones are the uploaded ones.
fn describe_holdings(sent: &[MissionItem], got: &[MissionItem], rules: &CompareRules) -> String {
    let same = same_first_items(sent, got, rules);
    let n = got.len();
    if n == sent.len() && same == n {
        format!("the vehicle now holds the uploaded mission ({n} items)")
    } else if n <= 1 {
        format!("the vehicle now holds {n} item: no mission beyond home")
    } else if same <= 1 {
        // Home (seq 0) tells nothing: ArduPilot replaces it, and it is compared by command only.
        format!(
            "the vehicle now holds {n} items, none beyond home the uploaded ones (its previous \
             mission, or what is left of it)"
        )
    } else if same == n {
        format!(
            "the vehicle now holds only the first {n} of the {} uploaded items (a partial \
             upload: do not fly it)",
            sent.len()
        )
    } else {
        format!(
            "the vehicle now holds {n} items: the first {same} as uploaded, the other {} not (a \
             mix of new and old items: do not fly it)",
            n - same
        )
    }
}

/// What a vehicle holds of its fence or rally points after a failed upload, in words (no home
/// item: ArduPilot keeps the old fence until a fence upload completes, and overwrites rally
/// points one by one).
fn describe_list_holdings(
    list: MissionList,
    sent: &[MissionItem],
    got: &[MissionItem],
    rules: &CompareRules,
) -> String {
    let n = got.len();
    if compare(sent, got, rules).is_ok() {
        return format!("the vehicle now holds the uploaded {list} ({n} items)");
    }
    let same = same_first_items(sent, got, rules);
    match (n, same) {
        (0, _) => format!("the vehicle now holds no {list}"),
        (_, 0) => format!(
            "the vehicle now holds {n} {list} items, none of them the uploaded ones (its previous \
             {list}, or what is left of it)"
        ),
        _ => format!(
            "the vehicle now holds {n} {list} items, the first {same} as uploaded (a partial \
             {list}: do not rely on it)"
        ),
    }
}

/// Downloads the vehicle's mission.
pub async fn download(
    link: &mut Link,
    vehicle: &Vehicle,
    transfer: TransferConfig,
    observe: &mut (dyn FnMut(Phase, Progress) + Send),
) -> Result<Downloaded, LinkError> {
    download_list(link, vehicle, MissionList::Mission, transfer, observe).await
}

/// Downloads one of the vehicle's lists (the mission with its home at seq 0 on ArduPilot; the
/// fence and the rally points as the vehicle stores them).
pub async fn download_list(
    link: &mut Link,
    vehicle: &Vehicle,
    list: MissionList,
    transfer: TransferConfig,
    observe: &mut (dyn FnMut(Phase, Progress) + Send),
) -> Result<Downloaded, LinkError> {
    let peers = link.peers(vehicle);
    link.run(
        Download::of_list(
            list,
            peers,
            transfer.for_autopilot(vehicle.autopilot),
            Instant::now(),
        ),
        &mut |p| observe(Phase::Download, p),
    )
    .await
}

/// Clears the vehicle's mission.
pub async fn clear(
    link: &mut Link,
    vehicle: &Vehicle,
    transfer: TransferConfig,
    observe: &mut (dyn FnMut(Phase, Progress) + Send),
) -> Result<(), LinkError> {
    clear_list(link, vehicle, MissionList::Mission, transfer, observe).await
}

/// Clears one of the vehicle's lists (MISSION_CLEAR_ALL with its `mission_type`; ArduPilot keeps
/// the mission's home).
pub async fn clear_list(
    link: &mut Link,
    vehicle: &Vehicle,
    list: MissionList,
    transfer: TransferConfig,
    observe: &mut (dyn FnMut(Phase, Progress) + Send),
) -> Result<(), LinkError> {
    let peers = link.peers(vehicle);
    link.run(
        Clear::of_list(list, peers, transfer, Instant::now()),
        &mut |p| observe(Phase::Clear, p),
    )
    .await
}

/// Sets vehicle parameters, one after another, each confirmed by the vehicle's PARAM_VALUE echo
/// (see [`super::params`]): the reports say what the vehicle now holds. Fails on the first
/// parameter the vehicle does not confirm (unknown to it, or holding another value), with the
/// ones before it already set.
pub async fn set_params(
    link: &mut Link,
    vehicle: &Vehicle,
    params: &[(&str, f32)],
    transfer: TransferConfig,
) -> Result<Vec<ParamReport>, LinkError> {
    let ops = params
        .iter()
        .map(|(name, value)| ParamOp::Set(name.to_string(), *value))
        .collect();
    run_params(link, vehicle, ops, transfer).await
}

/// Reads vehicle parameters by name (PARAM_REQUEST_READ), one after another.
pub async fn read_params(
    link: &mut Link,
    vehicle: &Vehicle,
    names: &[&str],
    transfer: TransferConfig,
) -> Result<Vec<ParamReport>, LinkError> {
    let ops = names.iter().map(|n| ParamOp::Read(n.to_string())).collect();
    run_params(link, vehicle, ops, transfer).await
}

async fn run_params(
    link: &mut Link,
    vehicle: &Vehicle,
    ops: Vec<ParamOp>,
    transfer: TransferConfig,
) -> Result<Vec<ParamReport>, LinkError> {
    let peers = link.peers(vehicle);
    let signed = link.is_signed();
    let machine = Params::new(ops, peers, transfer, Instant::now())
        .map_err(|error| LinkError::Transfer { error, signed })?;
    link.run(machine, &mut |_| {}).await
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::testutil::mission;

    #[test]
    fn home_is_stripped_for_px4_and_kept_for_ardupilot() {
        let items = mission(4);
        let ardupilot = Vehicle {
            system: 1,
            component: 1,
            autopilot: 3,
            mav_type: 2,
            flight: Default::default(),
        };
        let px4 = Vehicle {
            autopilot: 12,
            ..ardupilot
        };
        let (sent, stripped) = items_for_vehicle(&items, &ardupilot, HomeItem::Auto);
        assert!(!stripped);
        // (NaN params: compare with the exact rules rather than `==`.)
        assert!(crate::link::verify::compare(&sent, &items, &CompareRules::exact()).is_ok());
        let (sent, stripped) = items_for_vehicle(&items, &px4, HomeItem::Auto);
        assert!(stripped);
        assert_eq!(sent.len(), 3);
        assert_eq!(sent.iter().map(|i| i.seq).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!(sent[0].lat_deg, items[1].lat_deg);
        assert!(sent[0].current && !sent[1].current);
        let (sent, _) = items_for_vehicle(&items, &px4, HomeItem::Send);
        assert_eq!(sent.len(), 4);
        // A PX4 download gets a home row back at seq 0: without HOME_POSITION, item 1's.
        let (stripped, _) = items_for_vehicle(&items, &px4, HomeItem::Auto);
        let (back, from) = items_from_vehicle(stripped, &px4, HomeItem::Auto, None).unwrap();
        assert_eq!(back.len(), 4);
        assert_eq!(from, HomeRowSource::FirstItem(1));
        assert_eq!(
            (back[0].lat_deg, back[0].seq, back[3].seq),
            (items[1].lat_deg, 0, 3)
        );
        assert_eq!(back[1].lat_deg, items[1].lat_deg);
        let (back, from) =
            items_from_vehicle(items.clone(), &ardupilot, HomeItem::Auto, None).unwrap();
        assert_eq!((back.len(), from), (4, HomeRowSource::Vehicle));
    }

    #[test]
    fn fence_and_rally_holdings_are_described_without_a_home() {
        use crate::link::testutil::fence;
        let rules = CompareRules::ardupilot(false).for_list(MissionList::Fence);
        let sent = fence();
        let list = MissionList::Fence;
        assert_eq!(
            describe_list_holdings(list, &sent, &sent, &rules),
            "the vehicle now holds the uploaded fence (9 items)"
        );
        assert_eq!(
            describe_list_holdings(list, &sent, &[], &rules),
            "the vehicle now holds no fence"
        );
        assert!(describe_list_holdings(list, &sent, &sent[..4], &rules)
            .contains("4 fence items, the first 4 as uploaded"));
        let mut other = sent.clone();
        other[0].lat_deg += 0.5;
        assert!(describe_list_holdings(list, &sent, &other, &rules)
            .contains("none of them the uploaded ones"));
    }
}
