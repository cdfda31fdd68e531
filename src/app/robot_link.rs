//! The link to the robot's planner (`pushdrag node`) that the workbench holds: which node,
//! what it last said, and the job runner its calls go through (the calls themselves are in
//! `robot`).

use super::jobs::JobRunner;
use crate::live::param_client::ParamClient;
use crate::model::Params;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How long a call to the robot waits for its answer.
pub const ROBOT_TIMEOUT: Duration = Duration::from_secs(15);

/// Which robot: a node on a domain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RobotTarget {
    pub domain: u16,
    /// The node's full name (`/planner`, `/robot1/planner`).
    pub node: String,
}

/// What the robot said to the last "apply".
#[derive(Clone, Debug, PartialEq)]
pub struct RobotAnswer {
    /// The parameters sent.
    pub sent: Params,
    pub successful: bool,
    /// Why not, in the robot's words (empty when it took them).
    pub reason: String,
}

pub(super) enum RobotResult {
    /// The client could not be made (the domain could not be joined).
    Failed(String),
    Read(Result<Params, String>),
    Applied {
        sent: Params,
        answer: Result<crate::formats::node_msgs::parameters::SetResult, String>,
        after: Result<Params, String>,
    },
}

pub(super) struct Handed {
    pub(super) target: RobotTarget,
    pub(super) result: RobotResult,
}

/// The link to the robot's planner.
pub struct RobotLink {
    pub target: RobotTarget,
    /// The robot's parameters, as last read.
    pub params: Option<Params>,
    pub answer: Option<RobotAnswer>,
    /// What failed last (no such node, no answer).
    pub error: Option<String>,
    /// The client, kept between calls (its participant has found the node).
    pub(super) client: Arc<Mutex<Option<ParamClient>>>,
    pub(super) jobs: JobRunner<Handed>,
}

impl RobotLink {
    /// A link to `target`, nothing read yet.
    pub(super) fn new(target: RobotTarget) -> RobotLink {
        RobotLink {
            target,
            params: None,
            answer: None,
            error: None,
            client: Arc::new(Mutex::new(None)),
            jobs: JobRunner::new("pushdrag robot"),
        }
    }

    /// Whether a call is under way, and what it is.
    pub fn busy(&self) -> Option<String> {
        self.jobs.progress().map(|progress| progress.what())
    }
}

/// The link's client for `target`, made (joining its domain) if there is none yet.
pub(super) fn client_for<'a>(
    slot: &'a mut Option<ParamClient>,
    target: &RobotTarget,
) -> Result<&'a mut ParamClient, String> {
    if slot
        .as_ref()
        .is_none_or(|client| client.node() != target.node)
    {
        *slot = Some(ParamClient::join(target.domain, &target.node).map_err(|e| e.to_string())?);
    }
    slot.as_mut().ok_or_else(|| "no client".to_owned())
}
