//! Tuning redone off the UI thread. A change that recounts the blocks or refilters the cloud
//! (a pass over every point, and the cloud's entities built again) runs as a background job
//! on a copy of the analysis (the cloud itself shared, not copied); the UI thread only
//! installs the result and hands the built entities to the viewer. One job runs at a time on
//! the workbench's retune runner ([`super::jobs::JobRunner`]):
//! changes made meanwhile are gathered and redone together when it ends, so a dragged slider
//! does not pile up threads, and a result is installed only into the view it was made for.

use super::log_parts::outcomes_of;
use super::retune_job::{JobLog, Redo, Retuned, Retuning, parts_for, prelog, retune};
use super::workbench::{Tuning, Workbench};
use std::time::Instant;

impl Workbench {
    /// Whether a change is being redone in the background (the view shows the plan before it).
    pub fn is_retuning(&self) -> bool {
        self.runtime.retunes.is_running()
    }

    /// Redoes `redo` for the view's tuning of now: in the background, or after the job
    /// running now when there is one.
    pub(super) fn start_retune(&mut self, redo: Redo, started: Instant) {
        if let Some(retuning) = &mut self.runtime.retuning {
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
        let started_job = self.runtime.retunes.start(redo.what(), move |_| {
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
                self.runtime.retuning = Some(Retuning {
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
        let Some(retuning) = self.runtime.retuning.take() else {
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
                        .runtime
                        .rec
                        .as_ref()
                        .and_then(|r| r.store_info())
                        .map(|i| i.store_id)
                        == Some(prelogged.store_id.clone())
            }) {
                view.sample_times = prelogged.sample_times;
                (self.runtime.feed)(&prelogged.messages);
                self.last_update = Some(super::workbench::Update {
                    what: retuned.redo.what(),
                    elapsed: retuning.started.elapsed(),
                });
                // The kept points changed: the baseline's plans are made again.
                self.runtime.follow_ups.plans_logged = true;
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
