//! The bug report: an `.rrd` of everything the view shows, with a document of where it came
//! from, the versions, the parameters and filter, and every target's decision and outcome.

use super::bag_plan::BagPlan;
use super::log_parts::{add_executed, outcomes_of};
use super::workbench::{View, Workbench};
use crate::formats::FileError;
use crate::formats::atomic::write_atomically;
use crate::record::{self, FrameRecord, RecordError, outcome_markdown};
use std::path::{Path, PathBuf};

impl Workbench {
    /// Starts writing `reports/<session>-<time>.rrd` with everything shown now, the
    /// parameters, the outcomes and the app version, on a thread of its own (the view as it
    /// is now goes with it); the panel says when it is written.
    pub fn start_report(&mut self) {
        let Some(view) = &self.view else {
            self.error("error: nothing is open to report");
            return;
        };
        let at = crate::store::now_rfc3339();
        let stamp: String = at.chars().filter(|c| *c != '-' && *c != ':').collect();
        let name = format!("{}-{stamp}", record::safe_name(&view.title));
        // The whole-bag plan, when it is this view's and counted under its tuning.
        let bag_plan = self
            .bag_plan
            .as_ref()
            .filter(|plan| plan.path == view.path && !plan.stale && !plan.frames.is_empty())
            .map(ReportPlan::of);
        let shown_robustness = self.shown_robustness().cloned();
        let view = view.clone();
        let folder = self.reports_folder.clone();
        self.runtime.disk.spawn(move || {
            let result = write_report_named(
                &folder,
                &name,
                &view,
                bag_plan.as_ref(),
                shown_robustness.as_deref(),
                &at,
            );
            super::disk::DiskDone::Report { result }
        });
    }

    /// A bug report's answer, for the panel.
    pub(super) fn report_written(&mut self, result: Result<PathBuf, FileError>) {
        self.runtime.reports_answered += 1;
        match result {
            Ok(path) => {
                self.info(format!("wrote the bug report {}", path.display()));
                self.last_report = Some(path);
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Writes a bug report and waits for it (for callers not on the UI thread: tests, the
    /// benchmarks); returns its path.
    pub fn write_report(&mut self) -> Option<PathBuf> {
        self.view.as_ref()?;
        let wanted = self.runtime.reports_answered + 1;
        let errors = self.messages.iter().filter(|m| m.is_error).count();
        self.start_report();
        while self.runtime.reports_answered < wanted {
            if !self.wait_for_saves(std::time::Duration::from_secs(600)) {
                return None;
            }
        }
        let failed = self.messages.iter().filter(|m| m.is_error).count() > errors;
        if failed {
            None
        } else {
            self.last_report.clone()
        }
    }
}

/// What a bug report keeps of the whole-bag plan.
struct ReportPlan {
    every: usize,
    total: usize,
    running: bool,
    frames: Vec<super::bag_plan::FramePlan>,
}

impl ReportPlan {
    fn of(plan: &BagPlan) -> ReportPlan {
        ReportPlan {
            every: plan.every,
            total: plan.total,
            running: plan.running,
            frames: plan.frames.clone(),
        }
    }
}

/// Writes the report under the first free name `NAME.rrd`, `NAME-2.rrd`, ... in `folder`
/// (taken by creating it, so two reports at once never share one).
fn write_report_named(
    folder: &Path,
    name: &str,
    view: &View,
    bag_plan: Option<&ReportPlan>,
    shown_robustness: Option<&crate::perception::robustness::Robustness>,
    at: &str,
) -> Result<PathBuf, FileError> {
    if !folder.as_os_str().is_empty() {
        std::fs::create_dir_all(folder)
            .map_err(|e| FileError::new(folder, format!("cannot create the folder: {e}")))?;
    }
    let mut taken = None;
    for number in 1..1000 {
        let suffix = if number == 1 {
            String::new()
        } else {
            format!("-{number}")
        };
        let path = folder.join(format!("{name}{suffix}.rrd"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(_) => {
                taken = Some(path);
                break;
            }
            Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(error) => return Err(FileError::new(&path, format!("cannot create: {error}"))),
        }
    }
    let path = taken.ok_or_else(|| FileError::new(folder, "no free report name"))?;
    let written = write_report_file(&path, view, bag_plan, shown_robustness, at);
    if written.is_err() {
        // The name was taken for this report only.
        std::fs::remove_file(&path).ok();
    }
    written.map(|()| path)
}

fn write_report_file(
    path: &Path,
    view: &View,
    bag_plan: Option<&ReportPlan>,
    shown_robustness: Option<&crate::perception::robustness::Robustness>,
    at: &str,
) -> Result<(), FileError> {
    let failed = |message: String| FileError::new(path, message);
    let (rec, storage) = rerun::RecordingStreamBuilder::new("pushdrag")
        .recording_name(format!("bug report {} {at}", view.title))
        .memory()
        .map_err(|e| failed(e.to_string()))?;
    // The session file as saved (a bare one for a file opened alone), the frame as read and
    // the tuning: what reopening needs.
    let session_text = match &view.session {
        Some(session) => crate::input::source::SessionText::of(session),
        None => crate::input::source::SessionText::of_file(&view.title, &view.cloud_path),
    };
    let frame = crate::input::source::capture_frame(
        &view.frames,
        &view.cloud_path,
        view.session.as_ref(),
        view.frame,
    )?;
    let source = crate::input::source::session_source(
        &session_text,
        frame,
        &view.params,
        &view.hsi_filter,
        &rerun::build_info().version.to_string(),
    );
    let outcomes = outcomes_of(view);
    let context = view.record_context(&outcomes);
    let mut targets = view.target_records();
    // The shown target's robustness, when the panel worked it out for it as it is now.
    if let (Some(found), Some((id, _))) = (shown_robustness, view.target()) {
        for target in targets.iter_mut().filter(|t| t.id == id.as_str()) {
            target.robustness = Some(found);
        }
    }
    add_executed(&mut targets, view.executed.as_deref());
    let logged = (|| -> Result<(), RecordError> {
        let first = targets.first().map(|t| (t.id, t.roi.target.center));
        let camera = view.camera.and_then(|c| c.intrinsics).is_some();
        let series = bag_plan.is_some();
        let layout = (camera || series).then_some(record::BagLayout {
            camera,
            depth: camera,
            series,
        });
        record::send_layout(&rec, first, layout, true)?;
        if let Some(arm) = &view.executed {
            record::log_executed_path(&rec, &arm.path)?;
        }
        record::log_source(&rec, &source)?;
        record::log_frame(
            &rec,
            &context,
            &FrameRecord {
                camera: view.camera.as_ref(),
                frame: None,
                cloud: Some(&view.analysis.cloud_in_roi),
                targets: &targets,
                filter: Some((&view.hsi_filter, &view.analysis.filter)),
            },
        )?;
        if let Some(plan) = bag_plan {
            log_bag_plan_series(&rec, plan, &view.params)?;
        }
        rec.log_static(
            "report",
            &rerun::TextDocument::from_markdown(report_markdown(view, bag_plan, at)),
        )?;
        rec.flush_blocking()?;
        Ok(())
    })();
    logged.map_err(|e| failed(e.to_string()))?;
    drop(rec);
    let bytes = storage
        .drain_as_bytes()
        .map_err(|e| failed(format!("cannot encode the recording: {e}")))?;
    write_atomically(path, &bytes)
}

/// Each planned frame's series (strategies, `n_h`, occupied blocks per layer) on the `frame`
/// and `ros_time` timelines, as `record` logs a bag's.
fn log_bag_plan_series(
    rec: &rerun::RecordingStream,
    plan: &ReportPlan,
    params: &crate::model::Params,
) -> Result<(), RecordError> {
    for frame in &plan.frames {
        let time = record::FrameTime {
            index: i64::try_from(frame.frame).unwrap_or(i64::MAX),
            stamp_ns: frame.stamp_ns,
        };
        for target in &frame.targets {
            let target = record::TargetRecord {
                id: &target.id,
                roi: &target.roi,
                counts: &target.counts,
                plan: &target.plan,
                contacts: None,
                executed: None,
                robustness: None,
            };
            record::log_series(rec, time, &target, params)?;
        }
    }
    rec.reset_time();
    Ok(())
}

/// The bug report's own document: where it came from, the app version, the parameters as
/// TOML, the filter, and every target's decision and outcome.
fn report_markdown(view: &View, bag_plan: Option<&ReportPlan>, at: &str) -> String {
    let mut text = format!(
        "# Bug report: {}\n\nWritten {at} by pushdrag {} (rerun {}).\n\n",
        view.title,
        env!("CARGO_PKG_VERSION"),
        rerun::build_info().version
    );
    if let Some(session) = &view.session {
        text.push_str(&format!(
            "Session `{}`, frame {} of {}.\n\n",
            session.file().display(),
            view.frame,
            view.frames.len()
        ));
    }
    if let Some(plan) = bag_plan {
        text.push_str(&format!(
            "The bag planned frame by frame (every {}: {} of {} frames{}): the series over \
             time are `series/{{id}}/...` on `ros_time`.\n\n",
            plan.every,
            plan.frames.len(),
            plan.total,
            if plan.running { ", still running" } else { "" }
        ));
    }
    text.push_str("## Parameters\n\n");
    // What was tuned away from the saved values (the session's, else the defaults) first.
    let changed = view.params.changed_from(&view.saved_params);
    if changed.is_empty() {
        text.push_str("As saved (none tuned away from the saved values).\n\n");
    } else {
        text.push_str("Tuned away from the saved values:\n\n");
        for key in &changed {
            text.push_str(&format!(
                "- **`{}`**: {} (saved {})\n",
                key.spec().name(),
                view.params.value(*key),
                view.saved_params.value(*key)
            ));
        }
        text.push('\n');
    }
    if view.hsi_filter != view.saved_filter {
        text.push_str("The HSI filter differs from the saved one.\n\n");
    }
    text.push_str("```toml\n");
    text.push_str(&view.params.to_toml_string());
    text.push_str("```\n\n## HSI filter\n\n```toml\n");
    text.push_str(&toml::to_string(&view.hsi_filter).unwrap_or_default());
    text.push_str("```\n\n## Targets\n\n");
    for (id, target) in &view.analysis.targets {
        text.push_str(&format!("### target {id}\n\n"));
        for summary in target.plan.stage_summaries() {
            text.push_str(&format!(
                "- stage {} ({}): **{}**: {}\n",
                summary.stage.number(),
                summary.layers,
                summary.strategy,
                summary.reason
            ));
        }
        let outcome = view.outcome(id);
        text.push_str(&format!("\nOutcome:\n\n{}\n", outcome_markdown(&outcome)));
    }
    text
}
