//! The vehicle side of the mission protocol, modelled on ArduPilot's `MissionItemProtocol`, for
//! the mission, the geofence and the rally points (MAV_MISSION_TYPE 0, 1, 2).
//!
//! * Upload: MISSION_COUNT above the capacity gets NO_SPACE. Otherwise, as ArduPilot does, the
//!   stored mission is truncated to the new count at once and overwritten item by item as items
//!   arrive, so an upload that fails half-way leaves a mix of new and old items
//!   ([`MissionServerConfig::keep_on_failure`] instead keeps the whole old mission until the
//!   upload completes, as some other autopilots do). The vehicle requests each item with
//!   MISSION_REQUEST (the legacy message, as ArduPilot), re-requests after `item_timeout`, gives up after `retries` re-requests
//!   (OPERATION_CANCELLED), answers an out-of-sequence item with INVALID_SEQUENCE, an item it
//!   cannot store with ArduCopter's answer (UNSUPPORTED for a command it does not know,
//!   UNSUPPORTED_FRAME, INVALID_PARAMn; the upload ends there), and the last item with ACCEPTED,
//!   again for a repeated last item. Another ground station trying to upload meanwhile gets
//!   DENIED.
//! * MISSION_WRITE_PARTIAL_LIST (start ≤ end ≤ the list's length, else ERROR): items start..=end
//!   are requested and replace the stored ones (or append one at the end); for the fence only
//!   stored items can be replaced (end < length), and the edited fence is checked whole and
//!   stored at the end, as ArduPilot's `MissionItemProtocol_Fence` does.
//! * Download: MISSION_REQUEST_LIST → MISSION_COUNT; MISSION_REQUEST_INT → MISSION_ITEM_INT,
//!   legacy MISSION_REQUEST → legacy MISSION_ITEM (float coordinates), as ArduPilot answers; a seq
//!   beyond the list → INVALID_SEQUENCE. Items come back as ArduPilot reports them: autocontinue
//!   1 (0 for fence and rally items), `current` only on the current item (none until one is set). Refused (DENIED) while an
//!   upload is in progress, unless [`MissionServerConfig::list_during_upload`] (a strict vehicle
//!   that lists its stored mission at any time).
//! * Clear: MISSION_CLEAR_ALL → ACCEPTED (home stays at seq 0); ERROR while receiving.
//! * Fence: only the fence item commands (NAV_FENCE_*), stored when the upload completes and
//!   checked as ArduPilot does: every polygon has at least 3 vertices, each vertex says how many
//!   its polygon has and there are exactly that many in a row, circles have a positive radius;
//!   anything else is refused with ERROR and the old fence kept. Rally: NAV_RALLY_POINT only,
//!   written item by item like the mission.
//! * As PX4 ([`Personality::Px4`], see [`super::Personality`]): items are requested with
//!   MISSION_REQUEST_INT and checked by PX4's rule first, every upload is double-buffered, items
//!   read back in the `_INT` frames, ACCEPTED and MISSION_COUNT carry the list's checksum, and
//!   the fence and rally lists hold PX4's 64 and 32 items.

use std::time::{Duration, Instant};

#[allow(deprecated)] // ArduPilot answers the legacy MISSION_REQUEST with MISSION_ITEM.
use mavlink::dialects::ardupilotmega::MISSION_ITEM_DATA;
#[allow(deprecated)] // ArduPilot asks for upload items with the legacy MISSION_REQUEST.
use mavlink::dialects::ardupilotmega::MISSION_REQUEST_DATA;
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA,
    MISSION_COUNT_DATA,
};
use mavlink::MavHeader;
use num_traits::FromPrimitive;

use super::personality::{self, Personality};
use super::store::List;
use super::vehicle::{Component, Ctx};
use crate::link::convert::{
    item_from_legacy, item_from_mavlink, item_to_legacy, item_to_mavlink, RawItem,
};
use crate::mission::MissionItem;

/// Settings of the vehicle's mission protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissionServerConfig {
    /// Most items the vehicle stores in a list (home included); more gets NO_SPACE.
    pub capacity: u16,
    /// Wait before requesting an item again (250 ms, the protocol's mission-item timeout).
    pub item_timeout: Duration,
    /// Re-requests of one item before the upload is cancelled.
    pub retries: u32,
    /// Keep the whole previous mission until an upload completes, instead of truncating and
    /// overwriting it item by item as ArduPilot does.
    pub keep_on_failure: bool,
    /// Answer downloads from the stored mission even while an upload is in progress (ArduPilot
    /// says DENIED; a strict test vehicle does not).
    pub(crate) list_during_upload: bool,
}

impl Default for MissionServerConfig {
    fn default() -> Self {
        MissionServerConfig {
            capacity: 1000,
            item_timeout: Duration::from_millis(250),
            retries: 5,
            keep_on_failure: false,
            list_during_upload: false,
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
    /// The list of the last upload completed.
    pub last_completed: Option<List>,
}

#[derive(Debug, Clone)]
struct Receiving {
    system: u8,
    component: u8,
    list: List,
    /// The first and last seq of this transfer (0 and count - 1 for a whole upload).
    first: u16,
    last: u16,
    /// The next seq expected.
    next: u16,
    /// Items held back until the transfer completes (fence, or `keep_on_failure`).
    held: Option<Vec<MissionItem>>,
    sends: u32,
    resend_at: Instant,
}

/// The mission protocol component of the simulated vehicle.
#[derive(Debug)]
pub(crate) struct MissionServer {
    cfg: MissionServerConfig,
    /// The autopilot whose answers it gives ([`Personality`]: PX4 requests with
    /// MISSION_REQUEST_INT, refuses by its own item rule, reads back in the `_INT` frames, reports
    /// a checksum, stores at most 64 fence items and 32 rally points).
    personality: Personality,
    receiving: Option<Receiving>,
    /// The last completed upload: (system, component, list, last seq), to answer a repeated last
    /// item.
    completed: Option<(u8, u8, List, Option<u16>)>,
    stats: MissionStats,
}

fn sender(from: &MavHeader) -> Option<(u8, u8)> {
    u8::try_from(from.system_id)
        .ok()
        .map(|s| (s, from.component_id))
}

fn ack(to: (u8, u8), result: MavMissionResult, mission_type: MavMissionType) -> MavMessage {
    ack_with(to, result, mission_type, 0)
}

fn ack_with(
    to: (u8, u8),
    result: MavMissionResult,
    mission_type: MavMissionType,
    opaque_id: u32,
) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.0,
        target_component: to.1,
        mavtype: result,
        mission_type,
        opaque_id,
    })
}

fn list_of(t: MavMissionType) -> Option<List> {
    match t {
        MavMissionType::MAV_MISSION_TYPE_MISSION => Some(List::Mission),
        MavMissionType::MAV_MISSION_TYPE_FENCE => Some(List::Fence),
        MavMissionType::MAV_MISSION_TYPE_RALLY => Some(List::Rally),
        _ => None,
    }
}

fn type_of(list: List) -> MavMissionType {
    match list {
        List::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
        List::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
        List::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
    }
}

/// The fence item commands (MAV_CMD_NAV_FENCE_*).
const FENCE_RETURN_POINT: u16 = 5000;
const FENCE_POLYGON_INCLUSION: u16 = 5001;
const FENCE_POLYGON_EXCLUSION: u16 = 5002;
const FENCE_CIRCLE_INCLUSION: u16 = 5003;
const FENCE_CIRCLE_EXCLUSION: u16 = 5004;
const RALLY_POINT: u16 = 5100;

fn check_position(item: &MissionItem) -> Result<(), MavMissionResult> {
    if !(-90.0..=90.0).contains(&item.lat_deg) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
    }
    if !(-180.0..=180.0).contains(&item.lon_deg) {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y);
    }
    if !item.alt_m.is_finite() {
        return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7);
    }
    Ok(())
}

/// Checks an item as PX4 does before storing it ([`crate::mission::px4::refused`]: the frame,
/// then the command), then as ArduCopter does.
fn validate_px4(list: List, item: &MissionItem) -> Result<(), MavMissionResult> {
    use crate::mission::px4::Unsupported;
    if list == List::Mission {
        match crate::mission::px4::refused(item).first() {
            Some(Unsupported::Frame(_)) => {
                return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
            }
            Some(Unsupported::Command(_)) => return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED),
            None => {}
        }
    }
    validate(list, item)
}

/// Checks an item as ArduCopter does before storing it: the command first (one it does not know
/// is UNSUPPORTED), then, for commands stored with a location, the frame and the position.
fn validate(list: List, item: &MissionItem) -> Result<(), MavMissionResult> {
    let command = item.command.0;
    match list {
        List::Mission => {
            if MavCmd::from_u16(command).is_none() || (5000..=5100).contains(&command) {
                return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
            }
            let located = command < 100 || matches!(command, 179 | 189 | 195 | 201);
            if located {
                // MAV_FRAME_MISSION (2) is taken as absolute, as ArduPilot does.
                if !matches!(item.frame.0, 0 | 2 | 3 | 5 | 6 | 10 | 11) {
                    return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
                }
                check_position(item)?;
            } else if MavFrame::from_u8(item.frame.0).is_none() {
                return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
            }
            Ok(())
        }
        List::Fence => {
            if !(FENCE_RETURN_POINT..=FENCE_CIRCLE_EXCLUSION).contains(&command) {
                return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
            }
            // MissionItemProtocol_Fence: GLOBAL, RELATIVE_ALT, TERRAIN_ALT and their INT twins.
            if !matches!(item.frame.0, 0 | 3 | 5 | 6 | 10 | 11) {
                return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
            }
            if !item.params[0].is_finite() {
                return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1);
            }
            if (FENCE_POLYGON_INCLUSION..=FENCE_POLYGON_EXCLUSION).contains(&command)
                && item.params[0] > 255.0
            {
                return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1);
            }
            check_position(item)
        }
        List::Rally => {
            if command != RALLY_POINT {
                return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
            }
            // ArduPilot 4.5+ keeps the altitude frame in RallyLocation::alt_frame.
            if !matches!(item.frame.0, 0 | 3 | 5 | 6 | 10 | 11) {
                return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
            }
            // RallyLocation::alt is an int16_t of metres.
            if !(f32::from(i16::MIN)..=f32::from(i16::MAX)).contains(&item.alt_m) {
                return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7);
            }
            check_position(item)
        }
    }
}

/// What ArduPilot keeps of a fence or rally item (the mission is kept as received): a fence item
/// its type, position and param 1 (vertex count as a `uint8_t`, or radius), reported in frame 0
/// at altitude 0 (`MissionItemProtocol_Fence::get_item_as_mission_item`); a rally point its
/// position, frame and altitude truncated to whole metres (`RallyLocation`), no params.
fn stored_as_ardupilot(list: List, item: MissionItem) -> MissionItem {
    match list {
        List::Mission => item,
        List::Fence => {
            let p1 = match item.command.0 {
                FENCE_POLYGON_INCLUSION | FENCE_POLYGON_EXCLUSION => {
                    f32::from(item.params[0] as u8)
                }
                FENCE_CIRCLE_INCLUSION | FENCE_CIRCLE_EXCLUSION => item.params[0],
                _ => 0.0,
            };
            MissionItem {
                frame: crate::mission::Frame::GLOBAL,
                params: [p1, 0.0, 0.0, 0.0],
                alt_m: 0.0,
                ..item
            }
        }
        List::Rally => MissionItem {
            frame: item.frame.canonical(),
            params: [0.0; 4],
            alt_m: item.alt_m.trunc(),
            ..item
        },
    }
}

/// ArduPilot's check of a complete fence: polygons of at least 3 vertices, each vertex naming
/// its polygon's vertex count, exactly that many vertices in a row; circles with a positive
/// radius.
fn validate_fence(items: &[MissionItem]) -> Result<(), String> {
    let mut i = 0;
    while i < items.len() {
        let item = &items[i];
        match item.command.0 {
            FENCE_POLYGON_INCLUSION | FENCE_POLYGON_EXCLUSION => {
                let n = item.params[0];
                if !(n.is_finite() && n >= 3.0 && n.fract() == 0.0) {
                    return Err(format!(
                        "fence item {i}: a polygon needs at least 3 vertices, param 1 says {n}"
                    ));
                }
                let n = n as usize;
                let run = items[i..]
                    .iter()
                    .take(n)
                    .take_while(|v| v.command == item.command && v.params[0] == item.params[0])
                    .count();
                if run != n {
                    return Err(format!(
                        "fence item {i}: a polygon of {n} vertices has only {run} in a row"
                    ));
                }
                i += n;
            }
            FENCE_CIRCLE_INCLUSION | FENCE_CIRCLE_EXCLUSION => {
                if !(item.params[0].is_finite() && item.params[0] > 0.0) {
                    return Err(format!("fence item {i}: a circle needs a positive radius"));
                }
                i += 1;
            }
            _ => i += 1,
        }
    }
    Ok(())
}

impl MissionServer {
    /// A server answering as `personality`, with no transfer in progress.
    pub(super) fn new(cfg: MissionServerConfig, personality: Personality) -> MissionServer {
        MissionServer {
            cfg,
            personality,
            receiving: None,
            completed: None,
            stats: MissionStats::default(),
        }
    }

    /// The counters.
    pub(crate) fn stats(&self) -> MissionStats {
        self.stats
    }

    /// Whether an upload is in progress.
    #[cfg(test)]
    fn is_receiving(&self) -> bool {
        self.receiving.is_some()
    }

    /// Asks for item `seq` with the legacy MISSION_REQUEST, as ArduPilot does for every list
    /// (MissionItemProtocol's queued_request_send; it takes MISSION_ITEM_INT answers all the
    /// same): seen on ArduCopter 4.7 SITL by tests/sitl_sim_diff.rs; PX4 asks with
    /// MISSION_REQUEST_INT.
    #[allow(deprecated)]
    fn request(&self, ctx: &mut Ctx<'_>, to: (u8, u8), list: List, seq: u16) {
        if self.personality == Personality::Px4 {
            ctx.send(MavMessage::MISSION_REQUEST_INT(
                mavlink::dialects::ardupilotmega::MISSION_REQUEST_INT_DATA {
                    seq,
                    target_system: to.0,
                    target_component: to.1,
                    mission_type: type_of(list),
                },
            ));
            return;
        }
        ctx.send(MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: to.0,
            target_component: to.1,
            mission_type: type_of(list),
        }));
    }

    /// A transfer from `from` is refused if another ground station's upload is in progress.
    fn busy_with_other(&self, from: (u8, u8)) -> bool {
        self.receiving
            .as_ref()
            .is_some_and(|r| (r.system, r.component) != from)
    }

    fn fail(&mut self, ctx: &mut Ctx<'_>, to: (u8, u8), list: List, result: MavMissionResult) {
        self.receiving = None;
        self.stats.uploads_failed += 1;
        ctx.send(ack(to, result, type_of(list)));
    }

    fn start(
        &mut self,
        ctx: &mut Ctx<'_>,
        from: (u8, u8),
        list: List,
        (first, last): (u16, u16),
        partial: bool,
    ) {
        let held = if list == List::Fence && partial {
            // A partial fence update edits a copy of the stored fence, written whole at the end
            // (MissionItemProtocol_Fence::allocate_update_resources, complete).
            Some(ctx.store.list(List::Fence).to_vec())
        } else {
            (list == List::Fence || self.double_buffered()).then(Vec::new)
        };
        self.receiving = Some(Receiving {
            system: from.0,
            component: from.1,
            list,
            first,
            last,
            next: first,
            held,
            sends: 1,
            resend_at: ctx.now + self.cfg.item_timeout,
        });
        self.request(ctx, from, list, first);
    }

    fn on_count(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), list: List, count: u16) {
        let t = type_of(list);
        if self.busy_with_other(from) {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_DENIED, t));
            return;
        }
        // The same ground station may restart its upload.
        self.receiving = None;
        if count > self.capacity(list) {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_NO_SPACE, t));
            return;
        }
        if count == 0 {
            ctx.store.clear_list(list);
            self.accept(ctx, from, list, None);
            return;
        }
        if list != List::Fence && !self.double_buffered() {
            // ArduPilot: the new count applies at once; items are then overwritten one by one.
            ctx.store.truncate(list, usize::from(count));
        }
        self.start(ctx, from, list, (0, count - 1), false);
    }

    fn on_partial(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), list: List, start: i16, end: i16) {
        let t = type_of(list);
        if self.busy_with_other(from) {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_DENIED, t));
            return;
        }
        let len = ctx.store.list(list).len();
        let (Ok(first), Ok(last)) = (u16::try_from(start), u16::try_from(end)) else {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_ERROR, t));
            return;
        };
        // The fence's partial update only replaces stored items (ArduPilot allocates the
        // stored count); the other lists may also append one at the end.
        let end = if list == List::Fence {
            len.saturating_sub(1)
        } else {
            len
        };
        if (list == List::Fence && len == 0)
            || usize::from(first) > end
            || usize::from(last) > end
            || last < first
        {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_ERROR, t));
            return;
        }
        self.receiving = None;
        self.start(ctx, from, list, (first, last), true);
    }

    fn on_item(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), list: List, item: MissionItem) {
        let t = type_of(list);
        let Some(rx) = self.receiving.as_mut() else {
            // After a completed upload, the ground station may send the last item again because
            // our ACK was lost: ACK it again.
            if let Some((s, c, l, Some(last))) = self.completed {
                if (s, c) == from && l == list && item.seq == last {
                    ctx.send(ack(from, MavMissionResult::MAV_MISSION_ACCEPTED, t));
                }
            }
            return;
        };
        if (rx.system, rx.component) != from {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_DENIED, t));
            return;
        }
        if rx.list != list || item.seq != rx.next {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, t));
            return;
        }
        let valid = match self.personality {
            Personality::Ardupilot => validate(list, &item),
            Personality::Px4 => validate_px4(list, &item),
        };
        if let Err(result) = valid {
            return self.fail(ctx, from, list, result);
        }
        let item = stored_as_ardupilot(list, item);
        match rx.held.as_mut() {
            Some(held) => match held.get_mut(usize::from(item.seq)) {
                Some(slot) if list == List::Fence => *slot = item,
                _ => held.push(item),
            },
            None => {
                if !ctx.store.write(list, item) {
                    return self.fail(ctx, from, list, MavMissionResult::MAV_MISSION_ERROR);
                }
            }
        }
        self.stats.items_received += 1;
        rx.next += 1;
        if rx.next <= rx.last {
            rx.sends = 1;
            rx.resend_at = ctx.now + self.cfg.item_timeout;
            let next = rx.next;
            self.request(ctx, from, list, next);
            return;
        }
        let Some(done) = self.receiving.take() else {
            return;
        };
        if let Some(held) = done.held {
            if list == List::Fence {
                if let Err(why) = validate_fence(&held) {
                    tracing::info!(%why, "sim: fence refused");
                    self.stats.uploads_failed += 1;
                    ctx.send(ack(from, MavMissionResult::MAV_MISSION_ERROR, t));
                    return;
                }
            }
            if done.first == 0 || list == List::Fence {
                ctx.store.replace_list(list, held);
            } else {
                for item in held {
                    ctx.store.write(list, item);
                }
            }
        }
        self.accept(ctx, from, list, Some(done.last));
    }

    /// An upload of `list` from `from` is stored: remember it (a repeated last item, `last`, is
    /// acknowledged again), count it and answer ACCEPTED with the list's checksum.
    fn accept(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), list: List, last: Option<u16>) {
        self.completed = Some((from.0, from.1, list, last));
        self.stats.uploads_completed += 1;
        self.stats.last_completed = Some(list);
        let id = self.checksum(ctx, list);
        ctx.send(ack_with(
            from,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            type_of(list),
            id,
        ));
    }

    /// Most items of `list` it stores: the configured capacity; for PX4 also its fence and rally
    /// slots.
    fn capacity(&self, list: List) -> u16 {
        use crate::mission::fence::px4::{MAX_FENCE_ITEMS, MAX_RALLY_POINTS};
        let slots = match (self.personality, list) {
            (Personality::Px4, List::Fence) => MAX_FENCE_ITEMS,
            (Personality::Px4, List::Rally) => MAX_RALLY_POINTS,
            _ => usize::from(u16::MAX),
        };
        self.cfg
            .capacity
            .min(u16::try_from(slots).unwrap_or(u16::MAX))
    }

    /// Whether a failed upload keeps the whole old list: `keep_on_failure`, and always for PX4,
    /// whose storage is double-buffered.
    fn double_buffered(&self) -> bool {
        self.cfg.keep_on_failure || self.personality == Personality::Px4
    }

    /// The list's checksum as the vehicle reports it (`opaque_id`): PX4's, 0 for ArduPilot.
    fn checksum(&self, ctx: &Ctx<'_>, list: List) -> u32 {
        match self.personality {
            Personality::Ardupilot => 0,
            Personality::Px4 => personality::checksum(ctx.store.list(list)),
        }
    }

    fn downloads_refused(&self) -> bool {
        self.receiving.is_some() && !self.cfg.list_during_upload
    }

    fn on_request_list(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), list: List) {
        if self.downloads_refused() {
            ctx.send(ack(
                from,
                MavMissionResult::MAV_MISSION_DENIED,
                type_of(list),
            ));
            return;
        }
        ctx.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: ctx.store.list(list).len() as u16,
            target_system: from.0,
            target_component: from.1,
            mission_type: type_of(list),
            opaque_id: self.checksum(ctx, list),
        }));
    }

    #[allow(deprecated)] // The legacy MISSION_ITEM answers the legacy MISSION_REQUEST.
    fn on_request_item(
        &mut self,
        ctx: &mut Ctx<'_>,
        from: (u8, u8),
        list: List,
        seq: u16,
        legacy: bool,
    ) {
        let t = type_of(list);
        if self.downloads_refused() {
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_DENIED, t));
            return;
        }
        let Some(stored) = ctx.store.list(list).get(usize::from(seq)) else {
            // As ArduPilot: the count first, "to educate the GCS on the actual size of the
            // mission" (MissionItemProtocol::handle_mission_request_int), then the error.
            let count = u16::try_from(ctx.store.list(list).len()).unwrap_or(u16::MAX);
            ctx.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: from.0,
                target_component: from.1,
                mission_type: t,
                ..Default::default()
            }));
            ctx.send(ack(from, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, t));
            return;
        };
        // As ArduPilot reports items: autocontinue 1 in the mission (0 in the fence and rally
        // lists, whose items it sends zero-initialised: checked on ArduCopter 4.7 SITL), current
        // only on the current item.
        let item = MissionItem {
            autocontinue: list == List::Mission,
            current: list == List::Mission && ctx.store.current() == Some(seq),
            ..stored.clone()
        };
        let item = match self.personality {
            Personality::Ardupilot => item,
            Personality::Px4 => personality::px4_reported(item),
        };
        let answer = if legacy {
            item_to_legacy(&item, from.0, from.1).map(|mut d: MISSION_ITEM_DATA| {
                d.mission_type = t;
                MavMessage::MISSION_ITEM(d)
            })
        } else {
            item_to_mavlink(&item, from.0, from.1).map(|mut d| {
                d.mission_type = t;
                MavMessage::MISSION_ITEM_INT(d)
            })
        };
        match answer {
            Ok(msg) => {
                self.stats.items_sent += 1;
                ctx.send(msg);
            }
            // Stored items passed validation, so they encode again; keep the protocol answer
            // honest anyway.
            Err(_) => ctx.send(ack(from, MavMissionResult::MAV_MISSION_ERROR, t)),
        }
    }

    fn on_clear(&mut self, ctx: &mut Ctx<'_>, from: (u8, u8), list: List) {
        // ArduPilot refuses to clear in the middle of an upload.
        if self.receiving.is_some() {
            ctx.send(ack(
                from,
                MavMissionResult::MAV_MISSION_ERROR,
                type_of(list),
            ));
            return;
        }
        ctx.store.clear_list(list);
        ctx.send(ack(
            from,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            type_of(list),
        ));
    }

    /// An item the dialect cannot represent (its command or frame is unknown), decoded from the
    /// raw message: refused as ArduPilot refuses it, not ignored.
    fn on_raw_item(&mut self, ctx: &mut Ctx<'_>, from: &MavHeader, raw: &RawItem) {
        let Some(who) = sender(from) else {
            return;
        };
        if !for_vehicle(ctx, raw.target_system, raw.target_component) {
            return;
        }
        let list = match raw.mission_type {
            0 => List::Mission,
            1 => List::Fence,
            2 => List::Rally,
            other => {
                tracing::debug!(mission_type = other, "sim: item of an unknown mission type");
                return;
            }
        };
        self.on_item(ctx, who, list, raw.item.clone());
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
            MavMessage::MISSION_WRITE_PARTIAL_LIST(m) => {
                (m.target_system, m.target_component, m.mission_type)
            }
            _ => return,
        };
        if !for_vehicle(ctx, addressing.0, addressing.1) {
            return;
        }
        let Some(list) = list_of(addressing.2) else {
            ctx.send(ack(
                who,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                addressing.2,
            ));
            return;
        };
        match msg {
            MavMessage::MISSION_COUNT(m) => self.on_count(ctx, who, list, m.count),
            MavMessage::MISSION_ITEM_INT(m) => self.on_item(ctx, who, list, item_from_mavlink(m)),
            MavMessage::MISSION_ITEM(m) => self.on_item(ctx, who, list, item_from_legacy(m)),
            MavMessage::MISSION_REQUEST_LIST(_) => self.on_request_list(ctx, who, list),
            MavMessage::MISSION_REQUEST_INT(m) => {
                self.on_request_item(ctx, who, list, m.seq, false)
            }
            MavMessage::MISSION_REQUEST(m) => self.on_request_item(ctx, who, list, m.seq, true),
            MavMessage::MISSION_CLEAR_ALL(_) => self.on_clear(ctx, who, list),
            MavMessage::MISSION_WRITE_PARTIAL_LIST(m) => {
                self.on_partial(ctx, who, list, m.start_index, m.end_index)
            }
            _ => {}
        }
    }

    fn handle_item(&mut self, ctx: &mut Ctx<'_>, from: &MavHeader, item: &RawItem) {
        self.on_raw_item(ctx, from, item);
    }

    fn tick(&mut self, ctx: &mut Ctx<'_>) {
        let Some(rx) = self.receiving.as_mut() else {
            return;
        };
        if ctx.now < rx.resend_at {
            return;
        }
        let to = (rx.system, rx.component);
        let list = rx.list;
        if rx.sends > self.cfg.retries {
            return self.fail(
                ctx,
                to,
                list,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            );
        }
        rx.sends += 1;
        rx.resend_at = ctx.now + self.cfg.item_timeout;
        let next = rx.next;
        self.stats.re_requests += 1;
        self.request(ctx, to, list, next);
    }

    fn deadline(&self) -> Option<Instant> {
        self.receiving.as_ref().map(|r| r.resend_at)
    }
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;

    use mavlink::dialects::ardupilotmega::{
        MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
    };

    use super::*;
    use crate::link::convert::RawItem;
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
                server: MissionServer::new(cfg, Personality::Ardupilot),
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
        fn feed_raw(&mut self, raw: &RawItem) -> Vec<MavMessage> {
            let mut ctx = Ctx {
                now: self.now,
                system: 1,
                component: 1,
                store: &mut self.store,
                out: &mut self.out,
            };
            self.server.handle_item(&mut ctx, &gcs_header(), raw);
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

    #[allow(deprecated)]
    fn request_of(out: &[MavMessage]) -> Option<u16> {
        out.iter().find_map(|m| match m {
            MavMessage::MISSION_REQUEST(r) => Some(r.seq),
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
    fn re_requests_then_cancels_leaving_what_was_written() {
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

    fn typed_count(n: u16, t: MavMissionType) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: t,
            opaque_id: 0,
        })
    }

    fn typed_item(item: &MissionItem, t: MavMissionType) -> MavMessage {
        let mut d: MISSION_ITEM_INT_DATA = item_to_mavlink(item, 1, 1).unwrap();
        d.mission_type = t;
        MavMessage::MISSION_ITEM_INT(d)
    }

    fn upload(b: &mut Bench, items: &[MissionItem]) -> Option<MavMissionResult> {
        b.feed(count(items.len() as u16));
        let mut last = None;
        for seq in 0..items.len() as u16 {
            last = ack_of(&b.feed(item(items, seq)));
        }
        last
    }

    #[test]
    fn count_truncates_and_items_overwrite_one_by_one_unless_keep_on_failure() {
        let old = mission(6);
        let mut new = mission(4);
        for i in &mut new {
            i.alt_m += 100.0;
        }
        for keep in [false, true] {
            let mut b = Bench::new(MissionServerConfig {
                keep_on_failure: keep,
                ..Default::default()
            });
            assert_eq!(
                upload(&mut b, &old),
                Some(MavMissionResult::MAV_MISSION_ACCEPTED)
            );
            // A 4-item upload that dies after 2 items.
            b.feed(count(4));
            b.feed(item(&new, 0));
            b.feed(item(&new, 1));
            loop {
                b.now = b.server.deadline().unwrap();
                if ack_of(&b.tick()).is_some() {
                    break;
                }
            }
            let stored = b.store.items();
            if keep {
                assert_eq!(stored.len(), 6);
                assert_eq!(stored[1].alt_m, old[1].alt_m);
            } else {
                // ArduPilot: cut to 4 at MISSION_COUNT, items 0 and 1 new, 2 and 3 old.
                assert_eq!(stored.len(), 4);
                assert_eq!(stored[1].alt_m, new[1].alt_m);
                assert_eq!(stored[2].alt_m, old[2].alt_m);
            }
        }
    }

    #[test]
    fn write_partial_list_replaces_items_and_may_append_one() {
        let mut b = Bench::new(MissionServerConfig::default());
        let items = mission(4);
        upload(&mut b, &items);
        let partial = |start: i16, end: i16| {
            MavMessage::MISSION_WRITE_PARTIAL_LIST(
                mavlink::dialects::ardupilotmega::MISSION_WRITE_PARTIAL_LIST_DATA {
                    target_system: 1,
                    target_component: 1,
                    start_index: start,
                    end_index: end,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                },
            )
        };
        assert_eq!(
            ack_of(&b.feed(partial(2, 9))),
            Some(MavMissionResult::MAV_MISSION_ERROR)
        );
        assert_eq!(
            ack_of(&b.feed(partial(3, 2))),
            Some(MavMissionResult::MAV_MISSION_ERROR)
        );
        let mut longer = mission(5);
        longer[2].alt_m = 321.0;
        assert_eq!(request_of(&b.feed(partial(2, 4))), Some(2));
        assert_eq!(request_of(&b.feed(item(&longer, 2))), Some(3));
        assert_eq!(request_of(&b.feed(item(&longer, 3))), Some(4));
        assert_eq!(
            ack_of(&b.feed(item(&longer, 4))),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        assert_eq!(b.store.len(), 5);
        assert_eq!(b.store.items()[2].alt_m, 321.0);
        assert_eq!(b.store.items()[1].alt_m, items[1].alt_m);
    }

    #[test]
    #[allow(deprecated)]
    fn legacy_requests_get_legacy_items_as_ardupilot_reports_them() {
        let mut b = Bench::new(MissionServerConfig::default());
        let mut items = mission(3);
        items[2].autocontinue = false;
        upload(&mut b, &items);
        let legacy =
            MavMessage::MISSION_REQUEST(mavlink::dialects::ardupilotmega::MISSION_REQUEST_DATA {
                seq: 2,
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            });
        let out = b.feed(legacy);
        let [MavMessage::MISSION_ITEM(i)] = &out[..] else {
            panic!("expected MISSION_ITEM, got {out:?}");
        };
        assert_eq!(i.seq, 2);
        assert!((f64::from(i.x) - items[2].lat_deg).abs() < 1e-5);
        // ArduPilot reports autocontinue 1, and no current item until one is set.
        assert_eq!((i.autocontinue, i.current), (1, 0));
    }

    #[test]
    fn unknown_commands_and_frames_get_arducopters_answers() {
        let mut b = Bench::new(MissionServerConfig::default());
        let items = mission(3);
        for (command, frame, expected) in [
            (65_000, 3, MavMissionResult::MAV_MISSION_UNSUPPORTED),
            (16, 99, MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME),
        ] {
            b.feed(count(3));
            b.feed(item(&items, 0));
            let mut odd = items[1].clone();
            odd.command = crate::mission::Command(command);
            odd.frame = crate::mission::Frame(frame);
            let raw = RawItem {
                item: odd,
                target_system: 1,
                target_component: 1,
                mission_type: 0,
                int: true,
            };
            assert_eq!(ack_of(&b.feed_raw(&raw)), Some(expected));
            assert!(!b.server.is_receiving());
        }
    }

    #[test]
    fn fences_are_stored_served_and_checked_like_ardupilot() {
        let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let vertex = |seq: u16, n: f32| MissionItem {
            seq,
            frame: crate::mission::Frame::GLOBAL,
            command: crate::mission::Command(FENCE_POLYGON_EXCLUSION),
            current: false,
            autocontinue: true,
            params: [n, 0.0, 0.0, 0.0],
            lat_deg: 46.5 + f64::from(seq) * 1e-3,
            lon_deg: 8.25 + f64::from(seq % 2) * 1e-3,
            alt_m: 0.0,
        };
        let mut b = Bench::new(MissionServerConfig::default());
        // A 4-vertex exclusion polygon: accepted, then served back.
        b.feed(typed_count(4, fence));
        let mut last = None;
        for seq in 0..4 {
            last = ack_of(&b.feed(typed_item(&vertex(seq, 4.0), fence)));
        }
        assert_eq!(last, Some(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert_eq!(b.store.list(List::Fence).len(), 4);
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: fence,
        });
        assert!(
            matches!(&b.feed(list)[..], [MavMessage::MISSION_COUNT(c)] if c.count == 4 && c.mission_type == fence)
        );
        // Three vertices that claim a polygon of 4: refused, the old fence kept.
        b.feed(typed_count(3, fence));
        for seq in 0..3 {
            last = ack_of(&b.feed(typed_item(&vertex(seq, 4.0), fence)));
        }
        assert_eq!(last, Some(MavMissionResult::MAV_MISSION_ERROR));
        assert_eq!(b.store.list(List::Fence).len(), 4);
        assert!(validate_fence(&[vertex(0, 2.0), vertex(1, 2.0)]).is_err());
        // A waypoint is no fence item; the mission is untouched.
        b.feed(typed_count(1, fence));
        let mut wp = mission(2)[1].clone();
        wp.seq = 0;
        assert_eq!(
            ack_of(&b.feed(typed_item(&wp, fence))),
            Some(MavMissionResult::MAV_MISSION_UNSUPPORTED)
        );
        assert_eq!(b.store.len(), 1);
    }

    #[test]
    fn rally_points_are_stored_and_served() {
        let rally = MavMissionType::MAV_MISSION_TYPE_RALLY;
        let mut b = Bench::new(MissionServerConfig::default());
        let mut point = mission(2)[1].clone();
        point.seq = 0;
        point.command = crate::mission::Command(RALLY_POINT);
        b.feed(typed_count(1, rally));
        assert_eq!(
            ack_of(&b.feed(typed_item(&point, rally))),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        assert_eq!(b.store.list(List::Rally).len(), 1);
        let req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 1,
            target_component: 1,
            mission_type: rally,
        });
        assert!(
            matches!(&b.feed(req)[..], [MavMessage::MISSION_ITEM_INT(i)] if i.mission_type == rally)
        );
    }

    #[test]
    fn partial_fence_and_rally_updates_are_served_as_ardupilot_serves_them() {
        use crate::link::testutil::{fence, rally};
        let fence_t = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let rally_t = MavMissionType::MAV_MISSION_TYPE_RALLY;
        let partial = |start: i16, end: i16, t: MavMissionType| {
            MavMessage::MISSION_WRITE_PARTIAL_LIST(
                mavlink::dialects::ardupilotmega::MISSION_WRITE_PARTIAL_LIST_DATA {
                    start_index: start,
                    end_index: end,
                    target_system: 1,
                    target_component: 1,
                    mission_type: t,
                },
            )
        };
        let mut b = Bench::new(MissionServerConfig::default());
        // Nothing stored yet: a partial fence update has nothing to edit.
        assert_eq!(
            ack_of(&b.feed(partial(0, 0, fence_t))),
            Some(MavMissionResult::MAV_MISSION_ERROR)
        );
        let items = fence();
        b.feed(typed_count(items.len() as u16, fence_t));
        for i in &items {
            b.feed(typed_item(i, fence_t));
        }
        assert_eq!(b.store.list(List::Fence).len(), 9);
        // Move the circle (seq 7) and the return point (seq 8): the rest stays.
        let mut moved = items.clone();
        moved[7].lat_deg += 1e-3;
        moved[8].lon_deg += 1e-3;
        assert_eq!(request_of(&b.feed(partial(7, 8, fence_t))), Some(7));
        assert_eq!(request_of(&b.feed(typed_item(&moved[7], fence_t))), Some(8));
        assert_eq!(
            ack_of(&b.feed(typed_item(&moved[8], fence_t))),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        let stored = b.store.list(List::Fence);
        assert_eq!(stored.len(), 9);
        assert_eq!(
            (stored[7].lat_deg, stored[8].lon_deg),
            (moved[7].lat_deg, moved[8].lon_deg)
        );
        assert_eq!(stored[0].lat_deg, items[0].lat_deg);
        // Appending is not a fence edit; breaking a polygon is refused whole.
        assert_eq!(
            ack_of(&b.feed(partial(9, 9, fence_t))),
            Some(MavMissionResult::MAV_MISSION_ERROR)
        );
        let mut broken = items[1].clone();
        broken.params[0] = 3.0;
        b.feed(partial(1, 1, fence_t));
        assert_eq!(
            ack_of(&b.feed(typed_item(&broken, fence_t))),
            Some(MavMissionResult::MAV_MISSION_ERROR)
        );
        assert_eq!(b.store.list(List::Fence)[1].params[0], 4.0);
        // Rally points: replace one, append one.
        let points = rally();
        b.feed(typed_count(2, rally_t));
        for p in &points {
            b.feed(typed_item(p, rally_t));
        }
        let mut third = points[1].clone();
        third.seq = 2;
        third.alt_m = 70.0;
        assert_eq!(request_of(&b.feed(partial(2, 2, rally_t))), Some(2));
        assert_eq!(
            ack_of(&b.feed(typed_item(&third, rally_t))),
            Some(MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        assert_eq!(b.store.list(List::Rally).len(), 3);
        assert_eq!(b.store.list(List::Rally)[2].alt_m, 70.0);
        assert_eq!(b.store.len(), 1, "the mission is untouched");
    }
}
