//! The input options `plan` and `record` share, one flattened [`InputArgs`], turned once into
//! typed [`InputSettings`]: which input (its kind detected once), the targets asked for (boxes
//! for a cloud or bag, ids for a session) and how a bag is opened.

use super::CliError;
use clap::Args;
use pushdrag::input::{InputKind, OpenOptions};
use pushdrag::model::TargetBox;
use std::path::PathBuf;

/// What a plan or recording is made of: a session, an occupancy file, or a cloud or bag.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["session", "occupancy", "cloud"])))]
pub struct InputArgs {
    /// A session folder (or its session.toml): its cloud or bag, extrinsics, filter, targets
    /// and outcomes. `plan` also takes a recording of one (`record SESSION`, a bug report):
    /// planned as that session at its saved parameters, on the frame it carries.
    #[arg(value_name = "SESSION")]
    pub session: Option<PathBuf>,
    /// An occupancy JSON file: the target box and the occupied blocks per layer (no cloud).
    #[arg(long, value_name = "FILE.json")]
    pub occupancy: Option<PathBuf>,
    /// A point cloud (PCD, PLY: taken to be in the RoI frame already) or a robot's bag (a
    /// ROS 2 folder, .mcap, .db3 or ROS 1 .bag: placed through its TF). `record` records
    /// every frame of a bag, with its detections as targets when no --target is given.
    #[arg(long, value_name = "FILE | BAG")]
    pub cloud: Option<PathBuf>,
    /// With --cloud, a target box CX,CY,CZ,SX,SY,SZ in metres; with SESSION, a target id to
    /// keep (repeatable).
    #[arg(long = "target", value_name = "BOX | ID")]
    pub targets: Vec<String>,
    /// The PointCloud2 or depth image topic of a bag (default: its only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// The TF frame a bag's RoI frame is fixed to, read as REP 103 (x forward, y left, z up;
    /// default base_link).
    #[arg(long, value_name = "FRAME")]
    pub roi_frame: Option<String>,
    /// The camera_info topic a bag's depth images are deprojected with (default: the one of
    /// their own namespace and frame; nothing else is used unless named here). The plan's
    /// notes say it was forced.
    #[arg(long, value_name = "TOPIC", requires = "cloud")]
    pub camera_info: Option<String>,
    /// How far a bag's detections may be stamped from their frame, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 50)]
    pub detection_tolerance_ms: u64,
}

/// Which input a command was given.
#[derive(Clone, Debug)]
pub enum InputChoice {
    /// A session folder or file, or a recording (`kind` says which; anything else is left
    /// to the session reader to refuse).
    Session {
        path: PathBuf,
        kind: InputKind,
    },
    Occupancy(PathBuf),
    /// A cloud file or a bag (`kind`: [`InputKind::Bag`], else [`InputKind::CloudFile`]).
    Cloud {
        path: PathBuf,
        kind: InputKind,
    },
}

/// The input options, typed: read once, used by every input path of a command.
#[derive(Clone, Debug)]
pub struct InputSettings {
    pub input: InputChoice,
    /// `--target` boxes for a cloud, bag or occupancy file, numbered from 1.
    pub boxes: Vec<(String, TargetBox)>,
    /// `--target` ids for a session (empty: every target).
    pub keep: Vec<String>,
    /// How a bag is opened.
    pub options: OpenOptions,
}

impl InputArgs {
    /// The settings: the input detected, the targets parsed. A bag that cannot be read says
    /// why here.
    pub fn settings(&self) -> Result<InputSettings, CliError> {
        let input = match (&self.session, &self.occupancy, &self.cloud) {
            (Some(path), _, _) => InputChoice::Session {
                path: path.clone(),
                kind: InputKind::detect(path).unwrap_or(InputKind::CloudFile),
            },
            (None, Some(path), _) => InputChoice::Occupancy(path.clone()),
            (None, None, Some(path)) => InputChoice::Cloud {
                path: path.clone(),
                // A recording or a folder is read (and refused) as a cloud file.
                kind: match InputKind::detect_cloud(path)? {
                    bag @ InputKind::Bag(_) => bag,
                    _ => InputKind::CloudFile,
                },
            },
            (None, None, None) => {
                return Err(CliError::Text(
                    "give a SESSION, --occupancy FILE.json or --cloud FILE".to_owned(),
                ));
            }
        };
        let (boxes, keep) = match input {
            InputChoice::Session { .. } => (Vec::new(), self.targets.clone()),
            _ => (numbered_boxes(&self.targets)?, Vec::new()),
        };
        Ok(InputSettings {
            input,
            boxes,
            keep,
            options: OpenOptions {
                topic: self.topic.clone(),
                roi_frame: self.roi_frame.clone(),
                camera_info: self.camera_info.clone(),
                detection_tolerance: Some(std::time::Duration::from_millis(
                    self.detection_tolerance_ms,
                )),
            },
        })
    }
}

/// `--target` boxes parsed, numbered from 1.
fn numbered_boxes(texts: &[String]) -> Result<Vec<(String, TargetBox)>, CliError> {
    texts
        .iter()
        .enumerate()
        .map(|(index, text)| parse_target(text).map(|target| ((index + 1).to_string(), target)))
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
