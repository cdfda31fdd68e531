//! Unit tests of every planner rule of docs/method.md sections 4-8.

use super::*;
use crate::model::{BlockName as B, Layer, TargetBox};
use nalgebra::Vector3;

const EPS: f64 = 1e-12;

/// A 30 x 40 x 50 mm target off the origin, so x and y widths differ (w_x 40, w_y 50 mm).
fn roi(params: &Params) -> Roi {
    let target = TargetBox::new([0.1, -0.2, 0.3], [0.03, 0.04, 0.05]).expect("valid target");
    Roi::new(target, params)
}

fn occupied(cells: &[(Layer, B)], params: &Params) -> BlockCounts {
    BlockCounts::from_occupied(cells, params.min_points)
}

fn layer(layer: Layer, blocks: &[B]) -> Vec<(Layer, B)> {
    blocks.iter().map(|&b| (layer, b)).collect()
}

fn plan_for(cells: &[(Layer, B)]) -> (Roi, Plan, Params) {
    let params = Params::default();
    let roi = roi(&params);
    let plan = plan(&roi, &occupied(cells, &params), &params);
    (roi, plan, params)
}

fn assert_close2(actual: Vector2<f64>, expected: Vector2<f64>) {
    assert!(
        (actual - expected).norm() < EPS,
        "{actual:?} != {expected:?}"
    );
}

fn assert_close3(actual: Point3<f64>, expected: Point3<f64>) {
    assert!(
        (actual - expected).norm() < EPS,
        "{actual:?} != {expected:?}"
    );
}

/// `r` times the unit vector of the sum of `blocks`' vectors (block to centre) in layer 4.
fn unit_of_vectors(roi: &Roi, blocks: &[B], norm: f64) -> Vector2<f64> {
    let sum: Vector2<f64> = blocks
        .iter()
        .map(|&b| roi.block(Layer::Below, b).vector)
        .sum();
    sum.normalize() * norm
}

fn push_center(roi: &Roi) -> Point3<f64> {
    let c = roi.target.center;
    Point3::new(c.x, c.y, roi.push_height())
}

// ---- stage 1 -------------------------------------------------------------------------------

#[test]
fn stage1_none_when_layer4_is_clear_even_with_obstacles_elsewhere() {
    let mut cells = layer(Layer::Lower, &B::ALL);
    cells.extend(layer(Layer::Above, &B::ALL));
    let (roi, plan, _) = plan_for(&cells);
    assert_eq!(plan.horizontal.strategy, HorizontalStrategy::None);
    assert_eq!(plan.horizontal.n_h, 8);
    assert!(plan.horizontal.group.is_empty());
    assert_eq!(plan.horizontal.direction, Vector2::zeros());
    assert_eq!(plan.horizontal.path, [push_center(&roi)]);
    assert_eq!(plan.waypoints[0].position, push_center(&roi));
}

#[test]
fn stage1_counts_below_min_points_are_free() {
    let params = Params::default();
    let roi = roi(&params);
    let mut counts = BlockCounts::default();
    counts.set(Layer::Below, B::L_F, params.min_points - 1);
    assert_eq!(
        plan(&roi, &counts, &params).horizontal.strategy,
        HorizontalStrategy::None
    );
    counts.set(Layer::Below, B::L_F, params.min_points);
    assert_eq!(
        plan(&roi, &counts, &params).horizontal.strategy,
        HorizontalStrategy::Single
    );
}

#[test]
fn stage1_single_pushes_towards_the_occupied_group() {
    // Fig. 4(a): five adjacent free ring blocks, n_h = 5 >= 4.
    let (roi, plan, params) = plan_for(&layer(Layer::Below, &[B::R_F, B::R_C, B::R_R]));
    let h = &plan.horizontal;
    assert_eq!(h.strategy, HorizontalStrategy::Single);
    assert_eq!(h.n_h, 5);
    assert_eq!(h.group.blocks, [B::R_F, B::R_C, B::R_R]);
    let expected = -unit_of_vectors(&roi, &[B::R_F, B::R_C, B::R_R], params.r);
    assert_close2(h.direction, expected);
    assert_close2(h.direction, Vector2::new(params.r, 0.0)); // towards +x, the obstacles
    let d = Vector3::new(h.direction.x, h.direction.y, 0.0);
    assert_eq!(h.path.len(), 2);
    assert_close3(h.path[0], push_center(&roi) - d);
    assert_close3(h.path[1], push_center(&roi));
    assert!(
        h.reason.contains("C_R..C_F has 5 blocks >= t_h 4"),
        "{}",
        h.reason
    );
    assert!(h.reason.contains("R_F..R_R"), "{}", h.reason);
}

#[test]
fn stage1_single_towards_a_corner_uses_unequal_widths() {
    let (roi, plan, params) = plan_for(&layer(Layer::Below, &[B::L_F]));
    // L_F's vector is (+w_x, +w_y); D_single = -r * unit(that): towards L_F.
    let w = roi.block_width;
    assert_close2(
        plan.horizontal.direction,
        -Vector2::new(w.x, w.y).normalize() * params.r,
    );
}

#[test]
fn stage1_threshold_is_inclusive() {
    // Occupied R_R and L_R: free runs C_F..C_R? No: ring C_F R_F R_C [R_R] C_R [L_R] L_C L_F
    // gives free groups L_C..R_C (5 blocks, wrapping) and C_R (1).
    let cells = layer(Layer::Below, &[B::R_R, B::L_R]);
    let params = Params {
        t_h: 5,
        ..Params::default()
    };
    let roi = roi(&params);
    let counts = occupied(&cells, &params);
    let at_threshold = plan(&roi, &counts, &params);
    assert_eq!(at_threshold.horizontal.n_h, 5);
    assert_eq!(at_threshold.horizontal.strategy, HorizontalStrategy::Single);
    let above = Params {
        t_h: 6,
        ..Params::default()
    };
    let over = plan(&roi, &counts, &above);
    assert_eq!(over.horizontal.strategy, HorizontalStrategy::Zigzag);
    assert_eq!(
        over.horizontal.group.blocks,
        [B::L_C, B::L_F, B::C_F, B::R_F, B::R_C]
    );
}

#[test]
fn stage1_single_fallback_when_only_the_centre_is_occupied() {
    let (roi, plan, params) = plan_for(&layer(Layer::Below, &[B::C_C]));
    let h = &plan.horizontal;
    assert_eq!(h.strategy, HorizontalStrategy::Single);
    assert_eq!(h.n_h, 8);
    assert!(h.group.is_empty());
    assert_close2(h.direction, Vector2::new(0.0, params.r));
    assert_close3(
        h.path[0],
        push_center(&roi) - Vector3::new(0.0, params.r, 0.0),
    );
    assert!(h.reason.contains("front"), "{}", h.reason);
}

#[test]
fn stage1_single_with_t_h_zero_and_everything_occupied_falls_back_to_the_front() {
    let params = Params {
        t_h: 0,
        ..Params::default()
    };
    let roi = roi(&params);
    let counts = occupied(&layer(Layer::Below, &B::ALL), &params);
    let h = plan(&roi, &counts, &params).horizontal;
    assert_eq!((h.strategy, h.n_h), (HorizontalStrategy::Single, 0));
    // The largest occupied group is the whole ring, whose vectors cancel.
    assert!(h.group.is_empty());
    assert_close2(h.direction, Vector2::new(0.0, params.r));
}

#[test]
fn stage1_zigzag_enters_from_the_free_group() {
    // Fig. 8(b): all of layer 4 occupied but L_R and C_R.
    let free = [B::L_R, B::C_R];
    let occupied_blocks: Vec<B> = B::ALL.into_iter().filter(|b| !free.contains(b)).collect();
    let (roi, plan, params) = plan_for(&layer(Layer::Below, &occupied_blocks));
    let h = &plan.horizontal;
    assert_eq!(h.strategy, HorizontalStrategy::Zigzag);
    assert_eq!(h.n_h, 2);
    assert_eq!(h.group.blocks, [B::C_R, B::L_R]);
    assert_close2(h.direction, unit_of_vectors(&roi, &free, params.r));
    assert!(h.direction.x > 0.0 && h.direction.y < 0.0, "right-front");
}

#[test]
fn stage1_zigzag_geometry() {
    let (roi, plan, params) = plan_for(&layer(Layer::Below, &[B::C_F, B::R_R, B::L_C, B::C_C]));
    let h = &plan.horizontal;
    assert_eq!(h.strategy, HorizontalStrategy::Zigzag);
    let d = Vector3::new(h.direction.x, h.direction.y, 0.0);
    let start = push_center(&roi) - d;
    let left = Vector3::new(-d.y, d.x, 0.0).normalize();
    assert_eq!(h.path.len(), params.n_hp as usize + 1);
    for (k, vertex) in h.path.iter().enumerate() {
        let along = start + d * (k as f64 / f64::from(params.n_hp));
        let offset = (vertex - along).dot(&left);
        let expected = match k {
            0 => 0.0,
            k if k == params.n_hp as usize => 0.0,
            k if k % 2 == 1 => params.a_h,
            _ => -params.a_h,
        };
        assert!((offset - expected).abs() < EPS, "vertex {k}: {offset}");
        assert!(
            ((vertex - along) - left * offset).norm() < EPS,
            "only lateral offset"
        );
        assert!((vertex.z - roi.push_height()).abs() < EPS);
    }
}

#[test]
fn stage1_zigzag_fallback_when_the_whole_ring_is_occupied() {
    let (_, plan, params) = plan_for(&layer(Layer::Below, &B::RING));
    let h = &plan.horizontal;
    assert_eq!((h.strategy, h.n_h), (HorizontalStrategy::Zigzag, 0));
    assert!(h.group.is_empty());
    assert_close2(h.direction, Vector2::new(0.0, params.r));
}

#[test]
fn stage1_tie_between_free_groups_prefers_c_f() {
    // Occupied R_C and L_C: free groups R_R..L_R (3) and L_F..R_F (3, holds C_F).
    let (_, plan, _) = plan_for(&layer(Layer::Below, &[B::R_C, B::L_C]));
    assert_eq!(plan.horizontal.strategy, HorizontalStrategy::Zigzag);
    assert_eq!(plan.horizontal.group.blocks, [B::L_F, B::C_F, B::R_F]);
}

#[test]
fn stage1_tie_between_occupied_groups_prefers_the_earliest() {
    // Occupied R_F and L_R (no C_F): two single-block groups; R_F is earlier in the ring.
    // The free groups R_C..C_R and L_C..C_F have 3 blocks each: single at t_h 3.
    let params = Params {
        t_h: 3,
        ..Params::default()
    };
    let roi = roi(&params);
    let counts = occupied(&layer(Layer::Below, &[B::R_F, B::L_R]), &params);
    let h = plan(&roi, &counts, &params).horizontal;
    assert_eq!((h.strategy, h.n_h), (HorizontalStrategy::Single, 3));
    assert_eq!(h.group.blocks, [B::R_F]);
}

// ---- stage 2 -------------------------------------------------------------------------------

#[test]
fn stage2_straight_when_layers_2_and_3_are_clear() {
    let mut cells = layer(Layer::Below, &B::ALL);
    cells.extend(layer(Layer::Above, &B::ALL));
    let (roi, plan, _) = plan_for(&cells);
    let v = &plan.vertical;
    assert_eq!(v.strategy, VerticalStrategy::Straight);
    assert_eq!(v.axis, Vector2::zeros());
    let c = roi.target.center;
    assert_eq!(v.path.len(), 2);
    assert_close3(v.path[0], push_center(&roi));
    assert_close3(v.path[1], Point3::new(c.x, c.y, roi.target.top()));
}

#[test]
fn stage2_zigzag_swings_towards_the_obstacles_of_either_layer() {
    let cells = vec![(Layer::Upper, B::R_C), (Layer::Lower, B::R_F)];
    let (roi, plan, params) = plan_for(&cells);
    let v = &plan.vertical;
    assert_eq!(v.strategy, VerticalStrategy::Zigzag);
    let expected: Vector2<f64> = [B::R_C, B::R_F]
        .iter()
        .map(|&b| -roi.block(Layer::Upper, b).vector)
        .sum();
    assert_close2(v.axis, expected.normalize());
    assert_eq!(v.path.len(), params.n_vp as usize + 1);
    let (start, end) = (push_center(&roi), v.path[params.n_vp as usize]);
    assert_close3(v.path[0], start);
    assert!((end.z - roi.target.top()).abs() < EPS);
    let axis3 = Vector3::new(v.axis.x, v.axis.y, 0.0);
    for (k, vertex) in v.path.iter().enumerate() {
        let fraction = k as f64 / f64::from(params.n_vp);
        let along = start + (end - start) * fraction;
        let expected_offset = match k {
            0 => 0.0,
            k if k == params.n_vp as usize => 0.0,
            k if k % 2 == 1 => params.a_v,
            _ => -params.a_v,
        };
        assert_close3(*vertex, along + axis3 * expected_offset);
    }
}

#[test]
fn stage2_counts_each_layer_on_its_own() {
    // 6 + 6 points in C_F across the two layers is not occupied at min_points 10.
    let params = Params::default();
    let roi = roi(&params);
    let mut counts = BlockCounts::default();
    counts.set(Layer::Upper, B::C_F, 6);
    counts.set(Layer::Lower, B::C_F, 6);
    assert_eq!(
        plan(&roi, &counts, &params).vertical.strategy,
        VerticalStrategy::Straight
    );
}

#[test]
fn stage2_axis_falls_back_to_x_when_the_sum_is_zero() {
    let (_, only_centre, _) = plan_for(&[(Layer::Upper, B::C_C)]);
    assert_eq!(only_centre.vertical.strategy, VerticalStrategy::Zigzag);
    assert_eq!(only_centre.vertical.axis, Vector2::x());
    let (_, opposite, _) = plan_for(&[(Layer::Upper, B::L_C), (Layer::Lower, B::R_C)]);
    assert_eq!(opposite.vertical.axis, Vector2::x());
    assert!(opposite.vertical.reason.contains("cancel"));
}

// ---- stage 3 -------------------------------------------------------------------------------

#[test]
fn stage3_none_when_the_central_block_is_clear() {
    let cells = layer(Layer::Above, &B::RING);
    let (roi, plan, params) = plan_for(&cells);
    let d = &plan.drag;
    assert_eq!(d.strategy, DragStrategy::None);
    assert!(d.group.is_empty());
    let c = roi.target.center;
    assert_eq!(d.path.len(), 2);
    assert_close3(d.path[0], Point3::new(c.x, c.y, roi.target.top()));
    assert_close3(
        d.path[1],
        Point3::new(c.x, c.y, roi.target.top() + 2.0 * params.h_drag),
    );
}

#[test]
fn stage3_drag_towards_the_free_side_then_push_back() {
    // Fig. 8(a): C_C, L_C, L_F, C_F occupied in layer 1 -> front-right.
    let cells = layer(Layer::Above, &[B::C_C, B::L_C, B::L_F, B::C_F]);
    let (roi, plan, params) = plan_for(&cells);
    let d = &plan.drag;
    assert_eq!(d.strategy, DragStrategy::Drag);
    assert_eq!(d.group.blocks, [B::R_F, B::R_C]);
    let sum: Vector2<f64> = [B::R_F, B::R_C]
        .iter()
        .map(|&b| -roi.block(Layer::Above, b).vector)
        .sum();
    assert_close2(d.direction, sum.normalize() * params.l);
    assert!(d.direction.x > 0.0 && d.direction.y < 0.0);
    let c = roi.target.center;
    let top = roi.target.top();
    assert_eq!(d.path.len(), 3);
    assert_close3(d.path[0], Point3::new(c.x, c.y, top));
    assert_close3(
        d.path[1],
        Point3::new(
            c.x + d.direction.x,
            c.y + d.direction.y,
            top + params.h_drag,
        ),
    );
    assert_close3(d.path[2], Point3::new(c.x, c.y, top + 2.0 * params.h_drag));
}

#[test]
fn stage3_ignores_the_rear_row() {
    let cells = layer(Layer::Above, &[B::C_C, B::L_R, B::C_R, B::R_R]);
    let (_, plan, _) = plan_for(&cells);
    assert_eq!(plan.drag.group.blocks, B::DRAG_CHAIN);
    assert!(plan.drag.direction.y < 0.0 && plan.drag.direction.x.abs() < EPS);
}

#[test]
fn stage3_all_chain_occupied_drags_towards_c_f() {
    let mut blocks = B::DRAG_CHAIN.to_vec();
    blocks.push(B::C_C);
    let (_, plan, params) = plan_for(&layer(Layer::Above, &blocks));
    assert_eq!(plan.drag.strategy, DragStrategy::Drag);
    assert!(plan.drag.group.is_empty());
    assert_close2(plan.drag.direction, Vector2::new(0.0, -params.l));
}

#[test]
fn stage3_ties_prefer_c_f_then_the_earliest() {
    // Free singletons L_C, C_F, R_C: C_F wins.
    let (_, plan, params) = plan_for(&layer(Layer::Above, &[B::C_C, B::L_F, B::R_F]));
    assert_eq!(plan.drag.group.blocks, [B::C_F]);
    assert_close2(plan.drag.direction, Vector2::new(0.0, -params.l));
    // Free singletons L_C and R_C: L_C comes first in the chain.
    let (_, plan, params) = plan_for(&layer(Layer::Above, &[B::C_C, B::L_F, B::C_F, B::R_F]));
    assert_eq!(plan.drag.group.blocks, [B::L_C]);
    assert_close2(plan.drag.direction, Vector2::new(-params.l, 0.0));
}

// ---- section 8: the trajectory ---------------------------------------------------------------

#[test]
fn trajectory_joins_the_stages_once_each_with_times() {
    let mut cells = layer(Layer::Below, &[B::R_C, B::L_C]);
    cells.push((Layer::Upper, B::C_F));
    cells.extend(layer(Layer::Above, &[B::C_C]));
    let (_, plan, params) = plan_for(&cells);
    let h = plan.horizontal.path.len();
    let v = plan.vertical.path.len();
    let d = plan.drag.path.len();
    assert_eq!(plan.waypoints.len(), h + (v - 1) + (d - 1));
    let positions: Vec<Point3<f64>> = plan.waypoints.iter().map(|w| w.position).collect();
    let mut expected = plan.horizontal.path.clone();
    expected.extend_from_slice(&plan.vertical.path[1..]);
    expected.extend_from_slice(&plan.drag.path[1..]);
    assert_eq!(positions, expected);
    let stages: Vec<Stage> = plan.waypoints.iter().map(|w| w.stage).collect();
    let mut expected_stages = vec![Stage::Horizontal; h];
    expected_stages.extend(vec![Stage::Vertical; v - 1]);
    expected_stages.extend(vec![Stage::Drag; d - 1]);
    assert_eq!(stages, expected_stages);
    assert_eq!(plan.waypoints[0].t, 0.0);
    for pair in plan.waypoints.windows(2) {
        let length = (pair[1].position - pair[0].position).norm();
        assert!((pair[1].t - pair[0].t - length / params.speed).abs() < EPS);
        assert!(pair[1].t > pair[0].t);
    }
}

#[test]
fn trajectory_starts_under_the_fruit_when_stage1_is_none() {
    let (roi, plan, _) = plan_for(&[]);
    assert_eq!(plan.waypoints.len(), 3);
    assert_eq!(plan.waypoints[0].stage, Stage::Horizontal);
    assert_close3(plan.waypoints[0].position, push_center(&roi));
    assert_eq!(plan.waypoints[1].stage, Stage::Vertical);
    assert_eq!(plan.waypoints[2].stage, Stage::Drag);
}
