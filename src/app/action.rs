//! What the panel (or a test) asks of the workbench. Drawing code only collects actions; the
//! window applies them in one place after the panel is drawn, so no state changes while it is
//! drawn and no disk I/O happens inside a widget.

use super::workbench::Workbench;
use crate::formats::session::Outcome;
use crate::model::{BlockName, Layer, ParamKey, ParamValue};
use crate::perception::hsi::HsiFilter;
use crate::planner::Stage;
use std::path::PathBuf;
use std::time::Instant;

/// One thing to do.
#[derive(Clone, Debug, PartialEq)]
#[must_use]
pub enum Action {
    /// Open a session, a folder of sessions or a cloud file, replacing the list.
    OpenPath(PathBuf),
    /// Open what was dropped or chosen: a folder replaces the list, a file joins it.
    OpenDropped(PathBuf),
    Select(usize),
    Next,
    Previous,
    SetFrame(usize),
    /// Plan every `every`th frame of the shown bag in the background.
    PlanBag {
        every: usize,
    },
    CancelBagPlan,
    SelectTarget(usize),
    SetParam(ParamKey, ParamValue),
    ResetParam(ParamKey),
    /// Every parameter and the filter back to the saved values (`defaults`: the built-in ones).
    ResetAll {
        defaults: bool,
    },
    SaveParams,
    SetFilter(HsiFilter),
    /// The outcome of a target as edited; `typing`: saved once typing pauses.
    EditOutcome {
        target: String,
        outcome: Outcome,
        typing: bool,
    },
    /// Save the outcome being typed now (the field lost focus).
    FlushOutcome,
    /// Mark (or unmark) a target at the frame shown as a pick attempt of the bag.
    MarkAttempt {
        target: String,
        marked: bool,
    },
    /// Read the shown session's labels again (another writer saved it), off the UI thread.
    ReloadLabels,
    /// Apply the labels an earlier run kept in a recovery file beside the session.
    ApplyRecovery,
    /// Discard them (the recovery file is removed).
    DiscardRecovery,
    Hover(Option<(Layer, BlockName)>),
    Play,
    Pause,
    SetSpeed(f32),
    SetLooping(bool),
    SeekStage(Stage),
    WriteReport,
    DismissMessage(usize),
    /// Compare with a baseline (the saved parameters, or a pinned set), or stop (`None`).
    SetAb(Option<super::ab::Baseline>),
    /// Pin the current parameters as the A/B baseline.
    PinBaseline,
    /// Swap which of the two plans is drawn solid (the `B` key).
    SwapAbShown,
    /// Read every session of the list for the live season what-if.
    LoadSeason,
    /// Work out how robust the shown target's decision is (in the background).
    CheckRobustness,
    /// Pause the live view on the frames its buffer holds (scrubbed and tuned as a bag).
    #[cfg(feature = "live")]
    PauseLive,
    /// Show the live frames again.
    #[cfg(feature = "live")]
    BackToLive,
    /// Save the live buffer's last `seconds` as a ROS 2 bag folder, and a bug report of the
    /// frame shown.
    #[cfg(feature = "live")]
    SaveLive {
        seconds: f64,
        folder: PathBuf,
    },
    /// Link the robot's planner (a `pushdrag node`) and read its parameters.
    #[cfg(feature = "live")]
    ConnectRobot(super::robot::RobotTarget),
    /// Read the linked robot's parameters again.
    #[cfg(feature = "live")]
    ReadRobot,
    /// Send the panel's parameters to the linked robot (`set_parameters_atomically`): the
    /// only action that changes what the robot runs.
    #[cfg(feature = "live")]
    ApplyToRobot,
    /// Sort and filter the session list.
    SetListOrder(super::list_order::ListOrder),
    /// Go to the next (`true`) or previous failure of the list, a bag's attempts included.
    StepFailure(bool),
    /// Go to the list's first failure (where `view --failures` starts).
    FirstFailure,
    /// Label every block in the 3D view, or only the occupied ones.
    ShowAllBlockLabels(bool),
    /// Show or hide the keys' help overlay.
    ToggleHelp,
}

impl Workbench {
    /// Applies actions in order.
    pub fn apply_all(&mut self, actions: impl IntoIterator<Item = Action>) {
        for action in actions {
            self.apply(action);
        }
    }

    /// Applies one action, then what follows from it; what fails is said in the panel's
    /// messages.
    pub fn apply(&mut self, action: Action) {
        let tunes = matches!(
            action,
            Action::SetParam(..)
                | Action::ResetParam(_)
                | Action::ResetAll { .. }
                | Action::SetFilter(_)
        );
        self.apply_action(action);
        if tunes {
            self.runtime.follow_ups.tuned = true;
        }
        self.follow_up();
    }

    /// What follows a change, decided here once rather than by the code that logs or
    /// installs it (run after every action, and after background results are installed):
    /// the whole-bag plan follows the tuning, the A/B ghost is drawn again over plans logged
    /// again, and the season's table is asked for the tuning of now (only when it changed).
    pub(super) fn follow_up(&mut self) {
        let follow_ups = std::mem::take(&mut self.runtime.follow_ups);
        if follow_ups.tuned {
            self.follow_tuning_in_bag_plan();
            #[cfg(feature = "live")]
            self.follow_tuning_in_live();
        }
        if follow_ups.plans_logged && self.ab.is_some() {
            self.log_ab_or_say();
        }
        self.ask_season_table();
    }

    fn apply_action(&mut self, action: Action) {
        // Another input opened: the live frames no longer replace the view.
        #[cfg(feature = "live")]
        if matches!(action, Action::OpenPath(_) | Action::OpenDropped(_))
            || matches!(action, Action::Select(_) | Action::Next | Action::Previous)
                && !self.entries.is_empty()
        {
            self.leave_live();
        }
        match action {
            Action::OpenPath(path) => self.open_path(&path),
            Action::OpenDropped(path) => self.open_dropped(&path),
            Action::Select(index) => self.select(index),
            Action::Next => self.next(),
            Action::Previous => self.previous(),
            Action::SetFrame(frame) => self.set_frame(frame),
            Action::PlanBag { every } => self.start_bag_plan(every),
            Action::CancelBagPlan => self.cancel_bag_plan(),
            Action::SelectTarget(index) => self.select_target(index),
            Action::SetParam(key, value) => {
                if let Err(error) = self.set_param(key, value) {
                    self.error(format!("error: {error}"));
                }
            }
            Action::ResetParam(key) => self.reset_param(key),
            Action::ResetAll { defaults } => self.reset_all(defaults),
            Action::SaveParams => self.save_params(),
            Action::SetFilter(filter) => self.set_filter(filter),
            Action::EditOutcome {
                target,
                outcome,
                typing,
            } => self.edit_outcome_at(&target, outcome, typing, Instant::now()),
            Action::FlushOutcome => self.flush_outcome(),
            Action::MarkAttempt { target, marked } => self.mark_attempt(&target, marked),
            Action::ReloadLabels => self.reload_labels(),
            Action::ApplyRecovery => self.apply_recovery(),
            Action::DiscardRecovery => self.discard_recovery(),
            Action::Hover(block) => self.hover(block),
            Action::Play => self.play(),
            Action::Pause => self.pause(),
            Action::SetSpeed(speed) => self.set_speed(speed),
            Action::SetLooping(looping) => self.set_looping(looping),
            Action::SeekStage(stage) => self.seek_stage(stage),
            Action::WriteReport => self.start_report(),
            Action::DismissMessage(index) => self.dismiss_message(index),
            Action::SetAb(baseline) => self.set_ab(baseline),
            Action::PinBaseline => self.pin_baseline(),
            Action::SwapAbShown => self.swap_ab_shown(),
            Action::LoadSeason => self.load_season(),
            Action::CheckRobustness => self.check_robustness(),
            #[cfg(feature = "live")]
            Action::PauseLive => self.pause_live(),
            #[cfg(feature = "live")]
            Action::BackToLive => self.back_to_live(),
            #[cfg(feature = "live")]
            Action::SaveLive { seconds, folder } => self.save_live(seconds, folder),
            #[cfg(feature = "live")]
            Action::ConnectRobot(target) => self.connect_robot(target),
            #[cfg(feature = "live")]
            Action::ReadRobot => self.read_robot(),
            #[cfg(feature = "live")]
            Action::ApplyToRobot => self.apply_to_robot(),
            Action::SetListOrder(order) => self.set_list_order(order),
            Action::StepFailure(forward) => self.go_to_failure(forward),
            Action::FirstFailure => self.go_to_first_failure(),
            Action::ShowAllBlockLabels(shown) => self.show_all_block_labels(shown),
            Action::ToggleHelp => self.help_shown = !self.help_shown,
        }
    }
}
