//! Research tools over sets of sessions: success tables like the paper's Fig. 9 (per stage
//! and for the whole pick, with Wilson 95 % intervals, grouped by a tag), what-if replays of
//! a parameter change, and parameter sweeps. The tables are data here; the commands print
//! them as text, JSON or CSV; [`charts`] draws them as PNG or SVG charts and `record::charts` as
//! Rerun recordings.

pub mod charts;
pub mod season;
mod sweep_values;
pub mod whatif_table;

pub use sweep_values::{SweepSpecError, sweep_values};

use crate::formats::session::{Outcome, Session, StageOutcome};
use crate::model::{BlockCounts, BlockName, Params, TargetBox};
use crate::planner::{self, Plan, Stage, Strategy};
use crate::roi::Roi;

/// A column of a success table: one of the three stages, or the whole pick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Column {
    Stage(Stage),
    Whole,
}

/// The whole pick's place in a row's per-column tallies (after the three stages).
pub const WHOLE: usize = 3;

impl Column {
    /// The three stages and the whole pick, in table order.
    pub const ALL: [Column; 4] = [
        Column::Stage(Stage::Horizontal),
        Column::Stage(Stage::Vertical),
        Column::Stage(Stage::Drag),
        Column::Whole,
    ];

    /// The key in JSON and CSV: `horizontal`, `vertical`, `drag`, `whole`.
    pub fn key(self) -> &'static str {
        match self {
            Column::Stage(stage) => stage.as_str(),
            Column::Whole => "whole",
        }
    }

    /// The heading in text tables.
    pub fn title(self) -> &'static str {
        match self {
            Column::Stage(stage) => stage.title(),
            Column::Whole => "whole pick",
        }
    }
}

/// Whether any block of the stage's layers is occupied (the fruit's own points are not
/// counted, so its central blocks only hold obstacles).
pub fn has_obstacles(counts: &BlockCounts, stage: Stage, min_points: u32) -> bool {
    stage.layers().iter().any(|&layer| {
        BlockName::ALL
            .iter()
            .any(|&name| counts.is_occupied(layer, name, min_points))
    })
}

/// The Wilson score interval at 95 % for `successes` of `attempts` (none for no attempt).
pub fn wilson_95(successes: u64, attempts: u64) -> Option<[f64; 2]> {
    if attempts == 0 {
        return None;
    }
    let z = 1.959_963_984_540_054_f64;
    let n = attempts as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let centre = p + z2 / (2.0 * n);
    let spread = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    let scale = 1.0 + z2 / n;
    Some([
        ((centre - spread) / scale).max(0.0),
        ((centre + spread) / scale).min(1.0),
    ])
}

/// Attempts and successes of one stage (or the whole pick) in one group.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    pub attempts: u64,
    pub successes: u64,
}

impl Tally {
    pub fn rate(&self) -> Option<f64> {
        (self.attempts > 0).then(|| self.successes as f64 / self.attempts as f64)
    }

    pub fn ci95(&self) -> Option<[f64; 2]> {
        wilson_95(self.successes, self.attempts)
    }

    fn add(&mut self, success: bool) {
        self.attempts += 1;
        self.successes += u64::from(success);
    }
}

/// One target of a session set: where it is, its tags, its box, its counts (as the session's
/// parameters count them) and its outcome labels.
#[derive(Clone, Debug)]
pub struct StudyTarget {
    pub session: String,
    pub id: String,
    pub tags: Vec<(String, String)>,
    pub target: TargetBox,
    pub counts: BlockCounts,
    /// The session's own parameters (its decisions as made).
    pub params: Params,
    pub outcome: Option<Outcome>,
    /// Counted from a cloud (a geometry change needs a recount), or given as occupied blocks.
    pub from_cloud: bool,
    /// The bag frame of a pick attempt (`[[attempts]]`); none for a session's own target.
    pub attempt_frame: Option<usize>,
}

impl StudyTarget {
    pub fn tag(&self, key: &str) -> &str {
        self.tags
            .iter()
            .find(|(k, _)| k == key)
            .map_or("(none)", |(_, v)| v.as_str())
    }

    /// The plan under `params`, on the counts already made.
    pub fn plan(&self, params: &Params) -> Plan {
        planner::plan(&Roi::new(self.target, params), &self.counts, params)
    }
}

/// The targets of a session whose counts are known: `counted` gives them for a session with a
/// cloud (the caller reads and analyses it, and says why it cannot).
pub fn study_targets<E>(
    session: &Session,
    counted: impl FnOnce(&Session) -> Result<Vec<(String, BlockCounts)>, E>,
) -> Result<Vec<StudyTarget>, E> {
    let counts: Vec<(String, BlockCounts)> = if session.cloud.is_none() {
        session
            .targets
            .iter()
            .map(|t| {
                let occupied = t.occupied.as_deref().unwrap_or(&[]);
                (
                    t.id.clone(),
                    BlockCounts::from_occupied(occupied, session.params.min_points),
                )
            })
            .collect()
    } else {
        counted(session)?
    };
    Ok(counts
        .into_iter()
        .filter_map(|(id, counts)| {
            let target = session.targets.iter().find(|t| t.id == id);
            let target_box = target.map(|t| t.target)?;
            Some(StudyTarget {
                session: session.name.clone(),
                id,
                tags: session.tags.clone(),
                target: target_box,
                counts,
                params: session.params.clone(),
                outcome: target.and_then(|t| t.outcome.clone()),
                from_cloud: session.cloud.is_some(),
                attempt_frame: None,
            })
        })
        .collect())
}

/// A session's pick attempts as study targets (`1 @ frame 42`, named by the frame each was
/// found at), each counted in its frame's analysis (`analyses`, as
/// [`crate::input::analyse_attempt_frames`] gives them); orphaned attempts are left out.
pub fn attempt_targets(
    session: &Session,
    analyses: &crate::input::AttemptAnalyses,
) -> Result<Vec<StudyTarget>, ResearchError> {
    let mut targets = Vec::new();
    for (attempt, place) in session.attempts.iter().zip(&analyses.places) {
        let Some(frame) = place.frame() else {
            continue;
        };
        let planned = analyses
            .frames
            .iter()
            .find(|(analysed, _)| *analysed == frame)
            .and_then(|(_, analysis)| {
                analysis
                    .targets
                    .iter()
                    .find(|(id, _)| *id == attempt.target)
            })
            .map(|(_, planned)| planned)
            .ok_or_else(|| ResearchError::AttemptTargetMissing {
                attempt: attempt.name(),
                frame,
                target: attempt.target.clone(),
            })?;
        targets.push(StudyTarget {
            session: session.name.clone(),
            id: format!("{} @ frame {frame}", attempt.target),
            tags: session.tags.clone(),
            target: planned.roi.target,
            counts: planned.counts,
            params: session.params.clone(),
            outcome: attempt.outcome.clone(),
            from_cloud: true,
            attempt_frame: Some(frame),
        });
    }
    Ok(targets)
}

/// A pick attempt no frame of its bag has: named, never counted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OrphanAttempt {
    pub session: String,
    pub target: String,
    /// The frame index it was saved at.
    pub frame: usize,
    pub stamp_ns: Option<u64>,
    /// Whether it was labelled (its outcome is what is not counted).
    pub labelled: bool,
}

/// The orphaned attempts of a session, from their places.
pub fn orphan_attempts(
    session: &Session,
    places: &[crate::input::AttemptPlace],
) -> Vec<OrphanAttempt> {
    session
        .attempts
        .iter()
        .zip(places)
        .filter(|(_, place)| place.frame().is_none())
        .map(|(attempt, _)| OrphanAttempt {
            session: session.name.clone(),
            target: attempt.target.clone(),
            frame: attempt.frame,
            stamp_ns: attempt.stamp_ns,
            labelled: attempt.outcome.is_some(),
        })
        .collect()
}

/// One group of the success table.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupRow {
    pub tag: String,
    /// Horizontal, vertical, drag, whole.
    pub stages: [Tally; 4],
    /// Labelled targets left out because no layer had an obstacle.
    pub without_obstacles: u64,
}

/// What `report --by` groups labelled targets by: a session tag's value, or the failure-cause
/// tag of the target's outcome (`cause`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GroupBy {
    Tag(String),
    Cause,
}

impl GroupBy {
    /// `cause` is the outcome's cause tag; any other name a session tag.
    pub fn parse(name: &str) -> GroupBy {
        match name {
            "cause" => GroupBy::Cause,
            _ => GroupBy::Tag(name.to_owned()),
        }
    }

    pub fn name(&self) -> &str {
        match self {
            GroupBy::Tag(name) => name,
            GroupBy::Cause => "cause",
        }
    }

    /// The target's value: its session's tag (`(none)` without it), or its outcome's cause
    /// tag (`(none)` when empty).
    pub fn value_of<'t>(&self, target: &'t StudyTarget) -> &'t str {
        match self {
            GroupBy::Tag(name) => target.tag(name),
            GroupBy::Cause => target
                .outcome
                .as_ref()
                .map(|outcome| outcome.cause_tag.as_str())
                .filter(|cause| !cause.is_empty())
                .unwrap_or("(none)"),
        }
    }
}

/// A group's name: the values of `by` joined by ` / ` (`all` without keys).
pub fn group_name(target: &StudyTarget, by: &[GroupBy]) -> String {
    if by.is_empty() {
        return "all".to_owned();
    }
    by.iter()
        .map(|key| key.value_of(target))
        .collect::<Vec<_>>()
        .join(" / ")
}

/// The success table: per group (the values of the `by` keys, or one group `all`), per stage the
/// labelled attempts with obstacles in that stage's layers and their successes (a stage
/// labelled unknown is left out of that stage); the whole pick counts attempts with an
/// obstacle somewhere, a success when every stage with obstacles succeeded, a failure when
/// one failed (unknown otherwise, left out). Attempts without any obstacle are left out, as
/// in the paper.
pub fn success_table(targets: &[StudyTarget], by: &[GroupBy]) -> Vec<GroupRow> {
    let mut rows: Vec<GroupRow> = Vec::new();
    for target in targets {
        let Some(outcome) = &target.outcome else {
            continue;
        };
        let tag = group_name(target, by);
        let index = match rows.iter().position(|r| r.tag == tag) {
            Some(index) => index,
            None => {
                rows.push(GroupRow {
                    tag,
                    stages: [Tally::default(); 4],
                    without_obstacles: 0,
                });
                rows.len() - 1
            }
        };
        let row = &mut rows[index];
        let min_points = target.params.min_points;
        let mut any_obstacle = false;
        let mut failed = false;
        let mut unknown = false;
        for stage in Stage::ALL {
            if !has_obstacles(&target.counts, stage, min_points) {
                continue;
            }
            any_obstacle = true;
            match stage_outcome(outcome, stage) {
                StageOutcome::Success => row.stages[stage.index()].add(true),
                StageOutcome::Failure => {
                    row.stages[stage.index()].add(false);
                    failed = true;
                }
                StageOutcome::Unknown => unknown = true,
            }
        }
        if !any_obstacle {
            row.without_obstacles += 1;
            continue;
        }
        let whole = &mut row.stages[WHOLE];
        if failed {
            whole.add(false);
        } else if !unknown {
            whole.add(true);
        }
    }
    rows.sort_by(|a, b| a.tag.cmp(&b.tag));
    rows
}

/// A target's three strategies.
pub fn strategies(plan: &Plan) -> [Strategy; 3] {
    plan.strategies()
}

/// One target whose decisions a change alters.
#[derive(Clone, Debug, PartialEq)]
pub struct Change {
    pub session: String,
    pub id: String,
    /// Per stage: old and new strategy (equal when unchanged).
    pub stages: [(Strategy, Strategy); 3],
    pub outcome: Option<Outcome>,
}

impl Change {
    pub fn changed_stages(&self) -> impl Iterator<Item = Stage> + '_ {
        Stage::ALL
            .into_iter()
            .filter(|s| self.stages[s.index()].0 != self.stages[s.index()].1)
    }
}

/// Re-plans every target under its session's parameters with `apply` on top, on the counts
/// already made; returns the targets whose decisions change.
pub fn what_if(targets: &[StudyTarget], apply: impl Fn(&mut Params)) -> Vec<Change> {
    targets
        .iter()
        .filter_map(|target| {
            let mut params = target.params.clone();
            apply(&mut params);
            let old = strategies(&target.plan(&target.params));
            let new = strategies(&target.plan(&params));
            (old != new).then(|| Change {
                session: target.session.clone(),
                id: target.id.clone(),
                stages: [(old[0], new[0]), (old[1], new[1]), (old[2], new[2])],
                outcome: target.outcome.clone(),
            })
        })
        .collect()
}

/// The recorded outcome of one stage (0, 1, 2) of a label.
pub fn stage_outcome(outcome: &Outcome, stage: Stage) -> StageOutcome {
    match stage {
        Stage::Horizontal => outcome.horizontal,
        Stage::Vertical => outcome.vertical,
        Stage::Drag => outcome.drag,
    }
}

/// One value of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    pub value: String,
    /// Per stage, each strategy's number of targets, in the planner's order.
    pub strategies: [Vec<(Strategy, u64)>; 3],
    /// Per stage, among labelled targets with obstacles in its layers and a known outcome:
    /// those whose strategy is unchanged from their session's own, and those changed.
    pub unchanged: [Tally; 3],
    pub changed: [Tally; 3],
}

/// Plans every target with each value of a parameter (`set(params, value)`, whose error is
/// passed on).
pub fn sweep<E>(
    targets: &[StudyTarget],
    values: &[String],
    set: impl Fn(&mut Params, &str) -> Result<(), E>,
) -> Result<Vec<SweepRow>, E> {
    let own: Vec<[Strategy; 3]> = targets
        .iter()
        .map(|t| strategies(&t.plan(&t.params)))
        .collect();
    values
        .iter()
        .map(|value| {
            let mut row = SweepRow {
                value: value.clone(),
                strategies: Stage::ALL
                    .map(|stage| Strategy::options(stage).iter().map(|&s| (s, 0)).collect()),
                unchanged: [Tally::default(); 3],
                changed: [Tally::default(); 3],
            };
            for (target, own) in targets.iter().zip(&own) {
                let mut params = target.params.clone();
                set(&mut params, value)?;
                let new = strategies(&target.plan(&params));
                for stage in Stage::ALL {
                    let index = stage.index();
                    if let Some(entry) = row.strategies[index]
                        .iter_mut()
                        .find(|(n, _)| *n == new[index])
                    {
                        entry.1 += 1;
                    }
                    let Some(outcome) = &target.outcome else {
                        continue;
                    };
                    if !has_obstacles(&target.counts, stage, target.params.min_points) {
                        continue;
                    }
                    let success = match stage_outcome(outcome, stage) {
                        StageOutcome::Success => true,
                        StageOutcome::Failure => false,
                        StageOutcome::Unknown => continue,
                    };
                    let tally = if new[index] == own[index] {
                        &mut row.unchanged[index]
                    } else {
                        &mut row.changed[index]
                    };
                    tally.add(success);
                }
            }
            Ok(row)
        })
        .collect()
}

/// Why a study cannot be made.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ResearchError {
    /// A pick attempt's frame has no target of the attempt's id.
    #[error("attempt {attempt}: frame {frame} has no target `{target}`")]
    AttemptTargetMissing {
        attempt: String,
        frame: usize,
        target: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ParamKey;

    #[test]
    fn wilson_matches_known_intervals() {
        let [low, high] = wilson_95(9, 10).expect("an interval");
        assert!(
            (low - 0.596).abs() < 5e-4 && (high - 0.982).abs() < 5e-4,
            "{low} {high}"
        );
        let [low, high] = wilson_95(0, 10).expect("an interval");
        assert!(low == 0.0 && (high - 0.2775).abs() < 5e-4, "{high}");
        assert_eq!(wilson_95(0, 0), None);
    }

    #[test]
    fn sweep_values_parse() {
        assert_eq!(
            sweep_values("t_h=0..8").expect("valid"),
            (
                ParamKey::ThresholdH,
                (0..=8).map(|v| v.to_string()).collect::<Vec<_>>()
            )
        );
        assert_eq!(
            sweep_values("t_h=2..8:3").expect("valid").1,
            vec!["2", "5", "8"]
        );
        assert_eq!(
            sweep_values("a_h=0.01..0.03:0.01").expect("valid").1,
            vec!["0.01", "0.02", "0.03"]
        );
        assert!(sweep_values("bogus=0..1").is_err());
        assert!(sweep_values("t_h=8..0").is_err());
        assert!(sweep_values("t_h=0..8:0").is_err());
    }
}
