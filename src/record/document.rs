//! The decision document: everything a bug report needs, as markdown.

use super::{RecordContext, TargetRecord};
use crate::formats::session::Outcome;
use crate::model::{BlockName, Cloud, Layer, PARAM_SPECS, ParamKind, Row};
use crate::perception::hsi::{FilterResult, HsiFilter};
use crate::planner::Stage;
use std::fmt::Write;

use crate::model::millimetres_text as mm;

/// What the decision documents say of a cloud, counted once per frame (not per target or
/// per re-plan: a pass over 407,040 points is most of a re-plan's time).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CloudFacts {
    pub points: usize,
    pub finite: usize,
}

impl CloudFacts {
    pub fn of(cloud: &Cloud) -> CloudFacts {
        CloudFacts {
            points: cloud.len(),
            finite: cloud.finite_count(),
        }
    }
}

/// The markdown of one target's decision document.
pub fn decision_markdown(
    context: &RecordContext<'_>,
    target: &TargetRecord<'_>,
    cloud: Option<CloudFacts>,
    filter: Option<(&HsiFilter, &FilterResult)>,
) -> String {
    let params = context.params;
    let plan = target.plan;
    let roi = target.roi;
    let mut text = String::new();
    let _ = writeln!(text, "# {} — target {}\n", context.title, target.id);
    let fruit = roi.target;
    let _ = writeln!(
        text,
        "Fruit centre ({}, {}, {}) mm, size {} x {} x {} mm (RoI frame: x right, y towards the \
         table, z up).\n",
        mm(fruit.center.x),
        mm(fruit.center.y),
        mm(fruit.center.z),
        mm(fruit.size.x),
        mm(fruit.size.y),
        mm(fruit.size.z)
    );
    let mut notes = notes(target, cloud, params.min_points);
    match filter {
        Some((_, result)) if result.colourless => notes.push(
            "The cloud has no colour: the HSI filter could not run and kept every point."
                .to_owned(),
        ),
        Some((filter, result)) => {
            let by_rule: Vec<String> = filter
                .rules
                .iter()
                .zip(&result.dropped_by_rule)
                .map(|(rule, count)| format!("{} {count}", rule.name))
                .collect();
            let finite = cloud.map_or(result.kept.len(), |facts| facts.finite);
            notes.push(format!(
                "The HSI filter dropped {} of {finite} finite points ({}); they are in \
                 `cloud/filtered`.",
                result.dropped(),
                by_rule.join(", ")
            ));
        }
        None => {}
    }
    if !notes.is_empty() {
        let _ = writeln!(text, "## Notes\n");
        for note in &notes {
            let _ = writeln!(text, "- {note}");
        }
        let _ = writeln!(text);
    }
    let _ = writeln!(text, "## Decisions\n");
    for summary in plan.stage_summaries() {
        let _ = writeln!(
            text,
            "{n}. **Stage {n}, {} ({}): {}.** {}",
            summary.stage.as_str(),
            summary.layers,
            summary.strategy,
            summary.reason,
            n = summary.stage.number()
        );
    }
    let _ = writeln!(text);
    if let Some((gripper_frame, deviations)) = target.executed {
        let _ = writeln!(
            text,
            "## Executed path

The arm's path ({gripper_frame} on /tf) inside the RoI, against \
             the plan; the largest distance of its points from the planned path, by the stage \
             of the nearest planned segment:\n"
        );
        for stage in Stage::ALL {
            let _ = writeln!(
                text,
                "- stage {} {}: {}",
                stage.number(),
                stage.as_str(),
                deviations[stage.index()].map_or_else(
                    || "no executed point".to_owned(),
                    |d| format!("{} mm", mm(d))
                )
            );
        }
        let _ = writeln!(text);
    }
    if let Some(robustness) = target.robustness {
        text.push_str(&robustness_markdown(robustness));
    }
    if let Some((_, outcome)) = context.outcomes.iter().find(|(id, _)| id == target.id) {
        let _ = writeln!(text, "## Outcome\n\n{outcome}\n");
    }
    let _ = writeln!(
        text,
        "## Block counts\n\nSeen from above, the table (rear) at the top; **bold** = occupied \
         (at least min_points {}).\n",
        params.min_points
    );
    for layer in Layer::ALL {
        let (low, high) = roi.layer_extent(layer);
        let _ = writeln!(
            text,
            "**Layer {}** (z {} to {} mm)\n\n| | L | C | R |\n|---|---:|---:|---:|",
            layer.number(),
            mm(low),
            mm(high)
        );
        for row in [Row::R, Row::C, Row::F] {
            let name = match row {
                Row::R => "R",
                Row::C => "C",
                Row::F => "F",
            };
            let cells: Vec<String> = BlockName::ALL
                .into_iter()
                .filter(|b| b.row == row)
                .map(|block| {
                    let count = target.counts.get(layer, block);
                    if count >= params.min_points {
                        format!("**{count}**")
                    } else {
                        count.to_string()
                    }
                })
                .collect();
            let _ = writeln!(text, "| {name} | {} |", cells.join(" | "));
        }
        let _ = writeln!(text);
    }
    let _ = writeln!(
        text,
        "## Waypoints\n\n| t [s] | x [mm] | y [mm] | z [mm] | stage |\n|---:|---:|---:|---:|---|"
    );
    for waypoint in &plan.waypoints {
        let p = waypoint.position;
        let _ = writeln!(
            text,
            "| {:.3} | {} | {} | {} | {} |",
            waypoint.t,
            mm(p.x),
            mm(p.y),
            mm(p.z),
            waypoint.stage.as_str()
        );
    }
    let _ = writeln!(
        text,
        "\n## Parameters\n\n| key | value | meaning |\n|---|---:|---|"
    );
    for spec in PARAM_SPECS {
        let value = params.value(spec.key);
        let unit = match spec.kind {
            ParamKind::Count { .. } => String::new(),
            ParamKind::Positive { unit, .. } => format!(" {unit}"),
        };
        let _ = writeln!(
            text,
            "| `{}` | {value}{unit} | {} |",
            spec.name(),
            spec.meaning
        );
    }
    let _ = writeln!(
        text,
        "\n*pushdrag {} — the kinematic plan of the push-and-drag method.*",
        env!("CARGO_PKG_VERSION")
    );
    text
}

/// What is unusual about this input, in words.
fn notes(target: &TargetRecord<'_>, cloud: Option<CloudFacts>, min_points: u32) -> Vec<String> {
    let mut notes = Vec::new();
    match cloud {
        None => notes.push(
            "Planned from an occupancy pattern: occupied blocks count min_points, free ones 0."
                .to_owned(),
        ),
        Some(cloud) if cloud.points == 0 => {
            notes.push("The cloud is empty: every block counts 0 points.".to_owned())
        }
        Some(cloud) => {
            let finite = cloud.finite;
            if finite < cloud.points {
                notes.push(format!(
                    "{} of {} points have no finite position (NaN) and are ignored.",
                    cloud.points - finite,
                    cloud.points
                ));
            }
            if finite == 0 {
                notes.push("No point of the cloud is finite.".to_owned());
            }
        }
    }
    let total: u32 = target.counts.counts.iter().flatten().sum();
    if cloud.is_some() && total == 0 {
        notes.push("No cloud point lies in this target's 36 blocks.".to_owned());
    }
    let occupied = target
        .counts
        .counts
        .iter()
        .flatten()
        .filter(|&&count| count >= min_points)
        .count();
    if occupied == 36 {
        notes.push(
            "All 36 blocks are occupied: the fallbacks apply (front entry below, drag towards \
             C_F above)."
                .to_owned(),
        );
    }
    notes
}

/// A target's outcome labels as markdown lines, for its decision document.
pub fn outcome_markdown(outcome: &Outcome) -> String {
    let mut text = format!(
        "- horizontal: {}\n- vertical: {}\n- drag: {}\n- whole: {}\n",
        outcome.horizontal.as_str(),
        outcome.vertical.as_str(),
        outcome.drag.as_str(),
        outcome.whole.as_str()
    );
    if !outcome.cause.is_empty() || !outcome.cause_tag.is_empty() {
        text.push_str(&format!(
            "- cause: {} (`{}`)\n",
            outcome.cause, outcome.cause_tag
        ));
    }
    if !outcome.note.is_empty() {
        text.push_str(&format!("- note: {}\n", outcome.note));
    }
    if !outcome.by.is_empty() || !outcome.at.is_empty() {
        text.push_str(&format!("- labelled by {} at {}\n", outcome.by, outcome.at));
    }
    text
}

/// How robust the decisions are: each stage's strategies over the perturbed samples, and the
/// blocks nearest to flipping their occupancy.
pub fn robustness_markdown(robustness: &crate::perception::robustness::Robustness) -> String {
    let mut text = String::new();
    let model = robustness.model;
    let _ = writeln!(
        text,
        "## Robustness\n\nOver {} samples (seed {}) of the box and the depth as a detector and \
         a D435 err (centre {} mm, size {} %, depth {} mm, one standard deviation):\n",
        robustness.samples,
        robustness.seed,
        mm(model.centre_sigma_m),
        model.size_sigma * 100.0,
        mm(model.depth_sigma_m)
    );
    for (stage, shares) in Stage::ALL.iter().zip(&robustness.stages) {
        let parts: Vec<String> = shares
            .iter()
            .filter(|(_, share)| *share > 0.0)
            .map(|(strategy, share)| format!("{} {:.0} %", strategy.as_str(), share * 100.0))
            .collect();
        let _ = writeln!(
            text,
            "- stage {} {}: {}",
            stage.number(),
            stage.as_str(),
            parts.join(", ")
        );
    }
    let nearest = robustness.nearest_flips(3);
    let closest: Vec<String> = nearest
        .iter()
        .map(|(points, layer, block)| format!("{block} of layer {} ({points})", layer.number()))
        .collect();
    let _ = writeln!(
        text,
        "\nNearest to flipping (points to add or take away): {}.\n",
        closest.join(", ")
    );
    text
}
