//! The workbench's side of its background checks: the whole-bag plan ([`super::bag_plan`])
//! and the robustness check ([`super::robustness_check`]) started from the view, polled, and
//! shown while they are the view's.

use super::bag_plan::BagPlan;
use super::workbench::Workbench;
use crate::perception::robustness::Robustness;
use std::sync::Arc;

impl Workbench {
    /// Starts planning every `every`th frame of the shown bag under the tuning of now (a
    /// plan in progress is cancelled).
    pub fn start_bag_plan(&mut self, every: usize) {
        self.cancel_bag_plan();
        let Some(view) = &self.view else { return };
        match BagPlan::start(view, every) {
            Ok(plan) => self.bag_plan = Some(plan),
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Stops the whole-bag plan in progress (what it planned stays).
    pub fn cancel_bag_plan(&mut self) {
        if let Some(plan) = &mut self.bag_plan {
            plan.cancel();
        }
    }

    /// Takes the frames the whole-bag plan finished; returns whether any arrived.
    pub(super) fn poll_bag_plan(&mut self) -> bool {
        let Some(plan) = &mut self.bag_plan else {
            return false;
        };
        let view = self.view.as_ref();
        if view.map(|v| &v.path) != Some(&plan.path) {
            // Another entry is shown: the plan is for what is gone.
            plan.cancel();
            self.bag_plan = None;
            return true;
        }
        plan.take_planned(view.map(|v| &v.params))
    }

    /// Brings the whole-bag plan in line with the view's tuning after a change: re-planned
    /// from the kept counts when they still hold, else marked stale.
    pub(super) fn follow_tuning_in_bag_plan(&mut self) {
        if let (Some(view), Some(plan)) = (&self.view, &mut self.bag_plan) {
            plan.follow_tuning(view);
        }
    }

    /// Starts working out the shown target's robustness in the background.
    pub fn check_robustness(&mut self) {
        let Some(view) = &self.view else { return };
        if let Err(error) = self.robustness.start(view) {
            self.error(format!("error: the robustness check: {error}"));
        }
    }

    /// Takes a finished check; returns whether one arrived.
    pub(super) fn poll_robustness(&mut self) -> bool {
        self.robustness.poll()
    }

    /// The shown target's robustness, when a check was made for it as it is now.
    pub fn shown_robustness(&self) -> Option<&Arc<Robustness>> {
        self.robustness.shown(self.view.as_ref())
    }

    /// Whether a check for the shown target as it is now is under way.
    pub fn robustness_running(&self) -> bool {
        self.robustness.running_for(self.view.as_ref())
    }
}
