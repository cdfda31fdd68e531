//! The season's what-if as one table, for the app's panel under a slider: per stage, how many
//! targets change strategy when a tuning is applied on top of each session's own parameters,
//! how many of those were labelled failures in that stage, and the stage's success among the
//! changed and the unchanged labelled targets (with obstacles in its layers), with Wilson
//! intervals. Planned on the counts already made.

use super::{StudyTarget, Tally, has_obstacles, stage_outcome, strategies};
use crate::formats::session::StageOutcome;
use crate::model::{ParamKey, ParamValue, Params};
use crate::planner::{Stage, Strategy};

/// One stage's row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageWhatIf {
    /// Targets whose strategy in this stage changes.
    pub changed: u64,
    /// Of those, the ones labelled a failure in this stage.
    pub changed_failures: u64,
    /// The stage's success among labelled targets with obstacles in its layers: changed and
    /// unchanged.
    pub success_changed: Tally,
    pub success_unchanged: Tally,
}

/// The table: per stage, and how many targets it planned.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct WhatIfTable {
    pub stages: [StageWhatIf; 3],
    pub targets: u64,
}

/// Each target's strategies under its session's own parameters (made once per season).
pub fn own_strategies(targets: &[StudyTarget]) -> Vec<[Strategy; 3]> {
    targets
        .iter()
        .map(|target| strategies(&target.plan(&target.params)))
        .collect()
}

/// The table for `tuning` (keys and values) applied on top of each target's session's own
/// parameters; `own` from [`own_strategies`]. A value a session's parameters refuse leaves
/// that target as it was. `stop` is asked every 256 targets: a newer tuning supersedes this
/// one (`None` then).
pub fn what_if_table(
    targets: &[StudyTarget],
    own: &[[Strategy; 3]],
    tuning: &[(ParamKey, ParamValue)],
    stop: &dyn Fn() -> bool,
) -> Option<WhatIfTable> {
    let mut table = WhatIfTable::default();
    for (index, (target, own)) in targets.iter().zip(own).enumerate() {
        if index % 256 == 0 && stop() {
            return None;
        }
        let mut params: Params = target.params.clone();
        for &(key, value) in tuning {
            let _ = params.set_value(key, value);
        }
        let new = if params == target.params {
            *own
        } else {
            strategies(&target.plan(&params))
        };
        table.targets += 1;
        for stage in Stage::ALL {
            let row = &mut table.stages[stage.index()];
            let changed = new[stage.index()] != own[stage.index()];
            let outcome = target
                .outcome
                .as_ref()
                .map(|outcome| stage_outcome(outcome, stage));
            if changed {
                row.changed += 1;
                if outcome == Some(StageOutcome::Failure) {
                    row.changed_failures += 1;
                }
            }
            if !has_obstacles(&target.counts, stage, target.params.min_points) {
                continue;
            }
            let success = match outcome {
                Some(StageOutcome::Success) => true,
                Some(StageOutcome::Failure) => false,
                _ => continue,
            };
            let tally = if changed {
                &mut row.success_changed
            } else {
                &mut row.success_unchanged
            };
            tally.add(success);
        }
    }
    Some(table)
}
