//! Extrinsics: the rigid transform `roi_from_camera` that brings a sensor-frame cloud (a
//! RealSense optical frame: x right, y down, z forward) into the RoI frame.

use crate::model::Cloud;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

/// `roi_from_camera` from the camera's pose in the RoI frame: its position, and roll, pitch
/// and yaw in radians (rotations about x, then y, then z of the RoI frame).
pub fn roi_from_camera_pose(
    translation: [f64; 3],
    roll: f64,
    pitch: f64,
    yaw: f64,
) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(translation),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

/// The transform for a camera at `translation` whose optical axis (z) looks along the RoI
/// frame's +y, with image x to the right (+x) and image y down (−z): the usual mounting for
/// picking from the front.
pub fn optical_frame_looking_rear(translation: [f64; 3]) -> Isometry3<f64> {
    // Camera x -> RoI x, camera y -> RoI -z, camera z -> RoI y: a rotation of -90° about x.
    roi_from_camera_pose(translation, -std::f64::consts::FRAC_PI_2, 0.0, 0.0)
}

/// The cloud in the RoI frame: every point mapped by `roi_from_camera` (NaN stays NaN);
/// colours and organization are kept.
pub fn transform_cloud(roi_from_camera: &Isometry3<f64>, cloud_in_camera: &Cloud) -> Cloud {
    let positions = cloud_in_camera
        .positions
        .iter()
        .map(|p| {
            let point_in_camera = Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            let point_in_roi = roi_from_camera * point_in_camera;
            [
                point_in_roi.x as f32,
                point_in_roi.y as f32,
                point_in_roi.z as f32,
            ]
        })
        .collect();
    Cloud {
        positions,
        ..cloud_in_camera.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optical_axes_map_to_the_roi_frame() {
        let roi_from_camera = optical_frame_looking_rear([0.0, -0.3, 0.1]);
        let cloud = Cloud {
            positions: vec![
                [0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [f32::NAN; 3],
            ],
            ..Cloud::default()
        };
        let moved = transform_cloud(&roi_from_camera, &cloud);
        let close = |a: [f32; 3], b: [f32; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-6);
        assert!(
            close(moved.positions[0], [0.0, 0.7, 0.1]),
            "forward is +y: {:?}",
            moved.positions[0]
        );
        assert!(
            close(moved.positions[1], [1.0, -0.3, 0.1]),
            "right stays +x"
        );
        assert!(
            close(moved.positions[2], [0.0, -0.3, -0.9]),
            "image down is -z"
        );
        assert!(moved.positions[3][0].is_nan());
    }

    #[test]
    fn pose_round_trips_through_its_inverse() {
        let roi_from_camera = roi_from_camera_pose([0.1, -0.2, 0.3], 0.1, -0.4, 1.2);
        let p = Point3::new(0.5, -0.25, 2.0);
        let back = roi_from_camera.inverse() * (roi_from_camera * p);
        assert!((back - p).norm() < 1e-12);
    }
}
