//! The session list as shown (sorted and filtered by outcome and cause tag) and moving
//! through it: the next or previous entry, and the next or previous failure over the shown
//! entries' picks, a bag's attempts included (wrapping at either end). Going to a pick in
//! another entry or at another frame of a bag loads it, then selects its target.

use super::entry::{Entry, PickSummary};
use super::workbench::Workbench;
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

impl Workbench {
    /// The indices of the entries the list shows, in its order.
    pub fn shown_entries(&self) -> Vec<usize> {
        shown_entries(&self.entries, &self.list)
    }

    /// Sorts and filters the list (the entry shown stays shown).
    pub fn set_list_order(&mut self, order: ListOrder) {
        self.list = order;
    }

    /// The entry after (or before) the current one in the list as shown; the first (or
    /// last) when the current one is not shown; none past either end.
    pub(super) fn neighbour_entry(&self, forward: bool) -> Option<usize> {
        let shown = self.shown_entries();
        let Some(at) = self
            .current
            .and_then(|current| shown.iter().position(|&i| i == current))
        else {
            return if forward {
                shown.first().copied()
            } else {
                shown.last().copied()
            };
        };
        if forward {
            shown.get(at + 1).copied()
        } else {
            at.checked_sub(1).and_then(|i| shown.get(i).copied())
        }
    }

    /// Where the operator is now: the entry shown and its pick shown.
    pub fn position(&self) -> Option<Position> {
        let view = self.view.as_ref();
        let entry = view.map(|v| v.entry).or(self.current)?;
        let pick = view
            .filter(|v| v.entry == entry)
            .and_then(|v| v.target().map(|(id, _)| v.pick_here(id)));
        Some(Position { entry, pick })
    }

    /// The failure after (or before) the pick shown, over the list as shown (its cause tag
    /// filter too).
    pub fn failure_from_here(&self, forward: bool) -> Option<Place> {
        let shown = self.shown_entries();
        let places = failures(&self.entries, &shown, self.list.filter.cause_tag.as_deref());
        step_failure(
            &self.entries,
            &shown,
            &places,
            self.position().as_ref(),
            forward,
        )
        .cloned()
    }

    /// Goes to the next (or previous) failure; says so when there is none.
    pub fn go_to_failure(&mut self, forward: bool) {
        match self.failure_from_here(forward) {
            Some(place) => self.go_to(place),
            None => self.info("no failure labelled in the list shown"),
        }
    }

    /// Shows `place`: its entry loaded (at the attempt's frame), or its frame of the bag
    /// shown analysed, then its target selected.
    pub fn go_to(&mut self, place: Place) {
        let frame = match &place.pick {
            Pick::Attempt { frame, .. } => Some(*frame),
            Pick::Target(_) => None,
        };
        let target = place.pick.target().to_owned();
        let same_entry = self.view.as_ref().is_some_and(|v| v.entry == place.entry);
        if !same_entry {
            let Some(entry) = self.entries.get(place.entry).cloned() else {
                return;
            };
            self.flush_outcome();
            self.current = Some(place.entry);
            self.pending_target = Some(target);
            self.start_load(place.entry, entry, frame);
            return;
        }
        let Some(view) = &self.view else { return };
        // The attempt's frame in the bag as it is now (found by its stamp), else its index.
        let frame = match &place.pick {
            Pick::Attempt { frame, target } => {
                let found = view
                    .session
                    .as_ref()
                    .and_then(|s| s.attempt(*frame, target));
                Some(
                    found
                        .and_then(|attempt| view.attempt_place(attempt).frame())
                        .unwrap_or(*frame),
                )
            }
            Pick::Target(_) => None,
        };
        match frame {
            Some(frame) if frame != view.frame => {
                self.pending_target = Some(target);
                self.set_frame(frame);
            }
            _ => self.select_target_id(&target),
        }
    }

    /// Selects the shown frame's target `id`, when it has one.
    pub(super) fn select_target_id(&mut self, id: &str) {
        let index = self
            .view
            .as_ref()
            .and_then(|v| v.analysis.targets.iter().position(|(t, _)| t == id));
        if let Some(index) = index {
            self.select_target(index);
        }
    }

    /// After a load is shown: the target a jump to a failure asked for selected, and the
    /// entry's badges told which stages had no obstacle.
    pub(super) fn after_view_installed(&mut self) {
        if let Some(id) = self.pending_target.take() {
            self.select_target_id(&id);
        }
        let Some(view) = &self.view else { return };
        let no_obstacle: Vec<(String, [bool; 3])> = view
            .analysis
            .targets
            .iter()
            .map(|(id, target)| (id.clone(), no_obstacle_in(&target.plan)))
            .collect();
        if let Some(entry) = self.entries.get_mut(view.entry) {
            entry.no_obstacle = no_obstacle;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::entry::EntryKind;

    fn pick(
        pick: Pick,
        target_order: usize,
        outcomes: [StageOutcome; 4],
        tag: &str,
    ) -> PickSummary {
        PickSummary {
            pick,
            stamp_ns: None,
            target_order,
            outcomes,
            cause_tag: tag.to_owned(),
        }
    }

    const FAILED: [StageOutcome; 4] = [
        StageOutcome::Unknown,
        StageOutcome::Unknown,
        StageOutcome::Failure,
        StageOutcome::Unknown,
    ];
    const SUCCEEDED: [StageOutcome; 4] = [
        StageOutcome::Success,
        StageOutcome::Success,
        StageOutcome::Success,
        StageOutcome::Success,
    ];

    fn entry(name: &str, picks: Vec<PickSummary>) -> Entry {
        Entry {
            picks,
            ..Entry::new(name.into(), name.to_owned(), EntryKind::Session, None)
        }
    }

    fn target(id: &str) -> Pick {
        Pick::Target(id.to_owned())
    }

    fn attempt(frame: usize, id: &str) -> Pick {
        Pick::Attempt {
            frame,
            target: id.to_owned(),
        }
    }

    /// a: target 1 succeeded; b: target 2 failed (stem); c: a bag, attempts at 7 (failed,
    /// leaf-captured) and 3 (failed) and 5 (succeeded), listed out of order.
    fn entries() -> Vec<Entry> {
        vec![
            entry("a", vec![pick(target("1"), 0, SUCCEEDED, "")]),
            entry(
                "b",
                vec![
                    pick(target("1"), 0, SUCCEEDED, ""),
                    pick(target("2"), 1, FAILED, "stem"),
                ],
            ),
            entry(
                "c",
                vec![
                    pick(target("1"), 0, Default::default(), ""),
                    pick(attempt(3, "1"), 0, FAILED, ""),
                    pick(attempt(5, "1"), 0, SUCCEEDED, ""),
                    pick(attempt(7, "1"), 0, FAILED, "leaf-captured"),
                ],
            ),
        ]
    }

    fn walk(
        entries: &[Entry],
        shown: &[usize],
        from: Position,
        forward: bool,
        steps: usize,
    ) -> Vec<(usize, Pick)> {
        let places = failures(entries, shown, None);
        let mut at = from;
        let mut visited = Vec::new();
        for _ in 0..steps {
            let place = step_failure(entries, shown, &places, Some(&at), forward)
                .expect("a failure")
                .clone();
            visited.push((place.entry, place.pick.clone()));
            at = Position {
                entry: place.entry,
                pick: Some(place.pick),
            };
        }
        visited
    }

    #[test]
    fn failures_go_in_list_order_attempts_by_frame_and_wrap() {
        let entries = entries();
        let shown = shown_entries(&entries, &ListOrder::default());
        let from_a = Position {
            entry: 0,
            pick: Some(target("1")),
        };
        assert_eq!(
            walk(&entries, &shown, from_a.clone(), true, 4),
            [
                (1, target("2")),
                (2, attempt(3, "1")),
                (2, attempt(7, "1")),
                (1, target("2")),
            ]
        );
        assert_eq!(
            walk(&entries, &shown, from_a, false, 3),
            [(2, attempt(7, "1")), (2, attempt(3, "1")), (1, target("2")),]
        );
        // From between two failures (the succeeded attempt at 5): the one after it.
        let from_5 = Position {
            entry: 2,
            pick: Some(attempt(5, "1")),
        };
        assert_eq!(
            walk(&entries, &shown, from_5.clone(), true, 1),
            [(2, attempt(7, "1"))]
        );
        assert_eq!(
            walk(&entries, &shown, from_5, false, 1),
            [(2, attempt(3, "1"))]
        );
    }

    #[test]
    fn failures_follow_the_list_as_sorted_and_filtered() {
        let entries = entries();
        // Failures first: b and c keep their order, a goes last.
        let order = ListOrder {
            sort: ListSort::Outcome,
            filter: ListFilter::default(),
        };
        let shown = shown_entries(&entries, &order);
        assert_eq!(shown, [1, 2, 0]);
        // Cause tag first: c (leaf-captured) before b (stem).
        let by_tag = shown_entries(
            &entries,
            &ListOrder {
                sort: ListSort::CauseTag,
                filter: ListFilter::default(),
            },
        );
        assert_eq!(by_tag, [2, 1, 0]);
        let from_a = Position {
            entry: 0,
            pick: None,
        };
        assert_eq!(
            walk(&entries, &by_tag, from_a, true, 3),
            [(2, attempt(3, "1")), (2, attempt(7, "1")), (1, target("2")),],
            "from the last entry, round to the first failure"
        );
        // Filtered to one tag, from an entry the list hides: its one failure.
        let tagged = ListFilter {
            outcome: None,
            cause_tag: Some("leaf-captured".to_owned()),
        };
        let shown = shown_entries(
            &entries,
            &ListOrder {
                sort: ListSort::AsListed,
                filter: tagged.clone(),
            },
        );
        assert_eq!(shown, [2]);
        let places = failures(&entries, &shown, tagged.cause_tag.as_deref());
        assert_eq!(places.len(), 1);
        let hidden = Position {
            entry: 1,
            pick: Some(target("2")),
        };
        assert_eq!(
            step_failure(&entries, &shown, &places, Some(&hidden), true).map(|p| &p.pick),
            Some(&attempt(7, "1"))
        );
        // No failure at all: none.
        let calm = vec![entries[0].clone()];
        let shown = shown_entries(&calm, &ListOrder::default());
        let places = failures(&calm, &shown, None);
        assert!(step_failure(&calm, &shown, &places, None, true).is_none());
    }

    #[test]
    fn the_outcome_filter_reads_stages_and_the_whole_pick() {
        let entries = entries();
        let only = |outcome| {
            shown_entries(
                &entries,
                &ListOrder {
                    sort: ListSort::AsListed,
                    filter: ListFilter {
                        outcome: Some(outcome),
                        cause_tag: None,
                    },
                },
            )
        };
        assert_eq!(
            only(StageOutcome::Failure),
            [1, 2],
            "a stage failure counts"
        );
        assert_eq!(only(StageOutcome::Success), [0, 1, 2]);
        assert_eq!(only(StageOutcome::Unknown), [2], "c's unlabelled target");
    }
}
