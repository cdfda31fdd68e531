//! The session list's order (sorted and filtered by outcome and cause tag) and the failures
//! over the shown entries' picks, a bag's attempts included, as plain functions of the
//! entries: what [`super::navigation`] walks.

use super::entry::{Entry, PickSummary};
use crate::formats::session::{Pick, StageOutcome};

/// Which of a plan's three stages had no obstacle to move: no push (layer 4 clear), a
/// straight rise (layers 2-3 clear), no drag (layer 1's `C_C` clear).
pub fn no_obstacle_in(plan: &crate::planner::Plan) -> [bool; 3] {
    use crate::planner::{DragStrategy, HorizontalStrategy, VerticalStrategy};
    [
        plan.horizontal.strategy == HorizontalStrategy::None,
        plan.vertical.strategy == VerticalStrategy::Straight,
        plan.drag.strategy == DragStrategy::None,
    ]
}

/// How the list is sorted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ListSort {
    /// As the folder lists them (by folder name).
    #[default]
    AsListed,
    /// Entries with a failure first, then those with unlabelled picks, then the rest.
    Outcome,
    /// By the first cause tag of their picks (untagged last).
    CauseTag,
}

impl ListSort {
    pub const ALL: [ListSort; 3] = [ListSort::AsListed, ListSort::Outcome, ListSort::CauseTag];

    pub fn as_str(self) -> &'static str {
        match self {
            ListSort::AsListed => "as listed",
            ListSort::Outcome => "failures first",
            ListSort::CauseTag => "cause tag",
        }
    }
}

/// Which entries the list shows: those with a pick labelled `outcome` (failure: at some
/// stage or as a whole; success and unknown: as a whole), and with `cause_tag`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ListFilter {
    pub outcome: Option<StageOutcome>,
    pub cause_tag: Option<String>,
}

/// The list's order and filter.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ListOrder {
    pub sort: ListSort,
    pub filter: ListFilter,
}

fn pick_matches(pick: &PickSummary, filter: &ListFilter) -> bool {
    let outcome = match filter.outcome {
        None => true,
        Some(StageOutcome::Failure) => pick.is_failure(),
        Some(whole) => pick.outcomes[3] == whole && !pick.is_failure(),
    };
    outcome
        && filter
            .cause_tag
            .as_ref()
            .is_none_or(|tag| pick.cause_tag == *tag)
}

/// Whether the filter shows `entry` (an entry that failed to open is always shown).
pub fn shows(filter: &ListFilter, entry: &Entry) -> bool {
    if *filter == ListFilter::default() || entry.problem.is_some() {
        return true;
    }
    entry.picks.iter().any(|pick| pick_matches(pick, filter))
}

/// An entry's rank when sorted by outcome: 0 with a failure, 1 with an unlabelled pick
/// (or none), 2 all labelled successes.
fn outcome_rank(entry: &Entry) -> u8 {
    if entry.picks.iter().any(PickSummary::is_failure) {
        0
    } else if entry.picks.is_empty()
        || entry
            .picks
            .iter()
            .any(|p| p.outcomes[3] == StageOutcome::Unknown)
    {
        1
    } else {
        2
    }
}

/// The first cause tag of an entry's picks, when one has one.
fn first_cause_tag(entry: &Entry) -> Option<&str> {
    entry
        .picks
        .iter()
        .map(|p| p.cause_tag.as_str())
        .filter(|tag| !tag.is_empty())
        .min()
}

/// The indices of `entries` the list shows, in the order it shows them (a stable sort: ties
/// keep the folder's order).
pub fn shown_entries(entries: &[Entry], order: &ListOrder) -> Vec<usize> {
    let mut shown: Vec<usize> = (0..entries.len())
        .filter(|&i| shows(&order.filter, &entries[i]))
        .collect();
    match order.sort {
        ListSort::AsListed => {}
        ListSort::Outcome => shown.sort_by_key(|&i| outcome_rank(&entries[i])),
        ListSort::CauseTag => shown.sort_by_key(|&i| {
            let tag = first_cause_tag(&entries[i]);
            (tag.is_none(), tag.map(str::to_owned))
        }),
    }
    shown
}

/// Every cause tag the entries' picks carry, sorted, once each.
pub fn cause_tags(entries: &[Entry]) -> Vec<String> {
    let mut tags: Vec<String> = entries
        .iter()
        .flat_map(|e| &e.picks)
        .map(|p| p.cause_tag.clone())
        .filter(|tag| !tag.is_empty())
        .collect();
    tags.sort();
    tags.dedup();
    tags
}

/// A pick of an entry of the list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Place {
    pub entry: usize,
    pub pick: Pick,
    /// The attempt's stamp, when it has one.
    pub stamp_ns: Option<u64>,
}

/// Where a place sorts: its entry's rank in the list shown, then its pick's order (see
/// [`PickSummary::order_key`]).
type PlaceKey = (usize, (u8, usize, usize, String));

/// The failures among the shown entries' picks, in the list's order (see
/// [`PickSummary::order_key`] within an entry); only those with `cause_tag` when given.
pub fn failures(entries: &[Entry], shown: &[usize], cause_tag: Option<&str>) -> Vec<Place> {
    shown
        .iter()
        .filter_map(|&index| entries.get(index).map(|entry| (index, entry)))
        .flat_map(|(index, entry)| {
            entry
                .picks
                .iter()
                .filter(move |p| p.is_failure() && cause_tag.is_none_or(|tag| p.cause_tag == tag))
                .map(move |p| Place {
                    entry: index,
                    pick: p.pick.clone(),
                    stamp_ns: p.stamp_ns,
                })
        })
        .collect()
}

/// Where the operator is: the entry shown and the pick shown in it (its selected target,
/// or its attempt at the frame shown).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Position {
    pub entry: usize,
    pub pick: Option<Pick>,
}

fn pick_key(entries: &[Entry], entry: usize, pick: &Pick) -> (u8, usize, usize, String) {
    let target_order = entries
        .get(entry)
        .and_then(|e| {
            e.picks
                .iter()
                .find(|p| p.pick.target() == pick.target())
                .map(|p| p.target_order)
        })
        .unwrap_or(usize::MAX);
    // As [`PickSummary::order_key`] orders an entry's picks.
    match pick {
        Pick::Target(id) => (0, 0, target_order, id.clone()),
        Pick::Attempt { frame, target } => (1, *frame, target_order, target.clone()),
    }
}

/// The failure after (`forward`) or before `from` among `places` (from [`failures`] over
/// `shown`), wrapping round at either end; the first (or last) when `from` is not in the
/// list shown. None when there is no failure.
pub fn step_failure<'a>(
    entries: &[Entry],
    shown: &[usize],
    places: &'a [Place],
    from: Option<&Position>,
    forward: bool,
) -> Option<&'a Place> {
    let rank = |entry: usize| shown.iter().position(|&i| i == entry);
    let key_of = |place: &Place| -> Option<PlaceKey> {
        Some((
            rank(place.entry)?,
            pick_key(entries, place.entry, &place.pick),
        ))
    };
    let from_key: Option<PlaceKey> = from.and_then(|position| {
        let rank = rank(position.entry)?;
        Some(match &position.pick {
            Some(pick) => (rank, pick_key(entries, position.entry, pick)),
            // Before the entry's first pick.
            None => (rank, (0, 0, 0, String::new())),
        })
    });
    let Some(from_key) = from_key else {
        return if forward {
            places.first()
        } else {
            places.last()
        };
    };
    if forward {
        places
            .iter()
            .find(|place| key_of(place).is_some_and(|key| key > from_key))
            .or_else(|| places.first())
    } else {
        places
            .iter()
            .rev()
            .find(|place| key_of(place).is_some_and(|key| key < from_key))
            .or_else(|| places.last())
    }
}
