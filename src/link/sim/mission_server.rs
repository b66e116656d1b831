//! The vehicle side of the mission protocol (mission_type MISSION), modelled on ArduPilot's
//! `MissionItemProtocol`.
//!
//! * Upload: MISSION_COUNT above the capacity gets NO_SPACE; otherwise the vehicle requests each
//!   item with MISSION_REQUEST_INT, re-requests after `item_timeout`, gives up after `retries`
//!   re-requests (OPERATION_CANCELLED, previous mission kept), answers an out-of-sequence item with
//!   INVALID_SEQUENCE, an invalid item with the matching INVALID_PARAMn / UNSUPPORTED_FRAME (the
//!   upload is cancelled, the previous mission kept), and the last item with ACCEPTED — again for a
//!   repeated last item. Another ground station trying to upload meanwhile gets DENIED.
//! * Download: MISSION_REQUEST_LIST → MISSION_COUNT; MISSION_REQUEST_INT or MISSION_REQUEST →
//!   MISSION_ITEM_INT; a seq beyond the mission → INVALID_SEQUENCE. Refused (DENIED) while an
//!   upload is in progress.
//! * Clear: MISSION_CLEAR_ALL → ACCEPTED (home stays at seq 0).
//! * Fences and rally points are not simulated: UNSUPPORTED.

use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_COUNT_DATA,
    MISSION_REQUEST_INT_DATA,
};
use mavlink::MavHeader;

use super::vehicle::{Component, Ctx};
use crate::link::convert::{item_from_legacy, item_from_mavlink, item_to_mavlink};
use crate::mission::MissionItem;

/// Settings of the vehicle's mission protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissionServerConfig {
    /// Most items the vehicle stores (home included); more gets NO_SPACE.
    pub capacity: u16,
    /// Wait before requesting an item again (250 ms, the protocol's mission-item timeout).
    pub item_timeout: Duration,
    /// Re-requests of one item before the upload is cancelled.
    pub retries: u32,
}

impl Default for MissionServerConfig {
    fn default() -> Self {
        MissionServerConfig {
            capacity: 1000,
            item_timeout: Duration::from_millis(250),
            retries: 5,
        }
    }
}

/// Counters, for tests and the sim's log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MissionStats {
    /// Items accepted during uploads (distinct items, all uploads).
    pub items_received: u64,
    /// Uploads completed (ACCEPTED sent).
    pub uploads_completed: u64,
    /// Uploads cancelled (timeouts, invalid items).
    pub uploads_failed: u64,
    /// Item requests sent again after a timeout.
    pub re_requests: u64,
    /// Items sent for downloads.
    pub items_sent: u64,
}

#[derive(Debug, Clone)]
struct Receiving {
    system: u8,
    component: u8,
    count: u16,
    items: Vec<MissionItem>,
    sends: u32,
    resend_at: Instant,
}

/// The mission protocol component of the simulated vehicle.
#[derive(Debug)]
pub struct MissionServer {
    cfg: MissionServerConfig,
    receiving: Option<Receiving>,
    /// The last completed upload: (system, component, count), to answer a repeated last item.
    completed: Option<(u8, u8, u16)>,
    stats: MissionStats,
}

fn sender(from: &MavHeader) -> Option<(u8, u8)> {
    u8::try_from(from.system_id)
        .ok()
        .map(|s| (s, from.component_id))
}

fn ack(to: (u8, u8), result: MavMissionResult, mission_type: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.0,
        target_component: to.1,
        mavtype: result,
        mission_type,
        opaque_id: 0,
    })
}

fn mission_ack(to: (u8, u8), result: MavMissionResult) -> MavMessage {
    ack(to, result, MavMissionType::MAV_MISSION_TYPE_MISSION)
}

/// Checks an item as ArduPilot does before storing it.
fn validate(item: &MissionItem) -> Result<(), MavMissionResult> {
    if !matches!(item.frame.0, 0 | 2 | 3 | 5 | 6 | 10 | 11) {
        return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
    }
    // ArduPilot checks the location of every command it stores with one.
    let located = item.command.0 < 100;
    if located && !(-90.0..=90.0).contains(&item.lat_deg) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
    }
    if located && !(-180.0..=180.0).contains(&item.lon_deg) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y);
    }
    if located && !item.alt_m.is_finite() {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7);
    }
    Ok(())
}

impl MissionServer {
    /// A server with no transfer in progress.
    pub fn new(cfg: MissionServerConfig) -> MissionServer {
        MissionServer {
            cfg,
            receiving: None,
            completed: None,
            stats: MissionStats::default(),
        }
    }

    /// The counters.
    pub fn stats(&self) -> MissionStats {
        self.stats
    }

    /// Whether an upload is in progress.
    pub fn is_receiving(&self) -> bool {
        self.receiving.is_some()
    }

    fn request(&self, ctx: &mut Ctx<'_>, to: (u8, u8), seq: u16) {
        ctx.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: to.0,
            target_component: to.1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
    }

    /// A transfer from `from` is refused if another ground station's upload is in progress.
    fn busy_with_other(&self, from: (u8, u8)) -> bool {
        self.receiving
            .as_ref()
            .is_some_and(|r| (r.system, r.component) != from)
    }

    fn on_count(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), count: u16) {
        if self.busy_with_other(from) {
            ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_DENIED));
            return;
        }
        // The same ground station may restart its upload.
        self.receiving = None;
        if count > self.cfg.capacity {
            ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_NO_SPACE));
            return;
        }
        if count == 0 {
            ctx.store.clear();
            self.completed = Some((from.0, from.1, 0));
            self.stats.uploads_completed += 1;
            ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_ACCEPTED));
            return;
        }
        self.receiving = Some(Receiving {
            system: from.0,
            component: from.1,
            count,
            items: Vec::with_capacity(usize::from(count)),
            sends: 1,
            resend_at: ctx.now + self.cfg.item_timeout,
        });
        self.request(ctx, from, 0);
    }

    fn on_item(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), item: MissionItem) {
        let Some(rx) = self.receiving.as_mut() else {
            // After a completed upload, the ground station may send the last item again because
            // our ACK was lost: ACK it again.
            if let Some((s, c, count)) = self.completed {
                if (s, c) == from && count > 0 && item.seq == count - 1 {
                    ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_ACCEPTED));
                }
            }
            return;
        };
        if (rx.system, rx.component) != from {
            ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_DENIED));
            return;
        }
        let expected = rx.items.len() as u16;
        if item.seq != expected {
            ctx.send(mission_ack(
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            ));
            return;
        }
        if let Err(result) = validate(&item) {
            self.receiving = None;
            self.stats.uploads_failed += 1;
            ctx.send(mission_ack(from, result));
            return;
        }
        rx.items.push(item);
        self.stats.items_received += 1;
        if rx.items.len() == usize::from(rx.count) {
            let done = self.receiving.take().map(|r| (r.count, r.items));
            if let Some((count, items)) = done {
                ctx.store.replace(items);
                self.completed = Some((from.0, from.1, count));
                self.stats.uploads_completed += 1;
                ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_ACCEPTED));
            }
        } else {
            rx.sends = 1;
            rx.resend_at = ctx.now + self.cfg.item_timeout;
            let next = rx.items.len() as u16;
            self.request(ctx, from, next);
        }
    }

    fn on_request_list(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8)) {
        if self.receiving.is_some() {
            ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_DENIED));
            return;
        }
        ctx.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: ctx.store.len() as u16,
            target_system: from.0,
            target_component: from.1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }));
    }

    fn on_request_item(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), seq: u16) {
        if self.receiving.is_some() {
            ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_DENIED));
            return;
        }
        let Some(item) = ctx.store.get(seq) else {
            ctx.send(mission_ack(
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            ));
            return;
        };
        match item_to_mavlink(item, from.0, from.1) {
            Ok(data) => {
                self.stats.items_sent += 1;
                ctx.send(MavMessage::MISSION_ITEM_INT(data));
            }
            // Stored items were decoded from the wire, so they encode again; keep the protocol
            // answer honest anyway.
            Err(_) => ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_ERROR)),
        }
    }

    fn on_clear(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8)) {
        if self.busy_with_other(from) {
            ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_DENIED));
            return;
        }
        self.receiving = None;
        ctx.store.clear();
        ctx.send(mission_ack(from, MavMissionResult::MAV_MISSION_ACCEPTED));
    }
}

/// Whether a message is addressed to this vehicle (or to everyone).
fn for_vehicle(ctx: &Ctx<'_>, target_system: u8, target_component: u8) -> bool {
    (target_system == 0 || target_system == ctx.system)
        && (target_component == 0 || target_component == ctx.component)
}

impl Component for MissionServer {
    // MISSION_REQUEST and MISSION_ITEM are deprecated, but the protocol requires handling them.
    #[allow(deprecated)]
    fn handle(&mut self, ctx: &mut Ctx<'_>, from: &MavHeader, msg: &MavMessage) {
        let Some(who) = sender(from) else {
            return;
        };
        let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
        // (target system, target component, mission type) of the mission messages we serve.
        let addressing = match msg {
            MavMessage::MISSION_COUNT(m) => (m.target_system, m.target_component, m.mission_type),
            MavMessage::MISSION_ITEM_INT(m) => {
                (m.target_system, m.target_component, m.mission_type)
            }
            MavMessage::MISSION_ITEM(m) => (m.target_system, m.target_component, m.mission_type),
            MavMessage::MISSION_REQUEST_LIST(m) => {
                (m.target_system, m.target_component, m.mission_type)
            }
            MavMessage::MISSION_REQUEST_INT(m) => {
                (m.target_system, m.target_component, m.mission_type)
            }
            MavMessage::MISSION_REQUEST(m) => (m.target_system, m.target_component, m.mission_type),
            MavMessage::MISSION_CLEAR_ALL(m) => {
                (m.target_system, m.target_component, m.mission_type)
            }
            _ => return,
        };
        if !for_vehicle(ctx, addressing.0, addressing.1) {
            return;
        }
        if addressing.2 != mission {
            ctx.send(ack(
                who,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                addressing.2,
            ));
            return;
        }
        match msg {
            MavMessage::MISSION_COUNT(m) => self.on_count(ctx, who, m.count),
            MavMessage::MISSION_ITEM_INT(m) => self.on_item(ctx, who, item_from_mavlink(m)),
            MavMessage::MISSION_ITEM(m) => self.on_item(ctx, who, item_from_legacy(m)),
            MavMessage::MISSION_REQUEST_LIST(_) => self.on_request_list(ctx, who),
            MavMessage::MISSION_REQUEST_INT(m) => self.on_request_item(ctx, who, m.seq),
            MavMessage::MISSION_REQUEST(m) => self.on_request_item(ctx, who, m.seq),
            MavMessage::MISSION_CLEAR_ALL(_) => self.on_clear(ctx, who),
            _ => {}
        }
    }

    fn tick(&mut self, ctx: &mut Ctx<'_>) {
        let Some(rx) = self.receiving.as_mut() else {
            return;
        };
        if ctx.now < rx.resend_at {
            return;
        }
        let to = (rx.system, rx.component);
        if rx.sends > self.cfg.retries {
            self.receiving = None;
            self.stats.uploads_failed += 1;
            ctx.send(mission_ack(
                to,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ));
            return;
        }
        rx.sends += 1;
        rx.resend_at = ctx.now + self.cfg.item_timeout;
        let next = rx.items.len() as u16;
        self.stats.re_requests += 1;
        self.request(ctx, to, next);
    }

    fn deadline(&self) -> Option<Instant> {
        self.receiving.as_ref().map(|r| r.resend_at)
    }
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;

    use mavlink::dialects::ardupilotmega::{MISSION_ITEM_INT_DATA, MISSION_REQUEST_LIST_DATA};

    use super::*;
    use crate::link::sim::store::MissionStore;
    use crate::link::testutil::{gcs_header, mission};

    struct Bench {
        server: MissionServer,
        store: MissionStore,
        out: VecDeque<MavMessage>,
        now: Instant,
    }

    impl Bench {
        fn new(cfg: MissionServerConfig) -> Bench {
            Bench {
                server: MissionServer::new(cfg),
                store: MissionStore::new(None),
                out: VecDeque::new(),
                now: Instant::now(),
            }
        }
        fn feed(&mut self, msg: MavMessage) -> Vec<MavMessage> {
            let mut ctx = Ctx {
                now: self.now,
                system: 1,
                component: 1,
                store: &mut self.store,
                out: &mut self.out,
            };
            self.server.handle(&mut ctx, &gcs_header(), &msg);
            self.out.drain(..).collect()
        }
        fn tick(&mut self) -> Vec<MavMessage> {
            let mut ctx = Ctx {
                now: self.now,
                system: 1,
                component: 1,
                store: &mut self.store,
                out: &mut self.out,
            };
            self.server.tick(&mut ctx);
            self.out.drain(..).collect()
        }
    }

    fn count(n: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    fn item(items: &[MissionItem], seq: u16) -> MavMessage {
        let d: MISSION_ITEM_INT_DATA = item_to_mavlink(&items[usize::from(seq)], 1, 1).unwrap();
        MavMessage::MISSION_ITEM_INT(d)
    }

    fn ack_of(out: &[MavMessage]) -> Option<MavMissionResult> {
        out.iter().find_map(|m| match m {
            MavMessage::MISSION_ACK(a) => Some(a.mavtype),
            _ => None,
        })
    }

    fn request_of(out: &[MavMessage]) -> Option<u16> {
        out.iter().find_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        })
    }

    #[test]
    fn receives_a_mission_and_acks_a_repeated_last_item() {
        let mut b = Bench::new(MissionServerConfig::default());
        let items = mission(3);
        assert_eq!(request_of(&b.feed(count(3))), Some(0));
        assert_eq!(request_of(&b.feed(item(&items, 0))), Some(1));
        assert_eq!(request_of(&b.feed(item(&items, 1))), Some(2));
        assert_eq!(
            ack_of(&b.feed(item(&items, 2))),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        assert_eq!(b.store.len(), 3);
        assert_eq!(b.store.items()[2].lat_e7(), items[2].lat_e7());
        assert_eq!(
            ack_of(&b.feed(item(&items, 2))),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
    }

    #[test]
    fn out_of_sequence_items_get_invalid_sequence_and_the_upload_goes_on() {
        let mut b = Bench::new(MissionServerConfig::default());
        let items = mission(3);
        b.feed(count(3));
        b.feed(item(&items, 0));
        assert_eq!(
            ack_of(&b.feed(item(&items, 0))),
            Some(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
        );
        assert_eq!(request_of(&b.feed(item(&items, 1))), Some(2));
    }

    #[test]
    fn no_space_above_capacity_and_the_old_mission_is_kept() {
        let mut b = Bench::new(MissionServerConfig {
            capacity: 3,
            ..Default::default()
        });
        let items = mission(3);
        b.feed(count(3));
        for s in 0..3 {
            b.feed(item(&items, s));
        }
        assert_eq!(
            ack_of(&b.feed(count(4))),
            Some(MavMissionResult::MAV_MISSION_NO_SPACE)
        );
        assert_eq!(b.store.len(), 3);
    }

    #[test]
    fn re_requests_then_cancels_keeping_the_old_mission() {
        let mut b = Bench::new(MissionServerConfig::default());
        let items = mission(3);
        b.feed(count(3));
        b.feed(item(&items, 0));
        let mut re = 0;
        loop {
            b.now = b.server.deadline().unwrap();
            let out = b.tick();
            if let Some(result) = ack_of(&out) {
                assert_eq!(result, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED);
                break;
            }
            assert_eq!(request_of(&out), Some(1));
            re += 1;
        }
        assert_eq!(re, 5);
        assert_eq!(b.store.len(), 1);
        assert!(!b.server.is_receiving());
    }

    #[test]
    fn invalid_items_are_refused_with_the_matching_result() {
        let mut b = Bench::new(MissionServerConfig::default());
        let mut items = mission(2);
        items[1].lat_deg = 91.0;
        b.feed(count(2));
        b.feed(item(&items, 0));
        assert_eq!(
            ack_of(&b.feed(item(&items, 1))),
            Some(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        assert_eq!(b.store.len(), 1);
    }

    #[test]
    fn serves_downloads_and_refuses_them_during_an_upload() {
        let mut b = Bench::new(MissionServerConfig::default());
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        let out = b.feed(list.clone());
        assert!(matches!(&out[..], [MavMessage::MISSION_COUNT(c)] if c.count == 1));
        b.feed(count(2));
        assert_eq!(
            ack_of(&b.feed(list)),
            Some(MavMissionResult::MAV_MISSION_DENIED)
        );
    }
}
