//! The bug report: an `.rrd` of everything the view shows, with a document of where it came
//! from, the versions, the parameters and filter, and every target's decision and outcome.

use super::viewer_log::outcomes_of;
use super::workbench::{View, Workbench};
use crate::formats::FileError;
use crate::formats::atomic::write_atomically;
use crate::record::{self, FrameRecord, RecordError, outcome_markdown};
use std::path::{Path, PathBuf};

impl Workbench {
    /// Writes `reports/<session>-<time>.rrd` with everything shown now, the parameters, the
    /// outcomes and the app version; returns its path.
    pub fn write_report(&mut self) -> Option<PathBuf> {
        let Some(view) = &self.view else {
            self.error("error: nothing is open to report");
            return None;
        };
        let at = crate::store::now_rfc3339();
        let stamp: String = at.chars().filter(|c| *c != '-' && *c != ':').collect();
        let path = self
            .reports_folder
            .join(format!("{}-{stamp}.rrd", record::safe_name(&view.title)));
        match write_report_file(&path, view, &at) {
            Ok(()) => {
                self.info(format!("wrote the bug report {}", path.display()));
                self.last_report = Some(path.clone());
                Some(path)
            }
            Err(error) => {
                self.error(format!("error: {error}"));
                None
            }
        }
    }
}

fn write_report_file(path: &Path, view: &View, at: &str) -> Result<(), FileError> {
    let failed = |message: String| FileError::new(path, message);
    if let Some(folder) = path.parent()
        && !folder.as_os_str().is_empty()
    {
        std::fs::create_dir_all(folder)
            .map_err(|e| failed(format!("cannot create the folder: {e}")))?;
    }
    let (rec, storage) = rerun::RecordingStreamBuilder::new("pushdrag")
        .recording_name(format!("bug report {} {at}", view.title))
        .memory()
        .map_err(|e| failed(e.to_string()))?;
    let outcomes = outcomes_of(view);
    let context = view.record_context(&outcomes);
    let targets = view.target_records();
    let logged = (|| -> Result<(), RecordError> {
        let first = targets.first().map(|t| (t.id, t.roi.target.center));
        let camera = view.camera.and_then(|c| c.intrinsics).is_some();
        let layout = camera.then_some(record::BagLayout {
            camera,
            series: false,
        });
        record::send_layout(&rec, first, layout, true)?;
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
        rec.log_static(
            "report",
            &rerun::TextDocument::from_markdown(report_markdown(view, at)),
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

/// The bug report's own document: where it came from, the app version, the parameters as
/// TOML, the filter, and every target's decision and outcome.
fn report_markdown(view: &View, at: &str) -> String {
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
    text.push_str("## Parameters\n\n```toml\n");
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
