//! A synthetic scene recorded as `realsense2_camera` records it: per frame the colour image
//! and the depth image aligned to it (raw `rgb8` and `16UC1`, or JPEG and compressedDepth
//! PNG), both `camera_info`s, `/tf_static` (`base_link -> camera_link ->
//! camera_color_optical_frame`, the optical frame turned as realsense-ros publishes it), `/tf`
//! samples 1 ms either side of each frame when the camera moves, and the detector's boxes in
//! the optical frame. With it goes the truth a correct reader must find: the depth written,
//! deprojected in f64 and moved by the very pose rendered, counted and planned.

use super::detection3d::{Detection, encode_detection3d_array};
use super::image_writer::{
    CAMERA_INFO, COMPRESSED_IMAGE, DETECTION3D_ARRAY, IMAGE, MessageToWrite, TF_MESSAGE,
    encode_camera_info_with_lens, encode_compressed_image, encode_image, encode_png16,
    encode_tf_message,
};
use super::tf_message::StampedTransform;
use crate::model::{BlockName, Layer, Params};
use crate::perception::extrinsics::roi_from_rep103_frame;
use crate::perception::synth::{
    Decision, Rig, RigError, Scene, render, render_colour, render_through,
};
use crate::planner;
use crate::roi::{Roi, count_points_for_targets};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// How to record the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingOptions {
    pub frames: u32,
    pub seed: u64,
    /// JPEG colour and compressedDepth PNG instead of raw images.
    pub compressed: bool,
    /// The camera moves 4 mm along x a frame, its pose on `/tf`.
    pub moving: bool,
    /// ROS 1 serialization (and ROS 1 topic names) instead of CDR.
    pub ros1: bool,
    /// Added to the camera's position in the RoI frame (metres).
    pub camera_shift: [f64; 3],
    /// After the last frame, the arm's path on `/tf` (`base_link -> gripper_link`): the
    /// last frame's plan for the first target, 3 mm off it along x in the middle of stage 2.
    pub gripper: bool,
}

/// The gripper's TF frame that `gripper: true` writes.
pub const GRIPPER_FRAME: &str = "gripper_link";
/// How far the written arm path strays from the plan in stage 2 (metres).
pub const GRIPPER_STRAY: f64 = 0.003;
/// The period of the arm's `/tf` samples.
const GRIPPER_PERIOD_S: f64 = 0.02;

/// The arm's path along `plan`, as `(seconds from the start, position in the RoI frame)`
/// every 20 ms: on the plan, but [`GRIPPER_STRAY`] off it along x over the middle of stage 2
/// (full in its middle 40 %, ramped over the 10 % either side).
fn arm_path(plan: &crate::planner::Plan) -> Vec<(f64, nalgebra::Point3<f64>)> {
    use crate::planner::Stage;
    let waypoints = &plan.waypoints;
    let Some(last) = waypoints.last() else {
        return Vec::new();
    };
    let stage2: Vec<usize> = (1..waypoints.len())
        .filter(|&i| waypoints[i].stage == Stage::Vertical)
        .collect();
    let span = match (stage2.first(), stage2.last()) {
        (Some(&first), Some(&end)) => Some((waypoints[first - 1].t, waypoints[end].t)),
        _ => None,
    };
    let steps = (last.t / GRIPPER_PERIOD_S).ceil() as usize;
    (0..=steps)
        .map(|step| {
            let t = (step as f64 * GRIPPER_PERIOD_S).min(last.t);
            let after = waypoints
                .partition_point(|w| w.t < t)
                .clamp(1, waypoints.len() - 1);
            let (a, b) = (&waypoints[after - 1], &waypoints[after]);
            let share = if b.t > a.t {
                (t - a.t) / (b.t - a.t)
            } else {
                0.0
            };
            let mut position = a.position + (b.position - a.position) * share.clamp(0.0, 1.0);
            if let Some((start, end)) = span.filter(|(start, end)| end > start) {
                let along = (t - start) / (end - start);
                let ramp = ((along - 0.2) / 0.1)
                    .min((0.8 - along) / 0.1)
                    .clamp(0.0, 1.0);
                position.x += GRIPPER_STRAY * ramp;
            }
            (t, position)
        })
        .collect()
}

/// The bag's messages in time order, and its truth.
pub struct Recording {
    pub messages: Vec<MessageToWrite>,
    pub truth: serde_json::Value,
}

const OPTICAL_FRAME: &str = "camera_color_optical_frame";
/// The depth camera's optical frame of an unaligned recording.
const DEPTH_OPTICAL_FRAME: &str = "camera_depth_optical_frame";
const FIRST_STAMP_NS: u64 = 1_765_000_000_000_000_000;
const FRAME_PERIOD_NS: u64 = 33_333_333;

/// `camera_link_from_optical` as realsense-ros publishes it (x forward, y left, z up ->
/// x right, y down, z forward).
fn link_from_optical() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_quaternion(Quaternion::new(-0.5, 0.5, -0.5, 0.5)),
    )
}

/// The topics, ROS 2 (realsense-ros 4) or ROS 1 names.
struct Topics {
    colour: String,
    colour_info: String,
    depth: String,
    depth_info: String,
}

impl Topics {
    fn new(options: &RecordingOptions, aligned: bool) -> Topics {
        let root = if options.ros1 {
            "/camera"
        } else {
            "/camera/camera"
        };
        let (colour_suffix, depth_suffix) = if options.compressed {
            ("/compressed", "/compressedDepth")
        } else {
            ("", "")
        };
        Topics {
            colour: format!("{root}/color/image_raw{colour_suffix}"),
            colour_info: format!("{root}/color/camera_info"),
            depth: if aligned {
                format!("{root}/aligned_depth_to_color/image_raw{depth_suffix}")
            } else {
                format!("{root}/depth/image_rect_raw{depth_suffix}")
            },
            depth_info: if aligned {
                format!("{root}/aligned_depth_to_color/camera_info")
            } else {
                format!("{root}/depth/camera_info")
            },
        }
    }
}

fn jpeg(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90);
    let _ = encoder.encode(rgb, width, height, image::ExtendedColorType::Rgb8);
    out
}

/// The scene's targets as a PointCloud2 bag's detections: in the depth camera's optical frame,
/// each the camera-axis-aligned box around the turned target box (what `synth --frames`
/// writes beside its clouds).
pub fn scene_detections(scene: &Scene) -> Vec<Detection> {
    let camera_from_roi = scene.roi_from_camera.inverse();
    let rotation = camera_from_roi.rotation.to_rotation_matrix();
    scene
        .targets
        .iter()
        .map(|(id, target)| {
            let center = camera_from_roi * target.center;
            let half = rotation.matrix().abs() * (target.size / 2.0);
            Detection {
                id: id.clone(),
                class_id: "ripe".to_owned(),
                score: 1.0,
                center: [center.x, center.y, center.z],
                size: [2.0 * half.x, 2.0 * half.y, 2.0 * half.z],
                orientation: super::detection3d::IDENTITY_ORIENTATION,
                frame_id: "camera_depth_optical_frame".to_owned(),
            }
        })
        .collect()
}

/// Records `scene` as `options` say.
pub fn record_scene(scene: &Scene, options: &RecordingOptions) -> Recording {
    // The aligned pinhole rig has no lens to refuse.
    record_scene_with(scene, options, &Rig::aligned()).unwrap_or_else(|_| Recording {
        messages: Vec::new(),
        truth: serde_json::Value::Null,
    })
}

/// [`record_scene`] with the cameras of `rig`: an unaligned rig writes the depth camera's
/// own image, camera_info and optical frame (`camera_depth_optical_frame`, on
/// `/tf_static`) and the colour image rendered through the colour camera; a lens writes its
/// distortion in camera_info and the images are rendered through it. Refused when a lens
/// cannot be inverted over its image.
pub fn record_scene_with(
    scene: &Scene,
    options: &RecordingOptions,
    rig: &Rig,
) -> Result<Recording, RigError> {
    let topics = Topics::new(options, rig.is_aligned());
    let cdr = !options.ros1;
    let pinhole = rig.depth.model.pinhole;
    let depth_frame = if rig.is_aligned() {
        OPTICAL_FRAME
    } else {
        DEPTH_OPTICAL_FRAME
    };
    let colour_rays = if rig.is_aligned() {
        None
    } else {
        rig.colour.rays()?
    };
    let lens_rays = rig.depth.rays()?;
    let base_from_roi = roi_from_rep103_frame().inverse();
    let params = Params::default();
    let rois: Vec<Roi> = scene
        .targets
        .iter()
        .map(|(_, t)| Roi::new(*t, &params))
        .collect();
    let mut messages = Vec::new();
    let shifted = Translation3::from(Vector3::from(options.camera_shift)) * scene.roi_from_camera;
    let roi_from_camera_at = |index: u32| {
        let along = if options.moving {
            0.004 * f64::from(index)
        } else {
            0.0
        };
        Translation3::new(along, 0.0, 0.0) * shifted
    };
    let camera_link_at = |index: u32, stamp_ns: u64| StampedTransform {
        stamp_ns,
        parent: "base_link".to_owned(),
        child: "camera_link".to_owned(),
        parent_from_child: base_from_roi
            * roi_from_camera_at(index)
            * link_from_optical().inverse(),
    };
    let mut statics = vec![StampedTransform {
        stamp_ns: FIRST_STAMP_NS,
        parent: "camera_link".to_owned(),
        child: OPTICAL_FRAME.to_owned(),
        parent_from_child: link_from_optical(),
    }];
    if let Some(depth_from_colour) = rig.depth_from_colour {
        statics[0].parent_from_child = link_from_optical() * depth_from_colour;
        statics.push(StampedTransform {
            stamp_ns: FIRST_STAMP_NS,
            parent: "camera_link".to_owned(),
            child: DEPTH_OPTICAL_FRAME.to_owned(),
            parent_from_child: link_from_optical(),
        });
    }
    if !options.moving {
        statics.push(camera_link_at(0, FIRST_STAMP_NS));
    }
    messages.push(MessageToWrite {
        topic: "/tf_static".to_owned(),
        schema: TF_MESSAGE,
        time_ns: FIRST_STAMP_NS,
        data: encode_tf_message(&statics, cdr),
    });
    let mut truth_frames = Vec::new();
    let mut last_plan: Option<(u64, crate::planner::Plan)> = None;
    for index in 0..options.frames.max(1) {
        let stamp = FIRST_STAMP_NS + u64::from(index + 1) * FRAME_PERIOD_NS;
        let roi_from_camera = roi_from_camera_at(index);
        let mut posed = scene.clone();
        posed.roi_from_camera = roi_from_camera;
        let rendered = match &lens_rays {
            Some(rays) => render_through(&posed, options.seed + u64::from(index), &|u, v| {
                rays[v * pinhole.width as usize + u]
            }),
            None => render(&posed, options.seed + u64::from(index)),
        };
        let cloud = &rendered.cloud_in_camera;
        let depth_mm: Vec<u16> = cloud
            .positions
            .iter()
            .map(|p| {
                if p[2].is_finite() && p[2] > 0.0 {
                    (f64::from(p[2]) * 1000.0).round().clamp(1.0, 65535.0) as u16
                } else {
                    0
                }
            })
            .collect();
        let rgb: Vec<u8> = match &cloud.colours {
            Some(colours) => colours.iter().flatten().copied().collect(),
            None => vec![128; cloud.len() * 3],
        };
        let (width, height) = (pinhole.width, pinhole.height);
        let (rgb, colour_width, colour_height) = match rig.depth_from_colour {
            Some(depth_from_colour) => {
                let image = render_colour(
                    &posed,
                    &rig.colour,
                    colour_rays.as_deref(),
                    &(roi_from_camera * depth_from_colour),
                    options.seed + u64::from(index),
                );
                let rgb: Vec<u8> = image.rgb.iter().flatten().copied().collect();
                (rgb, image.width, image.height)
            }
            None => (rgb, width, height),
        };
        if options.moving {
            for offset in [stamp - 1_000_000, stamp + 1_000_000] {
                messages.push(MessageToWrite {
                    topic: "/tf".to_owned(),
                    schema: TF_MESSAGE,
                    time_ns: offset,
                    data: encode_tf_message(&[camera_link_at(index, offset)], cdr),
                });
            }
        }
        let (colour_schema, colour_data, depth_schema, depth_data) = if options.compressed {
            let mut depth = vec![0u8; 12];
            depth.extend(encode_png16(width, height, &depth_mm));
            (
                COMPRESSED_IMAGE,
                encode_compressed_image(
                    stamp,
                    OPTICAL_FRAME,
                    "rgb8; jpeg compressed bgr8",
                    &jpeg(colour_width, colour_height, &rgb),
                    cdr,
                ),
                COMPRESSED_IMAGE,
                encode_compressed_image(
                    stamp,
                    depth_frame,
                    "16UC1; compressedDepth png",
                    &depth,
                    cdr,
                ),
            )
        } else {
            let depth_bytes: Vec<u8> = depth_mm.iter().flat_map(|d| d.to_le_bytes()).collect();
            (
                IMAGE,
                encode_image(
                    stamp,
                    OPTICAL_FRAME,
                    colour_width,
                    colour_height,
                    "rgb8",
                    colour_width * 3,
                    &rgb,
                    cdr,
                ),
                IMAGE,
                encode_image(
                    stamp,
                    depth_frame,
                    width,
                    height,
                    "16UC1",
                    width * 2,
                    &depth_bytes,
                    cdr,
                ),
            )
        };
        let info_of = |camera: &crate::perception::synth::SynthCamera, frame: &str| {
            encode_camera_info_with_lens(
                stamp,
                frame,
                &camera.model.pinhole,
                (&camera.distortion_model, &camera.coefficients),
                cdr,
            )
        };
        for (topic, schema, data) in [
            (&topics.colour, colour_schema, colour_data),
            (
                &topics.colour_info,
                CAMERA_INFO,
                info_of(&rig.colour, OPTICAL_FRAME),
            ),
            (&topics.depth, depth_schema, depth_data),
            (
                &topics.depth_info,
                CAMERA_INFO,
                info_of(&rig.depth, depth_frame),
            ),
        ] {
            messages.push(MessageToWrite {
                topic: topic.clone(),
                schema,
                time_ns: stamp,
                data,
            });
        }
        if cdr {
            let camera_from_roi = roi_from_camera.inverse();
            let detections: Vec<Detection> = scene
                .targets
                .iter()
                .map(|(id, target)| {
                    let center = camera_from_roi * target.center;
                    let turn = camera_from_roi.rotation;
                    Detection {
                        id: id.clone(),
                        class_id: "ripe".to_owned(),
                        score: 1.0,
                        center: [center.x, center.y, center.z],
                        orientation: [turn.i, turn.j, turn.k, turn.w],
                        size: [target.size.x, target.size.y, target.size.z],
                        frame_id: depth_frame.to_owned(),
                    }
                })
                .collect();
            messages.push(MessageToWrite {
                topic: "/detections".to_owned(),
                schema: DETECTION3D_ARRAY,
                time_ns: stamp,
                data: encode_detection3d_array(&detections, stamp, depth_frame),
            });
        }
        // The truth: the written millimetres deprojected in f64 and moved by the pose.
        let positions: Vec<[f32; 3]> = depth_mm
            .iter()
            .enumerate()
            .filter(|(_, d)| **d > 0)
            .map(|(pixel, &d)| {
                let (u, v) = (
                    (pixel % width as usize) as f64,
                    (pixel / width as usize) as f64,
                );
                let z = f64::from(d) / 1000.0;
                let point = match &lens_rays {
                    Some(rays) => {
                        let [x, y] = rays[pixel];
                        nalgebra::Point3::new(x * z, y * z, z)
                    }
                    None => nalgebra::Point3::new(
                        (u - pinhole.cx) * z / pinhole.fx,
                        (v - pinhole.cy) * z / pinhole.fy,
                        z,
                    ),
                };
                let in_roi = roi_from_camera * point;
                [in_roi.x as f32, in_roi.y as f32, in_roi.z as f32]
            })
            .collect();
        let counts = count_points_for_targets(&rois[..1.min(rois.len())], &positions);
        if let (Some(roi), Some(counts)) = (rois.first(), counts.first()) {
            let plan = planner::plan(roi, counts, &params);
            let decision = Decision::of(&plan);
            last_plan = Some((stamp, plan));
            let mut count_map = serde_json::Map::new();
            for layer in Layer::ALL {
                for block in BlockName::ALL {
                    count_map.insert(
                        format!("{}:{block}", layer.number()),
                        counts.get(layer, block).into(),
                    );
                }
            }
            truth_frames.push(serde_json::json!({
                "stamp_ns": stamp,
                "finite_points": positions.len(),
                "counts": count_map,
                "stages": {
                    "horizontal": decision.horizontal.as_str(),
                    "vertical": decision.vertical.as_str(),
                    "drag": decision.drag.as_str(),
                },
            }));
        }
    }
    if options.gripper
        && let Some((last_stamp, plan)) = &last_plan
    {
        let start = last_stamp + FRAME_PERIOD_NS;
        for (t, position) in arm_path(plan) {
            let stamp_ns = start + (t * 1e9).round() as u64;
            let roi_from_gripper = Isometry3::from_parts(
                Translation3::from(position.coords),
                UnitQuaternion::identity(),
            );
            messages.push(MessageToWrite {
                topic: "/tf".to_owned(),
                schema: TF_MESSAGE,
                time_ns: stamp_ns,
                data: encode_tf_message(
                    &[StampedTransform {
                        stamp_ns,
                        parent: "base_link".to_owned(),
                        child: GRIPPER_FRAME.to_owned(),
                        parent_from_child: base_from_roi * roi_from_gripper,
                    }],
                    cdr,
                ),
            });
        }
    }
    messages.sort_by_key(|m| m.time_ns);
    let target = scene.targets.first().map(|(_, t)| *t);
    let mut topic_names = serde_json::json!({
        "color": topics.colour,
        "color_info": topics.colour_info,
        "depth": topics.depth,
        "depth_info": topics.depth_info,
        "tf_static": "/tf_static",
        "tf": "/tf",
    });
    if cdr {
        topic_names["det"] = "/detections".into();
    }
    let mut truth = serde_json::json!({
        "frames": truth_frames,
        "target_roi": target.map(|t| serde_json::json!({
            "center": [t.center.x, t.center.y, t.center.z],
            "size": [t.size.x, t.size.y, t.size.z],
        })),
        "roi_from_base": "x_roi = -y_base, y_roi = x_base, z_roi = z_base",
        "color": if options.compressed { "jpeg" } else { "raw" },
        "depth": if options.compressed { "png" } else { "raw" },
        "moving": options.moving,
        "det_frame": "optical",
        "topics": topic_names,
    });
    if options.gripper {
        truth["gripper"] = serde_json::json!({
            "frame": GRIPPER_FRAME,
            "largest_deviation_mm": [0.0, GRIPPER_STRAY * 1000.0, 0.0],
        });
    }
    if !rig.is_aligned() || rig.depth.coefficients.iter().any(|&c| c != 0.0) {
        truth["distortion"] = rig.depth.distortion_model.clone().into();
        truth["aligned"] = rig.is_aligned().into();
    }
    Ok(Recording { messages, truth })
}
