//! Playback of the pick, the outcome labels of the selected target, and the bug report.

use super::{CAUSE_TAGS, outcome_colour};
use crate::app::action::Action;
use crate::app::workbench::Workbench;
use crate::formats::session::StageOutcome;
use crate::planner::Stage;
use rerun::external::egui::{self, RichText};

pub(super) fn playback_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    if workbench.view.is_none() {
        return;
    }
    egui::CollapsingHeader::new(RichText::new("Playback").strong())
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                if workbench.playback.playing {
                    if ui.button("⏸ pause").clicked() {
                        actions.push(Action::Pause);
                    }
                } else if ui
                    .button("▶ play")
                    .on_hover_text("from the start of the pick, or of the stage last jumped to")
                    .clicked()
                {
                    actions.push(Action::Play);
                }
                for stage in [Stage::Horizontal, Stage::Vertical, Stage::Drag] {
                    if ui
                        .button(format!("⏮ {}", stage.number()))
                        .on_hover_text(format!("go to the start of stage {}", stage.number()))
                        .clicked()
                    {
                        actions.push(Action::SeekStage(stage));
                    }
                }
            });
            ui.horizontal(|ui| {
                let mut speed = workbench.playback.speed;
                ui.label("speed");
                if ui
                    .add(
                        egui::Slider::new(&mut speed, 0.1..=4.0)
                            .logarithmic(true)
                            .suffix("x"),
                    )
                    .changed()
                {
                    actions.push(Action::SetSpeed(speed));
                }
                let mut looping = workbench.playback.looping;
                if ui.checkbox(&mut looping, "loop").changed() {
                    actions.push(Action::SetLooping(looping));
                }
            });
        });
}

fn outcome_combo_ui(ui: &mut egui::Ui, label: &str, value: &mut StageOutcome) -> bool {
    let mut changed = false;
    ui.label(label);
    egui::ComboBox::from_id_salt(label)
        .selected_text(RichText::new(value.as_str()).color(outcome_colour(*value)))
        .show_ui(ui, |ui| {
            for option in [
                StageOutcome::Unknown,
                StageOutcome::Success,
                StageOutcome::Failure,
            ] {
                changed |= ui
                    .selectable_value(value, option, option.as_str())
                    .changed();
            }
        });
    ui.end_row();
    changed
}

pub(super) fn outcome_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let Some(view) = &workbench.view else { return };
    let Some((id, _)) = view.target() else { return };
    let id = id.clone();
    let has_session = view.session.is_some();
    let in_bag = view.frames.len() > 1;
    let attempt = view.attempt_here(&id).cloned();
    let mut edited = workbench.shown_outcome(&id);
    let editing = &mut edited;
    // A choice is saved at once; typed text once typing pauses or the field is left.
    let mut changed = false;
    let mut typed = false;
    let mut left_field = false;
    egui::CollapsingHeader::new(RichText::new(format!("Outcome — target {id}")).strong())
        .default_open(true)
        .show(ui, |ui| {
            if !has_session {
                ui.label(
                    RichText::new("a cloud opened alone: open its session to save labels").weak(),
                );
                return;
            }
            if in_bag {
                // A bag holds many picks: the label goes to the attempt at this frame.
                let mut marked = attempt.is_some();
                let labelled = attempt.as_ref().is_some_and(|a| a.outcome.is_some());
                let checkbox = ui
                    .add_enabled(
                        !labelled,
                        egui::Checkbox::new(
                            &mut marked,
                            format!("pick attempt at frame {}", view.frame),
                        ),
                    )
                    .on_hover_text(
                        "the outcome below is this attempt's (saved with the frame's stamp), \
                         not the target's across the bag",
                    )
                    .on_disabled_hover_text("labelled: its outcome would be lost");
                if checkbox.changed() {
                    actions.push(Action::MarkAttempt {
                        target: id.clone(),
                        marked,
                    });
                }
                let attempts = view.session.as_ref().map_or(0, |s| s.attempts.len());
                ui.label(
                    RichText::new(match &attempt {
                        Some(_) => format!("labelling attempt {id} @ frame {}", view.frame),
                        None => format!(
                            "labelling target {id} across the bag ({attempts} attempts marked)"
                        ),
                    })
                    .small()
                    .weak(),
                );
                // Attempts whose stamp no frame has: named, never shown on another frame.
                for note in view.orphan_notes() {
                    ui.colored_label(egui::Color32::YELLOW, note);
                }
            }
            egui::Grid::new("outcome-grid")
                .num_columns(2)
                .show(ui, |ui| {
                    changed |= outcome_combo_ui(ui, "stage 1 (layer 4)", &mut editing.horizontal);
                    changed |= outcome_combo_ui(ui, "stage 2 (layers 2-3)", &mut editing.vertical);
                    changed |= outcome_combo_ui(ui, "stage 3 (layer 1)", &mut editing.drag);
                    changed |= outcome_combo_ui(ui, "whole pick", &mut editing.whole);
                    ui.label("failure cause");
                    egui::ComboBox::from_id_salt("cause-tag")
                        .selected_text(if editing.cause_tag.is_empty() {
                            "(none)"
                        } else {
                            editing.cause_tag.as_str()
                        })
                        .show_ui(ui, |ui| {
                            for tag in CAUSE_TAGS {
                                let shown = if tag.is_empty() { "(none)" } else { tag };
                                if ui
                                    .selectable_label(editing.cause_tag == tag, shown)
                                    .clicked()
                                {
                                    editing.cause_tag = tag.to_owned();
                                    changed = true;
                                }
                            }
                        });
                    ui.end_row();
                    ui.label("cause");
                    let cause = ui.add(
                        egui::TextEdit::singleline(&mut editing.cause).hint_text("what went wrong"),
                    );
                    typed |= cause.changed();
                    left_field |= cause.lost_focus();
                    ui.end_row();
                    ui.label("note");
                    let note = ui.add(egui::TextEdit::multiline(&mut editing.note).desired_rows(2));
                    typed |= note.changed();
                    left_field |= note.lost_focus();
                    ui.end_row();
                });
            if !editing.by.is_empty() {
                ui.label(
                    RichText::new(format!("labelled by {} at {}", editing.by, editing.at))
                        .small()
                        .weak(),
                );
            }
            ui.label(
                RichText::new(if workbench.has_unsaved_outcome() {
                    "saving to session.toml when typing pauses…"
                } else {
                    "saved to session.toml as you edit"
                })
                .small()
                .weak(),
            );
        });
    if changed || typed {
        actions.push(Action::EditOutcome {
            target: id,
            outcome: edited,
            typing: !changed,
        });
    } else if left_field && workbench.has_unsaved_outcome() {
        actions.push(Action::FlushOutcome);
    }
}

/// Labels an earlier run could not save, offered once the session is open again.
pub(super) fn recovery_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let Some(offer) = workbench.recovery_offer() else {
        return;
    };
    ui.group(|ui| {
        ui.label(
            RichText::new(format!(
                "{} label(s) were not saved when the app last closed (kept in {})",
                offer.labels.len(),
                offer.file.display()
            ))
            .strong(),
        );
        for label in &offer.labels {
            let fields: Vec<String> = label
                .patch
                .fields
                .iter()
                .map(|(field, value)| format!("{field} = {value:?}"))
                .collect();
            ui.label(
                RichText::new(format!(
                    "target {}: {}",
                    label.pick.target(),
                    fields.join(", ")
                ))
                .small(),
            );
        }
        ui.horizontal(|ui| {
            if ui.button("apply").clicked() {
                actions.push(Action::ApplyRecovery);
            }
            if ui.button("discard").clicked() {
                actions.push(Action::DiscardRecovery);
            }
        });
    });
}

pub(super) fn report_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    if workbench.view.is_none() {
        return;
    }
    egui::CollapsingHeader::new(RichText::new("Bug report").strong())
        .default_open(true)
        .show(ui, |ui| {
            if ui
                .button("🐞 write a bug report (.rrd)")
                .on_hover_text(
                    "everything shown: cloud, blocks, plans, parameters, outcomes, app version",
                )
                .clicked()
            {
                actions.push(Action::WriteReport);
            }
            if let Some(path) = &workbench.last_report {
                ui.label(
                    RichText::new(path.display().to_string())
                        .monospace()
                        .small(),
                );
            }
            ui.label(
                RichText::new(
                    "The gripper model is kinematic: points do not move when it touches them.",
                )
                .small()
                .weak(),
            );
        });
}
