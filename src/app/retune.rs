//! Tuning redone off the UI thread. A change that recounts the blocks or refilters the cloud
//! (a pass over every point, and the cloud's entities built again) runs as a background job
//! on a copy of the analysis (the cloud itself shared, not copied); the UI thread only
//! installs the result and hands the built entities to the viewer. One job runs at a time on
//! the workbench's retune runner ([`super::jobs::JobRunner`]):
//! changes made meanwhile are gathered and redone together when it ends, so a dragged slider
//! does not pile up threads, and a result is installed only into the view it was made for.

use super::viewer_log::{LogInput, LogParts, log_parts, obstacle_cloud, outcomes_of, whole_cloud};
use super::workbench::{Tuning, Workbench};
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
    fn what(self) -> &'static str {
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
pub struct Retuning {
    /// When the first change not yet shown was made.
    started: Instant,
    /// The changes made while the job ran: the most they need redone, and since when.
    again: Option<(Redo, Instant)>,
}

/// What a job computed, and for which view and tuning.
pub(super) struct Retuned {
    path: PathBuf,
    frame: usize,
    redo: Redo,
    tuning: Tuning,
    analysis: FrameAnalysis,
    cloud: PreparedLog,
    /// The view's log messages, made by the job (when it could: the same targets).
    prelogged: Option<Prelogged>,
}

/// A view's log made on the job's thread, into a stream of the shown recording's id: handed
/// to the viewer as it is when nothing it was made from changed meanwhile.
pub(super) struct Prelogged {
    messages: Vec<rerun::log::LogMsg>,
    store_id: rerun::StoreId,
    /// What it was made from, besides the tuning: checked again at install.
    outcomes: Vec<(String, String)>,
    sample_times_before: Vec<Vec<f64>>,
    /// The pick-timeline sample times its plans logged.
    sample_times: Vec<Vec<f64>>,
}

/// What a job logs its view with, copied from the view when it starts.
struct JobLog {
    store_id: rerun::StoreId,
    title: String,
    outcomes: Vec<(String, String)>,
    cloud_facts: crate::record::CloudFacts,
    sample_times: Vec<Vec<f64>>,
    target_ids: Vec<String>,
    executed: Option<std::sync::Arc<crate::input::ExecutedArm>>,
}

/// Logs the view's parts for `analysis` into a stream of `log.store_id` whose messages are
/// collected, not sent: the UI thread hands them to the viewer at install.
fn prelog(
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
fn retune(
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
fn parts_for(redo: Redo) -> LogParts {
    match redo {
        Redo::Plan => LogParts::PLAN,
        Redo::Occupancy | Redo::Geometry | Redo::Targets | Redo::Filter => LogParts::ALL,
    }
}

impl Workbench {
    /// Whether a change is being redone in the background (the view shows the plan before it).
    pub fn is_retuning(&self) -> bool {
        self.retunes.is_running()
    }

    /// Redoes `redo` for the view's tuning of now: in the background, or after the job
    /// running now when there is one.
    pub(super) fn start_retune(&mut self, redo: Redo, started: Instant) {
        if let Some(retuning) = &mut self.retuning {
            retuning.again = Some(match retuning.again {
                Some((gathered, since)) => (gathered.max(redo), since),
                None => (redo, started),
            });
            return;
        }
        let Some(view) = &self.view else { return };
        let analysis = view.analysis.clone();
        let tuning = Tuning {
            params: view.params.clone(),
            hsi_filter: view.hsi_filter.clone(),
        };
        let (path, frame, camera) = (view.path.clone(), view.frame, view.camera);
        let job_log = self.store_id().map(|store_id| JobLog {
            store_id,
            title: view.title.clone(),
            outcomes: outcomes_of(view),
            cloud_facts: view.cloud_facts,
            sample_times: view.sample_times.clone(),
            target_ids: view
                .analysis
                .target_ids()
                .into_iter()
                .map(str::to_owned)
                .collect(),
            executed: view.executed.clone(),
        });
        let started_job = self.retunes.start(redo.what(), move |_| {
            let (analysis, cloud) = retune(analysis, redo, &tuning, camera.as_ref());
            // The same targets: the view's log is made here too (other targets start the
            // recording over, on the UI thread).
            let same_targets = job_log
                .as_ref()
                .is_some_and(|log| analysis.target_ids() == log.target_ids);
            // The camera's image is the cloud's colours: only a new recording needs it.
            let cloud = if same_targets {
                cloud.without_image()
            } else {
                cloud
            };
            let prelogged = job_log
                .filter(|_| same_targets)
                .and_then(|log| prelog(log, &analysis, &tuning, camera, parts_for(redo), &cloud));
            Retuned {
                path,
                frame,
                redo,
                tuning,
                analysis,
                cloud,
                prelogged,
            }
        });
        match started_job {
            Ok(()) => {
                self.retuning = Some(Retuning {
                    started,
                    again: None,
                })
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Installs a finished job's result into the view it was made for (a view that moved to
    /// another entry or frame has its own analysis), then redoes what changed meanwhile.
    /// The runner hands back the current job's result only.
    pub(super) fn install_retuned(&mut self, retuned: Retuned) {
        let Some(retuning) = self.retuning.take() else {
            return;
        };
        if let Some(view) = &mut self.view
            && view.path == retuned.path
            && view.frame == retuned.frame
        {
            let ids_before: Vec<String> = view
                .analysis
                .target_ids()
                .into_iter()
                .map(str::to_owned)
                .collect();
            let kept_before =
                crate::input::check_filter_kept(&view.cloud_path, &view.analysis).is_ok();
            // Targets read again meanwhile: kept, and found by the job that follows.
            let source = view.analysis.source.clone();
            view.analysis = retuned.analysis;
            view.analysis.source = source;
            let kept_now =
                crate::input::check_filter_kept(&view.cloud_path, &view.analysis).is_ok();
            // A path parameter moved meanwhile: re-planned here (quick), the rest follows.
            if view.params != retuned.tuning.params {
                view.analysis.replan(&view.params);
            }
            if view.analysis.target_ids() != ids_before {
                // Other targets: start the recording over, so no old one stays in the view.
                view.selected_target = 0;
                view.hovered = None;
                self.log_new_recording_or_say(&retuned.cloud);
                self.last_update = Some(super::workbench::Update {
                    what: "refiltered, targets detected again",
                    elapsed: retuning.started.elapsed(),
                });
            } else if let Some(prelogged) = retuned.prelogged.filter(|prelogged| {
                // Made from what the view shows now: hand it over as it is.
                view.params == retuned.tuning.params
                    && view.sample_times == prelogged.sample_times_before
                    && outcomes_of(view) == prelogged.outcomes
                    && self
                        .rec
                        .as_ref()
                        .and_then(|r| r.store_info())
                        .map(|i| i.store_id)
                        == Some(prelogged.store_id.clone())
            }) {
                view.sample_times = prelogged.sample_times;
                (self.feed)(&prelogged.messages);
                self.last_update = Some(super::workbench::Update {
                    what: retuned.redo.what(),
                    elapsed: retuning.started.elapsed(),
                });
                // The kept points changed: the baseline's plans are made again.
                self.follow_ups.plans_logged = true;
            } else {
                // The camera's image is the cloud's colours: no change makes it new.
                let cloud = retuned.cloud.without_image();
                let parts = parts_for(retuned.redo);
                self.relog(retuned.redo.what(), parts, Some(&cloud), retuning.started);
            }
            // Said once, as the filter comes to keep nothing.
            if kept_before && !kept_now {
                self.say_if_nothing_kept();
            }
        }
        if let Some((redo, since)) = retuning.again {
            self.start_retune(redo, since);
        }
    }
}
