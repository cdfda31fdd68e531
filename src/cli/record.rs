//! `pushdrag record`: a complete Rerun recording of an analysis, written to an `.rrd` file.

use super::{CliError, ParamArgs, effective_params, parse_target, session_params};
use clap::Args;
use pushdrag::formats::occupancy::read_occupancy;
use pushdrag::formats::session::{Session, SessionTarget};
use pushdrag::formats::{FileError, FileErrorKind};
use pushdrag::input::CloudContents;
use pushdrag::input::{CameraPose, OpenOptions, occupancy_targets, open_input_with, session_input};
use pushdrag::model::{BlockCounts, Cloud, Params, TargetBox};
use pushdrag::perception::executed::largest_deviation;
use pushdrag::perception::hsi::{FilterResult, HsiFilter};
use pushdrag::perception::pipeline::{add_contacts, plan_targets};
use pushdrag::perception::robustness::{ErrorModel, Robustness, robustness};
use pushdrag::record::{
    BagLayout, FrameRecord, FrameTime, RecordContext, TargetRecord, log_executed_path, log_frame,
    outcome_markdown, send_bag_blueprint, send_blueprint, send_layout,
};
use std::path::PathBuf;

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["session", "occupancy", "cloud"])))]
pub struct RecordArgs {
    /// A session folder (or its session.toml): its cloud, filter, targets and outcomes. The
    /// recording also carries the session file and the frame as read, with its transform, so
    /// that `view OUT.rrd` and `plan OUT.rrd` reopen it.
    #[arg(value_name = "SESSION")]
    pub session: Option<PathBuf>,
    /// An occupancy JSON file (no cloud: blocks are occupied or not).
    #[arg(long, value_name = "FILE.json")]
    pub occupancy: Option<PathBuf>,
    /// A point cloud (PCD, PLY: taken to be in the RoI frame already) or a robot's bag (a
    /// ROS 2 folder, .mcap, .db3 or ROS 1 .bag, placed through its TF). For a bag, every
    /// frame is recorded, with its detections as targets when no --target is given, and the
    /// camera's pose.
    #[arg(long, value_name = "FILE | BAG")]
    pub cloud: Option<PathBuf>,
    /// With --cloud, a target box CX,CY,CZ,SX,SY,SZ in metres; with SESSION, a target id to
    /// keep (repeatable).
    #[arg(long = "target", value_name = "BOX | ID")]
    pub targets: Vec<String>,
    /// The PointCloud2 or depth image topic of a bag (default: its only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// The TF frame a bag's RoI frame is fixed to, read as REP 103 (default base_link).
    #[arg(long, value_name = "FRAME")]
    pub roi_frame: Option<String>,
    /// The camera_info topic a bag's depth images are deprojected with (default: the one of
    /// their own namespace and frame; nothing else is used unless named here).
    #[arg(long, value_name = "TOPIC", requires = "cloud")]
    pub camera_info: Option<String>,
    /// How far a bag's detections may be stamped from their frame, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 50)]
    pub detection_tolerance_ms: u64,
    /// The gripper's TF frame in a bag: its path on /tf is recorded beside the plan
    /// (`arm/executed`), with each target's largest deviation per stage in its document
    /// (default: a session's `gripper_frame`).
    #[arg(long, value_name = "FRAME")]
    pub gripper_frame: Option<String>,
    /// For a session: the perturbed samples each target's decision document's robustness is
    /// worked out over (the model of `plan --robustness`; 0 leaves it out).
    #[arg(long, value_name = "N", default_value_t = 200,
          value_parser = clap::value_parser!(u32).range(0..=100_000))]
    pub robustness: u32,
    /// The robustness samples' seed.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub params: ParamArgs,
    /// The recording to write.
    #[arg(short = 'o', long = "output", value_name = "OUT.rrd")]
    pub output: PathBuf,
}

/// One frame to record: its cloud and its targets' boxes with ids.
#[derive(Clone)]
struct InputFrame {
    cloud: Option<std::sync::Arc<Cloud>>,
    targets: Vec<(String, TargetBox)>,
    /// Counts given (an occupancy file, or a session's filtered cloud), else counted from
    /// the cloud.
    counts: Option<Vec<BlockCounts>>,
    /// What the session's HSI filter kept of `cloud` (sessions only).
    filter: Option<FilterResult>,
    /// The robot's camera, when the input placed it.
    camera: Option<CameraPose>,
}

fn numbered(targets: Vec<TargetBox>) -> Vec<(String, TargetBox)> {
    targets
        .into_iter()
        .enumerate()
        .map(|(index, target)| ((index + 1).to_string(), target))
        .collect()
}

/// The frames to record: listed, or a bag's, decoded one at a time as they are recorded.
enum FrameFeed {
    Listed(Vec<InputFrame>),
    Bag {
        input: Box<pushdrag::input::Input>,
        /// `--target` boxes, else each frame's detections.
        targets: Vec<(String, TargetBox)>,
    },
}

impl FrameFeed {
    fn len(&self) -> usize {
        match self {
            FrameFeed::Listed(frames) => frames.len(),
            FrameFeed::Bag { input, .. } => input.frames.len(),
        }
    }

    /// Frame `index` (a bag's decoded now) and its header stamp.
    fn frame(
        &self,
        index: usize,
    ) -> Result<(std::borrow::Cow<'_, InputFrame>, Option<u64>), FileError> {
        match self {
            FrameFeed::Listed(frames) => frames
                .get(index)
                .map(|frame| (std::borrow::Cow::Borrowed(frame), None))
                .ok_or_else(|| FileError::new(std::path::Path::new(""), "no such frame")),
            FrameFeed::Bag { input, targets } => {
                let frame = input.frame(index)?;
                Ok((
                    std::borrow::Cow::Owned(InputFrame {
                        camera: frame.camera,
                        targets: if targets.is_empty() {
                            frame.detections.clone()
                        } else {
                            targets.clone()
                        },
                        cloud: Some(frame.cloud_in_roi.clone()),
                        counts: None,
                        filter: None,
                    }),
                    frame.stamp_ns,
                ))
            }
        }
    }
}

/// The gripper's TF frame and its path: `(stamp, position in the RoI frame)` samples.
type ExecutedPath = (String, pushdrag::input::ExecutedPath);

/// The arm's executed path in the RoI frame, with `--gripper-frame` on a bag.
fn executed_path_of(
    args: &RecordArgs,
    frames: &FrameFeed,
) -> Result<Option<ExecutedPath>, CliError> {
    let Some(gripper_frame) = &args.gripper_frame else {
        return Ok(None);
    };
    let FrameFeed::Bag { input, .. } = frames else {
        return Err(CliError::Text(
            "--gripper-frame needs a bag given with --cloud or a session's bag".to_owned(),
        ));
    };
    let executed = input
        .executed_path(gripper_frame)
        .map_err(|error| FileError::new(&input.cloud_path, format!("--gripper-frame: {error}")))?;
    Ok(Some((gripper_frame.clone(), executed)))
}

/// A session's executed path: `--gripper-frame`, else the session's `gripper_frame`, on the
/// session's bag.
fn session_executed_path(
    args: &RecordArgs,
    session: &Session,
    input: &pushdrag::input::Input,
) -> Result<Option<ExecutedPath>, CliError> {
    let (gripper_frame, blame) = match (&args.gripper_frame, &session.gripper_frame) {
        (Some(frame), _) => (frame, (input.cloud_path.clone(), "--gripper-frame")),
        (None, Some(frame)) => (frame, (session.file(), "gripper_frame")),
        (None, None) => return Ok(None),
    };
    let executed = input
        .executed_path(gripper_frame)
        .map_err(|error| FileError::new(&blame.0, format!("{}: {error}", blame.1)))?;
    Ok(Some((gripper_frame.clone(), executed)))
}

fn input_frames(args: &RecordArgs, params: &Params) -> Result<FrameFeed, CliError> {
    if args.session.is_some() {
        return Ok(FrameFeed::Listed(Vec::new()));
    }
    let targets = args
        .targets
        .iter()
        .map(|text| parse_target(text))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(path) = &args.occupancy {
        let input = read_occupancy(path)?;
        let counts = BlockCounts::from_occupied(&input.occupied, params.min_points);
        return Ok(FrameFeed::Listed(vec![InputFrame {
            cloud: None,
            targets: numbered(vec![input.target]),
            counts: Some(vec![counts]),
            filter: None,
            camera: None,
        }]));
    }
    let Some(path) = &args.cloud else {
        return Ok(FrameFeed::Listed(Vec::new()));
    };
    if pushdrag::formats::bag::container::bag_parts(path)?.is_some() {
        let options = OpenOptions {
            topic: args.topic.clone(),
            roi_frame: args.roi_frame.clone(),
            camera_info: args.camera_info.clone(),
            detection_tolerance: Some(std::time::Duration::from_millis(
                args.detection_tolerance_ms,
            )),
        };
        return Ok(FrameFeed::Bag {
            input: Box::new(open_input_with(path, &options)?),
            targets: if targets.is_empty() {
                Vec::new()
            } else {
                numbered(targets)
            },
        });
    }
    let cloud = match pushdrag::input::read_cloud_file(path, args.topic.as_deref())? {
        CloudContents::Bag(bag) => bag.frame(0, None)?.cloud,
        CloudContents::Cloud(file) => file.cloud,
    };
    pushdrag::input::check_finite_points(path, "", &cloud)?;
    if targets.is_empty() {
        return Err(FileError::new(
            path,
            "a PCD or PLY cloud has no detections: give the targets with --target",
        )
        .into());
    }
    Ok(FrameFeed::Listed(vec![InputFrame {
        cloud: Some(std::sync::Arc::new(cloud)),
        targets: numbered(targets),
        counts: None,
        filter: None,
        camera: None,
    }]))
}

/// Writes the recording and returns the line to print.
pub fn record_command(args: &RecordArgs) -> Result<String, CliError> {
    let session = match &args.session {
        Some(path) => Some(Session::load(path)?),
        None => None,
    };
    let params = match &session {
        Some(session) => session_params(session, &args.params)?,
        None => effective_params(&args.params)?,
    };
    let mut frames = input_frames(args, &params)?;
    let mut listed = |frame: InputFrame| {
        if let FrameFeed::Listed(list) = &mut frames {
            list.push(frame);
        }
    };
    let mut hsi_filter = HsiFilter::default();
    let mut session_executed = None;
    let mut outcomes: Vec<(String, String)> = Vec::new();
    // What the recording needs to be reopened (a session with a cloud).
    let mut source = None;
    if let Some(session) = session.as_ref().filter(|s| s.cloud.is_none()) {
        // Kept without a cloud: the blocks as labelled, no points.
        let planned = occupancy_targets(session, &params);
        let kept: Vec<&(String, pushdrag::perception::pipeline::PlannedTarget)> = planned
            .iter()
            .filter(|(id, _)| args.targets.is_empty() || args.targets.contains(id))
            .collect();
        listed(InputFrame {
            cloud: None,
            targets: kept
                .iter()
                .map(|(id, planned)| (id.clone(), planned.roi.target))
                .collect(),
            counts: Some(kept.iter().map(|(_, planned)| planned.counts).collect()),
            filter: None,
            camera: None,
        });
        outcomes = session_outcomes(session, &kept);
    } else if let Some(session) = &session {
        let input = session_input(session.clone())?;
        let analysis = input.analyse(input.default_frame, &session.hsi_filter, &params)?;
        pushdrag::input::check_filter_kept(&session.file(), &analysis)?;
        let camera = input.frame(input.default_frame)?.camera;
        if let Some(missing) = args
            .targets
            .iter()
            .find(|wanted| !analysis.targets.iter().any(|(id, _)| id == *wanted))
        {
            return Err(FileError::new(&session.file(), format!("no target `{missing}`")).into());
        }
        // The analysed targets: the session's, or the detector's when it lists none.
        let chosen: Vec<&(String, pushdrag::perception::pipeline::PlannedTarget)> = analysis
            .targets
            .iter()
            .filter(|(id, _)| args.targets.is_empty() || args.targets.contains(id))
            .collect();
        outcomes = session_outcomes(session, &chosen);
        listed(InputFrame {
            targets: chosen
                .iter()
                .map(|(id, planned)| (id.clone(), planned.roi.target))
                .collect(),
            // The counts are those of the points the filter kept, as `plan SESSION` has them.
            counts: Some(chosen.iter().map(|(_, planned)| planned.counts).collect()),
            cloud: Some(analysis.cloud_in_roi),
            filter: Some(analysis.filter),
            camera,
        });
        hsi_filter = session.hsi_filter.clone();
        session_executed = session_executed_path(args, session, &input)?;
        source = pushdrag::input::source::recorded_source(
            &input,
            input.default_frame,
            &params,
            &hsi_filter,
            &rerun::build_info().version.to_string(),
        )?;
    }
    let title = match &session {
        Some(session) => session.name.clone(),
        None => args
            .occupancy
            .as_ref()
            .or(args.cloud.as_ref())
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
    };
    let executed = match session_executed {
        Some(executed) => Some(executed),
        None if session.is_none() => executed_path_of(args, &frames)?,
        None => match (&session, &args.gripper_frame) {
            // A session kept without a cloud has no bag to follow the gripper in.
            (Some(session), Some(_)) if session.cloud.is_none() => {
                return Err(FileError::new(
                    &session.file(),
                    "--gripper-frame: the session has no bag (its targets carry their blocks only)",
                )
                .into());
            }
            _ => None,
        },
    };
    let output = &args.output;
    let temporary = pushdrag::formats::atomic::temporary_beside(output);
    let failed = |error: String| FileError::new(output, error);
    let rec = rerun::RecordingStreamBuilder::new("pushdrag")
        .save(&temporary)
        .map_err(|e| failed(format!("cannot write: {e}")))?;
    let first_target = match &frames {
        FrameFeed::Listed(list) => list.iter().find_map(|f| {
            f.targets
                .first()
                .map(|(id, target)| (id.clone(), target.center))
        }),
        // A bag's first frame, decoded here and kept in its cache for the loop below.
        FrameFeed::Bag { .. } => frames.frame(0).ok().and_then(|(frame, _)| {
            frame
                .targets
                .first()
                .map(|(id, target)| (id.clone(), target.center))
        }),
    };
    let context = RecordContext {
        title: &title,
        params: &params,
        outcomes: &outcomes,
    };
    let multi_frame = frames.len() > 1;
    // A bag's blind frames (no finite point: a covered lens), stepped over and said after.
    let mut skipped_frames: Vec<FileError> = Vec::new();
    let result = (|| -> Result<(), FileError> {
        let recording_failed = |error: pushdrag::record::RecordError| failed(error.to_string());
        if let Some((_, path)) = &executed {
            log_executed_path(&rec, path).map_err(recording_failed)?;
        }
        if let Some(source) = &source {
            pushdrag::record::log_source(&rec, source).map_err(recording_failed)?;
        }
        let first = first_target.as_ref().map(|(id, c)| (id.as_str(), *c));
        match &frames {
            FrameFeed::Bag { input, .. } if multi_frame => {
                let camera = input.frame(0)?.camera.is_some();
                send_bag_blueprint(
                    &rec,
                    first,
                    BagLayout {
                        camera,
                        depth: camera,
                        series: true,
                    },
                )
            }
            // One frame: the camera's views beside the 3D one when the robot's camera has a
            // pinhole (a session of a robot's bag).
            _ => {
                let camera = match &frames {
                    FrameFeed::Listed(list) => list.first().and_then(|f| f.camera),
                    FrameFeed::Bag { input, .. } => input.frame(0)?.camera,
                }
                .is_some_and(|camera| camera.intrinsics.is_some());
                if camera {
                    let layout = BagLayout {
                        camera,
                        depth: camera,
                        series: false,
                    };
                    send_layout(&rec, first, Some(layout), true)
                } else {
                    send_blueprint(&rec, first)
                }
            }
        }
        .map_err(recording_failed)?;
        for index in 0..frames.len() {
            let (frame, stamp_ns) = match frames.frame(index) {
                Ok(found) => found,
                Err(error) if multi_frame && error.kind == FileErrorKind::NothingToPlanOn => {
                    skipped_frames.push(error);
                    continue;
                }
                Err(error) => return Err(error),
            };
            let boxes: Vec<TargetBox> = frame.targets.iter().map(|(_, t)| *t).collect();
            let mut planned = plan_targets(
                &boxes,
                frame.cloud.as_ref().map(|c| c.positions.as_slice()),
                frame.counts.clone(),
                &params,
            );
            if let Some(cloud) = &frame.cloud {
                let kept = frame.filter.as_ref().map(|f| f.kept.as_slice());
                add_contacts(&mut planned, &cloud.positions, kept, &params);
            }
            // A session's frame: each decision over perturbed boxes, on the points it counts.
            let robustness: Vec<Option<Robustness>> = match (&frame.cloud, &frame.filter) {
                (Some(cloud), Some(filter)) if args.robustness > 0 && !multi_frame => {
                    let kept_points: Vec<[f32; 3]> = cloud
                        .positions
                        .iter()
                        .zip(&filter.kept)
                        .filter(|(_, kept)| **kept)
                        .map(|(point, _)| *point)
                        .collect();
                    planned
                        .iter()
                        .map(|planned| {
                            Some(robustness(
                                &kept_points,
                                &planned.roi.target,
                                &planned.counts,
                                &params,
                                &ErrorModel::default(),
                                args.robustness as usize,
                                args.seed,
                            ))
                        })
                        .collect()
                }
                _ => vec![None; planned.len()],
            };
            let targets: Vec<TargetRecord<'_>> = frame
                .targets
                .iter()
                .zip(&planned)
                .zip(&robustness)
                .map(|(((id, _), planned), robustness)| TargetRecord {
                    id,
                    roi: &planned.roi,
                    counts: &planned.counts,
                    plan: &planned.plan,
                    contacts: planned.contacts.as_ref(),
                    executed: executed.as_ref().map(|(gripper_frame, path)| {
                        let points: Vec<_> = path.iter().map(|(_, point)| *point).collect();
                        (
                            gripper_frame.as_str(),
                            largest_deviation(&planned.roi, &planned.plan, &points),
                        )
                    }),
                    robustness: robustness.as_ref(),
                })
                .collect();
            log_frame(
                &rec,
                &context,
                &FrameRecord {
                    frame: multi_frame.then_some(FrameTime {
                        index: index as i64,
                        stamp_ns,
                    }),
                    cloud: frame.cloud.as_deref(),
                    targets: &targets,
                    filter: frame.filter.as_ref().map(|result| (&hsi_filter, result)),
                    camera: frame.camera.as_ref(),
                },
            )
            .map_err(recording_failed)?;
        }
        if let Some(first) = skipped_frames.first()
            && skipped_frames.len() == frames.len()
        {
            return Err(FileError::new(
                &first.path,
                format!(
                    "none of its {} frames holds a finite point to plan on (the first: {})",
                    frames.len(),
                    first.message
                ),
            ));
        }
        Ok(())
    })();
    let flushed = rec.flush_blocking();
    drop(rec);
    if let Err(error) = result {
        std::fs::remove_file(&temporary).ok();
        return Err(error.into());
    }
    if let Err(error) = flushed {
        std::fs::remove_file(&temporary).ok();
        return Err(failed(format!("cannot finish the recording: {error}")).into());
    }
    pushdrag::formats::atomic::commit(&temporary, output)?;
    let size = std::fs::metadata(output).map(|m| m.len()).unwrap_or(0);
    // How the bag was read, where the command line overrode it (a forced camera_info).
    let bag_notes: String = match &frames {
        FrameFeed::Bag { input, .. } => match input.frames.as_ref() {
            pushdrag::input::FrameSource::Bag(bag) => bag
                .bag()
                .notes
                .iter()
                .map(|note| format!("note: {note}\n"))
                .collect(),
            pushdrag::input::FrameSource::Loaded(_) => String::new(),
        },
        FrameFeed::Listed(_) => String::new(),
    };
    let skipped_notes: String = skipped_frames
        .iter()
        .map(|why| format!("note: skipped {}\n", why.message))
        .collect();
    Ok(format!(
        "wrote {} ({:.2} MB, {} frame{})\n{bag_notes}{skipped_notes}",
        output.display(),
        size as f64 / 1e6,
        frames.len() - skipped_frames.len(),
        if frames.len() - skipped_frames.len() == 1 {
            ""
        } else {
            "s"
        }
    ))
}

/// The outcome labels of the chosen targets, as markdown for their decision documents.
fn session_outcomes(
    session: &Session,
    chosen: &[&(String, pushdrag::perception::pipeline::PlannedTarget)],
) -> Vec<(String, String)> {
    chosen
        .iter()
        .filter_map(|(id, _)| {
            let target: &SessionTarget = session.targets.iter().find(|t| &t.id == id)?;
            target
                .outcome
                .as_ref()
                .map(|o| (id.clone(), outcome_markdown(o)))
        })
        .collect()
}
