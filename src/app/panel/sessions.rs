//! The session list with outcome badges, opening paths, and the targets and frames of the
//! shown input.

use super::{ERROR, PanelState, outcome_colour, outcome_letter};
use crate::app::action::Action;
use crate::app::sessions::EntryKind;
use crate::app::workbench::Workbench;
use crate::formats::session::StageOutcome;
use rerun::external::egui::{self, Color32, RichText};
use std::path::PathBuf;

pub(super) fn sessions_ui(
    ui: &mut egui::Ui,
    workbench: &Workbench,
    state: &mut PanelState,
    actions: &mut Vec<Action>,
) {
    egui::CollapsingHeader::new(RichText::new("Sessions").strong())
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                if ui.button("⏶ previous").on_hover_text("Page Up").clicked() {
                    actions.push(Action::Previous);
                }
                if ui.button("next ⏷").on_hover_text("Page Down").clicked() {
                    actions.push(Action::Next);
                }
                if ui
                    .button("📂 folder…")
                    .on_hover_text("open a session or a folder of sessions")
                    .clicked()
                {
                    super::open_dialog(state, true);
                }
                if ui
                    .button("📄 file…")
                    .on_hover_text("open a cloud file or a session.toml")
                    .clicked()
                {
                    super::open_dialog(state, false);
                }
            });
            ui.horizontal(|ui| {
                let field = ui.add(
                    egui::TextEdit::singleline(&mut state.typed_path)
                        .hint_text("or type a path, or drop a file or folder on the window")
                        .desired_width(ui.available_width() - 50.0),
                );
                let entered = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                if (ui.button("open").clicked() || entered) && !state.typed_path.is_empty() {
                    actions.push(Action::OpenDropped(PathBuf::from(state.typed_path.trim())));
                }
            });
            let mut chosen = None;
            egui::Grid::new("sessions-grid")
                .striped(true)
                .num_columns(2)
                .show(ui, |ui| {
                    for (index, entry) in workbench.entries.iter().enumerate() {
                        let selected = workbench.current == Some(index);
                        let unsaved = workbench.has_unsaved_tuning(index);
                        let mut name = RichText::new(if unsaved {
                            format!("{} *", entry.name)
                        } else {
                            entry.name.clone()
                        });
                        if entry.problem.is_some() {
                            name = name.color(ERROR);
                        }
                        let response = ui.selectable_label(selected, name);
                        let response = match (&entry.problem, entry.kind) {
                            (Some(problem), _) => response.on_hover_text(problem),
                            (None, EntryKind::Cloud) => response.on_hover_text(format!(
                                "{} (a cloud opened alone: labels and parameters cannot be saved)",
                                entry.path.display()
                            )),
                            (None, EntryKind::Session) if unsaved => response.on_hover_text(format!(
                                "{} (* parameters tuned here and not saved: kept while the app runs)",
                                entry.path.display()
                            )),
                            (None, EntryKind::Session) => {
                                response.on_hover_text(entry.path.display().to_string())
                            }
                        };
                        if response.clicked() {
                            chosen = Some(index);
                        }
                        ui.horizontal(|ui| {
                            for (id, outcomes) in &entry.badges {
                                badge_ui(ui, id, outcomes);
                            }
                        });
                        ui.end_row();
                    }
                });
            if let Some(index) = chosen {
                actions.push(Action::Select(index));
            }
        });
}

/// A target's outcome badge: its id and one coloured mark per stage and the whole pick.
fn badge_ui(ui: &mut egui::Ui, id: &str, outcomes: &[StageOutcome; 4]) {
    let mut job = egui::text::LayoutJob::default();
    let format = |colour: Color32| egui::TextFormat {
        color: colour,
        font_id: egui::FontId::monospace(12.0),
        ..Default::default()
    };
    job.append(&format!("{id}:"), 0.0, format(Color32::from_gray(170)));
    for (index, outcome) in outcomes.iter().enumerate() {
        let mark = if index == 3 {
            format!("|{}", outcome_letter(*outcome))
        } else {
            outcome_letter(*outcome).to_owned()
        };
        job.append(&mark, 0.0, format(outcome_colour(*outcome)));
    }
    ui.label(job).on_hover_text(format!(
        "target {id}: stage 1 {}, stage 2 {}, stage 3 {}, whole pick {}",
        outcomes[0].as_str(),
        outcomes[1].as_str(),
        outcomes[2].as_str(),
        outcomes[3].as_str()
    ));
}

pub(super) fn targets_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let Some(view) = &workbench.view else {
        if workbench.loading().is_none() {
            ui.label("Nothing open: choose a session, or drop a file or folder here.");
        }
        return;
    };
    let frames = view.frames.len();
    let current_frame = view.frame;
    let mut frame = view.frame;
    let mut select = None;
    egui::CollapsingHeader::new(RichText::new(format!("Targets — {}", view.title)).strong())
        .default_open(true)
        .show(ui, |ui| {
            if frames > 1 {
                ui.horizontal(|ui| {
                    ui.label("frame");
                    ui.add(egui::Slider::new(&mut frame, 0..=frames - 1));
                    ui.label(format!("of {frames}"));
                });
            }
            if view.analysis.targets.is_empty() {
                ui.label("no target in this frame");
            }
            for (index, (id, target)) in view.analysis.targets.iter().enumerate() {
                let plan = &target.plan;
                let text = format!(
                    "{id}: {} / {} / {}",
                    plan.horizontal.strategy.as_str(),
                    plan.vertical.strategy.as_str(),
                    plan.drag.strategy.as_str()
                );
                if ui
                    .selectable_label(view.selected_target == index, text)
                    .clicked()
                {
                    select = Some(index);
                }
            }
        });
    if let Some(index) = select {
        actions.push(Action::SelectTarget(index));
    }
    if frame != current_frame {
        actions.push(Action::SetFrame(frame));
    }
}
