//! The season under the slider: read the list's sessions once, then, for the tuning shown,
//! per stage how many targets change strategy, how many of those failed there, and the
//! stage's success among the changed and the unchanged, with Wilson intervals.

use super::CHANGED;
use crate::app::action::Action;
use crate::app::workbench::Workbench;
use crate::planner::Stage;
use crate::research::Tally;
use rerun::external::egui::{self, RichText};

fn rate_text(tally: &Tally) -> String {
    match (tally.rate(), tally.ci95()) {
        (Some(rate), Some([low, high])) => format!(
            "{:.0} % [{:.0}, {:.0}] of {}",
            rate * 100.0,
            low * 100.0,
            high * 100.0,
            tally.attempts
        ),
        _ => "-".to_owned(),
    }
}

pub(super) fn season_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    let state = &workbench.season;
    egui::CollapsingHeader::new(RichText::new("Season — what the tuning changes").strong())
        .id_salt("season-what-if")
        .default_open(true)
        .show(ui, |ui| {
            if let Some((started, read, total)) = &state.loading {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!(
                        "reading {} of {total} sessions… {:.1} s",
                        read.load(std::sync::atomic::Ordering::Relaxed),
                        started.elapsed().as_secs_f64()
                    ));
                });
                return;
            }
            if let Some(error) = &state.error {
                ui.label(RichText::new(format!("error: {error}")).color(super::ERROR));
            }
            let Some(season) = &state.season else {
                if ui
                    .button("read the sessions of the list")
                    .on_hover_text("once; then every slider move is counted over all of them")
                    .clicked()
                {
                    actions.push(Action::LoadSeason);
                }
                return;
            };
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new(format!(
                        "{} targets in {} sessions, read in {:.1} s",
                        season.targets.len(),
                        season.folders.len(),
                        season.took.as_secs_f64()
                    ))
                    .small(),
                );
                if ui.small_button("read again").clicked() {
                    actions.push(Action::LoadSeason);
                }
            });
            let Some(table) = &state.table else {
                ui.spinner();
                return;
            };
            let tuning: Vec<String> = table
                .tuning
                .iter()
                .map(|(key, value)| format!("{} = {value}", key.name()))
                .collect();
            ui.label(
                RichText::new(if tuning.is_empty() {
                    "no tuning: move a slider (geometry keys need `pushdrag whatif`)".to_owned()
                } else {
                    format!("{} on each session's own parameters", tuning.join(", "))
                })
                .small(),
            );
            egui::Grid::new("season-grid").striped(true).show(ui, |ui| {
                for title in ["stage", "changed", "failed", "success changed", "unchanged"] {
                    ui.label(RichText::new(title).small());
                }
                ui.end_row();
                for stage in Stage::ALL {
                    let row = &table.table.stages[stage.index()];
                    let marked = |text: String| {
                        let text = RichText::new(text).small();
                        if row.changed > 0 {
                            text.color(CHANGED)
                        } else {
                            text
                        }
                    };
                    ui.label(marked(stage.number().to_string()));
                    ui.label(marked(row.changed.to_string()));
                    ui.label(marked(row.changed_failures.to_string()));
                    ui.label(RichText::new(rate_text(&row.success_changed)).small());
                    ui.label(RichText::new(rate_text(&row.success_unchanged)).small());
                    ui.end_row();
                }
            });
            let pending = workbench.season_busy();
            ui.label(
                RichText::new(if pending {
                    "counting the new tuning…".to_owned()
                } else {
                    format!(
                        "{} targets planned in {:.0} ms",
                        table.table.targets,
                        table.took.as_secs_f64() * 1e3
                    )
                })
                .weak()
                .small(),
            );
        });
}
