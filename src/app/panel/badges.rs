//! The session list's outcome badges: per target a coloured glyph per stage (success,
//! failure, unknown, no obstacle) and the whole pick's on a coloured plate, with a tooltip
//! that says it in words; a bag's attempts summed up beside them.

use crate::app::entry::Badge;
use crate::app::sessions::Entry;
use rerun::external::egui::{self, Color32};

pub(super) fn badge_colour(badge: Badge) -> Color32 {
    match badge {
        Badge::Success => Color32::from_rgb(80, 200, 110),
        Badge::Failure => Color32::from_rgb(240, 85, 80),
        Badge::Unknown => Color32::from_gray(150),
        Badge::NoObstacle => Color32::from_rgb(120, 170, 220),
    }
}

pub(super) fn badge_glyph(badge: Badge) -> &'static str {
    match badge {
        Badge::Success => "✔",
        Badge::Failure => "✖",
        Badge::Unknown => "?",
        Badge::NoObstacle => "○",
    }
}

const STAGE_NAMES: [&str; 3] = [
    "stage 1 (push, layer 4)",
    "stage 2 (rise, layers 2-3)",
    "stage 3 (drag, layer 1)",
];

/// One target's badge: `1 ✔✖○ ✖` (the whole pick's glyph on a plate of its colour).
fn target_badge_ui(ui: &mut egui::Ui, entry: &Entry, id: &str, badges: [Badge; 4], cause: &str) {
    let mut job = egui::text::LayoutJob::default();
    let format = |colour: Color32| egui::TextFormat {
        color: colour,
        font_id: egui::FontId::monospace(13.0),
        ..Default::default()
    };
    job.append(id, 0.0, format(Color32::from_gray(200)));
    job.append(" ", 0.0, format(Color32::from_gray(200)));
    for badge in &badges[..3] {
        job.append(badge_glyph(*badge), 0.0, format(badge_colour(*badge)));
    }
    let whole = badges[3];
    job.append(" ", 0.0, format(Color32::from_gray(200)));
    job.append(
        &format!(" {} ", badge_glyph(whole)),
        0.0,
        egui::TextFormat {
            background: badge_colour(whole).gamma_multiply(0.45),
            ..format(Color32::WHITE)
        },
    );
    let mut tooltip = format!("target {id} of {}\n", entry.name);
    for (name, badge) in STAGE_NAMES.iter().zip(&badges[..3]) {
        tooltip.push_str(&format!(
            "{} {name}: {}\n",
            badge_glyph(*badge),
            badge.as_str()
        ));
    }
    tooltip.push_str(&format!(
        "{} whole pick: {}",
        badge_glyph(whole),
        whole.as_str()
    ));
    if !cause.is_empty() {
        tooltip.push_str(&format!("\ncause: {cause}"));
    }
    ui.label(job).on_hover_text(tooltip);
}

/// A bag's attempts summed up: `attempts ✖2 ✔5 ?1`, the failures named in the tooltip.
fn attempts_badge_ui(ui: &mut egui::Ui, entry: &Entry) {
    let attempts: Vec<_> = entry
        .picks
        .iter()
        .filter(|p| matches!(p.pick, crate::formats::session::Pick::Attempt { .. }))
        .collect();
    if attempts.is_empty() {
        return;
    }
    let failed: Vec<_> = attempts.iter().filter(|p| p.is_failure()).collect();
    let succeeded = attempts
        .iter()
        .filter(|p| {
            !p.is_failure() && p.outcomes[3] == crate::formats::session::StageOutcome::Success
        })
        .count();
    let unknown = attempts.len() - failed.len() - succeeded;
    let mut job = egui::text::LayoutJob::default();
    let format = |colour: Color32| egui::TextFormat {
        color: colour,
        font_id: egui::FontId::monospace(13.0),
        ..Default::default()
    };
    job.append("attempts ", 0.0, format(Color32::from_gray(200)));
    for (badge, count) in [
        (Badge::Failure, failed.len()),
        (Badge::Success, succeeded),
        (Badge::Unknown, unknown),
    ] {
        if count > 0 {
            job.append(
                &format!("{}{count} ", badge_glyph(badge)),
                0.0,
                format(badge_colour(badge)),
            );
        }
    }
    let mut tooltip = format!("{} pick attempts marked in the bag", attempts.len());
    for pick in &failed {
        if let crate::formats::session::Pick::Attempt { frame, target } = &pick.pick {
            tooltip.push_str(&format!("\n✖ target {target} at frame {frame}"));
            if !pick.cause_tag.is_empty() {
                tooltip.push_str(&format!(" ({})", pick.cause_tag));
            }
        }
    }
    ui.label(job).on_hover_text(tooltip);
}

/// Every badge of an entry: its targets', then its attempts' sum.
pub(super) fn entry_badges_ui(ui: &mut egui::Ui, entry: &Entry) {
    for (id, outcomes) in &entry.badges {
        let cause = entry
            .picks
            .iter()
            .find(|p| p.pick == crate::formats::session::Pick::Target(id.clone()))
            .map_or("", |p| p.cause_tag.as_str());
        target_badge_ui(ui, entry, id, entry.target_badges(id, outcomes), cause);
    }
    attempts_badge_ui(ui, entry);
}
