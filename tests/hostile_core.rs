//! The real binary against the third round of hostile input (issue 21) in the core and the CLI:
//! a fence longer than MAVLink can count (export writes nothing, upload sends nothing), control
//! and text-reordering characters in a mission's name (escaped in every summary), and malformed
//! or unresolvable endpoints (exit 2, the input quoted).

use crate::link_support;

use std::path::{Path, PathBuf};

use link_support::{antplan, SimProcess, FAST, SIM_FAST};

fn root() -> &'static str {
    env!("CARGO_MANIFEST_DIR")
}

/// The bundled fenced mission with its terrain path made absolute and `edit` applied to its text.
fn fenced_mission(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(format!("{}/missions/fenced-30x30.yaml", root()))
        .unwrap()
        .replace(
            "terrain: ../terrain/paper-30x30.yaml",
            &format!("terrain: {}/terrain/paper-30x30.yaml", root()),
        );
    let path = dir.join("m.yaml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// `copies` no-fly zones (also fence exclusions) of 255 vertices each, on the bundled `school`
/// zone: 255 × copies fence items more than the bundled fence's.
fn many_zones(copies: usize) -> String {
    let (lat0, lon0) = (47.396078_f64, 8.548111_f64);
    let ring: Vec<String> = (0..255)
        .map(|k| {
            let a = k as f64 / 255.0 * std::f64::consts::TAU;
            format!(
                "{{lat_deg: {:.8}, lon_deg: {:.8}}}",
                lat0 + 0.0001 * a.sin(),
                lon0 + 0.00015 * a.cos()
            )
        })
        .collect();
    let ring = ring.join(", ");
    (0..copies)
        .map(|i| format!("  - name: z{i}\n    polygon: [{ring}]\n"))
        .collect()
}

/// The fenced mission with `copies` more 255-vertex exclusion zones.
fn big_fence(dir: &Path, copies: usize) -> PathBuf {
    fenced_mission(dir, |t| {
        t.replacen("no_fly:\n", &format!("no_fly:\n{}", many_zones(copies)), 1)
    })
}

#[test]
fn a_fence_of_more_than_65535_items_is_refused_before_any_file_is_written() {
    let dir = tempfile::tempdir().unwrap();
    // The bundled fence has 6 + 4 + 3 inclusion and exclusion vertices, a circle and a return
    // point: 15 items. 256 more zones make 65 295 items: allowed; 257 make 65 550: not.
    let export_to = |mission: &Path, out: &Path| {
        antplan(&[
            "export",
            mission.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--algorithm",
            "astar",
        ])
    };
    let ok = big_fence(dir.path(), 256);
    let (code, _, err) = export_to(&ok, &dir.path().join("ok.waypoints"));
    assert_eq!(code, 0, "{err}");
    let fence_file = std::fs::read_to_string(dir.path().join("ok.fence.txt")).unwrap();
    assert_eq!(fence_file.lines().count(), 1 + 65_295, "header + items");
    assert!(fence_file.lines().last().unwrap().starts_with("65294\t"));

    let big = big_fence(dir.path(), 257);
    let out = dir.path().join("big.waypoints");
    let (code, _, err) = export_to(&big, &out);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(
            "the fence would have 65550 items, more than the 65535 a MAVLink list can hold"
        ),
        "{err}"
    );
    assert!(!out.exists() && !dir.path().join("big.fence.txt").exists());
    // Nor to standard output, as a .plan.
    let (code, stdout, err) = antplan(&["export", big.to_str().unwrap(), "--format", "plan"]);
    assert_eq!(code, 2, "{err}");
    assert!(stdout.is_empty(), "{stdout}");
}

#[test]
fn upload_of_a_mission_whose_fence_cannot_follow_sends_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let sim = SimProcess::start(SIM_FAST);
    let to = sim.endpoint.clone();
    let with_fast = |args: &[&str]| -> Vec<String> {
        args.iter()
            .chain(FAST)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    // A mission the vehicle holds first.
    let first = format!("{}/missions/paper-10x10.yaml", root());
    let args = with_fast(&["upload", &first, "--to", &to]);
    let (code, out, err) = antplan(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 0, "{out}\n{err}");
    // Then one whose fence is too long: refused before the link opens.
    let big = big_fence(dir.path(), 257);
    let args = with_fast(&[
        "upload",
        big.to_str().unwrap(),
        "--to",
        &to,
        "--algorithm",
        "astar",
    ]);
    let (code, out, err) = antplan(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 2, "{out}\n{err}");
    assert!(err.contains("the fence would have 65550 items"), "{err}");
    assert!(!err.contains("vehicle:"), "the link was opened: {err}");
    let log = sim.stop();
    assert_eq!(log.matches("mission stored").count(), 1, "{log}");
    assert!(!log.contains("fence stored"), "{log}");
}

/// Each character a hostile mission name may carry, and how it must appear once escaped.
const HOSTILE: [(&str, &str); 4] = [
    ("\u{1b}[2J", "\\u{1b}[2J"),
    ("\u{7}", "\\u{7}"),
    ("\u{0}", "\\u{0}"),
    ("\u{202e}", "\\u{202e}"),
];

fn named_mission(dir: &Path, raw: &str) -> PathBuf {
    let text = std::fs::read_to_string(format!("{}/missions/paper-10x10.yaml", root()))
        .unwrap()
        .replace(
            "terrain: ../terrain/",
            &format!("terrain: {}/terrain/", root()),
        );
    let name = format!("name: \"evil{}name\"\n", yaml_escape(raw));
    let text = match text.find("\nname:") {
        Some(_) => text
            .lines()
            .map(|l| {
                if l.starts_with("name:") {
                    name.trim_end().to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n"),
        None => format!("{name}{text}"),
    };
    let path = dir.join("named.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

/// A YAML double-quoted escape of `raw`.
fn yaml_escape(raw: &str) -> String {
    raw.chars()
        .map(|c| format!("\\U{:08x}", c as u32))
        .collect()
}

fn assert_escaped(text: &str, raw: &str, escaped: &str) {
    assert!(
        text.contains(&format!("evil{escaped}name")),
        "no escaped name in: {text:?}"
    );
    assert!(!text.contains(raw), "raw {raw:?} printed: {text:?}");
}

#[test]
fn a_hostile_mission_name_is_escaped_in_every_summary() {
    let dir = tempfile::tempdir().unwrap();
    for (raw, escaped) in HOSTILE {
        let m = named_mission(dir.path(), raw);
        let m = m.to_str().unwrap();
        let (code, stdout, err) = antplan(&["plan", m, "--algorithm", "astar"]);
        assert_eq!(code, 0, "{err}");
        assert_escaped(&stdout, raw, escaped);
        let (code, _, err) = antplan(&["export", m, "--format", "wpl", "--algorithm", "astar"]);
        assert_eq!(code, 0, "{err}");
        assert_escaped(&err, raw, escaped);
        let (code, stdout, err) = antplan(&["bench", m, "--runs", "1", "--algorithms", "astar"]);
        assert_eq!(code, 0, "{err}");
        assert_escaped(&stdout, raw, escaped);
        // --json keeps the name as it is: JSON escapes it itself.
        let (code, stdout, err) = antplan(&["plan", m, "--algorithm", "astar", "--json"]);
        assert_eq!(code, 0, "{err}");
        let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert_eq!(j["mission"], format!("evil{raw}name"), "{stdout}");
    }
}

#[test]
fn a_hostile_mission_name_is_escaped_in_the_upload_summary() {
    let dir = tempfile::tempdir().unwrap();
    let sim = SimProcess::start(SIM_FAST);
    let (raw, escaped) = HOSTILE[3];
    let m = named_mission(dir.path(), raw);
    let mut args = vec!["upload", m.to_str().unwrap(), "--to", &sim.endpoint];
    args.extend_from_slice(FAST);
    let (code, out, err) = antplan(&args);
    assert_eq!(code, 0, "{out}\n{err}");
    assert_escaped(&err, raw, escaped);
    drop(sim);
}

#[test]
fn malformed_and_unresolvable_endpoints_exit_2_quoting_the_input() {
    let m = format!("{}/missions/paper-10x10.yaml", root());
    for (endpoint, why) in [
        ("udpout:[::1", "never closes"),
        ("udpout::14550", "empty host"),
        ("udpout:[]:14550", "empty host"),
        ("udpout:127.0.0.1:0", "port 0"),
        ("udpout:127.0.0.1:65536", "not a number from 1 to 65535"),
        ("udpout:127.0.0.1:fourteen", "not a number from 1 to 65535"),
        ("file:/tmp/flight.tlog", "unknown scheme"),
        ("serial:/dev/ttyACM0:57601", "not a standard rate"),
        ("udpout:no-such-host.invalid:14550", "does not resolve"),
    ] {
        for cmd in ["upload", "download", "clear"] {
            let mut args = vec![cmd];
            if cmd == "upload" {
                args.push(&m);
            }
            args.extend([if cmd == "download" { "--from" } else { "--to" }, endpoint]);
            args.extend_from_slice(FAST);
            let (code, out, err) = antplan(&args);
            assert_eq!(code, 2, "{cmd} {endpoint}: {out}\n{err}");
            assert!(err.contains(why), "{cmd} {endpoint}: {err}");
            assert!(
                err.contains(&format!("`{endpoint}`")),
                "{cmd} {endpoint}: {err}"
            );
        }
    }
}
