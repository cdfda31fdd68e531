//! Every frame of a bag planned in the background, so the operator sees where a decision
//! flips: a job of its own (beside the loader's, so jumping to a frame does not stop it)
//! decodes, filters, counts and plans each frame (or every Nth) under the tuning it was
//! given, streamed frame by frame through its [`JobRunner`], until done or cancelled. A change of a threshold
//! re-plans the finished frames from their kept counts at once; a change of the geometry or
//! the filter marks them stale (they need counting again).

use super::jobs::{JobContext, JobRunner, StartError};
use super::view::{Tuning, View};
use crate::input::{FrameRequest, analyse_frame};
use crate::input::{FrameSource, TargetRule};
use crate::model::{BlockCounts, ParamGroup, ParamKey, Params};
use crate::planner::{self, Plan, Strategy};
use crate::roi::Roi;
use std::path::PathBuf;
use std::sync::Arc;

/// One target of one planned frame: its RoI and counts (kept for re-planning) and plan.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTarget {
    pub id: String,
    pub roi: Roi,
    pub counts: BlockCounts,
    pub plan: Plan,
}

impl FrameTarget {
    /// The three stages' strategies.
    pub fn strategies(&self) -> [Strategy; 3] {
        [
            Strategy::Horizontal(self.plan.horizontal.strategy),
            Strategy::Vertical(self.plan.vertical.strategy),
            Strategy::Drag(self.plan.drag.strategy),
        ]
    }
}

/// One planned frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    pub frame: usize,
    pub stamp_ns: Option<u64>,
    pub targets: Vec<FrameTarget>,
}

enum Event {
    Frame(FramePlan),
    Failed(String),
}

/// The whole-bag plan of the shown input.
pub struct BagPlan {
    /// The entry it was made for.
    pub path: PathBuf,
    /// How many frames it plans (every `every`th of the bag's).
    pub total: usize,
    pub every: usize,
    /// The frames planned so far, in frame order.
    pub frames: Vec<FramePlan>,
    pub running: bool,
    /// The geometry or the filter changed after the frames were counted.
    pub stale: bool,
    pub error: Option<String>,
    /// When it started, and how long it took once done (not when cancelled or failed).
    pub started: std::time::Instant,
    pub took: Option<std::time::Duration>,
    /// What the frames were counted under.
    counted_with: Tuning,
    job: JobRunner<Event>,
}

impl BagPlan {
    /// The frames where some target's decision differs from the frame before.
    pub fn flips(&self) -> Vec<usize> {
        self.frames
            .windows(2)
            .filter(|pair| {
                let decisions = |plan: &FramePlan| -> Vec<(String, [Strategy; 3])> {
                    plan.targets
                        .iter()
                        .map(|t| (t.id.clone(), t.strategies()))
                        .collect()
                };
                decisions(&pair[0]) != decisions(&pair[1])
            })
            .map(|pair| pair[1].frame)
            .collect()
    }
}

/// Whether two parameter sets count alike (no geometry key differs).
fn count_alike(a: &Params, b: &Params) -> bool {
    ParamKey::ALL
        .iter()
        .filter(|key| key.spec().group == ParamGroup::Geometry)
        .all(|key| a.value(*key) == b.value(*key))
}

/// Why the whole-bag plan could not start.
#[derive(Debug, thiserror::Error)]
pub enum BagPlanError {
    #[error("planning every frame needs a bag of several frames")]
    OneFrame,
    #[error("planning the bag: {0}")]
    Start(#[from] StartError),
}

impl BagPlan {
    /// Starts planning every `every`th frame of the view's bag under its tuning of now.
    pub(super) fn start(view: &View, every: usize) -> Result<BagPlan, BagPlanError> {
        let every = every.max(1);
        let frames: Arc<FrameSource> = view.frames.clone();
        let total = frames.len().div_ceil(every);
        if frames.len() < 2 {
            return Err(BagPlanError::OneFrame);
        }
        let tuning = Tuning {
            params: view.params.clone(),
            hsi_filter: view.hsi_filter.clone(),
        };
        let rule = TargetRule::of(view.session.as_ref());
        let cloud_path = view.cloud_path.clone();
        let targets_file = view.session.as_ref().map_or_else(
            || view.cloud_path.clone(),
            crate::formats::session::Session::file,
        );
        let job_tuning = tuning.clone();
        let mut job = JobRunner::new("pushdrag-bag-plan");
        let started = job.start_streaming(
            "planning every frame",
            move |context: &JobContext<Event>| {
                for frame in (0..frames.len()).step_by(every) {
                    if context.is_cancelled() {
                        return;
                    }
                    let shown = match frames.get(frame, &cloud_path) {
                        Ok(shown) => shown,
                        Err(error) => {
                            context.send(Event::Failed(error.to_string()));
                            return;
                        }
                    };
                    let analysed = analyse_frame(&FrameRequest {
                        frame: &shown,
                        source: rule.source(&shown),
                        targets_file: rule.has_session_targets().then_some(targets_file.as_path()),
                        hsi_filter: &job_tuning.hsi_filter,
                        params: &job_tuning.params,
                    });
                    let analysis = match analysed {
                        Ok(analysis) => analysis,
                        Err(error) => {
                            context.send(Event::Failed(error.to_string()));
                            return;
                        }
                    };
                    let targets = analysis
                        .targets
                        .into_iter()
                        .map(|(id, planned)| FrameTarget {
                            id,
                            roi: planned.roi,
                            counts: planned.counts,
                            plan: planned.plan,
                        })
                        .collect();
                    let planned = FramePlan {
                        frame,
                        stamp_ns: shown.stamp_ns,
                        targets,
                    };
                    if !context.send(Event::Frame(planned)) {
                        return;
                    }
                }
            },
        );
        started?;
        Ok(BagPlan {
            path: view.path.clone(),
            total,
            every,
            frames: Vec::with_capacity(total),
            running: true,
            stale: false,
            error: None,
            started: std::time::Instant::now(),
            took: None,
            counted_with: tuning,
            job,
        })
    }

    /// Stops the plan in progress (what it planned stays).
    pub(super) fn cancel(&mut self) {
        self.job.cancel();
        self.running = false;
    }

    /// Takes the frames the whole-bag plan finished; returns whether any arrived.
    /// `params`: the view's now (a frame counted under others is planned again).
    pub(super) fn take_planned(&mut self, params: Option<&Params>) -> bool {
        let plan = self;
        let mut changed = false;
        while let Some(event) = plan.job.try_take() {
            changed = true;
            match event {
                Event::Frame(mut frame) => {
                    // A threshold changed while it ran: planned again from its counts.
                    if let Some(params) = params.filter(|p| **p != plan.counted_with.params)
                        && !plan.stale
                    {
                        for target in &mut frame.targets {
                            target.plan = planner::plan(&target.roi, &target.counts, params);
                        }
                    }
                    plan.frames.push(frame);
                }
                Event::Failed(error) => {
                    plan.error = Some(error);
                    plan.running = false;
                }
            }
        }
        // The job ended having planned every frame.
        if plan.running && !plan.job.is_running() {
            plan.running = false;
            plan.took = Some(plan.started.elapsed());
            changed = true;
        }
        changed
    }

    /// Brings the whole-bag plan in line with the view's tuning after a change: re-planned
    /// from the kept counts when they still hold, else marked stale.
    pub(super) fn follow_tuning(&mut self, view: &View) {
        let plan = self;
        if plan.path != view.path {
            return;
        }
        if !count_alike(&plan.counted_with.params, &view.params)
            || plan.counted_with.hsi_filter != view.hsi_filter
        {
            plan.stale = true;
            return;
        }
        for frame in &mut plan.frames {
            for target in &mut frame.targets {
                target.plan = planner::plan(&target.roi, &target.counts, &view.params);
            }
        }
    }
}
