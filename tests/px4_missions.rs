//! PX4 tier: every bundled mission uploaded, verified, downloaded and cleared by the `antplan`
//! binary on a fresh PX4 SIH whose home is the mission's start, as a PX4 user would (`udpin:`,
//! one client at a time: PX4 answers only the first address that writes to it).
//!
//! Runs when `ANTPLAN_PX4_DIR` is set (`.ci/run` does when `../shared/px4-sitl/run-px4.sh`
//! exists); `#[ignore]`d otherwise (see `tests/px4.rs`).

use crate::px4_support;
use crate::sitl_support;

use antplan::mission::import::parse_mission_file;
use px4_support::{antplan_ok, assert_same_after_home, download};
use sitl_support::mission::{bundled, plan};

/// Mission items in a WPL file after its header and home row.
fn items_after_home(wpl: &str) -> usize {
    wpl.lines().skip(2).filter(|l| !l.trim().is_empty()).count()
}

#[test]
#[ignore = "needs ANTPLAN_PX4_DIR=PATH/px4-sitl (the PX4 tier; .ci/run sets it)"]
fn every_bundled_mission_uploads_verifies_downloads_and_clears_on_px4() {
    let dir = tempfile::tempdir().unwrap();
    for path in bundled() {
        let planned = plan(&path, dir.path());
        let px4 = px4_support::start(planned.home());
        let to = px4.endpoint.as_str();
        let file = planned.waypoints.display().to_string();
        let out = antplan_ok(&["upload", &file, "--to", to, "--json"]);
        let doc: serde_json::Value = serde_json::from_str(&out).expect("upload --json");
        assert_eq!(doc["verified"], true, "{}: {out}", planned.name);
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
