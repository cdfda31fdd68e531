//! `pushdrag node`: the planner as a ROS 2 node on the robot. It reads the camera and the
//! detections as `live` does and, for every planned frame, publishes the `plan --json`
//! document on `~/decisions` (`std_msgs/String`) and each target's path on
//! `~/target_{id}/path` (`nav_msgs/Path` in `--frame-out`, default the RoI frame's TF frame),
//! `~` being `/NAMESPACE/NAME`. It writes only those topics of its own. SIGINT or SIGTERM ends
//! it (exit 0).

use super::live::{FrameSink, note, plan_live_frames, status_period, stop_on_signal};
use super::{CliError, ParamArgs, effective_params};
use clap::Args;
use pushdrag::live::dds::domain_id;
use pushdrag::live::publish::NodeOutputs;
use pushdrag::live::{LiveSession, LiveSettings};

/// `pushdrag node`: which graph, which node, and the frames of its outputs.
#[derive(Debug, Args)]
pub struct NodeArgs {
    /// The ROS 2 domain (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, value_name = "N")]
    pub domain: Option<u16>,
    /// The node's name.
    #[arg(long, value_name = "NAME", default_value = "pushdrag")]
    pub name: String,
    /// The node's namespace: it reads the topics under it (and /tf, /tf_static) and publishes
    /// under NS/NAME.
    #[arg(long, value_name = "NS")]
    pub namespace: Option<String>,
    /// The TF frame the RoI frame is fixed to, read as REP 103 (default base_link).
    #[arg(long, value_name = "FRAME")]
    pub roi_frame: Option<String>,
    /// The TF frame the paths are published in (default: the RoI frame's).
    #[arg(long, value_name = "FRAME")]
    pub frame_out: Option<String>,
    /// Print the status as one `live: status {json}` line on stderr every SECONDS.
    #[arg(long, value_name = "SECONDS")]
    pub status_every: Option<f64>,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// A ROS 2 name part: letters, digits and `_`, not starting with a digit.
fn is_name(name: &str) -> bool {
    name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Publishes each planned frame on the node's topics.
struct Publishing {
    outputs: NodeOutputs,
}

impl FrameSink for Publishing {
    fn planned(&mut self, line: &str, paths: &[(String, Vec<u8>)]) -> Result<bool, CliError> {
        // A frame that cannot be published is named; the node goes on with the next.
        if let Err(error) = self.outputs.publish_decision(line.trim_end()) {
            note(&error.to_string());
        }
        for (id, payload) in paths {
            if let Err(error) = self.outputs.publish_path(id, payload) {
                note(&error.to_string());
            }
        }
        Ok(true)
    }
}

/// Runs `pushdrag node` until SIGINT or SIGTERM.
pub fn node_command(args: &NodeArgs) -> Result<String, CliError> {
    if !is_name(&args.name) {
        return Err(CliError::Text(format!(
            "--name {:?}: a ROS 2 node name is letters, digits and _, not starting with a digit",
            args.name
        )));
    }
    if let Some(namespace) = &args.namespace
        && !namespace
            .trim_matches('/')
            .split('/')
            .all(|part| part.is_empty() || is_name(part))
    {
        return Err(CliError::Text(format!(
            "--namespace {namespace:?}: each part is letters, digits and _, not starting with a \
             digit"
        )));
    }
    let params = effective_params(&args.params)?;
    let status_every = status_period(args.status_every)?;
    let settings = LiveSettings {
        domain: domain_id(args.domain).map_err(|e| CliError::Text(e.to_string()))?,
        namespace: args.namespace.clone(),
        roi_frame: args.roi_frame.clone(),
        ..LiveSettings::default()
    };
    let frame_out = args
        .frame_out
        .clone()
        .or_else(|| args.roi_frame.clone())
        .unwrap_or_else(|| "base_link".to_owned());
    let stop = stop_on_signal("node")?;
    super::memory::keep_frame_buffers();
    let mut session = LiveSession::join(&settings).map_err(|e| CliError::Text(e.to_string()))?;
    let outputs = NodeOutputs::new(session.participant(), args.namespace.as_deref(), &args.name)
        .map_err(|e| CliError::Text(e.to_string()))?;
    note(&format!(
        "node {}: decisions on {}, paths in {frame_out}",
        args.name,
        outputs.decisions_topic()
    ));
    let mut sink = Publishing { outputs };
    plan_live_frames(
        &mut session,
        &settings,
        &params,
        Some(frame_out),
        status_every,
        &stop,
        &mut sink,
    )?;
    Ok(String::new())
}
