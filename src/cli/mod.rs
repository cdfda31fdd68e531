//! The command line: argument definitions and the commands `plan` and `params`.
//!
//! Every failure becomes one [`CliError`] line; `main` prints it after `error:` and exits 2.

mod info;
mod plan_output;
#[cfg(feature = "record")]
mod record;
mod synth;

use crate::formats::mcap_bag::read_bag;
use crate::formats::occupancy::read_occupancy;
use crate::formats::{CLOUD_FILE_LIMIT, FileError, Format, read_bytes, read_cloud_bytes};
use crate::model::{BlockCounts, Cloud, ParamError, Params, TargetBox};
use crate::planner;
use crate::roi::{Roi, count_points_for_targets};
use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};

/// pushdrag: plan and inspect push-and-drag obstacle separation for strawberry picking.
#[derive(Debug, Parser)]
#[command(name = "pushdrag", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan the three stages for a target from its block occupancy or from a point cloud.
    Plan(PlanArgs),
    /// Describe a point cloud file (PCD, PLY, or an MCAP bag's topics and frames).
    Info(InfoArgs),
    /// Write a Rerun recording (.rrd) of the analysis: cloud, 36 blocks, plan, gripper, decision.
    #[cfg(feature = "record")]
    Record(record::RecordArgs),
    /// Print the effective parameters as TOML (defaults, then --params, then --set).
    Params(ParamArgs),
    /// Generate a synthetic session: a strawberry scene seen by a virtual D435.
    Synth(synth::SynthArgs),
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
    /// A session folder (or its session.toml): its cloud, extrinsics, filter and targets.
    #[arg(value_name = "SESSION")]
    pub session: Option<PathBuf>,
    /// An occupancy JSON file: the target box and the occupied blocks per layer.
    #[arg(long, value_name = "FILE.json")]
    pub occupancy: Option<PathBuf>,
    /// A point cloud (PCD, PLY or MCAP), taken to be in the RoI frame already.
    #[arg(long, value_name = "FILE", requires = "targets")]
    pub cloud: Option<PathBuf>,
    /// With --cloud, a target box CX,CY,CZ,SX,SY,SZ in metres; with SESSION, a target id to
    /// keep (repeatable).
    #[arg(long = "target", value_name = "BOX | ID")]
    pub targets: Vec<String>,
    /// The frame of an MCAP bag to plan on (0 is the first).
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// The PointCloud2 topic of an MCAP bag (default: its only one).
    #[arg(long)]
    pub topic: Option<String>,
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
    /// Print JSON (DESIGN.md section 11) instead of a readable summary.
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
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    let output = match cli.command {
        Command::Plan(args) => plan_command(&args)?,
        Command::Params(args) => effective_params(&args)?.to_toml_string(),
        Command::Info(args) => info::info(&args.file, args.topic.as_deref(), args.json)?,
        Command::Synth(args) => synth::synth_command(&args)?,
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
            let text = crate::formats::read_text(path, 1024 * 1024)?;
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
    if args.cloud.is_some() && args.targets.is_empty() {
        return Err(CliError::Target {
            text: String::new(),
            message: "--cloud needs at least one --target CX,CY,CZ,SX,SY,SZ".to_owned(),
        });
    }
    let planned = match (&args.cloud, &args.occupancy) {
        (Some(cloud_path), _) => {
            let targets = args
                .targets
                .iter()
                .map(|text| parse_target(text))
                .collect::<Result<Vec<_>, _>>()?;
            let cloud = read_cloud(cloud_path, args.frame, args.topic.as_deref())?;
            plan_targets(&targets, Some(&cloud), None, &params)
        }
        (None, Some(occupancy)) => {
            let input = read_occupancy(occupancy)?;
            let counts = BlockCounts::from_occupied(&input.occupied, params.min_points);
            plan_targets(&[input.target], None, Some(vec![counts]), &params)
        }
        // clap requires one of the two.
        (None, None) => Vec::new(),
    };
    if let [only] = &planned[..] {
        let report = only.report(&params);
        return Ok(if args.json {
            report.to_json()
        } else {
            report.to_text()
        });
    }
    if args.json {
        let targets: Vec<serde_json::Value> = planned
            .iter()
            .enumerate()
            .map(|(index, entry)| {
                entry
                    .report(&params)
                    .to_json_value_with_id(&(index + 1).to_string())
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
                entry.report(&params).to_text()
            )
        })
        .collect::<Vec<_>>()
        .join("\n"))
}

/// Plans a session: its cloud (frame and topic for a bag), in the RoI frame through its
/// extrinsics, filtered by its HSI filter, then its targets (or those named by --target).
fn plan_session(args: &PlanArgs, session_path: &Path) -> Result<String, CliError> {
    let session = crate::formats::session::Session::load(session_path)?;
    let session_file = session.file();
    let params = session_params(&session, &args.params)?;
    let analysis = analyse_session(&session, &params)?.targets;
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
            .map(|(id, planned)| planned.report(&params).to_json_value_with_id(id))
            .collect();
        let mut text = serde_json::to_string_pretty(
            &serde_json::json!({ "session": session.name, "targets": targets }),
        )
        .unwrap_or_default();
        text.push('\n');
        return Ok(text);
    }
    let mut text = format!("session {}: {}\n", session.name, session.description);
    for (id, planned) in kept {
        text.push_str(&format!(
            "\n== target {id}\n{}",
            planned.report(&params).to_text()
        ));
    }
    Ok(text)
}

/// A session's cloud in the RoI frame, what its HSI filter kept, and every target planned
/// on the kept points.
pub(crate) struct SessionAnalysis {
    // Read by `record` only.
    #[cfg_attr(not(feature = "record"), allow(dead_code))]
    pub cloud_in_roi: Cloud,
    #[cfg_attr(not(feature = "record"), allow(dead_code))]
    pub filter: crate::perception::hsi::FilterResult,
    pub targets: Vec<(String, PlannedTarget)>,
}

/// Reads a session's cloud, brings it into the RoI frame, filters it, checks its targets lie
/// within it, and plans them.
pub(crate) fn analyse_session(
    session: &crate::formats::session::Session,
    params: &Params,
) -> Result<SessionAnalysis, CliError> {
    let cloud_in_sensor = read_cloud(
        &session.cloud.path,
        session.cloud.frame,
        session.cloud.topic.as_deref(),
    )?;
    let cloud_in_roi = match &session.roi_from_camera {
        Some(roi_from_camera) => {
            crate::perception::extrinsics::transform_cloud(roi_from_camera, &cloud_in_sensor)
        }
        None => cloud_in_sensor,
    };
    let filter = session.hsi_filter.apply(&cloud_in_roi);
    let kept_cloud = Cloud {
        positions: cloud_in_roi
            .positions
            .iter()
            .zip(&filter.kept)
            .filter(|(_, keep)| **keep)
            .map(|(p, _)| *p)
            .collect(),
        ..Cloud::default()
    };
    if let Some((low, high)) = cloud_in_roi.bounds() {
        for target in &session.targets {
            let c = target.target.center;
            let inside = (0..3).all(|a| c[a] >= f64::from(low[a]) && c[a] <= f64::from(high[a]));
            if !inside {
                return Err(FileError::new(
                    &session.file(),
                    format!(
                        "target {}: centre ({:.3}, {:.3}, {:.3}) is outside the cloud's bounds \
                         ({:.3}..{:.3}, {:.3}..{:.3}, {:.3}..{:.3})",
                        target.id, c.x, c.y, c.z, low[0], high[0], low[1], high[1], low[2], high[2]
                    ),
                )
                .into());
            }
        }
    }
    // The session's targets (external detections) come first; without any, the built-in
    // detector finds the ripe berries of the filtered cloud.
    let targets: Vec<(String, TargetBox)> = if session.targets.is_empty() {
        let filtered = Cloud {
            positions: kept_cloud.positions.clone(),
            colours: cloud_in_roi.colours.as_ref().map(|colours| {
                colours
                    .iter()
                    .zip(&filter.kept)
                    .filter(|(_, keep)| **keep)
                    .map(|(c, _)| *c)
                    .collect()
            }),
            ..Cloud::default()
        };
        crate::perception::detect::detect_ripe(
            &filtered,
            &crate::perception::detect::DetectParams::default(),
        )
        .into_iter()
        .map(|berry| (berry.id, berry.target))
        .collect()
    } else {
        session
            .targets
            .iter()
            .map(|t| (t.id.clone(), t.target))
            .collect()
    };
    let boxes: Vec<TargetBox> = targets.iter().map(|(_, t)| *t).collect();
    let planned = plan_targets(&boxes, Some(&kept_cloud), None, params);
    Ok(SessionAnalysis {
        cloud_in_roi,
        filter,
        targets: targets.into_iter().map(|(id, _)| id).zip(planned).collect(),
    })
}

/// A session's parameters with the command line's: a `--params` file replaces them, `--set`
/// applies on top of either.
pub(crate) fn session_params(
    session: &crate::formats::session::Session,
    args: &ParamArgs,
) -> Result<Params, CliError> {
    if args.params.is_some() {
        effective_params(args)
    } else {
        apply_overrides(session.params.clone(), &args.overrides)
    }
}

/// A target's RoI, block counts and plan.
pub(crate) struct PlannedTarget {
    pub roi: Roi,
    pub counts: BlockCounts,
    pub plan: planner::Plan,
}

impl PlannedTarget {
    fn report<'a>(&'a self, params: &'a Params) -> plan_output::TargetReport<'a> {
        plan_output::TargetReport {
            roi: &self.roi,
            counts: &self.counts,
            params,
            plan: &self.plan,
        }
    }
}

/// Plans each target: with `given` counts (an occupancy input), else counting all targets'
/// blocks in `cloud` in one pass (no cloud: every block empty).
pub(crate) fn plan_targets(
    targets: &[TargetBox],
    cloud: Option<&Cloud>,
    given: Option<Vec<BlockCounts>>,
    params: &Params,
) -> Vec<PlannedTarget> {
    let rois: Vec<Roi> = targets.iter().map(|&t| Roi::new(t, params)).collect();
    let counts = match (given, cloud) {
        (Some(counts), _) => counts,
        (None, Some(cloud)) => count_points_for_targets(&rois, &cloud.positions),
        (None, None) => vec![BlockCounts::default(); rois.len()],
    };
    rois.into_iter()
        .zip(counts)
        .map(|(roi, counts)| {
            let plan = planner::plan(&roi, &counts, params);
            PlannedTarget { roi, counts, plan }
        })
        .collect()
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

/// Reads a PCD or PLY cloud, or frame `frame` of an MCAP bag's point cloud topic.
pub fn read_cloud(
    path: &std::path::Path,
    frame: usize,
    topic: Option<&str>,
) -> Result<Cloud, FileError> {
    let bytes = read_bytes(path, CLOUD_FILE_LIMIT)?;
    if Format::detect(path, &bytes) == Some(Format::Mcap) {
        let bag = read_bag(&bytes, topic).map_err(|error| error.in_file(path))?;
        let frames = bag.frames.len();
        return bag
            .frames
            .into_iter()
            .nth(frame)
            .map(|f| f.cloud)
            .ok_or_else(|| {
                FileError::new(
                    path,
                    format!(
                        "topic {}: no frame {frame} (the bag has {frames})",
                        bag.cloud_topic
                    ),
                )
            });
    }
    Ok(read_cloud_bytes(path, &bytes)?.cloud)
}
