//! What the gripper touches: each finger (a segment from its tip down `finger_length`, of
//! radius `finger_radius`, standing on the circle of `gripper_radius`) swept along each
//! stage's path. An obstacle point (a point outside the target's box) within the swept
//! volume is a point that stage touches; a lateral move touches by pushing, a vertical one by
//! swallowing. At the closing pose (the end of stage 2, the fruit between the fingers),
//! obstacle points inside the fingers' cylinder (radius `gripper_radius - finger_radius`,
//! `finger_length` below the tips) are mis-capture risks.
//!
//! The model is kinematic: points do not move when touched, so every later move sees them
//! where they were. Geometry is parry's: each finger's sweep along one straight move is a
//! parallelogram (two `Triangle`s, or a `Segment` for a move along the finger), a point is
//! touched when its distance to it is at most the finger radius; the closing volume is a
//! `Cylinder`; `Aabb`s prune the points first.

use crate::model::{Params, TargetBox};
use crate::planner::Plan;
use nalgebra::{Point3, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::query::PointQuery;
use parry3d::shape::{Cylinder, Segment, Shape, Triangle};

/// How a stage touched its points.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct StageContacts {
    /// Indices of the touched points, ascending.
    pub points: Vec<usize>,
    /// Of them, first touched by a lateral move (a push) and by a vertical one (a swallow).
    pub pushed: usize,
    pub swallowed: usize,
    /// Per straight move of the stage's path, in order, the points it touched first (for
    /// stage 3: the drag, then the push back).
    pub by_move: Vec<usize>,
}

/// Every stage's contacts and the mis-capture risks at the closing pose.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Contacts {
    /// Stages 1, 2, 3.
    pub stages: [StageContacts; 3],
    /// Indices of the obstacle points inside the fingers' cylinder at the closing pose.
    pub mis_capture: Vec<usize>,
}

/// The fingers' offsets from the gripper axis, as drawn in recordings.
pub fn finger_offsets(params: &Params) -> [Vector3<f64>; 3] {
    std::array::from_fn(|finger| {
        let angle = std::f64::consts::FRAC_PI_2 + finger as f64 * std::f64::consts::TAU / 3.0;
        Vector3::new(
            params.gripper_radius * angle.cos(),
            params.gripper_radius * angle.sin(),
            0.0,
        )
    })
}

fn parry_point(p: Point3<f64>) -> parry3d::math::Point<f32> {
    parry3d::math::Point::new(p.x as f32, p.y as f32, p.z as f32)
}

/// One finger's sweep along one straight move.
struct Sweep {
    shapes: Vec<Box<dyn Shape>>,
    aabb: Aabb,
    lateral: bool,
    /// Which move of the stage's path.
    step: usize,
}

/// The parallelogram a finger's axis (tip `tip`, foot `tip - length z`) sweeps moving by
/// `step`.
fn sweep(tip: Point3<f64>, step: Vector3<f64>, length: f64, radius: f64) -> Sweep {
    let foot = tip - Vector3::new(0.0, 0.0, length);
    let (a, b) = (foot, tip);
    let (c, d) = (tip + step, foot + step);
    let horizontal = (step.x * step.x + step.y * step.y).sqrt();
    let shapes: Vec<Box<dyn Shape>> = if horizontal < 1e-9 {
        // Along the finger: the sweep is the segment its axis covers.
        let low = a.z.min(d.z);
        let high = b.z.max(c.z);
        vec![Box::new(Segment::new(
            parry_point(Point3::new(tip.x, tip.y, low)),
            parry_point(Point3::new(tip.x, tip.y, high)),
        ))]
    } else {
        vec![
            Box::new(Triangle::new(
                parry_point(a),
                parry_point(b),
                parry_point(c),
            )),
            Box::new(Triangle::new(
                parry_point(a),
                parry_point(c),
                parry_point(d),
            )),
        ]
    };
    let identity = parry3d::math::Isometry::identity();
    let aabb = shapes
        .iter()
        .map(|shape| shape.compute_aabb(&identity))
        .reduce(|one, other| one.merged(&other))
        .unwrap_or_else(Aabb::new_invalid)
        .loosened(radius as f32);
    Sweep {
        shapes,
        aabb,
        lateral: horizontal >= step.z.abs(),
        step: 0,
    }
}

fn inside_box(target: &TargetBox, p: &parry3d::math::Point<f32>) -> bool {
    target.contains(&nalgebra::Point3::new(
        f64::from(p.x),
        f64::from(p.y),
        f64::from(p.z),
    ))
}

/// The points near a target's gripper paths, kept between re-plans: a re-plan whose sweeps
/// stay within `bounds` looks at these points only.
#[derive(Clone, Debug)]
pub struct NearPoints {
    bounds: Aabb,
    indices: Vec<usize>,
}

/// How far beyond a plan's sweeps the kept points reach, so small parameter changes reuse them.
const NEAR_MARGIN: f32 = 0.05;

/// The contacts of a plan among `positions` (those `kept` by the filter, when given).
pub fn contacts(
    plan: &Plan,
    target: &TargetBox,
    positions: &[[f32; 3]],
    kept: Option<&[bool]>,
    params: &Params,
) -> Contacts {
    contacts_near(plan, target, positions, kept, params, &mut None)
}

/// [`contacts`], keeping the points near the sweeps in `near` for the next call (on the same
/// positions and filter: the caller drops `near` when they change).
pub fn contacts_near(
    plan: &Plan,
    target: &TargetBox,
    positions: &[[f32; 3]],
    kept: Option<&[bool]>,
    params: &Params,
    near: &mut Option<NearPoints>,
) -> Contacts {
    let offsets = finger_offsets(params);
    let radius = params.finger_radius;
    let paths = [&plan.horizontal.path, &plan.vertical.path, &plan.drag.path];
    let sweeps: [Vec<Sweep>; 3] = std::array::from_fn(|stage| {
        paths[stage]
            .windows(2)
            .enumerate()
            .flat_map(|(index, pair)| {
                let step = pair[1] - pair[0];
                offsets.iter().map(move |offset| Sweep {
                    step: index,
                    ..sweep(pair[0] + offset, step, params.finger_length, radius)
                })
            })
            .collect()
    });
    // The closing pose: the end of the rise, the fruit between the fingers.
    let closing_tip = plan.vertical.path.last().copied().unwrap_or(target.center);
    let half_height = params.finger_length / 2.0;
    // Inside the fingers: the circle they stand on, less their own radius.
    let inner_radius = (params.gripper_radius - params.finger_radius).max(0.0);
    let closing = Cylinder::new(half_height as f32, inner_radius as f32);
    let closing_centre = closing_tip - Vector3::new(0.0, 0.0, half_height);
    let closing_aabb = Aabb::from_half_extents(
        parry_point(closing_centre),
        parry3d::math::Vector::new(inner_radius as f32, inner_radius as f32, half_height as f32),
    );
    let everything = sweeps
        .iter()
        .flatten()
        .map(|s| s.aabb)
        .fold(closing_aabb, |one, other| one.merged(&other));
    let reusable = near
        .as_ref()
        .is_some_and(|n| n.bounds.contains(&everything));
    if !reusable {
        let bounds = everything.loosened(NEAR_MARGIN);
        let indices = positions
            .iter()
            .enumerate()
            .filter(|&(index, position)| {
                let point = parry3d::math::Point::new(position[0], position[1], position[2]);
                position.iter().all(|v| v.is_finite())
                    && kept.is_none_or(|k| k.get(index).copied().unwrap_or(true))
                    && bounds.contains_local_point(&point)
                    && !inside_box(target, &point)
            })
            .map(|(index, _)| index)
            .collect();
        *near = Some(NearPoints { bounds, indices });
    }
    let candidates: &[usize] = near.as_ref().map_or(&[], |n| n.indices.as_slice());
    let mut result = Contacts::default();
    for (stage, path) in paths.iter().enumerate() {
        result.stages[stage].by_move = vec![0; path.len().saturating_sub(1)];
    }
    for &index in candidates {
        let Some(position) = positions.get(index) else {
            continue;
        };
        let point = parry3d::math::Point::new(position[0], position[1], position[2]);
        if !everything.contains_local_point(&point) {
            continue;
        }
        for (stage, stage_sweeps) in sweeps.iter().enumerate() {
            let touching = stage_sweeps.iter().find(|s| {
                s.aabb.contains_local_point(&point)
                    && s.shapes
                        .iter()
                        .any(|shape| shape.distance_to_local_point(&point, true) <= radius as f32)
            });
            if let Some(touching) = touching {
                let contacts = &mut result.stages[stage];
                contacts.points.push(index);
                if touching.lateral {
                    contacts.pushed += 1;
                } else {
                    contacts.swallowed += 1;
                }
                if let Some(count) = contacts.by_move.get_mut(touching.step) {
                    *count += 1;
                }
            }
        }
        if closing_aabb.contains_local_point(&point) {
            // The cylinder's axis is parry's y: swap y and z (it is symmetric).
            let local = parry3d::math::Point::new(
                point.x - closing_centre.x as f32,
                point.z - closing_centre.z as f32,
                point.y - closing_centre.y as f32,
            );
            if closing.contains_local_point(&local) {
                result.mis_capture.push(index);
            }
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BlockCounts, BlockName, Layer};
    use crate::roi::Roi;
    use proptest::prelude::*;

    /// The exact distance from `p` to the parallelogram `a + s (b - a) + t (q - p0)`, s, t in
    /// [0, 1], without parry: the minimum of a convex quadratic over the unit square.
    fn distance_to_parallelogram(
        p: Vector3<f64>,
        a: Vector3<f64>,
        u: Vector3<f64>,
        v: Vector3<f64>,
    ) -> f64 {
        let at = |s: f64, t: f64| (a + u * s + v * t - p).norm();
        let clamp = |x: f64| x.clamp(0.0, 1.0);
        let w = p - a;
        let (uu, vv, uv) = (u.dot(&u), v.dot(&v), u.dot(&v));
        let mut best = f64::INFINITY;
        // Edges: fix one parameter at 0 or 1, minimise the other.
        for fixed in [0.0, 1.0] {
            if uu > 0.0 {
                best = best.min(at(clamp((w - v * fixed).dot(&u) / uu), fixed));
            } else {
                best = best.min(at(0.0, fixed));
            }
            if vv > 0.0 {
                best = best.min(at(fixed, clamp((w - u * fixed).dot(&v) / vv)));
            } else {
                best = best.min(at(fixed, 0.0));
            }
        }
        // The interior stationary point, when the parallelogram is not degenerate.
        let det = uu * vv - uv * uv;
        if det > 1e-18 {
            let (wu, wv) = (w.dot(&u), w.dot(&v));
            let s = (wu * vv - wv * uv) / det;
            let t = (wv * uu - wu * uv) / det;
            if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
                best = best.min(at(s, t));
            }
        }
        best
    }

    fn brute_force_touches(plan: &Plan, stage: usize, p: Vector3<f64>, params: &Params) -> f64 {
        let path = [&plan.horizontal.path, &plan.vertical.path, &plan.drag.path][stage];
        let mut best = f64::INFINITY;
        for pair in path.windows(2) {
            for offset in finger_offsets(params) {
                let foot = pair[0].coords + offset - Vector3::new(0.0, 0.0, params.finger_length);
                let up = Vector3::new(0.0, 0.0, params.finger_length);
                best = best.min(distance_to_parallelogram(p, foot, up, pair[1] - pair[0]));
            }
        }
        best
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn contacts_match_the_distance_to_the_swept_segments(
            occupied in prop::collection::vec((0usize..4, 0usize..9), 0..20),
            points in prop::collection::vec((-0.06f32..0.06, -0.06f32..0.06, -0.1f32..0.1), 200..600),
        ) {
            let params = Params::default();
            let target = TargetBox::new([0.0, 0.0, 0.0], [0.03, 0.03, 0.04]).expect("valid");
            let occupied: Vec<(Layer, BlockName)> = occupied
                .iter()
                .map(|&(l, b)| (Layer::ALL[l], BlockName::ALL[b]))
                .collect();
            let counts = BlockCounts::from_occupied(&occupied, params.min_points);
            let plan = crate::planner::plan(&Roi::new(target, &params), &counts, &params);
            let mut positions: Vec<[f32; 3]> =
                points.iter().map(|&(x, y, z)| [x, y, z]).collect();
            // On the first finger's line beside the fruit: every rise sweeps through it, so
            // the comparison below never runs on contact-free cases only.
            let finger = finger_offsets(&params)[0];
            positions.push([finger.x as f32, finger.y as f32, 0.0]);
            let found = contacts(&plan, &target, &positions, None, &params);
            prop_assert!(found.stages[1].points.contains(&(positions.len() - 1)));
            for stage in 0..3 {
                for (index, position) in positions.iter().enumerate() {
                    let p = Vector3::new(f64::from(position[0]), f64::from(position[1]), f64::from(position[2]));
                    let q = parry3d::math::Point::new(position[0], position[1], position[2]);
                    if inside_box(&target, &q) {
                        prop_assert!(!found.stages[stage].points.contains(&index));
                        continue;
                    }
                    let distance = brute_force_touches(&plan, stage, p, &params);
                    // f32 geometry: only points clearly inside or outside are compared.
                    if (distance - params.finger_radius).abs() < 1e-5 {
                        continue;
                    }
                    let touched = found.stages[stage].points.binary_search(&index).is_ok();
                    prop_assert_eq!(touched, distance < params.finger_radius,
                        "stage {} point {:?} at {} m", stage + 1, position, distance);
                }
            }
        }
    }

    #[test]
    fn a_leaf_beside_the_rise_is_swallowed_and_one_between_the_fingers_is_a_risk() {
        let params = Params::default();
        let target = TargetBox::new([0.0, 0.0, 0.0], [0.03, 0.03, 0.04]).expect("valid");
        let plan =
            crate::planner::plan(&Roi::new(target, &params), &BlockCounts::default(), &params);
        let finger = finger_offsets(&params)[0];
        let positions = vec![
            // On the first finger's line, above the fruit: the rise sweeps through it.
            [finger.x as f32, finger.y as f32, 0.0],
            // Between the fingers at the closing pose, outside the fruit's box.
            [0.0, 0.019, 0.0],
            // Far away.
            [0.5, 0.5, 0.5],
        ];
        let found = contacts(&plan, &target, &positions, None, &params);
        assert_eq!(found.stages[1].points, vec![0]);
        assert_eq!((found.stages[1].pushed, found.stages[1].swallowed), (0, 1));
        assert!(
            found.stages[0].points.is_empty(),
            "no push: stage 1 is none"
        );
        assert_eq!(found.mis_capture, vec![1]);
    }
}
