//! The A/B ghost: a target's other plan (`targets/{id}/ab/stage{1,2,3}`), drawn as a wide
//! translucent grey line so that where it lies on the solid path it shows as a halo round it.

use super::{FrameTime, RecordError, point, set_frame_time};
use crate::planner::Plan;
use rerun::RecordingStream;

/// Logs `plan` as target `id`'s ghost, each stage labelled `"{name}: stage N strategy"`.
pub fn log_ghost_plan(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    id: &str,
    plan: &Plan,
    name: &str,
) -> Result<(), RecordError> {
    set_frame_time(rec, frame);
    let stages = [
        (&plan.horizontal.path, plan.horizontal.strategy.as_str()),
        (&plan.vertical.path, plan.vertical.strategy.as_str()),
        (&plan.drag.path, plan.drag.strategy.as_str()),
    ];
    for (index, (path, strategy)) in stages.iter().enumerate() {
        let strip: Vec<[f32; 3]> = path.iter().map(|&p| point(p)).collect();
        rec.log(
            format!("targets/{id}/ab/stage{}", index + 1),
            &rerun::LineStrips3D::new([strip])
                .with_colors([rerun::Color::from_unmultiplied_rgba(235, 235, 235, 120)])
                .with_radii([0.0024])
                .with_labels([format!("{name}: stage {} {strategy}", index + 1)])
                // Named for a reader of the recording; not drawn over the solid path's labels.
                .with_show_labels(false),
        )?;
    }
    rec.reset_time();
    Ok(())
}

/// Removes target `id`'s ghost (A/B turned off).
pub fn clear_ghost_plan(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    id: &str,
) -> Result<(), RecordError> {
    set_frame_time(rec, frame);
    rec.log(format!("targets/{id}/ab"), &rerun::Clear::recursive())?;
    rec.reset_time();
    Ok(())
}
