//! The app's state without a window: the session list, the [`View`] of the loaded frame,
//! messages and playback, beside the runtime handles (the viewer's feed and recording, the
//! background jobs, the disk worker). Its actions live by job in the files above this one
//! (`sessions`, `loader`, `tuning`, `labels`, `viewer_log`, `bug_report`...) and are reached
//! through [`Action`](super::action::Action)s; the types it holds live in the files below it.

use super::draft::Draft;
use super::entry::badges_of;
use super::runtime::Runtime;
pub(super) use super::view::Tuning;
pub use super::view::{Feed, Message, Playback, Update, View, ViewerCommand};
use crate::planner::Stage;
use std::collections::HashMap;
use std::path::PathBuf;

/// The app's state: what the user opened, sees and made (the view, its tuning, the drafts,
/// the comparisons asked for), and the runtime handles that serve it ([`Runtime`]).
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
    /// Labels left unsaved by an earlier run, found beside the session shown.
    pub(super) recovery: Option<super::recovery_file::RecoveryOffer>,
    /// The bug report written last.
    pub last_report: Option<PathBuf>,
    /// Every frame of the shown bag planned in the background, when asked for.
    pub bag_plan: Option<super::bag_plan::BagPlan>,
    /// The A/B comparison, when on (kept across entries and frames).
    pub ab: Option<super::ab::AbMode>,
    pub(super) ab_cache: Option<super::ab::AbPlans>,
    /// The season under the slider: the list's sessions read once, a table per tuning.
    pub season: super::season_state::SeasonWhatIf,
    /// The panel's robustness check of the shown target.
    pub(super) robustness: super::robustness_check::RobustnessCheck,
    /// The live source, when one is shown (`view ros2:N`).
    #[cfg(feature = "live")]
    pub live: Option<super::live_state::LiveView>,
    /// The robot's planner, when linked.
    #[cfg(feature = "live")]
    pub robot: Option<super::robot_link::RobotLink>,
    /// The session list's order and filter (next, previous and the failures follow it).
    pub list: super::list_order::ListOrder,
    /// The target to select once the load under way is shown (a jump to a failure).
    pub(super) pending_target: Option<String>,
    /// Every block labelled in the 3D view, not only the occupied ones.
    pub all_block_labels: bool,
    /// The keys' help overlay is shown.
    pub help_shown: bool,
    /// The viewer's feed and recording, the background jobs, the disk worker.
    pub(super) runtime: Runtime,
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
            recovery: None,
            last_report: None,
            bag_plan: None,
            ab: None,
            ab_cache: None,
            season: Default::default(),
            robustness: Default::default(),
            #[cfg(feature = "live")]
            live: None,
            #[cfg(feature = "live")]
            robot: None,
            list: Default::default(),
            pending_target: None,
            all_block_labels: false,
            help_shown: false,
            runtime: Runtime::new(feed),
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
        std::mem::take(&mut self.runtime.commands)
    }

    /// The store id of the recording shown now.
    pub fn store_id(&self) -> Option<rerun::StoreId> {
        self.runtime
            .rec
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
        self.runtime.commands.push(ViewerCommand::Play {
            from: self.playback.from,
            speed: self.playback.speed,
            looping: self.playback.looping,
        });
    }

    pub fn pause(&mut self) {
        self.playback.playing = false;
        self.runtime.commands.push(ViewerCommand::Pause);
    }

    /// Puts the time cursor at the start of `stage` of the selected target's pick.
    pub fn seek_stage(&mut self, stage: Stage) {
        let Some(view) = &self.view else { return };
        if let Some(&(_, seconds)) = view.stage_starts().iter().find(|(s, _)| *s == stage) {
            self.playback.from = seconds;
            self.playback.playing = false;
            self.runtime.commands.push(ViewerCommand::Seek { seconds });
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
        let picks = super::entry::picks_of(session);
        if let Some(entry) = self.entries.get_mut(view.entry) {
            entry.badges = badges;
            entry.picks = picks;
        }
    }
}

pub use super::entry::{Entry, EntryKind};
