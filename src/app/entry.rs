//! One line of the session list: what it opens, its outcome badges, and every pick it holds
//! (its targets and a bag's attempts) with its outcome and cause tag, for sorting,
//! filtering and going from failure to failure.

use crate::formats::session::{Pick, Session, StageOutcome};
use std::path::PathBuf;

/// What a session entry is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EntryKind {
    Session,
    /// A cloud file opened alone: no session to save labels or parameters into.
    Cloud,
}

/// One line of the session list.
#[derive(Clone, Debug)]
pub struct Entry {
    pub path: PathBuf,
    pub name: String,
    pub kind: EntryKind,
    /// Per target: its id and the outcome of stages 1, 2, 3 and the whole pick.
    pub badges: Vec<(String, [StageOutcome; 4])>,
    /// Every pick of the session: its targets (in the session's order), then its bag's
    /// attempts (by frame), each with its outcome.
    pub picks: Vec<PickSummary>,
    /// Per target, which of the three stages had no obstacle to move in the plan last
    /// shown for it (learnt when the entry is shown; empty before).
    pub no_obstacle: Vec<(String, [bool; 3])>,
    /// Why it could not be opened, once it failed to.
    pub problem: Option<String>,
}

impl Entry {
    /// An entry of `kind` at `path`, its picks and badges read from `session` when given.
    pub fn new(path: PathBuf, name: String, kind: EntryKind, session: Option<&Session>) -> Entry {
        Entry {
            path,
            name,
            kind,
            badges: session.map(badges_of).unwrap_or_default(),
            picks: session.map(picks_of).unwrap_or_default(),
            no_obstacle: Vec::new(),
            problem: None,
        }
    }

    /// Whether stage `stage` (0, 1, 2) of target `id` had nothing to move, as last shown.
    pub fn had_no_obstacle(&self, id: &str, stage: usize) -> bool {
        self.no_obstacle
            .iter()
            .find(|(target, _)| target == id)
            .and_then(|(_, stages)| stages.get(stage).copied())
            .unwrap_or(false)
    }
}

/// One pick of a session (a target, or an attempt in its bag) and what it was labelled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PickSummary {
    pub pick: Pick,
    /// The attempt's header stamp, when it has one (it finds the frame in a trimmed bag).
    pub stamp_ns: Option<u64>,
    /// The target's place among the session's targets (`usize::MAX`: not one of them).
    pub target_order: usize,
    /// Stages 1, 2, 3 and the whole pick.
    pub outcomes: [StageOutcome; 4],
    pub cause_tag: String,
}

impl PickSummary {
    /// Labelled a failure: at some stage, or as a whole.
    pub fn is_failure(&self) -> bool {
        self.outcomes.contains(&StageOutcome::Failure)
    }

    /// Where it sorts within its session: targets first in the session's order, then
    /// attempts by frame and target.
    pub fn order_key(&self) -> (u8, usize, usize, &str) {
        match &self.pick {
            Pick::Target(id) => (0, 0, self.target_order, id),
            Pick::Attempt { frame, target } => (1, *frame, self.target_order, target),
        }
    }
}

fn stages_of(outcome: &crate::formats::session::Outcome) -> [StageOutcome; 4] {
    [
        outcome.horizontal,
        outcome.vertical,
        outcome.drag,
        outcome.whole,
    ]
}

/// Per target: its id and the outcome of stages 1, 2, 3 and the whole pick.
pub(super) fn badges_of(session: &Session) -> Vec<(String, [StageOutcome; 4])> {
    session
        .targets
        .iter()
        .map(|target| {
            let outcome = target.outcome.clone().unwrap_or_default();
            (target.id.clone(), stages_of(&outcome))
        })
        .collect()
}

/// Every pick of `session`, in order (see [`PickSummary::order_key`]).
pub(super) fn picks_of(session: &Session) -> Vec<PickSummary> {
    let order_of = |id: &str| {
        session
            .targets
            .iter()
            .position(|t| t.id == id)
            .unwrap_or(usize::MAX)
    };
    let mut picks: Vec<PickSummary> = session
        .targets
        .iter()
        .enumerate()
        .map(|(order, target)| {
            let outcome = target.outcome.clone().unwrap_or_default();
            PickSummary {
                pick: Pick::Target(target.id.clone()),
                stamp_ns: None,
                target_order: order,
                outcomes: stages_of(&outcome),
                cause_tag: outcome.cause_tag,
            }
        })
        .collect();
    let mut attempts: Vec<PickSummary> = session
        .attempts
        .iter()
        .map(|attempt| {
            let outcome = attempt.outcome.clone().unwrap_or_default();
            PickSummary {
                pick: Pick::Attempt {
                    frame: attempt.frame,
                    target: attempt.target.clone(),
                },
                stamp_ns: attempt.stamp_ns,
                target_order: order_of(&attempt.target),
                outcomes: stages_of(&outcome),
                cause_tag: outcome.cause_tag,
            }
        })
        .collect();
    attempts.sort_by(|a, b| a.order_key().cmp(&b.order_key()));
    picks.extend(attempts);
    picks
}

/// What a badge shows for one stage (or the whole pick).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Badge {
    Success,
    Failure,
    /// Not labelled.
    Unknown,
    /// Not labelled, and the stage had no obstacle to move in the plan shown.
    NoObstacle,
}

impl Badge {
    pub fn as_str(self) -> &'static str {
        match self {
            Badge::Success => "success",
            Badge::Failure => "failure",
            Badge::Unknown => "unknown (not labelled)",
            Badge::NoObstacle => "no obstacle (not labelled)",
        }
    }
}

impl Entry {
    /// Target `id`'s badges: stages 1, 2, 3, then the whole pick. A label always shows; an
    /// unlabelled stage with nothing to move shows as "no obstacle".
    pub fn target_badges(&self, id: &str, outcomes: &[StageOutcome; 4]) -> [Badge; 4] {
        let mut badges = [Badge::Unknown; 4];
        for (index, (badge, outcome)) in badges.iter_mut().zip(outcomes).enumerate() {
            *badge = match outcome {
                StageOutcome::Success => Badge::Success,
                StageOutcome::Failure => Badge::Failure,
                StageOutcome::Unknown if index < 3 && self.had_no_obstacle(id, index) => {
                    Badge::NoObstacle
                }
                StageOutcome::Unknown => Badge::Unknown,
            };
        }
        badges
    }
}
