//! A link emulator between a ground station and a vehicle on 127.0.0.1, for the field conditions
//! of a telemetry radio: one-way latency with jitter, a byte-rate cap with a bounded queue (tail
//! drop, as a SiK radio's buffer), Gilbert-Elliott burst loss, duplication, reordering and
//! outages, each way, from seeded RNGs.
//!
//! The ground station sends to [`Emulator::gcs_port`] (`udpout:127.0.0.1:PORT`); the vehicle side
//! is either learnt from the first datagram the vehicle sends (ArduPilot SITL with
//! `--serial1 udpclient:127.0.0.1:PORT` to [`Emulator::vehicle_port`]) or a fixed address (a
//! vehicle listening with `udpin:`). Each datagram is one MAVLink frame or a few: the emulator
//! works on datagrams, as a radio's air frames carry whole serial bursts.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};

/// Gilbert-Elliott burst loss: a good and a bad state, each with its loss probability, and the
/// per-datagram chances of switching.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GilbertElliott {
    /// Chance per datagram of going from good to bad.
    pub p_good_to_bad: f64,
    /// Chance per datagram of going from bad to good (1 / mean burst length).
    pub p_bad_to_good: f64,
    /// Loss probability in the good state.
    pub loss_good: f64,
    /// Loss probability in the bad state.
    pub loss_bad: f64,
}

impl GilbertElliott {
    /// The long-run loss rate.
    pub fn mean_loss(&self) -> f64 {
        let bad = self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good);
        bad * self.loss_bad + (1.0 - bad) * self.loss_good
    }
}

/// What one direction of the link does to datagrams.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditions {
    /// One-way delay.
    pub latency: Duration,
    /// Extra delay, uniform in 0..jitter (order kept unless reordered).
    pub jitter: Duration,
    /// Byte rate of the link (`None`: unlimited).
    pub bytes_per_s: Option<f64>,
    /// Bytes that may wait for the link; a datagram that would overflow it is dropped.
    pub queue_bytes: usize,
    /// Burst loss (`None`: no loss).
    pub loss: Option<GilbertElliott>,
    /// Chance that a datagram is delivered twice.
    pub duplicate: f64,
    /// Chance that a datagram is held back by one more latency (delivered after later ones).
    pub reorder: f64,
    /// Outages: (start after the emulator starts, length); everything sent meanwhile is lost.
    pub outages: Vec<(Duration, Duration)>,
}

impl Conditions {
    /// A clean link: no delay, no limit, no loss.
    pub fn clean() -> Conditions {
        Conditions {
            latency: Duration::ZERO,
            jitter: Duration::ZERO,
            bytes_per_s: None,
            queue_bytes: usize::MAX,
            loss: None,
            duplicate: 0.0,
            reorder: 0.0,
            outages: Vec::new(),
        }
    }

    /// A SiK-class telemetry radio at 57 600 baud: 5 760 B/s, `latency` one way, 20 ms of
    /// jitter, a 4 KiB buffer.
    pub fn radio(latency: Duration) -> Conditions {
        Conditions {
            latency,
            jitter: Duration::from_millis(20),
            bytes_per_s: Some(5760.0),
            queue_bytes: 4096,
            ..Conditions::clean()
        }
    }
}

/// What happened to the datagrams of one direction.
#[derive(Debug, Default)]
pub struct Counters {
    /// Datagrams received from the sender.
    pub received: AtomicU64,
    /// Datagrams delivered (duplicates included).
    pub delivered: AtomicU64,
    /// Lost by the loss model or an outage.
    pub lost: AtomicU64,
    /// Dropped because the queue was full.
    pub overflowed: AtomicU64,
    /// Delivered a second time.
    pub duplicated: AtomicU64,
    /// Held back behind later ones.
    pub reordered: AtomicU64,
    /// Bytes delivered.
    pub bytes: AtomicU64,
}

impl Counters {
    fn add(&self, c: &AtomicU64) {
        c.fetch_add(1, Ordering::Relaxed);
    }

    /// A one-line summary.
    pub fn summary(&self) -> String {
        let g = |c: &AtomicU64| c.load(Ordering::Relaxed);
        format!(
            "{} in, {} out ({} B), {} lost, {} overflowed, {} duplicated, {} reordered",
            g(&self.received),
            g(&self.delivered),
            g(&self.bytes),
            g(&self.lost),
            g(&self.overflowed),
            g(&self.duplicated),
            g(&self.reordered)
        )
    }
}

/// Where the vehicle is.
#[derive(Debug, Clone, Copy)]
pub enum VehicleSide {
    /// The vehicle sends first (to [`Emulator::vehicle_port`]); replies go to where it sent from.
    Learn,
    /// The vehicle listens here.
    At(SocketAddr),
}

/// The running emulator; stopped on drop.
pub struct Emulator {
    /// Where the vehicle sends (with [`VehicleSide::Learn`]).
    pub vehicle_port: u16,
    /// Where the ground station sends.
    pub gcs_port: u16,
    /// Ground station → vehicle.
    pub up: Arc<Counters>,
    /// Vehicle → ground station.
    pub down: Arc<Counters>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

type Peer = Arc<Mutex<Option<SocketAddr>>>;

impl Emulator {
    /// Starts an emulator with `up` conditions towards the vehicle and `down` towards the ground
    /// station.
    pub fn start(vehicle: VehicleSide, up: Conditions, down: Conditions, seed: u64) -> Emulator {
        let vehicle_sock = Arc::new(UdpSocket::bind("127.0.0.1:0").expect("bind"));
        let gcs_sock = Arc::new(UdpSocket::bind("127.0.0.1:0").expect("bind"));
        let vehicle_peer: Peer = Arc::new(Mutex::new(match vehicle {
            VehicleSide::Learn => None,
            VehicleSide::At(a) => Some(a),
        }));
        let learn_vehicle = matches!(vehicle, VehicleSide::Learn);
        let gcs_peer: Peer = Arc::new(Mutex::new(None));
        let stop = Arc::new(AtomicBool::new(false));
        let (up_c, down_c) = (Arc::new(Counters::default()), Arc::new(Counters::default()));
        let epoch = Instant::now();
        let threads = vec![
            Half {
                from: gcs_sock.clone(),
                to: vehicle_sock.clone(),
                from_peer: gcs_peer.clone(),
                learn_from: true,
                to_peer: vehicle_peer.clone(),
                cond: up,
                counters: up_c.clone(),
                stop: stop.clone(),
                epoch,
            }
            .spawn(seed),
            Half {
                from: vehicle_sock.clone(),
                to: gcs_sock.clone(),
                from_peer: vehicle_peer,
                learn_from: learn_vehicle,
                to_peer: gcs_peer,
                cond: down,
                counters: down_c.clone(),
                stop: stop.clone(),
                epoch,
            }
            .spawn(seed ^ 0x9e37_79b9),
        ];
        Emulator {
            vehicle_port: vehicle_sock.local_addr().expect("addr").port(),
            gcs_port: gcs_sock.local_addr().expect("addr").port(),
            up: up_c,
            down: down_c,
            stop,
            threads,
        }
    }

    /// The ground station's endpoint.
    pub fn gcs_endpoint(&self) -> String {
        format!("udpout:127.0.0.1:{}", self.gcs_port)
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// One direction.
struct Half {
    from: Arc<UdpSocket>,
    to: Arc<UdpSocket>,
    from_peer: Peer,
    learn_from: bool,
    to_peer: Peer,
    cond: Conditions,
    counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
    epoch: Instant,
}

/// A datagram waiting for its delivery time (ordered by time, then by arrival).
type Pending = Reverse<(Instant, u64, Vec<u8>)>;

impl Half {
    fn spawn(self, seed: u64) -> JoinHandle<()> {
        std::thread::spawn(move || self.run(seed))
    }

    fn run(self, seed: u64) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut heap: BinaryHeap<Pending> = BinaryHeap::new();
        let mut n: u64 = 0;
        let mut bad = false;
        let mut link_free_at = Instant::now();
        let mut last_delivery = Instant::now();
        let mut buf = [0u8; 4096];
        while !self.stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            let wait = heap
                .peek()
                .map(|Reverse((t, _, _))| t.saturating_duration_since(now))
                .unwrap_or(Duration::from_millis(20))
                .clamp(Duration::from_millis(1), Duration::from_millis(20));
            self.from.set_read_timeout(Some(wait)).expect("timeout");
            if let Ok((len, src)) = self.from.recv_from(&mut buf) {
                if self.learn_from {
                    *self.from_peer.lock().expect("lock") = Some(src);
                }
                self.counters.add(&self.counters.received);
                let now = Instant::now();
                if self.lost(&mut rng, &mut bad, now) {
                    self.counters.add(&self.counters.lost);
                } else if let Some(serialised) = self.serialise(&mut link_free_at, len, now) {
                    let mut at = serialised + self.cond.latency + self.jitter(&mut rng);
                    if rng.random::<f64>() < self.cond.reorder {
                        self.counters.add(&self.counters.reordered);
                        at += self.cond.latency.max(Duration::from_millis(5));
                    } else {
                        at = at.max(last_delivery);
                        last_delivery = at;
                    }
                    let data = buf[..len].to_vec();
                    if rng.random::<f64>() < self.cond.duplicate {
                        self.counters.add(&self.counters.duplicated);
                        n += 1;
                        heap.push(Reverse((at + Duration::from_millis(1), n, data.clone())));
                    }
                    n += 1;
                    heap.push(Reverse((at, n, data)));
                } else {
                    self.counters.add(&self.counters.overflowed);
                }
            }
            self.deliver_due(&mut heap);
        }
    }

    /// Whether the loss model or an outage takes this datagram.
    fn lost(&self, rng: &mut rand_pcg::Pcg64, bad: &mut bool, now: Instant) -> bool {
        let since = now.saturating_duration_since(self.epoch);
        if (self.cond.outages.iter()).any(|&(start, len)| since >= start && since < start + len) {
            return true;
        }
        let Some(ge) = self.cond.loss else {
            return false;
        };
        let switch = if *bad {
            ge.p_bad_to_good
        } else {
            ge.p_good_to_bad
        };
        if rng.random::<f64>() < switch {
            *bad = !*bad;
        }
        rng.random::<f64>() < if *bad { ge.loss_bad } else { ge.loss_good }
    }

    /// When the datagram has gone through the rate cap, or `None` when the queue is full.
    fn serialise(&self, link_free_at: &mut Instant, len: usize, now: Instant) -> Option<Instant> {
        let Some(rate) = self.cond.bytes_per_s else {
            return Some(now);
        };
        let start = (*link_free_at).max(now);
        let queued = start.saturating_duration_since(now).as_secs_f64() * rate;
        if queued + len as f64 > self.cond.queue_bytes as f64 {
            return None;
        }
        let done = start + Duration::from_secs_f64(len as f64 / rate);
        *link_free_at = done;
        Some(done)
    }

    fn jitter(&self, rng: &mut rand_pcg::Pcg64) -> Duration {
        if self.cond.jitter.is_zero() {
            return Duration::ZERO;
        }
        self.cond.jitter.mul_f64(rng.random::<f64>())
    }

    fn deliver_due(&self, heap: &mut BinaryHeap<Pending>) {
        let now = Instant::now();
        let dst = *self.to_peer.lock().expect("lock");
        while heap.peek().is_some_and(|Reverse((t, _, _))| *t <= now) {
            let Reverse((_, _, data)) = heap.pop().expect("peeked");
            // Nobody to deliver to yet: the datagram is lost, as on a radio with no peer.
            let Some(dst) = dst else {
                continue;
            };
            if self.to.send_to(&data, dst).is_ok() {
                self.counters.add(&self.counters.delivered);
                self.counters
                    .bytes
                    .fetch_add(data.len() as u64, Ordering::Relaxed);
            }
        }
    }
}
