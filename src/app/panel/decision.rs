//! The decision: each stage's strategy and reason, the contacts, and the four 3x3 grids of
//! block counts painted like the blocks in 3D (hover one to find it there).

use super::CHANGED;
use crate::app::action::Action;
use crate::app::workbench::Workbench;
use crate::model::{BlockName, Layer, Row};
use crate::planner::Stage;
use rerun::external::egui::{self, Color32, RichText};

pub(super) fn decision_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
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
            robustness_ui(ui, workbench, actions);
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
                        if let Some(block) = grid_ui(ui, layer, &target.counts, min_points) {
                            hovered = Some((layer, block));
                        }
                    });
                }
            });
        });
    if view.hovered.map(|(_, layer, name)| (layer, name)) != hovered {
        actions.push(Action::Hover(hovered));
    }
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
fn grid_ui(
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

/// How robust the decision is: a button, then each stage's strategies over the perturbed
/// samples (the one that wins all of them in grey, a split in orange) and the nearest flips.
fn robustness_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    use crate::app::robustness_check::PANEL_SAMPLES;
    let Some(found) = workbench.shown_robustness() else {
        ui.horizontal(|ui| {
            if workbench.robustness_running() {
                ui.spinner();
                ui.label(RichText::new("perturbing the box…").small());
            } else if ui
                .small_button(format!("how robust? ({PANEL_SAMPLES} samples)"))
                .on_hover_text(
                    "re-plan with the box and the depth perturbed as a detector and a D435 err \
                     (docs/method.md section 16)",
                )
                .clicked()
            {
                actions.push(Action::CheckRobustness);
            }
        });
        return;
    };
    for (stage, shares) in Stage::ALL.iter().zip(&found.stages) {
        let split = shares.iter().filter(|(_, share)| *share > 0.0).count() > 1;
        let parts: Vec<String> = shares
            .iter()
            .filter(|(_, share)| *share > 0.0)
            .map(|(strategy, share)| format!("{} {:.0} %", strategy.as_str(), share * 100.0))
            .collect();
        ui.label(
            RichText::new(format!(
                "robustness {}: {}",
                stage.number(),
                parts.join(" · ")
            ))
            .small()
            .color(if split {
                CHANGED
            } else {
                Color32::from_gray(150)
            }),
        );
    }
    let nearest = found.nearest_flips(3);
    let closest: Vec<String> = nearest
        .iter()
        .map(|(points, layer, block)| format!("{block} L{} ({points})", layer.number()))
        .collect();
    ui.label(
        RichText::new(format!(
            "nearest to flipping, points to add or take away: {}",
            closest.join(", ")
        ))
        .small()
        .weak(),
    );
}
