//! `visualization_msgs/MarkerArray` (the layout of Humble, Iron and Jazzy, textures and mesh
//! files included, empty) of a planned frame: per target its 36
//! blocks as cubes (an occupied block filled, a free one faint), the fruit's box and the
//! gripper's path as a line strip, after a DELETEALL that clears the previous frame's, so
//! RViz2 and Foxglove show what pushdrag shows.

use crate::formats::bag::serialization::CdrWriter;
use crate::model::Params;
use crate::perception::pipeline::PlannedTarget;
use nalgebra::{Isometry3, Point3};

const CUBE: i32 = 1;
const LINE_STRIP: i32 = 4;
const ADD: i32 = 0;
const DELETE_ALL: i32 = 3;

/// The colour of an occupied block, a free one, the fruit and the path (RGBA).
pub const OCCUPIED_RGBA: [f32; 4] = [0.93, 0.33, 0.18, 0.55];
pub const FREE_RGBA: [f32; 4] = [0.6, 0.6, 0.6, 0.06];
pub const FRUIT_RGBA: [f32; 4] = [0.86, 0.06, 0.16, 0.9];
pub const PATH_RGBA: [f32; 4] = [0.1, 0.6, 1.0, 1.0];
/// The path's line width in metres.
pub const PATH_WIDTH: f64 = 0.003;

/// A box: its centre and size in the markers' frame (its axes turned by the array's
/// orientation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxMarker {
    pub center: [f64; 3],
    pub size: [f64; 3],
    pub occupied: bool,
}

/// What one target shows.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetMarkers {
    pub id: String,
    pub blocks: Vec<BoxMarker>,
    pub fruit: BoxMarker,
    pub path: Vec<[f64; 3]>,
}

/// The markers of one frame, in frame `frame_id` at `stamp_ns`; `orientation` (x, y, z, w)
/// turns the boxes' axes (the RoI frame's, seen from `frame_id`).
pub struct FrameMarkers<'a> {
    pub frame_id: &'a str,
    pub stamp_ns: u64,
    pub orientation: [f64; 4],
    pub targets: &'a [TargetMarkers],
}

/// What target `id` (`planned` in the RoI frame) shows, in the frame `out_from_roi` takes
/// the RoI frame to.
pub fn target_markers(
    id: &str,
    planned: &PlannedTarget,
    out_from_roi: &Isometry3<f64>,
    params: &Params,
) -> TargetMarkers {
    let point_in_out = |point: Point3<f64>| {
        let point = out_from_roi * point;
        [point.x, point.y, point.z]
    };
    TargetMarkers {
        id: id.to_owned(),
        blocks: planned
            .roi
            .blocks()
            .map(|block| BoxMarker {
                center: point_in_out(nalgebra::center(&block.min, &block.max)),
                size: (block.max - block.min).into(),
                occupied: planned
                    .counts
                    .is_occupied(block.layer, block.name, params.min_points),
            })
            .collect(),
        fruit: BoxMarker {
            center: point_in_out(planned.roi.target.center),
            size: planned.roi.target.size.into(),
            occupied: true,
        },
        path: planned
            .plan
            .waypoints
            .iter()
            .map(|waypoint| point_in_out(waypoint.position))
            .collect(),
    }
}

struct Marker<'a> {
    namespace: &'a str,
    id: i32,
    kind: i32,
    action: i32,
    position: [f64; 3],
    orientation: [f64; 4],
    scale: [f64; 3],
    rgba: [f32; 4],
    points: &'a [[f64; 3]],
}

fn put_marker(out: &mut CdrWriter, frame: &FrameMarkers<'_>, marker: &Marker<'_>) {
    out.header(frame.stamp_ns, frame.frame_id);
    out.string(marker.namespace);
    out.u32(marker.id as u32);
    out.u32(marker.kind as u32);
    out.u32(marker.action as u32);
    for value in marker.position.iter().chain(&marker.orientation) {
        out.f64(*value);
    }
    for value in marker.scale {
        out.f64(value);
    }
    for value in marker.rgba {
        out.f32(value);
    }
    // lifetime 0 (until replaced), frame_locked false
    out.u32(0);
    out.u32(0);
    out.bool(false);
    out.length(marker.points.len());
    for point in marker.points {
        for value in point {
            out.f64(*value);
        }
    }
    // colors; texture_resource, texture (a sensor_msgs/CompressedImage: header, format,
    // data), uv_coordinates; text, mesh_resource, mesh_file (filename, data),
    // mesh_use_embedded_materials: all empty.
    out.length(0);
    out.string("");
    out.header(0, "");
    out.string("");
    out.length(0);
    out.length(0);
    out.string("");
    out.string("");
    out.string("");
    out.length(0);
    out.bool(false);
}

/// Encodes the frame's `MarkerArray` (a payload with its encapsulation header).
pub fn encode_marker_array(frame: &FrameMarkers<'_>) -> Vec<u8> {
    let mut out = CdrWriter::new();
    let count = 1 + frame
        .targets
        .iter()
        .map(|target| target.blocks.len() + 2)
        .sum::<usize>();
    out.length(count);
    let identity = [0.0, 0.0, 0.0, 1.0];
    put_marker(
        &mut out,
        frame,
        &Marker {
            namespace: "",
            id: 0,
            kind: CUBE,
            action: DELETE_ALL,
            position: [0.0; 3],
            orientation: identity,
            scale: [1.0; 3],
            rgba: [0.0; 4],
            points: &[],
        },
    );
    for target in frame.targets {
        let blocks_namespace = format!("target_{}/blocks", target.id);
        for (index, block) in target.blocks.iter().enumerate() {
            put_marker(
                &mut out,
                frame,
                &Marker {
                    namespace: &blocks_namespace,
                    id: index as i32,
                    kind: CUBE,
                    action: ADD,
                    position: block.center,
                    orientation: frame.orientation,
                    scale: block.size,
                    rgba: if block.occupied {
                        OCCUPIED_RGBA
                    } else {
                        FREE_RGBA
                    },
                    points: &[],
                },
            );
        }
        put_marker(
            &mut out,
            frame,
            &Marker {
                namespace: &format!("target_{}/fruit", target.id),
                id: 0,
                kind: CUBE,
                action: ADD,
                position: target.fruit.center,
                orientation: frame.orientation,
                scale: target.fruit.size,
                rgba: FRUIT_RGBA,
                points: &[],
            },
        );
        put_marker(
            &mut out,
            frame,
            &Marker {
                namespace: &format!("target_{}/path", target.id),
                id: 0,
                kind: LINE_STRIP,
                action: ADD,
                position: [0.0; 3],
                orientation: identity,
                scale: [PATH_WIDTH, 0.0, 0.0],
                rgba: PATH_RGBA,
                points: &target.path,
            },
        );
    }
    out.bytes
}
