//! Extrinsics: the rigid transform `roi_from_camera` that brings a sensor-frame cloud (a
//! RealSense optical frame: x right, y down, z forward) into the RoI frame; the RoI frame of a
//! robot's TF frame read as REP 103; and a detector's turned box as an RoI-axis-aligned one.

use crate::model::{Cloud, TargetBox};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// `roi_from_frame` for a robot frame read as REP 103 (x forward, y left, z up, the robot
/// facing the plants along +x): `x_roi = -y_F`, `y_roi = x_F`, `z_roi = z_F`, same origin.
pub fn roi_from_rep103_frame() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
    )
}

/// The RoI-axis-aligned box that holds a box of `size` centred at `center` and turned by
/// `orientation` (`[x, y, z, w]`), both in a frame that `roi_from_box_frame` maps into the
/// RoI frame. A zero quaternion (detectors that leave the orientation unset) is no rotation.
/// `None` when the size is not positive or a value is not finite.
pub fn box_in_roi(
    roi_from_box_frame: &Isometry3<f64>,
    center: [f64; 3],
    orientation: [f64; 4],
    size: [f64; 3],
) -> Option<TargetBox> {
    let [x, y, z, w] = orientation;
    let quaternion = Quaternion::new(w, x, y, z);
    let turn = if quaternion.norm() > 1e-9 {
        UnitQuaternion::from_quaternion(quaternion)
    } else {
        UnitQuaternion::identity()
    };
    let rotation = roi_from_box_frame.rotation * turn;
    let half = rotation.to_rotation_matrix().matrix().abs() * (Vector3::from(size) / 2.0);
    let center = roi_from_box_frame * Point3::from(center);
    TargetBox::new(
        [center.x, center.y, center.z],
        [2.0 * half.x, 2.0 * half.y, 2.0 * half.z],
    )
    .ok()
}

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

/// The cloud in the RoI frame: every point mapped by `roi_from_camera` (NaN stays NaN);
/// colours and organization are kept.
pub fn transform_cloud(roi_from_camera: &Isometry3<f64>, cloud_in_camera: &Cloud) -> Cloud {
    let mut cloud = cloud_in_camera.clone();
    transform_cloud_in_place(roi_from_camera, &mut cloud);
    cloud
}

/// [`transform_cloud`] without a copy: the cloud's positions are moved where they are.
pub fn transform_cloud_in_place(roi_from_camera: &Isometry3<f64>, cloud: &mut Cloud) {
    let rotation = roi_from_camera.rotation.to_rotation_matrix();
    let r = rotation.matrix();
    let t = roi_from_camera.translation.vector;
    for position in &mut cloud.positions {
        let [x, y, z] = position.map(f64::from);
        *position = [
            (r[(0, 0)] * x + r[(0, 1)] * y + r[(0, 2)] * z + t.x) as f32,
            (r[(1, 0)] * x + r[(1, 1)] * y + r[(1, 2)] * z + t.y) as f32,
            (r[(2, 0)] * x + r[(2, 1)] * y + r[(2, 2)] * z + t.z) as f32,
        ];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transform for a camera at `translation` whose optical axis (z) looks along the RoI
    /// frame's +y, with image x to the right (+x) and image y down (−z): the usual mounting for
    /// picking from the front.
    fn optical_frame_looking_rear(translation: [f64; 3]) -> Isometry3<f64> {
        // Camera x -> RoI x, camera y -> RoI -z, camera z -> RoI y: a rotation of -90° about x.
        roi_from_camera_pose(translation, -std::f64::consts::FRAC_PI_2, 0.0, 0.0)
    }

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
    fn rep103_puts_forward_on_y_and_left_on_minus_x() {
        let roi_from_base = roi_from_rep103_frame();
        let forward = roi_from_base * Point3::new(1.0, 0.0, 0.0);
        let left = roi_from_base * Point3::new(0.0, 1.0, 0.0);
        let up = roi_from_base * Point3::new(0.0, 0.0, 1.0);
        assert!((forward - Point3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((left - Point3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((up - Point3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn a_turned_box_is_held_by_its_axis_aligned_box() {
        let quarter = std::f64::consts::FRAC_PI_4;
        let [x, y, z, w] = [0.0, 0.0, (quarter / 2.0).sin(), (quarter / 2.0).cos()];
        let held = box_in_roi(
            &Isometry3::identity(),
            [1.0, 2.0, 3.0],
            [x, y, z, w],
            [2.0, 2.0, 1.0],
        )
        .expect("a box");
        let diagonal = 2.0 * std::f64::consts::SQRT_2;
        assert!((held.size.x - diagonal).abs() < 1e-9 && (held.size.y - diagonal).abs() < 1e-9);
        assert!((held.size.z - 1.0).abs() < 1e-9);
        assert_eq!(held.center, Point3::new(1.0, 2.0, 3.0));
        let unset =
            box_in_roi(&Isometry3::identity(), [0.0; 3], [0.0; 4], [1.0; 3]).expect("a box");
        assert!(
            (unset.size.x - 1.0).abs() < 1e-12,
            "a zero quaternion is no rotation"
        );
        assert!(box_in_roi(&Isometry3::identity(), [0.0; 3], [0.0; 4], [0.0; 3]).is_none());
    }

    #[test]
    fn pose_round_trips_through_its_inverse() {
        let roi_from_camera = roi_from_camera_pose([0.1, -0.2, 0.3], 0.1, -0.4, 1.2);
        let p = Point3::new(0.5, -0.25, 2.0);
        let back = roi_from_camera.inverse() * (roi_from_camera * p);
        assert!((back - p).norm() < 1e-12);
    }
}
