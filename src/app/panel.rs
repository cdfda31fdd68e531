//! The side panel's widgets: sessions, targets and frames, the decision with its 3x3 grids,
//! playback, outcome labels, parameters and the bug report. Every action goes through the
//! [`Workbench`].

use super::workbench::{EntryKind, Workbench};
use crate::formats::session::{Outcome, StageOutcome};
use crate::model::{BlockName, Layer, PARAM_SPECS, ParamGroup, ParamKind, ParamValue, Params, Row};
use crate::perception::hsi::HsiFilter;
use crate::planner::Stage;
use rerun::external::egui::{self, Color32, RichText};
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, channel};

/// What the panel keeps between frames.
#[derive(Default)]
pub struct PanelState {
    /// The outcome being edited: for which entry and target, and its text.
    editing: Option<(usize, String, Outcome)>,
    /// A path typed into the open field.
    typed_path: String,
    /// A file dialog's answer, when one is open.
    dialog: Option<Receiver<Option<PathBuf>>>,
    last_report: Option<PathBuf>,
}

const PARAM_GROUPS: [ParamGroup; 7] = [
    ParamGroup::Horizontal,
    ParamGroup::Vertical,
    ParamGroup::Drag,
    ParamGroup::Occupancy,
    ParamGroup::Geometry,
    ParamGroup::Gripper,
    ParamGroup::Timing,
];

const CAUSE_TAGS: [&str; 7] = [
    "",
    "stem",
    "leaf-captured",
    "berry-captured",
    "blocked",
    "missed",
    "damaged",
];

const CHANGED: Color32 = Color32::from_rgb(255, 190, 60);
const ERROR: Color32 = Color32::from_rgb(255, 110, 100);

fn outcome_colour(outcome: StageOutcome) -> Color32 {
    match outcome {
        StageOutcome::Success => Color32::from_rgb(70, 190, 100),
        StageOutcome::Failure => Color32::from_rgb(230, 70, 70),
        StageOutcome::Unknown => Color32::from_gray(110),
    }
}

fn outcome_letter(outcome: StageOutcome) -> &'static str {
    match outcome {
        StageOutcome::Success => "✔",
        StageOutcome::Failure => "✖",
        StageOutcome::Unknown => "?",
    }
}

/// Draws the whole panel.
pub fn show(ui: &mut egui::Ui, workbench: &mut Workbench, state: &mut PanelState) {
    keyboard(ui, workbench);
    poll_dialog(workbench, state);
    ui.add_space(4.0);
    ui.horizontal(|ui| {
        ui.heading("pushdrag");
        ui.label(RichText::new("push and drag debugger").weak());
    });
    status(ui, workbench);
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            sessions(ui, workbench, state);
            targets(ui, workbench);
            decision(ui, workbench);
            playback(ui, workbench);
            outcome(ui, workbench, state);
            parameters(ui, workbench);
            report(ui, workbench, state);
        });
}

fn keyboard(ui: &egui::Ui, workbench: &mut Workbench) {
    if ui.ctx().egui_wants_keyboard_input() {
        return;
    }
    let (next, previous) = ui.input(|i| {
        (
            i.key_pressed(egui::Key::PageDown),
            i.key_pressed(egui::Key::PageUp),
        )
    });
    if next {
        workbench.next();
    }
    if previous {
        workbench.previous();
    }
}

fn status(ui: &mut egui::Ui, workbench: &mut Workbench) {
    if let Some(loading) = &workbench.loading {
        ui.horizontal(|ui| {
            ui.spinner();
            let what = loading.what.lock().map(|t| t.clone()).unwrap_or_default();
            ui.label(format!(
                "{what}… {:.1} s",
                loading.started.elapsed().as_secs_f64()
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
        workbench.messages.remove(index);
    }
    ui.separator();
}

fn poll_dialog(workbench: &mut Workbench, state: &mut PanelState) {
    let Some(receiver) = &state.dialog else {
        return;
    };
    match receiver.try_recv() {
        Ok(Some(path)) => {
            state.dialog = None;
            workbench.open_dropped(&path);
        }
        Ok(None) | Err(std::sync::mpsc::TryRecvError::Disconnected) => state.dialog = None,
        Err(std::sync::mpsc::TryRecvError::Empty) => {}
    }
}

fn open_dialog(state: &mut PanelState, folder: bool) {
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

fn sessions(ui: &mut egui::Ui, workbench: &mut Workbench, state: &mut PanelState) {
    egui::CollapsingHeader::new(RichText::new("Sessions").strong())
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                if ui.button("⏶ previous").on_hover_text("Page Up").clicked() {
                    workbench.previous();
                }
                if ui.button("next ⏷").on_hover_text("Page Down").clicked() {
                    workbench.next();
                }
                if ui
                    .button("📂 folder…")
                    .on_hover_text("open a session or a folder of sessions")
                    .clicked()
                {
                    open_dialog(state, true);
                }
                if ui
                    .button("📄 file…")
                    .on_hover_text("open a cloud file or a session.toml")
                    .clicked()
                {
                    open_dialog(state, false);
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
                    workbench.open_dropped(&PathBuf::from(state.typed_path.trim()));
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
                                badge(ui, id, outcomes);
                            }
                        });
                        ui.end_row();
                    }
                });
            if let Some(index) = chosen {
                workbench.select(index);
            }
        });
}

/// A target's outcome badge: its id and one coloured mark per stage and the whole pick.
fn badge(ui: &mut egui::Ui, id: &str, outcomes: &[StageOutcome; 4]) {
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

fn targets(ui: &mut egui::Ui, workbench: &mut Workbench) {
    let Some(view) = &workbench.view else {
        if workbench.loading.is_none() {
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
        workbench.select_target(index);
    }
    if frame != current_frame {
        workbench.set_frame(frame);
    }
}

fn decision(ui: &mut egui::Ui, workbench: &mut Workbench) {
    let Some(view) = &workbench.view else { return };
    let Some((id, target)) = view.target() else {
        return;
    };
    let min_points = view.params.min_points;
    let mut hovered: Option<(Layer, BlockName)> = None;
    egui::CollapsingHeader::new(RichText::new(format!("Decision — target {id}")).strong())
        .default_open(true)
        .show(ui, |ui| {
            for summary in target.plan.stage_summaries() {
                ui.horizontal_wrapped(|ui| {
                    ui.label(
                        RichText::new(format!("{} {}", summary.stage.number(), summary.strategy))
                            .strong()
                            .color(stage_colour(summary.stage)),
                    );
                    ui.label(RichText::new(summary.reason).small());
                    if let Some(contacts) = &target.contacts {
                        let stage = &contacts.stages[usize::from(summary.stage.number()) - 1];
                        ui.label(
                            RichText::new(format!(
                                "touches {} points ({} pushed, {} swallowed)",
                                stage.points.len(),
                                stage.pushed,
                                stage.swallowed
                            ))
                            .small()
                            .color(if stage.points.is_empty() {
                                Color32::from_gray(140)
                            } else {
                                CHANGED
                            }),
                        );
                    }
                });
            }
            if let Some(contacts) = &target.contacts {
                ui.label(
                    RichText::new(format!(
                        "closing pose: {} obstacle points between the fingers (mis-capture \
                         risk). Kinematic model: points do not move when touched.",
                        contacts.mis_capture.len()
                    ))
                    .small(),
                );
            }
            ui.add_space(4.0);
            ui.label(
                RichText::new(format!(
                    "block counts (occupied ≥ {min_points}); rows front to rear, hover to find a \
                     block in 3D"
                ))
                .small()
                .weak(),
            );
            ui.horizontal_wrapped(|ui| {
                for layer in Layer::ALL {
                    ui.vertical(|ui| {
                        ui.label(RichText::new(format!("layer {}", layer.number())).small());
                        if let Some(block) = grid(ui, layer, &target.counts, min_points) {
                            hovered = Some((layer, block));
                        }
                    });
                }
            });
        });
    workbench.hover(hovered);
}

fn stage_colour(stage: Stage) -> Color32 {
    match stage {
        Stage::Horizontal => Color32::from_rgb(70, 140, 255),
        Stage::Vertical => Color32::from_rgb(60, 200, 100),
        Stage::Drag => Color32::from_rgb(230, 80, 215),
    }
}

/// A layer's 3x3 counts, painted like the 3D blocks (x to the right, the front row at the
/// bottom, as seen from above); returns the block under the pointer.
fn grid(
    ui: &mut egui::Ui,
    layer: Layer,
    counts: &crate::model::BlockCounts,
    min_points: u32,
) -> Option<BlockName> {
    let cell = 28.0;
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(cell * 3.0, cell * 3.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let pointer = response.hover_pos();
    let mut hovered = None;
    for name in BlockName::ALL {
        let column = (name.column.step() + 1) as f32;
        // The rear row at the top, the front row (towards the camera) at the bottom.
        let row = match name.row {
            Row::R => 0.0,
            Row::C => 1.0,
            Row::F => 2.0,
        };
        let cell_rect = egui::Rect::from_min_size(
            rect.min + egui::vec2(column * cell, row * cell),
            egui::vec2(cell, cell),
        )
        .shrink(1.0);
        let count = counts.get(layer, name);
        let is_hovered = pointer.is_some_and(|p| cell_rect.contains(p));
        let fill = if name == BlockName::C_C && matches!(layer, Layer::Upper | Layer::Lower) {
            // The fruit's own block in the central layers.
            Color32::from_rgb(120, 30, 40)
        } else if count >= min_points {
            let [r, g, b, _] = crate::record::occupied_colour(count, min_points);
            Color32::from_rgb(r, g, b)
        } else {
            Color32::from_gray(55)
        };
        painter.rect_filled(cell_rect, 2.0, fill);
        if is_hovered {
            painter.rect_stroke(
                cell_rect,
                2.0,
                egui::Stroke::new(2.0, Color32::from_rgb(255, 240, 0)),
                egui::StrokeKind::Inside,
            );
            hovered = Some(name);
        }
        let text_colour = if count >= min_points {
            Color32::BLACK
        } else {
            Color32::from_gray(200)
        };
        painter.text(
            cell_rect.center(),
            egui::Align2::CENTER_CENTER,
            count.to_string(),
            egui::FontId::monospace(10.0),
            text_colour,
        );
    }
    if let Some(name) = hovered {
        response.on_hover_text(format!(
            "layer {} {name}: {}",
            layer.number(),
            counts.get(layer, name)
        ));
    }
    hovered
}

fn playback(ui: &mut egui::Ui, workbench: &mut Workbench) {
    if workbench.view.is_none() {
        return;
    }
    egui::CollapsingHeader::new(RichText::new("Playback").strong())
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                if workbench.playback.playing {
                    if ui.button("⏸ pause").clicked() {
                        workbench.pause();
                    }
                } else if ui
                    .button("▶ play")
                    .on_hover_text("from the start of the pick, or of the stage last jumped to")
                    .clicked()
                {
                    workbench.play();
                }
                for stage in [Stage::Horizontal, Stage::Vertical, Stage::Drag] {
                    if ui
                        .button(format!("⏮ {}", stage.number()))
                        .on_hover_text(format!("go to the start of stage {}", stage.number()))
                        .clicked()
                    {
                        workbench.seek_stage(stage);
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
                    workbench.playback.speed = speed;
                    if workbench.playback.playing {
                        workbench.play();
                    }
                }
                if ui
                    .checkbox(&mut workbench.playback.looping, "loop")
                    .changed()
                    && workbench.playback.playing
                {
                    workbench.play();
                }
            });
        });
}

fn outcome_combo(ui: &mut egui::Ui, label: &str, value: &mut StageOutcome) -> bool {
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

fn outcome(ui: &mut egui::Ui, workbench: &mut Workbench, state: &mut PanelState) {
    let Some(view) = &workbench.view else { return };
    let Some((id, _)) = view.target() else { return };
    let id = id.clone();
    let entry = view.entry;
    let has_session = view.session.is_some();
    let stored = view.outcome(&id);
    let editing = match &mut state.editing {
        Some((e, t, outcome)) if *e == entry && *t == id => outcome,
        _ => {
            state.editing = Some((entry, id.clone(), stored));
            match &mut state.editing {
                Some((_, _, outcome)) => outcome,
                None => return,
            }
        }
    };
    let mut changed = false;
    egui::CollapsingHeader::new(RichText::new(format!("Outcome — target {id}")).strong())
        .default_open(true)
        .show(ui, |ui| {
            if !has_session {
                ui.label(
                    RichText::new("a cloud opened alone: open its session to save labels").weak(),
                );
                return;
            }
            egui::Grid::new("outcome-grid")
                .num_columns(2)
                .show(ui, |ui| {
                    changed |= outcome_combo(ui, "stage 1 (layer 4)", &mut editing.horizontal);
                    changed |= outcome_combo(ui, "stage 2 (layers 2-3)", &mut editing.vertical);
                    changed |= outcome_combo(ui, "stage 3 (layer 1)", &mut editing.drag);
                    changed |= outcome_combo(ui, "whole pick", &mut editing.whole);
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
                    changed |= ui
                        .add(
                            egui::TextEdit::singleline(&mut editing.cause)
                                .hint_text("what went wrong"),
                        )
                        .changed();
                    ui.end_row();
                    ui.label("note");
                    changed |= ui
                        .add(egui::TextEdit::multiline(&mut editing.note).desired_rows(2))
                        .changed();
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
                RichText::new("saved to session.toml as you edit")
                    .small()
                    .weak(),
            );
        });
    if changed {
        let outcome = editing.clone();
        workbench.set_outcome(&id, outcome);
        // Take back `by` and `at` as saved.
        if let Some(view) = &workbench.view {
            state.editing = Some((entry, id.clone(), view.outcome(&id)));
        }
    }
}

/// One parameter's slider; returns the new value when it was moved.
fn param_slider(
    ui: &mut egui::Ui,
    key: &str,
    value: ParamValue,
    kind: ParamKind,
) -> Option<ParamValue> {
    match (kind, value) {
        (ParamKind::Count { min, max }, ParamValue::Count(mut count)) => {
            let slider = if max > 1000 {
                egui::Slider::new(&mut count, min..=max).logarithmic(true)
            } else {
                egui::Slider::new(&mut count, min..=max)
            };
            ui.add(slider.clamping(egui::SliderClamping::Always))
                .changed()
                .then_some(ParamValue::Count(count))
        }
        (ParamKind::Positive { max, unit: "m" }, ParamValue::Positive(real)) => {
            // Metres stored, millimetres shown.
            let mut millimetres = real * 1e3;
            ui.add(
                egui::Slider::new(&mut millimetres, 0.1..=max * 1e3)
                    .logarithmic(true)
                    .clamping(egui::SliderClamping::Always)
                    .max_decimals(1)
                    .suffix(" mm"),
            )
            .on_hover_text(format!("{key} = {real} m"))
            .changed()
            .then_some(ParamValue::Positive(millimetres / 1e3))
        }
        (ParamKind::Positive { max, unit }, ParamValue::Positive(mut real)) => ui
            .add(
                egui::Slider::new(&mut real, 0.001..=max)
                    .logarithmic(true)
                    .clamping(egui::SliderClamping::Always)
                    .max_decimals(3)
                    .suffix(format!(" {unit}")),
            )
            .changed()
            .then_some(ParamValue::Positive(real)),
        _ => None,
    }
}

fn parameters(ui: &mut egui::Ui, workbench: &mut Workbench) {
    let Some(view) = &workbench.view else { return };
    let params: Params = view.params.clone();
    let saved = view.saved_params.clone();
    let filter = view.hsi_filter.clone();
    let filter_changed = view.hsi_filter != view.saved_filter;
    let has_session = view.session.is_some();
    let changed = workbench.changed_keys();
    let mut set: Option<(&'static str, ParamValue)> = None;
    let mut reset: Option<&'static str> = None;
    let mut new_filter: Option<HsiFilter> = None;
    egui::CollapsingHeader::new(RichText::new("Parameters").strong())
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                let dirty = !changed.is_empty() || filter_changed;
                if ui
                    .add_enabled(
                        dirty && has_session,
                        egui::Button::new("💾 save to session"),
                    )
                    .clicked()
                {
                    workbench.save_params();
                }
                if ui
                    .add_enabled(dirty, egui::Button::new("↺ revert all"))
                    .on_hover_text("back to the session's saved values")
                    .clicked()
                {
                    workbench.reset_all(false);
                }
                if ui.button("defaults").clicked() {
                    workbench.reset_all(true);
                }
            });
            if !changed.is_empty() {
                ui.label(
                    RichText::new(format!(
                        "changed from the saved values: {}",
                        changed.join(", ")
                    ))
                    .small()
                    .color(CHANGED),
                );
            }
            for group in PARAM_GROUPS {
                egui::CollapsingHeader::new(group.title())
                    .default_open(matches!(
                        group,
                        ParamGroup::Horizontal | ParamGroup::Occupancy
                    ))
                    .show(ui, |ui| {
                        egui::Grid::new(group.title())
                            .num_columns(3)
                            .show(ui, |ui| {
                                for spec in PARAM_SPECS.iter().filter(|s| s.group == group) {
                                    let (Some(value), Some(saved_value)) =
                                        (params.get(spec.key), saved.get(spec.key))
                                    else {
                                        continue;
                                    };
                                    let differs = value != saved_value;
                                    let label = RichText::new(spec.key).monospace();
                                    ui.label(if differs { label.color(CHANGED) } else { label })
                                        .on_hover_text(format!(
                                            "{} ({}); saved: {saved_value}",
                                            spec.meaning,
                                            spec.range_text()
                                        ));
                                    if let Some(new_value) =
                                        param_slider(ui, spec.key, value, spec.kind)
                                    {
                                        set = Some((spec.key, new_value));
                                    }
                                    if ui
                                        .add_enabled(differs, egui::Button::new("↺").small())
                                        .on_hover_text(format!("back to {saved_value}"))
                                        .clicked()
                                    {
                                        reset = Some(spec.key);
                                    }
                                    ui.end_row();
                                }
                            });
                    });
            }
            egui::CollapsingHeader::new("HSI filter (first matching rule decides)")
                .default_open(false)
                .show(ui, |ui| {
                    let mut edited = filter.clone();
                    let mut any = false;
                    for rule in &mut edited.rules {
                        ui.label(
                            RichText::new(format!("{} ({:?})", rule.name, rule.action)).strong(),
                        );
                        for (name, bounds, top) in [
                            ("hue °", &mut rule.hue, 360.0),
                            ("saturation", &mut rule.saturation, 1.0),
                            ("intensity", &mut rule.intensity, 1.0),
                        ] {
                            ui.horizontal(|ui| {
                                let mut enabled = bounds.is_some();
                                if ui.checkbox(&mut enabled, name).changed() {
                                    *bounds = enabled.then_some([0.0, top]);
                                    any = true;
                                }
                                if let Some([low, high]) = bounds {
                                    let speed = top / 200.0;
                                    any |= ui
                                        .add(
                                            egui::DragValue::new(low)
                                                .range(0.0..=top)
                                                .speed(speed)
                                                .max_decimals(2),
                                        )
                                        .changed();
                                    ui.label("to");
                                    any |= ui
                                        .add(
                                            egui::DragValue::new(high)
                                                .range(0.0..=top)
                                                .speed(speed)
                                                .max_decimals(2),
                                        )
                                        .changed();
                                }
                            });
                        }
                    }
                    if edited.rules.is_empty() {
                        ui.label("no rule: every point is kept");
                    }
                    if any {
                        new_filter = Some(edited);
                    }
                });
        });
    if let Some((key, value)) = set
        && let Err(error) = workbench.set_param(key, value)
    {
        workbench.messages.push(super::workbench::Message {
            text: format!("error: {error}"),
            is_error: true,
        });
    }
    if let Some(key) = reset {
        workbench.reset_param(key);
    }
    if let Some(filter) = new_filter {
        workbench.set_filter(filter);
    }
}

fn report(ui: &mut egui::Ui, workbench: &mut Workbench, state: &mut PanelState) {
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
                state.last_report = workbench.write_report();
            }
            if let Some(path) = &state.last_report {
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
