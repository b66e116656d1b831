//! PX4 tier: a fence that is live, not only stored. With the `antplan` binary: a fence closer to
//! home or the path than PX4 keeps a multicopter (2 × NAV_ACC_RAD) is refused before anything is
//! uploaded; a fence PX4 can use goes up with GF_ACTION reported and none of ArduPilot's FENCE_*
//! parameters; a mission without a fence then says loudly that the old fence and rally points
//! stay. Through the library, as another tool would upload it: a fence whose inclusion zone does
//! not contain PX4's home is reported as not live, in PX4's words.
//!
//! Runs when `ANTPLAN_PX4_DIR` is set; `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use antplan::link::fence_upload::{upload_fence_and_rally, FenceToUpload, FenceUploadError};
use antplan::mission::fence::FencePlan;
use px4_support::{antplan_ok, download};
use sitl_support::mission::plan;

/// fenced-30x30 with an inclusion polygon about 200 m beyond the terrain on every side, no
/// exclusion zones, and `enable: true`: every rule of PX4's is met.
fn wide_fence_mission(dir: &std::path::Path) -> std::path::PathBuf {
    let root = sitl_support::root();
    let text = std::fs::read_to_string(root.join("missions/fenced-30x30.yaml")).unwrap();
    let mut out = String::new();
    let mut in_inclusion = false;
    for line in text.lines() {
        let l = line.trim_start();
        if line.starts_with("terrain:") {
            out.push_str(&format!(
                "terrain: {}\n",
                root.join("terrain/paper-30x30.yaml").display()
            ));
        } else if l.starts_with("enable:") {
            out.push_str("  enable: true\n");
        } else if l.starts_with("inclusion:") {
            in_inclusion = true;
            out.push_str(line);
            out.push('\n');
        } else if l.starts_with("polygon:") && in_inclusion {
            in_inclusion = false;
            out.push_str(
                "    polygon: [{lat_deg: 47.3995, lon_deg: 8.5430}, {lat_deg: 47.3995, lon_deg: 8.5520}, \
                 {lat_deg: 47.3930, lon_deg: 8.5520}, {lat_deg: 47.3930, lon_deg: 8.5430}]\n",
            );
        } else if l.starts_with("exclude_no_fly:") {
            out.push_str("  exclude_no_fly: false\n");
        } else if l.starts_with("exclusion_circles:") || l.starts_with("- {center:") {
            continue;
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    let path = dir.join("wide-fence.yaml");
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
fn a_fence_inside_px4s_margin_is_refused_and_one_outside_it_goes_up_live() {
    let dir = tempfile::tempdir().unwrap();
    let fenced = sitl_support::root().join("missions/fenced-30x30.yaml");
    let planned = plan(&fenced, dir.path());
    let px4 = px4_support::start_for_small_radii(planned.home());
    let to = px4.endpoint.as_str();

    // fenced-30x30 keeps 2 m (its margin_m): home is 3 m inside the inclusion edge.
    let file = fenced.display().to_string();
    let (code, out, err) = crate::link_support::antplan(&["upload", &file, "--to", to]);
    assert_eq!(code, 2, "{out}\n{err}");
    assert!(err.contains("2 × NAV_ACC_RAD 10 m"), "{err}");
    assert!(err.contains("home (seq 0)"), "{err}");
    assert!(err.contains("nothing was uploaded"), "{err}");
    let after = download(to, dir.path(), "refused");
    assert_eq!(after.lines().count(), 2, "a mission went up:\n{after}");

    // A fence 200 m out: uploaded, live, PX4's default GF_ACTION read as the integer it is (PX4 sends
    // integer parameters bytewise), no FENCE_* parameter asked for.
    let wide = wide_fence_mission(dir.path()).display().to_string();
    let out = antplan_ok(&["upload", &wide, "--to", to]);
    assert!(
        out.contains("fence: PX4 enforces it by GF_ACTION=2 (Hold mode)"),
        "{out}"
    );
    assert!(!out.contains("FENCE_"), "{out}");
    assert!(
        out.contains("rally: 2 items uploaded and verified"),
        "{out}"
    );

    // The same mission without its fence: the old fence and rally points are said to stay.
    let (code, out, err) = crate::link_support::antplan(&[
        "upload",
        &planned.waypoints.display().to_string(),
        "--to",
        to,
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        err.contains("still holds 5 fence item(s)") && err.contains("still holds 2 rally point(s)"),
        "{err}"
    );

    // A second client over udpout (PX4 answers the udpin address that wrote first) is told why.
    let out_to = format!("udpout:127.0.0.1:{}", 18570 + px4.instance);
    let (code, _, err) =
        crate::link_support::antplan(&["download", "--from", &out_to, "--heartbeat-timeout", "3"]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("PX4 answers only the first address") && err.contains("udpin:"),
        "{err}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
async fn a_fence_without_px4s_home_inside_is_reported_not_live() {
    let dir = tempfile::tempdir().unwrap();
    let planned = plan(
        &sitl_support::root().join("missions/fenced-30x30.yaml"),
        dir.path(),
    );
    let fence = FencePlan::from_mission(&planned.file, &planned.grid)
        .expect("the fence builds")
        .expect("fenced-30x30 has a fence");
    // PX4's home 500 m south of the fence (its southern edge is 300 m south of the start).
    let (lat, lon, alt) = planned.home();
    let (px4, mut link, vehicle) = px4_support::start_linked((lat - 0.0045, lon, alt)).await;
    let upload = FenceToUpload {
        plan: fence,
        alt_max_m: None,
    };
    let got = upload_fence_and_rally(
        &mut link,
        &vehicle,
        &upload,
        &sitl_support::upload_options(),
        &mut |_, _| {},
    )
    .await;
    match got {
        Err(FenceUploadError::NotLive(words)) => {
            assert!(words.contains("Geofence invalid"), "{words}");
            eprintln!("PX4 said: {words}");
        }
        other => panic!("a fence PX4 drops was not reported as not live: {other:?}"),
    }
    drop(px4);
}
