//! Serial endpoints through the real binary, without hardware: `antplan sim` on one
//! pseudo-terminal, `antplan upload | download` on another, a relay between them throttled to a
//! 57 600 baud radio (5 760 B/s each way) with latency; the errors a field user meets (no such
//! port, a port another program holds, something that is no serial port, a bad baud rate); RTS/CTS
//! set on the port when asked; and `antplan ports`.

use std::time::{Duration, Instant};

use crate::link_support;

use link_support::pty::{open_pty, slave_cflag, LineConfig, Relay};
use link_support::{antplan, SimProcess};

/// A SiK radio pair: 57 600 baud is 5 760 bytes/s each way, and 100 ms one way on top.
const RADIO: LineConfig = LineConfig {
    bytes_per_s: 5760.0,
    latency: Duration::from_millis(100),
};

/// Runs `antplan ARGS...`, killed after `limit`: (status, stdout, stderr), status -1 if killed.
fn antplan_within(args: &[&str], limit: Duration) -> (i32, String, String) {
    use std::io::Read;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_antplan"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("antplan runs");
    let deadline = Instant::now() + limit;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status.code().unwrap_or(-1);
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break -1;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let (mut out, mut err) = (String::new(), String::new());
    if let Some(mut s) = child.stdout.take() {
        let _ = s.read_to_string(&mut out);
    }
    if let Some(mut s) = child.stderr.take() {
        let _ = s.read_to_string(&mut err);
    }
    (status, out, err)
}

const MISSION: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper-10x10.yaml");

#[test]
fn a_bundled_mission_uploads_and_verifies_over_a_throttled_radio_line() {
    let (vehicle_end, gcs_end) = (open_pty(), open_pty());
    let gcs_port = format!("serial:{}:57600", gcs_end.path);
    let sim = SimProcess::start_on(&format!("serial:{}:57600", vehicle_end.path), &[]);
    assert!(
        sim.endpoint.starts_with("serial:PATH:57600"),
        "{}",
        sim.endpoint
    );
    let relay = Relay::start(vehicle_end, gcs_end, RADIO);

    let started = Instant::now();
    let (code, out, err) = antplan_within(
        &["upload", MISSION, "--algorithm", "astar", "--to", &gcs_port],
        Duration::from_secs(90),
    );
    assert_eq!(code, 0, "stdout: {out}\nstderr: {err}");
    assert!(out.contains("verified:"), "{out}");
    let upload_s = started.elapsed().as_secs_f64();

    // The port is free again once the upload exits: a second program opens it.
    let (code, wpl, err) =
        antplan_within(&["download", "--from", &gcs_port], Duration::from_secs(60));
    assert_eq!(code, 0, "{err}");
    assert!(wpl.starts_with("QGC WPL 110"), "{wpl}");

    // Everything went through the relay, at the radio's rate at most.
    let bytes = relay.delivered[0].load(std::sync::atomic::Ordering::Relaxed)
        + relay.delivered[1].load(std::sync::atomic::Ordering::Relaxed);
    assert!(bytes > 500, "{bytes} bytes relayed");
    assert!(
        (bytes as f64) < 2.0 * RADIO.bytes_per_s * (started.elapsed().as_secs_f64() + 1.0),
        "{bytes} bytes in {upload_s:.1} s"
    );
    eprintln!("upload + verify over the radio line: {upload_s:.1} s; {bytes} bytes relayed in all");
    drop(relay);
    let log = sim.stop();
    assert!(log.contains("mission stored"), "{log}");
}

#[test]
fn rtscts_turns_hardware_flow_control_on_and_only_then() {
    for (suffix, want) in [("", false), (":rtscts", true)] {
        let pty = open_pty();
        let sim = SimProcess::start_on(&format!("serial:{}:57600{suffix}", pty.path), &[]);
        let on = slave_cflag(&pty) & libc::CRTSCTS != 0;
        assert_eq!(on, want, "{suffix}");
        assert!(sim
            .endpoint
            .ends_with(&format!("57600{suffix} on the other end of the line")));
        drop(sim);
    }
}

#[test]
fn a_port_that_is_not_there_is_bad_input_and_the_ports_are_listed() {
    let (code, out, err) = antplan(&["download", "--from", "serial:/dev/ttyNOPE9:57600"]);
    assert_eq!(code, 2, "{out}\n{err}");
    assert!(
        err.contains("cannot open serial:/dev/ttyNOPE9:57600: /dev/ttyNOPE9 does not exist; ")
            && (err.contains("serial ports here: ") || err.contains("no serial ports found")),
        "{err}"
    );
    let (code, _, err) = antplan(&["sim", "--listen", "serial:/dev/ttyNOPE9:57600"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/dev/ttyNOPE9 does not exist"), "{err}");
}

#[test]
fn a_file_is_not_a_serial_port() {
    let file = tempfile::NamedTempFile::new().unwrap();
    let path = file.path().to_str().unwrap().to_string();
    let (code, _, err) = antplan(&["clear", "--to", &format!("serial:{path}:57600")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("{path} is not a serial port")),
        "{err}"
    );
}

#[test]
fn a_port_held_by_another_program_is_busy() {
    let pty = open_pty();
    let port = format!("serial:{}:57600", pty.path);
    let sim = SimProcess::start_on(&port, &[]);
    let (code, _, err) = antplan(&["download", "--from", &port]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!(
            "{} is busy: another program (ModemManager",
            pty.path
        )),
        "{err}"
    );
    drop(sim);
}

#[test]
fn a_baud_rate_no_autopilot_uses_is_refused_with_the_list() {
    for bad in ["57601", "5760", "fast"] {
        let (code, _, err) = antplan(&[
            "upload",
            MISSION,
            "--to",
            &format!("serial:/dev/ttyUSB0:{bad}"),
        ]);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains(&format!("baud `{bad}` is not a standard rate"))
                && err.contains("a SiK telemetry radio: 57600"),
            "{err}"
        );
    }
    let (code, _, err) = antplan(&["sim", "--listen", "serial:ttyUSB0:57600"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is not absolute"), "{err}");
}

#[test]
fn ports_lists_each_port_on_a_line_or_says_there_are_none() {
    let (code, out, err) = antplan(&["ports"]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert!(!lines.is_empty(), "{out}");
    if lines[0].starts_with("no serial ports found") {
        assert_eq!(lines.len(), 1, "{out}");
        return;
    }
    for line in lines {
        let mut words = line.split("  ");
        let path = words.next().unwrap_or_default();
        let kind = words.next().unwrap_or_default();
        assert!(path.starts_with("/dev/"), "{line}");
        assert!(
            ["usb", "pci", "bluetooth", "other"].contains(&kind),
            "{line}"
        );
    }
}

#[test]
fn silence_on_a_serial_line_points_at_the_baud_rate_and_the_protocol() {
    let pty = open_pty();
    let (code, _, err) = antplan(&[
        "download",
        "--from",
        &format!("serial:{}:115200", pty.path),
        "--heartbeat-timeout",
        "0.5",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("runs at 115200 baud (ArduPilot: SERIALn_BAUD)")
            && err.contains("SERIALn_PROTOCOL = 2"),
        "{err}"
    );
}

#[test]
fn the_daemon_flies_a_job_over_a_serial_vehicle_while_another_port_is_missing() {
    use crate::daemon_support::{
        assert_done_and_verified, config, daemon, http, mission, submit, wait_job, wait_link,
    };
    let (vehicle_end, gcs_end) = (open_pty(), open_pty());
    let sim = SimProcess::start_on(&format!("serial:{}:57600", vehicle_end.path), &[]);
    let gcs_port = format!("serial:{}:57600", gcs_end.path);
    let _relay = Relay::start(vehicle_end, gcs_end, RADIO);
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(
        dir.path(),
        &[
            ("radio", gcs_port.as_str()),
            ("unplugged", "serial:/dev/ttyNOPE9:57600"),
        ],
        "",
    );
    let (d, addr) = daemon(&cfg);
    wait_link(addr, "connected");
    let id = submit(addr, &mission("radio", "paper-10x10"));
    let job = wait_job(addr, &id, |s| s == "done" || s == "failed");
    assert_done_and_verified(&job);
    let vehicles = http(addr, "GET", "/vehicles", None).json();
    let unplugged = &vehicles["vehicles"][1];
    assert_eq!(unplugged["name"], "unplugged", "{vehicles}");
    assert_ne!(unplugged["link"], "connected", "{vehicles}");
    assert!(
        unplugged["link_error"]
            .as_str()
            .is_some_and(|e| e.contains("/dev/ttyNOPE9 does not exist")),
        "{vehicles}"
    );
    assert!(d.terminate().success());
    let log = sim.stop();
    assert!(log.contains("mission stored"), "{log}");
}
