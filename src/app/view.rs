//! What the app shows, without a window: the loaded frame with everything tuned on it, the
//! messages, the playback settings and what the viewer is asked to do. Plain data and the
//! questions asked of it; the workbench changes it.

use crate::formats::session::{Attempt, Outcome, Pick, Session};
use crate::input::AttemptPlace;
use crate::model::{BlockName, Layer, Params};
use crate::perception::hsi::HsiFilter;
use crate::perception::pipeline::{FrameAnalysis, PlannedTarget};
use crate::planner::Stage;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// Parameters and HSI filter, as tuned in the panel.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Tuning {
    pub(super) params: Params,
    pub(super) hsi_filter: HsiFilter,
}

/// Where the log messages go: the embedded viewer's channel, or a test's collector.
pub type Feed = Arc<dyn Fn(&[rerun::log::LogMsg]) + Send + Sync>;

/// What the viewer is asked to do besides showing data.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewerCommand {
    /// Play the pick from `from` seconds, at `speed`, looping or not.
    Play {
        from: f64,
        speed: f32,
        looping: bool,
    },
    Pause,
    /// Put the time cursor at `seconds` on the pick timeline.
    Seek {
        seconds: f64,
    },
    /// Forget a recording that is no longer shown.
    Close(rerun::StoreId),
}

/// A message for the panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    pub text: String,
    pub is_error: bool,
}

/// What a change redid, and how long from the change to its log messages handed over to the
/// viewer (a background change: to its result installed and handed over).
#[derive(Clone, Debug, PartialEq)]
pub struct Update {
    pub what: &'static str,
    pub elapsed: Duration,
}

/// The gripper playback settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Playback {
    pub playing: bool,
    /// Where play starts: the start of the pick, or of the stage last jumped to.
    pub from: f64,
    pub speed: f32,
    pub looping: bool,
}

/// The loaded frame and everything tuned on it.
#[derive(Clone)]
pub struct View {
    pub entry: usize,
    /// The entry's path (what unsaved tuning is remembered by).
    pub(super) path: PathBuf,
    /// The session, when the entry is one (its outcomes and saved parameters).
    pub session: Option<Session>,
    pub title: String,
    /// Every frame of the input, in the RoI frame (one for PCD and PLY; a bag's decoded
    /// when a job asks for one).
    pub frames: Arc<crate::input::FrameSource>,
    /// The cloud or bag file the frames come from.
    pub(super) cloud_path: PathBuf,
    /// The shown frame's camera when the input placed it (a bag with TF).
    pub camera: Option<crate::input::CameraPose>,
    pub frame: usize,
    pub analysis: FrameAnalysis,
    pub params: Params,
    pub hsi_filter: HsiFilter,
    /// The parameters and filter as saved (a session's, else the defaults).
    pub saved_params: Params,
    pub saved_filter: HsiFilter,
    pub selected_target: usize,
    pub hovered: Option<(usize, Layer, BlockName)>,
    /// Per target, the pick timeline's sample times last logged.
    pub(super) sample_times: Vec<Vec<f64>>,
    /// The frame's points and finite points, counted once (for the decision documents).
    pub(super) cloud_facts: crate::record::CloudFacts,
    /// The arm's executed path, when the session names its `gripper_frame`.
    pub(super) executed: Option<Arc<crate::input::ExecutedArm>>,
}

impl View {
    /// The planned target shown as selected.
    pub fn target(&self) -> Option<&(String, PlannedTarget)> {
        self.analysis.targets.get(self.selected_target)
    }

    /// The end of the selected target's pick, and the start time of each stage.
    pub fn stage_starts(&self) -> Vec<(Stage, f64)> {
        let Some((_, target)) = self.target() else {
            return Vec::new();
        };
        let mut starts: Vec<(Stage, f64)> = Vec::new();
        for pair in target.plan.waypoints.windows(2) {
            let stage = pair[1].stage;
            if starts.last().is_none_or(|&(last, _)| last != stage) {
                starts.push((stage, pair[0].t));
            }
        }
        starts
    }

    /// A target's outcome at the frame shown, as the view's session holds it: its attempt's
    /// there when one is marked, else the target's.
    pub fn outcome(&self, target_id: &str) -> Outcome {
        self.session
            .as_ref()
            .map(|s| s.pick_outcome(&self.pick_here(target_id)))
            .unwrap_or_default()
    }

    /// Where attempt `attempt` is in the view's bag (found by its saved stamp).
    pub fn attempt_place(&self, attempt: &Attempt) -> AttemptPlace {
        crate::input::attempts::place_of(attempt, self.frames.len(), &|frame| {
            self.frames.stamp_ns(frame)
        })
    }

    /// The pick attempt on `target_id` at the frame shown, found by its saved stamp (an
    /// attempt saved at this index in a bag since trimmed is another frame's, or none).
    pub fn attempt_here(&self, target_id: &str) -> Option<&Attempt> {
        self.session.as_ref()?.attempts.iter().find(|attempt| {
            attempt.target == target_id && self.attempt_place(attempt).frame() == Some(self.frame)
        })
    }

    /// What a target's label is at the frame shown: its attempt here, else the target.
    pub fn pick_here(&self, target_id: &str) -> Pick {
        match self.attempt_here(target_id) {
            Some(attempt) => Pick::Attempt {
                frame: attempt.frame,
                target: attempt.target.clone(),
            },
            None => Pick::Target(target_id.to_owned()),
        }
    }

    /// One line per pick attempt whose stamp no frame of the view's bag has.
    pub fn orphan_notes(&self) -> Vec<String> {
        self.session
            .iter()
            .flat_map(|session| &session.attempts)
            .filter(|attempt| self.attempt_place(attempt) == AttemptPlace::Orphaned)
            .map(crate::input::attempts::orphan_note)
            .collect()
    }

    /// A pick's outcome as the view's session holds it.
    pub fn pick_outcome(&self, pick: &crate::formats::session::Pick) -> Outcome {
        self.session
            .as_ref()
            .map(|s| s.pick_outcome(pick))
            .unwrap_or_default()
    }
}
