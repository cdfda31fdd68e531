//! A bag's frames placed in the RoI frame. With TF, the RoI frame is fixed to a TF frame `F`
//! (`--roi-frame`, a session's `roi_frame`, default `base_link`), read as REP 103 unless a
//! session gives `roi_from_frame`; each frame's cloud goes through the transform from its
//! sensor frame to `F` at its stamp, and each detection through the one from its own frame
//! at its own stamp.
//! A session's `roi_from_camera` is used as it stands; a bag with neither is taken to be in
//! the RoI frame already, and the notes say so. A frame is decoded when it is asked for.

use super::{CameraPose, InputFrame, OpenOptions};
use crate::formats::bag::container::BagPart;
use crate::formats::bag::frames::{DetectionMatch, tf_frame};
use crate::formats::bag::{Channels, Detection, Frame, OpenBag};
use crate::formats::session::Session;
use crate::formats::{FileError, FileErrorKind};
use crate::model::TargetBox;
use crate::perception::extrinsics::{box_in_roi, roi_from_rep103_frame, transform_cloud_in_place};
use crate::perception::tf::{TfBuffer, TfError};
use nalgebra::Isometry3;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The TF frame the RoI is fixed to when nothing names one.
pub const DEFAULT_ROI_FRAME: &str = "base_link";

/// How a bag's frames reach the RoI frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// Through TF to `frame`, then `roi_from_frame`.
    Tf {
        frame: String,
        roi_from_frame: Isometry3<f64>,
    },
    /// One fixed transform for every frame (a session's `roi_from_camera`).
    Fixed(Isometry3<f64>),
    /// The data is taken to be in the RoI frame already.
    AsIs,
}

impl Placement {
    /// The placement for a bag with TF buffer `tf`: a session's `roi_from_camera` first,
    /// then TF when the bag has it (with `roi_frame`, else the session's, else `base_link`),
    /// else as it is.
    pub fn of(tf: &TfBuffer, session: Option<&Session>, roi_frame: Option<&str>) -> Placement {
        if let Some(roi_from_camera) = session.and_then(|s| s.roi_from_camera) {
            return Placement::Fixed(roi_from_camera);
        }
        if tf.is_empty() {
            return Placement::AsIs;
        }
        let frame = roi_frame
            .map(|f| tf_frame(f).to_owned())
            .or_else(|| session.and_then(|s| s.roi_frame.clone()))
            .unwrap_or_else(|| DEFAULT_ROI_FRAME.to_owned());
        let roi_from_frame = session
            .and_then(|s| s.roi_from_frame)
            .unwrap_or_else(roi_from_rep103_frame);
        Placement::Tf {
            frame,
            roi_from_frame,
        }
    }

    /// What the plan's notes say about it.
    pub fn note(&self) -> String {
        match self {
            Placement::Tf { frame, .. } => {
                format!(
                    "the RoI frame is fixed to TF frame {frame} (REP 103 unless the session says)"
                )
            }
            Placement::Fixed(_) => {
                "the cloud is placed by the session's roi_from_camera".to_owned()
            }
            Placement::AsIs => {
                "the bag has no TF: its cloud is taken to be in the RoI frame already".to_owned()
            }
        }
    }

    /// `roi_from_sensor` for data in `sensor_frame` at `stamp_ns`.
    pub fn roi_from(
        &self,
        tf: &TfBuffer,
        sensor_frame: &str,
        stamp_ns: u64,
    ) -> Result<Isometry3<f64>, TfError> {
        match self {
            Placement::Tf {
                frame,
                roi_from_frame,
            } => tf
                .lookup(frame, tf_frame(sensor_frame), stamp_ns)
                .map(|frame_from_sensor| roi_from_frame * frame_from_sensor),
            Placement::Fixed(roi_from_camera) => Ok(*roi_from_camera),
            Placement::AsIs => Ok(Isometry3::identity()),
        }
    }
}

/// How many decoded frames a bag keeps.
const CACHED_FRAMES: usize = 3;

/// A bag opened for its frames in the RoI frame: each frame decoded and placed when it is
/// asked for, the last few kept.
pub struct BagFrames {
    bag: OpenBag,
    placement: Placement,
    path: PathBuf,
    cache: Mutex<VecDeque<(usize, Arc<InputFrame>)>>,
}

impl BagFrames {
    /// Opens the bag at `path`, stored in `parts` (reading its index, transforms, camera_info and detections;
    /// the channels `options` name) and works out how `session` and `options` (the topic,
    /// RoI frame and detection tolerance) place its frames; `progress` hears the fraction of
    /// the bag walked.
    pub fn open(
        path: &Path,
        parts: &[BagPart],
        options: &OpenOptions,
        session: Option<&Session>,
        progress: &mut dyn FnMut(f32),
    ) -> Result<BagFrames, FileError> {
        let chosen = Channels {
            topic: options.topic.as_deref(),
            camera_info: options.camera_info.as_deref(),
        };
        let bag = OpenBag::open_parts(path, parts, &chosen, progress)?;
        Ok(BagFrames::of_open_bag(bag, path, options, session))
    }

    /// A bag already opened (`path` names it in errors), placed as [`BagFrames::open`] does.
    pub fn of_open_bag(
        mut bag: OpenBag,
        path: &Path,
        options: &OpenOptions,
        session: Option<&Session>,
    ) -> BagFrames {
        if let Some(tolerance) = options.detection_tolerance {
            bag.set_detection_tolerance(u64::try_from(tolerance.as_nanos()).unwrap_or(u64::MAX));
        }
        let placement = Placement::of(&bag.tf, session, options.roi_frame.as_deref());
        BagFrames {
            bag,
            placement,
            path: path.to_owned(),
            cache: Mutex::new(VecDeque::new()),
        }
    }

    /// The bag as opened (its topics, TF, frame stamps).
    pub fn bag(&self) -> &OpenBag {
        &self.bag
    }

    /// How the frames reach the RoI frame.
    pub fn placement(&self) -> &Placement {
        &self.placement
    }

    pub fn len(&self) -> usize {
        self.bag.frames().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `number` in the RoI frame, with its detections as RoI-axis-aligned boxes.
    pub fn frame(&self, number: usize) -> Result<Arc<InputFrame>, FileError> {
        if let Ok(cache) = self.cache.lock()
            && let Some((_, frame)) = cache.iter().find(|(n, _)| *n == number)
        {
            return Ok(frame.clone());
        }
        let place = |tf: &TfBuffer, sensor_frame: &str, stamp_ns: u64| {
            self.placement.roi_from(tf, sensor_frame, stamp_ns)
        };
        let frame = self.bag.frame(number, Some(&place))?;
        let placed = Arc::new(place_frame(
            &self.path,
            &self.bag.tf,
            &self.placement,
            number,
            frame,
        )?);
        if let Ok(mut cache) = self.cache.lock() {
            if cache.len() >= CACHED_FRAMES {
                cache.pop_front();
            }
            cache.push_back((number, placed.clone()));
        }
        Ok(placed)
    }
}

fn place_frame(
    path: &Path,
    tf: &TfBuffer,
    placement: &Placement,
    index: usize,
    frame: Frame,
) -> Result<InputFrame, FileError> {
    let stamp_ns = frame.cloud.timestamp_ns;
    let fail = |message: String| FileError::new(path, format!("frame {index}: {message}"));
    let mut cloud = frame.cloud;
    let roi_from_sensor = match frame.placed {
        Some(placed) => placed,
        None => {
            let roi_from_sensor = placement
                .roi_from(tf, &cloud.frame_id, stamp_ns.unwrap_or(0))
                .map_err(|error| {
                    FileError::caused_by(
                        path,
                        FileErrorKind::Missing,
                        format_args!("frame {index}"),
                        error,
                    )
                })?;
            transform_cloud_in_place(&roi_from_sensor, &mut cloud);
            roi_from_sensor
        }
    };
    super::check_finite_points(path, &format!("frame {index}"), &cloud)?;
    // Each detection through TF at its own array's stamp: the camera may have moved since
    // the frame's.
    let detection_stamp_ns = match frame.detection_match {
        DetectionMatch::Matched { stamp_ns } => Some(stamp_ns),
        DetectionMatch::NoDetections | DetectionMatch::TooFar { .. } => None,
    };
    let detections = frame
        .detections
        .iter()
        .map(|detection| {
            let box_frame = match tf_frame(&detection.frame_id) {
                "" => cloud.frame_id.as_str(),
                named => named,
            };
            let box_stamp_ns = detection_stamp_ns.or(stamp_ns).unwrap_or(0);
            let roi_from_box = if box_frame == cloud.frame_id && Some(box_stamp_ns) == stamp_ns {
                roi_from_sensor
            } else {
                placement
                    .roi_from(tf, box_frame, box_stamp_ns)
                    .map_err(|error| fail(format!("detection {}: {error}", detection.id)))?
            };
            Ok(target_of(detection, &roi_from_box))
        })
        .collect::<Result<Vec<_>, FileError>>()?
        .into_iter()
        .flatten()
        .collect();
    Ok(InputFrame {
        cloud_in_roi: Arc::new(cloud),
        detections,
        stamp_ns,
        notes: frame.detection_match.note().into_iter().collect(),
        camera: (*placement != Placement::AsIs).then_some(CameraPose {
            roi_from_camera: roi_from_sensor,
            intrinsics: frame.intrinsics,
        }),
    })
}

/// A detection as a target in the RoI frame (none for a degenerate box).
fn target_of(detection: &Detection, roi_from_box: &Isometry3<f64>) -> Option<(String, TargetBox)> {
    box_in_roi(
        roi_from_box,
        detection.center,
        detection.orientation,
        detection.size,
    )
    .map(|target| (detection.id.clone(), target))
}
