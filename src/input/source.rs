//! A frame of an input taken as it was read (before placing), for a recording to carry, and
//! placed again from it: the same points to the last bit, so a reopened recording plans as
//! its session did.

use super::{CameraPose, FrameSource, Input, InputFrame};
use crate::formats::FileError;
use crate::formats::recorded::{RecordedSource, SourceFrame};
use crate::formats::session::Session;
use crate::model::Params;
use crate::perception::hsi::HsiFilter;
use crate::perception::raw_frame::RawFrame;
use std::path::Path;
use std::sync::Arc;

/// Frame `number` of an input (its frames, read from `cloud_path` for `session`) as read,
/// with the transform that placed it and its detections.
pub fn capture_frame(
    frames: &FrameSource,
    cloud_path: &Path,
    session: Option<&Session>,
    number: usize,
) -> Result<SourceFrame, FileError> {
    let placed = frames.get(number, cloud_path)?;
    let raw_and_pose = match frames {
        FrameSource::Bag(bag) => {
            let raw = bag.bag().raw_frame(number)?;
            let frame_ref = bag
                .bag()
                .frames()
                .get(number)
                .ok_or_else(|| FileError::new(cloud_path, format!("no frame {number}")))?;
            let roi_from_sensor = bag
                .placement()
                .roi_from(&bag.bag().tf, &frame_ref.frame_id, frame_ref.stamp_ns)
                .map_err(|e| FileError::new(cloud_path, format!("frame {number}: {e}")))?;
            (raw, Some(roi_from_sensor))
        }
        FrameSource::Loaded(_) if super::kind::is_recording(cloud_path) => {
            let recorded = super::recording::read_source(cloud_path)?;
            (recorded.frame.raw, recorded.frame.roi_from_sensor)
        }
        FrameSource::Loaded(_) => {
            let cloud = super::read_cloud(cloud_path, 0, None)?;
            let roi_from_camera = session.and_then(|s| s.roi_from_camera);
            (RawFrame::Cloud(cloud), roi_from_camera)
        }
    };
    let (raw, roi_from_sensor) = raw_and_pose;
    Ok(SourceFrame {
        raw,
        roi_from_sensor,
        detections: placed.detections.clone(),
        frame_number: number,
        stamp_ns: placed.stamp_ns,
    })
}

/// What a recording of `input`'s frame `number` carries: the session file as saved, the
/// frame as read, and the parameters and filter in use (none without a session).
pub fn recorded_source(
    input: &Input,
    number: usize,
    params: &Params,
    hsi_filter: &HsiFilter,
    rerun_version: &str,
) -> Result<Option<RecordedSource>, FileError> {
    let Some(session) = &input.session else {
        return Ok(None);
    };
    let frame = capture_frame(&input.frames, &input.cloud_path, Some(session), number)?;
    Ok(Some(session_source(
        &SessionText::of(session),
        frame,
        params,
        hsi_filter,
        rerun_version,
    )))
}

/// The session file a recording carries, and where it was.
pub struct SessionText {
    pub text: String,
    pub origin: String,
}

impl SessionText {
    /// A session's file as it would be saved.
    pub fn of(session: &Session) -> SessionText {
        SessionText {
            text: session.to_toml_string(),
            origin: session.folder.display().to_string(),
        }
    }

    /// A session file for an input opened alone (a cloud file or a bag): its name only, so
    /// its targets are the frame's detections, else the detector's.
    pub fn of_file(name: &str, path: &Path) -> SessionText {
        let mut document = toml_edit::DocumentMut::new();
        document.insert("name", toml_edit::value(name));
        document.insert(
            "description",
            toml_edit::value(format!("{} opened alone", path.display())),
        );
        SessionText {
            text: document.to_string(),
            origin: path.display().to_string(),
        }
    }
}

/// [`recorded_source`] of a frame already captured.
pub fn session_source(
    session: &SessionText,
    frame: SourceFrame,
    params: &Params,
    hsi_filter: &HsiFilter,
    rerun_version: &str,
) -> RecordedSource {
    RecordedSource {
        session_text: session.text.clone(),
        frame,
        params: params.clone(),
        hsi_filter: hsi_filter.clone(),
        origin: session.origin.clone(),
        pushdrag_version: env!("CARGO_PKG_VERSION").to_owned(),
        rerun_version: rerun_version.to_owned(),
    }
}

/// A recorded frame placed in the RoI frame as its input placed it.
pub fn place_frame(path: &Path, frame: &SourceFrame) -> Result<Arc<InputFrame>, FileError> {
    let cloud_in_roi = frame
        .raw
        .place(frame.roi_from_sensor.as_ref())
        .map_err(|e| FileError::new(path, format!("the recorded frame: {e}")))?;
    Ok(Arc::new(InputFrame {
        cloud_in_roi: Arc::new(cloud_in_roi),
        detections: frame.detections.clone(),
        stamp_ns: frame.stamp_ns,
        notes: Vec::new(),
        camera: frame.roi_from_sensor.map(|roi_from_camera| CameraPose {
            roi_from_camera,
            intrinsics: frame.raw.intrinsics(),
        }),
    }))
}
