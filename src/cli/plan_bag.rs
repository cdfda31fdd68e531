//! `pushdrag plan --cloud BAG`: one frame of a robot's bag planned in the RoI frame (through
//! TF to `--roi-frame`), for the `--target` boxes or else the frame's detections; the JSON
//! adds the frame, its stamp and notes on how the bag was placed.

use super::{CliError, PlanArgs, parse_target, report};
use pushdrag::formats::FileError;
use pushdrag::formats::bag::path_writer::{PathToWrite, write_paths};
use pushdrag::input::{OpenOptions, open_input_with};
use pushdrag::model::{Params, TargetBox};
use pushdrag::perception::pipeline::{PlannedTarget, add_contacts, plan_targets};
use std::path::Path;

/// Plans frame `--frame` of the bag at `bag_path`.
pub fn plan_bag(args: &PlanArgs, bag_path: &Path, params: &Params) -> Result<String, CliError> {
    let options = OpenOptions {
        topic: args.topic.clone(),
        roi_frame: args.roi_frame.clone(),
        camera_info: args.camera_info.clone(),
        detection_tolerance: Some(std::time::Duration::from_millis(
            args.detection_tolerance_ms,
        )),
    };
    let input = open_input_with(bag_path, &options)?;
    if args.frame >= input.frames.len() {
        return Err(FileError::new(
            bag_path,
            format!(
                "no frame {} (the bag has {})",
                args.frame,
                input.frames.len()
            ),
        )
        .into());
    }
    plan_input_frame(args, &input, args.frame, bag_path, params, false)
}

/// Plans frame `number` of an opened bag `input` (`bag_path` names it) as `plan --cloud BAG`
/// does; the document says `args.frame` (a live frame's number since `live` started), on one
/// line when `one_line`.
pub fn plan_input_frame(
    args: &PlanArgs,
    input: &pushdrag::input::Input,
    number: usize,
    bag_path: &Path,
    params: &Params,
    one_line: bool,
) -> Result<String, CliError> {
    let frame = input.frame(number)?;
    let targets: Vec<(String, TargetBox)> = if args.targets.is_empty() {
        frame.detections.clone()
    } else {
        args.targets
            .iter()
            .enumerate()
            .map(|(index, text)| parse_target(text).map(|t| ((index + 1).to_string(), t)))
            .collect::<Result<_, _>>()?
    };
    if targets.is_empty() {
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
    let notes: Vec<&String> = input.notes.iter().chain(&frame.notes).collect();
    let cloud = &frame.cloud_in_roi;
    let boxes: Vec<TargetBox> = targets.iter().map(|(_, t)| *t).collect();
    let mut planned = plan_targets(&boxes, Some(&cloud.positions), None, params);
    add_contacts(&mut planned, &cloud.positions, None, params);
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
        write_path_mcap(mcap_path, out, &targets, &planned)?;
    }
    if args.json {
        let reports: Vec<serde_json::Value> = targets
            .iter()
            .zip(&planned)
            .map(|((id, _), planned)| {
                let mut value = report(planned, params).to_json_value_with_id(id);
                if let Some(out) = &frame_out {
                    value["frame_out"] = out.json(planned);
                }
                super::robustness::add_to(&mut value, args, &cloud.positions, planned, params);
                value
            })
            .collect();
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
    for ((id, _), planned) in targets.iter().zip(&planned) {
        text.push_str(&format!(
            "\n== target {id}\n{}",
            report(planned, params).to_text()
        ));
    }
    Ok(text)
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
    targets: &[(String, TargetBox)],
    planned: &[PlannedTarget],
) -> Result<(), CliError> {
    let topics: Vec<String> = targets
        .iter()
        .map(|(id, _)| format!("/pushdrag/target_{}/path", topic_safe(id)))
        .collect();
    let poses: Vec<Vec<(u64, [f64; 3])>> = planned
        .iter()
        .map(|planned| {
            out.waypoints(planned)
                .into_iter()
                .map(|(t, _, position)| {
                    let offset_ns = (t.max(0.0) * 1e9).round() as u64;
                    (out.stamp_ns.saturating_add(offset_ns), position)
                })
                .collect()
        })
        .collect();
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
