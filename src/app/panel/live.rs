//! The live section: what is shown (live, paused on the buffer, elsewhere) with pause / back
//! to live and "save the last N seconds"; the figures (frames shown and their rate, the
//! arrival-to-shown latency, planned / dropped / refused), the buffer's bytes against its
//! budget and its span; the camera chosen and what is missing in words; the graph's topics
//! with their types and rates; and the log of notes, bad messages named.

use super::super::action::Action;
use super::super::live::{LiveView, Showing};
use super::super::workbench::Workbench;
use super::{CHANGED, ERROR, PanelState};
use rerun::external::egui::{self, RichText};
use std::path::PathBuf;
use std::sync::mpsc::channel;

/// The seconds "save the last N seconds" offers first.
pub(super) const SAVE_SECONDS: f64 = 30.0;

/// Log lines shown (the newest; the log keeps more).
const LOG_SHOWN: usize = 40;

fn megabytes(bytes: usize) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}

fn milliseconds(value: Option<f64>) -> String {
    value.map_or_else(|| "–".to_owned(), |ms| format!("{ms:.1} ms"))
}

pub(super) fn live_ui(
    ui: &mut egui::Ui,
    workbench: &Workbench,
    state: &mut PanelState,
    actions: &mut Vec<Action>,
) {
    let Some(live) = &workbench.live else { return };
    poll_save_dialog(state, actions);
    egui::CollapsingHeader::new(RichText::new(format!("Live {}", live.label)).strong())
        .default_open(true)
        .show(ui, |ui| {
            showing_ui(ui, live, actions);
            save_ui(ui, live, state);
            figures_ui(ui, live);
            camera_ui(ui, live);
            topics_ui(ui, live);
            log_ui(ui, live);
        });
}

fn showing_ui(ui: &mut egui::Ui, live: &LiveView, actions: &mut Vec<Action>) {
    if let Some(failed) = &live.failed {
        ui.colored_label(ERROR, format!("not joined: {failed}"));
        return;
    }
    ui.horizontal(|ui| {
        match &live.showing {
            Showing::Live => {
                ui.label(RichText::new("● live").color(egui::Color32::from_rgb(90, 200, 110)));
                if ui
                    .button("⏸ pause")
                    .on_hover_text(
                        "show the buffered frames as a bag: scrub back and tune on them while \
                         live frames keep arriving into the buffer",
                    )
                    .clicked()
                {
                    actions.push(Action::PauseLive);
                }
            }
            Showing::Pausing => {
                ui.spinner();
                ui.label("opening the buffer…");
            }
            Showing::Paused { frames, span } => {
                let seconds = span.map_or(0.0, |(first, last)| (last - first) as f64 / 1e9);
                ui.label(
                    RichText::new(format!("⏸ paused on {frames} frames ({seconds:.1} s)"))
                        .color(CHANGED),
                );
            }
            Showing::Elsewhere => {
                ui.label(RichText::new("another input is shown").color(CHANGED));
            }
        }
        if !live.is_live() && ui.button("▶ back to live").clicked() {
            actions.push(Action::BackToLive);
        }
    });
}

fn save_ui(ui: &mut egui::Ui, live: &LiveView, state: &mut PanelState) {
    ui.horizontal(|ui| {
        ui.label("save the last");
        ui.add(
            egui::DragValue::new(&mut state.save_seconds)
                .range(1.0..=3600.0)
                .speed(1.0)
                .suffix(" s"),
        );
        let busy = live.saving.is_some() || state.save_dialog.is_some();
        if ui
            .add_enabled(!busy, egui::Button::new("💾 as a bag + bug report…"))
            .on_hover_text(
                "a ROS 2 bag folder (MCAP, metadata.yaml) of the robot's messages byte for byte, \
                 in a folder you pick; and the bug report .rrd of the frame shown",
            )
            .clicked()
        {
            open_save_dialog(state);
        }
    });
    if let Some(folder) = &live.saving {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(format!("saving {}", folder.display()));
        });
    } else if let Some(folder) = &live.saved {
        ui.weak(format!("saved {}", folder.display()));
    }
}

fn figures_ui(ui: &mut egui::Ui, live: &LiveView) {
    let Some(status) = &live.status else {
        ui.weak("waiting for the graph…");
        return;
    };
    egui::Grid::new("live-figures")
        .num_columns(2)
        .striped(true)
        .show(ui, |ui| {
            ui.label("frames shown");
            ui.label(format!(
                "{} ({})",
                live.shown,
                live.shown_rate_hz()
                    .map_or_else(|| "–".to_owned(), |hz| format!("{hz:.1} Hz"))
            ));
            ui.end_row();
            ui.label("arrival to shown");
            ui.label(format!(
                "p50 {}, p99 {} ({} samples)",
                milliseconds(status.latency.p50_ms),
                milliseconds(status.latency.p99_ms),
                status.latency.samples
            ));
            ui.end_row();
            ui.label("frames");
            ui.label(format!(
                "{} planned · {} dropped · {} behind · {} skipped",
                status.planned, status.dropped, live.counted.behind, live.skipped
            ))
            .on_hover_text(
                "planned: frames the planner ran on; dropped: frames a newer one replaced \
                 before planning (newest wins); behind: planned frames not shown because the \
                 window was behind; skipped: planned under a tuning that has changed since",
            );
            ui.end_row();
            ui.label("messages");
            let refused = format!("{} refused", status.refused);
            ui.horizontal(|ui| {
                ui.label(format!("{} received,", status.received));
                if status.refused > 0 {
                    ui.colored_label(ERROR, refused);
                } else {
                    ui.label(refused);
                }
            });
            ui.end_row();
            ui.label("buffer");
            let fraction = status.held_bytes as f32 / status.budget_bytes.max(1) as f32;
            ui.add(
                egui::ProgressBar::new(fraction.clamp(0.0, 1.0))
                    .text(format!(
                        "{:.0} of {:.0} MiB, {:.1} s",
                        megabytes(status.held_bytes),
                        megabytes(status.budget_bytes),
                        status.held_span_s
                    ))
                    .desired_width(220.0),
            );
            ui.end_row();
            if status.buffer_dropped > 0 {
                ui.label("");
                ui.colored_label(
                    CHANGED,
                    format!(
                        "{} messages let go early (the budget is full)",
                        status.buffer_dropped
                    ),
                );
                ui.end_row();
            }
        });
    if let Some(shown) = &live.last_shown {
        ui.weak(format!(
            "frame {} (stamp {} ns) shown {:.1} ms after it arrived",
            shown.number,
            shown.stamp_ns,
            shown.latency.as_secs_f64() * 1e3
        ));
    }
}

fn camera_ui(ui: &mut egui::Ui, live: &LiveView) {
    let Some(status) = &live.status else { return };
    match &status.camera {
        Some(camera) => {
            ui.label(format!("camera: {camera}"));
        }
        None => {
            ui.weak("camera: none chosen yet");
        }
    }
    for missing in &status.missing {
        ui.add(egui::Label::new(RichText::new(missing.as_str()).color(CHANGED)).wrap());
    }
}

fn topics_ui(ui: &mut egui::Ui, live: &LiveView) {
    let Some(status) = &live.status else { return };
    egui::CollapsingHeader::new(format!("topics ({})", status.topics.len()))
        .id_salt("live-topics")
        .default_open(true)
        .show(ui, |ui| {
            // Like `ros2 topic hz` and `ros2 topic list -t`: the rate and the name, the type
            // under it; long names are cut to the panel's width (whole on hover).
            for topic in &status.topics {
                let rate = topic
                    .rate_hz
                    .map_or_else(|| "–".to_owned(), |hz| format!("{hz:.1} Hz"));
                ui.horizontal(|ui| {
                    ui.add_sized([56.0, 14.0], egui::Label::new(rate));
                    ui.add(egui::Label::new(RichText::new(&topic.topic).monospace()).truncate())
                        .on_hover_text(format!(
                            "{}\n{}\n{} messages, {:.1} MiB",
                            topic.topic,
                            topic.schema,
                            topic.messages,
                            megabytes(usize::try_from(topic.bytes).unwrap_or(usize::MAX))
                        ));
                });
                ui.horizontal(|ui| {
                    ui.add_space(62.0);
                    ui.add(
                        egui::Label::new(RichText::new(&topic.schema).small().weak()).truncate(),
                    );
                });
            }
        });
}

fn log_ui(ui: &mut egui::Ui, live: &LiveView) {
    if live.log.is_empty() {
        return;
    }
    egui::CollapsingHeader::new(format!("log ({})", live.log.len()))
        .id_salt("live-log")
        .default_open(true)
        .show(ui, |ui| {
            let width = ui.available_width();
            egui::ScrollArea::vertical()
                .max_height(120.0)
                .max_width(width)
                .id_salt("live-log-lines")
                .stick_to_bottom(true)
                .show(ui, |ui| {
                    let skip = live.log.len().saturating_sub(LOG_SHOWN);
                    for line in live.log.iter().skip(skip) {
                        ui.add(egui::Label::new(RichText::new(line).small()).wrap());
                    }
                });
        });
}

/// Asks where the bag goes: a folder picked, the bag a new folder in it named by the time.
fn open_save_dialog(state: &mut PanelState) {
    let (sender, receiver) = channel();
    let spawned = std::thread::Builder::new()
        .name("pushdrag-save-dialog".to_owned())
        .spawn(move || {
            let chosen = rfd::FileDialog::new()
                .set_title("Save the live buffer as a ROS 2 bag: the folder to put it in")
                .pick_folder();
            let _ = sender.send(chosen);
        });
    if spawned.is_ok() {
        state.save_dialog = Some(receiver);
    }
}

fn poll_save_dialog(state: &mut PanelState, actions: &mut Vec<Action>) {
    let Some(receiver) = &state.save_dialog else {
        return;
    };
    match receiver.try_recv() {
        Ok(Some(parent)) => {
            state.save_dialog = None;
            actions.push(Action::SaveLive {
                seconds: state.save_seconds,
                folder: bag_folder_in(&parent),
            });
        }
        Ok(None) | Err(std::sync::mpsc::TryRecvError::Disconnected) => state.save_dialog = None,
        Err(std::sync::mpsc::TryRecvError::Empty) => {}
    }
}

/// A new bag folder in `parent`, named by the time (`live-20261217T101500Z`).
fn bag_folder_in(parent: &std::path::Path) -> PathBuf {
    let stamp: String = crate::store::now_rfc3339()
        .chars()
        .filter(|c| *c != '-' && *c != ':')
        .collect();
    parent.join(format!("live-{stamp}"))
}
