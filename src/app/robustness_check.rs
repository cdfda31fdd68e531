//! How robust the shown target's decision is, asked for in the panel: worked out in the
//! background over perturbed boxes ([`crate::perception::robustness`], 200 samples, seed 1)
//! on the points its blocks count (a job of its [`JobRunner`]: a newer check supersedes
//! one under way), and shown while the target, frame, parameters and filter
//! are those it was worked out for.

use super::jobs::{JobRunner, StartError};
use super::view::View;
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

impl RobustnessCheck {
    /// Starts working out the view's shown target's robustness in the background (a check
    /// under way is superseded).
    pub(super) fn start(&mut self, view: &View) -> Result<(), StartError> {
        let (Some(key), Some((_, planned))) = (key_of(view), view.target()) else {
            return Ok(());
        };
        let points = view.analysis.kept_positions().to_vec();
        let (target, counts, params) = (planned.roi.target, planned.counts, view.params.clone());
        self.job.start("checking robustness", move |_| {
            robustness(
                &points,
                &target,
                &counts,
                &params,
                &ErrorModel::default(),
                PANEL_SAMPLES,
                PANEL_SEED,
            )
        })?;
        self.running = Some(key);
        Ok(())
    }

    /// Takes a finished check; returns whether one arrived.
    pub(super) fn poll(&mut self) -> bool {
        let Some(found) = self.job.try_take() else {
            return false;
        };
        if let Some(key) = self.running.take() {
            self.done = Some((key, Arc::new(found)));
        }
        true
    }

    /// The view's shown target's robustness, when a check was made for it as it is now.
    pub(super) fn shown(&self, view: Option<&View>) -> Option<&Arc<Robustness>> {
        let key = key_of(view?)?;
        self.done
            .as_ref()
            .filter(|(made_for, _)| *made_for == key)
            .map(|(_, found)| found)
    }

    /// Whether a check for the view's shown target as it is now is under way.
    pub(super) fn running_for(&self, view: Option<&View>) -> bool {
        let key = view.and_then(key_of);
        self.running
            .as_ref()
            .is_some_and(|made_for| Some(made_for) == key.as_ref())
    }
}
