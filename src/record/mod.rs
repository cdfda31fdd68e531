//! Rerun logging: turns an analysis (cloud, targets, block counts, plans, parameters) into log
//! calls on a `rerun::RecordingStream`, whatever its sink (a file, memory, the app's viewer).
//!
//! Entity paths (a contract; keep them stable):
//! - `cloud`: the finite points, in their colours (grey without), once per frame;
//!   `cloud/obstacles`: the points that fall in an occupied block, recoloured;
//!   `cloud/filtered`: the points the HSI filter dropped (left out of the default view);
//! - `targets/{id}/fruit`: the target as an ellipsoid; `targets/{id}/fruit/box`: its box;
//! - `targets/{id}/roi/layer{1..4}/{name}`: the 36 blocks (`Boxes3D`): free blocks a faint
//!   wireframe, occupied ones a clear outline, amber to red by count relative to
//!   `min_points`, named `L_F 37` (the label itself drawn by `labels`);
//!   `targets/{id}/roi/occupied_fill`: the occupied blocks' light fill, one batch;
//! - `targets/{id}/labels/{occupied,free,fruit}`: the labels, near-white with a coloured
//!   marker (free blocks' hidden unless asked for; see [`labels`]);
//! - `targets/{id}/plan/stage{1,2,3}`: each stage's path (`LineStrips3D`, the paper's paths 1,
//!   2, 3); `targets/{id}/plan/stage1/direction` and `.../stage3/direction`: `D` as an arrow;
//! - `targets/{id}/gripper`: the gripper mesh, posed by a `Transform3D` on the `pick` timeline
//!   (seconds, [`PICK_SAMPLES_PER_SECOND`] samples a second and every waypoint); `targets/{id}/trail`: the path
//!   travelled so far;
//! - `targets/{id}/decision`: a markdown document with the stages, reasons, counts grids,
//!   waypoints and parameters;
//! - `targets/{id}/contacts/stage{1,2,3}`: the obstacle points each stage's fingers sweep
//!   through; `.../contacts/closing`: those between the fingers at the closing pose
//!   (kinematic model: points do not move);
//! - `targets/{id}/highlight`: in the app, the block under the pointer in the panel's grids.
//!
//! Everything of a frame is logged at `pick` = 0 (and `frame` = N for bags), so it shows
//! whichever of the two timelines is selected.

mod blueprint;
mod camera;
mod camera_view;
pub mod charts;
mod document;
mod ghost;
mod gripper;
pub mod labels;
mod prepared;
pub mod series;
mod source;

pub use document::{CloudFacts, decision_markdown, outcome_markdown};

use crate::model::{BlockCounts, BlockName, Cloud, Layer, Params};
use crate::perception::hsi::{FilterResult, HsiFilter};
use crate::planner::Plan;
use crate::roi::Roi;
use rerun::{RecordingStream, RecordingStreamError};
use std::time::Duration;

/// The `pick` timeline: the gripper's motion, in seconds from the start of the pick.
pub const PICK_TIMELINE: &str = "pick";
/// The `frame` timeline: the index of a bag's frame.
pub const FRAME_TIMELINE: &str = "frame";
/// The `ros_time` timeline: a bag frame's header stamp, so that frames line up with every
/// other topic of the bag.
pub const ROS_TIME_TIMELINE: &str = "ros_time";

/// Where a bag's frame sits in time: its index and its header stamp.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameTime {
    pub index: i64,
    pub stamp_ns: Option<u64>,
}
/// Gripper pose samples per second on the `pick` timeline.
pub const PICK_SAMPLES_PER_SECOND: f64 = 60.0;

/// A recording that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("rerun: {0}")]
    Rerun(#[from] RecordingStreamError),
    #[error("rerun serialization: {0}")]
    Serialization(#[from] rerun::SerializationError),
    #[error("rerun: {0}")]
    Flush(#[from] rerun::sink::SinkFlushError),
    #[error("the session's source: {}", .0.message)]
    Source(#[source] crate::formats::FormatError),
}

/// One planned target of a frame.
pub struct TargetRecord<'a> {
    pub id: &'a str,
    pub roi: &'a Roi,
    pub counts: &'a BlockCounts,
    pub plan: &'a Plan,
    /// What the gripper touches (indices into the frame's cloud), when planned on a cloud.
    pub contacts: Option<&'a crate::perception::contacts::Contacts>,
    /// The arm's executed path against the plan: its frame and the largest deviation per
    /// stage (metres), when a bag has the gripper frame on `/tf`.
    pub executed: Option<(&'a str, [Option<f64>; 3])>,
    /// The decisions over perturbed boxes, when worked out (a session's recording).
    pub robustness: Option<&'a crate::perception::robustness::Robustness>,
}

/// What a recording is about, for its documents.
pub struct RecordContext<'a> {
    /// The session or input the analysis came from.
    pub title: &'a str,
    pub params: &'a Params,
    /// Outcome labels per target id, as markdown lines, when the session has some.
    pub outcomes: &'a [(String, String)],
}

/// One frame of an analysis: its cloud (none when planning from occupancy alone) and targets.
pub struct FrameRecord<'a> {
    /// The frame's index and stamp on the `frame` and `ros_time` timelines, for multi-frame
    /// inputs.
    pub frame: Option<FrameTime>,
    pub cloud: Option<&'a Cloud>,
    pub targets: &'a [TargetRecord<'a>],
    /// The HSI filter applied to `cloud` and what it kept, when one was.
    pub filter: Option<(&'a HsiFilter, &'a FilterResult)>,
    /// The robot's camera, when the input placed it (a bag with TF, a session).
    pub camera: Option<&'a crate::input::CameraPose>,
}

const GREY: [u8; 3] = [150, 150, 150];
const OBSTACLE: [u8; 3] = [255, 90, 0];
const FRUIT: [u8; 4] = [220, 30, 50, 160];
const FREE_BLOCK: [u8; 4] = [170, 170, 170, 70];
/// Stage colours: paths 1 (blue), 2 (green), 3 (magenta).
const STAGE_COLOURS: [[u8; 3]; 3] = [[40, 120, 255], [40, 190, 90], [230, 60, 210]];

fn colour(rgb: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2])
}

fn rgba(rgba: [u8; 4]) -> rerun::Color {
    rerun::Color::from_unmultiplied_rgba(rgba[0], rgba[1], rgba[2], rgba[3])
}

/// Whether the filter kept point `index` (all are kept without a filter).
fn is_kept(kept: Option<&[bool]>, index: usize) -> bool {
    kept.is_none_or(|kept| kept.get(index).copied().unwrap_or(true))
}

/// The fill colour of an occupied block: from orange at `min_points` to deep red at 4x it.
pub fn occupied_colour(count: u32, min_points: u32) -> [u8; 4] {
    let ratio = (f64::from(count) / f64::from(min_points.max(1))).clamp(1.0, 4.0);
    let shade = (ratio - 1.0) / 3.0;
    let mix = |low: f64, high: f64| (low + (high - low) * shade).round() as u8;
    [mix(255.0, 170.0), mix(160.0, 20.0), mix(40.0, 30.0), 95]
}

fn point(p: nalgebra::Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// Sets the time of everything a frame logs: `pick` = 0 and, for bags, `frame` = N and
/// `ros_time` = the frame's stamp.
fn set_frame_time(rec: &RecordingStream, frame: Option<FrameTime>) {
    rec.reset_time();
    if let Some(frame) = frame {
        rec.set_time_sequence(FRAME_TIMELINE, frame.index);
        if let Some(stamp_ns) = frame.stamp_ns.and_then(|s| i64::try_from(s).ok()) {
            rec.set_time(
                ROS_TIME_TIMELINE,
                rerun::TimeCell::from_timestamp_nanos_since_epoch(stamp_ns),
            );
        }
    }
    rec.set_time(PICK_TIMELINE, Duration::ZERO);
}

/// A name as an entity path part or a file name: letters, digits, `-` and `_` kept, every
/// other character (which paths reserve) replaced by `_`.
pub fn safe_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The entity path of a block.
pub fn block_path(target_id: &str, layer: Layer, block: BlockName) -> String {
    format!("targets/{target_id}/roi/layer{}/{block}", layer.number())
}

/// Logs a target's fruit and its 36 blocks (what moves when geometry or counts change).
pub fn log_blocks(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    target: &TargetRecord<'_>,
    params: &Params,
) -> Result<(), RecordError> {
    set_frame_time(rec, frame);
    for (path, batches) in block_entities(target, params) {
        rec.log(path, &batches)?;
    }
    Ok(())
}

/// A target's fruit and its 36 blocks as entities built for logging (see [`log_blocks`]).
pub(crate) fn block_entities(
    target: &TargetRecord<'_>,
    params: &Params,
) -> Vec<(String, Vec<rerun::SerializedComponentBatch>)> {
    use rerun::AsComponents;
    let fruit = target.roi.target;
    let half = |v: f64| (v / 2.0) as f32;
    let half_size = [half(fruit.size.x), half(fruit.size.y), half(fruit.size.z)];
    let base = format!("targets/{}", target.id);
    let mut entities = vec![
        (
            format!("{base}/fruit"),
            rerun::Ellipsoids3D::from_centers_and_half_sizes([point(fruit.center)], [half_size])
                .with_colors([rgba(FRUIT)])
                .with_fill_mode(rerun::FillMode::Solid)
                // Its label is `labels/fruit`: near-white, not red on red.
                .with_show_labels(false)
                .as_serialized_batches(),
        ),
        (
            format!("{base}/fruit/box"),
            rerun::Boxes3D::from_centers_and_half_sizes([point(fruit.center)], [half_size])
                .with_colors([colour([220, 30, 50])])
                .with_radii([0.0003])
                .as_serialized_batches(),
        ),
    ];
    // The occupied blocks' light fill, one batch per target: drawn over by nothing, it
    // leaves the fruit, the fingers and the path visible through it.
    let mut fill_centres = Vec::new();
    let mut fill_half_sizes = Vec::new();
    let mut fill_colours = Vec::new();
    for block in target.roi.blocks() {
        let count = target.counts.get(block.layer, block.name);
        let occupied = count >= params.min_points;
        let center = block.center();
        let half_size = (block.max - block.min) / 2.0;
        let half_size = [half_size.x as f32, half_size.y as f32, half_size.z as f32];
        let boxes = rerun::Boxes3D::from_centers_and_half_sizes([point(center)], [half_size])
            .with_labels([labels::block_label(block.name, count)])
            // The labels are drawn by `labels/*`, legibly.
            .with_show_labels(false);
        let boxes = if occupied {
            let [r, g, b] = labels::occupied_outline(count, params.min_points);
            fill_centres.push(point(center));
            fill_half_sizes.push(half_size);
            fill_colours.push(rgba([r, g, b, labels::OCCUPIED_FILL_ALPHA]));
            boxes
                .with_colors([colour([r, g, b])])
                .with_fill_mode(rerun::FillMode::MajorWireframe)
                .with_radii([0.0005])
        } else {
            boxes
                .with_colors([rgba(FREE_BLOCK)])
                .with_fill_mode(rerun::FillMode::MajorWireframe)
                .with_radii([0.0002])
        };
        entities.push((
            block_path(target.id, block.layer, block.name),
            boxes.as_serialized_batches(),
        ));
    }
    entities.push((
        format!("{base}/roi/occupied_fill"),
        rerun::Boxes3D::from_centers_and_half_sizes(fill_centres, fill_half_sizes)
            .with_colors(fill_colours)
            .with_fill_mode(rerun::FillMode::Solid)
            .with_show_labels(false)
            .as_serialized_batches(),
    ));
    entities.extend(labels::label_entities(target, params));
    entities
}

/// Logs a target's plan: the three stage paths, the direction arrows, the gripper's poses on
/// the `pick` timeline and its trail (what changes when any parameter changes).
pub fn log_plan(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    target: &TargetRecord<'_>,
    params: &Params,
) -> Result<(), RecordError> {
    log_plan_over(rec, frame, target, params, &[]).map(|_| ())
}

/// [`log_plan`] over an earlier plan of the same target, whose gripper and trail samples
/// were at `earlier_times`: those after this plan's end get this plan's last pose, so no
/// sample of a longer earlier plan outlives it on the `pick` timeline. Returns the times of
/// the samples logged (for the next plan over this one).
pub fn log_plan_over(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    target: &TargetRecord<'_>,
    params: &Params,
    earlier_times: &[f64],
) -> Result<Vec<f64>, RecordError> {
    set_frame_time(rec, frame);
    let base = format!("targets/{}", target.id);
    let plan = target.plan;
    let stages = [
        (
            &plan.horizontal.path,
            format!("1 {}", plan.horizontal.strategy.as_str()),
        ),
        (
            &plan.vertical.path,
            format!("2 {}", plan.vertical.strategy.as_str()),
        ),
        (
            &plan.drag.path,
            format!("3 {}", plan.drag.strategy.as_str()),
        ),
    ];
    for (index, (path, label)) in stages.iter().enumerate() {
        let strip: Vec<[f32; 3]> = path.iter().map(|&p| point(p)).collect();
        rec.log(
            format!("{base}/plan/stage{}", index + 1),
            &rerun::LineStrips3D::new([strip])
                .with_colors([colour(STAGE_COLOURS[index])])
                .with_radii([0.0012])
                .with_labels([format!("stage {label}")]),
        )?;
    }
    let center = target.roi.target.center;
    let arrows = [
        (
            "stage1",
            plan.horizontal.direction,
            target.roi.push_height(),
            0,
        ),
        ("stage3", plan.drag.direction, target.roi.target.top(), 2),
    ];
    for (stage, direction, height, colour_index) in arrows {
        let origin = [center.x as f32, center.y as f32, height as f32];
        let vector = [direction.x as f32, direction.y as f32, 0.0];
        rec.log(
            format!("{base}/plan/{stage}/direction"),
            &rerun::Arrows3D::from_vectors([vector])
                .with_origins([origin])
                .with_colors([colour(STAGE_COLOURS[colour_index])])
                .with_radii([0.0015]),
        )?;
    }
    let gripper_mesh = gripper::mesh(params);
    rec.log(format!("{base}/gripper"), &gripper_mesh)?;
    // The poses and the growing trail go out as columns: one chunk each, however long the pick.
    let mut samples = gripper::samples(plan, PICK_SAMPLES_PER_SECOND);
    if let Some(&(last_time, last_pose)) = samples.last() {
        samples.extend(
            earlier_times
                .iter()
                .filter(|&&t| t > last_time)
                .map(|&t| (t, last_pose)),
        );
    }
    let sample_times: Vec<f64> = samples.iter().map(|&(t, _)| t).collect();
    let translations: Vec<[f32; 3]> = samples.iter().map(|&(_, p)| point(p)).collect();
    // The path travelled so far: the waypoints passed, then the gripper. Samples between two
    // waypoints lie on their segment, so this is the line through every earlier sample, in
    // as many points as waypoints rather than samples (a strip per sample: quadratic else).
    let trails: Vec<rerun::components::LineStrip3D> = samples
        .iter()
        .map(|&(t, position)| {
            let passed = plan
                .waypoints
                .iter()
                .take_while(|waypoint| waypoint.t < t - 1e-9)
                .map(|waypoint| point(waypoint.position));
            rerun::components::LineStrip3D::from_iter(
                passed.chain(std::iter::once(point(position))),
            )
        })
        .collect();
    let mut indexes = vec![rerun::TimeColumn::new_duration_secs(
        PICK_TIMELINE,
        samples.iter().map(|&(t, _)| t),
    )];
    if let Some(frame) = frame {
        indexes.push(rerun::TimeColumn::new_sequence(
            FRAME_TIMELINE,
            std::iter::repeat_n(frame.index, samples.len()),
        ));
        if let Some(stamp_ns) = frame.stamp_ns.and_then(|s| i64::try_from(s).ok()) {
            indexes.push(rerun::TimeColumn::new_timestamp_nanos_since_epoch(
                ROS_TIME_TIMELINE,
                std::iter::repeat_n(stamp_ns, samples.len()),
            ));
        }
    }
    rec.send_columns(
        format!("{base}/gripper"),
        indexes.clone(),
        rerun::Transform3D::update_fields()
            .with_many_translation(translations)
            .columns_of_unit_batches()?,
    )?;
    rec.send_columns(
        format!("{base}/trail"),
        indexes,
        rerun::LineStrips3D::update_fields()
            .with_strips(trails)
            .columns_of_unit_batches()?,
    )?;
    rec.log(
        format!("{base}/trail"),
        &rerun::LineStrips3D::update_fields()
            .with_colors([colour([250, 220, 40])])
            .with_radii([0.0008]),
    )?;
    Ok(sample_times)
}

/// Logs the points each stage touches (`targets/{id}/contacts/stage{1,2,3}`, in the stage's
/// colour) and the mis-capture risks at the closing pose (`.../contacts/closing`, white).
pub fn log_contacts(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    cloud: &Cloud,
    target: &TargetRecord<'_>,
) -> Result<(), RecordError> {
    let Some(contacts) = target.contacts else {
        return Ok(());
    };
    set_frame_time(rec, frame);
    let points_of = |indices: &[usize]| -> Vec<[f32; 3]> {
        indices
            .iter()
            .filter_map(|&i| cloud.positions.get(i).copied())
            .collect()
    };
    let base = format!("targets/{}/contacts", target.id);
    for (stage, touched) in contacts.stages.iter().enumerate() {
        rec.log(
            format!("{base}/stage{}", stage + 1),
            &rerun::Points3D::new(points_of(&touched.points))
                .with_colors([colour(STAGE_COLOURS[stage])])
                .with_radii([0.0016]),
        )?;
    }
    rec.log(
        format!("{base}/closing"),
        &rerun::Points3D::new(points_of(&contacts.mis_capture))
            .with_colors([colour([255, 255, 255])])
            .with_radii([0.0018]),
    )?;
    Ok(())
}

/// The entity path of a target's highlighted block (the app's hover).
pub fn highlight_path(target_id: &str) -> String {
    format!("targets/{target_id}/highlight")
}

/// Draws `block` of a target as a bright outline over its block, or clears the outline.
pub fn log_highlight(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    target: &TargetRecord<'_>,
    block: Option<(Layer, BlockName)>,
) -> Result<(), RecordError> {
    set_frame_time(rec, frame);
    let path = highlight_path(target.id);
    match block {
        Some((layer, name)) => {
            let block = target.roi.block(layer, name);
            let half_size = (block.max - block.min) / 2.0;
            rec.log(
                path,
                &rerun::Boxes3D::from_centers_and_half_sizes(
                    [point(block.center())],
                    [[half_size.x as f32, half_size.y as f32, half_size.z as f32]],
                )
                .with_colors([colour([255, 240, 0])])
                .with_radii([0.0009])
                .with_labels([format!(
                    "layer {} {name} {}",
                    layer.number(),
                    target.counts.get(layer, name)
                )]),
            )?;
        }
        None => rec.log(path, &rerun::Clear::flat())?,
    }
    Ok(())
}

/// Logs a target's decision document.
pub fn log_decision(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    context: &RecordContext<'_>,
    target: &TargetRecord<'_>,
    cloud: Option<CloudFacts>,
    filter: Option<(&HsiFilter, &FilterResult)>,
) -> Result<(), RecordError> {
    set_frame_time(rec, frame);
    let markdown = decision_markdown(context, target, cloud, filter);
    rec.log(
        format!("targets/{}/decision", target.id),
        &rerun::TextDocument::from_markdown(markdown),
    )?;
    Ok(())
}

/// Logs a whole frame: cloud, then for each target its blocks, plan and decision.
pub fn log_frame(
    rec: &RecordingStream,
    context: &RecordContext<'_>,
    frame: &FrameRecord<'_>,
) -> Result<(), RecordError> {
    if frame.frame.is_none_or(|time| time.index == 0) {
        set_frame_time(rec, frame.frame);
        rec.log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    }
    if let Some(camera) = frame.camera {
        log_camera(rec, frame.frame, camera)?;
    }
    if let Some(cloud) = frame.cloud {
        let kept = frame.filter.map(|(_, result)| result.kept.as_slice());
        PreparedLog::whole(cloud, frame.targets, context.params, kept, frame.camera)
            .log(rec, frame.frame)?;
    }
    if let (Some(camera), Some(cloud)) = (frame.camera, frame.cloud) {
        log_camera_view(rec, frame.frame, camera, frame.targets, context.params)?;
        camera_view::log_camera_depth(rec, frame.frame, cloud, camera)?;
    }
    let facts = frame.cloud.map(CloudFacts::of);
    for target in frame.targets {
        log_blocks(rec, frame.frame, target, context.params)?;
        // As the app opens: the free blocks' labels hidden (the viewer's selection panel
        // turns them on: `targets/{id}/labels/free`, Show labels).
        labels::log_free_labels_shown(rec, target.id, false)?;
        log_plan(rec, frame.frame, target, context.params)?;
        if let Some(cloud) = frame.cloud {
            log_contacts(rec, frame.frame, cloud, target)?;
        }
        log_decision(rec, frame.frame, context, target, facts, frame.filter)?;
        if let Some(time) = frame.frame {
            series::log_series(rec, time, target, context.params)?;
        }
    }
    rec.reset_time();
    Ok(())
}

pub use blueprint::{
    BagLayout, send_bag_blueprint, send_blueprint, send_blueprint_with_panels, send_layout,
};
pub use camera::log_camera;
pub use camera_view::log_camera_view;
pub use ghost::{clear_ghost_plan, log_ghost_plan};
pub use prepared::PreparedLog;
pub use series::{log_executed_path, log_executed_strip, log_series};
pub use source::log_source;
