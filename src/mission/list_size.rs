//! How many items one of a vehicle's lists (the mission, the fence, the rally points) can hold,
//! and the numbering of a list's items: MAVLink's MISSION_COUNT announces a list's length in a
//! `u16`, and every item carries its `u16` seq. A longer list cannot be sent, and a count or seq
//! cut to 16 bits would number another list than the one meant, so every list is sized here once,
//! before any file is written or any byte goes to a vehicle.

use crate::mission::MissionItem;

/// Most items of one list: the largest count a `u16` holds (seq 0 ..= 65 534).
const MAX_LIST_ITEMS: usize = u16::MAX as usize;

/// A list longer than MAVLink can count.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "the {list} would have {count} items, more than the {MAX_LIST_ITEMS} a MAVLink list can hold"
)]
pub struct ListTooLong {
    /// Which list: "mission", "fence", "rally point list".
    pub(crate) list: &'static str,
    /// How many items it would have.
    pub(crate) count: usize,
}

/// The MISSION_COUNT of a `list` of `count` items, or why there is none.
pub fn list_count(list: &'static str, count: usize) -> Result<u16, ListTooLong> {
    u16::try_from(count).map_err(|_| ListTooLong { list, count })
}

/// Numbers `items` seq 0, 1, 2, ... as the `list`'s items, once its length is known to fit.
pub(crate) fn number_items(
    list: &'static str,
    items: &mut [MissionItem],
) -> Result<(), ListTooLong> {
    list_count(list, items.len())?;
    for (seq, item) in (0..=u16::MAX).zip(items.iter_mut()) {
        item.seq = seq;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_list_of_65535_items_fits_and_one_more_does_not() {
        assert_eq!(list_count("fence", MAX_LIST_ITEMS), Ok(65_535));
        let e = list_count("fence", MAX_LIST_ITEMS + 1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the fence would have 65536 items, more than the 65535 a MAVLink list can hold"
        );
    }

    #[test]
    fn numbering_refuses_before_touching_any_item() {
        let item = MissionItem::home(0.0, 0.0, 0.0);
        let mut items = vec![item; MAX_LIST_ITEMS + 1];
        items[3].seq = 77;
        assert!(number_items("mission", &mut items).is_err());
        assert_eq!(items[3].seq, 77);
        items.pop();
        number_items("mission", &mut items).unwrap();
        assert_eq!(items[65_534].seq, 65_534);
        assert_eq!(items[3].seq, 3);
    }
}
