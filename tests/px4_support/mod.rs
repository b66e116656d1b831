//! Shared helpers of the PX4 tier (`tests/px4.rs`): a real PX4 SIH per test (`instance`), started
//! by the launcher in `ANTPLAN_PX4_DIR` with home at the mission's start and stopped when its
//! guard drops; the `antplan` binary run against it as a user would.
//!
//! Opt-in like the SITL tier: every PX4 test is `#[ignore]`d with the reason and runs with
//! `--include-ignored` when `ANTPLAN_PX4_DIR` names the folder of `run-px4.sh` (`.ci/run` sets it
//! when `../shared/px4-sitl/run-px4.sh` exists).

#![allow(dead_code)]

pub mod flight;
pub mod instance;

pub use instance::Px4;

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use antplan::link::{Link, LinkConfig, Vehicle, VehicleSelect};

/// The folder holding `run-px4.sh`, `bin/` and `etc/`, from `ANTPLAN_PX4_DIR`. The PX4 tests are
/// `#[ignore]`d, so this runs only when they are asked for: then a missing or wrong variable fails
/// the test with what to set, never passes it unrun.
///
/// PX4's start-up scripts call its commands through links (`bin/px4-param` -> `px4`). A copy that
/// lost them (plain files holding the text `px4`, not executable) cannot start; then the tests
/// run the launcher from a folder of our own with the links made again, beside the same binary.
pub fn px4_dir() -> &'static Path {
    static DIR: OnceLock<(PathBuf, Option<tempfile::TempDir>)> = OnceLock::new();
    let (dir, _) = DIR.get_or_init(|| {
        let p = std::env::var_os("ANTPLAN_PX4_DIR").unwrap_or_else(|| {
            panic!(
                "the PX4 tier needs ANTPLAN_PX4_DIR=PATH/px4-sitl \
                 (.ci/run sets it when ../shared/px4-sitl/run-px4.sh exists)"
            )
        });
        let p = std::fs::canonicalize(&p)
            .unwrap_or_else(|e| panic!("ANTPLAN_PX4_DIR={}: {e}", Path::new(&p).display()));
        assert!(
            p.join("run-px4.sh").is_file() && p.join("bin/px4").is_file(),
            "ANTPLAN_PX4_DIR={}: no run-px4.sh and bin/px4 there",
            p.display()
        );
        if commands_runnable(&p) {
            (p, None)
        } else {
            let shadow = relinked(&p);
            (shadow.path().to_path_buf(), Some(shadow))
        }
    });
    dir
}

/// Whether `bin/px4-param` (one of PX4's command links) can be run.
fn commands_runnable(dir: &Path) -> bool {
    std::fs::metadata(dir.join("bin/px4-param"))
        .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// A folder with a copy of `run-px4.sh`, `etc` linked to the original, `bin/px4` and
/// `bin/px4-alias.sh` linked to the originals and every other `bin/px4-*` a link to `px4`.
fn relinked(from: &Path) -> tempfile::TempDir {
    let to = tempfile::Builder::new()
        .prefix("antplan-px4-links.")
        .tempdir()
        .expect("a temp dir");
    let bin = to.path().join("bin");
    std::fs::create_dir(&bin).expect("bin/");
    std::fs::copy(from.join("run-px4.sh"), to.path().join("run-px4.sh")).expect("run-px4.sh");
    std::os::unix::fs::symlink(from.join("etc"), to.path().join("etc")).expect("etc");
    for entry in std::fs::read_dir(from.join("bin")).expect("bin/") {
        let name = entry.expect("an entry").file_name();
        let target = if name == "px4" || name == "px4-alias.sh" {
            from.join("bin").join(&name)
        } else {
            PathBuf::from("px4")
        };
        std::os::unix::fs::symlink(target, bin.join(&name)).expect("a link");
    }
    eprintln!(
        "{}/bin: PX4's command links are plain files; running from {} with them relinked",
        from.display(),
        to.path().display()
    );
    to
}

/// Starts a PX4 with home at `(lat, lon, alt AMSL)`.
pub fn start(home: (f64, f64, f64)) -> Px4 {
    Px4::start(px4_dir(), home)
}

/// Starts a PX4 ([`start`]) and links to it over its udpin endpoint (the test then holds the port:
/// the binary cannot talk to this PX4 meanwhile).
pub async fn start_linked(home: (f64, f64, f64)) -> (Px4, Link, Vehicle) {
    start_linked_with(home, 1).await
}

/// [`start_linked`] with simulated time `speedup` times as fast ([`Px4::start_with`]).
pub async fn start_linked_with(home: (f64, f64, f64), speedup: u32) -> (Px4, Link, Vehicle) {
    let px4 = tokio::task::spawn_blocking(move || Px4::start_with(px4_dir(), home, speedup))
        .await
        .expect("PX4 started");
    let (link, vehicle) = link_to(&px4).await;
    (px4, link, vehicle)
}

/// A link to a running `px4` over its udpin endpoint, once its heartbeat is heard.
async fn link_to(px4: &Px4) -> (Link, Vehicle) {
    let endpoint = px4.endpoint.parse().expect("an endpoint");
    let mut link = Link::connect(&endpoint, LinkConfig::default())
        .await
        .expect("the link");
    let vehicle = link
        .wait_for_vehicle(VehicleSelect::First, Duration::from_secs(10))
        .await
        .expect("PX4's heartbeat");
    (link, vehicle)
}

/// Sets `NAV_MC_ALT_RAD` to what a PX4 needs to reach waypoints of our default 2 m radius
/// (`antplan::mission::acceptance`), as the refusal tells a user to.
pub async fn allow_small_radii(link: &mut Link, vehicle: &Vehicle) {
    let alt_rad = antplan::mission::acceptance::PX4_ALT_RAD_FOR_SMALL_RADII_M as f32;
    antplan::link::ops::set_params(
        link,
        vehicle,
        &[("NAV_MC_ALT_RAD", alt_rad)],
        antplan::link::TransferConfig::default(),
    )
    .await
    .unwrap_or_else(|e| panic!("set NAV_MC_ALT_RAD: {e}"));
}

/// Sets `NAV_MC_ALT_RAD` on a running `px4` ([`allow_small_radii`]) over a link that is closed
/// again, so that the binary can talk to it next.
pub fn allow_small_radii_on(px4: &Px4) {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("a runtime")
        .block_on(async {
            let (mut link, vehicle) = link_to(px4).await;
            allow_small_radii(&mut link, &vehicle).await;
        });
}

/// Starts a PX4 ([`start`]) ready for our 2 m radius ([`allow_small_radii_on`]).
pub fn start_for_small_radii(home: (f64, f64, f64)) -> Px4 {
    let px4 = start(home);
    allow_small_radii_on(&px4);
    px4
}

/// The items read back match the ones sent, seq 0 (home) left out of both: PX4 keeps no home
/// item, so a download's seq 0 is made by the ground station, not read from the vehicle.
pub fn assert_same_after_home(
    sent: &[antplan::mission::MissionItem],
    got: &[antplan::mission::MissionItem],
) {
    let renumber = |items: &[antplan::mission::MissionItem]| -> Vec<antplan::mission::MissionItem> {
        items
            .iter()
            .skip(1)
            .zip(0u16..)
            .map(|(i, seq)| antplan::mission::MissionItem { seq, ..*i })
            .collect()
    };
    // PX4 (MAV_AUTOPILOT_PX4 = 12), a quadrotor (MAV_TYPE_QUADROTOR = 2).
    let rules = antplan::link::CompareRules::for_autopilot(12, 2);
    if let Err(e) = antplan::link::verify::compare(&renumber(sent), &renumber(got), &rules) {
        panic!("the mission downloaded from PX4 differs from the one sent: {e}");
    }
}

/// Runs `antplan ARGS...` and fails the test with its stderr unless it exits 0; returns stdout.
pub fn antplan_ok(args: &[&str]) -> String {
    let (code, out, err) = crate::link_support::antplan(args);
    assert_eq!(code, 0, "antplan {}: exit {code}\n{err}", args.join(" "));
    out
}

/// Downloads the mission with the binary into `dir/NAME.down.waypoints`; returns the file's text.
pub fn download(from: &str, dir: &Path, name: &str) -> String {
    let path = dir.join(format!("{name}.down.waypoints"));
    antplan_ok(&[
        "download",
        "--from",
        from,
        "-o",
        &path.display().to_string(),
    ]);
    std::fs::read_to_string(&path).expect("the downloaded file")
}

/// Where PX4 SIH starts: at the mission's home, on a ground at home's elevation or, for a
/// mission that flies lower than its home (`trap-30x30` descends a valley 70 m below its start),
/// at the lowest ground under its items less half a metre. SIH's world is flat at its home's
/// altitude: a mission below it would meet SIH's ground in the air over our valley ("Landing
/// detected" 111 m before a waypoint 17 m below home, measured).
pub fn sih_home(planned: &crate::sitl_support::mission::Planned) -> (f64, f64, f64) {
    let (lat, lon, home_m) = planned.home();
    let lowest_m = planned
        .items
        .iter()
        .filter(|i| i.lat_deg != 0.0 || i.lon_deg != 0.0)
        .filter_map(|i| {
            planned.grid.cell_of(antplan::geo::LatLon {
                lat_deg: i.lat_deg,
                lon_deg: i.lon_deg,
            })
        })
        .map(|c| planned.grid.height_m(c))
        .fold(home_m, f64::min);
    if lowest_m < home_m {
        (lat, lon, lowest_m - 0.5)
    } else {
        (lat, lon, home_m)
    }
}
