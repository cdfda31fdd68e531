//! The workbench's side of the recovery file (see [`super::recovery_file`]): offering it when
//! a session opens, applying or discarding it, and writing one when the app closes with labels
//! not saved.

use super::disk::DiskJob;
use super::draft::Draft;
use super::recovery_file::{Exit, RecoveredLabel, RecoveryOffer, write_recovery};
use super::workbench::Workbench;
use std::path::PathBuf;
use std::time::{Duration, Instant};

impl Workbench {
    /// The recovery file found beside the session shown, for the panel to offer.
    pub fn recovery_offer(&self) -> Option<&RecoveryOffer> {
        self.recovery.as_ref()
    }

    /// Applies the recovery file's labels: each becomes a draft saved at once (a pick typed
    /// again since keeps what was typed); the file goes once the session holds them all.
    pub fn apply_recovery(&mut self) {
        let Some(offer) = self.recovery.take() else {
            return;
        };
        if self.shown_session_file().as_deref() != Some(offer.session_file.as_path()) {
            return;
        }
        let now = Instant::now();
        for label in &offer.labels {
            if self
                .drafts
                .iter()
                .any(|d| d.session_file == offer.session_file && d.pick == label.pick)
            {
                continue;
            }
            let base = self
                .view
                .as_ref()
                .map(|v| v.pick_outcome(&label.pick))
                .unwrap_or_default();
            let mut edited = base.clone();
            for (field, value) in &label.patch.fields {
                edited.set(*field, value).ok();
            }
            self.drafts.push(Draft {
                session_file: offer.session_file.clone(),
                pick: label.pick.clone(),
                base,
                edited,
                due: now,
                edit: 0,
                saving: None,
                failures: 0,
            });
        }
        self.flush_outcome();
        self.info(format!(
            "applied {} label(s) from {}",
            offer.labels.len(),
            offer.file.display()
        ));
        self.runtime.disk.send(DiskJob::RemoveRecovery {
            file: offer.file,
            text: offer.text,
            once_held: Some((offer.session_file, offer.labels)),
        });
    }

    /// Discards the recovery file offered (removed while it holds what was offered).
    pub fn discard_recovery(&mut self) {
        let Some(offer) = self.recovery.take() else {
            return;
        };
        self.runtime.disk.send(DiskJob::RemoveRecovery {
            file: offer.file,
            text: offer.text,
            once_held: None,
        });
    }

    /// Closing the app: every draft is handed to the disk worker, which gets `patience` to
    /// answer; what is still not saved then is kept in a recovery file beside its session
    /// (and said, in the messages and the answer), and the worker starts nothing more.
    pub fn exit(&mut self, patience: Duration) -> Exit {
        self.flush_outcome();
        self.wait_for_saves(patience);
        self.runtime.disk.stop();
        let mut exit = Exit::default();
        let mut files: Vec<PathBuf> = self.drafts.iter().map(|d| d.session_file.clone()).collect();
        files.sort();
        files.dedup();
        for session_file in files {
            let labels: Vec<RecoveredLabel> = self
                .drafts
                .iter()
                .filter(|d| d.session_file == session_file)
                .map(|d| RecoveredLabel {
                    pick: d.pick.clone(),
                    patch: d.patch(),
                })
                .filter(|label| !label.patch.is_empty())
                .collect();
            if labels.is_empty() {
                continue;
            }
            match write_recovery(&session_file, &labels) {
                Ok(file) => {
                    self.error(format!(
                        "error: {} label(s) of {} could not be saved: kept in {} (offered when \
                         the session is opened again)",
                        labels.len(),
                        session_file.display(),
                        file.display()
                    ));
                    exit.kept_in.push((file, labels.len()));
                }
                Err(error) => {
                    let text = format!(
                        "error: {} label(s) could not be saved nor kept: {error}",
                        labels.len()
                    );
                    self.error(text.clone());
                    exit.errors.push(text);
                }
            }
        }
        exit
    }
}
