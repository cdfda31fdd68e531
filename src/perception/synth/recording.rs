//! A synthetic scene recorded as `realsense2_camera` publishes it: per frame the colour image
//! and the depth image aligned to it (in millimetres), both `camera_info`s, `/tf_static`
//! (`base_link -> camera_link -> camera_color_optical_frame`, the optical frame turned as
//! realsense-ros publishes it), `/tf` samples 1 ms either side of each frame when the camera
//! moves, and the detector's boxes in the optical frame. With it goes the truth a correct
//! reader must find: the depth written, deprojected in f64 and moved by the very pose
//! rendered, counted and planned.
//!
//! This says what is published and when; `formats::bag::realsense` turns each message into a
//! bag's bytes (raw or JPEG / compressedDepth PNG, CDR or ROS 1).

use super::{Decision, Scene, intrinsics, render};
use crate::model::{BlockName, Layer, Params};
use crate::perception::deproject::Intrinsics;
use crate::perception::detect::{Detection, IDENTITY_ORIENTATION};
use crate::perception::extrinsics::roi_from_rep103_frame;
use crate::perception::tf::StampedTransform;
use crate::planner::{self, Plan, Stage};
use crate::roi::{Roi, count_points_for_targets};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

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

/// The frame every image, camera_info and detection array of the recording is in.
pub const OPTICAL_FRAME: &str = "camera_color_optical_frame";
const FIRST_STAMP_NS: u64 = 1_765_000_000_000_000_000;
const FRAME_PERIOD_NS: u64 = 33_333_333;

/// One message the camera, TF or the detector publishes.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneMessage {
    /// A `tf2_msgs/TFMessage` on `/tf_static` or `/tf`.
    Transforms(Vec<StampedTransform>),
    /// The colour image, `rgb8` rows of `width` pixels.
    Colour {
        stamp_ns: u64,
        width: u32,
        height: u32,
        rgb: Vec<u8>,
    },
    /// The depth image aligned to the colour one, in millimetres (0: no depth).
    Depth {
        stamp_ns: u64,
        width: u32,
        height: u32,
        depth_mm: Vec<u16>,
    },
    /// A `camera_info` of the pinhole.
    CameraInfo {
        stamp_ns: u64,
        intrinsics: Intrinsics,
    },
    /// A `vision_msgs/Detection3DArray` (written to CDR bags only).
    Detections {
        stamp_ns: u64,
        detections: Vec<Detection>,
    },
}

/// A message, its topic and the time it is logged at.
#[derive(Clone, Debug, PartialEq)]
pub struct PublishedMessage {
    pub topic: String,
    pub time_ns: u64,
    pub message: SceneMessage,
}

/// The arm's path along `plan`, as `(seconds from the start, position in the RoI frame)`
/// every 20 ms: on the plan, but [`GRIPPER_STRAY`] off it along x over the middle of stage 2
/// (full in its middle 40 %, ramped over the 10 % either side).
fn arm_path(plan: &Plan) -> Vec<(f64, Point3<f64>)> {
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
    fn new(options: &RecordingOptions) -> Topics {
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
            depth: format!("{root}/aligned_depth_to_color/image_raw{depth_suffix}"),
            depth_info: format!("{root}/aligned_depth_to_color/camera_info"),
        }
    }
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
                orientation: IDENTITY_ORIENTATION,
                frame_id: "camera_depth_optical_frame".to_owned(),
            }
        })
        .collect()
}

/// The scene's targets seen from `roi_from_camera`: each box turned into the optical frame.
fn optical_detections(scene: &Scene, roi_from_camera: &Isometry3<f64>) -> Vec<Detection> {
    let camera_from_roi = roi_from_camera.inverse();
    scene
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
                frame_id: OPTICAL_FRAME.to_owned(),
            }
        })
        .collect()
}

/// The written millimetres deprojected in f64 through `pinhole` and moved by
/// `roi_from_camera`: the points a correct reader finds, in the RoI frame.
fn truth_points(
    depth_mm: &[u16],
    pinhole: &Intrinsics,
    roi_from_camera: &Isometry3<f64>,
) -> Vec<[f32; 3]> {
    let width = pinhole.width as usize;
    depth_mm
        .iter()
        .enumerate()
        .filter(|(_, d)| **d > 0)
        .map(|(pixel, &d)| {
            let (u, v) = ((pixel % width) as f64, (pixel / width) as f64);
            let z = f64::from(d) / 1000.0;
            let point_in_camera = Point3::new(
                (u - pinhole.cx) * z / pinhole.fx,
                (v - pinhole.cy) * z / pinhole.fy,
                z,
            );
            let point_in_roi = roi_from_camera * point_in_camera;
            [
                point_in_roi.x as f32,
                point_in_roi.y as f32,
                point_in_roi.z as f32,
            ]
        })
        .collect()
}

/// Records `scene` as `options` say: hands every message to `publish` in the order it is
/// made (a reader sorts them by time), and returns the truth.
pub fn record_scene(
    scene: &Scene,
    options: &RecordingOptions,
    publish: &mut dyn FnMut(PublishedMessage),
) -> serde_json::Value {
    let topics = Topics::new(options);
    let mut send = |topic: &str, time_ns: u64, message: SceneMessage| {
        publish(PublishedMessage {
            topic: topic.to_owned(),
            time_ns,
            message,
        })
    };
    let pinhole = intrinsics();
    let base_from_roi = roi_from_rep103_frame().inverse();
    let params = Params::default();
    let rois: Vec<Roi> = scene
        .targets
        .iter()
        .map(|(_, t)| Roi::new(*t, &params))
        .collect();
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
    if !options.moving {
        statics.push(camera_link_at(0, FIRST_STAMP_NS));
    }
    send(
        "/tf_static",
        FIRST_STAMP_NS,
        SceneMessage::Transforms(statics),
    );
    let mut truth_frames = Vec::new();
    let mut last_plan: Option<(u64, Plan)> = None;
    for index in 0..options.frames.max(1) {
        let stamp = FIRST_STAMP_NS + u64::from(index + 1) * FRAME_PERIOD_NS;
        let roi_from_camera = roi_from_camera_at(index);
        let mut posed = scene.clone();
        posed.roi_from_camera = roi_from_camera;
        let rendered = render(&posed, options.seed + u64::from(index));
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
        if options.moving {
            for offset in [stamp - 1_000_000, stamp + 1_000_000] {
                send(
                    "/tf",
                    offset,
                    SceneMessage::Transforms(vec![camera_link_at(index, offset)]),
                );
            }
        }
        let positions = truth_points(&depth_mm, &pinhole, &roi_from_camera);
        send(
            &topics.colour,
            stamp,
            SceneMessage::Colour {
                stamp_ns: stamp,
                width,
                height,
                rgb,
            },
        );
        let info = SceneMessage::CameraInfo {
            stamp_ns: stamp,
            intrinsics: pinhole,
        };
        send(&topics.colour_info, stamp, info.clone());
        send(
            &topics.depth,
            stamp,
            SceneMessage::Depth {
                stamp_ns: stamp,
                width,
                height,
                depth_mm,
            },
        );
        send(&topics.depth_info, stamp, info);
        if !options.ros1 {
            send(
                "/detections",
                stamp,
                SceneMessage::Detections {
                    stamp_ns: stamp,
                    detections: optical_detections(scene, &roi_from_camera),
                },
            );
        }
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
            send(
                "/tf",
                stamp_ns,
                SceneMessage::Transforms(vec![StampedTransform {
                    stamp_ns,
                    parent: "base_link".to_owned(),
                    child: GRIPPER_FRAME.to_owned(),
                    parent_from_child: base_from_roi * roi_from_gripper,
                }]),
            );
        }
    }
    truth(scene, options, &topics, truth_frames)
}

/// What a correct reader of the recording must find.
fn truth(
    scene: &Scene,
    options: &RecordingOptions,
    topics: &Topics,
    frames: Vec<serde_json::Value>,
) -> serde_json::Value {
    let target = scene.targets.first().map(|(_, t)| *t);
    let mut topic_names = serde_json::json!({
        "color": topics.colour,
        "color_info": topics.colour_info,
        "depth": topics.depth,
        "depth_info": topics.depth_info,
        "tf_static": "/tf_static",
        "tf": "/tf",
    });
    if !options.ros1 {
        topic_names["det"] = "/detections".into();
    }
    let mut truth = serde_json::json!({
        "frames": frames,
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
    truth
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::synth::{Scenario, scene};

    fn options() -> RecordingOptions {
        RecordingOptions {
            frames: 2,
            seed: 1,
            compressed: false,
            moving: true,
            ros1: false,
            camera_shift: [0.0; 3],
            gripper: true,
        }
    }

    #[test]
    fn a_moving_camera_publishes_tf_around_each_frame_and_the_arm_after_the_last() {
        let scene = scene(Scenario::Fig8aDrag);
        let mut published = Vec::new();
        let truth = record_scene(&scene, &options(), &mut |message| published.push(message));
        let depth_stamps: Vec<u64> = published
            .iter()
            .filter_map(|p| match &p.message {
                SceneMessage::Depth { stamp_ns, .. } => Some(*stamp_ns),
                _ => None,
            })
            .collect();
        assert_eq!(depth_stamps.len(), 2);
        for stamp in &depth_stamps {
            for offset in [stamp - 1_000_000, stamp + 1_000_000] {
                assert!(
                    published
                        .iter()
                        .any(|p| p.topic == "/tf" && p.time_ns == offset),
                    "no /tf sample at {offset}"
                );
            }
        }
        let last_frame = depth_stamps[1];
        let arm_samples = published
            .iter()
            .filter(|p| match &p.message {
                SceneMessage::Transforms(transforms) => {
                    transforms.iter().any(|t| t.child == GRIPPER_FRAME)
                }
                _ => false,
            })
            .inspect(|p| assert!(p.time_ns > last_frame))
            .count();
        assert!(arm_samples > 10, "{arm_samples} arm samples");
        assert_eq!(truth["frames"].as_array().map(Vec::len), Some(2));
        assert_eq!(truth["topics"]["det"], "/detections");
    }

    #[test]
    fn a_ros1_recording_has_no_detections_and_ros1_topic_names() {
        let scene = scene(Scenario::Fig8aDrag);
        let mut published = Vec::new();
        let options = RecordingOptions {
            ros1: true,
            frames: 1,
            ..options()
        };
        let truth = record_scene(&scene, &options, &mut |message| published.push(message));
        assert!(
            published
                .iter()
                .all(|p| !matches!(p.message, SceneMessage::Detections { .. }))
        );
        assert!(
            published
                .iter()
                .any(|p| p.topic == "/camera/aligned_depth_to_color/image_raw")
        );
        assert!(truth["topics"].get("det").is_none());
    }
}
