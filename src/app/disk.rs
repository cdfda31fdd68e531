//! The app's disk worker: label and parameter saves (the session's lock wait, the write, the
//! fsync), marking pick attempts and reading the labels again run on one background thread, in the order they
//! were asked for, so the UI thread never waits on a file. A job carries its inputs and hands
//! back only its result; the workbench installs it only where the user changed nothing
//! meanwhile (see `labels`).

use super::recovery_file::RecoveredLabel;
use crate::formats::FileError;
use crate::formats::session::{OutcomePatch, Pick, Session};
use crate::model::Params;
use crate::perception::hsi::HsiFilter;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Duration;

/// One thing for the worker to do.
pub(super) enum DiskJob {
    /// Merge an outcome's changed fields into the session file as it is on disk.
    SaveOutcome {
        session_file: PathBuf,
        pick: Pick,
        /// Which edit of the draft this saves (a newer edit keeps its draft).
        edit: u64,
        patch: OutcomePatch,
    },
    /// Mark the target at `frame` (stamped `stamp_ns`) as a pick attempt, or unmark the
    /// attempt saved under `saved_frame` (the one found here by its stamp).
    MarkAttempt {
        session_file: PathBuf,
        frame: usize,
        stamp_ns: Option<u64>,
        saved_frame: usize,
        target: String,
        marked: bool,
    },
    /// Save the parameters and HSI filter into the session file as it is on disk.
    SaveParams {
        session_file: PathBuf,
        params: Params,
        filter: HsiFilter,
    },
    /// Read the session's labels again (another writer may have saved).
    Reload { session_file: PathBuf },
    /// Remove a recovery file while it holds `text` (with `once_held`: once the session
    /// file holds those labels).
    RemoveRecovery {
        file: PathBuf,
        text: String,
        once_held: Option<(PathBuf, Vec<RecoveredLabel>)>,
    },
}

/// What a job did.
pub(super) enum DiskDone {
    OutcomeSaved {
        session_file: PathBuf,
        pick: Pick,
        edit: u64,
        result: Result<Session, FileError>,
    },
    AttemptMarked {
        frame: usize,
        target: String,
        marked: bool,
        result: Result<(Session, bool), FileError>,
    },
    ParamsSaved {
        params: Params,
        filter: HsiFilter,
        result: Result<Session, FileError>,
    },
    Reloaded {
        session_file: PathBuf,
        result: Result<Session, FileError>,
    },
    /// A bug report written (or not) on its own thread.
    Report {
        result: Result<PathBuf, FileError>,
    },
    RecoveryRemoved {
        result: Result<bool, FileError>,
    },
}

/// The worker's two ends, and how many jobs it has not answered yet.
#[derive(Default)]
pub(super) struct Disk {
    jobs: Option<Sender<DiskJob>>,
    done: Option<(Sender<DiskDone>, Receiver<DiskDone>)>,
    pub(super) in_flight: usize,
    /// Whether a reload is asked for and not answered (one at a time is enough).
    pub(super) reloading: bool,
    /// Set when the app closes: the worker starts no job more, and stops waiting for a lock.
    stop: Arc<AtomicBool>,
}

impl Disk {
    fn done_channel(&mut self) -> &(Sender<DiskDone>, Receiver<DiskDone>) {
        self.done.get_or_insert_with(channel)
    }

    /// Hands a job to the worker (started on first use; it ends with the workbench).
    pub(super) fn send(&mut self, job: DiskJob) {
        if let DiskJob::Reload { .. } = job {
            self.reloading = true;
        }
        let done = self.done_channel().0.clone();
        let stop = self.stop.clone();
        let jobs = self.jobs.get_or_insert_with(|| {
            let (sender, receiver) = channel::<DiskJob>();
            std::thread::spawn(move || {
                for job in receiver {
                    if stop.load(Ordering::Relaxed) || done.send(run(job, &stop)).is_err() {
                        return;
                    }
                }
            });
            sender
        });
        if jobs.send(job).is_ok() {
            self.in_flight += 1;
        }
    }

    /// Runs `work` on a thread of its own (a bug report), its result coming back as the
    /// worker's do.
    pub(super) fn spawn(&mut self, work: impl FnOnce() -> DiskDone + Send + 'static) {
        let done = self.done_channel().0.clone();
        self.in_flight += 1;
        std::thread::spawn(move || {
            let _ = done.send(work());
        });
    }

    /// Starts no job more; a save waiting for the session's lock gives up.
    pub(super) fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// A finished job, waiting at most `timeout` (zero: only one already finished).
    pub(super) fn take(&mut self, timeout: Duration) -> Option<DiskDone> {
        let (_, receiver) = self.done.as_ref()?;
        let done = if timeout.is_zero() {
            receiver.try_recv().ok()
        } else {
            receiver.recv_timeout(timeout).ok()
        }?;
        self.in_flight = self.in_flight.saturating_sub(1);
        if let DiskDone::Reloaded { .. } = done {
            self.reloading = false;
        }
        Some(done)
    }
}

fn run(job: DiskJob, stop: &AtomicBool) -> DiskDone {
    match job {
        DiskJob::SaveOutcome {
            session_file,
            pick,
            edit,
            patch,
        } => {
            let result = crate::store::edit_session_unless(stop, &session_file, |session| {
                session.apply_pick_patch(&pick, &patch)
            })
            .map(|(saved, _)| saved);
            DiskDone::OutcomeSaved {
                session_file,
                pick,
                edit,
                result,
            }
        }
        DiskJob::MarkAttempt {
            session_file,
            frame,
            stamp_ns,
            saved_frame,
            target,
            marked,
        } => {
            let result = crate::store::edit_session_unless(stop, &session_file, |session| {
                if marked {
                    session.add_attempt(frame, stamp_ns, &target)
                } else {
                    unmark(session, saved_frame, &target)
                }
            });
            DiskDone::AttemptMarked {
                frame,
                target,
                marked,
                result,
            }
        }
        DiskJob::SaveParams {
            session_file,
            params,
            filter,
        } => {
            let result = crate::store::edit_session_unless(stop, &session_file, |session| {
                session.set_params(&params)?;
                session.set_hsi_filter(&filter)
            })
            .map(|(saved, ())| saved);
            DiskDone::ParamsSaved {
                params,
                filter,
                result,
            }
        }
        DiskJob::Reload { session_file } => DiskDone::Reloaded {
            result: Session::load(&session_file),
            session_file,
        },
        DiskJob::RemoveRecovery {
            file,
            text,
            once_held,
        } => DiskDone::RecoveryRemoved {
            result: super::recovery_file::remove_recovery(
                &file,
                &text,
                once_held
                    .as_ref()
                    .map(|(session_file, labels)| (session_file.as_path(), labels.as_slice())),
            ),
        },
    }
}

/// Unmarks the attempt saved under `frame`; one with an outcome is not unmarked (its label
/// would be lost).
fn unmark(session: &mut Session, frame: usize, target: &str) -> Result<bool, FileError> {
    if let Some(attempt) = session.attempt(frame, target)
        && attempt.outcome.is_some()
    {
        return Err(FileError::new(
            &session.file(),
            format!(
                "attempt {} is labelled: clear its outcome before unmarking it",
                attempt.name()
            ),
        ));
    }
    session.remove_attempt(frame, target)
}
