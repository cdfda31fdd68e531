//! The session list with outcome badges, opening paths, and the targets and frames of the
//! shown input.

use super::{ERROR, PanelState};
use crate::app::action::Action;
use crate::app::list_order::{ListFilter, ListOrder, ListSort, cause_tags};
use crate::app::sessions::EntryKind;
use crate::app::workbench::Workbench;
use crate::formats::session::StageOutcome;
use rerun::external::egui::{self, RichText};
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
                if ui.button("⏶ previous").on_hover_text("P or Page Up").clicked() {
                    actions.push(Action::Previous);
                }
                if ui.button("next ⏷").on_hover_text("N or Page Down").clicked() {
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
            list_order_ui(ui, workbench, actions);
            let mut chosen = None;
            let shown = workbench.shown_entries();
            if shown.len() < workbench.entries.len() {
                ui.label(
                    RichText::new(format!(
                        "{} of {} sessions shown",
                        shown.len(),
                        workbench.entries.len()
                    ))
                    .weak(),
                );
            }
            egui::Grid::new("sessions-grid")
                .striped(true)
                .num_columns(2)
                .show(ui, |ui| {
                    for (index, entry) in shown
                        .iter()
                        .filter_map(|&i| workbench.entries.get(i).map(|e| (i, e)))
                    {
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
                        ui.horizontal(|ui| super::badges::entry_badges_ui(ui, entry));
                        ui.end_row();
                    }
                });
            if let Some(index) = chosen {
                actions.push(Action::Select(index));
            }
        });
}

/// The list's sort and filter, and the jumps from failure to failure.
fn list_order_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let order = &workbench.list;
    let mut chosen: ListOrder = order.clone();
    ui.horizontal_wrapped(|ui| {
        ui.label("sort");
        egui::ComboBox::from_id_salt("list-sort")
            .selected_text(order.sort.as_str())
            .show_ui(ui, |ui| {
                for sort in ListSort::ALL {
                    ui.selectable_value(&mut chosen.sort, sort, sort.as_str());
                }
            });
        ui.label("show");
        let outcome_text = |outcome: Option<StageOutcome>| match outcome {
            None => "every outcome",
            Some(StageOutcome::Failure) => "failures",
            Some(StageOutcome::Success) => "successes",
            Some(StageOutcome::Unknown) => "unlabelled",
        };
        egui::ComboBox::from_id_salt("list-outcome")
            .selected_text(outcome_text(order.filter.outcome))
            .show_ui(ui, |ui| {
                for outcome in [
                    None,
                    Some(StageOutcome::Failure),
                    Some(StageOutcome::Success),
                    Some(StageOutcome::Unknown),
                ] {
                    ui.selectable_value(&mut chosen.filter.outcome, outcome, outcome_text(outcome));
                }
            });
        let tags = cause_tags(&workbench.entries);
        if !tags.is_empty() || order.filter.cause_tag.is_some() {
            egui::ComboBox::from_id_salt("list-cause")
                .selected_text(order.filter.cause_tag.as_deref().unwrap_or("any cause"))
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut chosen.filter.cause_tag, None, "any cause");
                    for tag in tags {
                        let text = tag.clone();
                        ui.selectable_value(&mut chosen.filter.cause_tag, Some(tag), text);
                    }
                });
        }
        if chosen.filter != ListFilter::default() && ui.small_button("✕ all").clicked() {
            chosen.filter = ListFilter::default();
        }
    });
    if chosen != *order {
        actions.push(Action::SetListOrder(chosen));
    }
    ui.horizontal(|ui| {
        if ui
            .button("⏮ failure")
            .on_hover_text(
                "the previous failure of the list shown, a bag's attempts included (Shift+F)",
            )
            .clicked()
        {
            actions.push(Action::StepFailure(false));
        }
        if ui
            .button("failure ⏭")
            .on_hover_text("the next failure of the list shown, a bag's attempts included (F)")
            .clicked()
        {
            actions.push(Action::StepFailure(true));
        }
        ui.label(RichText::new("? keys").weak());
    });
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
            let mut all_labels = workbench.all_block_labels;
            if ui
                .checkbox(&mut all_labels, "label every block in 3D")
                .on_hover_text("L: the free blocks' counts too, not only the occupied ones'")
                .changed()
            {
                actions.push(Action::ShowAllBlockLabels(all_labels));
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
