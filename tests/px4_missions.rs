//! PX4 tier: every bundled mission uploaded, verified, downloaded and cleared by the `antplan`
//! binary on a fresh PX4 SIH whose home is the mission's start, as a PX4 user would (`udpin:`,
//! one client at a time: PX4 answers only the first address that writes to it).
//!
//! Runs when `ANTPLAN_PX4_DIR` is set (`.ci/run` does when `../shared/px4-sitl/run-px4.sh`
//! exists); `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use antplan::mission::import::parse_mission_file;
use antplan::mission::MissionItem;
use px4_support::{antplan_ok, assert_same_after_home, download};
use sitl_support::mission::{bundled, plan, Planned};

/// Mission items in a WPL file after its header and home row.
fn items_after_home(wpl: &str) -> usize {
    wpl.lines().skip(2).filter(|l| !l.trim().is_empty()).count()
}

/// A download from PX4 is a QGC WPL file as a ground station writes one: no `_INT` frames (PX4
/// reads items back in frames 5/6), and seq 0 is PX4's HOME_POSITION (the mission's start, where
/// the instance was started), not a placeholder.
fn assert_wpl_layout(planned: &Planned, got: &[MissionItem], text: &str) {
    let int_frames: Vec<(u16, u8)> = got
        .iter()
        .filter(|i| i.frame.canonical() != i.frame)
        .map(|i| (i.seq, i.frame.0))
        .collect();
    assert!(
        int_frames.is_empty(),
        "{}: _INT frames (seq, frame) in the file: {int_frames:?}\n{text}",
        planned.name
    );
    let (lat, lon, alt) = planned.home();
    let home = &got[0];
    let off_m = (home.lat_deg - lat).abs().max((home.lon_deg - lon).abs()) * 111_320.0;
    assert!(
        off_m < 1.0 && (f64::from(home.alt_m) - alt).abs() < 1.0,
        "{}: home row {:.7}, {:.7}, {:.1} m, not PX4's home {lat:.7}, {lon:.7}, {alt:.1} m\n{text}",
        planned.name,
        home.lat_deg,
        home.lon_deg,
        home.alt_m
    );
}

#[test]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
fn every_bundled_mission_uploads_verifies_downloads_and_clears_on_px4() {
    let dir = tempfile::tempdir().unwrap();
    for path in bundled() {
        let planned = plan(&path, dir.path());
        let px4 = px4_support::start_for_small_radii(planned.home());
        let to = px4.endpoint.as_str();
        let file = planned.waypoints.display().to_string();
        let out = antplan_ok(&["upload", &file, "--to", to, "--json"]);
        let doc: serde_json::Value = serde_json::from_str(&out).expect("upload --json");
        assert_eq!(doc["verified"], true, "{}: {out}", planned.name);
        // PX4 reports its CRC32 of the stored list at upload and readback: they agreed.
        assert!(
            doc["mission_checksum"].as_u64().is_some_and(|c| c != 0),
            "{}: {out}",
            planned.name
        );
        assert_eq!(doc["home_stripped"], true, "{}: {out}", planned.name);
        assert_eq!(
            doc["items"],
            planned.items.len() - 1,
            "{}: {out}",
            planned.name
        );

        let text = download(to, dir.path(), &planned.name);
        let got = parse_mission_file("down.waypoints", &text).expect("a WPL file");
        assert_same_after_home(&planned.items, &got);
        assert_wpl_layout(&planned, &got, &text);

        antplan_ok(&["clear", "--to", to]);
        let after = download(to, dir.path(), "cleared");
        assert_eq!(
            items_after_home(&after),
            0,
            "{}: items left after a clear:\n{after}",
            planned.name
        );
        eprintln!(
            "{}: {} items on PX4, read back, cleared",
            planned.name,
            planned.items.len() - 1
        );
    }
}

#[test]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
fn waypoints_a_px4_would_miss_are_refused_until_its_vertical_acceptance_allows_them() {
    let dir = tempfile::tempdir().unwrap();
    let mission = sitl_support::root().join("missions/paper-10x10.yaml");
    let planned = plan(&mission, dir.path());
    let px4 = px4_support::start(planned.home());
    let to = px4.endpoint.as_str();
    let file = planned.waypoints.display().to_string();
    // PX4's defaults: NAV_MC_ALT_RAD 0.8 m, below what our 2 m radius needs.
    let (code, out, err) = crate::link_support::antplan(&["upload", &file, "--to", to]);
    assert_eq!(code, 2, "{out}\n{err}");
    assert!(
        err.contains("have an acceptance radius of 2 m") && err.contains("NAV_MC_ALT_RAD 0.8 m"),
        "{err}"
    );
    assert!(err.contains("nothing was uploaded"), "{err}");
    let after = download(to, dir.path(), "refused");
    assert_eq!(after.lines().count(), 2, "a mission went up:\n{after}");
    // `check --autopilot px4` says the same before any link, from PX4's defaults (those of
    // this PX4): the same rules, the same words.
    let terrain = sitl_support::root().join("terrain/paper-10x10.yaml");
    let terrain = terrain.to_str().unwrap();
    let check = ["check", &file, "--terrain", terrain, "--autopilot", "px4"];
    let (code, offline, _) = crate::link_support::antplan(&check);
    assert_eq!(code, 1, "{offline}");
    let said = |text: &str, after: &str, before: &str| {
        let from = text.find(after).map(|i| i + after.len());
        let said = from.and_then(|i| text[i..].split(before).next().map(str::to_string));
        said.unwrap_or_else(|| panic!("no `{after}` in {text}"))
    };
    assert_eq!(
        said(&offline, "would refuse it: ", "\n"),
        said(&err, "): ", "; nothing was uploaded"),
        "check --autopilot px4 and upload disagree"
    );
    // A frame PX4 refuses whatever its parameters is refused before it is sent, with the rest.
    let text = std::fs::read_to_string(&planned.waypoints).unwrap();
    let terrain_framed: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| match i {
            0 | 1 => format!("{l}\n"),
            _ => format!("{}\n", l.replacen("\t0\t16\t", "\t10\t16\t", 1)),
        })
        .collect();
    let framed = dir.path().join("terrain-frame.waypoints");
    std::fs::write(&framed, terrain_framed).unwrap();
    let framed = framed.display().to_string();
    let (code, out, err) = crate::link_support::antplan(&["upload", &framed, "--to", to]);
    assert_eq!(code, 2, "{out}\n{err}");
    assert!(
        err.contains("frame 10 (terrain-relative): PX4 refuses it")
            && err.contains("have an acceptance radius of 2 m")
            && err.contains("nothing was uploaded"),
        "{err}"
    );
    // As the refusal says: NAV_MC_ALT_RAD 8, and the same file goes up.
    px4_support::allow_small_radii_on(&px4);
    let out = antplan_ok(&["upload", &file, "--to", to, "--json"]);
    let doc: serde_json::Value = serde_json::from_str(&out).expect("upload --json");
    assert_eq!(doc["verified"], true, "{out}");
}
