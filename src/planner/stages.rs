//! The three stages' rules (docs/method.md sections 5-7), each returning its decision, reason and path.

use super::groups::{Group, Topology, largest_group};
use super::trajectory::zigzag_path;
use super::{
    DragDecision, DragStrategy, HorizontalDecision, HorizontalStrategy, VerticalDecision,
    VerticalStrategy,
};
use crate::model::{BlockCounts, BlockName, Layer, Params, millimetres};
use crate::roi::Roi;
use nalgebra::{Point3, Vector2, Vector3};

/// Stage 1, layer 4: none, single push or zig-zag push.
pub(super) fn horizontal(roi: &Roi, counts: &BlockCounts, params: &Params) -> HorizontalDecision {
    let layer = Layer::Below;
    let is_occupied = |block| counts.is_occupied(layer, block, params.min_points);
    let center = roi.target.center;
    let push_center = Point3::new(center.x, center.y, roi.push_height());
    let free_group = largest_group(&BlockName::RING, Topology::Ring, |b| !is_occupied(b));
    let n_h = free_group.as_ref().map_or(0, Group::len);
    let t_h = params.t_h as usize;

    if !BlockName::ALL.into_iter().any(is_occupied) {
        return HorizontalDecision {
            strategy: HorizontalStrategy::None,
            n_h,
            group: Group::default(),
            direction: Vector2::zeros(),
            reason: format!(
                "layer 4: no block holds min_points {} points; no horizontal push",
                params.min_points
            ),
            path: vec![push_center],
        };
    }

    let occupied_list = listed_blocks(counts, &[layer], params.min_points);
    if n_h >= t_h {
        let occupied_group = largest_group(&BlockName::RING, Topology::Ring, is_occupied);
        let (group, direction, how) = match unit_sum(roi, layer, occupied_group.as_ref(), 1.0) {
            Some((group, unit)) => {
                let how = format!(
                    "single push towards the largest occupied group {group} ({} blocks)",
                    group.len()
                );
                (group, -unit * params.r, how)
            }
            None => (
                Group::default(),
                front_entry(params.r),
                "single push; no occupied ring group to aim at, so the gripper enters from the \
                 front"
                    .to_owned(),
            ),
        };
        let free_text = free_group_text(free_group.as_ref());
        HorizontalDecision {
            strategy: HorizontalStrategy::Single,
            n_h,
            reason: format!(
                "layer 4: occupied {occupied_list}; {free_text} has {n_h} blocks >= t_h {t_h}: \
                 {how}, D = {}",
                vector_text(direction)
            ),
            path: vec![push_center - lift(direction), push_center],
            group,
            direction,
        }
    } else {
        let (group, direction, how) = match unit_sum(roi, layer, free_group.as_ref(), 1.0) {
            Some((group, unit)) => {
                let how = format!("zig-zag push entering from that free group {group}");
                (group, unit * params.r, how)
            }
            None => (
                Group::default(),
                front_entry(params.r),
                "zig-zag push; no free ring block, so the gripper enters from the front".to_owned(),
            ),
        };
        let free_text = free_group_text(free_group.as_ref());
        let lateral_unit = Vector3::new(-direction.y, direction.x, 0.0) / direction.norm();
        HorizontalDecision {
            strategy: HorizontalStrategy::Zigzag,
            n_h,
            reason: format!(
                "layer 4: occupied {occupied_list}; {free_text} has {n_h} blocks < t_h {t_h}: \
                 {how}, D = {}, n_hp {} segments of amplitude a_h {}",
                vector_text(direction),
                params.n_hp,
                mm(params.a_h)
            ),
            path: zigzag_path(
                push_center - lift(direction),
                push_center,
                lateral_unit,
                params.n_hp,
                params.a_h,
            ),
            group,
            direction,
        }
    }
}

/// Stage 2, layers 2-3: straight or zig-zag rise from under the fruit to its top.
pub(super) fn vertical(roi: &Roi, counts: &BlockCounts, params: &Params) -> VerticalDecision {
    let center = roi.target.center;
    let start = Point3::new(center.x, center.y, roi.push_height());
    let end = Point3::new(center.x, center.y, roi.target.top());
    let is_occupied = |block| {
        counts.is_occupied(Layer::Upper, block, params.min_points)
            || counts.is_occupied(Layer::Lower, block, params.min_points)
    };
    let rise = mm(end.z - start.z);
    if !BlockName::ALL.into_iter().any(is_occupied) {
        return VerticalDecision {
            strategy: VerticalStrategy::Straight,
            axis: Vector2::zeros(),
            reason: format!(
                "layers 2-3: no block holds min_points {} points; straight rise of {rise} to the \
                 fruit's top",
                params.min_points
            ),
            path: vec![start, end],
        };
    }
    let occupied_ring = Group {
        blocks: BlockName::RING
            .into_iter()
            .filter(|&b| is_occupied(b))
            .collect(),
    };
    let occupied_list = listed_blocks(counts, &[Layer::Upper, Layer::Lower], params.min_points);
    let (axis, axis_text) = match unit_sum(roi, Layer::Upper, Some(&occupied_ring), -1.0) {
        Some((_, unit)) => (unit, format!("towards the obstacles {}", axis_words(unit))),
        None => (
            Vector2::x(),
            "along x (the occupied blocks' displacements cancel)".to_owned(),
        ),
    };
    VerticalDecision {
        strategy: VerticalStrategy::Zigzag,
        reason: format!(
            "layers 2-3: occupied {occupied_list}: zig-zag rise of {rise} in n_vp {} segments, \
             swinging a_v {} {axis_text}, axis ({:.2}, {:.2})",
            params.n_vp,
            mm(params.a_v),
            axis.x + 0.0,
            axis.y + 0.0
        ),
        path: zigzag_path(
            start,
            end,
            Vector3::new(axis.x, axis.y, 0.0),
            params.n_vp,
            params.a_v,
        ),
        axis,
    }
}

/// Stage 3, layer 1: straight up, or drag towards the free side and push back.
pub(super) fn drag(roi: &Roi, counts: &BlockCounts, params: &Params) -> DragDecision {
    let layer = Layer::Above;
    let is_occupied = |block| counts.is_occupied(layer, block, params.min_points);
    let center = roi.target.center;
    let start = Point3::new(center.x, center.y, roi.target.top());
    let end = start + Vector3::z() * (2.0 * params.h_drag);
    let central_count = counts.get(layer, BlockName::C_C);
    if !is_occupied(BlockName::C_C) {
        return DragDecision {
            strategy: DragStrategy::None,
            group: Group::default(),
            direction: Vector2::zeros(),
            reason: format!(
                "layer 1: C_C holds {central_count} points < min_points {}: straight up {}, no \
                 drag",
                params.min_points,
                mm(2.0 * params.h_drag)
            ),
            path: vec![start, end],
        };
    }
    let free_group = largest_group(&BlockName::DRAG_CHAIN, Topology::Chain, |b| !is_occupied(b));
    let (group, direction, how) = match unit_sum(roi, layer, free_group.as_ref(), -1.0) {
        Some((group, unit)) => {
            let how = format!(
                "drag towards the largest free drag-chain group {group} ({} blocks)",
                group.len()
            );
            (group, unit * params.l, how)
        }
        None => (
            Group::default(),
            Vector2::new(0.0, -params.l),
            "all five drag-chain blocks L_C..R_C are occupied: drag towards C_F".to_owned(),
        ),
    };
    let occupied_list = listed_blocks(counts, &[layer], params.min_points);
    let drag_end = start + lift(direction) + Vector3::z() * params.h_drag;
    DragDecision {
        strategy: DragStrategy::Drag,
        reason: format!(
            "layer 1: occupied {occupied_list}; C_C holds {central_count} points >= min_points \
             {}: {how}, D_drag = {} {}, then push back; each rises h_drag {}",
            params.min_points,
            vector_text(direction),
            axis_words(direction),
            mm(params.h_drag)
        ),
        path: vec![start, drag_end, end],
        group,
        direction,
    }
}

/// The group and the unit vector of `sign` times the sum of its blocks' vectors (block to
/// centre); `None` when there is no group or the sum is zero (the fallback cases).
fn unit_sum(
    roi: &Roi,
    layer: Layer,
    group: Option<&Group>,
    sign: f64,
) -> Option<(Group, Vector2<f64>)> {
    let group = group?;
    let sum: Vector2<f64> = group
        .blocks
        .iter()
        .map(|&block| roi.block(layer, block).vector * sign)
        .sum();
    let scale = roi.block_width.x + roi.block_width.y;
    if sum.norm() <= 1e-9 * scale {
        return None;
    }
    Some((group.clone(), sum.normalize()))
}

/// `D = (0, +norm)`: the gripper enters from the front.
fn front_entry(norm: f64) -> Vector2<f64> {
    Vector2::new(0.0, norm)
}

fn lift(direction: Vector2<f64>) -> Vector3<f64> {
    Vector3::new(direction.x, direction.y, 0.0)
}

fn free_group_text(free_group: Option<&Group>) -> String {
    match free_group {
        Some(group) => format!("largest free group {group}"),
        None => "no free ring block; the largest free group".to_owned(),
    }
}

/// `L_C 23, C_F 12` for the occupied blocks of `layers` (counts summed over the layers).
fn listed_blocks(counts: &BlockCounts, layers: &[Layer], min_points: u32) -> String {
    let listed: Vec<String> = BlockName::ALL
        .into_iter()
        .filter(|&block| {
            layers
                .iter()
                .any(|&layer| counts.is_occupied(layer, block, min_points))
        })
        .map(|block| {
            let count: u32 = layers.iter().map(|&layer| counts.get(layer, block)).sum();
            format!("{block} {count}")
        })
        .collect();
    listed.join(", ")
}

/// Millimetres with one decimal.
pub(crate) fn mm(metres: f64) -> String {
    format!("{} mm", crate::model::millimetres_text(metres))
}

/// `(+50.0, -0.0) mm` style, without negative zeros.
pub(crate) fn vector_text(vector: Vector2<f64>) -> String {
    format!(
        "({:+.1}, {:+.1}) mm",
        millimetres(vector.x),
        millimetres(vector.y)
    )
}

/// `(front-right)` style words for a direction in the RoI frame.
fn axis_words(vector: Vector2<f64>) -> String {
    let tolerance = 1e-9 * vector.norm().max(f64::MIN_POSITIVE);
    let along_y = if vector.y < -tolerance {
        Some("front")
    } else if vector.y > tolerance {
        Some("rear")
    } else {
        None
    };
    let along_x = if vector.x < -tolerance {
        Some("left")
    } else if vector.x > tolerance {
        Some("right")
    } else {
        None
    };
    let words: Vec<&str> = [along_y, along_x].into_iter().flatten().collect();
    format!("({})", words.join("-"))
}
