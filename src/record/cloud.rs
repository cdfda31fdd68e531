//! A frame's cloud entities (`cloud`, `cloud/filtered`, `cloud/obstacles`, and the robot
//! camera's colour image) built ahead of logging. Building them is a pass over every point,
//! the costly part of logging a frame, so the app builds them on a background thread and the
//! thread that logs only hands them over.

use super::{
    FrameTime, GREY, OBSTACLE, RecordError, TargetRecord, colour, is_kept, set_frame_time,
};
use crate::input::CameraPose;
use crate::model::{Cloud, Params};
use rerun::RecordingStream;

/// A frame's cloud entities, built and ready to log (built on one thread, logged on another).
pub struct CloudParts {
    points: Vec<(&'static str, rerun::Points3D)>,
    image: Option<rerun::Image>,
}

impl CloudParts {
    /// The whole cloud: the points the HSI filter kept (all, without `kept`) in their colours
    /// (grey without), those it dropped on `cloud/filtered`, the points in an occupied block,
    /// and the camera's colour image when the cloud is its organized image.
    pub fn whole(
        cloud: &Cloud,
        targets: &[TargetRecord<'_>],
        params: &Params,
        kept: Option<&[bool]>,
        camera: Option<&CameraPose>,
    ) -> CloudParts {
        let is_kept = |index: usize| is_kept(kept, index);
        let finite = |p: &[f32; 3]| p.iter().all(|v| v.is_finite());
        let select = |keep: bool| -> (Vec<[f32; 3]>, Vec<rerun::Color>) {
            let chosen = cloud
                .positions
                .iter()
                .enumerate()
                .filter(|&(index, p)| finite(p) && is_kept(index) == keep);
            match &cloud.colours {
                Some(colours) => chosen
                    .map(|(index, p)| (*p, colour(colours.get(index).copied().unwrap_or(GREY))))
                    .unzip(),
                None => (chosen.map(|(_, p)| *p).collect(), vec![colour(GREY)]),
            }
        };
        let (positions, colours) = select(true);
        let mut points = vec![(
            "cloud",
            rerun::Points3D::new(positions)
                .with_colors(colours)
                .with_radii([0.0008]),
        )];
        if kept.is_some() {
            let (dropped, _) = select(false);
            points.push((
                "cloud/filtered",
                rerun::Points3D::new(dropped)
                    .with_colors([colour([150, 90, 200])])
                    .with_radii([0.0008]),
            ));
        }
        points.push(obstacle_points(cloud, targets, params, kept));
        CloudParts {
            points,
            image: camera.and_then(|camera| super::camera_view::camera_image(cloud, camera)),
        }
    }

    /// Only `cloud/obstacles`: the (kept) points that lie in an occupied block of any target,
    /// and so not in a target's own box. What changes when the blocks move or `min_points`
    /// changes.
    pub fn obstacles(
        cloud: &Cloud,
        targets: &[TargetRecord<'_>],
        params: &Params,
        kept: Option<&[bool]>,
    ) -> CloudParts {
        CloudParts {
            points: vec![obstacle_points(cloud, targets, params, kept)],
            image: None,
        }
    }

    /// The same parts without the camera's image (for a recording that has it already).
    pub fn without_image(self) -> CloudParts {
        CloudParts {
            image: None,
            ..self
        }
    }

    /// Logs the parts at `frame`.
    pub fn log(&self, rec: &RecordingStream, frame: Option<FrameTime>) -> Result<(), RecordError> {
        set_frame_time(rec, frame);
        for (path, points) in &self.points {
            rec.log(*path, points)?;
        }
        if let Some(image) = &self.image {
            rec.log(super::camera_view::CAMERA_COLOUR_PATH, image)?;
        }
        Ok(())
    }
}

/// Logs the whole cloud ([`CloudParts::whole`], without a camera image).
pub fn log_cloud(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    cloud: &Cloud,
    targets: &[TargetRecord<'_>],
    params: &Params,
    kept: Option<&[bool]>,
) -> Result<(), RecordError> {
    CloudParts::whole(cloud, targets, params, kept, None).log(rec, frame)
}

/// Logs `cloud/obstacles` ([`CloudParts::obstacles`]).
pub fn log_obstacles(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    cloud: &Cloud,
    targets: &[TargetRecord<'_>],
    params: &Params,
    kept: Option<&[bool]>,
) -> Result<(), RecordError> {
    CloudParts::obstacles(cloud, targets, params, kept).log(rec, frame)
}

fn obstacle_points(
    cloud: &Cloud,
    targets: &[TargetRecord<'_>],
    params: &Params,
    kept: Option<&[bool]>,
) -> (&'static str, rerun::Points3D) {
    let is_kept = |index: usize| is_kept(kept, index);
    let occupied_blocks: Vec<Vec<crate::roi::Block>> = targets
        .iter()
        .map(|target| {
            target
                .roi
                .blocks()
                .filter(|b| {
                    target
                        .counts
                        .is_occupied(b.layer, b.name, params.min_points)
                })
                .collect()
        })
        .collect();
    let obstacles: Vec<[f32; 3]> = cloud
        .positions
        .iter()
        .enumerate()
        .filter(|&(index, _)| is_kept(index))
        .map(|(_, p)| p)
        .filter(|p| {
            let q = nalgebra::Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            targets
                .iter()
                .zip(&occupied_blocks)
                .any(|(target, blocks)| {
                    let (low, high) = target.roi.bounds();
                    crate::model::within_half_open(&low, &high, &q)
                        && !target.roi.target.contains(&q)
                        && blocks.iter().any(|block| block.contains(&q))
                })
        })
        .copied()
        .collect();
    (
        "cloud/obstacles",
        rerun::Points3D::new(obstacles)
            .with_colors([colour(OBSTACLE)])
            .with_radii([0.0012]),
    )
}
