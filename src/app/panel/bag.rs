//! The whole-bag section: plan every frame (or every Nth) in the background, its progress
//! and cancel, a strip of the selected target's three decisions over the bag (as a state
//! timeline: one row a stage, one colour a strategy, the frame shown and the marked pick
//! attempts drawn on it), and the planned frames listed with their decisions, the frames
//! where one flips marked; a click on either jumps to the frame.

use super::super::action::Action;
use super::super::bag_plan::BagPlan;
use super::super::workbench::Workbench;
use crate::planner::{Stage, Strategy};
use crate::record::series::strategy_number;
use rerun::external::egui::{self, Color32, RichText};

/// How many frames apart the whole-bag plan goes, as the operator chose.
const EVERY_CHOICES: [usize; 4] = [1, 2, 5, 10];

pub(super) fn bag_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let Some(view) = &workbench.view else { return };
    if view.frames.len() < 2 {
        return;
    }
    let plan = workbench
        .bag_plan
        .as_ref()
        .filter(|plan| plan.path == view.path);
    egui::CollapsingHeader::new(RichText::new("Whole bag").strong())
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                for every in EVERY_CHOICES {
                    let label = match every {
                        1 => "plan every frame".to_owned(),
                        2 => "every 2nd".to_owned(),
                        _ => format!("every {every}th"),
                    };
                    if ui.button(label).clicked() {
                        actions.push(Action::PlanBag { every });
                    }
                }
            });
            let Some(plan) = plan else {
                ui.label("each frame decoded, counted and planned in the background");
                return;
            };
            ui.horizontal(|ui| {
                let done = plan.frames.len();
                ui.add(
                    egui::ProgressBar::new(done as f32 / plan.total.max(1) as f32)
                        .text(format!("{done} of {} frames", plan.total))
                        .desired_width(180.0),
                );
                if plan.running && ui.button("cancel").clicked() {
                    actions.push(Action::CancelBagPlan);
                }
                if let Some(took) = plan.took {
                    ui.weak(format!("in {:.1} s", took.as_secs_f64()));
                }
            });
            if plan.stale {
                ui.colored_label(
                    egui::Color32::YELLOW,
                    "the geometry or the filter changed: plan again to count anew",
                );
            }
            if let Some(error) = &plan.error {
                ui.colored_label(egui::Color32::LIGHT_RED, error);
            }
            let target = view.target().map(|(id, _)| id.as_str());
            let attempts: Vec<usize> = view
                .session
                .iter()
                .flat_map(|s| &s.attempts)
                .filter(|a| target.is_some_and(|t| t == a.target))
                .filter_map(|a| view.attempt_place(a).frame())
                .collect();
            decision_strip_ui(
                ui,
                plan,
                target,
                view.frame,
                view.frames.len(),
                &attempts,
                actions,
            );
            let flips = plan.flips();
            egui::ScrollArea::vertical()
                .max_height(180.0)
                .id_salt("whole-bag-frames")
                .show(ui, |ui| {
                    for frame in &plan.frames {
                        let decisions: Vec<String> = frame
                            .targets
                            .iter()
                            .map(|target| {
                                let [h, v, d] = target.strategies();
                                format!("{}: {h} / {v} / {d}", target.id)
                            })
                            .collect();
                        let mut text = RichText::new(format!(
                            "{:>4}  {}",
                            frame.frame,
                            if decisions.is_empty() {
                                "no target".to_owned()
                            } else {
                                decisions.join(", ")
                            }
                        ))
                        .monospace();
                        if flips.contains(&frame.frame) {
                            text = text.color(egui::Color32::from_rgb(255, 170, 60));
                        }
                        if ui
                            .selectable_label(frame.frame == view.frame, text)
                            .on_hover_text(match frame.stamp_ns {
                                Some(stamp) => format!("stamp {stamp} ns"),
                                None => "no stamp".to_owned(),
                            })
                            .clicked()
                        {
                            actions.push(Action::SetFrame(frame.frame));
                        }
                    }
                });
        });
}

/// A strategy's colour in the strip: "nothing to do" grey, the others as the stages' paths.
fn strategy_colour(strategy: Strategy) -> Color32 {
    match (strategy.stage(), strategy_number(strategy)) {
        (_, 0) => Color32::from_gray(90),
        (Stage::Horizontal, 1) => Color32::from_rgb(40, 120, 255),
        (Stage::Horizontal, _) => Color32::from_rgb(120, 190, 255),
        (Stage::Vertical, _) => Color32::from_rgb(40, 190, 90),
        (Stage::Drag, _) => Color32::from_rgb(230, 60, 210),
    }
}

/// The selected target's decisions over the bag: a row per stage, a column per planned frame,
/// the frame shown as a white line and the pick attempts as ticks below. A click (or the end
/// of a drag) jumps to the nearest planned frame; hovering tells the frame's decisions.
fn decision_strip_ui(
    ui: &mut egui::Ui,
    plan: &BagPlan,
    target: Option<&str>,
    shown_frame: usize,
    frame_count: usize,
    attempts: &[usize],
    actions: &mut Vec<Action>,
) {
    let Some(target) = target else { return };
    const ROW: f32 = 9.0;
    let width = ui.available_width().max(60.0);
    let (rect, response) = ui.allocate_exact_size(
        egui::vec2(width, ROW * 3.0 + 6.0),
        egui::Sense::click_and_drag(),
    );
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, Color32::from_gray(30));
    let count = frame_count.max(1) as f32;
    let x_of = |frame: usize| rect.left() + (frame as f32 / count) * rect.width();
    let column = (rect.width() / count * plan.every as f32).max(1.0);
    for frame in &plan.frames {
        let Some(planned) = frame.targets.iter().find(|t| t.id == target) else {
            continue;
        };
        for (row, strategy) in planned.strategies().into_iter().enumerate() {
            let top = rect.top() + row as f32 * ROW;
            let cell = egui::Rect::from_min_size(
                egui::pos2(x_of(frame.frame), top),
                egui::vec2(column, ROW - 1.0),
            );
            painter.rect_filled(cell, 0.0, strategy_colour(strategy));
        }
    }
    let ticks_top = rect.top() + ROW * 3.0;
    for &frame in attempts {
        let x = x_of(frame) + 0.5;
        painter.line_segment(
            [egui::pos2(x, ticks_top), egui::pos2(x, rect.bottom())],
            egui::Stroke::new(2.0, Color32::from_rgb(255, 170, 60)),
        );
    }
    let shown_x = x_of(shown_frame) + column.min(3.0) / 2.0;
    painter.line_segment(
        [
            egui::pos2(shown_x, rect.top()),
            egui::pos2(shown_x, rect.bottom()),
        ],
        egui::Stroke::new(1.5, Color32::WHITE),
    );
    let Some(pointer) = response.hover_pos() else {
        return;
    };
    let at = (((pointer.x - rect.left()) / rect.width()) * count).max(0.0) as usize;
    let nearest = plan
        .frames
        .iter()
        .min_by_key(|frame| frame.frame.abs_diff(at));
    let Some(nearest) = nearest else { return };
    let text = match nearest.targets.iter().find(|t| t.id == target) {
        Some(planned) => {
            let [h, v, d] = planned.strategies();
            format!("frame {}: {h} / {v} / {d}", nearest.frame)
        }
        None => format!("frame {}: no target {target}", nearest.frame),
    };
    let response = response.on_hover_text(text);
    if (response.clicked() || response.drag_stopped()) && nearest.frame != shown_frame {
        actions.push(Action::SetFrame(nearest.frame));
    }
}
