//! A serial line without hardware: two pseudo-terminals bridged by a relay that copies bytes
//! between their master sides, throttled to a radio's byte rate with a one-way latency, as a
//! SiK telemetry radio pair does. Each end opens a slave (`/dev/pts/N`) as its serial port.
//!
//! A pty is one device with two sides: the slave is the "serial port", the master sees what is
//! written to it. Two ptys and a relay between their masters make a cable.

use std::collections::VecDeque;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One pseudo-terminal: its master (kept here) and the path of its slave.
pub struct Pty {
    /// The master side.
    pub master: OwnedFd,
    /// The slave's path, e.g. `/dev/pts/3`.
    pub path: String,
}

/// Opens a pty in raw mode (no echo, no line editing, 8 bits: what a serial port carries), with
/// its master non-blocking; the slave is closed again so that the program under test opens it
/// (exclusively) as a serial port.
pub fn open_pty() -> Pty {
    let (mut master, mut slave) = (-1, -1);
    // SAFETY: openpty writes two fds; the name buffer is not used (null), nor the window size.
    let mut termios: libc::termios = unsafe { std::mem::zeroed() };
    // SAFETY: cfmakeraw only writes the struct it is given.
    unsafe { libc::cfmakeraw(&mut termios) };
    termios.c_cflag |= libc::CREAD | libc::CLOCAL;
    let rc = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            &termios,
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: both fds were just returned by openpty and are owned here.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
    let path = std::fs::read_link(format!("/proc/self/fd/{}", slave.as_raw_fd()))
        .expect("the slave's path")
        .to_string_lossy()
        .into_owned();
    drop(slave);
    // SAFETY: fcntl on an fd we own.
    unsafe {
        let flags = libc::fcntl(master.as_raw_fd(), libc::F_GETFL);
        libc::fcntl(master.as_raw_fd(), libc::F_SETFL, flags | libc::O_NONBLOCK);
    }
    Pty { master, path }
}

/// The termios control flags of a pty's slave (ioctls on a master act on its slave).
pub fn slave_cflag(pty: &Pty) -> libc::tcflag_t {
    // SAFETY: tcgetattr fills the struct; the fd is valid.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::tcgetattr(pty.master.as_raw_fd(), &mut t) };
    assert_eq!(rc, 0, "tcgetattr: {}", std::io::Error::last_os_error());
    t.c_cflag
}

/// How the line behaves.
#[derive(Debug, Clone, Copy)]
pub struct LineConfig {
    /// Bytes per second each way (a 57 600 baud radio: 5 760).
    pub bytes_per_s: f64,
    /// One-way latency on top of the time on the wire.
    pub latency: Duration,
}

/// A running relay between two ptys. Dropping it stops it.
pub struct Relay {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    /// Bytes delivered A→B and B→A.
    pub delivered: [Arc<AtomicU64>; 2],
    /// Keeps the ptys (and so the slaves' devices) alive as long as the relay.
    _ptys: [Arc<Pty>; 2],
}

impl Relay {
    /// Bridges `a` and `b` with `line` each way.
    pub fn start(a: Pty, b: Pty, line: LineConfig) -> Relay {
        let stop = Arc::new(AtomicBool::new(false));
        let (a, b) = (Arc::new(a), Arc::new(b));
        let delivered = [Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0))];
        let threads = [(a.clone(), b.clone(), 0), (b.clone(), a.clone(), 1)]
            .into_iter()
            .map(|(from, to, i)| {
                let stop = stop.clone();
                let count = delivered[i].clone();
                std::thread::spawn(move || pump(&from, &to, line, &stop, &count))
            })
            .collect();
        Relay {
            stop,
            threads,
            delivered,
            _ptys: [a, b],
        }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// Copies `from`'s master to `to`'s master: each chunk leaves when the wire is free at the
/// line's byte rate and arrives `latency` later. Bytes written while nobody holds the far slave
/// open are dropped once its buffer is full, as a radio drops them.
fn pump(from: &Pty, to: &Pty, line: LineConfig, stop: &AtomicBool, count: &AtomicU64) {
    let mut queue: VecDeque<(Instant, Vec<u8>)> = VecDeque::new();
    let mut wire_free = Instant::now();
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        while let Some((at, _)) = queue.front() {
            if *at > now {
                break;
            }
            let (_, bytes) = queue.pop_front().expect("front exists");
            // SAFETY: writing a live buffer to an fd we own.
            let n =
                unsafe { libc::write(to.master.as_raw_fd(), bytes.as_ptr().cast(), bytes.len()) };
            if n > 0 {
                count.fetch_add(n as u64, Ordering::Relaxed);
            }
        }
        let wait = queue.front().map_or(Duration::from_millis(5), |(at, _)| {
            at.saturating_duration_since(now)
                .min(Duration::from_millis(5))
        });
        let mut pfd = libc::pollfd {
            fd: from.master.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd.
        let ready = unsafe { libc::poll(&mut pfd, 1, wait.as_millis().max(1) as i32) };
        if ready <= 0 || pfd.revents & libc::POLLIN == 0 {
            // POLLHUP: nobody has the slave open (yet, or any more); wait for the next opener.
            if pfd.revents & libc::POLLHUP != 0 {
                std::thread::sleep(Duration::from_millis(5));
            }
            continue;
        }
        // SAFETY: reading into a live buffer from an fd we own.
        let n = unsafe { libc::read(from.master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
        if n <= 0 {
            continue;
        }
        let n = n as usize;
        let now = Instant::now();
        wire_free = wire_free.max(now) + Duration::from_secs_f64(n as f64 / line.bytes_per_s);
        queue.push_back((wire_free + line.latency, buf[..n].to_vec()));
    }
}
