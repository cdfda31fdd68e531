//! What the app logs to the embedded viewer: a fresh recording per view, and after a change
//! only the parts it touched (the cloud, the blocks, the plans; the decisions always), and the
//! A/B comparison switched and drawn (see `ab`). What the parts are is in `log_parts`.

use super::ab::{AbMode, AbPlans, Baseline, Shown, cached_plans};
use super::log_parts::{LogParts, log_view, target_record};
use super::workbench::{Update, View, ViewerCommand, Workbench};
use crate::model::{BlockName, Layer, Params};
use crate::record::{self, PreparedLog, RecordError, TargetRecord};
use std::time::Instant;

impl Workbench {
    /// A fresh recording for the view: blueprint, the cloud (built by the job that made the
    /// analysis), and every target.
    pub(super) fn log_new_recording(&mut self, cloud: &PreparedLog) -> Result<(), RecordError> {
        let Some(view) = &mut self.view else {
            return Ok(());
        };
        if let Some(old) = self.runtime.rec.take()
            && let Some(info) = old.store_info()
        {
            let _ = old.flush_blocking();
            self.runtime
                .commands
                .push(ViewerCommand::Close(info.store_id));
        }
        let feed = self.runtime.feed.clone();
        let rec = rerun::RecordingStreamBuilder::new("pushdrag")
            .recording_name(format!("{} frame {}", view.title, view.frame))
            .buffered()?;
        rec.set_sink(Box::new(rerun::sink::CallbackSink::new(move |messages| {
            feed(messages)
        })));
        let first = view
            .analysis
            .targets
            .get(view.selected_target)
            .map(|(id, t)| (id.as_str(), t.roi.target.center));
        // A robot's camera gets its view beside the 3D one, the blocks drawn over its image.
        let camera = view.camera.and_then(|c| c.intrinsics).is_some();
        // The app shows the colour image only (its depth is the cloud in the 3D view).
        let layout = camera.then_some(record::BagLayout {
            camera,
            depth: false,
            series: false,
        });
        record::send_layout(&rec, first, layout, false)?;
        rec.log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        view.sample_times = vec![Vec::new(); view.analysis.targets.len()];
        log_view(&rec, view, LogParts::ALL, Some(cloud))?;
        for id in view.analysis.target_ids() {
            record::labels::log_free_labels_shown(&rec, id, self.all_block_labels)?;
        }
        // Handed to the viewer without waiting for it: the UI thread does not block.
        rec.flush_async()?;
        self.runtime.rec = Some(rec);
        Ok(())
    }

    /// [`Workbench::log_new_recording`], an error said in the panel.
    pub(super) fn log_new_recording_or_say(&mut self, cloud: &PreparedLog) {
        if let Err(error) = self.log_new_recording(cloud) {
            self.error(format!("error: the viewer: {error}"));
        }
        self.runtime.follow_ups.plans_logged = true;
    }

    /// Logs `parts` of the view again, with `cloud` when the change rebuilt cloud entities
    /// (what follows, such as the A/B ghost drawn over the plans, is decided by
    /// [`Workbench::follow_up`]).
    pub(super) fn relog(
        &mut self,
        what: &'static str,
        parts: LogParts,
        cloud: Option<&PreparedLog>,
        started: Instant,
    ) {
        let (Some(view), Some(rec)) = (&mut self.view, &self.runtime.rec) else {
            return;
        };
        let result = log_view(rec, view, parts, cloud).and_then(|()| Ok(rec.flush_async()?));
        if let Err(error) = result {
            self.error(format!("error: the viewer: {error}"));
        }
        self.runtime.follow_ups.plans_logged = true;
        self.last_update = Some(Update {
            what,
            elapsed: started.elapsed(),
        });
    }

    /// Waits until everything logged so far has reached the viewer's feed (tests and
    /// benchmarks; the app itself never waits for the viewer).
    pub fn flush_viewer(&self) {
        if let Some(rec) = &self.runtime.rec {
            let _ = rec.flush_blocking();
        }
    }

    /// Labels every block in the 3D view (`true`), or only the occupied ones.
    pub fn show_all_block_labels(&mut self, shown: bool) {
        self.all_block_labels = shown;
        let (Some(view), Some(rec)) = (&self.view, &self.runtime.rec) else {
            return;
        };
        let result = view
            .analysis
            .target_ids()
            .into_iter()
            .try_for_each(|id| record::labels::log_free_labels_shown(rec, id, shown))
            .and_then(|()| Ok(rec.flush_async()?));
        if let Err(error) = result {
            self.error(format!("error: the viewer: {error}"));
        }
    }

    /// Highlights a block of the selected target in the 3D view (or none).
    pub fn hover(&mut self, block: Option<(Layer, BlockName)>) {
        let (Some(view), Some(rec)) = (&mut self.view, &self.runtime.rec) else {
            return;
        };
        let hovered = block.map(|(layer, name)| (view.selected_target, layer, name));
        if view.hovered == hovered {
            return;
        }
        // The previous highlight goes first (it may be another target's).
        let mut result = Ok(());
        if let Some((index, _, _)) = view.hovered
            && let Some((id, target)) = view.analysis.targets.get(index)
        {
            result = record::log_highlight(rec, None, &target_record(id, target), None);
        }
        if let Some((id, target)) = view.analysis.targets.get(view.selected_target)
            && block.is_some()
        {
            result = result
                .and_then(|()| record::log_highlight(rec, None, &target_record(id, target), block));
        }
        view.hovered = hovered;
        if let Err(error) = result.and_then(|()| Ok(rec.flush_async()?)) {
            self.error(format!("error: the viewer: {error}"));
        }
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
            Baseline::Pinned(params) | Baseline::Robot(params) => Some(params.clone()),
        }
    }

    /// The baseline's plans of the view, made again only when what they depend on changed.
    pub fn ab_plans(&mut self) -> Option<&AbPlans> {
        let view = self.view.as_ref()?;
        let params = self.baseline_params(view)?;
        Some(cached_plans(&mut self.ab_cache, view, params))
    }

    /// Draws the comparison: the plan not shown as the ghost, and the shown one solid (the
    /// gripper on the `pick` timeline following it); with A/B off, the ghost cleared.
    pub(super) fn log_ab(&mut self) -> Result<(), RecordError> {
        let mode = self.ab.clone();
        let plans = match &mode {
            Some(_) => self.ab_plans().cloned(),
            None => None,
        };
        let (Some(view), Some(rec)) = (&mut self.view, &self.runtime.rec) else {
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
                None => target_record(id, planned),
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
