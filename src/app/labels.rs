//! Outcome labels in the app: an edit becomes a draft of its own per session file and pick
//! (a target, or its attempt at a frame), saved at once for a choice (a stage's outcome, the
//! cause tag) and when typing pauses for text (cause, note), on focus loss, on a session
//! switch and on exit. A save runs on the disk worker (`disk`), under the session's lock, into
//! the file as it is now, only the fields this edit changed; so a label written meanwhile by
//! `pushdrag label` or another window is kept, and shown. A draft stays until its own save
//! succeeds: a failed save is said once and tried again later (backing off), and a save
//! answered after the draft was edited again leaves the newer edit waiting.

use super::disk::{DiskDone, DiskJob};
use super::draft::{Draft, SAVE_PAUSE, retry_after};
use super::log_parts::LogParts;
use super::retune_job::Redo;
use super::workbench::Workbench;
use crate::formats::FileError;
use crate::formats::session::{Outcome, OutcomeField, Pick, Session};
use crate::perception::pipeline::{TargetSource, target_outside_cloud};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

impl Workbench {
    /// The session file of the view, when it shows a session.
    pub(super) fn shown_session_file(&self) -> Option<PathBuf> {
        self.view
            .as_ref()
            .and_then(|v| v.session.as_ref())
            .map(Session::file)
    }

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
        let draft = self
            .shown_session_file()
            .and_then(|file| self.drafts.iter().find(|d| d.is(&file, &pick)));
        match draft {
            Some(draft) => draft.edited.clone(),
            None => view.pick_outcome(&pick),
        }
    }

    /// Whether an edit waits to be saved (in any session).
    pub fn has_unsaved_outcome(&self) -> bool {
        !self.drafts.is_empty()
    }

    /// How many edits wait to be saved (in any session).
    pub fn unsaved_outcomes(&self) -> usize {
        self.drafts.len()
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
        let Some(session_file) = self.shown_session_file() else {
            self.error("error: a cloud opened alone has no session to label");
            return;
        };
        let pick = self.pick_of(target_id);
        let due = if typing { now + SAVE_PAUSE } else { now };
        match self.drafts.iter_mut().find(|d| d.is(&session_file, &pick)) {
            Some(draft) => {
                draft.edited = outcome;
                draft.edit += 1;
                draft.due = due;
            }
            None => {
                let base = self
                    .view
                    .as_ref()
                    .map(|v| v.pick_outcome(&pick))
                    .unwrap_or_default();
                self.drafts.push(Draft {
                    session_file,
                    pick,
                    base,
                    edited: outcome,
                    due,
                    edit: 0,
                    saving: None,
                    failures: 0,
                });
            }
        }
        if !typing {
            self.flush_outcome_if_due(now);
        }
    }

    /// Records a target's outcome and saves it at once (a choice, not typing).
    pub fn set_outcome(&mut self, target_id: &str, outcome: Outcome) {
        self.edit_outcome(target_id, outcome, false);
    }

    /// How long until a draft is due to be saved (for the window's repaint timer).
    pub fn outcome_due_in(&self, now: Instant) -> Option<Duration> {
        self.drafts
            .iter()
            .filter(|d| d.saving.is_none())
            .map(|d| d.due.saturating_duration_since(now))
            .min()
    }

    /// Hands every draft due by `now` (and not being saved) to the disk worker; returns
    /// whether it handed any.
    pub fn flush_outcome_if_due(&mut self, now: Instant) -> bool {
        let due = |d: &Draft| d.saving.is_none() && d.due <= now;
        // Edited back to what is saved: nothing to write.
        self.drafts.retain(|d| !(due(d) && d.patch().is_empty()));
        let mut jobs = Vec::new();
        for draft in self.drafts.iter_mut().filter(|d| due(d)) {
            let mut patch = draft.patch();
            patch
                .fields
                .push((OutcomeField::By, crate::store::current_user()));
            patch
                .fields
                .push((OutcomeField::At, crate::store::now_rfc3339()));
            draft.saving = Some((draft.edit, draft.edited.clone()));
            jobs.push(DiskJob::SaveOutcome {
                session_file: draft.session_file.clone(),
                pick: draft.pick.clone(),
                edit: draft.edit,
                patch,
            });
        }
        let any = !jobs.is_empty();
        for job in jobs {
            self.runtime.disk.send(job);
        }
        any
    }

    /// Saves every draft now (a field lost focus, the session is switched): each is handed
    /// to the disk worker, the failed ones tried again at once.
    pub fn flush_outcome(&mut self) {
        let now = Instant::now();
        for draft in &mut self.drafts {
            draft.due = draft.due.min(now);
        }
        self.flush_outcome_if_due(now);
    }

    /// A save's answer: the draft goes when this save saved its latest edit; a newer edit
    /// stays (based on what was saved); a failure keeps it, said once, tried again later.
    pub(super) fn outcome_saved(
        &mut self,
        session_file: PathBuf,
        pick: Pick,
        edit: u64,
        result: Result<Session, FileError>,
    ) {
        let now = Instant::now();
        let index = self.drafts.iter().position(|d| {
            d.is(&session_file, &pick) && d.saving.as_ref().is_some_and(|s| s.0 == edit)
        });
        match result {
            Ok(saved) => {
                if let Some(index) = index {
                    let draft = &mut self.drafts[index];
                    let (saved_edit, saved_outcome) = draft.saving.take().unwrap_or_default();
                    if draft.edit == saved_edit {
                        self.drafts.remove(index);
                    } else {
                        draft.base = saved_outcome;
                        draft.failures = 0;
                    }
                }
                if self.runtime.saves_failing && self.drafts.iter().all(|d| d.failures == 0) {
                    self.runtime.saves_failing = false;
                    self.info("the labels that could not be saved are saved now");
                }
                self.install_saved_session(saved, "outcome saved");
            }
            Err(error) => {
                if let Some(index) = index {
                    let draft = &mut self.drafts[index];
                    draft.saving = None;
                    draft.failures += 1;
                    draft.due = draft.due.max(now + retry_after(draft.failures));
                }
                // Said once while saves keep failing, not once per retry or per draft.
                if !self.runtime.saves_failing {
                    self.runtime.saves_failing = true;
                    self.error(format!(
                        "error: the label was not saved (kept, tried again): {error}"
                    ));
                }
            }
        }
    }

    /// Puts a session as saved by the worker into the view, when the view shows it; the
    /// badges and the decisions follow once the answers at hand are all in.
    pub(super) fn install_saved_session(&mut self, saved: Session, what: &'static str) {
        let Some(view) = &mut self.view else { return };
        if view
            .session
            .as_ref()
            .is_none_or(|s| s.file() != saved.file())
        {
            return;
        }
        view.session = Some(saved);
        self.runtime.session_generation += 1;
        self.runtime.labels_changed = Some(what);
    }

    /// Shows the labels the disk worker's answers changed: the list's badges and the
    /// decisions, once for however many answers came in together.
    fn show_changed_labels(&mut self) {
        if let Some(what) = self.runtime.labels_changed.take() {
            self.refresh_badges();
            self.relog(what, LogParts::DECISION, None, Instant::now());
        }
    }

    /// Marks (or unmarks) target `target_id` at the frame shown as a pick attempt, with the
    /// frame's stamp, saved on the disk worker (under the session's lock, into the file as it
    /// is now). An attempt with an outcome is not unmarked: its label would be lost.
    pub fn mark_attempt(&mut self, target_id: &str, marked: bool) {
        // Drafts go where they were typed before the pick they label changes (the worker
        // saves in order).
        self.flush_outcome();
        let Some(view) = &self.view else { return };
        let Some(session) = &view.session else {
            self.error("error: a cloud opened alone has no session to mark attempts in");
            return;
        };
        let job = DiskJob::MarkAttempt {
            session_file: session.file(),
            frame: view.frame,
            stamp_ns: view.frames.stamp_ns(view.frame),
            // The attempt here is found by its stamp; it is saved under the index it was
            // marked at.
            saved_frame: view.attempt_here(target_id).map_or(view.frame, |a| a.frame),
            target: target_id.to_owned(),
            marked,
        };
        self.runtime.disk.send(job);
    }

    /// Reads the shown session's labels again from disk (after another writer), on the disk
    /// worker; drafts stay (they are shown over what is read).
    pub fn reload_labels(&mut self) {
        let Some(session_file) = self.shown_session_file() else {
            return;
        };
        if self.runtime.disk.reloading {
            return;
        }
        self.runtime.reload_generation = self.runtime.session_generation;
        self.runtime.disk.send(DiskJob::Reload { session_file });
    }

    /// Installs what the disk worker did; returns whether anything changed.
    pub(super) fn install_disk(&mut self, done: DiskDone) -> bool {
        match done {
            DiskDone::OutcomeSaved {
                session_file,
                pick,
                edit,
                result,
            } => self.outcome_saved(session_file, pick, edit, result),
            DiskDone::AttemptMarked {
                frame,
                target,
                marked,
                result,
                ..
            } => match result {
                Ok((saved, changed)) => {
                    self.install_saved_session(saved, "attempt marked");
                    if changed {
                        self.info(format!(
                            "{} target {target} at frame {frame} as a pick attempt",
                            if marked { "marked" } else { "unmarked" }
                        ));
                    }
                }
                Err(error) => self.error(format!("error: {error}")),
            },
            DiskDone::ParamsSaved {
                params,
                filter,
                result,
            } => self.params_saved(params, filter, result),
            DiskDone::Reloaded {
                session_file,
                result,
            } => self.labels_reloaded(&session_file, result),
            DiskDone::Report { result } => self.report_written(result),
            DiskDone::RecoveryRemoved { result } => {
                if let Err(error) = result {
                    self.error(format!("error: {error}"));
                }
            }
        }
        true
    }

    /// A reload's answer, installed only when the view still shows that session and nothing
    /// newer was installed since it was asked for.
    fn labels_reloaded(&mut self, session_file: &Path, result: Result<Session, FileError>) {
        if self.shown_session_file().as_deref() != Some(session_file)
            || self.runtime.reload_generation != self.runtime.session_generation
        {
            return;
        }
        match result {
            Ok(fresh) => {
                let Some(session) = self.view.as_mut().and_then(|v| v.session.as_mut()) else {
                    return;
                };
                let changed =
                    fresh.targets != session.targets || fresh.attempts != session.attempts;
                // Target boxes edited on disk: the view plans the boxes saved now.
                let Some(view) = self.view.as_mut() else {
                    return;
                };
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
                        if let Some(view) = self.view.as_mut() {
                            view.analysis.source = source;
                        }
                        self.refresh_badges();
                        self.start_retune(Redo::Targets, Instant::now());
                        return;
                    }
                    (None, None) => {}
                }
                if changed {
                    self.runtime.labels_changed = Some("labels read again");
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

    /// Takes what the disk worker finished; returns whether anything changed.
    pub(super) fn poll_disk(&mut self) -> bool {
        let mut changed = false;
        while let Some(done) = self.runtime.disk.take(Duration::ZERO) {
            changed |= self.install_disk(done);
        }
        self.show_changed_labels();
        changed
    }

    /// Whether the disk worker has jobs not answered yet (saves, a reload, a bug report).
    pub fn disk_busy(&self) -> bool {
        self.runtime.disk.in_flight > 0
    }

    /// Waits (at most `timeout`) until the disk worker has answered every job asked of it
    /// (saves, reloads, bug reports), installing the answers; returns whether none is left.
    pub fn wait_for_saves(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        self.flush_outcome_if_due(Instant::now());
        while self.runtime.disk.in_flight > 0 {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                self.show_changed_labels();
                self.follow_up();
                return false;
            }
            if let Some(done) = self.runtime.disk.take(left) {
                self.install_disk(done);
            }
        }
        self.show_changed_labels();
        self.follow_up();
        true
    }
}
