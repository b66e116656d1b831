//! The real binary: `antplan sim` in one process, `antplan upload | download | clear` in others,
//! over UDP on 127.0.0.1. Exit statuses: 0 verified, 1 failed transfer, 2 bad input.

use crate::link_support;

use antplan::link::verify::{compare, CompareRules};
use antplan::mission::import::parse_mission_file;
use link_support::{antplan, mission, write_waypoints, SimProcess, FAST, SIM_FAST};

fn with_fast<'a>(args: &[&'a str]) -> Vec<&'a str> {
    args.iter().copied().chain(FAST.iter().copied()).collect()
}

fn sim_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    SIM_FAST
        .iter()
        .copied()
        .chain(extra.iter().copied())
        .collect()
}

#[test]
fn upload_download_clear_a_waypoints_file_at_20_percent_loss() {
    let dir = tempfile::tempdir().unwrap();
    let items = mission(60);
    let file = write_waypoints(dir.path(), "m.waypoints", &items);
    let sim = SimProcess::start(&sim_args(&["--drop", "0.2", "--seed", "5"]));
    let to = sim.endpoint.clone();

    let (code, out, err) = antplan(&with_fast(&["upload", file.to_str().unwrap(), "--to", &to]));
    assert_eq!(code, 0, "stdout: {out}\nstderr: {err}");
    assert!(out.contains("uploaded 60 items"), "{out}");
    assert!(out.contains("verified: 60 items read back match"), "{out}");
    assert!(out.contains("retries:"), "{out}");

    let back = dir.path().join("back.waypoints");
    let (code, _, err) = antplan(&with_fast(&[
        "download",
        "--from",
        &to,
        "-o",
        back.to_str().unwrap(),
    ]));
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&back).unwrap();
    let got = parse_mission_file("back.waypoints", &text).unwrap();
    compare(&items, &got, &CompareRules::exact()).unwrap();

    let (code, out, err) = antplan(&with_fast(&["clear", "--to", &to]));
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("cleared"), "{out}");
    let (code, text, _) = antplan(&with_fast(&["download", "--from", &to]));
    assert_eq!(code, 0);
    assert_eq!(parse_mission_file("x.waypoints", &text).unwrap().len(), 1);

    let log = sim.stop();
    assert!(log.contains("mission stored: 60 items"), "{log}");
    assert!(log.contains("mission cleared"), "{log}");
}

#[test]
fn upload_a_planned_mission_file_as_json() {
    let sim = SimProcess::start(&sim_args(&[]));
    let mission_file = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper-10x10.yaml");
    let (code, out, err) = antplan(&with_fast(&[
        "upload",
        mission_file,
        "--algorithm",
        "astar",
        "--to",
        &sim.endpoint,
        "--json",
    ]));
    assert_eq!(code, 0, "{out}\n{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    assert_eq!(doc["verified"], true);
    assert_eq!(doc["acknowledged"], true);
    // A lossless link: one whole upload, no restart.
    assert_eq!(doc["attempts"], 1);
    assert_eq!(doc["vehicle"]["autopilot"], 3);
    assert!(doc["items"].as_u64().unwrap() >= 4);
    assert!(doc["seconds"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_file_that_flies_too_low_is_refused_before_any_upload() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    // Export a safe mission, then fly it 25 m lower.
    let (code, wpl, err) = antplan(&[
        "export",
        &format!("{root}/missions/paper-10x10.yaml"),
        "--format",
        "wpl",
        "--algorithm",
        "astar",
    ]);
    assert_eq!(code, 0, "{err}");
    let mut items = parse_mission_file("m.waypoints", &wpl).unwrap();
    for item in items.iter_mut().skip(1) {
        if item.command.0 == 16 || item.command.0 == 22 {
            item.alt_m -= 25.0;
        }
    }
    let low = write_waypoints(dir.path(), "low.waypoints", &items);
    let sim = SimProcess::start(&sim_args(&[]));
    let terrain = format!("{root}/terrain/paper-10x10.yaml");
    let (code, out, err) = antplan(&with_fast(&[
        "upload",
        low.to_str().unwrap(),
        "--to",
        &sim.endpoint,
        "--terrain",
        &terrain,
        "--clearance",
        "30",
    ]));
    assert_eq!(code, 1, "{out}\n{err}");
    assert!(err.contains("flies too low"), "{err}");
    assert!(err.contains("nothing was uploaded"), "{err}");
    // The unchanged file passes the same check and uploads.
    let safe = write_waypoints(
        dir.path(),
        "safe.waypoints",
        &parse_mission_file("m.waypoints", &wpl).unwrap(),
    );
    let (code, out, err) = antplan(&with_fast(&[
        "upload",
        safe.to_str().unwrap(),
        "--to",
        &sim.endpoint,
        "--terrain",
        &terrain,
    ]));
    assert_eq!(code, 0, "{out}\n{err}");
    let log = sim.stop();
    assert_eq!(log.matches("mission stored").count(), 1, "{log}");
}

#[test]
fn bad_input_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_waypoints(dir.path(), "m.waypoints", &mission(5));
    let f = file.to_str().unwrap();
    for (args, what) in [
        (vec!["upload", f, "--to", "udp:127.0.0.1"], "no port"),
        (
            vec!["upload", f, "--to", "file:/tmp/flight.tlog"],
            "unknown scheme",
        ),
        (vec!["download", "--from", "udpout:127.0.0.1:0"], "port 0"),
        (
            vec!["clear", "--to", "tcpout:127.0.0.1:5760", "--timeout=-1"],
            "seconds",
        ),
        (
            vec!["sim", "--listen", "udpin:127.0.0.1:0", "--drop", "1.5"],
            "probability",
        ),
        (
            vec![
                "upload",
                "/nonexistent/m.waypoints",
                "--to",
                "udpout:127.0.0.1:9",
            ],
            "cannot read",
        ),
        (
            vec![
                "upload",
                f,
                "--to",
                "udpout:127.0.0.1:9",
                "--signing-key",
                "/nonexistent/key",
            ],
            "signing key file",
        ),
    ] {
        let (code, out, err) = antplan(&args);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert!(err.contains(what), "{args:?}: {err}");
    }
}

#[test]
fn no_vehicle_exits_1_with_a_heartbeat_timeout() {
    let silent = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let to = format!("udpout:{}", silent.local_addr().unwrap());
    let dir = tempfile::tempdir().unwrap();
    let file = write_waypoints(dir.path(), "m.waypoints", &mission(5));
    let (code, _, err) = antplan(&[
        "upload",
        file.to_str().unwrap(),
        "--to",
        &to,
        "--heartbeat-timeout",
        "0.5",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no autopilot heartbeat"), "{err}");
    assert!(err.contains("within 0.5 s"), "{err}");
}

#[test]
fn capacity_and_a_dying_vehicle_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_waypoints(dir.path(), "m.waypoints", &mission(50));
    let f = file.to_str().unwrap();

    let small = SimProcess::start(&sim_args(&["--capacity", "20"]));
    let (code, _, err) = antplan(&with_fast(&["upload", f, "--to", &small.endpoint]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("NO_SPACE"), "{err}");

    let dying = SimProcess::start(&sim_args(&["--freeze-after-items", "10"]));
    let (code, _, err) = antplan(&with_fast(&["upload", f, "--to", &dying.endpoint]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("stopped answering mid-upload"), "{err}");
    assert!(err.contains("after 10 of 50 items"), "{err}");
}

#[test]
fn a_failed_upload_says_what_the_vehicle_now_holds() {
    let dir = tempfile::tempdir().unwrap();
    let mut first = mission(12);
    for item in &mut first[1..] {
        item.alt_m += 10.0;
    }
    let good = write_waypoints(dir.path(), "good.waypoints", &first);
    // A rally point in the mission: ArduCopter (and the sim) refuse it with UNSUPPORTED.
    let mut items = mission(50);
    items[30].command = antplan::mission::Command(5100);
    let bad = write_waypoints(dir.path(), "bad.waypoints", &items);
    for (flags, holds) in [
        // ArduPilot's way: truncated to 50, overwritten up to the refused item.
        (
            &[][..],
            "the vehicle now holds only the first 30 of the 50 uploaded items",
        ),
        (
            &["--keep-mission-on-failure"][..],
            "the vehicle now holds 12 items, none beyond home the uploaded ones",
        ),
    ] {
        let sim = SimProcess::start(&sim_args(flags));
        let (code, out, err) = antplan(&with_fast(&[
            "upload",
            good.to_str().unwrap(),
            "--to",
            &sim.endpoint,
        ]));
        assert_eq!(code, 0, "{out}\n{err}");
        let (code, _, err) = antplan(&with_fast(&[
            "upload",
            bad.to_str().unwrap(),
            "--to",
            &sim.endpoint,
        ]));
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains("UNSUPPORTED") && err.contains("NAV_RALLY_POINT"),
            "{err}"
        );
        assert!(err.contains(holds), "{flags:?}: {err}");
    }
}

#[test]
fn signing_keys_must_match_and_are_never_printed() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_waypoints(dir.path(), "m.waypoints", &mission(12));
    let f = file.to_str().unwrap();
    let key = dir.path().join("key");
    std::fs::write(&key, "swordfish over the mountains\n").unwrap();
    let wrong = dir.path().join("wrong");
    std::fs::write(&wrong, [7u8; 32]).unwrap();
    let sim = SimProcess::start(&sim_args(&["--signing-key", key.to_str().unwrap()]));

    let (code, out, err) = antplan(&with_fast(&[
        "upload",
        f,
        "--to",
        &sim.endpoint,
        "--signing-key",
        key.to_str().unwrap(),
    ]));
    assert_eq!(code, 0, "{out}\n{err}");

    let (code, out, err) = antplan(&[
        "upload",
        f,
        "--to",
        &sim.endpoint,
        "--signing-key",
        wrong.to_str().unwrap(),
        "--heartbeat-timeout",
        "1.5",
    ]);
    assert_eq!(code, 1, "{out}\n{err}");
    assert!(err.contains("--signing-key"), "{err}");
    assert!(err.contains("wrong key"), "{err}");
    assert!(!err.contains("swordfish") && !out.contains("swordfish"));
}
