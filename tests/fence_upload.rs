//! `antplan upload` of a mission with a geofence and rally points, against `antplan sim` on
//! 127.0.0.1 with loss: the mission, the fence and the rally points each go up and verify by
//! readback; `fence: {enable: true}` sets FENCE_ALT_MAX (the ceiling above home), FENCE_TYPE and
//! FENCE_ENABLE, each confirmed; without it no parameter changes; a `.plan`'s geoFence and
//! rallyPoints go up with its mission.

use crate::link_support;

use link_support::{antplan, SimProcess, FAST, SIM_FAST};

fn cli(args: &[&str]) -> (i32, String, String) {
    let all: Vec<&str> = args.iter().copied().chain(FAST.iter().copied()).collect();
    antplan(&all)
}

fn lossy_sim(seed: &str) -> SimProcess {
    let args: Vec<&str> = SIM_FAST
        .iter()
        .copied()
        .chain(["--drop", "0.2", "--seed", seed])
        .collect();
    SimProcess::start(&args)
}

/// The bundled fenced mission with its terrain path made absolute, and `edit` applied to its text.
fn fenced_mission(dir: &std::path::Path, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/missions/fenced-30x30.yaml"))
        .unwrap()
        .replace(
            "terrain: ../terrain/paper-30x30.yaml",
            &format!("terrain: {root}/terrain/paper-30x30.yaml"),
        );
    let path = dir.join("fenced.yaml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn json(out: &str) -> serde_json::Value {
    serde_json::from_str(out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// The vehicle's FENCE_ENABLE, as `antplan download --list fence` cannot tell: read with the
/// library.
async fn fence_params(to: &str) -> (f32, f32, f32) {
    use antplan::link::ops;
    let endpoint: antplan::link::Endpoint = to.parse().unwrap();
    let (mut link, vehicle) = link_support::connect_to(&endpoint, None)
        .await
        .expect("vehicle");
    let got = ops::read_params(
        &mut link,
        &vehicle,
        &["FENCE_ENABLE", "FENCE_TYPE", "FENCE_ALT_MAX"],
        link_support::fast_transfer(),
    )
    .await
    .expect("parameters read");
    (got[0].value, got[1].value, got[2].value)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mission_fence_and_rally_go_up_verified_and_params_stay_unless_asked() {
    let dir = tempfile::tempdir().unwrap();
    let sim = lossy_sim("21");
    let to = sim.endpoint.clone();

    let plain = fenced_mission(dir.path(), |t| t);
    let (code, out, err) = cli(&["upload", plain.to_str().unwrap(), "--to", &to, "--json"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let j = json(&out);
    assert_eq!(j["verified"], true, "{out}");
    // Return point + 6 inclusion + 4 school + 3 heliport vertices + 1 circle.
    assert_eq!(j["fence_items"], 15, "{out}");
    assert_eq!(j["rally_points"], 2, "{out}");
    assert!(
        j.get("params_set").is_none(),
        "enable: false sets nothing: {out}"
    );
    let before = fence_params(&to).await;
    assert_eq!(before.0, 0.0, "FENCE_ENABLE untouched");

    for (list, count) in [("fence", "15 fence items"), ("rally", "2 rally items")] {
        let (code, out, err) = cli(&["download", "--from", &to, "--list", list]);
        assert_eq!(code, 0, "{out}\n{err}");
        assert!(
            format!("{out}{err}").contains(count),
            "{list}: {out}\n{err}"
        );
    }

    // enable: true with a ceiling: the altitude fence is the ceiling above home.
    let enabled = fenced_mission(dir.path(), |t| {
        t.replace("enable: false", "enable: true")
            .replace("clearance_m: 30", "clearance_m: 30\nmax_altitude_m: 1400")
    });
    let (code, out, err) = cli(&["upload", enabled.to_str().unwrap(), "--to", &to]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("fence: 15 items uploaded and verified"),
        "{out}"
    );
    assert!(
        out.contains("rally: 2 items uploaded and verified"),
        "{out}"
    );
    let line = out
        .lines()
        .find(|l| l.starts_with("fence enabled:"))
        .unwrap_or_else(|| panic!("no parameter line: {out}"));
    assert!(line.contains("FENCE_ENABLE=1"), "{line}");
    // FENCE_TYPE: polygon (4) + altitude maximum (1).
    assert!(line.contains("FENCE_TYPE=5"), "{line}");
    let (enable, kind, alt_max) = fence_params(&to).await;
    assert_eq!((enable, kind), (1.0, 5.0));
    // The start cell's elevation is home (seq 0 of the CSV export): the parameter plus it is the
    // ceiling.
    let (code, csv, err) = antplan(&["export", enabled.to_str().unwrap(), "--format", "csv"]);
    assert_eq!(code, 0, "{err}");
    let home_m: f32 = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(5)
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (alt_max + home_m - 1400.0).abs() < 0.01,
        "FENCE_ALT_MAX {alt_max}, home {home_m}"
    );
    sim.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plan_files_geofence_and_rally_points_go_up_with_its_mission() {
    let dir = tempfile::tempdir().unwrap();
    let mission = fenced_mission(dir.path(), |t| t);
    let plan = dir.path().join("fenced.plan");
    let (code, out, err) = antplan(&[
        "export",
        mission.to_str().unwrap(),
        "--format",
        "plan",
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let sim = lossy_sim("22");
    let (code, out, err) = cli(&["upload", plan.to_str().unwrap(), "--to", &sim.endpoint]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("fence: 15 items uploaded and verified"),
        "{out}"
    );
    assert!(
        out.contains("rally: 2 items uploaded and verified"),
        "{out}"
    );
    assert!(
        !out.contains("fence enabled"),
        "a .plan never changes parameters: {out}"
    );
    sim.stop();
}
