//! A ground-station machine and the simulated vehicle joined without sockets, on a virtual
//! clock: every message either arrives at once or is dropped by a loss function, and time jumps
//! to the next deadline of either side. A 30 % loss upload that takes a minute of protocol time
//! runs in milliseconds and always the same way, so tests reproduce exact loss patterns and
//! measurements run thousands of transfers.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::MavHeader;

use super::loss::Loss;
use super::vehicle::SimVehicle;
use crate::link::error::TransferError;
use crate::link::machine::{Input, Machine};

/// Which way a message travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Direction {
    /// From the ground station to the vehicle.
    Up,
    /// From the vehicle to the ground station.
    Down,
}

/// How a virtual transfer ended.
#[derive(Debug)]
pub(crate) struct VirtualRun<T> {
    /// The machine's outcome; `None` if it had none within the time limit.
    pub(crate) outcome: Option<Result<T, TransferError>>,
}

/// A loss function dropping mission messages with the sim's seeded [`Loss`], both ways.
pub(crate) fn seeded_loss(
    probability: f64,
    seed: u64,
) -> impl FnMut(Direction, &MavMessage) -> bool {
    let mut loss = Loss::new(probability, seed);
    move |direction, msg| match direction {
        Direction::Up => loss.drop_incoming(msg),
        Direction::Down => loss.drop_outgoing(msg),
    }
}

/// Runs `machine` (talking as `gcs`) against `vehicle` until the machine has an outcome or
/// `limit` of protocol time has passed. `drop` decides which messages are lost.
pub(crate) fn run_virtual<M: Machine>(
    machine: &mut M,
    gcs: MavHeader,
    vehicle: &mut SimVehicle,
    drop: &mut dyn FnMut(Direction, &MavMessage) -> bool,
    start: Instant,
    limit: Duration,
) -> VirtualRun<M::Output> {
    let veh = MavHeader {
        system_id: u32::from(vehicle.system()),
        component_id: vehicle.component(),
        sequence: 0,
    };
    let mut now = start;
    // Bounded: each round either moves messages or advances the clock to a deadline.
    for _ in 0..10_000_000u32 {
        let mut moved = false;
        while let Some(m) = machine.poll_transmit() {
            moved = true;
            if !drop(Direction::Up, &m) {
                vehicle.handle(&gcs, &m, now);
            }
        }
        while let Some(m) = vehicle.poll_transmit() {
            moved = true;
            if !drop(Direction::Down, &m) {
                machine.handle(Input::Message(&veh, &m), now);
            }
        }
        if let Some(outcome) = machine.poll_outcome() {
            return VirtualRun {
                outcome: Some(outcome),
            };
        }
        if moved {
            continue;
        }
        let next = [machine.deadline(), vehicle.deadline()]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(now + Duration::from_millis(100));
        now = now.max(next);
        if now - start > limit {
            break;
        }
        if machine.deadline().is_some_and(|d| d <= now) {
            machine.handle(Input::Tick, now);
        }
        vehicle.tick(now);
    }
    VirtualRun { outcome: None }
}
