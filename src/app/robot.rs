//! The robot's planner (`pushdrag node`), linked from the app: its parameters read over its
//! parameter services and shown beside the panel's; compared with the tuned ones through
//! A/B (the robot's set as the baseline, on the shown frame and the season); and, only when
//! the operator clicks "apply to robot", all of the tuned set sent in one
//! `set_parameters_atomically`, the robot's answer shown and its parameters read again. Each
//! call is a job that carries what it sends; a newer call supersedes one under way, and a
//! result is installed only for the link it was made for.

use super::ab::Baseline;
use super::robot_link::{Handed, RobotResult, client_for};
pub use super::robot_link::{ROBOT_TIMEOUT, RobotAnswer, RobotLink, RobotTarget};
use super::workbench::Workbench;
use crate::live::param_client::ParamClient;
use std::time::Duration;

impl Workbench {
    /// Links the robot's planner `target` and reads its parameters.
    pub(super) fn connect_robot(&mut self, target: RobotTarget) {
        let same = self
            .robot
            .as_ref()
            .is_some_and(|link| link.target == target);
        if !same {
            self.robot = Some(RobotLink::new(target));
        }
        self.read_robot();
    }

    /// Starts `call` on the linked robot's client, as a job saying `what`.
    fn start_robot_job(
        &mut self,
        what: &str,
        call: impl FnOnce(&mut ParamClient, &dyn Fn() -> bool) -> RobotResult + Send + 'static,
    ) {
        let Some(link) = &mut self.robot else {
            self.error("error: no robot is linked: give its node first");
            return;
        };
        let target = link.target.clone();
        let client = link.client.clone();
        let started = link
            .jobs
            .start(format!("{what} {}", target.node), move |context| {
                let cancelled = || context.is_cancelled();
                // A client left poisoned by a failed call is made anew.
                let mut slot = client.lock().unwrap_or_else(|poisoned| {
                    let mut slot = poisoned.into_inner();
                    *slot = None;
                    slot
                });
                let result = match client_for(&mut slot, &target) {
                    Ok(client) => call(client, &cancelled),
                    Err(error) => RobotResult::Failed(error),
                };
                Handed { target, result }
            });
        if let Err(error) = started {
            link.error = Some(error.to_string());
        }
    }

    /// Reads the robot's parameters again.
    pub(super) fn read_robot(&mut self) {
        self.start_robot_job("reading the parameters of", |client, cancelled| {
            RobotResult::Read(client.fetch(ROBOT_TIMEOUT, cancelled))
        });
    }

    /// Sends the tuned parameters (the panel's) to the robot, in one atomic set.
    pub(super) fn apply_to_robot(&mut self) {
        let Some(sent) = self.view.as_ref().map(|view| view.params.clone()) else {
            self.error("error: nothing is shown: the parameters sent are the panel's");
            return;
        };
        self.start_robot_job("setting the parameters of", move |client, cancelled| {
            let answer = client.apply(&sent, ROBOT_TIMEOUT, cancelled);
            let after = client.fetch(ROBOT_TIMEOUT, cancelled);
            RobotResult::Applied {
                sent,
                answer,
                after,
            }
        });
    }

    /// Installs what the robot answered; returns whether anything changed.
    pub(super) fn poll_robot(&mut self) -> bool {
        let Some(link) = &mut self.robot else {
            return false;
        };
        let Some(handed) = link.jobs.try_take() else {
            return false;
        };
        if handed.target != link.target {
            return false;
        }
        // `apply_error`: an apply got no answer; the read after it must not hide that.
        let (read, apply_error) = match handed.result {
            RobotResult::Read(read) => (read, false),
            RobotResult::Failed(error) => (Err(error), false),
            RobotResult::Applied {
                sent,
                answer,
                after,
            } => {
                let failed = match answer {
                    Ok(result) => {
                        link.answer = Some(RobotAnswer {
                            sent,
                            successful: result.successful,
                            reason: result.reason,
                        });
                        false
                    }
                    Err(error) => {
                        // No answer: what the robot said to an earlier apply is not this one's.
                        link.answer = None;
                        link.error = Some(error);
                        true
                    }
                };
                (after, failed)
            }
        };
        let now_running = match read {
            Ok(params) => {
                link.params = Some(params.clone());
                if !apply_error {
                    link.error = None;
                }
                Some(params)
            }
            Err(error) => {
                if !apply_error {
                    link.error = Some(error);
                }
                None
            }
        };
        // A/B against the robot follows what it now runs.
        if let (Some(params), Some(ab)) = (now_running, &self.ab)
            && matches!(ab.baseline, Baseline::Robot(_))
            && ab.baseline != Baseline::Robot(params.clone())
        {
            self.set_ab(Some(Baseline::Robot(params)));
        }
        true
    }

    /// Polls until `done` holds or `timeout` passed (tests drive the link without a window).
    pub fn wait_for_robot(&mut self, timeout: Duration, done: impl Fn(&Workbench) -> bool) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            self.poll();
            if done(self) {
                return true;
            }
            if std::time::Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}
