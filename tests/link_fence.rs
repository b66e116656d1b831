//! The geofence and the rally points over the MAVLink link, against the real binary: `antplan sim`
//! in its own process on 127.0.0.1 with 20 % loss, fence and rally uploaded and verified through
//! the library's operations, parameters set and read, then `antplan download --list` and
//! `antplan clear --list` by type, and the mission untouched throughout.

use crate::link_support;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::verify::{compare, CompareRules};
use antplan::link::{Endpoint, MissionList};
use antplan::mission::import::parse_mission_file;
use antplan::mission::Frame;
use link_support::{
    antplan, connect_to, fast_transfer, fence_around, mission, rally_around, write_waypoints,
    SimProcess, FAST, SIM_FAST,
};

fn cli(args: &[&str]) -> (i32, String, String) {
    let all: Vec<&str> = args.iter().copied().chain(FAST.iter().copied()).collect();
    antplan(&all)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fence_and_rally_upload_verify_download_and_clear_by_type() {
    let dir = tempfile::tempdir().unwrap();
    let sim_args: Vec<&str> = SIM_FAST
        .iter()
        .copied()
        .chain(["--drop", "0.2", "--seed", "11"])
        .collect();
    let sim = SimProcess::start(&sim_args);
    let to = sim.endpoint.clone();

    // The mission first, with the CLI.
    let items = mission(8);
    let file = write_waypoints(dir.path(), "m.waypoints", &items);
    let (code, out, err) = cli(&["upload", file.to_str().unwrap(), "--to", &to]);
    assert_eq!(code, 0, "{out}\n{err}");

    // Fence, rally and parameters through the library.
    let endpoint: Endpoint = to.parse().unwrap();
    {
        let (mut link, vehicle) = connect_to(&endpoint, None).await.expect("vehicle");
        let opts = UploadOptions {
            transfer: fast_transfer(),
            verify: true,
            home_item: HomeItem::Auto,
            rules: None,
        };
        for (list, items) in [
            (MissionList::Fence, fence_around(46.5, 8.25)),
            (MissionList::Rally, rally_around(46.5, 8.25)),
        ] {
            let report = ops::upload_list(&mut link, &vehicle, list, &items, &opts, &mut |_, _| {})
                .await
                .unwrap_or_else(|e| panic!("{list}: {e}"));
            assert!(!report.home_stripped);
            let verified = report.verified.expect("read back");
            assert_eq!(verified.items, items.len(), "{list}");
            // The sim heartbeats as ArduPilot: the rules are ArduPilot's for that list.
            assert!(verified.rules.contains(list.name()), "{}", verified.rules);
        }
        let set = ops::set_params(
            &mut link,
            &vehicle,
            &[
                ("FENCE_ALT_MAX", 120.0),
                ("FENCE_TYPE", 5.0),
                ("FENCE_ENABLE", 1.0),
            ],
            fast_transfer(),
        )
        .await
        .expect("parameters set");
        assert_eq!(set.len(), 3);
        assert_eq!((set[0].value, set[2].param_type.as_str()), (120.0, "INT8"));
        let read = ops::read_params(
            &mut link,
            &vehicle,
            &["FENCE_MARGIN", "FENCE_ALT_MAX"],
            fast_transfer(),
        )
        .await
        .expect("parameters read");
        assert_eq!((read[0].value, read[1].value), (2.0, 120.0));
        let err = ops::read_params(&mut link, &vehicle, &["NO_SUCH_PARAM"], fast_transfer())
            .await
            .unwrap_err();
        assert!(err.to_string().contains("NO_SUCH_PARAM"), "{err}");

        // Downloads by type, compared as ArduPilot stores them.
        let rules = CompareRules::ardupilot(false);
        let got = ops::download_list(
            &mut link,
            &vehicle,
            MissionList::Fence,
            fast_transfer(),
            &mut |_, _| {},
        )
        .await
        .unwrap();
        compare(
            &fence_around(46.5, 8.25),
            &got.items,
            &rules.for_list(MissionList::Fence),
        )
        .unwrap();
        assert!(got
            .items
            .iter()
            .all(|i| i.frame == Frame::GLOBAL && i.alt_m == 0.0));
        let got = ops::download_list(
            &mut link,
            &vehicle,
            MissionList::Rally,
            fast_transfer(),
            &mut |_, _| {},
        )
        .await
        .unwrap();
        compare(
            &rally_around(46.5, 8.25),
            &got.items,
            &rules.for_list(MissionList::Rally),
        )
        .unwrap();
        assert_eq!(got.items[1].alt_m, 55.0, "whole metres");
    }
    // (The link is closed: over udpin the sim answers whoever spoke last.)

    let json = dir.path().join("fence.json");
    let (code, _, err) = cli(&[
        "download",
        "--from",
        &to,
        "--list",
        "fence",
        "-o",
        json.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("downloaded 9 fence items"), "{err}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["list"], "fence");
    assert_eq!(doc["items"].as_array().unwrap().len(), 9);
    assert_eq!(doc["items"][7]["what"], "exclusion circle");
    assert_eq!(doc["items"][7]["params"][0], 30.5);
    let (code, out, err) = cli(&["download", "--from", &to, "--list", "rally"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("rally: 2 items\n"), "{out}");
    // A fence list is not a .waypoints file.
    let (code, _, err) = cli(&[
        "download",
        "--from",
        &to,
        "--list",
        "fence",
        "-o",
        "x.waypoints",
    ]);
    assert_eq!(code, 2, "{err}");

    let (code, out, err) = cli(&["clear", "--to", &to, "--list", "fence"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("cleared the fence on"), "{out}");
    let (_, out, _) = cli(&["download", "--from", &to, "--list", "fence"]);
    assert!(out.starts_with("fence: 0 items"), "{out}");
    let (_, out, _) = cli(&["download", "--from", &to, "--list", "rally"]);
    assert!(out.starts_with("rally: 2 items"), "{out}");
    // The mission is untouched by all of it.
    let (code, text, err) = cli(&["download", "--from", &to]);
    assert_eq!(code, 0, "{err}");
    let got = parse_mission_file("back.waypoints", &text).unwrap();
    compare(&items, &got, &CompareRules::exact()).unwrap();

    let (code, out, err) = cli(&["clear", "--to", &to, "--list", "all"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 3, "{out}");
    let (_, out, _) = cli(&["download", "--from", &to, "--list", "rally"]);
    assert!(out.starts_with("rally: 0 items"), "{out}");

    let log = sim.stop();
    for line in [
        "fence stored: 9 items",
        "rally points stored: 2",
        "parameter set: FENCE_ENABLE = 1",
        "fence cleared",
        "rally points cleared",
        "mission cleared",
    ] {
        assert!(
            log.contains(line),
            "{line:?} missing from the sim's log:\n{log}"
        );
    }
}
