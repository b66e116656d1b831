//! The integration tests: one test binary (linking one binary instead of one per file is most of
//! what a cold `cargo test` costs). Each module is a file beside this one; they run the real
//! `antplan` binary and real sockets on 127.0.0.1. Tests that need something the machine may lack
//! (pymavlink, Chromium) are `#[ignore]`d with the reason; `.ci/run` runs them with
//! `--include-ignored`. The SITL tier is the other binary, `tests/sitl.rs`.

mod common;
mod daemon_support;
mod link_support;

mod any_angle_bound;
mod band_cli;
mod check_cli;
mod check_foreign;
mod check_px4;
mod cli_conventions;
mod cli_plan;
mod daemon_api;
mod daemon_demo;
mod daemon_fence;
mod daemon_hostile;
mod daemon_page;
mod daemon_preflight;
mod daemon_queue;
mod daemon_replan;
mod daemon_safety;
mod daemon_signals;
mod daemon_validation;
mod daemon_watch;
mod export_cli;
mod export_props;
mod export_roundtrip;
mod export_terrain;
mod fence_cli;
mod fence_upload;
mod geo_ecef;
mod geo_local_tangent;
mod geo_roundtrip;
mod geo_utm;
mod hostile_core;
mod inflight;
mod input_validation;
mod interlock;
mod link_cli;
mod link_daemon;
mod link_datagrams;
mod link_faults;
mod link_fence;
mod link_hostile;
mod link_loss_rates;
mod link_partners;
mod link_pymavlink;
mod link_radio;
mod link_serial;
mod link_sim_probes;
mod link_sim_px4;
mod link_transfer;
mod planner_props;
mod profile_climb;
mod readme_samples;
mod render_cli;
mod replan;
mod terrain_answers_link;
mod terrain_formats;
mod terrain_fuzz;
mod terrain_geotiff;
mod terrain_real;
mod terrain_tiles;

/// `autotests = false` (Cargo.toml) builds only the files declared as modules: a test file that is
/// not declared in this file, `tests/sitl.rs` or `tests/px4.rs` would never run, silently.
#[test]
fn every_test_file_is_a_module_of_a_test_binary() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let roots = ["integration.rs", "sitl.rs", "px4.rs"]
        .map(|r| std::fs::read_to_string(dir.join(r)).expect("read a test root"));
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("read tests/") {
        let name = entry
            .expect("entry")
            .file_name()
            .to_string_lossy()
            .into_owned();
        let Some(stem) = name.strip_suffix(".rs") else {
            continue;
        };
        if ["integration", "sitl", "px4"].contains(&stem) {
            continue;
        }
        let line = format!("mod {stem};");
        if !roots.iter().any(|r| r.lines().any(|l| l.trim() == line)) {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "test files declared nowhere: {missing:?}"
    );
}
