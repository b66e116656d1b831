//! `antplan daemon` shuts down cleanly on a SIGTERM that comes right after it says it is up: the
//! handler is in place before the API line (before, such a signal killed it: exit by signal 15).

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[cfg(unix)]
#[test]
fn sigterm_right_after_the_api_line_is_a_clean_stop() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("daemon.yaml");
    std::fs::write(&cfg, "listen: 127.0.0.1\nport: 0\nstate_dir: state\n").unwrap();
    for _ in 0..5 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_antplan"))
            .args(["daemon", "--config", cfg.to_str().unwrap()])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut first = String::new();
        // Kept open until the end: the daemon prints a last line when it stops.
        let mut out = BufReader::new(child.stdout.take().unwrap());
        out.read_line(&mut first).unwrap();
        assert!(first.contains("API on http://"), "{first}");
        // SAFETY: signalling our own child by its pid.
        unsafe {
            libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
        }
        let deadline = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                panic!("the daemon ignored SIGTERM");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        assert!(status.success(), "{status:?}");
    }
}
