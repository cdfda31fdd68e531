//! The camera of a robot's bag in the recording: its pose in the RoI frame (from TF or the
//! session) as a `Transform3D` on `camera`, and its pinhole as a `Pinhole` on `camera/image`
//! (image x right, y down, z forward, as the optical frame), so the 3D view shows where the
//! robot looked from.

use super::{FrameTime, RecordError, set_frame_time};
use crate::input::CameraPose;
use rerun::RecordingStream;

/// The entity of the camera's pose.
pub const CAMERA_PATH: &str = "camera";
/// The entity of its pinhole (a child of the pose).
pub const CAMERA_IMAGE_PATH: &str = "camera/image";

/// Logs the camera's pose and pinhole at `frame`.
pub fn log_camera(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    camera: &CameraPose,
) -> Result<(), RecordError> {
    set_frame_time(rec, frame);
    let translation = camera.roi_from_camera.translation.vector;
    let rotation = camera.roi_from_camera.rotation;
    rec.log(
        CAMERA_PATH,
        &rerun::Transform3D::from_translation_rotation(
            [
                translation.x as f32,
                translation.y as f32,
                translation.z as f32,
            ],
            rerun::Quaternion::from_xyzw([
                rotation.i as f32,
                rotation.j as f32,
                rotation.k as f32,
                rotation.w as f32,
            ]),
        ),
    )?;
    if let Some(pinhole) = &camera.intrinsics {
        rec.log(
            CAMERA_IMAGE_PATH,
            &rerun::Pinhole::from_focal_length_and_resolution(
                [pinhole.fx as f32, pinhole.fy as f32],
                [pinhole.width as f32, pinhole.height as f32],
            )
            .with_principal_point([pinhole.cx as f32, pinhole.cy as f32])
            .with_image_plane_distance(0.05),
        )?;
    }
    Ok(())
}
