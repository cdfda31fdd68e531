//! Opening an input, the one way every command, the app and the research tools do it: a
//! session folder (its cloud or bag, extrinsics, filter and targets), a cloud file (PCD, PLY)
//! or a bag (a ROS 2 folder, MCAP, sqlite3 or ROS 1; point clouds or depth images). The result
//! holds every frame in the RoI frame ([`bag`] places a bag's frames through TF), where each
//! frame's targets come from, and the session when there is one; [`Input::analyse`] filters,
//! counts and plans a frame.

pub mod attempts;
pub mod bag;
pub mod export;
pub mod kind;
pub mod plan;
pub mod recording;
pub mod source;

use crate::formats::bag::{Channels, OpenBag};
use crate::formats::occupancy::OccupancyInput;
use crate::formats::session::Session;
use crate::formats::{CLOUD_FILE_LIMIT, CloudFile, FileError, read_bytes, read_cloud_bytes};
use crate::model::{BlockCounts, BlockName, Cloud, Layer, Params, TargetBox};
use crate::perception::deproject::Intrinsics;
use crate::perception::hsi::HsiFilter;
use crate::perception::pipeline::{
    FrameAnalysis, PlannedTarget, TargetSource, plan_targets, target_outside_cloud,
};
pub use attempts::{AttemptAnalyses, AttemptPlace, analyse_attempt_frames};
use bag::BagFrames;
pub use kind::InputKind;
use nalgebra::Isometry3;
pub use plan::{
    FrameRequest, PlanRequest, PlannedFrame, RobustnessRequest, TargetChoice, analyse_frame,
    keep_targets, plan_frame,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a cloud file holds once read: one cloud, or a bag opened for its frames.
pub enum CloudContents {
    Cloud(CloudFile),
    Bag(Box<OpenBag>),
}

/// Reads a PCD or PLY file, or opens a bag (`topic`: a bag's PointCloud2 or depth image
/// topic, default its only one).
pub fn read_cloud_file(path: &Path, topic: Option<&str>) -> Result<CloudContents, FileError> {
    read_cloud_file_with(
        path,
        &Channels {
            topic,
            camera_info: None,
        },
    )
}

/// [`read_cloud_file`] with a bag's channels chosen.
pub fn read_cloud_file_with(path: &Path, chosen: &Channels) -> Result<CloudContents, FileError> {
    if let InputKind::Bag(parts) = InputKind::detect_cloud(path)? {
        return Ok(CloudContents::Bag(Box::new(OpenBag::open_parts(
            path,
            &parts,
            chosen,
            &mut |_| {},
        )?)));
    }
    let bytes = read_bytes(path, CLOUD_FILE_LIMIT)?;
    Ok(CloudContents::Cloud(read_cloud_bytes(path, &bytes)?))
}

/// Reads one cloud: a PCD or PLY file's, or frame `frame` of a bag's point cloud topic (in
/// its sensor frame).
pub fn read_cloud(path: &Path, frame: usize, topic: Option<&str>) -> Result<Cloud, FileError> {
    match read_cloud_file(path, topic)? {
        CloudContents::Cloud(file) => Ok(file.cloud),
        CloudContents::Bag(bag) => Ok(bag.frame(frame, None)?.cloud),
    }
}

/// One frame of an input, in the RoI frame, with the targets that came with it.
pub struct InputFrame {
    pub cloud_in_roi: Arc<Cloud>,
    /// A bag's detections of this frame, in the RoI frame (empty for PCD and PLY).
    pub detections: Vec<(String, TargetBox)>,
    /// The header stamp of a bag's frame.
    pub stamp_ns: Option<u64>,
    /// What a reader of this frame's plan should know (a detection too far from its stamp).
    pub notes: Vec<String>,
    /// The camera, when the input placed it (TF or a session's extrinsics).
    pub camera: Option<CameraPose>,
}

/// Where a frame's camera was in the RoI frame, and its pinhole (a deprojected image's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    pub roi_from_camera: Isometry3<f64>,
    pub intrinsics: Option<Intrinsics>,
}

/// An input's frames: one cloud file's, or a bag's, decoded when asked for.
pub enum FrameSource {
    Loaded(Vec<Arc<InputFrame>>),
    Bag(Box<BagFrames>),
}

impl FrameSource {
    pub fn len(&self) -> usize {
        match self {
            FrameSource::Loaded(frames) => frames.len(),
            FrameSource::Bag(bag) => bag.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `number`'s header stamp, known without decoding it (a bag's).
    pub fn stamp_ns(&self, number: usize) -> Option<u64> {
        match self {
            FrameSource::Loaded(frames) => frames.get(number).and_then(|f| f.stamp_ns),
            FrameSource::Bag(bag) => bag.bag().frames().get(number).map(|f| f.stamp_ns),
        }
    }

    /// Frame `number` in the RoI frame (a bag's decoded now, or taken from its cache).
    pub fn get(&self, number: usize, path: &Path) -> Result<Arc<InputFrame>, FileError> {
        match self {
            FrameSource::Loaded(frames) => frames.get(number).cloned().ok_or_else(|| {
                FileError::new(
                    path,
                    format!("no frame {number} (the input has {})", frames.len()),
                )
            }),
            FrameSource::Bag(bag) => bag.frame(number),
        }
    }
}

/// How to open an input beyond its path.
#[derive(Clone, Debug, Default)]
pub struct OpenOptions {
    /// A bag's PointCloud2 or depth image topic (default: its only one).
    pub topic: Option<String>,
    /// The TF frame the RoI frame is fixed to (default: the session's, else `base_link`).
    pub roi_frame: Option<String>,
    /// The camera_info topic a bag's depth images are deprojected with (default: the one of
    /// their own namespace and frame); the notes say it was forced.
    pub camera_info: Option<String>,
    /// How far a bag's detections may be stamped from their frame (default 50 ms).
    pub detection_tolerance: Option<std::time::Duration>,
}

/// An opened input.
pub struct Input {
    /// The session, when the input is one.
    pub session: Option<Session>,
    /// The cloud or bag file read.
    pub cloud_path: PathBuf,
    /// Every frame, in the RoI frame (one for PCD and PLY), shared with background jobs.
    pub frames: Arc<FrameSource>,
    /// The frame the session names (0 without a session).
    pub default_frame: usize,
    /// What a reader of the plan should know about how the input was placed.
    pub notes: Vec<String>,
    /// What a reopened recording carried (the parameters and filter it was made with).
    pub recorded: Option<Arc<crate::formats::recorded::RecordedSource>>,
}

impl Input {
    /// The name shown for the input: the session's, else the file's.
    pub fn title(&self) -> String {
        match &self.session {
            Some(session) => session.name.clone(),
            None => file_name(&self.cloud_path),
        }
    }

    /// Where a frame's targets come from: the session's own (applied to every frame: the
    /// camera stands still during a pick), else the frame's detections, else the built-in
    /// detector.
    pub fn target_source(&self, frame: &InputFrame) -> TargetSource {
        target_source(self.session.as_ref(), frame)
    }

    /// The file a problem with the targets is reported against.
    fn targets_file(&self) -> PathBuf {
        self.session
            .as_ref()
            .map_or_else(|| self.cloud_path.clone(), Session::file)
    }

    /// The file the input was opened from, for a plan's problems: the session's, else the
    /// recording, cloud or bag.
    fn source_file(&self) -> PathBuf {
        match (&self.recorded, &self.session) {
            (None, Some(session)) => session.file(),
            _ => self.cloud_path.clone(),
        }
    }

    /// Checks that given targets lie within frame `frame`'s cloud, then filters, counts and
    /// plans it (see [`plan_frame`]).
    pub fn analyse(
        &self,
        frame: usize,
        hsi_filter: &HsiFilter,
        params: &Params,
    ) -> Result<FrameAnalysis, FileError> {
        let planned = plan_frame(&PlanRequest {
            input: self,
            frame,
            targets: TargetChoice::OfInput,
            hsi_filter: Some(hsi_filter),
            params,
            keep: &[],
            check_targets: true,
            require_kept: false,
            robustness: None,
        })?;
        Ok(planned.analysis)
    }

    /// Frame `frame` in the RoI frame.
    pub fn frame(&self, frame: usize) -> Result<Arc<InputFrame>, FileError> {
        self.frames.get(frame, &self.cloud_path)
    }

    /// `roi_from_frame` for TF frame `frame` at `stamp_ns`, as the bag's frames are placed
    /// (for a plan's waypoints in the robot's frame). The error says why there is none.
    pub fn roi_from_tf_frame(
        &self,
        frame: &str,
        stamp_ns: u64,
    ) -> Result<Isometry3<f64>, PlacementError> {
        let frame_name = || frame.to_owned();
        let FrameSource::Bag(bag) = self.frames.as_ref() else {
            return Err(PlacementError::NotABag(frame_name()));
        };
        match bag.placement() {
            bag::Placement::Tf { .. } => bag
                .placement()
                .roi_from(&bag.bag().tf, frame, stamp_ns)
                .map_err(PlacementError::Tf),
            bag::Placement::Fixed(_) => Err(PlacementError::PlacedBySession(frame_name())),
            bag::Placement::AsIs => Err(PlacementError::NoTf(frame_name())),
        }
    }

    /// The arm's executed path: where `gripper_frame`'s origin was in the RoI frame at each
    /// `/tf` sample, placed as the bag's frames are. The error says what is wrong (no bag,
    /// a frame that does not move, a missing link), for the caller to name its source.
    pub fn executed_path(&self, gripper_frame: &str) -> Result<ExecutedPath, PlacementError> {
        let FrameSource::Bag(bag) = self.frames.as_ref() else {
            return Err(PlacementError::GripperNeedsBag(gripper_frame.to_owned()));
        };
        let roi_from = |tf: &crate::perception::tf::TfBuffer, frame: &str, stamp_ns: u64| {
            bag.placement().roi_from(tf, frame, stamp_ns)
        };
        crate::perception::executed::executed_path(&bag.bag().tf, gripper_frame, &roi_from)
            .map_err(PlacementError::Executed)
    }
}

/// Why a TF frame of an input cannot be placed in its RoI frame (the caller names the file
/// and the option or key that asked).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlacementError {
    #[error("TF frame {0} needs a bag with TF, not a single cloud")]
    NotABag(String),
    #[error("TF frame {0}: the cloud is placed by the session's roi_from_camera, not TF")]
    PlacedBySession(String),
    #[error("TF frame {0}: the bag has no TF")]
    NoTf(String),
    #[error("the gripper frame {0} needs a bag with /tf, not a single cloud")]
    GripperNeedsBag(String),
    /// What the transforms say is missing (a link, a stamp outside their samples).
    #[error(transparent)]
    Tf(#[from] crate::perception::tf::TfError),
    /// The gripper frame's path cannot be followed (it does not move, or a link is missing).
    #[error(transparent)]
    Executed(#[from] crate::perception::executed::ExecutedPathError),
}

/// `(stamp, position in the RoI frame)` samples of the gripper frame's origin.
pub type ExecutedPath = Vec<(u64, nalgebra::Point3<f64>)>;

/// The arm's executed path in a bag: the gripper's TF frame and where its origin went.
#[derive(Clone, Debug)]
pub struct ExecutedArm {
    pub gripper_frame: String,
    pub path: ExecutedPath,
}

impl ExecutedArm {
    /// The session's `gripper_frame` followed through the input's `/tf`, when it names one;
    /// the error names session.toml's key.
    pub fn of_session(input: &Input) -> Option<Result<ExecutedArm, FileError>> {
        let session = input.session.as_ref()?;
        let gripper_frame = session.gripper_frame.clone()?;
        Some(
            input
                .executed_path(&gripper_frame)
                .map(|path| ExecutedArm {
                    gripper_frame,
                    path,
                })
                .map_err(|error| {
                    FileError::new(&session.file(), format!("gripper_frame: {error}"))
                }),
        )
    }

    /// The path's positions, in time order.
    pub fn points(&self) -> Vec<nalgebra::Point3<f64>> {
        self.path.iter().map(|(_, point)| *point).collect()
    }
}

/// Where a frame's targets come from: `session`'s own, else the frame's detections, else the
/// built-in detector.
pub fn target_source(session: Option<&Session>, frame: &InputFrame) -> TargetSource {
    TargetRule::of(session).source(frame)
}

/// The rule of [`target_source`] without the session, for jobs that analyse frame after
/// frame: the session's own targets when it has some, else each frame's.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetRule {
    session_targets: Option<TargetSource>,
}

impl TargetRule {
    pub fn of(session: Option<&Session>) -> TargetRule {
        TargetRule {
            session_targets: session
                .filter(|session| !session.targets.is_empty())
                .map(Session::target_source),
        }
    }

    /// Whether the session's own targets go with every frame (else each frame's detections
    /// or the detector).
    pub fn has_session_targets(&self) -> bool {
        self.session_targets.is_some()
    }

    /// Frame `frame`'s targets: the session's, else its detections, else the detector.
    pub fn source(&self, frame: &InputFrame) -> TargetSource {
        match &self.session_targets {
            Some(given) => given.clone(),
            None if frame.detections.is_empty() => TargetSource::Detector,
            None => TargetSource::Given(frame.detections.clone()),
        }
    }
}

/// Refuses given targets that lie outside the cloud (a target typed in the wrong frame).
pub fn check_targets(file: &Path, cloud: &Cloud, source: &TargetSource) -> Result<(), FileError> {
    if let TargetSource::Given(targets) = source
        && let Some(message) = target_outside_cloud(cloud, targets)
    {
        return Err(FileError::new(file, message));
    }
    Ok(())
}

/// Refuses a cloud with no finite point in the RoI frame (`what`: which frame, for the
/// error): an empty cloud, or every point NaN or infinite. A plan of it would say "no
/// obstacle" of a frame that saw nothing. Some NaN points (no depth return) are normal, and so
/// is a target's RoI that holds none.
pub fn check_finite_points(file: &Path, what: &str, cloud: &Cloud) -> Result<(), FileError> {
    if cloud
        .positions
        .iter()
        .any(|p| p.iter().all(|v| v.is_finite()))
    {
        return Ok(());
    }
    let why = match cloud.positions.len() {
        0 => "the cloud is empty".to_owned(),
        all => format!("all {all} points are NaN or infinite"),
    };
    let what = if what.is_empty() {
        String::new()
    } else {
        format!("{what}: ")
    };
    Err(FileError::new(
        file,
        format!("{what}no finite point in the RoI frame ({why}): nothing to plan on"),
    )
    .of_kind(crate::formats::FileErrorKind::NothingToPlanOn))
}

/// Refuses an analysis whose HSI filter (saved in `file`) kept no finite point of its cloud:
/// every block would count nothing, and the plan say "no obstacle" of a frame that saw some.
pub fn check_filter_kept(file: &Path, analysis: &FrameAnalysis) -> Result<(), FileError> {
    let finite = |p: &&[f32; 3]| p.iter().all(|v| v.is_finite());
    if analysis.kept_positions().iter().any(|p| finite(&p)) {
        return Ok(());
    }
    let before = analysis
        .cloud_in_roi
        .positions
        .iter()
        .filter(finite)
        .count();
    if before == 0 {
        return check_finite_points(file, "", &analysis.cloud_in_roi);
    }
    Err(FileError::new(
        file,
        format!(
            "the HSI filter keeps no point of the cloud's {before} finite points: nothing to plan \
             on (widen its ranges)"
        ),
    ))
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// Opens a session folder (or its `session.toml`), or a cloud file or bag alone (a cloud
/// file is taken to be in the RoI frame already; a bag with TF is placed through it).
pub fn open_input(path: &Path) -> Result<Input, FileError> {
    open_input_with(path, &OpenOptions::default())
}

/// [`open_input`] with a topic and RoI frame.
pub fn open_input_with(path: &Path, options: &OpenOptions) -> Result<Input, FileError> {
    open_detected(path, InputKind::detect(path)?, options)
}

/// Opens the input at `path` whose kind is known (see [`InputKind::detect`]): the one way
/// every input is opened.
pub fn open_detected(
    path: &Path,
    kind: InputKind,
    options: &OpenOptions,
) -> Result<Input, FileError> {
    match kind {
        InputKind::Session { .. } => session_input_with(Session::load(path)?, options),
        InputKind::Recording => recording::open_recording(path),
        cloud => open_cloud(path, cloud, options, None),
    }
}

/// A session's input: its cloud or bag through its `roi_from_camera` (or TF and its
/// `roi_frame`).
pub fn session_input(session: Session) -> Result<Input, FileError> {
    session_input_with(session, &OpenOptions::default())
}

fn session_input_with(session: Session, options: &OpenOptions) -> Result<Input, FileError> {
    let Some(cloud) = session.cloud.clone() else {
        return Err(FileError::new(
            &session.file(),
            "no cloud: the session's targets carry their occupied blocks only",
        ));
    };
    let options = OpenOptions {
        topic: options.topic.clone().or(cloud.topic.clone()),
        ..options.clone()
    };
    let kind = InputKind::detect_cloud(&cloud.path)?;
    let mut input = open_cloud(&cloud.path, kind, &options, Some(&session))?;
    input.default_frame = cloud.frame.min(input.frames.len().saturating_sub(1));
    input.session = Some(session);
    Ok(input)
}

/// Reads a session's cloud, brings it into the RoI frame, checks its targets lie within it,
/// filters it and plans its targets (the detector's berries when it lists none).
pub fn analyse_session(session: &Session, params: &Params) -> Result<FrameAnalysis, FileError> {
    let input = session_input(session.clone())?;
    input.analyse(input.default_frame, &session.hsi_filter, params)
}

/// The targets of a session without a cloud, planned on their occupied blocks.
pub fn occupancy_targets(session: &Session, params: &Params) -> Vec<(String, PlannedTarget)> {
    let targets: Vec<OccupiedTarget<'_>> = session
        .targets
        .iter()
        .map(|t| (t.id.clone(), t.target, t.occupied.as_deref().unwrap_or(&[])))
        .collect();
    plan_occupied(&targets, params)
}

/// The target of an occupancy file (`plan --occupancy`), as target `1`, planned on its
/// occupied blocks.
pub fn occupancy_file_targets(
    occupancy: &OccupancyInput,
    params: &Params,
) -> Vec<(String, PlannedTarget)> {
    plan_occupied(
        &[("1".to_owned(), occupancy.target, &occupancy.occupied)],
        params,
    )
}

/// A target's id, box and occupied blocks.
type OccupiedTarget<'a> = (String, TargetBox, &'a [(Layer, BlockName)]);

/// Targets planned on occupied blocks (each counted `min_points`), no cloud.
fn plan_occupied(targets: &[OccupiedTarget<'_>], params: &Params) -> Vec<(String, PlannedTarget)> {
    let boxes: Vec<TargetBox> = targets.iter().map(|(_, target, _)| *target).collect();
    let counts: Vec<BlockCounts> = targets
        .iter()
        .map(|(_, _, occupied)| BlockCounts::from_occupied(occupied, params.min_points))
        .collect();
    let planned = plan_targets(&boxes, None, Some(counts), params);
    targets
        .iter()
        .map(|(id, _, _)| id.clone())
        .zip(planned)
        .collect()
}

/// A bag opened elsewhere (in memory: a live frame's), as [`open_input_with`] makes an
/// input of a bag file; `label` names it in errors.
pub fn bag_input(bag: crate::formats::bag::OpenBag, label: &Path, options: &OpenOptions) -> Input {
    let bag = BagFrames::of_open_bag(bag, label, options, None);
    let mut notes = vec![bag.placement().note()];
    notes.extend(bag.bag().notes.iter().cloned());
    Input {
        session: None,
        cloud_path: label.to_owned(),
        frames: Arc::new(FrameSource::Bag(Box::new(bag))),
        default_frame: 0,
        notes,
        recorded: None,
    }
}

/// Opens a cloud or bag file, through a session's extrinsics (or a bag's TF) when given.
fn open_cloud(
    path: &Path,
    kind: InputKind,
    options: &OpenOptions,
    session: Option<&Session>,
) -> Result<Input, FileError> {
    let mut notes = Vec::new();
    let frames = if let InputKind::Bag(parts) = &kind {
        let bag = BagFrames::open(path, parts, options, session, &mut |_| {})?;
        notes.push(bag.placement().note());
        notes.extend(bag.bag().notes.iter().cloned());
        FrameSource::Bag(Box::new(bag))
    } else if kind == InputKind::Recording {
        // Placed as the recording's input placed it (a session of it has no extrinsics).
        recording::recorded_frames(path)?
    } else {
        let file = read_cloud_bytes(path, &read_bytes(path, CLOUD_FILE_LIMIT)?)?;
        let roi_from_camera = session.and_then(|s| s.roi_from_camera);
        let cloud_in_roi = match &roi_from_camera {
            Some(roi_from_camera) => {
                crate::perception::extrinsics::transform_cloud(roi_from_camera, &file.cloud)
            }
            None => file.cloud,
        };
        check_finite_points(path, "", &cloud_in_roi)?;
        FrameSource::Loaded(vec![Arc::new(InputFrame {
            cloud_in_roi: Arc::new(cloud_in_roi),
            detections: Vec::new(),
            stamp_ns: None,
            notes: Vec::new(),
            camera: roi_from_camera.map(|roi_from_camera| CameraPose {
                roi_from_camera,
                intrinsics: None,
            }),
        })])
    };
    if frames.is_empty() {
        return Err(FileError::new(path, "no point cloud frame"));
    }
    Ok(Input {
        session: None,
        cloud_path: path.to_owned(),
        frames: Arc::new(frames),
        default_frame: 0,
        notes,
        recorded: None,
    })
}
