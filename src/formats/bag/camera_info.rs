//! `sensor_msgs/CameraInfo` (CDR or ROS 1): the size, the pinhole `K` and the distortion a
//! depth image is deprojected with.

use super::serialization::{Message, MessageError};
use crate::perception::camera_model::CameraModel;
use crate::perception::deproject::Intrinsics;

/// The parts of a camera_info this tool uses.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraInfo {
    pub stamp_ns: u64,
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    pub distortion_model: String,
    pub distortion: Vec<f64>,
    /// Row-major `K = [fx 0 cx; 0 fy cy; 0 0 1]`.
    pub k: [f64; 9],
}

/// Decodes a `sensor_msgs/CameraInfo` (CDR when `cdr`, else ROS 1: the fields are the same,
/// `D` and `K` in ROS 1's capitals).
pub fn decode_camera_info(data: &[u8], cdr: bool) -> Result<CameraInfo, MessageError> {
    let mut message = Message::of(data, cdr)?;
    let (stamp_ns, frame_id) = message.header()?;
    let height = message.u32("height")?;
    let width = message.u32("width")?;
    let distortion_model = message.string("distortion_model")?;
    let count = message.sequence(8, "d")?;
    let distortion = (0..count)
        .map(|_| message.f64("d"))
        .collect::<Result<Vec<_>, _>>()?;
    let mut k = [0.0; 9];
    for value in &mut k {
        *value = message.f64("k")?;
    }
    Ok(CameraInfo {
        stamp_ns,
        frame_id,
        width,
        height,
        distortion_model,
        distortion,
        k,
    })
}

impl CameraInfo {
    /// The camera's model (its pinhole and its lens's distortion), or why it cannot be used:
    /// an unknown model, the wrong number of coefficients, unusable intrinsics.
    pub fn camera_model(&self) -> Result<CameraModel, MessageError> {
        CameraModel::from_camera_info(
            &self.distortion_model,
            &self.distortion,
            &self.k,
            self.width,
            self.height,
        )
        .map_err(|error| MessageError::Invalid(error.to_string()))
    }

    /// Whether two camera_infos describe the same camera (their stamps aside).
    pub fn same_camera(&self, other: &CameraInfo) -> bool {
        (
            self.width,
            self.height,
            &self.distortion_model,
            &self.distortion,
            self.k,
        ) == (
            other.width,
            other.height,
            &other.distortion_model,
            &other.distortion,
            other.k,
        )
    }

    /// The pinhole intrinsics, or why they cannot be used: distortion with non-zero
    /// coefficients is refused (this tool does not undistort), never silently ignored.
    pub fn intrinsics(&self) -> Result<Intrinsics, MessageError> {
        if self.distortion.iter().any(|&c| c != 0.0) {
            return Err(MessageError::Invalid(format!(
                "camera_info has {} distortion with non-zero coefficients {:?}: pushdrag does \
                 not undistort; record the rectified image (image_rect) instead",
                if self.distortion_model.is_empty() {
                    "unnamed"
                } else {
                    &self.distortion_model
                },
                self.distortion
            )));
        }
        Ok(Intrinsics {
            fx: self.k[0],
            fy: self.k[4],
            cx: self.k[2],
            cy: self.k[5],
            width: self.width,
            height: self.height,
        })
    }
}
