//! `antplan check` and `antplan export` with `--autopilot px4`: what a PX4 would refuse, said
//! before any link exists, by the rules `upload` applies with the parameters it reads from a PX4
//! (PX4's defaults here, or those of `--param`).

use std::path::Path;

use crate::common::{antplan, export_paper_30x30, stderr};

fn check(file: &Path, extra: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec![
        "check",
        file.to_str().unwrap(),
        "--terrain",
        "terrain/paper-30x30.yaml",
    ];
    args.extend_from_slice(extra);
    let out = antplan(&args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr(&out),
    )
}

#[test]
fn our_two_metre_radius_fails_on_px4_defaults_and_passes_at_nav_mc_alt_rad_4() {
    let dir = tempfile::tempdir().unwrap();
    let file = export_paper_30x30(dir.path(), "p", "", "waypoints");
    // Without --autopilot nothing is said of PX4.
    let (code, out, _) = check(&file, &[]);
    assert_eq!(code, Some(0));
    assert!(!out.contains("PX4"), "{out}");

    let (code, out, err) = check(&file, &["--autopilot", "px4"]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(
        out.contains("PX4 with its default parameters would refuse it: ")
            && out.contains("acceptance radius of 2 m")
            && out.contains("NAV_MC_ALT_RAD 0.8 m"),
        "{out}"
    );
    assert!(err.contains("would refuse it"), "{err}");
    // The rule's boundary through the flag: 7.99 m is refused, 8 m flies.
    let (code, out, _) = check(
        &file,
        &["--autopilot", "px4", "--param", "NAV_MC_ALT_RAD=7.99"],
    );
    assert_eq!(code, Some(1), "{out}");
    let (code, out, err) = check(
        &file,
        &["--autopilot", "px4", "--param", "NAV_MC_ALT_RAD=8"],
    );
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(
        out.contains("PX4 with its defaults but NAV_MC_ALT_RAD=8 would fly it as planned"),
        "{out}"
    );
    // In JSON: the line and each refusal.
    let (code, out, _) = check(&file, &["--autopilot", "px4", "--json"]);
    assert_eq!(code, Some(1));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["passed"], false);
    assert_eq!(
        v["autopilot_refusals"].as_array().map(Vec::len),
        Some(1),
        "{v}"
    );
}

#[test]
fn terrain_frames_and_unsupported_commands_are_named_with_their_seqs() {
    let dir = tempfile::tempdir().unwrap();
    let extra = "altitude: {mode: terrain}\nacceptance_radius_m: 0\n";
    let file = export_paper_30x30(dir.path(), "t", extra, "waypoints");
    // A foreign tool's LOITER_TURNS after home (QGC WPL 110: seq, current, frame, command), the
    // items after it renumbered.
    let text = std::fs::read_to_string(&file).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for (seq, line) in lines.iter_mut().enumerate().skip(2) {
        let rest = line.split_once('\t').unwrap().1.to_string();
        *line = format!("{seq}\t{rest}");
    }
    let n = 1;
    let home: Vec<&str> = lines[1].split('\t').collect();
    let (lat, lon) = (home[8], home[9]);
    let loiter = format!("{n}\t0\t3\t18\t2\t0\t10\t0\t{lat}\t{lon}\t40\t1");
    lines.insert(2, loiter);
    std::fs::write(&file, lines.join("\n") + "\n").unwrap();
    let (code, out, err) = check(&file, &["--autopilot", "px4"]);
    assert_eq!(code, Some(1), "{out}{err}");
    let items = lines.len() - 1;
    assert!(
        out.contains(&format!(
            "PX4 with its default parameters would refuse it: {} item(s) PX4 refuses: seq {n}: \
             NAV_LOITER_TURNS (18): PX4 answers UNSUPPORTED; seq 2, 3, 4, 5, 6, 7, 8, 9, ... ({} \
             items): frame 10 (terrain-relative)",
            items - 1,
            items - 2
        )),
        "{out}"
    );
}

#[test]
fn export_for_px4_writes_nothing_it_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    let out_file = dir.path().join("f.plan");
    let export = |nav_acc_rad: &str| {
        let out = antplan(&[
            "export",
            "missions/fenced-30x30.yaml",
            "--autopilot",
            "px4",
            "--param",
            "NAV_MC_ALT_RAD=8",
            "--param",
            &format!("NAV_ACC_RAD={nav_acc_rad}"),
            "-o",
            out_file.to_str().unwrap(),
        ]);
        (out.status.code(), stderr(&out))
    };
    // PX4's default NAV_ACC_RAD 10 m: it keeps 20 m inside the fence, the mission 3 m.
    let (code, err) = export("10");
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(
            "closer to the fence than PX4 keeps a multicopter (20 m = 2 × NAV_ACC_RAD 10 m)"
        ) && err.ends_with("nothing was written\n"),
        "{err}"
    );
    assert!(!out_file.exists());
    // Home is 2.99 m inside: a margin of 3 m (NAV_ACC_RAD 1.5) is refused, 2.98 m is not.
    let (code, err) = export("1.5");
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("home (seq 0) comes within 2.99 m"), "{err}");
    assert!(!out_file.exists());
    let (code, err) = export("1.49");
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("would fly it as planned"), "{err}");
    assert!(out_file.exists());
    // A .plan for PX4 says so (MAV_AUTOPILOT_PX4), so that QGroundControl opens it for PX4.
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
    assert_eq!(plan["mission"]["firmwareType"], 12, "{plan}");
}

#[test]
fn bad_params_exit_2_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = export_paper_30x30(dir.path(), "p", "", "waypoints");
    for (args, says) in [
        (vec!["--param", "NAV_MC_ALT_RAD=8"], "--autopilot"),
        (
            vec!["--autopilot", "px4", "--param", "NAV_RADIUS=4"],
            "known: MPC_XY_CRUISE",
        ),
        (
            vec!["--autopilot", "px4", "--param", "NAV_MC_ALT_RAD"],
            "NAME=VALUE",
        ),
        (
            vec!["--autopilot", "px4", "--param", "NAV_MC_ALT_RAD=x"],
            "not a number",
        ),
        (
            vec!["--autopilot", "px4", "--param", "NAV_MC_ALT_RAD=-1"],
            "0 < VALUE",
        ),
        (vec!["--autopilot", "ardupilot"], "px4"),
    ] {
        let (code, out, err) = check(&file, &args);
        assert_eq!(code, Some(2), "{args:?}: {out}{err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
