//! Opening an entry as a job: read it, bring it into the RoI frame, filter, detect and plan
//! the frame asked for, and build the cloud's entities, all off the UI thread; and what a
//! job hands back for the workbench to install ([`Loaded`]).

use super::entry::Entry;
use super::jobs::JobContext;
use super::log_parts::whole_cloud;
use super::view::Tuning;
use crate::formats::FileError;
use crate::formats::session::Session;
use crate::input::{CameraPose, FrameSource};
use crate::model::Params;
use crate::perception::hsi::HsiFilter;
use crate::perception::pipeline::{FrameAnalysis, TargetSource};
use crate::record::PreparedLog;
use std::path::PathBuf;
use std::sync::Arc;

/// What a load job computed, or why it could not.
pub(super) type LoadResult = Result<Loaded, FileError>;

/// What a load job computed.
pub(super) enum Loaded {
    Entry(Box<LoadedEntry>),
    Frame(Box<AnalysedFrame>),
}

/// An entry opened from disk, with the tuning it was analysed under.
pub(super) struct LoadedEntry {
    pub(super) entry: usize,
    pub(super) session: Option<Session>,
    pub(super) title: String,
    pub(super) frames: Arc<FrameSource>,
    pub(super) cloud_path: PathBuf,
    pub(super) camera: Option<CameraPose>,
    pub(super) frame: usize,
    pub(super) analysis: FrameAnalysis,
    /// The cloud's entities, built here rather than on the UI thread.
    pub(super) cloud: PreparedLog,
    pub(super) tuning: Tuning,
    pub(super) saved: Tuning,
    /// The arm's executed path, or why the session's `gripper_frame` gave none.
    pub(super) executed: Option<Result<Arc<crate::input::ExecutedArm>, FileError>>,
    /// Labels an earlier run could not save, kept beside the session (read here, not on the
    /// UI thread).
    pub(super) recovery: Option<Result<super::recovery_file::RecoveryOffer, FileError>>,
}

/// Another frame of the view's input, analysed under the tuning it was given.
pub(super) struct AnalysedFrame {
    /// The entry it belongs to (the view may have moved on).
    pub(super) path: PathBuf,
    pub(super) frame: usize,
    pub(super) camera: Option<CameraPose>,
    pub(super) analysis: FrameAnalysis,
    pub(super) cloud: PreparedLog,
    pub(super) tuning: Tuning,
}

/// Opens an entry and analyses `frame` (the session's own when `None`).
pub(super) fn load_entry(
    entry_index: usize,
    entry: &Entry,
    frame: Option<usize>,
    unsaved: Option<Tuning>,
    progress: &JobContext<LoadResult>,
) -> Result<Box<LoadedEntry>, FileError> {
    let say = |what: String| progress.say(what);
    say(format!("reading {}", entry.name));
    let input = crate::input::open_input(&entry.path)?;
    let frame = frame
        .unwrap_or(input.default_frame)
        .min(input.frames.len().saturating_sub(1));
    let saved = match &input.session {
        Some(session) => Tuning {
            params: session.params.clone(),
            hsi_filter: session.hsi_filter.clone(),
        },
        None => Tuning {
            params: Params::default(),
            hsi_filter: HsiFilter::default(),
        },
    };
    // A reopened recording starts as it was recorded (a bug report's tuned values), the
    // session's saved values beside them.
    let recorded = input.recorded.as_ref().map(|recorded| Tuning {
        params: recorded.params.clone(),
        hsi_filter: recorded.hsi_filter.clone(),
    });
    let tuning = unsaved.or(recorded).unwrap_or_else(|| saved.clone());
    say(format!("decoding frame {frame}"));
    let shown = input.frame(frame)?;
    say(match input.target_source(&shown) {
        TargetSource::Detector => "filtering, detecting and planning".to_owned(),
        TargetSource::Given(_) => "filtering and planning".to_owned(),
    });
    let analysis = input.analyse(frame, &tuning.hsi_filter, &tuning.params)?;
    let title = match input.session {
        Some(_) => input.title(),
        None => entry.name.clone(),
    };
    let cloud = whole_cloud(&analysis, &tuning.params, shown.camera.as_ref());
    let executed = crate::input::ExecutedArm::of_session(&input).map(|arm| arm.map(Arc::new));
    let recovery = input
        .session
        .as_ref()
        .and_then(super::recovery_file::find_offer);
    Ok(Box::new(LoadedEntry {
        recovery,
        entry: entry_index,
        session: input.session,
        title,
        frames: input.frames,
        cloud_path: input.cloud_path,
        camera: shown.camera,
        frame,
        analysis,
        cloud,
        tuning,
        saved,
        executed,
    }))
}
