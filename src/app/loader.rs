//! The workbench's loads: opening an entry and analysing another frame of a bag, started on
//! its load runner ([`super::jobs::JobRunner`]: a newer load supersedes an older one; the job
//! itself is in `load_job`), polled, waited for and installed. A job carries its inputs and
//! hands back only what it computed; installing it never overwrites what the user changed
//! meanwhile (parameters tuned or outcomes typed while it ran).

use super::entry::Entry;
use super::jobs::JobContext;
use super::load_job::{AnalysedFrame, LoadResult, Loaded, LoadedEntry, load_entry};
use super::log_parts::whole_cloud;
use super::workbench::{Tuning, View, Workbench};
use crate::formats::session::Session;
use crate::input::{FrameRequest, analyse_frame};
use crate::record::CloudFacts;
use std::time::{Duration, Instant};

impl Workbench {
    /// Runs `job` on the load runner (a newer load supersedes it).
    fn start_load_job(
        &mut self,
        what: String,
        job: impl FnOnce(&JobContext<LoadResult>) -> LoadResult + Send + 'static,
    ) {
        if let Err(error) = self.runtime.loads.start(what, job) {
            self.error(format!("error: {error}"));
        }
    }

    /// The load in progress (opening an entry, analysing another frame), for the panel.
    pub fn loading(&self) -> Option<&super::jobs::Progress> {
        self.runtime.loads.progress()
    }

    /// Starts opening entry `index` (the current view stays until the new one is ready).
    pub(super) fn start_load(&mut self, index: usize, entry: Entry, frame: Option<usize>) {
        self.keep_unsaved_tuning();
        let unsaved = self.unsaved_tuning.get(&entry.path).cloned();
        self.start_load_job(format!("opening {}", entry.name), move |progress| {
            load_entry(index, &entry, frame, unsaved, progress).map(Loaded::Entry)
        });
    }

    /// Switches to another frame of a bag, analysed on the background thread under the
    /// tuning of now; the session, its outcomes and the tuning stay the view's own.
    pub fn set_frame(&mut self, frame: usize) {
        let Some(view) = &self.view else { return };
        if frame >= view.frames.len() || frame == view.frame {
            return;
        }
        let frames = view.frames.clone();
        let cloud_path = view.cloud_path.clone();
        // The session's own targets go with every frame; else the frame's detections.
        let rule = crate::input::TargetRule::of(view.session.as_ref());
        let tuning = Tuning {
            params: view.params.clone(),
            hsi_filter: view.hsi_filter.clone(),
        };
        let path = view.path.clone();
        let targets_file = view.session.as_ref().map_or_else(
            || view.cloud_path.clone(),
            crate::formats::session::Session::file,
        );
        self.start_load_job(format!("decoding frame {frame}"), move |progress| {
            let shown = frames.get(frame, &cloud_path)?;
            progress.say(format!("analysing frame {frame}"));
            let analysis = analyse_frame(&FrameRequest {
                frame: &shown,
                source: rule.source(&shown),
                targets_file: rule.has_session_targets().then_some(targets_file.as_path()),
                hsi_filter: &tuning.hsi_filter,
                params: &tuning.params,
            })?;
            let cloud = whole_cloud(&analysis, &tuning.params, shown.camera.as_ref());
            Ok(Loaded::Frame(Box::new(AnalysedFrame {
                path,
                frame,
                camera: shown.camera,
                analysis,
                cloud,
                tuning,
            })))
        });
    }

    /// Takes finished loads; returns whether anything changed.
    pub fn poll(&mut self) -> bool {
        let mut changed = false;
        while let Some(loaded) = self.runtime.loads.try_take() {
            self.install(loaded);
            changed = true;
        }
        while let Some(retuned) = self.runtime.retunes.try_take() {
            self.install_retuned(retuned);
            changed = true;
        }
        changed |= self.poll_bag_plan();
        changed |= self.poll_season();
        changed |= self.poll_robustness();
        changed |= self.poll_disk();
        #[cfg(feature = "live")]
        {
            changed |= self.poll_live();
            changed |= self.poll_robot();
        }
        changed |= self.flush_outcome_if_due(Instant::now());
        self.follow_up();
        changed
    }

    /// Waits (at most `timeout`) for the load in progress, the change being redone in the
    /// background and the disk worker's jobs (label saves); returns whether none is left.
    pub fn wait_for_load(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            while self.runtime.loads.is_running() || self.runtime.retunes.is_running() {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return false;
                }
                if self.runtime.loads.is_running() {
                    if let Some(loaded) = self.runtime.loads.take_within(left) {
                        self.install(loaded);
                    }
                } else if let Some(retuned) = self.runtime.retunes.take_within(left) {
                    self.install_retuned(retuned);
                }
            }
            self.follow_up();
            if !self.wait_for_saves(deadline.saturating_duration_since(Instant::now())) {
                return false;
            }
            // A disk answer may have started a job (a reload that moved a target box).
            if !self.runtime.loads.is_running() && !self.runtime.retunes.is_running() {
                return true;
            }
        }
    }

    /// Installs the current load's result (the runner dropped a superseded one's).
    fn install(&mut self, loaded: LoadResult) {
        match loaded {
            Ok(Loaded::Entry(loaded)) => self.install_entry(*loaded),
            Ok(Loaded::Frame(analysed)) => self.install_frame(*analysed),
            Err(error) => {
                if let Some(entry) = self.current.and_then(|i| self.entries.get_mut(i)) {
                    entry.problem = Some(error.to_string());
                }
                // The list points at what is shown.
                self.current = self.view.as_ref().map(|v| v.entry);
                self.error(format!("error: {error}"));
            }
        }
    }

    fn install_entry(&mut self, loaded: LoadedEntry) {
        if let Some(entry) = self.entries.get_mut(loaded.entry) {
            entry.problem = None;
        }
        self.last_update = None;
        self.playback.from = 0.0;
        self.keep_unsaved_tuning();
        let entry = loaded.entry;
        let selected_target = self
            .view
            .as_ref()
            .filter(|v| v.entry == entry)
            .map_or(0, |v| v.selected_target)
            .min(loaded.analysis.targets.len().saturating_sub(1));
        let path = self
            .entries
            .get(entry)
            .map(|e| e.path.clone())
            .unwrap_or_default();
        self.view = Some(View {
            entry,
            path,
            cloud_facts: CloudFacts::of(&loaded.analysis.cloud_in_roi),
            session: loaded.session,
            title: loaded.title,
            frames: loaded.frames,
            cloud_path: loaded.cloud_path,
            camera: loaded.camera,
            frame: loaded.frame,
            analysis: loaded.analysis,
            params: loaded.tuning.params,
            hsi_filter: loaded.tuning.hsi_filter,
            saved_params: loaded.saved.params,
            saved_filter: loaded.saved.hsi_filter,
            selected_target,
            hovered: None,
            sample_times: Vec::new(),
            executed: loaded
                .executed
                .as_ref()
                .and_then(|arm| arm.as_ref().ok().cloned()),
        });
        if let Some(Err(error)) = loaded.executed {
            self.error(format!("error: {error}"));
        }
        self.say_if_nothing_kept();
        self.runtime.session_generation += 1;
        self.recovery = match loaded.recovery {
            Some(Ok(offer)) => Some(offer),
            Some(Err(error)) => {
                self.error(format!("error: {error}"));
                None
            }
            None => None,
        };
        // A jump to a failure: its target selected before the recording frames it.
        self.after_view_installed();
        self.log_new_recording_or_say(&loaded.cloud);
    }

    /// A red note when the shown frame's HSI filter keeps no finite point: every block counts
    /// nothing, so its "no obstacle" plan is not to be trusted (the view stays, for the filter
    /// to be widened).
    pub(super) fn say_if_nothing_kept(&mut self) {
        let Some(view) = &self.view else { return };
        let file = view
            .session
            .as_ref()
            .map_or_else(|| view.cloud_path.clone(), Session::file);
        if let Err(error) = crate::input::check_filter_kept(&file, &view.analysis) {
            self.error(format!("error: {error}"));
        }
    }

    /// Puts another frame's analysis into the view it was made for; a parameter or the
    /// filter changed while it ran are redone on it in the background once it is shown.
    fn install_frame(&mut self, analysed: AnalysedFrame) {
        let Some(view) = &mut self.view else { return };
        if view.path != analysed.path {
            return;
        }
        view.frame = analysed.frame;
        view.camera = analysed.camera;
        view.analysis = analysed.analysis;
        let tuned_meanwhile =
            view.params != analysed.tuning.params || view.hsi_filter != analysed.tuning.hsi_filter;
        view.selected_target = view
            .selected_target
            .min(view.analysis.targets.len().saturating_sub(1));
        view.hovered = None;
        view.cloud_facts = CloudFacts::of(&view.analysis.cloud_in_roi);
        self.last_update = None;
        self.playback.from = 0.0;
        self.say_if_nothing_kept();
        self.after_view_installed();
        self.log_new_recording_or_say(&analysed.cloud);
        if tuned_meanwhile {
            self.start_retune(super::retune_job::Redo::Filter, Instant::now());
        }
    }
}
