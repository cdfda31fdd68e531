//! The whole-bag section: plan every frame (or every Nth) in the background, its progress
//! and cancel, and the planned frames with their decisions, the frames where one flips
//! marked; a click jumps to the frame.

use super::super::action::Action;
use super::super::workbench::Workbench;
use rerun::external::egui::{self, RichText};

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
                    let label = if every == 1 {
                        "plan every frame".to_owned()
                    } else {
                        format!("every {every}th")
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
