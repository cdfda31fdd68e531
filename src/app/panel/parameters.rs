//! The parameters, grouped as the method uses them, with sliders (millimetres shown, metres
//! stored), per-key and whole reverts, saving into the session, and the HSI filter's rules.

use super::{CHANGED, PARAM_GROUPS};
use crate::app::action::Action;
use crate::app::workbench::Workbench;
use crate::model::{PARAM_SPECS, ParamGroup, ParamKey, ParamKind, ParamValue, Params};
use crate::perception::hsi::HsiFilter;
use rerun::external::egui::{self, RichText};

/// One parameter's slider; returns the new value when it was moved.
fn param_slider_ui(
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

pub(super) fn parameters_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let Some(view) = &workbench.view else { return };
    let params: Params = view.params.clone();
    let saved = view.saved_params.clone();
    let filter = view.hsi_filter.clone();
    let filter_changed = view.hsi_filter != view.saved_filter;
    let has_session = view.session.is_some();
    let changed = workbench.changed_keys();
    let mut set: Option<(ParamKey, ParamValue)> = None;
    let mut reset: Option<ParamKey> = None;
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
                    actions.push(Action::SaveParams);
                }
                if ui
                    .add_enabled(dirty, egui::Button::new("↺ revert all"))
                    .on_hover_text("back to the session's saved values")
                    .clicked()
                {
                    actions.push(Action::ResetAll { defaults: false });
                }
                if ui.button("defaults").clicked() {
                    actions.push(Action::ResetAll { defaults: true });
                }
            });
            if !changed.is_empty() {
                ui.label(
                    RichText::new(format!(
                        "changed from the saved values: {}",
                        changed
                            .iter()
                            .map(|k| k.name())
                            .collect::<Vec<_>>()
                            .join(", ")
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
                                    let (value, saved_value) =
                                        (params.value(spec.key), saved.value(spec.key));
                                    let differs = value != saved_value;
                                    let label = RichText::new(spec.name()).monospace();
                                    ui.label(if differs { label.color(CHANGED) } else { label })
                                        .on_hover_text(format!(
                                            "{} ({}); saved: {saved_value}",
                                            spec.meaning,
                                            spec.range_text()
                                        ));
                                    if let Some(new_value) =
                                        param_slider_ui(ui, spec.name(), value, spec.kind)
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
    if let Some((key, value)) = set {
        actions.push(Action::SetParam(key, value));
    }
    if let Some(key) = reset {
        actions.push(Action::ResetParam(key));
    }
    if let Some(filter) = new_filter {
        actions.push(Action::SetFilter(filter));
    }
}
