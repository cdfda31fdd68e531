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

    /// Reads the robot's parameters again.
    pub(super) fn read_robot(&mut self) {
        let Some(link) = &mut self.robot else {
            self.error("error: no robot is linked: give its node first");
            return;
        };
        let target = link.target.clone();
        let client = link.client.clone();
        let started = link.jobs.start(
            format!("reading {}'s parameters", target.node),
            move |context| {
                let cancelled = || context.is_cancelled();
                let result = match client.lock() {
                    Ok(mut slot) => client_for(&mut slot, &target)
                        .and_then(|client| client.fetch(ROBOT_TIMEOUT, &cancelled)),
                    Err(_) => Err("the robot's client failed before".to_owned()),
                };
                Handed {
                    target,
                    result: RobotResult::Read(result),
                }
            },
        );
        if let Err(error) = started {
            link.error = Some(error.to_string());
        }
    }

    /// Sends the tuned parameters (the panel's) to the robot, in one atomic set.
    pub(super) fn apply_to_robot(&mut self) {
        let Some(sent) = self.view.as_ref().map(|view| view.params.clone()) else {
            self.error("error: nothing is shown: the parameters sent are the panel's");
            return;
        };
        let Some(link) = &mut self.robot else {
            self.error("error: no robot is linked: give its node first");
            return;
        };
        let target = link.target.clone();
        let client = link.client.clone();
        let started = link.jobs.start(
            format!("setting {}'s parameters", target.node),
            move |context| {
                let cancelled = || context.is_cancelled();
                let (answer, after) = match client.lock() {
                    Ok(mut slot) => match client_for(&mut slot, &target) {
                        Ok(client) => {
                            let answer = client.apply(&sent, ROBOT_TIMEOUT, &cancelled);
                            let after = client.fetch(ROBOT_TIMEOUT, &cancelled);
                            (answer, after)
                        }
                        Err(error) => (Err(error.clone()), Err(error)),
                    },
                    Err(_) => {
                        let error = "the robot's client failed before".to_owned();
                        (Err(error.clone()), Err(error))
                    }
                };
                Handed {
                    target,
                    result: RobotResult::Applied {
                        sent,
                        answer,
                        after,
                    },
                }
            },
        );
        if let Err(error) = started {
            link.error = Some(error.to_string());
        }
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
        let read = match handed.result {
            RobotResult::Read(read) => read,
            RobotResult::Applied {
                sent,
                answer,
                after,
            } => {
                match answer {
                    Ok(result) => {
                        link.answer = Some(RobotAnswer {
                            sent,
                            successful: result.successful,
                            reason: result.reason,
                        });
                        link.error = None;
                    }
                    Err(error) => link.error = Some(error),
                }
                after
            }
        };
        let now_running = match read {
            Ok(params) => {
                link.params = Some(params.clone());
                Some(params)
            }
            Err(error) => {
                link.error = Some(error);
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
