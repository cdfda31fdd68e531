//! `pushdrag node`: the planner as a ROS 2 node on the robot. It reads the camera and the
//! detections as `live` does and, for every planned frame, publishes the `plan --json`
//! document on `~/decisions` (`std_msgs/String`) and each target's path on
//! `~/target_{id}/path` (`nav_msgs/Path` in `--frame-out`, default the RoI frame's TF frame),
//! `~` being `/NAMESPACE/NAME`. It writes only those topics of its own. SIGINT or SIGTERM ends
//! it (exit 0).

use super::live::{FrameSink, note, now_ns, plan_live_frames, status_period, stop_on_signal};
use super::plan_bag::FrameMessages;
use super::{CliError, ParamArgs, effective_params};
use clap::Args;
use pushdrag::formats::node_msgs::graph::{NodeEntities, encode_participant_entities};
use pushdrag::formats::node_msgs::parameters::encode_parameter_event;
use pushdrag::formats::node_msgs::status::{
    Diagnostic, DiagnosticLevel, LogLevel, encode_diagnostics, encode_log,
};
use pushdrag::live::dds::domain_id;
use pushdrag::live::node_params::all_parameters;
use pushdrag::live::publish::NodeOutputs;
use pushdrag::live::services::ParameterServer;
use pushdrag::live::{LiveSession, LiveSettings};
use pushdrag::model::Params;
use std::path::Path;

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

/// Whether `path` names a YAML file (`.yaml`, `.yml`).
fn is_yaml(path: &Path) -> bool {
    path.extension()
        .and_then(|extension| extension.to_str())
        .is_some_and(|extension| matches!(extension.to_ascii_lowercase().as_str(), "yaml" | "yml"))
}

/// The node's parameters from a ROS 2 parameter file (read as `--ros-args --params-file FILE`
/// reads it: the `ros__parameters` of the entries naming this node, `/**`, `NAME`,
/// `/NS/NAME`, with `*` and `**` wildcards; later entries over earlier ones), then the
/// `--set`s.
fn node_params_file(
    path: &Path,
    name: &str,
    namespace: Option<&str>,
    args: &ParamArgs,
) -> Result<Params, CliError> {
    let params = pushdrag::formats::ros2_params::read_params_file(path, name, namespace)?;
    super::apply_overrides(params, &args.overrides)
}

/// A ROS 2 name part: letters, digits and `_`, not starting with a digit.
fn is_name(name: &str) -> bool {
    name.chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// How often the node publishes its diagnostics.
const DIAGNOSTICS_EVERY_NS: u64 = 1_000_000_000;

/// Publishes each planned frame on the node's topics, answers its parameter services between
/// frames, and reports on `/diagnostics` and `/rosout`.
struct Publishing {
    outputs: NodeOutputs,
    services: ParameterServer,
    next_diagnostics_ns: u64,
    /// The node's namespace as ROS 2's graph names it (`/` at the root).
    namespace: String,
    /// The readers and path writers the last graph entry named.
    graph_entry_counts: Option<(usize, usize)>,
}

impl Publishing {
    /// Publishes the graph entry (`ros2 node list`) when the node's endpoints changed.
    fn publish_graph_entry(&mut self, session: &LiveSession) {
        let mut readers = session.reader_guids();
        let counts = (readers.len(), self.outputs.path_writers());
        if self.graph_entry_counts == Some(counts) {
            return;
        }
        let (service_readers, service_writers) = self.services.endpoint_guids();
        readers.extend(service_readers);
        let mut writers = self.outputs.writer_guids();
        writers.extend(service_writers);
        let payload = encode_participant_entities(
            &session.participant_guid(),
            &[NodeEntities {
                namespace: &self.namespace,
                name: self.outputs.name(),
                readers: &readers,
                writers: &writers,
            }],
        );
        match self.outputs.publish_graph_entry(&payload) {
            Ok(()) => self.graph_entry_counts = Some(counts),
            Err(error) => note(&error.to_string()),
        }
    }

    /// `text` on stderr (`live: ...`) and on `/rosout`.
    fn log(&self, level: LogLevel, text: &str) {
        note(text);
        let line = encode_log(now_ns(), level, &self.outputs.logger_name(), text);
        if let Err(error) = self.outputs.publish_log(&line) {
            note(&error.to_string());
        }
    }

    fn publish_diagnostics(&self, session: &LiveSession) {
        let status = session.status(now_ns());
        let ms = |value: Option<f64>| value.map_or_else(|| "-".to_owned(), |v| format!("{v:.1}"));
        let values = [
            ("frames planned", status.planned.to_string()),
            (
                "frames dropped (planning behind)",
                status.dropped.to_string(),
            ),
            ("messages received", status.received.to_string()),
            ("messages refused", status.refused.to_string()),
            ("latency p50 ms", ms(status.latency.p50_ms)),
            ("latency p99 ms", ms(status.latency.p99_ms)),
            ("camera", status.camera.clone().unwrap_or_default()),
        ]
        .map(|(key, value)| (key.to_owned(), value));
        let (level, message) = if !status.missing.is_empty() {
            (DiagnosticLevel::Warn, status.missing.join("; "))
        } else if status.dropped > 0 {
            (
                DiagnosticLevel::Warn,
                format!(
                    "{} frames dropped: planning is behind the camera",
                    status.dropped
                ),
            )
        } else {
            (DiagnosticLevel::Ok, "planning every frame".to_owned())
        };
        let name = format!("pushdrag: {}", self.outputs.full_name());
        let payload = encode_diagnostics(
            now_ns(),
            &Diagnostic {
                level,
                name: &name,
                message: &message,
                hardware_id: "",
                values: &values,
            },
        );
        if let Err(error) = self.outputs.publish_diagnostics(&payload) {
            note(&error.to_string());
        }
    }
}

impl FrameSink for Publishing {
    fn planned(&mut self, line: &str, messages: &FrameMessages) -> Result<bool, CliError> {
        // A frame that cannot be published is named; the node goes on with the next.
        if let Err(error) = self.outputs.publish_decision(line.trim_end()) {
            note(&error.to_string());
        }
        for (id, payload) in &messages.paths {
            if let Err(error) = self.outputs.publish_path(id, payload) {
                note(&error.to_string());
            }
        }
        if let Some(markers) = &messages.markers
            && let Err(error) = self.outputs.publish_blocks(markers)
        {
            note(&error.to_string());
        }
        Ok(true)
    }

    fn warn(&mut self, text: &str) {
        self.log(LogLevel::Warn, text);
    }

    fn between_frames(&mut self, params: &mut Params, session: &LiveSession) {
        let served = self.services.serve(params, &self.outputs, now_ns());
        for text in &served.notes {
            let level = if text.contains("refused") || text.contains("is not one") {
                LogLevel::Warn
            } else {
                LogLevel::Info
            };
            self.log(level, text);
        }
        let now = now_ns();
        if now >= self.next_diagnostics_ns {
            self.publish_graph_entry(session);
            self.publish_diagnostics(session);
            self.next_diagnostics_ns = now.saturating_add(DIAGNOSTICS_EVERY_NS);
        }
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
    // `--params FILE.yaml` is a ROS 2 parameter file; any other `--params` pushdrag's TOML.
    let params = match &args.params.params {
        Some(path) if is_yaml(path) => {
            node_params_file(path, &args.name, args.namespace.as_deref(), &args.params)?
        }
        _ => effective_params(&args.params)?,
    };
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
    let services = ParameterServer::new(session.participant(), &outputs, &outputs.full_name())
        .map_err(|e| CliError::Text(e.to_string()))?;
    // The parameters declared, as rclcpp announces them.
    let declared = encode_parameter_event(
        now_ns(),
        &outputs.full_name(),
        &all_parameters(&params),
        &[],
    );
    if let Err(error) = outputs.publish_parameter_event(&declared) {
        note(&error.to_string());
    }
    let namespace = match args.namespace.as_deref().map(|ns| ns.trim_matches('/')) {
        None | Some("") => "/".to_owned(),
        Some(namespace) => format!("/{namespace}"),
    };
    let mut sink = Publishing {
        outputs,
        services,
        next_diagnostics_ns: 0,
        namespace,
        graph_entry_counts: None,
    };
    sink.log(
        LogLevel::Info,
        &format!(
            "planning; parameters on {}/set_parameters",
            sink.outputs.full_name()
        ),
    );
    plan_live_frames(
        &mut session,
        &settings,
        params,
        Some(frame_out),
        status_every,
        &stop,
        &mut sink,
    )?;
    Ok(String::new())
}
