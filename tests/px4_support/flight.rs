//! A PX4 SIH flying one of our missions in Mission mode, as the tier's flights and in-flight tests
//! start it: PX4's modes as HEARTBEAT reports them, the mission uploaded over the ground-station
//! link, a second link over PX4's onboard (API) link for what a test does meanwhile, and the
//! flight started as a ground station starts it.

use std::time::Duration;

use antplan::link::{ops, Endpoint, Link, LinkConfig, Vehicle, VehicleSelect};
use mavlink::dialects::ardupilotmega::MavCmd;

use super::instance::Px4;
use crate::sitl_support::flight::Gcs;
use crate::sitl_support::mission::Planned;

/// PX4's custom_mode for AUTO.MISSION and Hold (AUTO.LOITER): main mode AUTO (4) in bits 16-23,
/// sub mode MISSION (4) or LOITER (3) in bits 24-31.
pub const PX4_AUTO_MISSION: u32 = (4 << 16) | (4 << 24);
pub const PX4_HOLD: u32 = (4 << 16) | (3 << 24);
/// PX4's onboard (API) link of instance N sends to UDP 14540 + N (`px4-rc.mavlink`).
const API_PORT: u16 = 14540;

/// A PX4 started for `planned` (at [`super::sih_home`], `speedup` times the clock's pace, ready
/// for our 2 m radius) with the mission uploaded and verified over the ground-station link.
pub async fn with_mission(planned: &Planned, speedup: u32) -> (Px4, Link, Vehicle) {
    let (px4, mut link, vehicle) =
        super::start_linked_with(super::sih_home(planned), speedup).await;
    super::allow_small_radii(&mut link, &vehicle).await;
    let report = ops::upload(
        &mut link,
        &vehicle,
        &planned.items,
        &crate::sitl_support::upload_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("upload: {e}"));
    assert!(report.home_stripped && report.verified.is_some());
    (px4, link, vehicle)
}

/// A second link to `px4`, over its onboard (API) link, once its heartbeat is heard there.
pub async fn api_link(px4: &Px4) -> (Link, Vehicle) {
    let endpoint: Endpoint = format!("udpin:127.0.0.1:{}", API_PORT + px4.instance)
        .parse()
        .expect("an endpoint");
    let mut api = Link::connect(&endpoint, LinkConfig::default())
        .await
        .expect("the API link");
    let vehicle = api
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(20))
        .await
        .expect("PX4's heartbeat on its API link");
    (api, vehicle)
}

/// Asks for the streams, arms, sends MAV_CMD_MISSION_START and waits for AUTO.MISSION; returns
/// the index in `gcs.rec.modes` of AUTO.MISSION (the modes from there on are the flight's).
pub async fn start_mission(gcs: &mut Gcs<'_>) -> usize {
    gcs.request_streams().await;
    gcs.arm().await;
    gcs.accepted("mission start", MavCmd::MAV_CMD_MISSION_START, [0.0; 7])
        .await;
    gcs.wait_for("AUTO.MISSION", Duration::from_secs(10), |r| {
        r.mode == PX4_AUTO_MISSION
    })
    .await;
    gcs.rec.modes.len() - 1
}
