//! Deprojection: a depth image and its pinhole intrinsics into an organized cloud in the
//! camera's optical frame (x right, y down, z forward), coloured by the colour image aligned
//! to it. Pixel column `u` and row `v` (integers from 0) with depth `z` give
//! `((u - cx) z / fx, (v - cy) z / fy, z)`; no return (0 or NaN) gives a NaN point.

use crate::model::Cloud;
use nalgebra::Isometry3;

/// A depth image in metres, row-major, NaN where the sensor had no return.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub depth_m: Vec<f32>,
}

/// Millimetres from a 16-bit depth image (`16UC1`): 0 is no return, NaN.
pub fn millimetres_to_metres(raw: u16) -> f32 {
    if raw == 0 {
        f32::NAN
    } else {
        f32::from(raw) / 1000.0
    }
}

/// An 8-bit RGB image, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourImage {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[u8; 3]>,
}

/// Pinhole intrinsics: `K = [fx 0 cx; 0 fy cy; 0 0 1]`, for an image of `width` x `height`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

/// Why a depth image cannot be deprojected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DeprojectError {
    #[error(
        "the depth image is {image_width}x{image_height} but camera_info is {info_width}x{info_height}"
    )]
    SizeMismatch {
        image_width: u32,
        image_height: u32,
        info_width: u32,
        info_height: u32,
    },
    #[error("camera_info's focal lengths must be positive and finite (fx {fx}, fy {fy})")]
    BadFocalLength { fx: String, fy: String },
}

/// The organized cloud of `depth` (in its optical frame), coloured by `colour` when that is
/// the same size (an image aligned to the depth); otherwise uncoloured.
pub fn deproject(
    depth: &DepthImage,
    intrinsics: &Intrinsics,
    colour: Option<ColourImage>,
) -> Result<Cloud, DeprojectError> {
    deproject_into(depth, intrinsics, colour, &Isometry3::identity())
}

/// The image and the camera_info agree on the size, and the focal lengths are usable.
pub(super) fn check(
    (width, height): (u32, u32),
    intrinsics: &Intrinsics,
) -> Result<(), DeprojectError> {
    if (width, height) != (intrinsics.width, intrinsics.height) {
        return Err(DeprojectError::SizeMismatch {
            image_width: width,
            image_height: height,
            info_width: intrinsics.width,
            info_height: intrinsics.height,
        });
    }
    let Intrinsics { fx, fy, cx, cy, .. } = *intrinsics;
    let valid = |f: f64| f.is_finite() && f > 0.0;
    if !valid(fx) || !valid(fy) || !cx.is_finite() || !cy.is_finite() {
        return Err(DeprojectError::BadFocalLength {
            fx: fx.to_string(),
            fy: fy.to_string(),
        });
    }
    Ok(())
}

/// [`deproject`], each point moved by `target_from_camera` in the same pass: with `d(u, v) =
/// R ((u - cx) / fx, (v - cy) / fy, 1)` the point is `z d(u, v) + t`, so a pixel costs six
/// multiply-adds (the directions are summed per column and per row once).
pub fn deproject_into(
    depth: &DepthImage,
    intrinsics: &Intrinsics,
    colour: Option<ColourImage>,
    target_from_camera: &Isometry3<f64>,
) -> Result<Cloud, DeprojectError> {
    check((depth.width, depth.height), intrinsics)?;
    let Intrinsics { fx, fy, cx, cy, .. } = *intrinsics;
    let rotation = target_from_camera.rotation.to_rotation_matrix();
    let r = rotation.matrix();
    let t = target_from_camera.translation.vector;
    let translation = [t.x as f32, t.y as f32, t.z as f32];
    let width = depth.width as usize;
    // Per column, R's first column times (u - cx) / fx; per row, R's second column times
    // (v - cy) / fy plus its third column.
    let by_column: Vec<[f32; 3]> = (0..width)
        .map(|u| {
            let x = (u as f64 - cx) / fx;
            [
                (r[(0, 0)] * x) as f32,
                (r[(1, 0)] * x) as f32,
                (r[(2, 0)] * x) as f32,
            ]
        })
        .collect();
    let mut positions = Vec::with_capacity(depth.depth_m.len());
    for (v, row) in depth.depth_m.chunks_exact(width.max(1)).enumerate() {
        let y = (v as f64 - cy) / fy;
        let by_row = [
            (r[(0, 1)] * y + r[(0, 2)]) as f32,
            (r[(1, 1)] * y + r[(1, 2)]) as f32,
            (r[(2, 1)] * y + r[(2, 2)]) as f32,
        ];
        positions.extend(row.iter().zip(&by_column).map(|(&z, column)| {
            if z > 0.0 && z.is_finite() {
                // Plain multiply and add: without the fma target feature, mul_add is a
                // library call.
                [
                    (column[0] + by_row[0]) * z + translation[0],
                    (column[1] + by_row[1]) * z + translation[1],
                    (column[2] + by_row[2]) * z + translation[2],
                ]
            } else {
                [f32::NAN; 3]
            }
        }));
    }
    Ok(organized_cloud(depth, positions, colour))
}

/// The cloud of `depth`'s grid from its deprojected `positions`, coloured by `colour` when it
/// is an image of the same size (aligned to the depth).
pub fn organized_cloud(
    depth: &DepthImage,
    positions: Vec<[f32; 3]>,
    colour: Option<ColourImage>,
) -> Cloud {
    let colours = colour
        .filter(|c| (c.width, c.height) == (depth.width, depth.height))
        .map(|c| c.rgb);
    Cloud {
        positions,
        colours,
        organized: Some((depth.width, depth.height)),
        frame_id: String::new(),
        timestamp_ns: None,
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A D435's colour pinhole, on a 4 x 2 image.
    pub(in crate::perception) const D435: Intrinsics = Intrinsics {
        fx: 608.9,
        fy: 608.6,
        cx: 424.3,
        cy: 243.1,
        width: 4,
        height: 2,
    };

    #[test]
    fn pixels_go_through_the_pinhole_and_no_return_is_nan() {
        let depth = DepthImage {
            width: 4,
            height: 2,
            depth_m: vec![0.5, 0.0, f32::NAN, 1.0, 0.25, 0.25, 0.25, 0.25],
        };
        let cloud = deproject(&depth, &D435, None).expect("deprojects");
        assert_eq!(cloud.organized, Some((4, 2)));
        let expected_x = ((0.0 - 424.3) * 0.5 / 608.9) as f32;
        let expected_y = ((0.0 - 243.1) * 0.5 / 608.6) as f32;
        assert!((cloud.positions[0][0] - expected_x).abs() < 1e-6);
        assert!((cloud.positions[0][1] - expected_y).abs() < 1e-6);
        assert_eq!(cloud.positions[0][2], 0.5);
        assert!(cloud.positions[1][0].is_nan() && cloud.positions[2][2].is_nan());
        let expected_x = ((1.0 - 424.3) * 0.25 / 608.9) as f32;
        let expected_y = ((1.0 - 243.1) * 0.25 / 608.6) as f32;
        assert!((cloud.positions[5][0] - expected_x).abs() < 1e-6);
        assert!((cloud.positions[5][1] - expected_y).abs() < 1e-6);
    }

    #[test]
    fn deprojecting_into_a_frame_is_deprojecting_then_moving() {
        use crate::perception::extrinsics::{roi_from_camera_pose, transform_cloud};
        let depth = DepthImage {
            width: 4,
            height: 2,
            depth_m: vec![0.5, 0.0, 0.31, 1.0, 0.25, 0.7, f32::NAN, 0.4],
        };
        let roi_from_camera = roi_from_camera_pose([0.1, -0.25, -0.1], -1.19, 0.2, 0.3);
        let direct = deproject_into(&depth, &D435, None, &roi_from_camera).expect("ok");
        let moved = transform_cloud(
            &roi_from_camera,
            &deproject(&depth, &D435, None).expect("ok"),
        );
        for (a, b) in direct.positions.iter().zip(&moved.positions) {
            for axis in 0..3 {
                assert!(
                    (a[axis] - b[axis]).abs() < 1e-6 || (a[axis].is_nan() && b[axis].is_nan()),
                    "{a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn a_colour_image_of_another_size_is_not_used() {
        let depth = DepthImage {
            width: 4,
            height: 2,
            depth_m: vec![1.0; 8],
        };
        let same = ColourImage {
            width: 4,
            height: 2,
            rgb: vec![[1, 2, 3]; 8],
        };
        let other = ColourImage {
            width: 2,
            height: 2,
            rgb: vec![[1, 2, 3]; 4],
        };
        assert!(
            deproject(&depth, &D435, Some(same))
                .expect("ok")
                .colours
                .is_some()
        );
        assert!(
            deproject(&depth, &D435, Some(other))
                .expect("ok")
                .colours
                .is_none()
        );
        let wrong = Intrinsics { width: 8, ..D435 };
        assert!(deproject(&depth, &wrong, None).is_err());
        let flat = Intrinsics { fx: 0.0, ..D435 };
        assert!(deproject(&depth, &flat, None).is_err());
    }
}
