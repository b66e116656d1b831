//! The operations a ground station runs over a [`Link`]: upload with verification, download,
//! clear. Each one composes the sans-IO machines; the CLI and the tests call these.

use std::time::{Duration, Instant};

use super::clear::Clear;
use super::download::{Download, Downloaded};
use super::driver::Link;
use mavlink::dialects::ardupilotmega::MavMissionResult;

use super::error::{LinkError, TransferError};
use super::machine::{Progress, TransferConfig};
use super::readback::Readback;
use super::upload::{Upload, UploadOutcome};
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

/// Options of [`upload`].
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
    /// The transfer's outcome.
    pub outcome: UploadOutcome,
    /// The readback's retries, when verified.
    pub verify_retries: u32,
    /// The comparison, when verified.
    pub verified: Option<VerifyReport>,
    /// Time spent uploading.
    pub upload_time: Duration,
    /// Time spent reading back.
    pub verify_time: Duration,
}

impl UploadReport {
    /// Retries of the whole operation: repeated requests answered, COUNT resent, readback
    /// requests resent.
    pub fn retries(&self) -> u32 {
        self.outcome.repeats + self.outcome.count_resends + self.verify_retries
    }
}

/// The items as they go to `vehicle`: home stripped (and the rest renumbered from 0) when
/// `home_item` says so. Returns the items and whether home was stripped.
pub fn items_for_vehicle(
    items: &[MissionItem],
    vehicle: &Vehicle,
    home_item: HomeItem,
) -> (Vec<MissionItem>, bool) {
    let strip = match home_item {
        HomeItem::Auto => !vehicle.is_ardupilot(),
        HomeItem::Send => false,
        HomeItem::Strip => true,
    };
    if !strip || items.is_empty() {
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

/// The inverse of [`items_for_vehicle`] for a download: a vehicle without a home item (PX4 under
/// [`HomeItem::Auto`], any vehicle under [`HomeItem::Strip`]) gets a placeholder home at seq 0
/// (0°, 0°, 0 m, which ground stations read as "no home") so that the list has the WPL layout.
pub fn items_from_vehicle(
    items: Vec<MissionItem>,
    vehicle: &Vehicle,
    home_item: HomeItem,
) -> Vec<MissionItem> {
    let stripped = match home_item {
        HomeItem::Auto => !vehicle.is_ardupilot(),
        HomeItem::Send => false,
        HomeItem::Strip => true,
    };
    if !stripped {
        return items;
    }
    let home = MissionItem {
        seq: 0,
        frame: crate::mission::Frame::GLOBAL,
        command: crate::mission::Command::NAV_WAYPOINT,
        current: true,
        autocontinue: true,
        params: [0.0; 4],
        lat_deg: 0.0,
        lon_deg: 0.0,
        alt_m: 0.0,
    };
    std::iter::once(home)
        .chain(items.into_iter().enumerate().map(|(i, item)| MissionItem {
            seq: i as u16 + 1,
            current: false,
            ..item
        }))
        .collect()
}

/// How many times an upload starts when the vehicle cancels it for timing out (MISSION_ACK
/// OPERATION_CANCELLED): a vehicle that gives up after a few re-requests on a lossy link keeps its old
/// mission, so the transfer can simply start again.
pub const VEHICLE_CANCEL_ATTEMPTS: u32 = 3;

/// The vehicle cancelled for a timeout, or went silent mid-transfer (a lost cancel looks the same).
fn vehicle_gave_up(e: &LinkError) -> bool {
    matches!(
        e,
        LinkError::Transfer {
            error: TransferError::Rejected {
                result: MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                ..
            } | TransferError::VehicleSilent { .. },
            ..
        }
    )
}

/// A request that the vehicle never answered.
fn is_no_answer(e: &LinkError) -> bool {
    matches!(
        e,
        LinkError::Transfer {
            error: TransferError::NoAnswer { .. },
            ..
        }
    )
}

/// Uploads `items` (seq 0 = home) to `vehicle`, then, with `verify`, reads the mission back and
/// compares it. Succeeds only when the vehicle acknowledged the upload (without `verify`) or when
/// the readback matches (with it; a lost final ACK does not matter then).
pub async fn upload(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    opts: &UploadOptions,
    observe: &mut dyn FnMut(Phase, Progress),
) -> Result<UploadReport, LinkError> {
    let (to_send, home_stripped) = items_for_vehicle(items, vehicle, opts.home_item);
    let peers = link.peers(vehicle);
    let started = Instant::now();
    let mut attempt = 1;
    let mut first_failure: Option<LinkError> = None;
    let (outcome, wire) = loop {
        let mut machine = Upload::new(to_send.clone(), peers, opts.transfer, Instant::now())
            .map_err(|error| LinkError::Transfer {
                error,
                signed: link.is_signed(),
            })?;
        if opts.verify {
            // The readback settles a lost final ACK: wait one timeout for it, not the whole window.
            machine = machine.with_ack_grace(opts.transfer.timeout);
        }
        let wire = machine.wire_items().to_vec();
        match link.run(machine, &mut |p| observe(Phase::Upload, p)).await {
            Ok(outcome) => break (outcome, wire),
            Err(e) if attempt < VEHICLE_CANCEL_ATTEMPTS && vehicle_gave_up(&e) => {
                // The vehicle ran out of its own retries on a lossy link (or its cancel was lost
                // and it fell silent) and kept its old mission: starting again is safe.
                tracing::warn!(attempt, error = %e, "upload interrupted; starting it again");
                first_failure.get_or_insert(e);
                attempt += 1;
            }
            // A vehicle that does not even answer a fresh MISSION_COUNT is gone: report why the
            // first attempt ended, which says more than the silence after it.
            Err(e) if is_no_answer(&e) && first_failure.is_some() => {
                return Err(first_failure.take().unwrap_or(e));
            }
            Err(e) => return Err(e),
        }
    };
    let upload_time = started.elapsed();
    let mut report = UploadReport {
        items: to_send,
        home_stripped,
        outcome,
        verify_retries: 0,
        verified: None,
        upload_time,
        verify_time: Duration::ZERO,
    };
    if !opts.verify {
        return Ok(report);
    }
    let started = Instant::now();
    let mut attempt = 1;
    let (downloaded, late_answers) = loop {
        match link
            .run(
                Readback::new(peers, opts.transfer, wire.clone(), Instant::now()),
                &mut |p| observe(Phase::Verify, p),
            )
            .await
        {
            Ok(r) => break r,
            // A readback only reads: on a lossy link, asking again is always safe.
            Err(e) if attempt < VEHICLE_CANCEL_ATTEMPTS && is_no_answer(&e) => {
                tracing::warn!(attempt, error = %e, "readback got no answer; asking again");
                attempt += 1;
            }
            Err(e) => return Err(e),
        }
    };
    report.verify_time = started.elapsed();
    report.verify_retries = downloaded.retries;
    report.outcome.repeats += late_answers;
    let rules = opts
        .rules
        .unwrap_or_else(|| CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type));
    let verified = compare(&report.items, &downloaded.items, &rules).map_err(LinkError::Verify)?;
    report.verified = Some(verified);
    Ok(report)
}

/// Downloads the vehicle's mission.
pub async fn download(
    link: &mut Link,
    vehicle: &Vehicle,
    transfer: TransferConfig,
    observe: &mut dyn FnMut(Phase, Progress),
) -> Result<Downloaded, LinkError> {
    let peers = link.peers(vehicle);
    link.run(Download::new(peers, transfer, Instant::now()), &mut |p| {
        observe(Phase::Download, p)
    })
    .await
}

/// Clears the vehicle's mission.
pub async fn clear(
    link: &mut Link,
    vehicle: &Vehicle,
    transfer: TransferConfig,
    observe: &mut dyn FnMut(Phase, Progress),
) -> Result<(), LinkError> {
    let peers = link.peers(vehicle);
    link.run(Clear::new(peers, transfer, Instant::now()), &mut |p| {
        observe(Phase::Clear, p)
    })
    .await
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
        // A PX4 download gets a placeholder home back at seq 0.
        let (stripped, _) = items_for_vehicle(&items, &px4, HomeItem::Auto);
        let back = items_from_vehicle(stripped, &px4, HomeItem::Auto);
        assert_eq!(back.len(), 4);
        assert_eq!((back[0].lat_deg, back[0].seq, back[3].seq), (0.0, 0, 3));
        assert_eq!(back[1].lat_deg, items[1].lat_deg);
        assert_eq!(
            items_from_vehicle(items.clone(), &ardupilot, HomeItem::Auto).len(),
            4
        );
    }
}
