//! A bag's decisions over time: per target, one scalar series per quantity, on the `frame`
//! and `ros_time` timelines, so that scrubbing a bag shows where a decision flips:
//! `series/{id}/{stage}` is the stage's strategy as its place in the planner's order
//! (horizontal none 0, single 1, zig-zag 2; vertical straight 0, zig-zag 1; drag none 0,
//! drag 1), `series/{id}/n_h` the largest free ring group, `series/{id}/occupied/layer{N}`
//! the occupied blocks of each layer, and `series/{id}/contacts` the obstacle points the
//! gripper touches over its path. The arm's executed path, when the bag has the gripper
//! frame on `/tf`: `arm/executed` (the whole path) and `arm/gripper` (where the gripper is
//! at each `/tf` sample, on `ros_time`).

use super::{FrameTime, ROS_TIME_TIMELINE, RecordError, TargetRecord, set_frame_time};
use crate::model::{BlockName, Layer, Params};
use crate::planner::{Stage, Strategy};
use rerun::RecordingStream;

/// Where `strategy` sits among its stage's options.
pub fn strategy_number(strategy: Strategy) -> usize {
    Strategy::options(strategy.stage())
        .iter()
        .position(|option| *option == strategy)
        .unwrap_or(0)
}

/// Logs one frame's point of every series of `target`.
pub fn log_series(
    rec: &RecordingStream,
    time: FrameTime,
    target: &TargetRecord<'_>,
    params: &Params,
) -> Result<(), RecordError> {
    set_frame_time(rec, Some(time));
    let base = format!("series/{}", target.id);
    let plan = target.plan;
    for (stage, strategy) in [
        (
            Stage::Horizontal,
            Strategy::Horizontal(plan.horizontal.strategy),
        ),
        (Stage::Vertical, Strategy::Vertical(plan.vertical.strategy)),
        (Stage::Drag, Strategy::Drag(plan.drag.strategy)),
    ] {
        rec.log(
            format!("{base}/{}", stage.as_str()),
            &rerun::Scalars::single(strategy_number(strategy) as f64),
        )?;
    }
    rec.log(
        format!("{base}/n_h"),
        &rerun::Scalars::single(plan.horizontal.n_h as f64),
    )?;
    for layer in Layer::ALL {
        let occupied = BlockName::ALL
            .iter()
            .filter(|block| target.counts.is_occupied(layer, **block, params.min_points))
            .count();
        rec.log(
            format!("{base}/occupied/layer{}", layer.number()),
            &rerun::Scalars::single(occupied as f64),
        )?;
    }
    if let Some(contacts) = target.contacts {
        let mut touched: Vec<usize> = contacts
            .stages
            .iter()
            .flat_map(|stage| stage.points.iter().copied())
            .collect();
        touched.sort_unstable();
        touched.dedup();
        rec.log(
            format!("{base}/contacts"),
            &rerun::Scalars::single(touched.len() as f64),
        )?;
    }
    Ok(())
}

/// Logs the arm's executed path (`(stamp, position in the RoI frame)` samples): the whole
/// path, and the gripper at each stamp on `ros_time`.
pub fn log_executed_path(
    rec: &RecordingStream,
    path: &[(u64, nalgebra::Point3<f64>)],
) -> Result<(), RecordError> {
    let positions = log_executed_strip(rec, path)?;
    let stamps: Vec<i64> = path
        .iter()
        .map(|(stamp, _)| i64::try_from(*stamp).unwrap_or(i64::MAX))
        .collect();
    rec.send_columns(
        "arm/gripper",
        [rerun::TimeColumn::new_timestamp_nanos_since_epoch(
            ROS_TIME_TIMELINE,
            stamps,
        )],
        rerun::Points3D::update_fields()
            .with_positions(positions)
            .columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// Logs the arm's whole executed path as one line (`arm/executed`, static: the app, which
/// shows one frame on the `pick` timeline, draws it so); returns its positions.
pub fn log_executed_strip(
    rec: &RecordingStream,
    path: &[(u64, nalgebra::Point3<f64>)],
) -> Result<Vec<[f32; 3]>, RecordError> {
    let positions: Vec<[f32; 3]> = path
        .iter()
        .map(|(_, p)| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    rec.log_static(
        "arm/executed",
        &rerun::LineStrips3D::new([positions.clone()])
            .with_colors([rerun::Color::from_rgb(250, 200, 40)])
            .with_radii([0.0006]),
    )?;
    Ok(positions)
}
