//! A loss-injecting UDP proxy between SITL and a ground station, on 127.0.0.1: SITL sends to
//! [`LossProxy::vehicle_port`] (`--serial1 udpclient:127.0.0.1:PORT`), the ground station sends
//! to [`LossProxy::gcs_port`] (`udpout:127.0.0.1:PORT`); each datagram (one MAVLink frame or a
//! few) is dropped with the given probability in each direction, from a seeded RNG.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};

/// Datagrams forwarded and dropped.
#[derive(Debug, Default)]
pub struct Counters {
    /// Forwarded.
    pub forwarded: AtomicU64,
    /// Dropped on purpose.
    pub dropped: AtomicU64,
}

/// The running proxy; stopped on drop.
pub struct LossProxy {
    /// Where SITL sends.
    pub vehicle_port: u16,
    /// Where the ground station sends.
    pub gcs_port: u16,
    /// What it did.
    pub counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
    /// Until when every datagram is dropped (an outage), both ways.
    cut_until: Arc<Mutex<Option<Instant>>>,
    threads: Vec<JoinHandle<()>>,
}

impl LossProxy {
    /// Starts a proxy dropping datagrams with probability `drop` (0..1) each way.
    pub fn start(drop: f64, seed: u64) -> LossProxy {
        let vehicle = Arc::new(UdpSocket::bind("127.0.0.1:0").expect("bind"));
        let gcs = Arc::new(UdpSocket::bind("127.0.0.1:0").expect("bind"));
        for s in [&vehicle, &gcs] {
            s.set_read_timeout(Some(Duration::from_millis(50)))
                .expect("timeout");
        }
        let vehicle_peer = Arc::new(Mutex::new(None::<SocketAddr>));
        let gcs_peer = Arc::new(Mutex::new(None::<SocketAddr>));
        let stop = Arc::new(AtomicBool::new(false));
        let cut_until = Arc::new(Mutex::new(None::<Instant>));
        let counters = Arc::new(Counters::default());
        let half = |from: Arc<UdpSocket>,
                    to: Arc<UdpSocket>,
                    from_peer: Arc<Mutex<Option<SocketAddr>>>,
                    to_peer: Arc<Mutex<Option<SocketAddr>>>,
                    seed: u64| {
            let stop = stop.clone();
            let counters = counters.clone();
            let cut_until = cut_until.clone();
            std::thread::spawn(move || {
                let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
                let mut buf = [0u8; 2048];
                while !stop.load(Ordering::Relaxed) {
                    let Ok((n, src)) = from.recv_from(&mut buf) else {
                        continue;
                    };
                    *from_peer.lock().expect("lock") = Some(src);
                    let Some(dst) = *to_peer.lock().expect("lock") else {
                        continue;
                    };
                    let cut = cut_until
                        .lock()
                        .expect("lock")
                        .is_some_and(|t| Instant::now() < t);
                    if cut || rng.random::<f64>() < drop {
                        counters.dropped.fetch_add(1, Ordering::Relaxed);
                    } else {
                        let _ = to.send_to(&buf[..n], dst);
                        counters.forwarded.fetch_add(1, Ordering::Relaxed);
                    }
                }
            })
        };
        let threads = vec![
            half(
                vehicle.clone(),
                gcs.clone(),
                vehicle_peer.clone(),
                gcs_peer.clone(),
                seed,
            ),
            half(
                gcs.clone(),
                vehicle.clone(),
                gcs_peer,
                vehicle_peer,
                seed ^ 0x9e37,
            ),
        ];
        LossProxy {
            vehicle_port: vehicle.local_addr().expect("addr").port(),
            gcs_port: gcs.local_addr().expect("addr").port(),
            counters,
            stop,
            cut_until,
            threads,
        }
    }

    /// Drops every datagram, both ways, for `d` from now (a link outage).
    pub fn cut_for(&self, d: Duration) {
        *self.cut_until.lock().expect("lock") = Some(Instant::now() + d);
    }

    /// The measured drop rate so far.
    pub fn drop_rate(&self) -> f64 {
        let d = self.counters.dropped.load(Ordering::Relaxed) as f64;
        let f = self.counters.forwarded.load(Ordering::Relaxed) as f64;
        if d + f == 0.0 {
            0.0
        } else {
            d / (d + f)
        }
    }
}

impl Drop for LossProxy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}
