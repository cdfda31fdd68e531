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

/// What a depth image deprojects to, in the camera's optical frame, counted and bounded
/// without building the cloud: the points with a depth, and their `(min, max)`. The bounds
/// are those of the points [`deproject`] computes.
///
/// A point's `x` is `column * z` and its `y` is `row * z`, each a rounded product that
/// never decreases in `z` for a factor `>= 0` and never increases for a factor `< 0`. So the
/// bounds follow from each column's and each row's nearest and farthest depth, which are
/// gathered lane by lane without a branch per pixel (`info` counts every frame of a bag).
pub fn summarize(
    depth: &DepthImage,
    intrinsics: &Intrinsics,
) -> Result<DepthSummary, DeprojectError> {
    check(depth, intrinsics)?;
    let Intrinsics { fx, fy, cx, cy, .. } = *intrinsics;
    let width = depth.width as usize;
    let mut by_column_near = vec![f32::INFINITY; width];
    let mut by_column_far = vec![f32::NEG_INFINITY; width];
    let mut finite = 0usize;
    let (mut low, mut high) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for (v, row) in depth.depth_m.chunks_exact(width.max(1)).enumerate() {
        let row_depths = depth_range(row, &mut by_column_near, &mut by_column_far);
        finite += row_depths.count;
        if row_depths.count > 0 {
            let by_row = ((v as f64 - cy) / fy) as f32;
            let (y_low, y_high) = scaled_range(by_row, row_depths.near, row_depths.far);
            low[1] = low[1].min(y_low);
            high[1] = high[1].max(y_high);
            low[2] = low[2].min(row_depths.near);
            high[2] = high[2].max(row_depths.far);
        }
    }
    for (u, (&near, &far)) in by_column_near.iter().zip(&by_column_far).enumerate() {
        if near <= far {
            let by_column = ((u as f64 - cx) / fx) as f32;
            let (x_low, x_high) = scaled_range(by_column, near, far);
            low[0] = low[0].min(x_low);
            high[0] = high[0].max(x_high);
        }
    }
    Ok(DepthSummary {
        finite,
        bounds: (finite > 0).then_some((low, high)),
    })
}

/// The depths of one row with a return (`> 0` and finite).
struct DepthRange {
    count: usize,
    near: f32,
    far: f32,
}

/// One row's [`DepthRange`], and each column's nearest and farthest depth so far updated.
fn depth_range(row: &[f32], column_near: &mut [f32], column_far: &mut [f32]) -> DepthRange {
    const LANES: usize = 8;
    let mut count = [0u32; LANES];
    let mut near = [f32::INFINITY; LANES];
    let mut far = [f32::NEG_INFINITY; LANES];
    let mut depths = row.chunks_exact(LANES);
    let mut nears = column_near.chunks_exact_mut(LANES);
    let mut fars = column_far.chunks_exact_mut(LANES);
    // A pixel without a return stands in as +inf for the nearest and -inf for the farthest.
    // The lanes are written out, without a helper taking `&mut`, so that they vectorize.
    for ((z, column_near), column_far) in (&mut depths).zip(&mut nears).zip(&mut fars) {
        for lane in 0..LANES {
            let z = z[lane];
            let returned = (z > 0.0) & (z < f32::INFINITY);
            count[lane] += u32::from(returned);
            let as_near = if returned { z } else { f32::INFINITY };
            let as_far = if returned { z } else { f32::NEG_INFINITY };
            near[lane] = if as_near < near[lane] {
                as_near
            } else {
                near[lane]
            };
            far[lane] = if as_far > far[lane] {
                as_far
            } else {
                far[lane]
            };
            column_near[lane] = if as_near < column_near[lane] {
                as_near
            } else {
                column_near[lane]
            };
            column_far[lane] = if as_far > column_far[lane] {
                as_far
            } else {
                column_far[lane]
            };
        }
    }
    let done = row.len() - depths.remainder().len();
    for (offset, &z) in depths.remainder().iter().enumerate() {
        if z > 0.0 && z < f32::INFINITY {
            count[0] += 1;
            near[0] = near[0].min(z);
            far[0] = far[0].max(z);
            let column = done + offset;
            column_near[column] = column_near[column].min(z);
            column_far[column] = column_far[column].max(z);
        }
    }
    DepthRange {
        count: count.iter().map(|&c| c as usize).sum(),
        near: near.iter().copied().fold(f32::INFINITY, f32::min),
        far: far.iter().copied().fold(f32::NEG_INFINITY, f32::max),
    }
}

/// `(min, max)` of `factor * z` for `z` in `[near, far]`.
fn scaled_range(factor: f32, near: f32, far: f32) -> (f32, f32) {
    let (at_near, at_far) = (factor * near, factor * far);
    if factor >= 0.0 {
        (at_near, at_far)
    } else {
        (at_far, at_near)
    }
}

/// What [`summarize`] counts of a depth image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthSummary {
    /// Pixels with a depth (a finite point).
    pub finite: usize,
    /// `(min, max)` of their points.
    pub bounds: Option<([f32; 3], [f32; 3])>,
}

/// The image and the camera_info agree on the size, and the focal lengths are usable.
fn check(depth: &DepthImage, intrinsics: &Intrinsics) -> Result<(), DeprojectError> {
    if (depth.width, depth.height) != (intrinsics.width, intrinsics.height) {
        return Err(DeprojectError::SizeMismatch {
            image_width: depth.width,
            image_height: depth.height,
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
    check(depth, intrinsics)?;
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
    let colours = colour
        .filter(|c| (c.width, c.height) == (depth.width, depth.height))
        .map(|c| c.rgb);
    Ok(Cloud {
        positions,
        colours,
        organized: Some((depth.width, depth.height)),
        frame_id: String::new(),
        timestamp_ns: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const D435: Intrinsics = Intrinsics {
        fx: 608.9,
        fy: 608.6,
        cx: 424.3,
        cy: 243.1,
        width: 4,
        height: 2,
    };

    #[test]
    fn a_summary_counts_and_bounds_the_points_deproject_makes() {
        let depth = DepthImage {
            width: 4,
            height: 2,
            depth_m: vec![0.5, 0.0, f32::NAN, 1.0, 0.25, 0.3, -1.0, 0.75],
        };
        let cloud = deproject(&depth, &D435, None).expect("deprojects");
        let summary = summarize(&depth, &D435).expect("summarizes");
        assert_eq!(summary.finite, cloud.finite_count());
        assert_eq!(
            summary.finite, 5,
            "no return, NaN and a negative depth are no point"
        );
        assert_eq!(summary.bounds, cloud.bounds());
        let empty = DepthImage {
            depth_m: vec![0.0; 8],
            ..depth.clone()
        };
        assert_eq!(summarize(&empty, &D435).expect("summarizes").bounds, None);
        let wrong_size = Intrinsics { width: 5, ..D435 };
        assert!(summarize(&depth, &wrong_size).is_err());
    }

    proptest::proptest! {
        /// Wide enough for whole lanes and a remainder, columns and rows on both sides of
        /// the principal point: the summary is what the cloud deproject makes holds.
        #[test]
        fn a_summary_of_any_image_is_the_bounds_of_its_cloud(
            depth_m in proptest::collection::vec(
                proptest::prop_oneof![
                    6 => 0.05f32..4.0,
                    1 => proptest::strategy::Just(0.0f32),
                    1 => proptest::strategy::Just(f32::NAN),
                    1 => proptest::strategy::Just(f32::INFINITY),
                    1 => -1.0f32..0.0,
                ],
                21 * 3,
            )
        ) {
            let intrinsics = Intrinsics { width: 21, height: 3, cx: 10.4, cy: 1.2, ..D435 };
            let depth = DepthImage { width: 21, height: 3, depth_m };
            let cloud = deproject(&depth, &intrinsics, None).expect("deprojects");
            let summary = summarize(&depth, &intrinsics).expect("summarizes");
            proptest::prop_assert_eq!(summary.finite, cloud.finite_count());
            proptest::prop_assert_eq!(summary.bounds, cloud.bounds());
        }
    }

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
