//! What the robot's camera saw, with the analysis drawn over it: on `camera/image` (under
//! the camera's pinhole) the colour image the frame was coloured by (rebuilt from the
//! organized cloud, one pixel a point), and on `camera/image/targets/{id}` the 36 blocks
//! (occupied ones outlined amber to red), the fruit box and the planned path on top, each
//! projected through the pinhole, and the occupied blocks' and the fruit's labels
//! (near-white, a coloured marker beside them). Edges behind or at the camera are left out, and the rest are clipped
//! to the image, so the view frames the image.

use super::{FrameTime, RecordError, TargetRecord, colour, set_frame_time};
use crate::input::CameraPose;
use crate::model::{Cloud, Params};
use crate::perception::deproject::Intrinsics;
use nalgebra::{Isometry3, Point3};
use rerun::RecordingStream;

/// Nearer than this to the camera plane (metres), an edge is not drawn.
const NEAREST_DEPTH: f64 = 0.01;

/// The pixel a point in the RoI frame projects to, when it lies in front of the camera.
fn project(
    camera_from_roi: &Isometry3<f64>,
    pinhole: &Intrinsics,
    point_in_roi: &Point3<f64>,
) -> Option<[f32; 2]> {
    let point_in_camera = camera_from_roi * point_in_roi;
    if point_in_camera.z < NEAREST_DEPTH {
        return None;
    }
    Some([
        (pinhole.fx * point_in_camera.x / point_in_camera.z + pinhole.cx) as f32,
        (pinhole.fy * point_in_camera.y / point_in_camera.z + pinhole.cy) as f32,
    ])
}

/// The part of segment `a`-`b` inside the image `width` x `height` (Liang-Barsky).
fn clip(segment: [[f32; 2]; 2], width: f32, height: f32) -> Option<[[f32; 2]; 2]> {
    let [a, b] = segment;
    let delta = [b[0] - a[0], b[1] - a[1]];
    let (mut enter, mut leave) = (0.0f32, 1.0f32);
    for (p, q) in [
        (-delta[0], a[0]),
        (delta[0], width - a[0]),
        (-delta[1], a[1]),
        (delta[1], height - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                enter = enter.max(r);
            } else {
                leave = leave.min(r);
            }
        }
    }
    (enter <= leave).then(|| {
        let at = |t: f32| [a[0] + t * delta[0], a[1] + t * delta[1]];
        [at(enter), at(leave)]
    })
}

/// The 12 edges of the box from `min` to `max`, projected (those wholly in front only) and
/// clipped to the image.
fn box_edges(
    camera_from_roi: &Isometry3<f64>,
    pinhole: &Intrinsics,
    min: &Point3<f64>,
    max: &Point3<f64>,
) -> Vec<[[f32; 2]; 2]> {
    let corner = |i: usize| {
        Point3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    let mut edges = Vec::with_capacity(12);
    for from in 0..8usize {
        for bit in [1usize, 2, 4] {
            let to = from | bit;
            if to == from {
                continue;
            }
            if let (Some(a), Some(b)) = (
                project(camera_from_roi, pinhole, &corner(from)),
                project(camera_from_roi, pinhole, &corner(to)),
            ) && let Some(edge) = clip([a, b], pinhole.width as f32, pinhole.height as f32)
            {
                edges.push(edge);
            }
        }
    }
    edges
}

/// The colour image of an organized, coloured cloud of the pinhole's size, as RGB bytes.
fn image_of(cloud: &Cloud, pinhole: &Intrinsics) -> Option<Vec<u8>> {
    let colours = cloud.colours.as_ref()?;
    let (width, height) = cloud.organized?;
    if (width, height) != (pinhole.width, pinhole.height) || colours.len() != cloud.len() {
        return None;
    }
    Some(colours.iter().flatten().copied().collect())
}

/// Where the camera's colour image is logged, under its pinhole.
pub(super) const CAMERA_COLOUR_PATH: &str = "camera/image/colour";

/// The camera's colour image, when `cloud` is its organized, coloured image (none without a
/// pinhole).
pub(super) fn camera_image(cloud: &Cloud, camera: &CameraPose) -> Option<rerun::Image> {
    let pinhole = camera.intrinsics.as_ref()?;
    let rgb = image_of(cloud, pinhole)?;
    Some(rerun::Image::from_rgb24(
        rgb,
        [pinhole.width, pinhole.height],
    ))
}

/// Where the camera's depth image is logged, under its pinhole (shown in a view of its own:
/// the 3D view and the colour view leave it out).
pub(super) const CAMERA_DEPTH_PATH: &str = "camera/image/depth";

/// The camera's depth image in millimetres (0: no return), rebuilt from `cloud_in_roi` when
/// it is the organized cloud of the pinhole's size: each point's distance along the camera's
/// optical axis.
pub(super) fn camera_depth(cloud_in_roi: &Cloud, camera: &CameraPose) -> Option<rerun::DepthImage> {
    let pinhole = camera.intrinsics.as_ref()?;
    if cloud_in_roi.organized? != (pinhole.width, pinhole.height) {
        return None;
    }
    // z in the camera's optical frame: the camera's z axis, in the RoI frame, dotted with the
    // point's offset from the camera.
    let axis = camera.roi_from_camera.rotation * nalgebra::Vector3::z();
    let origin = camera.roi_from_camera.translation.vector;
    let millimetres: Vec<u8> = cloud_in_roi
        .positions
        .iter()
        .flat_map(|p| {
            let offset =
                nalgebra::Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) - origin;
            let depth_mm = (offset.dot(&axis) * 1000.0).round();
            // NaN (no return) and anything out of a 16-bit range is no depth.
            let depth_mm = if depth_mm > 0.0 && depth_mm <= f64::from(u16::MAX) {
                depth_mm as u16
            } else {
                0
            };
            depth_mm.to_le_bytes()
        })
        .collect();
    Some(
        rerun::DepthImage::from_gray16(millimetres, [pinhole.width, pinhole.height])
            .with_meter(1000.0)
            .with_colormap(rerun::components::Colormap::Turbo),
    )
}

/// Logs the camera's depth image at `frame`, when the cloud is its organized image.
pub(super) fn log_camera_depth(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    cloud_in_roi: &Cloud,
    camera: &CameraPose,
) -> Result<(), RecordError> {
    if let Some(depth) = camera_depth(cloud_in_roi, camera) {
        set_frame_time(rec, frame);
        rec.log(CAMERA_DEPTH_PATH, &depth)?;
    }
    Ok(())
}

/// Logs the targets over the camera's image at `frame` (nothing without a pinhole); the image
/// itself goes with the cloud ([`super::PreparedLog`]).
pub fn log_camera_view(
    rec: &RecordingStream,
    frame: Option<FrameTime>,
    camera: &CameraPose,
    targets: &[TargetRecord<'_>],
    params: &Params,
) -> Result<(), RecordError> {
    let Some(pinhole) = &camera.intrinsics else {
        return Ok(());
    };
    set_frame_time(rec, frame);
    let camera_from_roi = camera.roi_from_camera.inverse();
    for target in targets {
        let base = format!("{}/targets/{}", super::camera::CAMERA_IMAGE_PATH, target.id);
        let mut free: Vec<[[f32; 2]; 2]> = Vec::new();
        let mut occupied: Vec<([[f32; 2]; 2], rerun::Color)> = Vec::new();
        for block in target.roi.blocks() {
            let count = target.counts.get(block.layer, block.name);
            let edges = box_edges(&camera_from_roi, pinhole, &block.min, &block.max);
            if count >= params.min_points {
                let shade = colour(super::labels::occupied_outline(count, params.min_points));
                occupied.extend(edges.into_iter().map(|edge| (edge, shade)));
            } else {
                free.extend(edges);
            }
        }
        rec.log(
            format!("{base}/blocks"),
            &rerun::LineStrips2D::new(free)
                .with_colors([colour([170, 170, 170])])
                .with_draw_order(10.0),
        )?;
        let (edges, colours): (Vec<_>, Vec<_>) = occupied.into_iter().unzip();
        rec.log(
            format!("{base}/occupied"),
            &rerun::LineStrips2D::new(edges)
                .with_colors(colours)
                .with_radii([1.5])
                .with_draw_order(20.0),
        )?;
        let fruit = target.roi.target;
        rec.log(
            format!("{base}/fruit"),
            &rerun::LineStrips2D::new(box_edges(
                &camera_from_roi,
                pinhole,
                &fruit.min(),
                &fruit.max(),
            ))
            .with_colors([colour([220, 30, 50])])
            .with_radii([1.5])
            .with_draw_order(25.0),
        )?;
        let projected: Vec<Option<[f32; 2]>> = target
            .plan
            .waypoints
            .iter()
            .map(|waypoint| project(&camera_from_roi, pinhole, &waypoint.position))
            .collect();
        let path: Vec<[[f32; 2]; 2]> = projected
            .windows(2)
            .filter_map(|pair| match pair {
                [Some(a), Some(b)] => clip([*a, *b], pinhole.width as f32, pinhole.height as f32),
                _ => None,
            })
            .collect();
        rec.log(
            format!("{base}/path"),
            // Over the blocks: the path is what is being debugged.
            &rerun::LineStrips2D::new(path)
                .with_colors([colour([40, 120, 255])])
                .with_radii([2.0])
                .with_draw_order(30.0),
        )?;
        let in_image = |pixel: [f32; 2]| {
            (0.0..pinhole.width as f32).contains(&pixel[0])
                && (0.0..pinhole.height as f32).contains(&pixel[1])
        };
        let (text, markers) = super::labels::camera_labels(
            target,
            params,
            [pinhole.width as f32, pinhole.height as f32],
            |point_in_roi| {
                project(&camera_from_roi, pinhole, point_in_roi).filter(|&pixel| in_image(pixel))
            },
        );
        rec.log(format!("{base}/labels"), &text)?;
        rec.log(format!("{base}/labels/markers"), &markers)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::clip;

    #[test]
    fn segments_are_clipped_to_the_image() {
        assert_eq!(
            clip([[1.0, 1.0], [3.0, 2.0]], 10.0, 10.0),
            Some([[1.0, 1.0], [3.0, 2.0]])
        );
        assert_eq!(
            clip([[-5.0, 5.0], [15.0, 5.0]], 10.0, 10.0),
            Some([[0.0, 5.0], [10.0, 5.0]])
        );
        assert_eq!(clip([[-5.0, -1.0], [15.0, -1.0]], 10.0, 10.0), None);
        assert_eq!(clip([[20.0, 20.0], [30.0, 25.0]], 10.0, 10.0), None);
    }
}
