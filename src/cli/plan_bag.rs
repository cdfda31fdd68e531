//! `pushdrag plan --cloud BAG`: one frame of a robot's bag planned in the RoI frame (through
//! TF to `--roi-frame`), for the `--target` boxes or else the frame's detections; the JSON
//! adds the frame, its stamp and notes on how the bag was placed.

use super::plan::Planned;
use super::{CliError, PlanArgs, report};
use pushdrag::formats::FileError;
use pushdrag::formats::bag::path_writer::{PathToWrite, encode_path, write_paths};
use pushdrag::formats::node_msgs::markers::{
    FrameMarkers, TargetMarkers, encode_marker_array, target_markers,
};
use pushdrag::input::{Input, PlannedFrame};
use pushdrag::model::Params;
use pushdrag::perception::pipeline::PlannedTarget;
use std::path::Path;

/// The plan of frame `--frame` of the bag `input`, planned already; the JSON on one line when
/// `one_line` (`live --json-lines`). With a `--frame-out`, `messages` (when given) gets each
/// target's `nav_msgs/Path` and the frame's `MarkerArray` (`pushdrag node`).
pub fn plan_bag(
    args: &PlanArgs,
    input: &Input,
    planned: PlannedFrame,
    params: &Params,
    one_line: bool,
    messages: Option<&mut FrameMessages>,
) -> Result<String, CliError> {
    let bag_path = &input.cloud_path;
    let frame = planned.frame.clone();
    if planned.analysis.targets.is_empty() {
        let why = frame
            .notes
            .first()
            .map_or_else(String::new, |note| format!(" ({note})"));
        return Err(CliError::Target {
            text: String::new(),
            message: format!(
                "frame {} of {} has no detections{why}: give --target CX,CY,CZ,SX,SY,SZ (RoI \
                 frame)",
                args.frame,
                bag_path.display()
            ),
        });
    }
    let planned = Planned::from(planned);
    let notes: Vec<&String> = input.notes.iter().chain(&frame.notes).collect();
    let frame_out = match &args.frame_out {
        Some(name) => {
            let stamp_ns = frame.stamp_ns.unwrap_or(0);
            let roi_from_out = input
                .roi_from_tf_frame(name, stamp_ns)
                .map_err(|error| FileError::new(bag_path, format!("--frame-out: {error}")))?;
            Some(FrameOut {
                name: pushdrag::formats::bag::frames::tf_frame(name).to_owned(),
                stamp_ns,
                out_from_roi: roi_from_out.inverse(),
            })
        }
        None => None,
    };
    if let (Some(out), Some(mcap_path)) = (&frame_out, &args.path_mcap) {
        write_path_mcap(mcap_path, out, &planned.targets)?;
    }
    if let (Some(out), Some(messages)) = (&frame_out, messages) {
        let poses = path_poses(out, &planned.targets);
        for ((id, _), poses) in planned.targets.iter().zip(&poses) {
            let payload = encode_path(&PathToWrite {
                topic: "",
                frame_id: &out.name,
                stamp_ns: out.stamp_ns,
                poses,
            });
            messages.paths.push((topic_safe(id), payload));
        }
        messages.markers = Some(frame_markers(out, &planned.targets, params));
    }
    if args.json {
        let reports = planned.reports(params, &|value, target| {
            if let Some(out) = &frame_out {
                value["frame_out"] = out.json(target);
            }
        });
        let mut document = serde_json::json!({
            "frame": args.frame,
            "stamp_ns": frame.stamp_ns,
            "notes": notes,
        });
        // One target's keys are also at the top level, as `plan --cloud` prints them for a
        // single target of a cloud file.
        if let [only] = &reports[..]
            && let (Some(object), Some(fields)) = (document.as_object_mut(), only.as_object())
        {
            for (key, value) in fields {
                object.entry(key.clone()).or_insert_with(|| value.clone());
            }
        }
        document["targets"] = serde_json::Value::Array(reports);
        let mut text = if one_line {
            serde_json::to_string(&document)
        } else {
            serde_json::to_string_pretty(&document)
        }
        .unwrap_or_default();
        text.push('\n');
        return Ok(text);
    }
    let mut text = format!(
        "{} frame {} (stamp {} ns)\n",
        bag_path.display(),
        args.frame,
        frame
            .stamp_ns
            .map_or_else(|| "-".to_owned(), |s| s.to_string())
    );
    for note in &notes {
        text.push_str(&format!("note: {note}\n"));
    }
    for (id, target) in &planned.targets {
        text.push_str(&format!(
            "\n== target {id}\n{}",
            report(target, params).to_text()
        ));
    }
    Ok(text)
}

/// What `pushdrag node` publishes of a frame besides its document: each target's id (as a
/// topic name part) with its `nav_msgs/Path` payload, and the frame's `MarkerArray`.
#[derive(Default)]
pub struct FrameMessages {
    pub paths: Vec<(String, Vec<u8>)>,
    pub markers: Option<Vec<u8>>,
}

/// The frame's blocks, fruits and paths as a `MarkerArray` in `out`.
fn frame_markers(out: &FrameOut, planned: &[(String, PlannedTarget)], params: &Params) -> Vec<u8> {
    let targets: Vec<TargetMarkers> = planned
        .iter()
        .map(|(id, target)| target_markers(&topic_safe(id), target, &out.out_from_roi, params))
        .collect();
    let rotation = out.out_from_roi.rotation.coords;
    encode_marker_array(&FrameMarkers {
        frame_id: &out.name,
        stamp_ns: out.stamp_ns,
        orientation: [rotation.x, rotation.y, rotation.z, rotation.w],
        targets: &targets,
    })
}

/// A bag's plan moved into a TF frame of the robot at the frame's stamp.
struct FrameOut {
    name: String,
    stamp_ns: u64,
    out_from_roi: nalgebra::Isometry3<f64>,
}

impl FrameOut {
    /// Each waypoint's time (from the pick's start), stage and position in the frame.
    fn waypoints(&self, planned: &PlannedTarget) -> Vec<(f64, &'static str, [f64; 3])> {
        planned
            .plan
            .waypoints
            .iter()
            .map(|waypoint| {
                let position = self.out_from_roi * waypoint.position;
                (
                    waypoint.t,
                    waypoint.stage.as_str(),
                    [position.x, position.y, position.z],
                )
            })
            .collect()
    }

    fn json(&self, planned: &PlannedTarget) -> serde_json::Value {
        let waypoints: Vec<serde_json::Value> = self
            .waypoints(planned)
            .into_iter()
            .map(|(t, stage, position)| {
                serde_json::json!({ "t": t, "stage": stage, "position": position })
            })
            .collect();
        serde_json::json!({ "frame": self.name, "waypoints": waypoints })
    }
}

/// Writes each target's path as a `nav_msgs/Path` on `/pushdrag/target_{id}/path`, its poses
/// stamped at the frame's stamp plus their waypoint times.
fn write_path_mcap(
    path: &Path,
    out: &FrameOut,
    planned: &[(String, PlannedTarget)],
) -> Result<(), CliError> {
    let topics: Vec<String> = planned
        .iter()
        .map(|(id, _)| format!("/pushdrag/target_{}/path", topic_safe(id)))
        .collect();
    let poses = path_poses(out, planned);
    let paths: Vec<PathToWrite<'_>> = topics
        .iter()
        .zip(&poses)
        .map(|(topic, poses)| PathToWrite {
            topic,
            frame_id: &out.name,
            stamp_ns: out.stamp_ns,
            poses,
        })
        .collect();
    let bytes = write_paths(&paths).map_err(|error| error.in_file(path))?;
    pushdrag::formats::atomic::write_atomically(path, &bytes)?;
    Ok(())
}

/// Each target's path poses in `out`: stamped at the frame's stamp plus their waypoint times.
fn path_poses(out: &FrameOut, planned: &[(String, PlannedTarget)]) -> Vec<Vec<(u64, [f64; 3])>> {
    planned
        .iter()
        .map(|(_, planned)| {
            out.waypoints(planned)
                .into_iter()
                .map(|(t, _, position)| {
                    let offset_ns = (t.max(0.0) * 1e9).round() as u64;
                    (out.stamp_ns.saturating_add(offset_ns), position)
                })
                .collect()
        })
        .collect()
}

/// A target id as a ROS topic name part: letters, digits and `_` kept, the rest `_`.
fn topic_safe(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
