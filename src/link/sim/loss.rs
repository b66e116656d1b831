//! Loss injection: each mission-protocol message, in either direction, is dropped with
//! probability P, drawn from a seeded RNG so that a run can be repeated. Heartbeats and other
//! messages always pass, so that a lossy vehicle stays visible.

use mavlink::dialects::ardupilotmega::MavMessage;

use crate::link::convert::is_mission_message;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Counts of dropped messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LossStats {
    /// Mission messages received and dropped.
    pub dropped_in: u64,
    /// Mission messages not sent.
    pub dropped_out: u64,
}

/// A seeded loss model.
#[derive(Debug, Clone)]
pub(crate) struct Loss {
    probability: f64,
    rng: ChaCha8Rng,
    stats: LossStats,
}

impl Loss {
    /// Drops with `probability` (clamped to 0..=1), seeded with `seed`.
    pub(crate) fn new(probability: f64, seed: u64) -> Loss {
        Loss {
            probability: if probability.is_nan() {
                0.0
            } else {
                probability.clamp(0.0, 1.0)
            },
            rng: ChaCha8Rng::seed_from_u64(seed),
            stats: LossStats::default(),
        }
    }

    fn draw(&mut self, msg: &MavMessage) -> bool {
        self.probability > 0.0 && is_mission_message(msg) && self.rng.random_bool(self.probability)
    }

    /// Whether to drop a received message.
    pub(crate) fn drop_incoming(&mut self, msg: &MavMessage) -> bool {
        let d = self.draw(msg);
        self.stats.dropped_in += u64::from(d);
        d
    }

    /// Whether to drop a received mission item the dialect cannot represent (a mission message
    /// like any other).
    pub(crate) fn drop_incoming_item(&mut self) -> bool {
        let d = self.probability > 0.0 && self.rng.random_bool(self.probability);
        self.stats.dropped_in += u64::from(d);
        d
    }

    /// Whether to drop a message instead of sending it.
    pub(crate) fn drop_outgoing(&mut self, msg: &MavMessage) -> bool {
        let d = self.draw(msg);
        self.stats.dropped_out += u64::from(d);
        d
    }

    /// The counts so far.
    pub(crate) fn stats(&self) -> LossStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::ardupilotmega::{HEARTBEAT_DATA, MISSION_ACK_DATA};

    use super::*;

    #[test]
    fn drops_about_p_of_mission_messages_and_never_heartbeats() {
        let mut loss = Loss::new(0.3, 42);
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA::DEFAULT);
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::DEFAULT);
        let dropped = (0..10_000).filter(|_| loss.drop_outgoing(&ack)).count();
        assert!((2700..3300).contains(&dropped), "{dropped}");
        assert!((0..1000).all(|_| !loss.drop_incoming(&hb)));
        // Same seed, same pattern.
        let mut a = Loss::new(0.5, 7);
        let mut b = Loss::new(0.5, 7);
        assert!((0..100).all(|_| a.drop_incoming(&ack) == b.drop_incoming(&ack)));
    }
}
