//! Tuning redone off the UI thread. A change that recounts the blocks or refilters the cloud
//! (a pass over every point, and the cloud's entities built again) runs as a background job
//! on a copy of the analysis (the cloud itself shared, not copied); the UI thread only
//! installs the result and hands the built entities to the viewer. One job runs at a time:
//! changes made meanwhile are gathered and redone together when it ends, so a dragged slider
//! does not pile up threads, and a result is installed only into the view it was made for.

use super::loader::{Finished, JobResult};
use super::viewer_log::{LogParts, obstacle_cloud, whole_cloud};
use super::workbench::{Tuning, Workbench};
use crate::input::CameraPose;
use crate::perception::pipeline::FrameAnalysis;
use crate::record::CloudParts;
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
            Redo::Filter => "refiltered and recounted",
        }
    }
}

/// The job running now, and the changes made since it started.
pub struct Retuning {
    generation: u64,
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
    cloud: CloudParts,
}

/// Redoes `redo` on `analysis` under `tuning`, and builds the cloud's entities it changed
/// (with the camera's image after a refilter, for when the targets change and the recording
/// starts over).
fn retune(
    mut analysis: FrameAnalysis,
    redo: Redo,
    tuning: &Tuning,
    camera: Option<&CameraPose>,
) -> (FrameAnalysis, CloudParts) {
    match redo {
        Redo::Filter => analysis.refilter(&tuning.hsi_filter, &tuning.params),
        Redo::Geometry => analysis.recount(&tuning.params),
        Redo::Occupancy | Redo::Plan => analysis.replan(&tuning.params),
    }
    let cloud = match redo {
        Redo::Filter => whole_cloud(&analysis, &tuning.params, camera),
        Redo::Geometry | Redo::Occupancy | Redo::Plan => obstacle_cloud(&analysis, &tuning.params),
    };
    (analysis, cloud)
}

impl Workbench {
    /// Whether a change is being redone in the background (the view shows the plan before it).
    pub fn is_retuning(&self) -> bool {
        self.retuning.is_some()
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
        self.generation += 1;
        let generation = self.generation;
        let sender = self.sender.clone();
        let spawned = std::thread::Builder::new()
            .name("pushdrag-retune".to_owned())
            .spawn(move || {
                let (analysis, cloud) = retune(analysis, redo, &tuning, camera.as_ref());
                let retuned = Retuned {
                    path,
                    frame,
                    redo,
                    tuning,
                    analysis,
                    cloud,
                };
                let result = Ok(JobResult::Retuned(Box::new(retuned)));
                sender.send(Finished { generation, result }).ok();
            });
        match spawned {
            Ok(_) => {
                self.retuning = Some(Retuning {
                    generation,
                    started,
                    again: None,
                })
            }
            Err(error) => self.error(format!("error: cannot start a background job: {error}")),
        }
    }

    /// Installs a finished job's result into the view it was made for (a view that moved to
    /// another entry or frame has its own analysis), then redoes what changed meanwhile.
    /// Returns whether it was the current job.
    pub(super) fn install_retuned(&mut self, generation: u64, retuned: Retuned) -> bool {
        let Some(retuning) = self.retuning.take_if(|r| r.generation == generation) else {
            return false;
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
            view.analysis = retuned.analysis;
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
            } else {
                let parts = match retuned.redo {
                    Redo::Plan => LogParts::PLAN,
                    Redo::Occupancy | Redo::Geometry | Redo::Filter => LogParts::ALL,
                };
                // The camera's image is the cloud's colours: no change makes it new.
                let cloud = retuned.cloud.without_image();
                self.relog(retuned.redo.what(), parts, Some(&cloud), retuning.started);
            }
        }
        if let Some((redo, since)) = retuning.again {
            self.start_retune(redo, since);
        }
        true
    }
}
