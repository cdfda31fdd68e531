//! `pushdrag record`: a complete Rerun recording of an analysis, written to an `.rrd` file.

use super::input_args::{InputArgs, InputChoice};
use super::{CliError, ParamArgs, effective_params, session_params};
use clap::Args;
use pushdrag::formats::occupancy::read_occupancy;
use pushdrag::formats::session::{Session, SessionTarget};
use pushdrag::formats::{FileError, FileErrorKind};
use pushdrag::input::{
    CameraPose, FrameSource, Input, PlanRequest, RobustnessRequest, TargetChoice, keep_targets,
    occupancy_file_targets, occupancy_targets, open_detected, plan_frame, session_input,
};
use pushdrag::model::{Cloud, Params, TargetBox};
use pushdrag::perception::executed::largest_deviation;
use pushdrag::perception::hsi::{FilterResult, HsiFilter};
use pushdrag::perception::pipeline::PlannedTarget;
use pushdrag::perception::robustness::Robustness;
use pushdrag::record::{
    BagLayout, FrameRecord, FrameTime, RecordContext, TargetRecord, log_executed_path, log_frame,
    outcome_markdown, send_bag_blueprint, send_blueprint, send_layout,
};
use std::borrow::Cow;
use std::path::PathBuf;
use std::sync::Arc;

/// `pushdrag record`: a session (the recording also carries the session file and the frame as
/// read, with its transform, so that `view OUT.rrd` and `plan OUT.rrd` reopen it), an
/// occupancy file, or a cloud or bag (every frame of a bag, with the camera's pose).
#[derive(Debug, Args)]
pub struct RecordArgs {
    #[command(flatten)]
    pub input: InputArgs,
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

/// One frame to record, planned: its cloud, targets, filter and camera.
#[derive(Clone)]
struct RecordFrame {
    cloud: Option<Arc<Cloud>>,
    targets: Vec<(String, PlannedTarget)>,
    /// Per target, its decisions over perturbed boxes (a session's frame).
    robustness: Vec<Option<Robustness>>,
    /// What the session's HSI filter kept of `cloud` (sessions only).
    filter: Option<FilterResult>,
    /// The robot's camera, when the input placed it.
    camera: Option<CameraPose>,
    stamp_ns: Option<u64>,
}

impl RecordFrame {
    /// Targets planned on their occupied blocks alone (no cloud).
    fn of_blocks(targets: Vec<(String, PlannedTarget)>) -> RecordFrame {
        RecordFrame {
            robustness: vec![None; targets.len()],
            targets,
            cloud: None,
            filter: None,
            camera: None,
            stamp_ns: None,
        }
    }
}

/// The frames to record: one planned already, or an input's, each planned as it is recorded.
enum FrameFeed {
    Planned(Box<RecordFrame>),
    /// A cloud file or bag opened alone, for the `--target` boxes (else each frame's
    /// detections).
    Input {
        input: Box<Input>,
        boxes: Vec<(String, TargetBox)>,
    },
}

impl FrameFeed {
    fn len(&self) -> usize {
        match self {
            FrameFeed::Planned(_) => 1,
            FrameFeed::Input { input, .. } => input.frames.len(),
        }
    }

    /// Frame `index`, planned (a bag's decoded now).
    fn frame(&self, index: usize, params: &Params) -> Result<Cow<'_, RecordFrame>, FileError> {
        let (input, boxes) = match self {
            FrameFeed::Planned(frame) => return Ok(Cow::Borrowed(frame)),
            FrameFeed::Input { input, boxes } => (input, boxes),
        };
        let planned = plan_frame(&PlanRequest {
            input,
            frame: index,
            targets: TargetChoice::Given(boxes.clone()),
            hsi_filter: None,
            params,
            keep: &[],
            // A bag's boxes are checked as a session's are; a cloud file's recorded as typed.
            check_targets: matches!(*input.frames, FrameSource::Bag(_)),
            require_kept: false,
            robustness: None,
        })?;
        Ok(Cow::Owned(RecordFrame {
            cloud: Some(planned.frame.cloud_in_roi.clone()),
            targets: planned.analysis.targets,
            robustness: planned.robustness,
            filter: None,
            camera: planned.frame.camera,
            stamp_ns: planned.frame.stamp_ns,
        }))
    }

    /// The first frame's first target (a bag's decoded here and kept in its cache), for the
    /// blueprint's view.
    fn first_target(&self) -> Option<(String, nalgebra::Point3<f64>)> {
        match self {
            FrameFeed::Planned(frame) => frame
                .targets
                .first()
                .map(|(id, planned)| (id.clone(), planned.roi.target.center)),
            FrameFeed::Input { input, boxes } => boxes
                .first()
                .cloned()
                .or_else(|| input.frame(0).ok()?.detections.first().cloned())
                .map(|(id, target)| (id, target.center)),
        }
    }

    /// The first frame's camera.
    fn first_camera(&self) -> Result<Option<CameraPose>, FileError> {
        match self {
            FrameFeed::Planned(frame) => Ok(frame.camera),
            FrameFeed::Input { input, .. } => Ok(input.frame(0)?.camera),
        }
    }

    /// The bag, when the frames are a bag's.
    fn bag(&self) -> Option<&Input> {
        match self {
            FrameFeed::Input { input, .. } if matches!(*input.frames, FrameSource::Bag(_)) => {
                Some(input.as_ref())
            }
            _ => None,
        }
    }
}

/// The gripper's TF frame and its path: `(stamp, position in the RoI frame)` samples.
type ExecutedPath = (String, pushdrag::input::ExecutedPath);

/// The arm's executed path in the RoI frame: `--gripper-frame`, else a session's
/// `gripper_frame`, on the input's bag (a session's or one given with --cloud).
fn executed_path(
    args: &RecordArgs,
    session: Option<&Session>,
    input: Option<&Input>,
) -> Result<Option<ExecutedPath>, CliError> {
    let (gripper_frame, blame) = match (&args.gripper_frame, session) {
        (Some(frame), _) => (frame, "--gripper-frame"),
        (
            None,
            Some(Session {
                gripper_frame: Some(frame),
                ..
            }),
        ) if input.is_some() => (frame, "gripper_frame"),
        (None, _) => return Ok(None),
    };
    let Some(input) = input else {
        return Err(match session {
            // A session kept without a cloud has no bag to follow the gripper in.
            Some(session) => FileError::new(
                &session.file(),
                "--gripper-frame: the session has no bag (its targets carry their blocks only)",
            )
            .into(),
            None => CliError::Text(
                "--gripper-frame needs a bag given with --cloud or a session's bag".to_owned(),
            ),
        });
    };
    let blamed = match (blame, session) {
        ("gripper_frame", Some(session)) => session.file(),
        _ => input.cloud_path.clone(),
    };
    let executed = input
        .executed_path(gripper_frame)
        .map_err(|error| FileError::new(&blamed, format!("{blame}: {error}")))?;
    Ok(Some((gripper_frame.clone(), executed)))
}

/// What a recording is made of: the frames, and for a session its filter, outcomes, executed
/// path and what reopening the recording needs.
struct Recorded {
    frames: FrameFeed,
    title: String,
    hsi_filter: HsiFilter,
    outcomes: Vec<(String, String)>,
    executed: Option<ExecutedPath>,
    source: Option<pushdrag::formats::recorded::RecordedSource>,
}

/// Opens the input and plans what can be planned before recording.
fn recorded(args: &RecordArgs) -> Result<(Recorded, Params), CliError> {
    let settings = args.input.settings()?;
    let mut recorded = Recorded {
        frames: FrameFeed::Planned(Box::new(RecordFrame::of_blocks(Vec::new()))),
        title: String::new(),
        hsi_filter: HsiFilter::default(),
        outcomes: Vec::new(),
        executed: None,
        source: None,
    };
    let (path, kind) = match &settings.input {
        InputChoice::Session { path, .. } => {
            let session = Session::load(path)?;
            let params = session_params(&session, &args.params)?;
            record_session(args, &settings.keep, &session, &params, &mut recorded)?;
            recorded.title = session.name.clone();
            return Ok((recorded, params));
        }
        InputChoice::Occupancy(path) => {
            let params = effective_params(&args.params)?;
            let occupancy = read_occupancy(path)?;
            let targets = occupancy_file_targets(&occupancy, &params);
            recorded.frames = FrameFeed::Planned(Box::new(RecordFrame::of_blocks(targets)));
            recorded.title = file_name(path);
            recorded.executed = executed_path(args, None, None)?;
            return Ok((recorded, params));
        }
        InputChoice::Cloud { path, kind } => (path, kind),
    };
    let params = effective_params(&args.params)?;
    let input = open_detected(path, kind.clone(), &settings.options)?;
    if settings.boxes.is_empty() && !matches!(*input.frames, FrameSource::Bag(_)) {
        return Err(FileError::new(
            path,
            "a PCD or PLY cloud has no detections: give the targets with --target",
        )
        .into());
    }
    recorded.frames = FrameFeed::Input {
        input: Box::new(input),
        boxes: settings.boxes,
    };
    recorded.title = file_name(path);
    recorded.executed = executed_path(args, None, recorded.frames.bag())?;
    Ok((recorded, params))
}

/// A session's frame planned (its targets, or those `keep` names), with its outcomes and
/// executed path and, with a cloud, what reopening the recording needs.
fn record_session(
    args: &RecordArgs,
    keep: &[String],
    session: &Session,
    params: &Params,
    recorded: &mut Recorded,
) -> Result<(), CliError> {
    if session.cloud.is_none() {
        // Kept without a cloud: the blocks as labelled, no points.
        let targets = keep_targets(occupancy_targets(session, params), keep, &session.file())?;
        recorded.outcomes = session_outcomes(session, &targets);
        recorded.frames = FrameFeed::Planned(Box::new(RecordFrame::of_blocks(targets)));
        recorded.executed = executed_path(args, Some(session), None)?;
        return Ok(());
    }
    let input = session_input(session.clone())?;
    let planned = plan_frame(&PlanRequest {
        input: &input,
        frame: input.default_frame,
        targets: TargetChoice::OfInput,
        hsi_filter: Some(&session.hsi_filter),
        params,
        keep,
        check_targets: true,
        require_kept: true,
        robustness: (args.robustness > 0).then_some(RobustnessRequest {
            samples: args.robustness as usize,
            seed: args.seed,
        }),
    })?;
    recorded.outcomes = session_outcomes(session, &planned.analysis.targets);
    recorded.hsi_filter = session.hsi_filter.clone();
    recorded.executed = executed_path(args, Some(session), Some(&input))?;
    recorded.source = pushdrag::input::source::recorded_source(
        &input,
        input.default_frame,
        params,
        &recorded.hsi_filter,
        &rerun::build_info().version.to_string(),
    )?;
    recorded.frames = FrameFeed::Planned(Box::new(RecordFrame {
        camera: planned.frame.camera,
        stamp_ns: None,
        // The counts are those of the points the filter kept, as `plan SESSION` has them.
        cloud: Some(planned.analysis.cloud_in_roi),
        filter: Some(planned.analysis.filter),
        targets: planned.analysis.targets,
        robustness: planned.robustness,
    }));
    Ok(())
}

fn file_name(path: &std::path::Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Writes the recording and returns the line to print.
pub fn record_command(args: &RecordArgs) -> Result<String, CliError> {
    let (recorded, params) = recorded(args)?;
    let Recorded {
        frames,
        title,
        hsi_filter,
        outcomes,
        executed,
        source,
    } = recorded;
    let output = &args.output;
    let temporary = pushdrag::formats::atomic::temporary_beside(output);
    let failed = |error: String| FileError::new(output, error);
    let rec = rerun::RecordingStreamBuilder::new("pushdrag")
        .save(&temporary)
        .map_err(|e| failed(format!("cannot write: {e}")))?;
    let first_target = frames.first_target();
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
        if multi_frame {
            let camera = frames.first_camera()?.is_some();
            send_bag_blueprint(
                &rec,
                first,
                BagLayout {
                    camera,
                    depth: camera,
                    series: true,
                },
            )
        } else {
            // One frame: the camera's views beside the 3D one when the robot's camera has a
            // pinhole (a session of a robot's bag).
            let camera = frames
                .first_camera()?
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
        .map_err(recording_failed)?;
        for index in 0..frames.len() {
            let frame = match frames.frame(index, &params) {
                Ok(found) => found,
                Err(error) if multi_frame && error.kind == FileErrorKind::NothingToPlanOn => {
                    skipped_frames.push(error);
                    continue;
                }
                Err(error) => return Err(error),
            };
            let targets: Vec<TargetRecord<'_>> = frame
                .targets
                .iter()
                .zip(&frame.robustness)
                .map(|((id, planned), robustness)| TargetRecord {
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
                        stamp_ns: frame.stamp_ns,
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
    let bag_notes: String = match frames.bag().map(|input| input.frames.as_ref()) {
        Some(FrameSource::Bag(bag)) => bag
            .bag()
            .notes
            .iter()
            .map(|note| format!("note: {note}\n"))
            .collect(),
        _ => String::new(),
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
    chosen: &[(String, PlannedTarget)],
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
