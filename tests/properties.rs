//! Property tests over random occupancies, parameters and clouds.

use nalgebra::{Point3, Vector2, Vector3};
use proptest::prelude::*;
use pushdrag::model::{BlockCounts, BlockName, Column, Layer, Params, Row, TargetBox};
use pushdrag::planner::{
    self, DragStrategy, HorizontalStrategy, Plan, Stage, Topology, VerticalStrategy,
};
use pushdrag::roi::{self, Roi};

const EPS: f64 = 1e-9;

fn params_strategy() -> impl Strategy<Value = Params> {
    (
        (0u32..=8, 0.005f64..0.2, 0.001f64..0.05, 1u32..=12),
        (0.001f64..0.05, 1u32..=12, 0.005f64..0.2, 0.001f64..0.05),
        (
            1u32..=30,
            0.0005f64..0.02,
            0.005f64..0.08,
            0.005f64..0.08,
            0.01f64..2.0,
        ),
    )
        .prop_map(
            |(
                (t_h, r, a_h, n_hp),
                (a_v, n_vp, l, h_drag),
                (min_points, block_margin, layer1_height, layer4_height, speed),
            )| Params {
                t_h,
                r,
                a_h,
                n_hp,
                a_v,
                n_vp,
                l,
                h_drag,
                min_points,
                block_margin,
                layer1_height,
                layer4_height,
                speed,
                ..Params::default()
            },
        )
}

fn target_strategy() -> impl Strategy<Value = TargetBox> {
    (
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(0.01f64..0.08),
    )
        .prop_map(|(center, size)| TargetBox::new(center, size).expect("valid by construction"))
}

/// Counts drawn around `min_points` so every block is sometimes occupied, sometimes free.
fn counts_strategy(min_points: u32) -> impl Strategy<Value = BlockCounts> {
    prop::array::uniform4(prop::array::uniform9(0..=2 * min_points))
        .prop_map(|counts| BlockCounts { counts })
}

fn case_strategy() -> impl Strategy<Value = (Params, TargetBox, BlockCounts)> {
    (params_strategy(), target_strategy()).prop_flat_map(|(params, target)| {
        let min_points = params.min_points;
        (Just(params), Just(target), counts_strategy(min_points))
    })
}

fn plan_case(params: &Params, target: TargetBox, counts: &BlockCounts) -> (Roi, Plan) {
    let roi = Roi::new(target, params);
    let plan = planner::plan(&roi, counts, params);
    (roi, plan)
}

fn lift(vector: Vector2<f64>) -> Vector3<f64> {
    Vector3::new(vector.x, vector.y, 0.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn direction_norms_are_r_and_l((params, target, counts) in case_strategy()) {
        let (_, plan) = plan_case(&params, target, &counts);
        match plan.horizontal.strategy {
            HorizontalStrategy::None => prop_assert_eq!(plan.horizontal.direction, Vector2::zeros()),
            _ => prop_assert!((plan.horizontal.direction.norm() - params.r).abs() < EPS),
        }
        match plan.drag.strategy {
            DragStrategy::None => prop_assert_eq!(plan.drag.direction, Vector2::zeros()),
            DragStrategy::Drag => prop_assert!((plan.drag.direction.norm() - params.l).abs() < EPS),
        }
        if plan.vertical.strategy == VerticalStrategy::Zigzag {
            prop_assert!((plan.vertical.axis.norm() - 1.0).abs() < EPS);
        }
    }

    #[test]
    fn horizontal_path_runs_from_c_minus_d_to_c((params, target, counts) in case_strategy()) {
        let (roi, plan) = plan_case(&params, target, &counts);
        let c = target.center;
        let push_center = Point3::new(c.x, c.y, roi.push_height());
        let path = &plan.horizontal.path;
        let start = push_center - lift(plan.horizontal.direction);
        prop_assert!((path[0] - start).norm() < EPS);
        prop_assert!((path[path.len() - 1] - push_center).norm() < EPS);
        for vertex in path {
            prop_assert!((vertex.z - roi.push_height()).abs() < EPS, "horizontal: constant z");
        }
    }

    #[test]
    fn zigzag_has_n_hp_plus_one_vertices_offset_by_a_h((params, target, counts) in case_strategy()) {
        let (_, plan) = plan_case(&params, target, &counts);
        prop_assume!(plan.horizontal.strategy == HorizontalStrategy::Zigzag);
        let path = &plan.horizontal.path;
        let segments = params.n_hp as usize;
        prop_assert_eq!(path.len(), segments + 1);
        let d = lift(plan.horizontal.direction);
        let left = Vector3::new(-d.y, d.x, 0.0).normalize();
        for (k, vertex) in path.iter().enumerate() {
            let along = path[0] + d * (k as f64 / segments as f64);
            let offset = (vertex - along).dot(&left);
            if k == 0 || k == segments {
                prop_assert!(offset.abs() < EPS, "ends on the centre line");
            } else {
                let side = if k % 2 == 1 { 1.0 } else { -1.0 };
                prop_assert!((offset - side * params.a_h).abs() < EPS, "vertex {}: {}", k, offset);
            }
            prop_assert!(((vertex - along) - left * offset).norm() < EPS);
        }
    }

    #[test]
    fn paths_are_continuous_and_times_increase((params, target, counts) in case_strategy()) {
        let (roi, plan) = plan_case(&params, target, &counts);
        let stage_paths = [&plan.horizontal.path, &plan.vertical.path, &plan.drag.path];
        for pair in stage_paths.windows(2) {
            let end = pair[0][pair[0].len() - 1];
            prop_assert!((pair[1][0] - end).norm() < EPS, "stages join");
        }
        let c = target.center;
        let last = plan.waypoints[plan.waypoints.len() - 1];
        let expected_end = Point3::new(c.x, c.y, roi.target.top() + 2.0 * params.h_drag);
        prop_assert!((last.position - expected_end).norm() < EPS);
        prop_assert_eq!(plan.waypoints[0].t, 0.0);
        let mut previous_stage = 1;
        for pair in plan.waypoints.windows(2) {
            prop_assert!(pair[1].t > pair[0].t, "times strictly increase");
            let length = (pair[1].position - pair[0].position).norm();
            prop_assert!((pair[1].t - pair[0].t - length / params.speed).abs() < 1e-9);
            prop_assert!(pair[1].stage.number() >= previous_stage, "stages in order");
            previous_stage = pair[1].stage.number();
        }
        let count_of = |stage| plan.waypoints.iter().filter(|w| w.stage == stage).count();
        prop_assert_eq!(count_of(Stage::Horizontal), plan.horizontal.path.len());
        prop_assert_eq!(count_of(Stage::Vertical), plan.vertical.path.len() - 1);
        prop_assert_eq!(count_of(Stage::Drag), plan.drag.path.len() - 1);
    }

    #[test]
    fn rotating_the_pattern_rotates_d(
        params in params_strategy(),
        center in prop::array::uniform3(-1.0f64..1.0),
        side in 0.01f64..0.08,
        height in 0.01f64..0.08,
        pattern in prop::array::uniform4(prop::array::uniform9(any::<bool>())),
    ) {
        let target = TargetBox::new(center, [side, side, height]).expect("valid");
        let counts = counts_of(&pattern, params.min_points);
        let rotated = counts_of(&rotate_pattern(&pattern), params.min_points);
        let (_, plan) = plan_case(&params, target, &counts);
        let (_, rotated_plan) = plan_case(&params, target, &rotated);
        prop_assert_eq!(plan.horizontal.strategy, rotated_plan.horizontal.strategy);
        prop_assert_eq!(plan.horizontal.n_h, rotated_plan.horizontal.n_h);
        let layer4_occupied = |block: BlockName| pattern[3][block.index()];
        let deciding_members: Box<dyn Fn(BlockName) -> bool> = match plan.horizontal.strategy {
            HorizontalStrategy::Single => Box::new(layer4_occupied),
            _ => Box::new(move |block| !layer4_occupied(block)),
        };
        let sizes: Vec<usize> = planner::groups(&BlockName::RING, Topology::Ring, deciding_members)
            .iter()
            .map(|group| group.len())
            .collect();
        let largest = sizes.iter().copied().max().unwrap_or(0);
        let unique = sizes.iter().filter(|&&size| size == largest).count() == 1;
        if plan.horizontal.strategy != HorizontalStrategy::None
            && unique
            && !plan.horizontal.group.is_empty()
        {
            let d = plan.horizontal.direction;
            let expected = Vector2::new(-d.y, d.x);
            prop_assert!((rotated_plan.horizontal.direction - expected).norm() < EPS,
                "{:?} rotated is {:?}, got {:?}", d, expected, rotated_plan.horizontal.direction);
        }
        if plan.vertical.strategy == VerticalStrategy::Zigzag && plan.vertical.axis != Vector2::x() {
            let axis = plan.vertical.axis;
            let expected = Vector2::new(-axis.y, axis.x);
            prop_assert!((rotated_plan.vertical.axis - expected).norm() < EPS);
        }
    }

    #[test]
    fn counts_equal_a_brute_force_count(
        params in params_strategy(),
        targets in prop::collection::vec(target_strategy(), 1..4),
        cloud in prop::collection::vec((0usize..4, prop::array::uniform3(-1.2f32..1.2), prop::array::uniform3(0usize..5)), 0..400),
    ) {
        let rois: Vec<Roi> = targets.iter().map(|&t| Roi::new(t, &params)).collect();
        // Points: random, NaN, on block and target faces, and near each target.
        let points: Vec<[f32; 3]> = cloud
            .iter()
            .enumerate()
            .map(|(i, (kind, random, pick))| {
                let roi = &rois[i % rois.len()];
                let (low, high) = roi.bounds();
                let edge = |axis: usize| {
                    let blocks: Vec<_> = roi.blocks().collect();
                    let block = &blocks[(pick[axis] * 7 + i) % blocks.len()];
                    if pick[axis] % 2 == 0 { block.min[axis] } else { block.max[axis] }
                };
                match kind {
                    0 => *random,
                    1 => [f32::NAN, random[1], random[2]],
                    2 => [edge(0) as f32, edge(1) as f32, edge(2) as f32],
                    _ => {
                        let scale = |axis: usize| {
                            let unit = (f64::from(random[axis]) + 1.2) / 2.4;
                            (low[axis] + unit * (high[axis] - low[axis])) as f32
                        };
                        [scale(0), scale(1), scale(2)]
                    }
                }
            })
            .collect();
        let together = roi::count_points_for_targets(&rois, &points);
        for (roi, counted_together) in rois.iter().zip(&together) {
            let expected = brute_force(roi, &points);
            prop_assert_eq!(roi::count_points(roi, &points), expected);
            prop_assert_eq!(*counted_together, expected);
        }
    }
}

/// 36 independent half-open box tests per point, and the target box excluded.
#[test]
fn more_targets_than_one_pass_takes_count_like_a_brute_force() {
    // The counters take 64 RoIs per pass over the cloud; 150 need three passes.
    let params = Params::default();
    let rois: Vec<Roi> = (0..150)
        .map(|index| {
            let f = index as f64;
            let center = [(f * 0.37).sin() * 0.08, (f * 0.61).cos() * 0.08, f * 1e-4];
            Roi::new(
                TargetBox::new(center, [0.03, 0.03, 0.04]).expect("target"),
                &params,
            )
        })
        .collect();
    let points: Vec<[f32; 3]> = (0..5_000)
        .map(|i| {
            let f = i as f32;
            [
                ((f * 0.618).fract() - 0.5) * 0.3,
                ((f * 0.414).fract() - 0.5) * 0.3,
                ((f * 0.732).fract() - 0.5) * 0.2,
            ]
        })
        .collect();
    let together = roi::count_points_for_targets(&rois, &points);
    assert_eq!(together.len(), rois.len());
    for (roi, counts) in rois.iter().zip(&together) {
        assert_eq!(*counts, brute_force(roi, &points));
    }
    assert!(together[149].counts.iter().flatten().sum::<u32>() > 0);
}

fn brute_force(roi: &Roi, points: &[[f32; 3]]) -> BlockCounts {
    let target_min = roi.target.center - roi.target.size / 2.0;
    let target_max = roi.target.center + roi.target.size / 2.0;
    let inside = |p: &[f64; 3], min: &Point3<f64>, max: &Point3<f64>| {
        (0..3).all(|axis| p[axis] >= min[axis] && p[axis] < max[axis])
    };
    let mut counts = BlockCounts::default();
    for point in points {
        let p = point.map(f64::from);
        if inside(&p, &target_min, &target_max) {
            continue;
        }
        for block in roi.blocks() {
            if inside(&p, &block.min, &block.max) {
                let count = counts.get(block.layer, block.name);
                counts.set(block.layer, block.name, count + 1);
            }
        }
    }
    counts
}

fn counts_of(pattern: &[[bool; 9]; 4], min_points: u32) -> BlockCounts {
    let mut counts = BlockCounts::default();
    for layer in Layer::ALL {
        for block in BlockName::ALL {
            if pattern[layer.index()][block.index()] {
                counts.set(layer, block, min_points);
            }
        }
    }
    counts
}

/// The pattern turned 90° counter-clockwise about z: the block at grid step (x, y) moves to
/// (-y, x).
fn rotate_pattern(pattern: &[[bool; 9]; 4]) -> [[bool; 9]; 4] {
    let column_of = |step: i8| match step {
        -1 => Column::L,
        0 => Column::C,
        _ => Column::R,
    };
    let row_of = |step: i8| match step {
        -1 => Row::F,
        0 => Row::C,
        _ => Row::R,
    };
    let mut rotated = [[false; 9]; 4];
    for layer in 0..4 {
        for block in BlockName::ALL {
            let (x, y) = (block.column.step(), block.row.step());
            let turned = BlockName::new(column_of(-y), row_of(x));
            rotated[layer][turned.index()] = pattern[layer][block.index()];
        }
    }
    rotated
}
