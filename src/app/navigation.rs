//! Moving through the session list as shown: the next or previous entry, and the next or
//! previous failure over the shown entries' picks, a bag's attempts included (wrapping at
//! either end). Going to a pick in another entry or at another frame of a bag loads it, then
//! selects its target.

use super::list_order::{
    ListOrder, Place, Position, failures, no_obstacle_in, shown_entries, step_failure,
};
use super::workbench::Workbench;
use crate::formats::session::Pick;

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

    /// Goes to the first failure of the list as shown (wherever the view is now); says so
    /// when there is none.
    pub fn go_to_first_failure(&mut self) {
        let shown = self.shown_entries();
        let first = failures(&self.entries, &shown, self.list.filter.cause_tag.as_deref())
            .into_iter()
            .next();
        match first {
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
    use crate::app::entry::{Entry, PickSummary};
    use crate::app::list_order::*;
    use crate::formats::session::StageOutcome;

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
