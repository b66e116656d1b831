//! SITL tier: every bundled mission uploaded, verified, downloaded and cleared by the `antplan`
//! binary on a fresh ArduCopter SITL whose home is the mission's start; a 500-item mission
//! through the library. The same uploads go to `antplan sim` for the README's comparison.
//!
//! Runs when `ANTPLAN_SITL_BIN` is set (`.ci/run` does when `../shared/sitl/arducopter` exists);
//! `#[ignore]`d otherwise (see `tests/sitl.rs`).

use crate::link_support;
use crate::sitl_support;

use std::fmt::Write as _;

use antplan::link::ops;
use antplan::link::sim::SimConfig;
use antplan::link::verify::compare;
use antplan::link::CompareRules;
use antplan::mission::MissionItem;
use link_support::{antplan, mission, SimProcess};
use sitl_support::mission::{bundled, plan};
use sitl_support::{out_dir, sitl_bin, Sitl, SitlOptions};

/// Seconds of the upload and of the readback, from `antplan upload --json`.
fn upload_with_binary(file: &std::path::Path, to: &str) -> (f64, f64, usize) {
    let (code, out, err) = antplan(&["upload", &file.display().to_string(), "--to", to, "--json"]);
    assert_eq!(
        code,
        0,
        "antplan upload {} --to {to}: {err}",
        file.display()
    );
    let doc: serde_json::Value = serde_json::from_str(&out).expect("upload --json");
    assert_eq!(doc["verified"], true, "{out}");
    (
        doc["upload_s"].as_f64().expect("upload_s"),
        doc["verify_s"].as_f64().expect("verify_s"),
        doc["items"].as_u64().expect("items") as usize,
    )
}

/// Downloads with the binary into a `.waypoints` file and returns its text.
fn download_with_binary(from: &str, dir: &std::path::Path, name: &str) -> String {
    let path = dir.join(format!("{name}.down.waypoints"));
    let (code, _, err) = antplan(&[
        "download",
        "--from",
        from,
        "-o",
        &path.display().to_string(),
    ]);
    assert_eq!(code, 0, "antplan download --from {from}: {err}");
    std::fs::read_to_string(&path).expect("the downloaded file")
}

/// The items read back match the ones sent, under ArduPilot's comparison rules (seq 0 by its
/// command only: ArduPilot stores its own home there; positions to 1e-7°, altitudes as f32).
fn assert_same(sent: &[MissionItem], got: &[MissionItem]) {
    let rules = CompareRules::for_autopilot(3, 2);
    if let Err(e) = compare(sent, got, &rules) {
        panic!("the vehicle's mission differs from the one sent: {e}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn every_bundled_mission_uploads_verifies_downloads_and_clears() {
    let bin = sitl_bin();
    let dir = tempfile::tempdir().unwrap();
    let mut table = String::from(
        "| mission | items | SITL upload + readback, ms | `antplan sim` upload + readback, ms |\n\
         | --- | ---: | ---: | ---: |\n",
    );
    for path in bundled() {
        let planned = plan(&path, dir.path());
        let (lat, lon, alt) = planned.home();
        let (sitl, link, _vehicle) = Sitl::start(&bin, &SitlOptions::at(lat, lon, alt)).await;
        // The binary talks to SERIAL1; our own link stays on SERIAL0 (one client per port).
        let to = sitl.serial1().to_string();
        let file = planned.waypoints.clone();
        let (up, back, n) = tokio::task::spawn_blocking(move || upload_with_binary(&file, &to))
            .await
            .unwrap();
        assert_eq!(n, planned.items.len());
        let to = sitl.serial1().to_string();
        let d = dir.path().to_path_buf();
        let name = planned.name.clone();
        let got = tokio::task::spawn_blocking(move || download_with_binary(&to, &d, &name))
            .await
            .unwrap();
        let got = antplan::mission::import::parse_mission_file("down.waypoints", &got)
            .expect("a WPL file");
        assert_same(&planned.items, &got);
        let to = sitl.serial1().to_string();
        let (code, _, err) = tokio::task::spawn_blocking(move || antplan(&["clear", "--to", &to]))
            .await
            .unwrap();
        assert_eq!(code, 0, "antplan clear: {err}");
        let to = sitl.serial1().to_string();
        let d = dir.path().to_path_buf();
        let after = tokio::task::spawn_blocking(move || download_with_binary(&to, &d, "cleared"))
            .await
            .unwrap();
        // ArduPilot keeps its home at seq 0 (a WPL file: one header line, one line per item).
        let left = after
            .lines()
            .skip(1)
            .filter(|l| !l.trim().is_empty())
            .count();
        assert!(left <= 1, "{left} items after a clear:\n{after}");
        drop(link);
        drop(sitl);

        // The same upload to `antplan sim`, with the same (default) protocol timeouts.
        let sim = SimProcess::start(&[]);
        let file = planned.waypoints.clone();
        let to = sim.endpoint.clone();
        let (sim_up, sim_back, _) =
            tokio::task::spawn_blocking(move || upload_with_binary(&file, &to))
                .await
                .unwrap();
        sim.stop();
        let ms = |s: f64| s * 1000.0;
        let _ = writeln!(
            table,
            "| {} | {n} | {:.1} + {:.1} | {:.1} + {:.1} |",
            planned.name,
            ms(up),
            ms(back),
            ms(sim_up),
            ms(sim_back)
        );
    }
    eprintln!("{table}");
    std::fs::write(out_dir().join("upload-times.md"), table).unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn five_hundred_items_upload_verify_download_clear() {
    let bin = sitl_bin();
    let items = mission(500);
    let home = &items[0];
    let (_sitl, mut link, vehicle) = Sitl::start(
        &bin,
        &SitlOptions::at(home.lat_deg, home.lon_deg, f64::from(home.alt_m)),
    )
    .await;
    let report = sitl_support::upload_download_clear(&mut link, &vehicle, &items).await;
    assert_eq!(report.items.len(), 500);
    // The same upload to the embedded simulated vehicle, for the README's comparison.
    let sim = link_support::spawn(SimConfig::new("udpin:127.0.0.1:0".parse().unwrap())).await;
    let (mut sim_link, sim_vehicle) = link_support::connect(&sim).await;
    let on_sim = ops::upload(
        &mut sim_link,
        &sim_vehicle,
        &items,
        &sitl_support::upload_options(),
        &mut |_, _| {},
    )
    .await
    .unwrap_or_else(|e| panic!("sim: {e}"));
    let line = format!(
        "| 500-item mission | 500 | {:.1} + {:.1} | {:.1} + {:.1} |\n",
        report.upload_time.as_secs_f64() * 1000.0,
        report.verify_time.as_secs_f64() * 1000.0,
        on_sim.upload_time.as_secs_f64() * 1000.0,
        on_sim.verify_time.as_secs_f64() * 1000.0
    );
    eprint!("{line}");
    std::fs::write(out_dir().join("upload-times-500.md"), line).unwrap();
}
