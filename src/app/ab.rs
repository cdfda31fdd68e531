//! A/B: the plan of a baseline parameter set (the session's saved one, or a set pinned from the
//! sliders) beside the current plan. In 3D the plan not shown is drawn ghosted
//! (`targets/{id}/ab/stage{1,2,3}`, see [`record::log_ghost_plan`]); `B` (or the panel's button) swaps which one is
//! drawn solid, the gripper following it; the panel lists each stage's decision under both,
//! the ones that differ marked. The baseline is planned on the frame's kept points, recounted
//! only when its block geometry differs from the current one, and kept until the frame, the
//! kept points or the baseline change.

use super::workbench::{View, Workbench};
use crate::model::{BlockCounts, PARAM_SPECS, ParamGroup, Params};
use crate::planner::{Plan, Stage, Strategy};
use crate::record::{self, RecordError, TargetRecord};
use crate::roi::{Roi, count_points};
use std::path::PathBuf;
use std::sync::Arc;

/// Which parameter set the current plan is compared with.
#[derive(Clone, Debug, PartialEq)]
pub enum Baseline {
    /// The session's saved parameters (the defaults for a file opened alone).
    Saved,
    /// A set pinned from the sliders.
    Pinned(Params),
}

/// Which plan is drawn solid (the other is the ghost).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shown {
    Current,
    Baseline,
}

/// The A/B comparison asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct AbMode {
    pub baseline: Baseline,
    pub shown: Shown,
}

/// A target planned under the baseline.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineTarget {
    pub id: String,
    pub roi: Roi,
    pub counts: BlockCounts,
    pub plan: Plan,
}

/// The baseline's plans of one view, with what they were made from.
#[derive(Clone, Debug)]
pub struct AbPlans {
    pub params: Params,
    pub targets: Vec<BaselineTarget>,
    key: PlansKey,
}

/// What the baseline plans depend on: the entry, frame, the kept points (by identity) and the
/// baseline parameters.
#[derive(Clone, Debug, PartialEq)]
struct PlansKey {
    path: PathBuf,
    frame: usize,
    cloud: usize,
    kept: Vec<bool>,
    target_boxes: Vec<crate::model::TargetBox>,
    params: Params,
}

/// One stage's decision under both sets.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StageComparison {
    pub target: String,
    pub stage: Stage,
    pub current: Strategy,
    pub baseline: Strategy,
}

impl StageComparison {
    pub fn differs(&self) -> bool {
        self.current != self.baseline
    }
}

fn same_geometry(a: &Params, b: &Params) -> bool {
    PARAM_SPECS
        .iter()
        .filter(|spec| spec.group == ParamGroup::Geometry)
        .all(|spec| a.value(spec.key) == b.value(spec.key))
}

/// The view's targets planned under `baseline` on the frame's kept points: the current counts
/// when the block geometry is the same, else counted again.
pub fn plan_baseline(view: &View, baseline: &Params) -> Vec<BaselineTarget> {
    let analysis = &view.analysis;
    analysis
        .targets
        .iter()
        .map(|(id, planned)| {
            let (roi, counts) = if same_geometry(&view.params, baseline) {
                (planned.roi.clone(), planned.counts)
            } else {
                let roi = Roi::new(planned.roi.target, baseline);
                let counts = count_points(&roi, analysis.kept_positions());
                (roi, counts)
            };
            let plan = crate::planner::plan(&roi, &counts, baseline);
            BaselineTarget {
                id: id.clone(),
                roi,
                counts,
                plan,
            }
        })
        .collect()
}

/// Per target and stage, the current and the baseline decision.
pub fn compare(view: &View, plans: &AbPlans) -> Vec<StageComparison> {
    view.analysis
        .targets
        .iter()
        .zip(&plans.targets)
        .flat_map(|((id, planned), baseline)| {
            Stage::ALL.map(|stage| StageComparison {
                target: id.clone(),
                stage,
                current: planned.plan.strategy(stage),
                baseline: baseline.plan.strategy(stage),
            })
        })
        .collect()
}

fn plans_key(view: &View, params: &Params) -> PlansKey {
    PlansKey {
        path: view.path.clone(),
        frame: view.frame,
        cloud: Arc::as_ptr(&view.analysis.cloud_in_roi) as usize,
        kept: view.analysis.filter.kept.clone(),
        target_boxes: view
            .analysis
            .targets
            .iter()
            .map(|(_, planned)| planned.roi.target)
            .collect(),
        params: params.clone(),
    }
}

impl Workbench {
    /// Starts comparing with `baseline` (or stops, with `None`).
    pub fn set_ab(&mut self, baseline: Option<Baseline>) {
        self.ab = baseline.map(|baseline| AbMode {
            baseline,
            shown: self.ab.as_ref().map_or(Shown::Current, |ab| ab.shown),
        });
        self.log_ab_or_say();
    }

    /// Pins the current parameters as the baseline.
    pub fn pin_baseline(&mut self) {
        if let Some(view) = &self.view {
            let pinned = view.params.clone();
            self.set_ab(Some(Baseline::Pinned(pinned)));
        }
    }

    /// Swaps which plan is drawn solid (`B`); starts comparing with the saved set when off.
    pub fn swap_ab_shown(&mut self) {
        match &mut self.ab {
            Some(ab) => {
                ab.shown = match ab.shown {
                    Shown::Current => Shown::Baseline,
                    Shown::Baseline => Shown::Current,
                };
            }
            None => {
                self.ab = Some(AbMode {
                    baseline: Baseline::Saved,
                    shown: Shown::Baseline,
                })
            }
        }
        self.log_ab_or_say();
    }

    /// The baseline's parameters for the view.
    fn baseline_params(&self, view: &View) -> Option<Params> {
        match &self.ab.as_ref()?.baseline {
            Baseline::Saved => Some(view.saved_params.clone()),
            Baseline::Pinned(params) => Some(params.clone()),
        }
    }

    /// The baseline's plans of the view, made again only when what they depend on changed.
    pub fn ab_plans(&mut self) -> Option<&AbPlans> {
        let view = self.view.as_ref()?;
        let params = self.baseline_params(view)?;
        let key = plans_key(view, &params);
        if self
            .ab_cache
            .as_ref()
            .is_none_or(|cached| cached.key != key)
        {
            self.ab_cache = Some(AbPlans {
                targets: plan_baseline(view, &params),
                params,
                key,
            });
        }
        self.ab_cache.as_ref()
    }

    /// Draws the comparison: the plan not shown as the ghost, and the shown one solid (the
    /// gripper on the `pick` timeline following it); with A/B off, the ghost cleared.
    pub(super) fn log_ab(&mut self) -> Result<(), RecordError> {
        let mode = self.ab.clone();
        let plans = match &mode {
            Some(_) => self.ab_plans().cloned(),
            None => None,
        };
        let (Some(view), Some(rec)) = (&mut self.view, &self.rec) else {
            return Ok(());
        };
        let ids: Vec<String> = view
            .analysis
            .target_ids()
            .into_iter()
            .map(str::to_owned)
            .collect();
        let (Some(mode), Some(plans)) = (mode, plans) else {
            for id in &ids {
                record::clear_ghost_plan(rec, None, id)?;
            }
            rec.flush_async()?;
            return Ok(());
        };
        let mut sample_times = std::mem::take(&mut view.sample_times);
        sample_times.resize(view.analysis.targets.len(), Vec::new());
        for (index, ((id, planned), baseline)) in
            view.analysis.targets.iter().zip(&plans.targets).enumerate()
        {
            let (solid, ghost, ghost_name) = match mode.shown {
                Shown::Current => (None, &baseline.plan, "B (baseline)"),
                Shown::Baseline => (Some(baseline), &planned.plan, "A (current)"),
            };
            record::log_ghost_plan(rec, None, id, ghost, ghost_name)?;
            let record = match solid {
                Some(baseline) => TargetRecord {
                    id,
                    roi: &baseline.roi,
                    counts: &baseline.counts,
                    plan: &baseline.plan,
                    contacts: None,
                    executed: None,
                    robustness: None,
                },
                None => super::viewer_log::target_record(id, planned),
            };
            let params = match solid {
                Some(_) => &plans.params,
                None => &view.params,
            };
            sample_times[index] =
                record::log_plan_over(rec, None, &record, params, &sample_times[index])?;
        }
        view.sample_times = sample_times;
        rec.reset_time();
        rec.flush_async()?;
        Ok(())
    }

    pub(super) fn log_ab_or_say(&mut self) {
        if let Err(error) = self.log_ab() {
            self.error(format!("error: the viewer: {error}"));
        }
    }
}
