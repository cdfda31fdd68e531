//! What a depth image deprojects to, counted and bounded without building the cloud (`info`
//! counts every frame of a bag): from depths in metres, or straight from a 16-bit image's
//! millimetres, which are never turned into metres pixel by pixel.
//!
//! A point's `x` is `column * z` and its `y` is `row * z`, each a rounded product that never
//! decreases in `z` for a factor `>= 0` and never increases for a factor `< 0`; and metres
//! from millimetres never decrease as the millimetres grow. So the bounds follow from each
//! column's and each row's nearest and farthest depth, which are gathered lane by lane
//! without a branch per pixel, and only those few are turned into metres.

use super::deproject::{DeprojectError, DepthImage, Intrinsics, check, millimetres_to_metres};
use crate::model::lanes::{higher, lower};

/// What [`summarize`] counts of a depth image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthSummary {
    /// Pixels with a depth (a finite point).
    pub finite: usize,
    /// `(min, max)` of their points.
    pub bounds: Option<([f32; 3], [f32; 3])>,
}

/// The points [`super::deproject::deproject`] makes of `depth`, in the camera's optical
/// frame, counted and bounded.
pub fn summarize(
    depth: &DepthImage,
    intrinsics: &Intrinsics,
) -> Result<DepthSummary, DeprojectError> {
    summarize_samples((depth.width, depth.height), &depth.depth_m, intrinsics)
}

/// [`summarize`] of a 16-bit depth image of `size` (width, height) in millimetres, 0 for no
/// return: what its depths in metres would give, to the bit.
pub fn summarize_millimetres(
    size: (u32, u32),
    depth_mm: &[u16],
    intrinsics: &Intrinsics,
) -> Result<DepthSummary, DeprojectError> {
    summarize_samples(size, depth_mm, intrinsics)
}

/// A depth sample as an image holds it, and how a row of them is gathered.
trait Sample: Copy {
    /// What each column's nearest and farthest start as, before any return.
    const NONE_NEAR: Self;
    const NONE_FAR: Self;
    /// The row's number of returns and their nearest and farthest in metres (`None`
    /// without a return); each column's nearest and farthest updated.
    fn row(row: &[Self], column_near: &mut [Self], column_far: &mut [Self]) -> RowDepths;
    /// A column's nearest and farthest in metres, when it had a return.
    fn column(near: Self, far: Self) -> Option<(f32, f32)>;
}

/// The returns of one row.
struct RowDepths {
    count: usize,
    range: Option<(f32, f32)>,
}

/// Metres: a return is `> 0` and finite; no return stands in as +inf for the nearest and
/// -inf for the farthest.
impl Sample for f32 {
    const NONE_NEAR: f32 = f32::INFINITY;
    const NONE_FAR: f32 = f32::NEG_INFINITY;

    fn row(row: &[f32], column_near: &mut [f32], column_far: &mut [f32]) -> RowDepths {
        const LANES: usize = 8;
        let mut count = [0u32; LANES];
        let mut near = [f32::INFINITY; LANES];
        let mut far = [f32::NEG_INFINITY; LANES];
        let mut depths = row.chunks_exact(LANES);
        let mut nears = column_near.chunks_exact_mut(LANES);
        let mut fars = column_far.chunks_exact_mut(LANES);
        // The lanes are written out, with value-taking helpers (`minps`/`maxps` lanes), so that
        // they vectorize.
        for ((z, column_near), column_far) in (&mut depths).zip(&mut nears).zip(&mut fars) {
            for lane in 0..LANES {
                let z = z[lane];
                let returned = (z > 0.0) & (z < f32::INFINITY);
                count[lane] += u32::from(returned);
                let as_near = if returned { z } else { f32::INFINITY };
                let as_far = if returned { z } else { f32::NEG_INFINITY };
                near[lane] = lower(as_near, near[lane]);
                far[lane] = higher(as_far, far[lane]);
                column_near[lane] = lower(as_near, column_near[lane]);
                column_far[lane] = higher(as_far, column_far[lane]);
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
        let count = count.iter().map(|&c| c as usize).sum();
        RowDepths {
            count,
            range: (count > 0).then(|| {
                (
                    near.iter().copied().fold(f32::INFINITY, f32::min),
                    far.iter().copied().fold(f32::NEG_INFINITY, f32::max),
                )
            }),
        }
    }

    fn column(near: f32, far: f32) -> Option<(f32, f32)> {
        (near <= far).then_some((near, far))
    }
}

/// Millimetres: a return is not 0. The nearest is kept as millimetres - 1, wrapping, so that
/// no return is the largest (65535) and needs no select: a plain unsigned min and max per
/// lane. A column's farthest is 0 until it has a return.
impl Sample for u16 {
    const NONE_NEAR: u16 = u16::MAX;
    const NONE_FAR: u16 = 0;

    fn row(row: &[u16], column_near: &mut [u16], column_far: &mut [u16]) -> RowDepths {
        const LANES: usize = 16;
        let mut count = [0u32; LANES];
        let mut near = [u16::MAX; LANES];
        let mut far = [0u16; LANES];
        let mut depths = row.chunks_exact(LANES);
        let mut nears = column_near.chunks_exact_mut(LANES);
        let mut fars = column_far.chunks_exact_mut(LANES);
        for ((depth, column_near), column_far) in (&mut depths).zip(&mut nears).zip(&mut fars) {
            for lane in 0..LANES {
                let depth = depth[lane];
                let near_key = depth.wrapping_sub(1);
                count[lane] += u32::from(depth != 0);
                near[lane] = near[lane].min(near_key);
                far[lane] = far[lane].max(depth);
                column_near[lane] = column_near[lane].min(near_key);
                column_far[lane] = column_far[lane].max(depth);
            }
        }
        let done = row.len() - depths.remainder().len();
        for (offset, &depth) in depths.remainder().iter().enumerate() {
            let near_key = depth.wrapping_sub(1);
            count[0] += u32::from(depth != 0);
            near[0] = near[0].min(near_key);
            far[0] = far[0].max(depth);
            let column = done + offset;
            column_near[column] = column_near[column].min(near_key);
            column_far[column] = column_far[column].max(depth);
        }
        let near_key = near.iter().copied().fold(u16::MAX, u16::min);
        let far = far.iter().copied().fold(0, u16::max);
        RowDepths {
            count: count.iter().map(|&c| c as usize).sum(),
            range: u16::column(near_key, far),
        }
    }

    fn column(near_key: u16, far: u16) -> Option<(f32, f32)> {
        (far > 0).then(|| {
            (
                millimetres_to_metres(near_key.wrapping_add(1)),
                millimetres_to_metres(far),
            )
        })
    }
}

fn summarize_samples<T: Sample>(
    (width, height): (u32, u32),
    samples: &[T],
    intrinsics: &Intrinsics,
) -> Result<DepthSummary, DeprojectError> {
    check((width, height), intrinsics)?;
    let Intrinsics { fx, fy, cx, cy, .. } = *intrinsics;
    let width = width as usize;
    let mut by_column_near = vec![T::NONE_NEAR; width];
    let mut by_column_far = vec![T::NONE_FAR; width];
    let mut finite = 0usize;
    let (mut low, mut high) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    let rows = samples
        .chunks_exact(width.max(1))
        .take(height as usize)
        .enumerate();
    for (v, row) in rows {
        let row_depths = T::row(row, &mut by_column_near, &mut by_column_far);
        finite += row_depths.count;
        if let Some((near, far)) = row_depths.range {
            let by_row = ((v as f64 - cy) / fy) as f32;
            let (y_low, y_high) = scaled_range(by_row, near, far);
            low[1] = low[1].min(y_low);
            high[1] = high[1].max(y_high);
            low[2] = low[2].min(near);
            high[2] = high[2].max(far);
        }
    }
    for (u, (&near, &far)) in by_column_near.iter().zip(&by_column_far).enumerate() {
        if let Some((near, far)) = T::column(near, far) {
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

/// `(min, max)` of `factor * z` for `z` in `[near, far]`.
fn scaled_range(factor: f32, near: f32, far: f32) -> (f32, f32) {
    let (at_near, at_far) = (factor * near, factor * far);
    if factor >= 0.0 {
        (at_near, at_far)
    } else {
        (at_far, at_near)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::deproject::deproject;
    use crate::perception::deproject::tests::D435;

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

    proptest::proptest! {
        /// Millimetres, 65535 and 0 among them, summarized as they are: what their depths in
        /// metres give, and so the bounds of the cloud they deproject to.
        #[test]
        fn millimetres_summarize_as_their_metres(
            depth_mm in proptest::collection::vec(
                proptest::prop_oneof![
                    6 => 1u16..5000,
                    2 => proptest::strategy::Just(0u16),
                    1 => proptest::strategy::Just(u16::MAX),
                    1 => proptest::num::u16::ANY,
                ],
                21 * 3,
            )
        ) {
            let intrinsics = Intrinsics { width: 21, height: 3, cx: 10.4, cy: 1.2, ..D435 };
            let depth = DepthImage {
                width: 21,
                height: 3,
                depth_m: depth_mm.iter().map(|&raw| millimetres_to_metres(raw)).collect(),
            };
            let in_millimetres = summarize_millimetres((21, 3), &depth_mm, &intrinsics)
                .expect("summarizes");
            proptest::prop_assert_eq!(
                in_millimetres,
                summarize(&depth, &intrinsics).expect("summarizes")
            );
            let cloud = deproject(&depth, &intrinsics, None).expect("deprojects");
            proptest::prop_assert_eq!(in_millimetres.bounds, cloud.bounds());
            proptest::prop_assert_eq!(in_millimetres.finite, cloud.finite_count());
        }
    }
}
