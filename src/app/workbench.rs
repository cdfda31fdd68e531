//! The app's state without a window: the session list, the view of the loaded frame with
//! everything tuned on it, messages, playback and the viewer's feed. Its actions live by job in
//! the sibling modules (`sessions`, `loader`, `tuning`, `labels`, `viewer_log`, `bug_report`)
//! and are reached through [`Action`](super::action::Action)s.

use super::jobs::JobRunner;
use super::labels::Draft;
use super::loader::LoadResult;
use super::sessions::badges_of;
pub(super) use super::tuning::Tuning;
use crate::formats::session::{Attempt, Outcome, Pick, Session};
use crate::input::AttemptPlace;
use crate::model::{BlockName, Layer, Params};
use crate::perception::hsi::HsiFilter;
use crate::perception::pipeline::{FrameAnalysis, PlannedTarget};
use crate::planner::Stage;
use rerun::RecordingStream;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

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

/// What follows the changes made since the last action or poll, decided in one place
/// ([`Workbench::follow_up`]) rather than by the code that made them.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct FollowUps {
    /// The parameters or the filter changed.
    pub(super) tuned: bool,
    /// The view's plans were logged again (the A/B ghost goes over them).
    pub(super) plans_logged: bool,
}

/// The app's state.
pub struct Workbench {
    pub entries: Vec<Entry>,
    pub current: Option<usize>,
    pub view: Option<View>,
    pub messages: Vec<Message>,
    pub playback: Playback,
    pub last_update: Option<Update>,
    /// The folder bug reports go into.
    pub reports_folder: PathBuf,
    /// Parameters and filter tuned on an entry but not saved, by the entry's path: kept when
    /// another entry is opened, and in force again when this one is reopened.
    pub(super) unsaved_tuning: HashMap<PathBuf, Tuning>,
    /// The outcomes edited and not saved yet, one per session file and pick.
    pub(super) drafts: Vec<Draft>,
    /// The worker that saves labels, marks attempts and reads labels again off the UI thread.
    pub(super) disk: super::disk::Disk,
    /// Whether a label save failed and was said (said once until saves succeed again).
    pub(super) saves_failing: bool,
    /// Counts the sessions installed in the view (loaded or saved); a reload asked for
    /// before the latest is not installed.
    pub(super) session_generation: u64,
    pub(super) reload_generation: u64,
    /// What the disk worker's answers changed in the shown labels, not yet shown.
    pub(super) labels_changed: Option<&'static str>,
    /// Labels left unsaved by an earlier run, found beside the session shown.
    pub(super) recovery: Option<super::recovery::RecoveryOffer>,
    /// The bug report written last.
    pub last_report: Option<PathBuf>,
    /// How many bug reports were answered (written or failed).
    pub(super) reports_answered: u64,
    pub(super) feed: Feed,
    pub(super) rec: Option<RecordingStream>,
    pub(super) commands: Vec<ViewerCommand>,
    /// Opening an entry, analysing another frame: the newest load supersedes the others.
    pub(super) loads: JobRunner<LoadResult>,
    /// A change being redone in the background (recount, refilter).
    pub(super) retunes: JobRunner<super::retune::Retuned>,
    /// Every frame of the shown bag planned in the background, when asked for.
    pub bag_plan: Option<super::bag_plan::BagPlan>,
    /// When the change being redone began, and the changes gathered meanwhile.
    pub(super) retuning: Option<super::retune::Retuning>,
    /// The A/B comparison, when on (kept across entries and frames).
    pub ab: Option<super::ab::AbMode>,
    pub(super) ab_cache: Option<super::ab::AbPlans>,
    /// The season under the slider: the list's sessions read once, a table per tuning.
    pub season: super::season_whatif::SeasonWhatIf,
    /// The panel's robustness check of the shown target.
    pub(super) robustness: super::robustness_check::RobustnessCheck,
    pub(super) follow_ups: FollowUps,
}

impl Workbench {
    pub fn new(feed: Feed) -> Workbench {
        Workbench {
            entries: Vec::new(),
            current: None,
            view: None,
            messages: Vec::new(),
            playback: Playback {
                playing: false,
                from: 0.0,
                speed: 1.0,
                looping: true,
            },
            last_update: None,
            reports_folder: PathBuf::from("reports"),
            unsaved_tuning: HashMap::new(),
            drafts: Vec::new(),
            disk: Default::default(),
            saves_failing: false,
            session_generation: 0,
            reload_generation: 0,
            labels_changed: None,
            recovery: None,
            last_report: None,
            reports_answered: 0,
            feed,
            rec: None,
            commands: Vec::new(),
            loads: JobRunner::new("pushdrag-loader"),
            retunes: JobRunner::new("pushdrag-retune"),
            bag_plan: None,
            retuning: None,
            ab: None,
            ab_cache: None,
            season: Default::default(),
            robustness: Default::default(),
            follow_ups: FollowUps::default(),
        }
    }

    pub(super) fn error(&mut self, text: impl Into<String>) {
        self.messages.push(Message {
            text: text.into(),
            is_error: true,
        });
    }

    pub(super) fn info(&mut self, text: impl Into<String>) {
        self.messages.push(Message {
            text: text.into(),
            is_error: false,
        });
    }

    /// The viewer commands queued since the last call.
    pub fn take_viewer_commands(&mut self) -> Vec<ViewerCommand> {
        std::mem::take(&mut self.commands)
    }

    /// The store id of the recording shown now.
    pub fn store_id(&self) -> Option<rerun::StoreId> {
        self.rec
            .as_ref()
            .and_then(|rec| rec.store_info())
            .map(|info| info.store_id)
    }

    pub fn select_target(&mut self, index: usize) {
        if let Some(view) = &mut self.view
            && index < view.analysis.targets.len()
        {
            view.selected_target = index;
        }
    }

    /// Plays the pick from the stage last jumped to (else from its start).
    pub fn play(&mut self) {
        self.playback.playing = true;
        self.commands.push(ViewerCommand::Play {
            from: self.playback.from,
            speed: self.playback.speed,
            looping: self.playback.looping,
        });
    }

    pub fn pause(&mut self) {
        self.playback.playing = false;
        self.commands.push(ViewerCommand::Pause);
    }

    /// Puts the time cursor at the start of `stage` of the selected target's pick.
    pub fn seek_stage(&mut self, stage: Stage) {
        let Some(view) = &self.view else { return };
        if let Some(&(_, seconds)) = view.stage_starts().iter().find(|(s, _)| *s == stage) {
            self.playback.from = seconds;
            self.playback.playing = false;
            self.commands.push(ViewerCommand::Seek { seconds });
        }
    }

    pub fn set_speed(&mut self, speed: f32) {
        self.playback.speed = speed;
        if self.playback.playing {
            self.play();
        }
    }

    pub fn set_looping(&mut self, looping: bool) {
        self.playback.looping = looping;
        if self.playback.playing {
            self.play();
        }
    }

    pub fn dismiss_message(&mut self, index: usize) {
        if index < self.messages.len() {
            self.messages.remove(index);
        }
    }

    /// The list's badges of the shown session, from the session as last read or saved.
    pub(super) fn refresh_badges(&mut self) {
        let Some(view) = &self.view else { return };
        let Some(session) = &view.session else { return };
        let badges = badges_of(session);
        if let Some(entry) = self.entries.get_mut(view.entry) {
            entry.badges = badges;
        }
    }
}

pub use super::sessions::{Entry, EntryKind};
