//! The flying sim's journal: what the vehicle did, in order (mode changes, the item it flies,
//! items reached, STATUSTEXTs, mission transfers begun and ended), for `antplan sim --fly` to
//! print and for tests to check the order of events that a ground station's link would see only
//! in part (a mode held for 50 ms between two heartbeats, a restart it never reports).

use std::collections::VecDeque;

/// Entries kept: the oldest go first beyond this (a long flight must not grow without bound).
const KEPT: usize = 10_000;

/// A bounded, numbered list of events.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Journal {
    entries: VecDeque<String>,
    /// Number of the first entry kept (entries dropped so far).
    first: u64,
}

impl Journal {
    /// Appends an event.
    pub(crate) fn push(&mut self, entry: impl Into<String>) {
        if self.entries.len() >= KEPT {
            self.entries.pop_front();
            self.first += 1;
        }
        self.entries.push_back(entry.into());
    }

    /// Number of events so far, dropped ones included.
    pub fn total(&self) -> u64 {
        self.first + self.entries.len() as u64
    }

    /// The events numbered `from` and later that are still kept.
    pub fn since(&self, from: u64) -> impl Iterator<Item = &str> {
        let skip = usize::try_from(from.saturating_sub(self.first)).unwrap_or(usize::MAX);
        self.entries.iter().skip(skip).map(String::as_str)
    }
}

/// Where a journal shows a mission written while the vehicle flew AUTO: a MISSION_COUNT
/// received in AUTO, AUTO entered before the transfer's MISSION_ACK, or ArduCopter's "Auto
/// mission changed" text. Empty when every mission transfer happened out of AUTO. `entries` are
/// the journal's lines in order (as [`Journal::since`] yields them, or `antplan sim --fly`'s
/// `flight: ` lines without the prefix).
pub fn writes_in_auto<'a>(entries: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut in_auto = false;
    let mut transfer = false;
    let mut found = Vec::new();
    for (n, e) in entries.into_iter().enumerate() {
        if let Some(mode) = e.strip_prefix("mode ") {
            in_auto = mode.ends_with(", AUTO");
            if in_auto && transfer {
                found.push(format!(
                    "entry {n}: AUTO entered before the transfer's MISSION_ACK"
                ));
            }
        } else if e.starts_with("mission count ") {
            transfer = true;
            if in_auto {
                found.push(format!("entry {n}: {e} received in AUTO"));
            }
        } else if e.starts_with("mission ack ") {
            transfer = false;
        } else if e.starts_with("statustext Auto mission changed") {
            found.push(format!("entry {n}: {e}"));
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_transfer_in_auto_or_auto_during_one_is_found() {
        let safe = [
            "mode armed, AUTO",
            "mode armed, GUIDED",
            "mission count 5",
            "mission ack MAV_MISSION_ACCEPTED",
            "mode armed, AUTO",
        ];
        assert!(writes_in_auto(safe).is_empty());
        let today = [
            "mode armed, AUTO",
            "mission count 5",
            "mission ack MAV_MISSION_ACCEPTED",
        ];
        assert_eq!(writes_in_auto(today).len(), 1);
        let early = ["mode armed, GUIDED", "mission count 5", "mode armed, AUTO"];
        assert_eq!(writes_in_auto(early).len(), 1);
        let restarted = ["statustext Auto mission changed, restarted command"];
        assert_eq!(writes_in_auto(restarted).len(), 1);
    }

    #[test]
    fn keeps_the_newest_entries_numbered_from_the_start() {
        let mut j = Journal::default();
        for i in 0..KEPT + 5 {
            j.push(format!("e{i}"));
        }
        assert_eq!(j.total(), (KEPT + 5) as u64);
        assert_eq!(j.since(0).next(), Some("e5"));
        let last: Vec<_> = j.since((KEPT + 3) as u64).collect();
        assert_eq!(last, ["e10003", "e10004"]);
    }
}
