//! The arm's executed path: where the gripper frame's origin was in the RoI frame at every
//! `/tf` sample of its chain, and how far it strayed from a plan in each stage. Only the
//! part of the path inside the target's RoI (the 36 blocks' extent) is compared, since the
//! approach and the retreat are no part of the plan; each executed point is matched to the
//! nearest segment of the planned path and counts for that segment's stage.

use crate::perception::tf::{TfBuffer, TfError};
use crate::planner::{Plan, Stage};
use crate::roi::Roi;
use nalgebra::{Isometry3, Point3};

/// `roi_from_frame` for a TF frame at a stamp (the input's placement).
pub type RoiFrom<'r> = dyn Fn(&TfBuffer, &str, u64) -> Result<Isometry3<f64>, TfError> + 'r;

/// Why there is no executed path.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ExecutedPathError {
    /// The gripper frame has no `/tf` sample in its chain.
    #[error("the gripper frame {gripper_frame} does not move on /tf (the TF tree has {tree})")]
    DoesNotMove { gripper_frame: String, tree: String },
    /// No sample of the chain could be looked up (the first lookup's error).
    #[error(transparent)]
    Tf(#[from] TfError),
}

/// The gripper frame's origin in the RoI frame at each `/tf` sample of its chain (stamps at
/// which some other link of the chain cannot be looked up are left out).
pub fn executed_path(
    tf: &TfBuffer,
    gripper_frame: &str,
    roi_from: &RoiFrom<'_>,
) -> Result<Vec<(u64, Point3<f64>)>, ExecutedPathError> {
    let stamps = tf.sample_stamps(gripper_frame);
    if stamps.is_empty() {
        return Err(ExecutedPathError::DoesNotMove {
            gripper_frame: gripper_frame.to_owned(),
            tree: tf.tree_text(),
        });
    }
    let mut first_error = None;
    let mut path = Vec::with_capacity(stamps.len());
    for stamp in stamps {
        match roi_from(tf, gripper_frame, stamp) {
            Ok(roi_from_gripper) => {
                path.push((stamp, Point3::from(roi_from_gripper.translation.vector)));
            }
            Err(error) => {
                first_error.get_or_insert(error);
            }
        }
    }
    match (path.is_empty(), first_error) {
        (true, Some(error)) => Err(error.into()),
        _ => Ok(path),
    }
}

/// The distance from `point` to the segment `a`-`b`.
fn distance_to_segment(point: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let along = b - a;
    let length_squared = along.norm_squared();
    let share = if length_squared > 0.0 {
        ((point - a).dot(&along) / length_squared).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (point - (a + along * share)).norm()
}

/// Per stage (1, 2, 3), the largest distance from a point of `executed` inside `roi` to the
/// planned path, for the points nearest that stage's segments (`None`: no such point).
pub fn largest_deviation(roi: &Roi, plan: &Plan, executed: &[Point3<f64>]) -> [Option<f64>; 3] {
    let (min, max) = roi.blocks().fold(
        (
            Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY),
            Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(min, max), block| (min.inf(&block.min), max.sup(&block.max)),
    );
    let inside = |p: &Point3<f64>| (0..3).all(|axis| p[axis] >= min[axis] && p[axis] <= max[axis]);
    let segments: Vec<(Stage, Point3<f64>, Point3<f64>)> = plan
        .waypoints
        .windows(2)
        .map(|pair| (pair[1].stage, pair[0].position, pair[1].position))
        .collect();
    let mut largest = [None; 3];
    for point in executed.iter().filter(|p| inside(p)) {
        let nearest = segments
            .iter()
            .map(|(stage, a, b)| (*stage, distance_to_segment(point, a, b)))
            .min_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((stage, distance)) = nearest {
            let slot: &mut Option<f64> = &mut largest[stage.index()];
            *slot = Some(slot.map_or(distance, |d: f64| d.max(distance)));
        }
    }
    largest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_counts_for_its_nearest_segment() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(0.0, 0.0, 1.0);
        assert!((distance_to_segment(&Point3::new(0.003, 0.0, 0.5), &a, &b) - 0.003).abs() < 1e-12);
        assert!((distance_to_segment(&Point3::new(0.0, 0.0, 2.0), &a, &b) - 1.0).abs() < 1e-12);
        assert!((distance_to_segment(&Point3::new(1.0, 0.0, 0.0), &a, &a) - 1.0).abs() < 1e-12);
    }
}
