//! PX4 tier: the sim's PX4 personality (`antplan sim --autopilot px4`) against PX4 SIH. The same
//! probes, through the library as `antplan upload` sends them (home left out, no preflight: what
//! the vehicle itself answers), to a simulated vehicle answering as PX4 and to a fresh PX4 SIH:
//! the heartbeat, the parameters ground stations read before an upload (integers bytewise), a
//! bundled mission uploaded, verified with PX4's checksum and read back in PX4's frames, an item
//! in the terrain frame and each command PX4 refuses (the rule of `antplan::mission::px4`, which
//! `check --autopilot px4` applies too) with what is left stored after the refusal (PX4's storage
//! is double-buffered), a command beside them accepted, a fence with rally points, and a clear.
//! Each answer is reduced to what PX4 makes deterministic and compared, probe by probe.
//!
//! Runs when `ANTPLAN_PX4_DIR` is set; `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::link_support;
use crate::px4_support;
use crate::sitl_support;

use antplan::link::fence_upload::{upload_fence_and_rally, FenceToUpload};
use antplan::link::ops::{self, UploadOptions};
use antplan::link::sim::{Personality, SimConfig};
use antplan::link::{Link, TransferConfig, Vehicle};
use antplan::mission::fence::FencePlan;
use antplan::mission::{Command, Frame, MissionItem};

/// What the vehicle answered an upload of `items` (not verified): `accepted`, or the
/// MAV_MISSION_RESULT of its refusal; then how many items it holds.
async fn try_upload(link: &mut Link, vehicle: &Vehicle, items: &[MissionItem]) -> String {
    let opts = UploadOptions {
        verify: false,
        ..sitl_support::upload_options()
    };
    let answer = match ops::upload(link, vehicle, items, &opts, &mut |_, _| {}).await {
        Ok(_) => "accepted".to_string(),
        Err(e) => {
            let text = e.to_string();
            text.split("rejected the transfer")
                .nth(1)
                .and_then(|r| r.split(": ").nth(1))
                .and_then(|r| r.split(" (").next())
                .map_or_else(|| format!("failed: {text}"), str::to_string)
        }
    };
    format!("{answer}; holds {}", held(link, vehicle).await)
}

/// How many items the vehicle's mission holds.
async fn held(link: &mut Link, vehicle: &Vehicle) -> usize {
    ops::download(link, vehicle, TransferConfig::default(), &mut |_, _| {})
        .await
        .map_or(usize::MAX, |d| d.items.len())
}

/// `items` with the first NAV_WAYPOINT after the take-off changed by `f`.
fn with_first_waypoint(items: &[MissionItem], f: impl Fn(&mut MissionItem)) -> Vec<MissionItem> {
    let mut out = items.to_vec();
    if let Some(wp) = out
        .iter_mut()
        .skip(1)
        .find(|i| i.command == Command::NAV_WAYPOINT)
    {
        f(wp);
    }
    out
}

/// The probes and each one's reduced answer; `fence` is uploaded with its rally points.
async fn probes(
    link: &mut Link,
    vehicle: &Vehicle,
    items: &[MissionItem],
    fence: &FenceToUpload,
) -> Vec<(String, String)> {
    let mut out = Vec::new();
    out.push(("heartbeat".into(), format!("px4 {}", vehicle.is_px4())));

    let names = [
        "MPC_XY_CRUISE",
        "MPC_Z_V_AUTO_UP",
        "MPC_Z_V_AUTO_DN",
        "NAV_ACC_RAD",
        "NAV_MC_ALT_RAD",
        "GF_ACTION",
    ];
    let params = ops::read_params(link, vehicle, &names, TransferConfig::default())
        .await
        .map(|ps| {
            ps.iter()
                .map(|p| format!("{} {:.2}", p.name, p.bytewise_value()))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_else(|e| format!("failed: {e}"));
    out.push(("params".into(), params));

    let report = ops::upload(
        link,
        vehicle,
        items,
        &sitl_support::upload_options(),
        &mut |_, _| {},
    )
    .await;
    let verified = match &report {
        Ok(r) => format!(
            "home stripped {}, {} items, verified {}, checksum {}",
            r.home_stripped,
            r.items.len(),
            r.verified.is_some(),
            if r.verified
                .as_ref()
                .and_then(|v| v.checksum)
                .is_some_and(|c| c != 0)
            {
                "reported"
            } else {
                "none"
            }
        ),
        Err(e) => format!("failed: {e}"),
    };
    out.push(("mission".into(), verified));
    let frames = ops::download(link, vehicle, TransferConfig::default(), &mut |_, _| {})
        .await
        .map(|d| {
            let mut f: Vec<u8> = d.items.iter().map(|i| i.frame.0).collect();
            f.sort_unstable();
            f.dedup();
            format!("frames {f:?}")
        })
        .unwrap_or_else(|e| format!("failed: {e}"));
    out.push(("readback_frames".into(), frames));

    let fenced = upload_fence_and_rally(
        link,
        vehicle,
        fence,
        &sitl_support::upload_options(),
        &mut |_, _| {},
    )
    .await
    .map(|r| {
        let list = |u: &Option<ops::UploadReport>| {
            u.as_ref()
                .map(|u| format!("{} items, verified {}", u.items.len(), u.verified.is_some()))
        };
        format!("fence {:?}, rally {:?}", list(&r.fence), list(&r.rally))
    })
    .unwrap_or_else(|e| format!("failed: {e}"));
    out.push(("fence_and_rally".into(), fenced));

    for (frame, name) in [
        (Frame::GLOBAL_TERRAIN_ALT, "terrain_frame"),
        (Frame::GLOBAL_TERRAIN_ALT_INT, "terrain_frame_int"),
    ] {
        let bad = with_first_waypoint(items, |w| w.frame = frame);
        out.push((name.into(), try_upload(link, vehicle, &bad).await));
    }
    for command in antplan::mission::px4::UNSUPPORTED_COMMANDS
        .into_iter()
        .chain([Command(19), Command(17)])
    {
        let probe = with_first_waypoint(items, |w| w.command = command);
        out.push((
            format!("command_{}", command.0),
            try_upload(link, vehicle, &probe).await,
        ));
    }
    let cleared = ops::clear(link, vehicle, TransferConfig::default(), &mut |_, _| {})
        .await
        .map(|()| "cleared".to_string())
        .unwrap_or_else(|e| format!("failed: {e}"));
    out.push((
        "clear".into(),
        format!("{cleared}; holds {}", held(link, vehicle).await),
    ));
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn the_sims_px4_personality_answers_the_probes_as_px4_sih_does() {
    let dir = tempfile::tempdir().unwrap();
    let planned = sitl_support::mission::plan(
        &sitl_support::root().join("missions/paper-30x30.yaml"),
        dir.path(),
    );
    // fenced-30x30's fence and rally points (home, the same start, inside its inclusion zone).
    let fenced = sitl_support::mission::plan(
        &sitl_support::root().join("missions/fenced-30x30.yaml"),
        dir.path(),
    );
    let fence = FenceToUpload {
        plan: FencePlan::from_mission(&fenced.file, &fenced.grid)
            .expect("the fence builds")
            .expect("fenced-30x30 has a fence"),
        alt_max_m: None,
    };

    let mut cfg = SimConfig::new("udpin:127.0.0.1:0".parse().unwrap());
    cfg.vehicle.personality = Personality::Px4;
    let sim = link_support::spawn(cfg).await;
    let (mut link, vehicle) = link_support::connect(&sim).await;
    let from_sim = probes(&mut link, &vehicle, &planned.items, &fence).await;
    drop(link);

    let (px4, mut link, vehicle) = px4_support::start_linked(planned.home()).await;
    let from_px4 = probes(&mut link, &vehicle, &planned.items, &fence).await;
    drop(link);
    drop(px4);

    let mut differ = std::collections::BTreeSet::new();
    for ((name, sim), (_, px4)) in from_sim.iter().zip(&from_px4) {
        let same = sim == px4;
        eprintln!(
            "{} {name}\n    px4: {px4}\n    sim: {sim}",
            if same { "  " } else { "≠ " }
        );
        if !same {
            differ.insert(name.clone());
        }
    }
    assert_eq!(from_sim.len(), from_px4.len());
    assert_eq!(
        differ,
        sitl_support::listed_differences("Known differences of the sim's PX4 personality"),
        "the probes whose answers differ (left) are not those docs/sitl.md lists under \
         \"Known differences of the sim's PX4 personality\" (right)"
    );
}
