//! The A/B section: which baseline the current plan is compared with (off, the saved
//! parameters, a pinned set), which plan is drawn solid (`B` swaps), the parameters that
//! differ, and each target's stage decisions under both, the differing ones marked.

use super::CHANGED;
use crate::app::ab::{Baseline, Shown, compare};
use crate::app::action::Action;
use crate::app::workbench::Workbench;
use crate::model::PARAM_SPECS;
use rerun::external::egui::{self, RichText};

pub(super) fn ab_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let Some(view) = &workbench.view else { return };
    egui::CollapsingHeader::new(RichText::new("A/B — against a baseline").strong())
        .default_open(true)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                let mode = workbench.ab.as_ref().map(|ab| &ab.baseline);
                if ui.selectable_label(mode.is_none(), "off").clicked() {
                    actions.push(Action::SetAb(None));
                }
                if ui
                    .selectable_label(mode == Some(&Baseline::Saved), "saved")
                    .on_hover_text("compare with the session's saved parameters")
                    .clicked()
                {
                    actions.push(Action::SetAb(Some(Baseline::Saved)));
                }
                let pinned = matches!(mode, Some(Baseline::Pinned(_)));
                if ui
                    .selectable_label(pinned, "pin current")
                    .on_hover_text("keep the parameters as they are now as the baseline")
                    .clicked()
                {
                    actions.push(Action::PinBaseline);
                }
            });
            let (Some(ab), Some(plans)) = (&workbench.ab, &workbench.ab_cache) else {
                ui.label(RichText::new("B: draw the baseline's plan beside this one").weak());
                return;
            };
            ui.horizontal(|ui| {
                let solid = match ab.shown {
                    Shown::Current => "A (current) solid, B (baseline) grey",
                    Shown::Baseline => "B (baseline) solid, A (current) grey",
                };
                ui.label(RichText::new(solid).small());
                if ui.button("swap (B)").clicked() {
                    actions.push(Action::SwapAbShown);
                }
            });
            let changed: Vec<String> = PARAM_SPECS
                .iter()
                .filter(|spec| view.params.value(spec.key) != plans.params.value(spec.key))
                .map(|spec| {
                    format!(
                        "{} {} (B {})",
                        spec.name(),
                        view.params.value(spec.key),
                        plans.params.value(spec.key)
                    )
                })
                .collect();
            ui.label(
                RichText::new(if changed.is_empty() {
                    "same parameters".to_owned()
                } else {
                    changed.join(", ")
                })
                .small(),
            );
            if view.hsi_filter != view.saved_filter && ab.baseline == Baseline::Saved {
                ui.label(
                    RichText::new("B is planned on the points the current filter keeps").small(),
                );
            }
            // Against the robot, A is what it runs and B the panel's tuning (its columns
            // swapped so): the change "apply to robot" would make reads from A to B.
            let robot = matches!(ab.baseline, Baseline::Robot(_));
            let comparisons = compare(view, plans);
            let differing = comparisons.iter().filter(|c| c.differs()).count();
            egui::Grid::new("ab-grid").striped(true).show(ui, |ui| {
                ui.label(RichText::new("target").small());
                ui.label(RichText::new("stage").small());
                let (first, second) = if robot {
                    ("A robot", "B tuned")
                } else {
                    ("A current", "B baseline")
                };
                ui.label(RichText::new(first).small());
                ui.label(RichText::new(second).small());
                ui.end_row();
                for comparison in &comparisons {
                    let text = |value: &str| {
                        let text = RichText::new(value.to_owned());
                        if comparison.differs() {
                            text.color(CHANGED).strong()
                        } else {
                            text
                        }
                    };
                    ui.label(text(&comparison.target));
                    ui.label(text(&comparison.stage.number().to_string()));
                    let (first, second) = if robot {
                        (comparison.baseline, comparison.current)
                    } else {
                        (comparison.current, comparison.baseline)
                    };
                    ui.label(text(first.as_str()));
                    ui.label(text(second.as_str()));
                    ui.end_row();
                }
            });
            ui.label(
                RichText::new(format!(
                    "{differing} of {} stage decisions differ",
                    comparisons.len()
                ))
                .small(),
            );
        });
}
