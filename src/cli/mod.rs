//! The command line: argument definitions, dispatch, and the commands `plan` and `params`;
//! the others (`info`, `record`, `synth`, `label`, `report`, `whatif`, `sweep`, ...) each
//! have a module of their own.
//!
//! Every failure becomes one [`CliError`] line; `main` prints it after `error:` and exits 2.

mod export;
mod info;
mod input_args;
mod label;
#[cfg(feature = "live")]
mod live;
#[cfg(feature = "live")]
pub mod memory;
#[cfg(feature = "live")]
mod node;
mod plan;
mod plan_bag;
mod plan_output;
#[cfg(feature = "record")]
mod record;
pub mod research;
mod robustness;
mod synth;
#[cfg(all(feature = "viewer", feature = "live"))]
pub mod view;

use clap::{Args, Parser, Subcommand};
use pushdrag::formats::FileError;
use pushdrag::model::{ParamError, ParamKey, ParamValue, Params};
use pushdrag::perception::pipeline::PlannedTarget;
use std::io::Write;
use std::path::PathBuf;

/// pushdrag: plan and inspect push-and-drag obstacle separation for strawberry picking.
/// Without a command, opens the desktop app (as `pushdrag view`).
#[derive(Debug, Parser)]
#[command(name = "pushdrag", version, about, long_about = None)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[cfg(feature = "viewer")]
    #[command(flatten)]
    pub view: ViewArgs,
}

/// `pushdrag [view] [PATH]`: the desktop app.
#[cfg(feature = "viewer")]
#[derive(Debug, Clone, Args)]
pub struct ViewArgs {
    /// A session folder, a folder of sessions, a cloud file or bag (PCD, PLY, MCAP, ...), or a
    /// recording of a session (`record SESSION`, a bug report: reopened as that session, its
    /// labels kept in `NAME.session/` beside it), or `ros2:[N]` (with the feature `live`: a
    /// running ROS 2 robot's graph on domain N, default ROS_DOMAIN_ID, else 0, shown live);
    /// default: the bundled `sessions/` folder.
    #[arg(value_name = "PATH")]
    pub path: Option<PathBuf>,
    /// Save a screenshot of the whole window once the data is shown, then exit.
    #[arg(long, value_name = "OUT.png")]
    pub screenshot: Option<PathBuf>,
    /// The window's size in points.
    #[arg(long, value_name = "WxH", default_value = "1400x900", value_parser = parse_window_size)]
    pub window_size: [f32; 2],
    /// Once a bag is open, plan every Nth of its frames in the background (as the panel's
    /// Whole bag buttons do); a screenshot waits until they are planned.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub plan_every: Option<u32>,
    /// Once the first entry is shown, tune KEY to VALUE (unsaved, as a slider would; the keys
    /// of `pushdrag params`; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Start with A/B on: the saved parameters' plan drawn beside the current one.
    #[arg(long)]
    pub ab: bool,
    /// Read every session of the list at start, for the season under the slider (a
    /// screenshot waits for its table).
    #[arg(long)]
    pub season: bool,
    /// With `ros2:[N]`: read only the topics under this namespace (and /tf, /tf_static).
    #[cfg(feature = "live")]
    #[arg(long, value_name = "NS")]
    pub namespace: Option<String>,
    /// With `ros2:[N]`: the TF frame the RoI frame is fixed to (default base_link).
    #[cfg(feature = "live")]
    #[arg(long, value_name = "FRAME")]
    pub roi_frame: Option<String>,
    /// With `ros2:[N]`: how many seconds of the robot's messages the buffer keeps (default 60).
    #[cfg(feature = "live")]
    #[arg(long, value_name = "SECONDS")]
    pub buffer: Option<f64>,
    /// With `ros2:[N]` and `--screenshot`: pause once this many live frames were shown, and
    /// take the screenshot of the paused buffer.
    #[cfg(feature = "live")]
    #[arg(long, value_name = "FRAMES", value_parser = clap::value_parser!(u64).range(1..))]
    pub pause_after: Option<u64>,
    /// Start on the failures: the list shows only sessions with a pick labelled a failure,
    /// and the first failure is shown (as the panel's filter and the F key do).
    #[arg(long)]
    pub failures: bool,
}

/// The app's first actions from `view --set K=V... [--ab]`; a bad assignment is an error.
#[cfg(feature = "viewer")]
pub fn view_start_actions(args: &ViewArgs) -> Result<Vec<pushdrag::app::Action>, CliError> {
    let mut actions: Vec<pushdrag::app::Action> = parse_overrides(&args.overrides)?
        .into_iter()
        .map(|(key, value)| pushdrag::app::Action::SetParam(key, value))
        .collect();
    if args.season {
        actions.push(pushdrag::app::Action::LoadSeason);
    }
    if args.failures {
        actions.push(pushdrag::app::Action::SetListOrder(
            pushdrag::app::list_order::ListOrder {
                filter: pushdrag::app::list_order::ListFilter {
                    outcome: Some(pushdrag::formats::session::StageOutcome::Failure),
                    cause_tag: None,
                },
                ..Default::default()
            },
        ));
        actions.push(pushdrag::app::Action::FirstFailure);
    }
    if args.ab {
        actions.push(pushdrag::app::Action::SetAb(Some(
            pushdrag::app::ab::Baseline::Saved,
        )));
    }
    Ok(actions)
}

#[cfg(feature = "viewer")]
fn parse_window_size(text: &str) -> Result<[f32; 2], String> {
    let (width, height) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{text}` is not WxH (e.g. 1400x900)"))?;
    let parse = |part: &str| -> Result<f32, String> {
        part.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (200..=8192).contains(v))
            .map(|v| v as f32)
            .ok_or_else(|| format!("`{text}`: each side must be 200..=8192 pixels"))
    };
    Ok([parse(width)?, parse(height)?])
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open the desktop app: the Rerun viewer with the tuning panel (the default command).
    #[cfg(feature = "viewer")]
    View(ViewArgs),
    /// Plan the three stages for a target from its block occupancy or from a point cloud.
    Plan(PlanArgs),
    /// Describe a point cloud file (PCD, PLY, or an MCAP bag's topics and frames).
    Info(InfoArgs),
    /// Write one frame's cloud, as planned, to a PCD or PLY file (for PCL, Open3D, CloudCompare).
    Export(export::ExportArgs),
    /// Write a Rerun recording (.rrd) of the analysis: cloud, 36 blocks, plan, gripper, decision.
    #[cfg(feature = "record")]
    Record(record::RecordArgs),
    /// Print the effective parameters as TOML (defaults, then --params, then --set), or as a
    /// ROS 2 parameter file for the robot's planner node.
    Params(ParamsArgs),
    /// Generate a synthetic session: a strawberry scene seen by a virtual D435.
    Synth(synth::SynthArgs),
    /// Success rates per stage and whole pick over labelled sessions (the paper's Fig. 9).
    Report(research::ReportArgs),
    /// Re-plan every target under a parameter change and list the decisions it alters.
    Whatif(research::WhatIfArgs),
    /// Plan every target for each value of a parameter: strategies and success rates.
    Sweep(research::SweepArgs),
    /// Label outcomes: one target's fields, or a CSV of many, saved safely beside other writers.
    Label(label::LabelArgs),
    /// Watch a running ROS 2 robot over DDS (read-only): each frame planned as a bag's.
    #[cfg(feature = "live")]
    Live(live::LiveArgs),
    /// The planner as a ROS 2 node: each frame's decision, paths and blocks published on its
    /// topics, every parameter a ROS 2 parameter (`--params` takes a ROS 2 `.yaml` file too).
    #[cfg(feature = "live")]
    Node(node::NodeArgs),
}

/// `pushdrag params`: the effective parameters, in which format.
#[derive(Debug, Args)]
pub struct ParamsArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    /// `toml` (a session's `[params]`, or `--params FILE`) or `ros2` (a ROS 2 parameter
    /// file: `NODE: ros__parameters: {...}`).
    #[arg(long, value_enum, default_value_t = ParamsFormat::Toml)]
    pub format: ParamsFormat,
    /// The node the ROS 2 file is for.
    #[arg(long, value_name = "NAME", default_value = "pushdrag")]
    pub node: String,
}

/// How `pushdrag params` prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ParamsFormat {
    Toml,
    Ros2,
}

/// Where the parameters come from.
#[derive(Debug, Args)]
pub struct ParamArgs {
    /// A TOML file of parameters; keys it leaves out keep their defaults.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Override one parameter (repeatable), e.g. --set t_h=6 --set a_h=0.03 (metres).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
}

/// `pushdrag plan`: a session (or a recording of one), an occupancy file, or a cloud or bag.
#[derive(Debug, Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub input: input_args::InputArgs,
    /// The frame of a bag to plan on (0 is the first, in stamp order).
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Also decide each target over N perturbed copies of its box (a detector's and a
    /// D435's errors, seeded): the share of each strategy per stage and how many points each
    /// block is from flipping (`robustness` in the JSON).
    #[arg(
        long,
        value_name = "N",
        requires = "json",
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100_000)
    )]
    pub robustness: Option<usize>,
    /// The seed of --robustness's samples.
    #[arg(long, value_name = "S", default_value_t = 1, requires = "robustness")]
    pub seed: u64,
    /// A bag's plan also in this TF frame (e.g. base_link): each target's waypoints moved
    /// into it at the frame's stamp (`frame_out` in the JSON).
    #[arg(long, value_name = "FRAME", requires = "cloud")]
    pub frame_out: Option<String>,
    /// With --frame-out, also write each target's path as a `nav_msgs/Path` in a ROS 2 MCAP
    /// (topic `/pushdrag/target_{id}/path`).
    #[arg(long, value_name = "OUT.mcap", requires = "frame_out")]
    pub path_mcap: Option<PathBuf>,
    #[command(flatten)]
    pub params: ParamArgs,
    /// Print the plan as JSON instead of a readable summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// A PCD, PLY or MCAP file.
    pub file: PathBuf,
    /// The PointCloud2 topic of an MCAP bag (default: its only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// The camera_info topic a bag's depth images are deprojected with (default: the one of
    /// their own namespace and frame; nothing else is used unless named here).
    #[arg(long, value_name = "TOPIC")]
    pub camera_info: Option<String>,
    /// Print JSON (docs/method.md section 11) instead of a readable summary.
    #[arg(long)]
    pub json: bool,
}

/// A command that failed; its text is one line naming the file or argument at fault.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("--set {assignment}: {error}")]
    Override {
        assignment: String,
        error: ParamError,
    },
    #[error("--target {text}: {message}")]
    Target { text: String, message: String },
    #[error("cannot write the output: {0}")]
    Output(std::io::Error),
    #[error("{0}")]
    Text(String),
}

/// Runs one command (all but `view`, which `main` hands to the app).
pub fn run(command: Command) -> Result<(), CliError> {
    let output = match command {
        #[cfg(feature = "viewer")]
        Command::View(_) => String::new(),
        Command::Plan(args) => plan::plan_command(&args)?,
        Command::Params(args) => {
            let params = effective_params(&args.params)?;
            match args.format {
                ParamsFormat::Toml => params.to_toml_string(),
                ParamsFormat::Ros2 => {
                    // A ROS 2 node name (with its namespace), or `/**` for every node.
                    let valid = args.node == "/**"
                        || args
                            .node
                            .starts_with(|c: char| c.is_ascii_alphabetic() || c == '_' || c == '/')
                            && args
                                .node
                                .chars()
                                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
                    if !valid {
                        return Err(CliError::Text(format!(
                            "--node: `{}` is not a ROS 2 node name (letters, digits, `_` and `/`, \
                             or `/**` for every node)",
                            args.node
                        )));
                    }
                    params.to_ros2_yaml(&args.node)
                }
            }
        }
        Command::Info(args) => {
            let chosen = pushdrag::formats::bag::Channels {
                topic: args.topic.as_deref(),
                camera_info: args.camera_info.as_deref(),
            };
            info::info(&args.file, &chosen, args.json)?
        }
        Command::Export(args) => export::export_command(&args)?,
        Command::Synth(args) => synth::synth_command(&args)?,
        Command::Report(args) => research::report_command(&args)?,
        Command::Whatif(args) => research::whatif_command(&args)?,
        Command::Sweep(args) => research::sweep_command(&args)?,
        Command::Label(args) => label::label_command(&args)?,
        #[cfg(feature = "live")]
        Command::Live(args) => live::live_command(&args)?,
        #[cfg(feature = "live")]
        Command::Node(args) => node::node_command(&args)?,
        #[cfg(feature = "record")]
        Command::Record(args) => record::record_command(&args)?,
    };
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(output.as_bytes())
        .and_then(|()| stdout.flush())
    {
        // A reader that stopped early (`| head`) is not an error of ours.
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        result => result.map_err(CliError::Output),
    }
}

/// Defaults, then the `--params` file, then each `--set` in order.
pub fn effective_params(args: &ParamArgs) -> Result<Params, CliError> {
    let base = match &args.params {
        Some(path) => {
            let text = pushdrag::formats::read_text(path, 1024 * 1024)?;
            Params::from_toml_str(&text).map_err(|error| FileError::new(path, error.to_string()))?
        }
        None => Params::default(),
    };
    apply_overrides(base, &args.overrides)
}

/// `base` with each `KEY=VALUE` applied in order.
pub(super) fn apply_overrides(
    mut params: Params,
    overrides: &[String],
) -> Result<Params, CliError> {
    for (assignment, (key, value)) in overrides.iter().zip(parse_overrides(overrides)?) {
        params
            .set_value(key, value)
            .map_err(|error| CliError::Override {
                assignment: assignment.clone(),
                error,
            })?;
    }
    Ok(params)
}

/// Each `--set KEY=VALUE`, parsed (its value not yet checked against its range).
pub fn parse_overrides(overrides: &[String]) -> Result<Vec<(ParamKey, ParamValue)>, CliError> {
    overrides
        .iter()
        .map(|assignment| {
            let parsed = assignment
                .split_once('=')
                .ok_or_else(|| ParamError::NotKeyValue(assignment.clone()))
                .and_then(|(name, text)| {
                    let key: ParamKey = name.trim().parse()?;
                    Ok((key, key.spec().value_from_text(text)?))
                });
            parsed.map_err(|error| CliError::Override {
                assignment: assignment.clone(),
                error,
            })
        })
        .collect()
}

/// A session's parameters with the command line's: a `--params` file replaces them, `--set`
/// applies on top of either.
pub(crate) fn session_params(
    session: &pushdrag::formats::session::Session,
    args: &ParamArgs,
) -> Result<Params, CliError> {
    if args.params.is_some() {
        effective_params(args)
    } else {
        apply_overrides(session.params.clone(), &args.overrides)
    }
}

/// The plan's report (JSON and text) of a planned target.
fn report<'a>(planned: &'a PlannedTarget, params: &'a Params) -> plan_output::TargetReport<'a> {
    plan_output::TargetReport {
        roi: &planned.roi,
        counts: &planned.counts,
        params,
        plan: &planned.plan,
        contacts: planned.contacts.as_ref(),
    }
}
