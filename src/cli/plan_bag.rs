//! `pushdrag plan --cloud BAG`: one frame of a robot's bag planned in the RoI frame (through
//! TF to `--roi-frame`), for the `--target` boxes or else the frame's detections; the JSON
//! adds the frame, its stamp and notes on how the bag was placed.

use super::{CliError, PlanArgs, parse_target, report};
use pushdrag::formats::FileError;
use pushdrag::input::{OpenOptions, open_input_with};
use pushdrag::model::{Params, TargetBox};
use pushdrag::perception::pipeline::{add_contacts, plan_targets};
use std::path::Path;

/// Plans frame `--frame` of the bag at `bag_path`.
pub fn plan_bag(args: &PlanArgs, bag_path: &Path, params: &Params) -> Result<String, CliError> {
    let options = OpenOptions {
        topic: args.topic.clone(),
        roi_frame: args.roi_frame.clone(),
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
    let frame = input.frame(args.frame)?;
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
        return Err(CliError::Target {
            text: String::new(),
            message: format!(
                "frame {} of {} has no detections: give --target CX,CY,CZ,SX,SY,SZ (RoI frame)",
                args.frame,
                bag_path.display()
            ),
        });
    }
    let cloud = &frame.cloud_in_roi;
    let boxes: Vec<TargetBox> = targets.iter().map(|(_, t)| *t).collect();
    let mut planned = plan_targets(&boxes, Some(&cloud.positions), None, params);
    add_contacts(&mut planned, &cloud.positions, None, params);
    if args.json {
        let reports: Vec<serde_json::Value> = targets
            .iter()
            .zip(&planned)
            .map(|((id, _), planned)| report(planned, params).to_json_value_with_id(id))
            .collect();
        let mut document = serde_json::json!({
            "frame": args.frame,
            "stamp_ns": frame.stamp_ns,
            "notes": input.notes,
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
        let mut text = serde_json::to_string_pretty(&document).unwrap_or_default();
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
    for note in &input.notes {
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
