//! One line of the session list: what it opens and its outcome badges.

use crate::formats::session::{Session, StageOutcome};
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
    /// Why it could not be opened, once it failed to.
    pub problem: Option<String>,
}

/// Per target: its id and the outcome of stages 1, 2, 3 and the whole pick.
pub(super) fn badges_of(session: &Session) -> Vec<(String, [StageOutcome; 4])> {
    session
        .targets
        .iter()
        .map(|target| {
            let outcome = target.outcome.clone().unwrap_or_default();
            (
                target.id.clone(),
                [
                    outcome.horizontal,
                    outcome.vertical,
                    outcome.drag,
                    outcome.whole,
                ],
            )
        })
        .collect()
}
