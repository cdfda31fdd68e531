//! An outcome edited in the app and not saved yet (a draft per session file and pick), and
//! how long a failed save waits before it is tried again.

use crate::formats::session::{Outcome, OutcomeField, OutcomePatch, Pick};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long typing must pause before the text is saved.
pub const SAVE_PAUSE: Duration = Duration::from_millis(500);

/// How long after a first failed save the draft is tried again (doubling up to
/// [`LONGEST_RETRY`]).
const FIRST_RETRY: Duration = Duration::from_secs(1);
const LONGEST_RETRY: Duration = Duration::from_secs(30);

/// An outcome edited and not saved yet.
#[derive(Clone, Debug)]
pub(crate) struct Draft {
    /// The session file it belongs to (the view may have moved on).
    pub(super) session_file: PathBuf,
    /// The target, or its attempt at the frame shown when the edit began.
    pub(super) pick: Pick,
    /// The outcome as it was when the edit began (or as last saved).
    pub(super) base: Outcome,
    pub(super) edited: Outcome,
    /// When it is to be saved: once typing pauses, or the retry after a failed save.
    pub(super) due: Instant,
    /// Counts its edits: a save answers for the edit it started at.
    pub(super) edit: u64,
    /// The edit a save in flight saves, and the outcome it saves.
    pub(super) saving: Option<(u64, Outcome)>,
    /// Failed saves in a row.
    pub(super) failures: u32,
}

impl Draft {
    pub(super) fn is(&self, session_file: &Path, pick: &Pick) -> bool {
        self.session_file == session_file && &self.pick == pick
    }

    /// The fields to save: what changed from the base, stamped with who and when.
    pub(super) fn patch(&self) -> OutcomePatch {
        let mut patch = OutcomePatch::between(&self.base, &self.edited);
        patch
            .fields
            .retain(|(field, _)| !matches!(field, OutcomeField::By | OutcomeField::At));
        patch
    }
}

/// The wait before the next try after `failures` failed saves in a row.
pub(super) fn retry_after(failures: u32) -> Duration {
    FIRST_RETRY
        .saturating_mul(1 << failures.saturating_sub(1).min(5))
        .min(LONGEST_RETRY)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn app_label_retries_back_off_to_a_ceiling() {
        let waits: Vec<u64> = (1..=8).map(|n| retry_after(n).as_secs()).collect();
        assert_eq!(waits, [1, 2, 4, 8, 16, 30, 30, 30]);
        assert_eq!(retry_after(u32::MAX), LONGEST_RETRY);
    }
}
