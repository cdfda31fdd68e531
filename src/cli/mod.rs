//! The command line: argument definitions, dispatch, and the commands `plan` and `params`;
//! the others (`info`, `record`, `synth`, `label`, `report`, `whatif`, `sweep`, ...) each
//! have a module of their own.
//!
//! Every failure becomes one [`CliError`] line; `main` prints it after `error:` and exits 2.

mod export;
mod info;
mod label;
#[cfg(feature = "live")]
mod live;
mod plan_bag;
mod plan_output;
#[cfg(feature = "record")]
mod record;
pub mod research;
mod robustness;
mod synth;

use clap::{Args, Parser, Subcommand};
use pushdrag::formats::FileError;
use pushdrag::formats::occupancy::read_occupancy;
use pushdrag::model::{BlockCounts, ParamError, Params, TargetBox};
use pushdrag::perception::pipeline::{PlannedTarget, add_contacts, plan_targets};
use std::io::Write;
use std::path::{Path, PathBuf};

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
    /// labels kept in `NAME.session/` beside it); default: the bundled `sessions/` folder.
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
}

/// The app's first actions from `view --set K=V... [--ab]`; a bad assignment is an error.
#[cfg(feature = "viewer")]
pub fn view_start_actions(args: &ViewArgs) -> Result<Vec<pushdrag::app::Action>, String> {
    let mut actions = Vec::new();
    for assignment in &args.overrides {
        let (name, text) = assignment
            .split_once('=')
            .ok_or_else(|| format!("--set {assignment}: needs KEY=VALUE"))?;
        let key: pushdrag::model::ParamKey = name
            .trim()
            .parse()
            .map_err(|e| format!("--set {assignment}: {e}"))?;
        let value = key
            .spec()
            .value_from_text(text)
            .map_err(|e| format!("--set {assignment}: {e}"))?;
        actions.push(pushdrag::app::Action::SetParam(key, value));
    }
    if args.season {
        actions.push(pushdrag::app::Action::LoadSeason);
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

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["session", "occupancy", "cloud"])))]
pub struct PlanArgs {
    /// A session folder (or its session.toml): its cloud, extrinsics, filter and targets; or
    /// a recording of one (`record SESSION`, a bug report): planned as that session at its
    /// saved parameters, on the frame it carries.
    #[arg(value_name = "SESSION | OUT.rrd")]
    pub session: Option<PathBuf>,
    /// An occupancy JSON file: the target box and the occupied blocks per layer.
    #[arg(long, value_name = "FILE.json")]
    pub occupancy: Option<PathBuf>,
    /// A point cloud (PCD, PLY: taken to be in the RoI frame already) or a robot's bag (a
    /// ROS 2 folder, .mcap, .db3 or ROS 1 .bag: placed through its TF).
    #[arg(long, value_name = "FILE | BAG")]
    pub cloud: Option<PathBuf>,
    /// With --cloud, a target box CX,CY,CZ,SX,SY,SZ in metres; with SESSION, a target id to
    /// keep (repeatable).
    #[arg(long = "target", value_name = "BOX | ID")]
    pub targets: Vec<String>,
    /// The frame of a bag to plan on (0 is the first, in stamp order).
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// The PointCloud2 or depth image topic of a bag (default: its only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// The TF frame a bag's RoI frame is fixed to, read as REP 103 (x forward, y left, z up).
    #[arg(long, value_name = "FRAME", default_value = None)]
    pub roi_frame: Option<String>,
    /// The camera_info topic a bag's depth images are deprojected with (default: the one of
    /// their own namespace and frame; nothing else is used unless named here). The plan's
    /// notes say it was forced.
    #[arg(long, value_name = "TOPIC", requires = "cloud")]
    pub camera_info: Option<String>,
    /// How far a bag's detections may be stamped from their frame, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 50)]
    pub detection_tolerance_ms: u64,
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
        Command::Plan(args) => plan_command(&args)?,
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
fn apply_overrides(mut params: Params, overrides: &[String]) -> Result<Params, CliError> {
    for assignment in overrides {
        params
            .apply_override(assignment)
            .map_err(|error| CliError::Override {
                assignment: assignment.clone(),
                error,
            })?;
    }
    Ok(params)
}

fn plan_command(args: &PlanArgs) -> Result<String, CliError> {
    if let Some(session) = &args.session {
        return plan_session(args, session);
    }
    let params = effective_params(&args.params)?;
    if let Some(cloud_path) = &args.cloud
        && pushdrag::formats::bag::container::bag_parts(cloud_path)?.is_some()
    {
        return plan_bag::plan_bag(args, cloud_path, &params);
    }
    if args.frame_out.is_some() {
        return Err(CliError::Text(
            "--frame-out needs a robot's bag with TF given with --cloud".to_owned(),
        ));
    }
    if args.cloud.is_some() && args.targets.is_empty() {
        return Err(CliError::Target {
            text: String::new(),
            message: "--cloud needs at least one --target CX,CY,CZ,SX,SY,SZ".to_owned(),
        });
    }
    let mut points_in_roi: Vec<[f32; 3]> = Vec::new();
    let planned = match (&args.cloud, &args.occupancy) {
        (Some(cloud_path), _) => {
            let targets = args
                .targets
                .iter()
                .map(|text| parse_target(text))
                .collect::<Result<Vec<_>, _>>()?;
            let cloud = pushdrag::input::read_cloud(cloud_path, args.frame, args.topic.as_deref())?;
            pushdrag::input::check_finite_points(cloud_path, "", &cloud)?;
            let mut planned = plan_targets(&targets, Some(&cloud.positions), None, &params);
            add_contacts(&mut planned, &cloud.positions, None, &params);
            points_in_roi = cloud.positions;
            planned
        }
        (None, Some(occupancy)) => {
            if args.robustness.is_some() {
                return Err(CliError::Text(
                    "--robustness needs a cloud: an occupancy file has its blocks only".to_owned(),
                ));
            }
            let input = read_occupancy(occupancy)?;
            let counts = BlockCounts::from_occupied(&input.occupied, params.min_points);
            plan_targets(&[input.target], None, Some(vec![counts]), &params)
        }
        // clap requires one of the two.
        (None, None) => Vec::new(),
    };
    if let [only] = &planned[..] {
        // `--robustness` needs `--json`.
        if args.robustness.is_some() {
            let mut value = report(only, &params).to_json_value_with_id("1");
            robustness::add_to(&mut value, args, &points_in_roi, only, &params);
            let mut text = serde_json::to_string_pretty(&value).unwrap_or_default();
            text.push('\n');
            return Ok(text);
        }
        let only = report(only, &params);
        return Ok(if args.json {
            only.to_json()
        } else {
            only.to_text()
        });
    }
    if args.json {
        let targets: Vec<serde_json::Value> = planned
            .iter()
            .enumerate()
            .map(|(index, entry)| {
                let mut value =
                    report(entry, &params).to_json_value_with_id(&(index + 1).to_string());
                robustness::add_to(&mut value, args, &points_in_roi, entry, &params);
                value
            })
            .collect();
        let mut text = serde_json::to_string_pretty(&serde_json::json!({ "targets": targets }))
            .unwrap_or_default();
        text.push('\n');
        return Ok(text);
    }
    Ok(planned
        .iter()
        .enumerate()
        .map(|(index, entry)| {
            format!(
                "== target {}\n{}",
                index + 1,
                report(entry, &params).to_text()
            )
        })
        .collect::<Vec<_>>()
        .join("\n"))
}

/// Plans a session: its cloud (frame and topic for a bag), in the RoI frame through its
/// extrinsics, filtered by its HSI filter, then its targets (or those named by --target).
fn plan_session(args: &PlanArgs, session_path: &Path) -> Result<String, CliError> {
    // A recording reopens as the session it was made from, its one frame already placed.
    let recorded = if pushdrag::input::recording::is_recording(session_path) {
        Some(pushdrag::input::recording::open_recorded_session(
            session_path,
        )?)
    } else {
        None
    };
    let session = match recorded.as_ref().and_then(|input| input.session.clone()) {
        Some(session) => session,
        None => pushdrag::formats::session::Session::load(session_path)?,
    };
    let session_file = match &recorded {
        Some(_) => session_path.to_owned(),
        None => session.file(),
    };
    let params = session_params(&session, &args.params)?;
    // The session's cloud or bag, opened once: for its plan and its notes.
    let opened = match (&recorded, &session.cloud) {
        (None, Some(_)) => Some(pushdrag::input::session_input(session.clone())?),
        _ => None,
    };
    let input = recorded.as_ref().or(opened.as_ref());
    let analyse = |params: &Params| match input {
        Some(input) => input.analyse(input.default_frame, &session.hsi_filter, params),
        None => pushdrag::input::analyse_session(&session, params),
    };
    let notes = match opened.as_ref() {
        Some(input) => pushdrag::input::attempts::session_plan_notes(input)?,
        None => Vec::new(),
    };
    // With --robustness, the analysis itself: its kept points are what the samples count.
    let (analysis, kept_points) = match args.robustness {
        Some(_) if session.cloud.is_none() => {
            return Err(FileError::new(
                &session_file,
                "--robustness needs a cloud: the session's targets carry their blocks only",
            )
            .into());
        }
        Some(_) => {
            let analysis = analyse(&params)?;
            pushdrag::input::check_filter_kept(&session_file, &analysis)?;
            let kept = analysis.kept_positions().to_vec();
            (analysis.targets, kept)
        }
        None if session.cloud.is_some() => {
            let analysis = analyse(&params)?;
            pushdrag::input::check_filter_kept(&session_file, &analysis)?;
            (analysis.targets, Vec::new())
        }
        None => (occupancy_targets(&session, &params), Vec::new()),
    };
    let kept: Vec<&(String, PlannedTarget)> = analysis
        .iter()
        .filter(|(id, _)| args.targets.is_empty() || args.targets.contains(id))
        .collect();
    if let Some(missing) = args
        .targets
        .iter()
        .find(|wanted| !analysis.iter().any(|(id, _)| id == *wanted))
    {
        return Err(FileError::new(&session_file, format!("no target `{missing}`")).into());
    }
    if args.json {
        let targets: Vec<serde_json::Value> = kept
            .iter()
            .map(|(id, planned)| {
                let mut value = report(planned, &params).to_json_value_with_id(id);
                robustness::add_to(&mut value, args, &kept_points, planned, &params);
                value
            })
            .collect();
        let mut text = serde_json::to_string_pretty(
            &serde_json::json!({ "session": session.name, "notes": notes, "targets": targets }),
        )
        .unwrap_or_default();
        text.push('\n');
        return Ok(text);
    }
    let mut text = format!("session {}: {}\n", session.name, session.description);
    for note in &notes {
        text.push_str(&format!("note: {note}\n"));
    }
    for (id, planned) in kept {
        text.push_str(&format!(
            "\n== target {id}\n{}",
            report(planned, &params).to_text()
        ));
    }
    Ok(text)
}

use pushdrag::input::occupancy_targets;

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

/// Parses `CX,CY,CZ,SX,SY,SZ`.
fn parse_target(text: &str) -> Result<TargetBox, CliError> {
    let fail = |message: String| CliError::Target {
        text: text.to_owned(),
        message,
    };
    let numbers: Vec<f64> = text
        .split(',')
        .map(|part| part.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| fail("needs six numbers CX,CY,CZ,SX,SY,SZ in metres".to_owned()))?;
    let [cx, cy, cz, sx, sy, sz] = numbers[..] else {
        return Err(fail(format!(
            "needs six numbers CX,CY,CZ,SX,SY,SZ in metres, not {}",
            numbers.len()
        )));
    };
    TargetBox::new([cx, cy, cz], [sx, sy, sz]).map_err(|error| fail(error.to_string()))
}
