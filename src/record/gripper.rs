//! The gripper drawn in recordings: three fingers standing on a circle, their tips at the
//! gripper's origin (the waypoint), and its poses sampled along the planned polyline.

use crate::model::Params;
use crate::planner::Plan;
use nalgebra::Point3;

/// Sides of each finger's prism and of the base ring.
const SIDES: usize = 8;

/// The gripper mesh in its own frame: finger tips at z = 0, fingers reaching down
/// `finger_length`, joined by a thin base ring.
pub fn mesh(params: &Params) -> rerun::Mesh3D {
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let length = params.finger_length as f32;
    let radius = params.finger_radius as f32;
    let spread = params.gripper_radius as f32;
    let mut prism = |center: [f32; 2], radius: f32, low: f32, high: f32| {
        let start = positions.len() as u32;
        for side in 0..SIDES {
            let angle = side as f32 / SIDES as f32 * std::f32::consts::TAU;
            let (x, y) = (
                center[0] + radius * angle.cos(),
                center[1] + radius * angle.sin(),
            );
            positions.push([x, y, low]);
            positions.push([x, y, high]);
        }
        positions.push([center[0], center[1], low]);
        positions.push([center[0], center[1], high]);
        let (bottom_centre, top_centre) = (start + 2 * SIDES as u32, start + 2 * SIDES as u32 + 1);
        for side in 0..SIDES as u32 {
            let next = (side + 1) % SIDES as u32;
            let (a, b) = (start + 2 * side, start + 2 * side + 1);
            let (c, d) = (start + 2 * next, start + 2 * next + 1);
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
            triangles.push([bottom_centre, c, a]);
            triangles.push([top_centre, b, d]);
        }
    };
    for finger in 0..3 {
        let angle = std::f32::consts::FRAC_PI_2 + finger as f32 * std::f32::consts::TAU / 3.0;
        prism(
            [spread * angle.cos(), spread * angle.sin()],
            radius,
            -length,
            0.0,
        );
    }
    prism([0.0, 0.0], spread + radius, -length - 0.004, -length);
    rerun::Mesh3D::new(positions)
        .with_triangle_indices(triangles)
        .with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(
            90, 110, 140, 220,
        ))
}

/// The gripper's position along the polyline at every `1 / rate` seconds and at every
/// waypoint, from `t = 0` to the last waypoint (which is the last sample).
pub fn samples(plan: &Plan, rate: f64) -> Vec<(f64, Point3<f64>)> {
    let waypoints = &plan.waypoints;
    let Some(last) = waypoints.last() else {
        return Vec::new();
    };
    let step = 1.0 / rate;
    let mut times: Vec<f64> = (0..)
        .map(|k| f64::from(k) * step)
        .take_while(|&t| t < last.t)
        .collect();
    times.extend(waypoints.iter().map(|w| w.t));
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let mut segment = 0;
    times
        .into_iter()
        .map(|t| {
            while segment + 1 < waypoints.len() - 1 && waypoints[segment + 1].t < t {
                segment += 1;
            }
            let position = match (waypoints.get(segment), waypoints.get(segment + 1)) {
                (Some(_), Some(to)) if t >= to.t => to.position,
                (Some(from), Some(_)) if t <= from.t => from.position,
                (Some(from), Some(to)) => {
                    let fraction = (t - from.t) / (to.t - from.t);
                    from.position + (to.position - from.position) * fraction
                }
                (Some(from), _) => from.position,
                _ => last.position,
            };
            (t, position)
        })
        .collect()
}
