//! A/B: the plan of a baseline parameter set (the session's saved one, or a set pinned from the
//! sliders) beside the current plan. In 3D the plan not shown is drawn ghosted
//! (`targets/{id}/ab/stage{1,2,3}`, see [`crate::record::log_ghost_plan`]); `B` (or the panel's button) swaps which one is
//! drawn solid, the gripper following it; the panel lists each stage's decision under both,
//! the ones that differ marked. The baseline is planned on the frame's kept points, recounted
//! only when its block geometry differs from the current one, and kept until the frame, the
//! kept points or the baseline change. The workbench's side (switching it, drawing it) is in
//! `viewer_log`.

use super::view::View;
use crate::model::{BlockCounts, PARAM_SPECS, ParamGroup, Params};
use crate::planner::{Plan, Stage, Strategy};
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
    /// The robot's planner's parameters, as last read from its node.
    Robot(Params),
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

/// The baseline's plans of `view` under `params`, made again only when what they depend on
/// changed since `cache` was made.
pub(super) fn cached_plans<'a>(
    cache: &'a mut Option<AbPlans>,
    view: &View,
    params: Params,
) -> &'a AbPlans {
    let key = plans_key(view, &params);
    if cache.as_ref().is_some_and(|cached| cached.key != key) {
        *cache = None;
    }
    cache.get_or_insert_with(|| AbPlans {
        targets: plan_baseline(view, &params),
        params,
        key,
    })
}
