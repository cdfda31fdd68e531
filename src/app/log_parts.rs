//! What a view logs, as functions of the view (or of a background job's copy of it): the
//! targets as the recording takes them, the cloud's entities, and the chosen parts of a view
//! logged into a stream. No state: the workbench's `viewer_log` decides when.

use super::view::View;
use crate::input::CameraPose;
use crate::model::Params;
use crate::perception::pipeline::FrameAnalysis;
use crate::record::{
    self, PreparedLog, RecordContext, RecordError, TargetRecord, outcome_markdown,
};
use rerun::RecordingStream;

impl View {
    /// The targets as the recording takes them.
    pub(super) fn target_records(&self) -> Vec<TargetRecord<'_>> {
        target_records(&self.analysis)
    }

    /// What the recording's documents say of the view.
    pub(super) fn record_context<'a>(
        &'a self,
        outcomes: &'a [(String, String)],
    ) -> RecordContext<'a> {
        RecordContext {
            title: &self.title,
            params: &self.params,
            outcomes,
        }
    }
}

/// Gives each target the arm's largest deviation from its plan per stage, when the view
/// follows the arm.
pub(super) fn add_executed<'a>(
    targets: &mut [TargetRecord<'a>],
    executed: Option<&'a crate::input::ExecutedArm>,
) {
    let Some(arm) = executed else { return };
    let points = arm.points();
    for target in targets {
        let deviations =
            crate::perception::executed::largest_deviation(target.roi, target.plan, &points);
        target.executed = Some((arm.gripper_frame.as_str(), deviations));
    }
}

/// The analysis's targets as the recording takes them.
pub(super) fn target_records(analysis: &FrameAnalysis) -> Vec<TargetRecord<'_>> {
    analysis
        .targets
        .iter()
        .map(|(id, target)| target_record(id, target))
        .collect()
}

/// The whole cloud's entities for `analysis` (and the camera's image), with the targets'
/// blocks: built by the job that made the analysis, off the UI thread.
pub(super) fn whole_cloud(
    analysis: &FrameAnalysis,
    params: &Params,
    camera: Option<&CameraPose>,
) -> PreparedLog {
    let targets = target_records(analysis);
    PreparedLog::whole(
        &analysis.cloud_in_roi,
        &targets,
        params,
        Some(&analysis.filter.kept),
        camera,
    )
    .with_blocks(&targets, params)
}

/// The obstacle points of `analysis` and the targets' blocks (what changes when blocks move
/// or change colour).
pub(super) fn obstacle_cloud(analysis: &FrameAnalysis, params: &Params) -> PreparedLog {
    let targets = target_records(analysis);
    PreparedLog::obstacles(
        &analysis.cloud_in_roi,
        &targets,
        params,
        Some(&analysis.filter.kept),
    )
    .with_blocks(&targets, params)
}

pub(super) fn target_record<'a>(
    id: &'a str,
    target: &'a crate::perception::pipeline::PlannedTarget,
) -> TargetRecord<'a> {
    TargetRecord {
        id,
        roi: &target.roi,
        counts: &target.counts,
        plan: &target.plan,
        contacts: target.contacts.as_ref(),
        executed: None,
        robustness: None,
    }
}

/// Which parts of the view to log besides the cloud's entities (those come built, from the
/// job that made the analysis).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct LogParts {
    blocks: bool,
    plan: bool,
}

impl LogParts {
    /// Blocks, plans and decisions.
    pub(super) const ALL: LogParts = LogParts {
        blocks: true,
        plan: true,
    };
    pub(super) const PLAN: LogParts = LogParts {
        blocks: false,
        plan: true,
    };
    pub(super) const DECISION: LogParts = LogParts {
        blocks: false,
        plan: false,
    };
}

/// Each shown target's outcome as markdown, when labelled: its attempt's at the frame shown
/// when one is marked there, else the target's.
pub(super) fn outcomes_of(view: &View) -> Vec<(String, String)> {
    let Some(session) = &view.session else {
        return Vec::new();
    };
    view.analysis
        .target_ids()
        .into_iter()
        .filter_map(|id| {
            let outcome = match view.attempt_here(id) {
                Some(attempt) => attempt.outcome.as_ref(),
                None => session
                    .targets
                    .iter()
                    .find(|t| t.id == id)
                    .and_then(|t| t.outcome.as_ref()),
            };
            outcome.map(|o| (id.to_owned(), outcome_markdown(o)))
        })
        .collect()
}

/// Logs the chosen parts of the view and `cloud`; the decisions always.
pub(super) fn log_view(
    rec: &RecordingStream,
    view: &mut View,
    parts: LogParts,
    cloud: Option<&PreparedLog>,
) -> Result<(), RecordError> {
    let mut sample_times = std::mem::take(&mut view.sample_times);
    let result = log_view_parts(rec, view, &mut sample_times, parts, cloud);
    view.sample_times = sample_times;
    result
}

/// [`log_view`], with each target's pick-timeline sample times (updated by its plan's).
fn log_view_parts(
    rec: &RecordingStream,
    view: &View,
    all_sample_times: &mut Vec<Vec<f64>>,
    parts: LogParts,
    cloud: Option<&PreparedLog>,
) -> Result<(), RecordError> {
    let outcomes = outcomes_of(view);
    let input = LogInput {
        analysis: &view.analysis,
        params: &view.params,
        hsi_filter: &view.hsi_filter,
        camera: view.camera,
        title: &view.title,
        outcomes: &outcomes,
        cloud_facts: view.cloud_facts,
        executed: view.executed.as_deref(),
    };
    log_parts(rec, &input, all_sample_times, parts, cloud)
}

/// What logging a view's parts reads: the view's own, or a background job's copy.
pub(super) struct LogInput<'a> {
    pub(super) analysis: &'a FrameAnalysis,
    pub(super) params: &'a Params,
    pub(super) hsi_filter: &'a crate::perception::hsi::HsiFilter,
    pub(super) camera: Option<CameraPose>,
    pub(super) title: &'a str,
    /// Outcome labels per target id, as markdown.
    pub(super) outcomes: &'a [(String, String)],
    pub(super) cloud_facts: crate::record::CloudFacts,
    /// The arm's executed path: drawn with the cloud, its deviations in the documents.
    pub(super) executed: Option<&'a crate::input::ExecutedArm>,
}

/// Logs the chosen parts of `input` (and `cloud`); the decisions always. Each target's
/// pick-timeline sample times are updated by its plan's.
pub(super) fn log_parts(
    rec: &RecordingStream,
    input: &LogInput<'_>,
    all_sample_times: &mut Vec<Vec<f64>>,
    parts: LogParts,
    cloud: Option<&PreparedLog>,
) -> Result<(), RecordError> {
    // A view logs one frame, on the `pick` timeline only.
    let frame = None;
    let context = RecordContext {
        title: input.title,
        params: input.params,
        outcomes: input.outcomes,
    };
    let mut targets = target_records(input.analysis);
    add_executed(&mut targets, input.executed);
    let filter = Some((input.hsi_filter, &input.analysis.filter));
    if let Some(cloud) = cloud {
        if let Some(camera) = input.camera {
            record::log_camera(rec, frame, &camera)?;
        }
        cloud.log(rec, frame)?;
        if let Some(arm) = input.executed {
            record::log_executed_strip(rec, &arm.path)?;
        }
    }
    if let Some(camera) = input
        .camera
        .filter(|_| cloud.is_some() || parts.blocks || parts.plan)
    {
        record::log_camera_view(rec, frame, &camera, &targets, input.params)?;
    }
    all_sample_times.resize(targets.len(), Vec::new());
    for (target, sample_times) in targets.iter().zip(all_sample_times.iter_mut()) {
        // Built with the cloud by the job that made the analysis, or here.
        if parts.blocks && !cloud.is_some_and(PreparedLog::has_blocks) {
            record::log_blocks(rec, frame, target, input.params)?;
        }
        if parts.plan {
            *sample_times = record::log_plan_over(rec, frame, target, input.params, sample_times)?;
            record::log_contacts(rec, frame, &input.analysis.cloud_in_roi, target)?;
        }
        record::log_decision(
            rec,
            frame,
            &context,
            target,
            Some(input.cloud_facts),
            filter,
        )?;
    }
    rec.reset_time();
    Ok(())
}
