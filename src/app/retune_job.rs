//! A change redone off the UI thread, as a job: what a change needs redone ([`Redo`]), the
//! job's inputs copied from the view, and what it hands back ([`Retuned`]), with the view's
//! log made on the job's thread when the targets stay the same.

use super::log_parts::{LogInput, LogParts, log_parts, obstacle_cloud, whole_cloud};
use super::view::Tuning;
use crate::input::CameraPose;
use crate::perception::pipeline::FrameAnalysis;
use crate::record::PreparedLog;
use std::path::PathBuf;
use std::time::Instant;

/// What a change needs redone, from least to most (each includes the ones before it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Redo {
    /// Only the paths change (on the UI thread: a re-plan is quick).
    Plan,
    /// Blocks change colour (which are occupied): re-plan, the obstacle points again.
    Occupancy,
    /// Blocks move: recount.
    Geometry,
    /// Other targets (a session's boxes edited on disk): found from the analysis' source
    /// again, counted and planned.
    Targets,
    /// Other points kept: refilter, detect again when the detector finds the targets,
    /// recount, and the whole cloud again.
    Filter,
}

impl Redo {
    /// What the panel's last-change line says.
    pub(super) fn what(self) -> &'static str {
        match self {
            Redo::Plan => "re-planned",
            Redo::Occupancy => "re-planned, blocks recoloured",
            Redo::Geometry => "recounted and re-planned",
            Redo::Targets => "targets read again, recounted and re-planned",
            Redo::Filter => "refiltered and recounted",
        }
    }
}

/// The job running now, and the changes made since it started.
pub(super) struct Retuning {
    /// When the first change not yet shown was made.
    pub(super) started: Instant,
    /// The changes made while the job ran: the most they need redone, and since when.
    pub(super) again: Option<(Redo, Instant)>,
}

/// What a job computed, and for which view and tuning.
pub(super) struct Retuned {
    pub(super) path: PathBuf,
    pub(super) frame: usize,
    pub(super) redo: Redo,
    pub(super) tuning: Tuning,
    pub(super) analysis: FrameAnalysis,
    pub(super) cloud: PreparedLog,
    /// The view's log messages, made by the job (when it could: the same targets).
    pub(super) prelogged: Option<Prelogged>,
}

/// A view's log made on the job's thread, into a stream of the shown recording's id: handed
/// to the viewer as it is when nothing it was made from changed meanwhile.
pub(super) struct Prelogged {
    pub(super) messages: Vec<rerun::log::LogMsg>,
    pub(super) store_id: rerun::StoreId,
    /// What it was made from, besides the tuning: checked again at install.
    pub(super) outcomes: Vec<(String, String)>,
    pub(super) sample_times_before: Vec<Vec<f64>>,
    /// The pick-timeline sample times its plans logged.
    pub(super) sample_times: Vec<Vec<f64>>,
}

/// What a job logs its view with, copied from the view when it starts.
pub(super) struct JobLog {
    pub(super) store_id: rerun::StoreId,
    pub(super) title: String,
    pub(super) outcomes: Vec<(String, String)>,
    pub(super) cloud_facts: crate::record::CloudFacts,
    pub(super) sample_times: Vec<Vec<f64>>,
    pub(super) target_ids: Vec<String>,
    pub(super) executed: Option<std::sync::Arc<crate::input::ExecutedArm>>,
}

/// Logs the view's parts for `analysis` into a stream of `log.store_id` whose messages are
/// collected, not sent: the UI thread hands them to the viewer at install.
pub(super) fn prelog(
    log: JobLog,
    analysis: &FrameAnalysis,
    tuning: &Tuning,
    camera: Option<CameraPose>,
    parts: LogParts,
    cloud: &PreparedLog,
) -> Option<Prelogged> {
    let collected = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let sink = collected.clone();
    let rec = rerun::RecordingStreamBuilder::new(log.store_id.application_id().clone())
        .recording_id(log.store_id.recording_id().clone())
        .buffered()
        .ok()?;
    rec.set_sink(Box::new(rerun::sink::CallbackSink::new(
        move |messages: &[rerun::log::LogMsg]| {
            if let Ok(mut kept) = sink.lock() {
                // The data only: the shown recording has its store info already.
                kept.extend(
                    messages
                        .iter()
                        .filter(|m| matches!(m, rerun::log::LogMsg::ArrowMsg(..)))
                        .cloned(),
                );
            }
        },
    )));
    let input = LogInput {
        analysis,
        params: &tuning.params,
        hsi_filter: &tuning.hsi_filter,
        camera,
        title: &log.title,
        outcomes: &log.outcomes,
        cloud_facts: log.cloud_facts,
        executed: log.executed.as_deref(),
    };
    let mut sample_times = log.sample_times.clone();
    log_parts(&rec, &input, &mut sample_times, parts, Some(cloud)).ok()?;
    rec.flush_blocking().ok()?;
    drop(rec);
    let messages = std::mem::take(&mut *collected.lock().ok()?);
    Some(Prelogged {
        messages,
        store_id: log.store_id,
        outcomes: log.outcomes,
        sample_times_before: log.sample_times,
        sample_times,
    })
}

/// Redoes `redo` on `analysis` under `tuning`, and builds the cloud's entities it changed
/// (with the camera's image after a refilter, for when the targets change and the recording
/// starts over).
pub(super) fn retune(
    mut analysis: FrameAnalysis,
    redo: Redo,
    tuning: &Tuning,
    camera: Option<&CameraPose>,
) -> (FrameAnalysis, PreparedLog) {
    match redo {
        Redo::Filter => analysis.refilter(&tuning.hsi_filter, &tuning.params),
        Redo::Geometry => analysis.recount(&tuning.params),
        Redo::Targets => {
            let source = analysis.source.clone();
            analysis.retarget(source, &tuning.params);
        }
        Redo::Occupancy | Redo::Plan => analysis.replan(&tuning.params),
    }
    let cloud = match redo {
        Redo::Filter => whole_cloud(&analysis, &tuning.params, camera),
        Redo::Targets | Redo::Geometry | Redo::Occupancy | Redo::Plan => {
            obstacle_cloud(&analysis, &tuning.params)
        }
    };
    (analysis, cloud)
}

/// What a redo re-logs besides the cloud's built entities.
pub(super) fn parts_for(redo: Redo) -> LogParts {
    match redo {
        Redo::Plan => LogParts::PLAN,
        Redo::Occupancy | Redo::Geometry | Redo::Targets | Redo::Filter => LogParts::ALL,
    }
}
