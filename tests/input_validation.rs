//! The real binary against hostile and mistaken input: unbounded planner work, files that are not
//! regular or too large, `null` and out-of-range mission items, no-fly zones that miss the terrain
//! or cross themselves, physical values out of range, escape sequences in quoted input, and a demo
//! run from another folder. Each case gets a clear error (exit 2) or a safe refusal.

use std::path::Path;
use std::process::Output;

use crate::common::{antplan, antplan_in, root, stderr};

/// Exit 2 with every needle in stderr, no raw escape character, and no part of the message twice.
fn refused(out: &Output, needles: &[&str]) -> String {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for n in needles {
        assert!(err.contains(n), "missing `{n}` in: {err}");
    }
    assert!(
        !err.contains('\u{1b}'),
        "a raw ESC reached the terminal: {err:?}"
    );
    let parts: Vec<&str> = err.trim().split(": ").filter(|p| p.len() > 12).collect();
    for (i, p) in parts.iter().enumerate() {
        assert!(!parts[i + 1..].contains(p), "`{p}` printed twice: {err}");
    }
    err
}

/// A temporary folder with a 3×3 terrain `t.yaml` (heights `h.csv`) and a mission `m.yaml`.
struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    fn new(heights: &str, terrain_extra: &str, mission_extra: &str) -> Case {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("h.csv"), heights).unwrap();
        std::fs::write(
            dir.path().join("t.yaml"),
            format!("heights_csv: h.csv\n{terrain_extra}"),
        )
        .unwrap();
        std::fs::write(
            dir.path().join("m.yaml"),
            format!("terrain: t.yaml\nstart: {{row: 0, col: 0}}\ngoal: {{row: 2, col: 2}}\n{mission_extra}"),
        )
        .unwrap();
        Case { dir }
    }

    fn placed(mission_extra: &str) -> Case {
        Case::new(
            "1,2,3\n4,5,6\n7,8,9\n",
            "origin: {lat_deg: 47.0, lon_deg: 8.0}\ncell_size_m: 10.0\n",
            mission_extra,
        )
    }

    fn path(&self, name: &str) -> String {
        self.dir.path().join(name).display().to_string()
    }

    fn plan(&self) -> Output {
        antplan(&["plan", &self.path("m.yaml")])
    }
}

#[test]
fn planner_work_is_bounded() {
    // Aborted with "memory allocation of 40000000000 bytes failed" before.
    let c = Case::placed("planner: {iterations: 1000000000}\n");
    refused(
        &c.plan(),
        &["m.yaml", "planner.iterations", "more than 10000"],
    );
    // Ran without end before.
    let c = Case::placed("planner: {ants: 1000000000}\n");
    refused(&c.plan(), &["m.yaml", "planner.ants", "more than 10000"]);
    let c = Case::placed("planner: {ants: 5000, iterations: 5000}\n");
    refused(&c.plan(), &["planner.ants", "ant walks"]);
    // Within each bound, but far too much work for a 1000 × 1000 grid.
    let row = vec!["0"; 1000].join(",");
    let heights = vec![row; 1000].join("\n");
    let c = Case::new(&heights, "", "planner: {ants: 1000, iterations: 1000}\n");
    refused(&c.plan(), &["planner.ants", "ants × iterations × cells"]);
}

#[cfg(unix)]
fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates a file system node.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

#[cfg(unix)]
#[test]
fn only_regular_files_are_read() {
    // /dev/zero grew to 2.5 GB before.
    let c = Case::placed("");
    std::fs::write(
        c.dir.path().join("m.yaml"),
        "terrain: /dev/zero\nstart: {row: 0, col: 0}\ngoal: {row: 2, col: 2}\n",
    )
    .unwrap();
    refused(
        &c.plan(),
        &["/dev/zero: is a character device, not a regular file"],
    );
    // A FIFO blocked forever before: as the terrain, as a file a terrain YAML names, as the
    // mission and as a WPL to check.
    let c = Case::placed("");
    mkfifo(&c.dir.path().join("fifo.csv"));
    std::fs::write(
        c.dir.path().join("m.yaml"),
        "terrain: fifo.csv\nstart: {row: 0, col: 0}\ngoal: {row: 2, col: 2}\n",
    )
    .unwrap();
    refused(
        &c.plan(),
        &["fifo.csv: is a FIFO (named pipe), not a regular file"],
    );
    std::fs::write(c.dir.path().join("t.yaml"), "heights_csv: fifo.csv\n").unwrap();
    std::fs::write(
        c.dir.path().join("m.yaml"),
        "terrain: t.yaml\nstart: {row: 0, col: 0}\ngoal: {row: 2, col: 2}\n",
    )
    .unwrap();
    refused(
        &c.plan(),
        &["cannot read `fifo.csv` (named by", "is a FIFO"],
    );
    mkfifo(&c.dir.path().join("fifo.yaml"));
    refused(
        &antplan(&["plan", &c.path("fifo.yaml")]),
        &["fifo.yaml: is a FIFO"],
    );
    mkfifo(&c.dir.path().join("fifo.waypoints"));
    refused(
        &antplan(&[
            "check",
            &c.path("fifo.waypoints"),
            "--terrain",
            &c.path("t.yaml"),
        ]),
        &["fifo.waypoints: is a FIFO"],
    );
}

#[test]
fn mission_files_have_a_size_limit() {
    let c = Case::placed("");
    let mut big =
        String::from("terrain: t.yaml\nstart: {row: 0, col: 0}\ngoal: {row: 2, col: 2}\n");
    big.push_str(
        &"# padding padding padding padding padding padding padding padding\n".repeat(140_000),
    );
    std::fs::write(c.dir.path().join("m.yaml"), big).unwrap();
    refused(
        &c.plan(),
        &["m.yaml: larger than the 8388608-byte limit for a mission file"],
    );
}

/// A WPL (home, takeoff, `line`, waypoint) over paper-30x30.
fn wpl_with(line: &str) -> String {
    format!(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39769700\t8.54566020\t418.9\t1\n\
         1\t0\t0\t22\t0\t0\t0\t0\t47.39769700\t8.54566020\t454.02\t1\n{line}\n\
         3\t0\t0\t16\t0\t2\t0\t0\t47.39733720\t8.54619010\t477.22\t1\n"
    )
}

#[test]
fn check_refuses_what_upload_refuses() {
    // check passed these (exit 0) while upload refused them (exit 2).
    let dir = tempfile::tempdir().unwrap();
    let terrain = root().join("terrain/paper-30x30.yaml");
    for (line, says) in [
        (
            "2\t0\t2\t178\t1\t8\t-1\t0\tnan\t0\t0\t1",
            "line 4: latitude NaN is not within ±90°",
        ),
        (
            "2\t0\t2\t178\t1\t8\t-1\t0\t0\t400\t0\t1",
            "line 4: longitude 400 is not within ±180°",
        ),
        (
            "2\t0\t99\t178\t1\t8\t-1\t0\t0\t0\t0\t1",
            "line 4: frame 99 is not a MAV_FRAME",
        ),
    ] {
        let p = dir.path().join("m.waypoints");
        std::fs::write(&p, wpl_with(line)).unwrap();
        let p = p.display().to_string();
        refused(
            &antplan(&[
                "check",
                &p,
                "--terrain",
                terrain.to_str().unwrap(),
                "--clearance",
                "1",
            ]),
            &[says],
        );
        refused(
            &antplan(&[
                "upload",
                &p,
                "--to",
                "udpout:127.0.0.1:9",
                "--terrain",
                terrain.to_str().unwrap(),
            ]),
            &[says],
        );
    }
}

#[test]
fn a_plan_item_without_a_position_is_refused_by_its_json_path() {
    // Uploaded and verified as 0°, 0° before; a null altitude as 0 m AMSL.
    let dir = tempfile::tempdir().unwrap();
    let terrain = root().join("terrain/paper-30x30.yaml");
    let plan = |params: &str| {
        format!(
            r#"{{"fileType": "Plan", "mission": {{"plannedHomePosition": [47.397697, 8.5456602, 418.9], "items": [
            {{"type": "SimpleItem", "command": 22, "frame": 3, "params": [0, 0, 0, null, 47.397697, 8.5456602, 30]}},
            {{"type": "SimpleItem", "command": 16, "frame": 3, "params": {params}}}]}}}}"#
        )
    };
    for (params, says) in [
        ("[0, 0, 0, null, null, null, 40]", "mission.items[1].params[4]: latitude (param 5) is null, but NAV_WAYPOINT needs a position"),
        ("[0, 0, 0, null, 47.3973372, 8.5461901, null]", "mission.items[1].params[6]: altitude (param 7) is null"),
        ("[null, 0, 0, 0, 47.3973372, 8.5461901, 40]", "mission.items[1].params[0]: param 1 is null (NaN), which has no meaning for NAV_WAYPOINT"),
    ] {
        let p = dir.path().join("m.plan");
        std::fs::write(&p, plan(params)).unwrap();
        refused(
            &antplan(&["check", p.to_str().unwrap(), "--terrain", terrain.to_str().unwrap()]),
            &[says],
        );
    }
    // Yaw null (NaN: keep the heading mode) is what QGroundControl writes, and is read.
    let p = dir.path().join("ok.plan");
    std::fs::write(&p, plan("[0, 0, 0, null, 47.3973372, 8.5461901, 80]")).unwrap();
    let out = antplan(&[
        "check",
        p.to_str().unwrap(),
        "--terrain",
        terrain.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.code() == Some(0) || out.status.code() == Some(1),
        "{}",
        stderr(&out)
    );
}

#[test]
fn no_fly_zones_must_touch_the_terrain_and_be_simple() {
    // The README's example once missed paper-30x30 entirely and was silently ignored.
    let m = root().join("missions/paper-30x30.yaml");
    let base = std::fs::read_to_string(&m).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let terrain = root().join("terrain/paper-30x30.yaml");
    let with = |zone: &str| {
        let p = dir.path().join("m.yaml");
        let text = base.replace(
            "terrain: ../terrain/paper-30x30.yaml",
            &format!("terrain: {}", terrain.display()),
        );
        std::fs::write(
            &p,
            format!("{text}no_fly:\n  - name: school\n    polygon: {zone}\n"),
        )
        .unwrap();
        antplan(&["plan", p.to_str().unwrap()])
    };
    refused(
        &with("[{lat_deg: 47.39, lon_deg: 8.54}, {lat_deg: 47.39, lon_deg: 8.55}, {lat_deg: 47.38, lon_deg: 8.55}]"),
        &["no-fly zone `school`", "does not touch the 30×30 grid"],
    );
    refused(
        &with("[{lat_deg: 47.3970, lon_deg: 8.5460}, {lat_deg: 47.3970, lon_deg: 8.5480}, {lat_deg: 47.3960, lon_deg: 8.5460}, {lat_deg: 47.3960, lon_deg: 8.5480}]"),
        &["no-fly zone `school`", "must not intersect itself"],
    );
    refused(
        &with("[{lat_deg: 47.3970, lon_deg: 8.5460}, {lat_deg: 47.3970, lon_deg: 8.5470}, {lat_deg: 47.3970, lon_deg: 8.5480}]"),
        &["no-fly zone `school`", "zero area"],
    );
    // Partly outside the grid (north of it) is fine.
    let out = with("[{lat_deg: 47.3990, lon_deg: 8.5470}, {lat_deg: 47.3990, lon_deg: 8.5480}, {lat_deg: 47.3970, lon_deg: 8.5475}]");
    assert!(out.status.success(), "{}", stderr(&out));
    // The README's example now lies on the terrain.
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let line = readme
        .lines()
        .find(|l| l.trim_start().starts_with("polygon: [{lat_deg: 47.39"))
        .expect("the README's no_fly example");
    let zone = line.trim_start().trim_start_matches("polygon: ");
    let out = with(zone);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn physical_values_are_range_checked_where_they_are_read() {
    // Each loaded and then failed with "internal error ... (inf)", printed twice.
    let c = Case::new("1,2,3\n4,1e308,6\n7,8,9\n", "", "");
    refused(
        &c.plan(),
        &["h.csv line 2, column 2: `1e308` is outside the Earth's elevations"],
    );
    let c = Case::new("1,2,3\n4,-1e300,6\n7,8,9\n", "", "");
    refused(
        &c.plan(),
        &["h.csv line 2, column 2", "outside the Earth's elevations"],
    );
    let c = Case::placed("clearance_m: 1e9\n");
    refused(
        &c.plan(),
        &["m.yaml: clearance_m: 1000000000 m is not within 0 < clearance_m ≤ 1000 m"],
    );
    let c = Case::placed("max_altitude_m: 1e308\n");
    refused(&c.plan(), &["m.yaml: max_altitude_m"]);
    let c = Case::new(
        "1,2,3\n4,5,6\n7,8,9\n",
        "cell_size_m: 10\nutm: {zone: 11, hemisphere: north, nw_easting_m: 376313.655, nw_northing_m: 1e15}\n",
        "",
    );
    refused(
        &c.plan(),
        &[
            "t.yaml",
            "utm.nw_northing_m 1000000000000000 m is not a UTM northing",
        ],
    );
    // An .asc header placing the grid off its UTM zone.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("a.asc"),
        "ncols 3\nnrows 3\nxllcorner 500000\nyllcorner 1e15\ncellsize 10\n1 2 3\n4 5 6\n7 8 9\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("t.yaml"),
        "source: {path: a.asc, crs: {utm_zone: 10, hemisphere: north}}\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("m.yaml"),
        "terrain: t.yaml\nstart: {row: 0, col: 0}\ngoal: {row: 2, col: 2}\n",
    )
    .unwrap();
    refused(
        &antplan(&["plan", dir.path().join("m.yaml").to_str().unwrap()]),
        &["a.asc: the north edge's UTM northing"],
    );
}

#[test]
fn quoted_input_is_escaped() {
    // An ESC sequence in a WPL line reached the terminal as it was.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.waypoints");
    std::fs::write(
        &p,
        wpl_with("2\t0\t2\t178\t1\t8\t-1\t0\t\u{1b}[2J\u{1b}]0;owned\u{7}\t0\t0\t1"),
    )
    .unwrap();
    let terrain = root().join("terrain/paper-30x30.yaml");
    refused(
        &antplan(&[
            "check",
            p.to_str().unwrap(),
            "--terrain",
            terrain.to_str().unwrap(),
        ]),
        &["line 4: column 9 (LAT): `\\u{1b}[2J\\u{1b}]0;owned\\u{7}` is not a valid number"],
    );
    // YAML's own escape `\e` puts an ESC into the key.
    let c = Case::placed("\"cl\\e[31mearance_m\": 3\n");
    refused(&c.plan(), &["unknown field `cl\\u{1b}[31mearance_m`"]);
    let c = Case::new("1,2,3\n4,\u{1b}[5m,6\n7,8,9\n", "", "");
    refused(&c.plan(), &["`\\u{1b}[5m` is not a number"]);
}

#[test]
fn the_demo_runs_from_any_folder() {
    let dir = tempfile::tempdir().unwrap();
    // A relative --mission is the user's, from the current folder: never a file beside the sources.
    refused(
        &antplan_in(
            dir.path(),
            &["demo", "--mission", "missions/paper-30x30.yaml"],
        ),
        &["missions/paper-30x30.yaml: cannot read"],
    );
    let out = antplan_in(dir.path(), &["demo", "--speedup", "50", "--timeout", "90"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", stderr(&out));
    assert!(
        stdout.contains("1. submit the built-in missions/paper-30x30.yaml"),
        "{stdout}"
    );
    assert!(stdout.contains("mission complete"), "{stdout}");
}
