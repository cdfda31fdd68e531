//! The workbench's runtime handles, apart from the state the user sees and makes: the
//! viewer's feed and the recording shown, the viewer commands queued, the background jobs, the
//! disk worker and the counters that tell a stale answer from a fresh one. Nothing here is
//! the user's: dropping it loses no work (the drafts and tuning are the workbench's).

use super::disk::Disk;
use super::jobs::JobRunner;
use super::load_job::LoadResult;
use super::retune_job::{Retuned, Retuning};
use super::view::{Feed, ViewerCommand};
use rerun::RecordingStream;

/// What follows the changes made since the last action or poll, decided in one place
/// ([`Workbench::follow_up`]) rather than by the code that made them.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct FollowUps {
    /// The parameters or the filter changed.
    pub(super) tuned: bool,
    /// The view's plans were logged again (the A/B ghost goes over them).
    pub(super) plans_logged: bool,
}

/// The runtime handles of a workbench.
pub(super) struct Runtime {
    pub(super) feed: Feed,
    pub(super) rec: Option<RecordingStream>,
    pub(super) commands: Vec<ViewerCommand>,
    /// Opening an entry, analysing another frame: the newest load supersedes the others.
    pub(super) loads: JobRunner<LoadResult>,
    /// A change being redone in the background (recount, refilter).
    pub(super) retunes: JobRunner<Retuned>,
    /// When the change being redone began, and the changes gathered meanwhile.
    pub(super) retuning: Option<Retuning>,
    /// The worker that saves labels, marks attempts and reads labels again off the UI thread.
    pub(super) disk: Disk,
    /// Whether a label save failed and was said (said once until saves succeed again).
    pub(super) saves_failing: bool,
    /// Counts the sessions installed in the view (loaded or saved); a reload asked for
    /// before the latest is not installed.
    pub(super) session_generation: u64,
    pub(super) reload_generation: u64,
    /// What the disk worker's answers changed in the shown labels, not yet shown.
    pub(super) labels_changed: Option<&'static str>,
    /// How many bug reports were answered (written or failed).
    pub(super) reports_answered: u64,
    pub(super) follow_ups: FollowUps,
}

impl Runtime {
    pub(super) fn new(feed: Feed) -> Runtime {
        Runtime {
            feed,
            rec: None,
            commands: Vec::new(),
            loads: JobRunner::new("pushdrag-loader"),
            retunes: JobRunner::new("pushdrag-retune"),
            retuning: None,
            disk: Disk::default(),
            saves_failing: false,
            session_generation: 0,
            reload_generation: 0,
            labels_changed: None,
            reports_answered: 0,
            follow_ups: FollowUps::default(),
        }
    }
}
