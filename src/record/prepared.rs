//! A frame's costly entities built ahead of logging: the cloud's (`cloud`, `cloud/filtered`,
//! `cloud/obstacles`, a pass over every point), the robot camera's colour image, and the
//! targets' blocks (108 small archetypes for 3 targets). The app builds them on a background
//! thread, with the analysis they show, and the UI thread only hands them over.

use super::{
    FrameTime, GREY, OBSTACLE, RecordError, TargetRecord, colour, is_kept, set_frame_time,
};
use crate::input::CameraPose;
use crate::model::{Cloud, Params};
use rerun::RecordingStream;

/// A frame's entities, built and ready to log (built on one thread, logged on another).
pub struct PreparedLog {
    points: Vec<(&'static str, rerun::Points3D)>,
    image: Option<rerun::Image>,
    /// The targets' fruit and blocks, when built ([`PreparedLog::with_blocks`]).
    blocks: Vec<(String, Vec<rerun::SerializedComponentBatch>)>,
}

impl PreparedLog {
    /// The whole cloud: the points the HSI filter kept (all, without `kept`) in their colours
    /// (grey without), those it dropped on `cloud/filtered`, the points in an occupied block,
    /// and the camera's colour image when the cloud is its organized image.
    pub fn whole(
        cloud: &Cloud,
        targets: &[TargetRecord<'_>],
        params: &Params,
        kept: Option<&[bool]>,
        camera: Option<&CameraPose>,
    ) -> PreparedLog {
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
        PreparedLog {
            points,
            image: camera.and_then(|camera| super::camera_view::camera_image(cloud, camera)),
            blocks: Vec::new(),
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
    ) -> PreparedLog {
        PreparedLog {
            points: vec![obstacle_points(cloud, targets, params, kept)],
            image: None,
            blocks: Vec::new(),
        }
    }

    /// The same, with every target's fruit and 36 blocks built too.
    pub fn with_blocks(mut self, targets: &[TargetRecord<'_>], params: &Params) -> PreparedLog {
        self.blocks = targets
            .iter()
            .flat_map(|target| super::block_entities(target, params))
            .collect();
        self
    }

    /// Whether it holds the targets' blocks (else they are logged apart).
    pub fn has_blocks(&self) -> bool {
        !self.blocks.is_empty()
    }

    /// The same parts without the camera's image (for a recording that has it already).
    pub fn without_image(self) -> PreparedLog {
        PreparedLog {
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
        for (path, batches) in &self.blocks {
            rec.log(path.as_str(), batches)?;
        }
        Ok(())
    }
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
