//! The side panel's widgets: sessions, targets and frames, the decision with its 3x3 grids,
//! playback, outcome labels, parameters and the bug report. Every action goes through the
//! [`Workbench`].

mod ab;
mod badges;
mod bag;
mod decision;
mod keyboard;
mod labels;
#[cfg(feature = "live")]
mod live;
mod parameters;
pub(crate) use keyboard::take_key_actions;
#[cfg(feature = "live")]
mod robot;
mod season;
mod sessions;

use super::action::Action;
use super::workbench::Workbench;
use crate::formats::session::StageOutcome;
use crate::model::ParamGroup;
use rerun::external::egui::{self, Color32, RichText};
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, channel};

/// What the panel keeps between frames.
pub struct PanelState {
    /// A path typed into the open field.
    typed_path: String,
    /// A file dialog's answer, when one is open.
    dialog: Option<Receiver<Option<PathBuf>>>,
    /// Live: how many seconds "save the last N seconds" saves.
    #[cfg(feature = "live")]
    save_seconds: f64,
    /// Live: the save dialog's answer (the folder the bag goes into), when one is open.
    #[cfg(feature = "live")]
    save_dialog: Option<Receiver<Option<PathBuf>>>,
}

impl Default for PanelState {
    fn default() -> PanelState {
        PanelState {
            typed_path: String::new(),
            dialog: None,
            #[cfg(feature = "live")]
            save_seconds: live::SAVE_SECONDS,
            #[cfg(feature = "live")]
            save_dialog: None,
        }
    }
}

pub(super) const PARAM_GROUPS: [ParamGroup; 7] = [
    ParamGroup::Horizontal,
    ParamGroup::Vertical,
    ParamGroup::Drag,
    ParamGroup::Occupancy,
    ParamGroup::Geometry,
    ParamGroup::Gripper,
    ParamGroup::Timing,
];

pub(super) const CAUSE_TAGS: [&str; 7] = [
    "",
    "stem",
    "leaf-captured",
    "berry-captured",
    "blocked",
    "missed",
    "damaged",
];

pub(super) const CHANGED: Color32 = Color32::from_rgb(255, 190, 60);
pub(super) const ERROR: Color32 = Color32::from_rgb(255, 110, 100);

pub(super) fn outcome_colour(outcome: StageOutcome) -> Color32 {
    match outcome {
        StageOutcome::Success => Color32::from_rgb(70, 190, 100),
        StageOutcome::Failure => Color32::from_rgb(230, 70, 70),
        StageOutcome::Unknown => Color32::from_gray(110),
    }
}

/// Draws the whole panel.
#[must_use]
pub fn panel_ui(ui: &mut egui::Ui, workbench: &Workbench, state: &mut PanelState) -> Vec<Action> {
    let mut actions = Vec::new();
    keyboard::help_ui(ui.ctx(), workbench, &mut actions);
    poll_dialog(state, &mut actions);
    ui.add_space(4.0);
    ui.horizontal(|ui| {
        ui.heading("pushdrag");
        ui.label(RichText::new("push and drag debugger").weak());
    });
    status_ui(ui, workbench, &mut actions);
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            #[cfg(feature = "live")]
            live::live_ui(ui, workbench, state, &mut actions);
            sessions::sessions_ui(ui, workbench, state, &mut actions);
            sessions::targets_ui(ui, workbench, &mut actions);
            bag::bag_ui(ui, workbench, &mut actions);
            decision::decision_ui(ui, workbench, &mut actions);
            #[cfg(feature = "live")]
            robot::robot_ui(ui, workbench, &mut actions);
            ab::ab_ui(ui, workbench, &mut actions);
            season::season_ui(ui, workbench, &mut actions);
            labels::playback_ui(ui, workbench, &mut actions);
            labels::recovery_ui(ui, workbench, &mut actions);
            labels::outcome_ui(ui, workbench, &mut actions);
            parameters::parameters_ui(ui, workbench, &mut actions);
            labels::report_ui(ui, workbench, &mut actions);
        });
    actions
}

fn status_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    if let Some(loading) = workbench.loading() {
        ui.horizontal(|ui| {
            ui.spinner();
            let what = loading.what();
            ui.label(format!(
                "{what}… {:.1} s",
                loading.started().elapsed().as_secs_f64()
            ));
        });
    } else if let Some(update) = &workbench.last_update {
        ui.label(
            RichText::new(format!(
                "{} in {:.1} ms",
                update.what,
                update.elapsed.as_secs_f64() * 1e3
            ))
            .weak(),
        );
    }
    let mut dismiss = None;
    for (index, message) in workbench.messages.iter().enumerate().rev().take(3) {
        ui.horizontal_wrapped(|ui| {
            if ui.small_button("✕").on_hover_text("dismiss").clicked() {
                dismiss = Some(index);
            }
            let text = RichText::new(&message.text);
            ui.label(if message.is_error {
                text.color(ERROR)
            } else {
                text
            });
        });
    }
    if let Some(index) = dismiss {
        actions.push(Action::DismissMessage(index));
    }
    ui.separator();
}

fn poll_dialog(state: &mut PanelState, actions: &mut Vec<Action>) {
    let Some(receiver) = &state.dialog else {
        return;
    };
    match receiver.try_recv() {
        Ok(Some(path)) => {
            state.dialog = None;
            actions.push(Action::OpenDropped(path));
        }
        Ok(None) | Err(std::sync::mpsc::TryRecvError::Disconnected) => state.dialog = None,
        Err(std::sync::mpsc::TryRecvError::Empty) => {}
    }
}

pub(super) fn open_dialog(state: &mut PanelState, folder: bool) {
    let (sender, receiver) = channel();
    let spawned = std::thread::Builder::new()
        .name("pushdrag-dialog".to_owned())
        .spawn(move || {
            let dialog = rfd::FileDialog::new().set_title(if folder {
                "Open a session or a folder of sessions"
            } else {
                "Open a point cloud (PCD, PLY, MCAP) or a session.toml"
            });
            let chosen = if folder {
                dialog.pick_folder()
            } else {
                dialog
                    .add_filter("clouds and sessions", &["pcd", "ply", "mcap", "toml"])
                    .pick_file()
            };
            let _ = sender.send(chosen);
        });
    if spawned.is_ok() {
        state.dialog = Some(receiver);
    }
}
