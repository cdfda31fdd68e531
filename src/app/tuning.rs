//! Tuning: parameters and the HSI filter changed in the panel, what each change redoes
//! (re-plan, recolour, recount, refilter), reverting, saving into the session, and tuning kept
//! per entry while the app runs.

use super::disk::DiskJob;
use super::log_parts::LogParts;
use super::retune_job::Redo;
use super::workbench::{Tuning, Workbench};
use crate::formats::FileError;
use crate::formats::session::Session;
use crate::model::{ParamError, ParamGroup, ParamKey, ParamSpec, ParamValue, Params};
use crate::perception::hsi::HsiFilter;
use std::time::Instant;

/// A parameter the panel could not set.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error("nothing is open")]
    NothingOpen,
    #[error(transparent)]
    Param(#[from] ParamError),
}

fn redo_for(spec: &ParamSpec) -> Redo {
    match spec.group {
        ParamGroup::Occupancy => Redo::Occupancy,
        ParamGroup::Geometry => Redo::Geometry,
        ParamGroup::Horizontal
        | ParamGroup::Vertical
        | ParamGroup::Drag
        | ParamGroup::Gripper
        | ParamGroup::Timing => Redo::Plan,
    }
}

impl Workbench {
    /// Remembers the shown entry's parameters and filter when they differ from the saved ones
    /// (and forgets them when they do not), for when the entry is opened again.
    pub(super) fn keep_unsaved_tuning(&mut self) {
        let Some(view) = &self.view else {
            return;
        };
        let tuning = Tuning {
            params: view.params.clone(),
            hsi_filter: view.hsi_filter.clone(),
        };
        let saved = Tuning {
            params: view.saved_params.clone(),
            hsi_filter: view.saved_filter.clone(),
        };
        if tuning == saved {
            self.unsaved_tuning.remove(&view.path);
        } else {
            self.unsaved_tuning.insert(view.path.clone(), tuning);
        }
    }

    /// Whether the entry holds parameters or a filter tuned but not saved (shown or not).
    pub fn has_unsaved_tuning(&self, index: usize) -> bool {
        let Some(entry) = self.entries.get(index) else {
            return false;
        };
        match &self.view {
            Some(view) if view.path == entry.path => {
                view.params != view.saved_params || view.hsi_filter != view.saved_filter
            }
            _ => self.unsaved_tuning.contains_key(&entry.path),
        }
    }

    /// Sets a parameter from the panel and re-plans: the paths only, here; the block colours
    /// too (`min_points`) or a recount (geometry), in the background.
    pub fn set_param(&mut self, key: ParamKey, value: ParamValue) -> Result<(), TuneError> {
        let started = Instant::now();
        let Some(view) = &mut self.view else {
            return Err(TuneError::NothingOpen);
        };
        if view.params.value(key) == value {
            return Ok(());
        }
        view.params.set_value(key, value)?;
        match redo_for(key.spec()) {
            Redo::Plan => {
                view.analysis.replan(&view.params);
                self.relog("re-planned", LogParts::PLAN, None, started);
            }
            redo => self.start_retune(redo, started),
        }
        Ok(())
    }

    /// Changes the HSI filter: refilters, detects again when the targets are detected,
    /// recounts and re-plans, in the background.
    pub fn set_filter(&mut self, filter: HsiFilter) {
        let started = Instant::now();
        if let Err(error) = filter.validate() {
            self.error(format!("error: HSI filter: {error}"));
            return;
        }
        let Some(view) = &mut self.view else { return };
        if view.hsi_filter == filter {
            return;
        }
        view.hsi_filter = filter;
        self.start_retune(Redo::Filter, started);
    }

    /// Puts a parameter back to its saved value.
    pub fn reset_param(&mut self, key: ParamKey) {
        let Some(saved) = self.view.as_ref().map(|v| v.saved_params.value(key)) else {
            return;
        };
        if let Err(error) = self.set_param(key, saved) {
            self.error(format!("error: {error}"));
        }
    }

    /// Puts every parameter and the filter back to their saved values (`defaults`: to the
    /// built-in defaults): re-planned here when only paths change, else in the background.
    pub fn reset_all(&mut self, defaults: bool) {
        let started = Instant::now();
        let Some(view) = &mut self.view else { return };
        let (params, filter) = if defaults {
            (Params::default(), HsiFilter::default())
        } else {
            (view.saved_params.clone(), view.saved_filter.clone())
        };
        let redo = if filter != view.hsi_filter {
            Redo::Filter
        } else {
            params
                .changed_from(&view.params)
                .into_iter()
                .map(|key| redo_for(key.spec()))
                .max()
                .unwrap_or(Redo::Plan)
        };
        view.params = params;
        view.hsi_filter = filter;
        match redo {
            Redo::Plan => {
                view.analysis.replan(&view.params);
                self.relog("reset and re-planned", LogParts::PLAN, None, started);
            }
            redo => self.start_retune(redo, started),
        }
    }

    /// The keys whose value differs from the saved one.
    pub fn changed_keys(&self) -> Vec<ParamKey> {
        self.view
            .as_ref()
            .map(|view| view.params.changed_from(&view.saved_params))
            .unwrap_or_default()
    }

    /// Saves the parameters and filter into the session file as it is on disk now (under its
    /// lock: labels and edits made meanwhile by others are kept), on the disk worker.
    pub fn save_params(&mut self) {
        let Some(view) = &self.view else { return };
        let Some(session) = &view.session else {
            self.error("error: a cloud opened alone has no session to save parameters into");
            return;
        };
        let job = DiskJob::SaveParams {
            session_file: session.file(),
            params: view.params.clone(),
            filter: view.hsi_filter.clone(),
        };
        self.runtime.disk.send(job);
    }

    /// A parameter save's answer: what was saved becomes the view's saved tuning, when the
    /// view still shows that session (tuning changed since stays, unsaved).
    pub(super) fn params_saved(
        &mut self,
        params: Params,
        filter: HsiFilter,
        result: Result<Session, FileError>,
    ) {
        match result {
            Ok(saved) => {
                let file = saved.file();
                if let Some(view) = &mut self.view
                    && view.session.as_ref().is_some_and(|s| s.file() == file)
                {
                    view.saved_params = params;
                    view.saved_filter = filter;
                }
                self.install_saved_session(saved, "parameters saved");
                self.info(format!("saved the parameters to {}", file.display()));
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }
}
