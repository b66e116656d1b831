//! The simulated vehicle's PX4 personality (`antplan sim --autopilot px4`) through the binary and
//! the library: what a PX4 would refuse is refused before anything is sent, in the words `check
//! --autopilot px4` uses for the same file; a mission a PX4 flies goes up without home, verified
//! by its checksum; an item PX4 refuses ends the upload with its answer and leaves the old
//! mission stored; the options that make no sense for PX4 are refused. The same personality is
//! compared with PX4 SIH itself by the PX4 tier (`tests/px4_sim_diff.rs`).

use std::time::Duration;

use crate::common::root;
use crate::link_support::{self, antplan, SimProcess};

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::sim::Personality;
use antplan::link::TransferConfig;
use antplan::mission::Frame;

/// `file` exported from the paper 30 × 30 mission with `extra` keys, in `dir`.
fn export(dir: &std::path::Path, extra: &str) -> String {
    crate::common::export_paper_30x30(
        dir,
        "m",
        &format!("cruise_speed_m_s: 8\n{extra}"),
        "waypoints",
    )
    .display()
    .to_string()
}

#[test]
fn upload_refuses_what_px4_would_in_the_words_of_check() {
    let dir = tempfile::tempdir().unwrap();
    let file = export(dir.path(), "");
    let sim = SimProcess::start(&["--autopilot", "px4"]);
    let (code, out, err) = antplan(&["upload", &file, "--to", &sim.endpoint]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(
        err.contains("refused for PX4 quadrotor") && err.contains("nothing was uploaded"),
        "{err}"
    );
    let terrain = root().join("terrain/paper-30x30.yaml");
    let (code, offline, _) = antplan(&[
        "check",
        &file,
        "--terrain",
        terrain.to_str().unwrap(),
        "--autopilot",
        "px4",
    ]);
    assert_eq!(code, 1, "{offline}");
    let reason = |text: &str, after: &str, before: &str| -> String {
        let from = text
            .find(after)
            .map(|i| i + after.len())
            .unwrap_or_else(|| panic!("{text}"));
        text[from..].split(before).next().unwrap().to_string()
    };
    assert_eq!(
        reason(&offline, "would refuse it: ", "\n"),
        reason(&err, "(system 1, component 1): ", "; nothing was uploaded")
    );
    let rest = sim.stop();
    assert!(
        !rest.contains("upload completed"),
        "something was uploaded:\n{rest}"
    );
}

#[test]
fn a_mission_px4_flies_goes_up_without_home_verified_by_its_checksum() {
    let dir = tempfile::tempdir().unwrap();
    // PX4's own acceptance radius (NAV_ACC_RAD): nothing a PX4 with its defaults would miss.
    let file = export(dir.path(), "acceptance_radius_m: 0\n");
    let sim = SimProcess::start(&["--autopilot", "px4"]);
    let (code, out, err) = antplan(&["upload", &file, "--to", &sim.endpoint, "--json"]);
    assert_eq!(code, 0, "{out}{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["verified"], true, "{doc}");
    assert_eq!(doc["home_stripped"], true, "{doc}");
    assert!(
        doc["mission_checksum"].as_u64().is_some_and(|c| c != 0),
        "{doc}"
    );
    let (code, _, err) = antplan(&["clear", "--to", &sim.endpoint]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn options_that_make_no_sense_for_px4_are_refused() {
    for (args, says) in [
        (vec!["--autopilot", "px4", "--fly"], "does not fly"),
        (
            vec!["--autopilot", "px4", "--home", "47.39,8.54,400"],
            "no home item",
        ),
        (vec!["--autopilot", "inav"], "ardupilot or px4"),
    ] {
        let mut all = vec!["sim", "--listen", "udpin:127.0.0.1:0", "--duration", "1"];
        all.extend_from_slice(&args);
        let (code, out, err) = antplan(&all);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[tokio::test]
async fn an_item_px4_refuses_ends_the_upload_and_the_old_mission_stays() {
    let mut cfg = link_support::sim_config(0.0, 1);
    cfg.vehicle.personality = Personality::Px4;
    let sim = link_support::spawn(cfg).await;
    let (mut link, vehicle) = link_support::connect(&sim).await;
    assert!(vehicle.is_px4());
    let opts = UploadOptions {
        transfer: link_support::fast_transfer(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: None,
    };
    let items = link_support::mission(8);
    let report = ops::upload(&mut link, &vehicle, &items, &opts, &mut |_, _| {})
        .await
        .expect("uploaded");
    assert!(report.home_stripped);
    let checksum = report.verified.as_ref().and_then(|v| v.checksum);
    assert!(checksum.is_some_and(|c| c != 0), "{report:?}");
    let stored = sim.snapshot().mission;
    assert_eq!(stored.len(), 7, "no home item: {stored:?}");

    // A new mission (every altitude 5 m up) with a terrain-frame item part-way: ArduPilot would
    // have overwritten the items before it; PX4 keeps the old list whole.
    let mut terrain = items.clone();
    for it in &mut terrain[1..] {
        it.alt_m += 5.0;
    }
    terrain[4].frame = Frame::GLOBAL_TERRAIN_ALT;
    let err = ops::upload(&mut link, &vehicle, &terrain, &opts, &mut |_, _| {})
        .await
        .expect_err("PX4 refuses the terrain frame");
    assert!(err.to_string().contains("UNSUPPORTED_FRAME"), "{err}");
    // (Compared as printed: the yaw of "unchanged" is NaN, which equals nothing.)
    assert_eq!(
        format!("{:?}", sim.snapshot().mission),
        format!("{stored:?}"),
        "the old mission stays"
    );

    let back = ops::download(
        &mut link,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .expect("downloaded");
    assert_eq!(Some(back.mission_id), checksum);
    let frames: Vec<u8> = back.items.iter().map(|i| i.frame.0).collect();
    assert!(
        frames.iter().all(|f| [2, 5, 6].contains(f)),
        "PX4 reads items back in the _INT frames: {frames:?}"
    );
    // A clear leaves nothing: PX4 keeps no home.
    ops::clear(
        &mut link,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .expect("cleared");
    tokio::time::sleep(Duration::from_millis(20)).await;
    assert!(sim.snapshot().mission.is_empty());
}
