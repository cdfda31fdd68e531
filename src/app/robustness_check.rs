//! How robust the shown target's decision is, asked for in the panel: worked out in the
//! background over perturbed boxes ([`crate::perception::robustness`], 200 samples, seed 1)
//! on the points its blocks count (a job of its [`JobRunner`]: a newer check supersedes
//! one under way), and shown while the target, frame, parameters and filter
//! are those it was worked out for.

use super::jobs::JobRunner;
use super::workbench::{View, Workbench};
use crate::model::Params;
use crate::perception::hsi::HsiFilter;
use crate::perception::robustness::{ErrorModel, Robustness, robustness};
use std::path::PathBuf;
use std::sync::Arc;

/// The samples the panel's check draws.
pub const PANEL_SAMPLES: usize = 200;
/// Their seed.
pub const PANEL_SEED: u64 = 1;

/// What a check was made for.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckKey {
    path: PathBuf,
    frame: usize,
    target: String,
    params: Params,
    hsi_filter: HsiFilter,
}

fn key_of(view: &View) -> Option<CheckKey> {
    let (id, _) = view.target()?;
    Some(CheckKey {
        path: view.path.clone(),
        frame: view.frame,
        target: id.clone(),
        params: view.params.clone(),
        hsi_filter: view.hsi_filter.clone(),
    })
}

/// The panel's robustness check: the one under way and the last one made.
pub struct RobustnessCheck {
    /// What the check under way is made for.
    running: Option<CheckKey>,
    job: JobRunner<Robustness>,
    done: Option<(CheckKey, Arc<Robustness>)>,
}

impl Default for RobustnessCheck {
    fn default() -> RobustnessCheck {
        RobustnessCheck {
            running: None,
            job: JobRunner::new("pushdrag-robustness"),
            done: None,
        }
    }
}

impl Workbench {
    /// Starts working out the shown target's robustness in the background.
    pub fn check_robustness(&mut self) {
        let Some(view) = &self.view else { return };
        let (Some(key), Some((_, planned))) = (key_of(view), view.target()) else {
            return;
        };
        let points = view.analysis.kept_positions().to_vec();
        let (target, counts, params) = (planned.roi.target, planned.counts, view.params.clone());
        let started = self.robustness.job.start("checking robustness", move |_| {
            robustness(
                &points,
                &target,
                &counts,
                &params,
                &ErrorModel::default(),
                PANEL_SAMPLES,
                PANEL_SEED,
            )
        });
        match started {
            Ok(()) => self.robustness.running = Some(key),
            Err(error) => self.error(format!("error: the robustness check: {error}")),
        }
    }

    /// Takes a finished check; returns whether one arrived.
    pub(super) fn poll_robustness(&mut self) -> bool {
        let Some(found) = self.robustness.job.try_take() else {
            return false;
        };
        if let Some(key) = self.robustness.running.take() {
            self.robustness.done = Some((key, Arc::new(found)));
        }
        true
    }

    /// The shown target's robustness, when a check was made for it as it is now.
    pub fn shown_robustness(&self) -> Option<&Arc<Robustness>> {
        let key = key_of(self.view.as_ref()?)?;
        self.robustness
            .done
            .as_ref()
            .filter(|(made_for, _)| *made_for == key)
            .map(|(_, found)| found)
    }

    /// Whether a check for the shown target as it is now is under way.
    pub fn robustness_running(&self) -> bool {
        let key = self.view.as_ref().and_then(key_of);
        self.robustness
            .running
            .as_ref()
            .is_some_and(|made_for| Some(made_for) == key.as_ref())
    }
}
