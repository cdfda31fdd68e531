//! Outcome labels in the app: an edit becomes a draft, saved at once for a choice (a stage's
//! outcome, the cause tag) and when typing pauses for text (cause, note), on focus loss, on a
//! session switch and on exit. A save goes through the session store: under the session's
//! lock, into the file as it is now, only the fields this edit changed; so a label written
//! meanwhile by `pushdrag label` or another window is kept, and shown.

use super::retune::Redo;
use super::viewer_log::LogParts;
use super::workbench::Workbench;
use crate::formats::session::{Outcome, OutcomeField, OutcomePatch, Pick};
use crate::perception::pipeline::{TargetSource, target_outside_cloud};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long typing must pause before the text is saved.
pub const SAVE_PAUSE: Duration = Duration::from_millis(500);

/// How long after a failed save the draft is tried again.
const RETRY_AFTER: Duration = Duration::from_secs(5);

/// An outcome edited and not saved yet.
pub(crate) struct Draft {
    /// The session file it belongs to (the view may have moved on).
    session_file: PathBuf,
    /// The target, or its attempt at the frame shown when the edit began.
    pick: Pick,
    /// The outcome as it was when the edit began.
    base: Outcome,
    edited: Outcome,
    last_edit: Instant,
}

impl Workbench {
    /// What a target's label is at the frame shown: its attempt there when one is marked,
    /// else the target.
    pub fn pick_of(&self, target_id: &str) -> Pick {
        match &self.view {
            Some(view) => view.pick_here(target_id),
            None => Pick::Target(target_id.to_owned()),
        }
    }

    /// The outcome the panel shows for a target (at the frame shown): the one being edited,
    /// else the saved one.
    pub fn shown_outcome(&self, target_id: &str) -> Outcome {
        let Some(view) = &self.view else {
            return Outcome::default();
        };
        let pick = self.pick_of(target_id);
        match &self.draft {
            Some(draft)
                if draft.pick == pick
                    && view
                        .session
                        .as_ref()
                        .is_some_and(|s| s.file() == draft.session_file) =>
            {
                draft.edited.clone()
            }
            _ => view.pick_outcome(&pick),
        }
    }

    /// Whether an edit waits to be saved.
    pub fn has_unsaved_outcome(&self) -> bool {
        self.draft.is_some()
    }

    /// Edits a target's outcome; `typing`: text typed, saved once typing pauses, else saved
    /// now.
    pub fn edit_outcome(&mut self, target_id: &str, outcome: Outcome, typing: bool) {
        self.edit_outcome_at(target_id, outcome, typing, Instant::now());
    }

    /// [`Workbench::edit_outcome`] at a given moment (tests replay a typist's timing).
    pub fn edit_outcome_at(
        &mut self,
        target_id: &str,
        outcome: Outcome,
        typing: bool,
        now: Instant,
    ) {
        let Some(session_file) = self
            .view
            .as_ref()
            .and_then(|v| v.session.as_ref())
            .map(|s| s.file())
        else {
            self.error("error: a cloud opened alone has no session to label");
            return;
        };
        let pick = self.pick_of(target_id);
        let same = self
            .draft
            .as_ref()
            .is_some_and(|d| d.pick == pick && d.session_file == session_file);
        if !same {
            self.flush_outcome();
        }
        match &mut self.draft {
            Some(draft) if same => {
                draft.edited = outcome;
                draft.last_edit = now;
            }
            _ => {
                let base = self
                    .view
                    .as_ref()
                    .map(|v| v.pick_outcome(&pick))
                    .unwrap_or_default();
                self.draft = Some(Draft {
                    session_file,
                    pick,
                    base,
                    edited: outcome,
                    last_edit: now,
                });
            }
        }
        if !typing {
            self.flush_outcome();
        }
    }

    /// Records a target's outcome and saves it at once (a choice, not typing).
    pub fn set_outcome(&mut self, target_id: &str, outcome: Outcome) {
        self.edit_outcome(target_id, outcome, false);
    }

    /// How long until the draft is due to be saved (for the window's repaint timer).
    pub fn outcome_due_in(&self, now: Instant) -> Option<Duration> {
        self.draft
            .as_ref()
            .map(|d| (d.last_edit + SAVE_PAUSE).saturating_duration_since(now))
    }

    /// Saves the draft when typing has paused long enough; returns whether it saved.
    pub fn flush_outcome_if_due(&mut self, now: Instant) -> bool {
        if self.outcome_due_in(now).is_some_and(|left| left.is_zero()) {
            self.flush_outcome();
            return true;
        }
        false
    }

    /// Saves the draft now: its changed fields, stamped with who and when, merged into the
    /// session file as it is on disk. On failure the draft (the typed text) stays.
    pub fn flush_outcome(&mut self) {
        let Some(draft) = self.draft.take() else {
            return;
        };
        let mut patch = OutcomePatch::between(&draft.base, &draft.edited);
        patch
            .fields
            .retain(|(field, _)| !matches!(field, OutcomeField::By | OutcomeField::At));
        if patch.is_empty() {
            return;
        }
        patch
            .fields
            .push((OutcomeField::By, crate::store::current_user()));
        patch
            .fields
            .push((OutcomeField::At, crate::store::now_rfc3339()));
        let result = crate::store::edit_session(&draft.session_file, |session| {
            session.apply_pick_patch(&draft.pick, &patch)
        });
        match result {
            Ok((saved, _)) => {
                let started = Instant::now();
                if let Some(view) = &mut self.view
                    && view
                        .session
                        .as_ref()
                        .is_some_and(|s| s.file() == draft.session_file)
                {
                    view.session = Some(saved);
                    self.refresh_badges();
                    self.relog("outcome saved", LogParts::DECISION, None, started);
                }
            }
            Err(error) => {
                // Keep what was typed; try again later rather than on every frame.
                let text = format!("error: the label was not saved: {error}");
                if self.messages.last().is_none_or(|m| m.text != text) {
                    self.error(text);
                }
                self.draft = Some(Draft {
                    last_edit: Instant::now() + RETRY_AFTER,
                    ..draft
                });
            }
        }
    }

    /// Marks (or unmarks) target `target_id` at the frame shown as a pick attempt, with the
    /// frame's stamp, saved at once (under the session's lock, into the file as it is now).
    /// An attempt with an outcome is not unmarked: its label would be lost.
    pub fn mark_attempt(&mut self, target_id: &str, marked: bool) {
        // A draft goes where it was typed before the pick it labels changes.
        self.flush_outcome();
        let Some(view) = &self.view else { return };
        let Some(session) = &view.session else {
            self.error("error: a cloud opened alone has no session to mark attempts in");
            return;
        };
        let (frame, stamp_ns, file) =
            (view.frame, view.frames.stamp_ns(view.frame), session.file());
        // The attempt here is found by its stamp; it is saved under the index it was marked at.
        let saved_frame = view.attempt_here(target_id).map_or(frame, |a| a.frame);
        let result = crate::store::edit_session(&file, |session| {
            if marked {
                return session.add_attempt(frame, stamp_ns, target_id);
            }
            if let Some(attempt) = session.attempt(saved_frame, target_id)
                && attempt.outcome.is_some()
            {
                return Err(crate::formats::FileError::new(
                    &session.file(),
                    format!(
                        "attempt {} is labelled: clear its outcome before unmarking it",
                        attempt.name()
                    ),
                ));
            }
            session.remove_attempt(saved_frame, target_id)
        });
        match result {
            Ok((saved, changed)) => {
                if let Some(view) = &mut self.view {
                    view.session = Some(saved);
                }
                self.refresh_badges();
                self.relog("attempt marked", LogParts::DECISION, None, Instant::now());
                if changed {
                    self.info(format!(
                        "{} target {target_id} at frame {frame} as a pick attempt",
                        if marked { "marked" } else { "unmarked" }
                    ));
                }
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Reads the shown session's labels again from disk (after another writer), keeping a
    /// draft being typed.
    pub fn reload_labels(&mut self) {
        let Some(view) = &mut self.view else { return };
        let Some(session) = &view.session else { return };
        match crate::formats::session::Session::load(&session.file()) {
            Ok(fresh) => {
                let changed =
                    fresh.targets != session.targets || fresh.attempts != session.attempts;
                // Target boxes edited on disk: the view plans the boxes saved now.
                let retarget = (fresh.cloud.is_some() && !fresh.targets.is_empty())
                    .then(|| fresh.target_source())
                    .filter(|source| *source != view.analysis.source);
                let refused = match &retarget {
                    Some(TargetSource::Given(targets)) => {
                        target_outside_cloud(&view.analysis.cloud_in_roi, targets)
                            .map(|message| format!("error: {}: {message}", fresh.file().display()))
                    }
                    _ => None,
                };
                view.session = Some(fresh);
                match (refused, retarget) {
                    (Some(text), _) => {
                        // Checked every few seconds: say it once.
                        if self.messages.last().is_none_or(|m| m.text != text) {
                            self.error(text);
                        }
                    }
                    (None, Some(source)) => {
                        view.analysis.source = source;
                        self.refresh_badges();
                        self.start_retune(Redo::Targets, Instant::now());
                        return;
                    }
                    (None, None) => {}
                }
                if changed {
                    self.refresh_badges();
                    self.relog(
                        "labels read again",
                        LogParts::DECISION,
                        None,
                        Instant::now(),
                    );
                }
            }
            Err(error) => {
                let text = format!("error: {error}");
                // Checked every few seconds: say a broken file once.
                if self.messages.last().is_none_or(|m| m.text != text) {
                    self.error(text);
                }
            }
        }
    }
}
