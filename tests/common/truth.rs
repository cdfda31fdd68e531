//! A robot bag checked against its truth (`*.truth.json`, as `../shared/data/realsense_ros`
//! has them and `pushdrag synth --image-bag` writes them): for every frame, through the real
//! `pushdrag plan --cloud BAG --frame N --json`, the target centre within 1 mm, every block
//! count within 2 points and the three strategies equal.

use serde_json::Value;
use std::path::Path;

/// Checks every frame of `bag` against `truth`; `with_target` passes the truth's box as
/// `--target` (a bag without detections). Returns the frames checked.
pub fn check_bag_against_truth(bag: &Path, truth: &Value, with_target: bool) -> usize {
    let frames = truth["frames"].as_array().expect("truth has frames");
    let target = &truth["target_roi"];
    let numbers = |value: &Value| -> Vec<f64> {
        value
            .as_array()
            .expect("an array")
            .iter()
            .map(|v| v.as_f64().expect("a number"))
            .collect()
    };
    let center = numbers(&target["center"]);
    let size = numbers(&target["size"]);
    let box_text = center
        .iter()
        .chain(&size)
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(",");
    for (index, expected) in frames.iter().enumerate() {
        let frame = index.to_string();
        let bag_text = bag.to_string_lossy().into_owned();
        let mut args = vec!["plan", "--cloud", &bag_text, "--frame", &frame, "--json"];
        if with_target {
            args.extend(["--target", &box_text]);
        }
        let output = super::pushdrag(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            output.status.success(),
            "{} frame {index}: {stderr}",
            bag.display()
        );
        let plan: Value = serde_json::from_slice(&output.stdout).expect("plan prints JSON");
        let place = format!("{} frame {index}", bag.display());
        assert_eq!(plan["frame"], index, "{place}");
        assert_eq!(plan["stamp_ns"], expected["stamp_ns"], "{place}: stamp");
        let found = &plan["targets"][0];
        let found_center = numbers(&found["target"]["center"]);
        let distance = (0..3)
            .map(|axis| (found_center[axis] - center[axis]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            distance <= 0.001,
            "{place}: centre {found_center:?} is {distance} m from {center:?}"
        );
        assert_counts_and_stages(found, expected, &place);
    }
    frames.len()
}

/// A target's plan (`found`, one target of `plan --json`) against a truth frame (`expected`):
/// every block count within 2 points, the three strategies equal; `place` names it.
pub fn assert_counts_and_stages(found: &Value, expected: &Value, place: &str) {
    for layer in found["layers"].as_array().expect("layers") {
        for block in layer["blocks"].as_array().expect("blocks") {
            let key = format!(
                "{}:{}",
                layer["layer"],
                block["name"].as_str().unwrap_or("")
            );
            let want = expected["counts"][&key].as_i64().expect("a truth count");
            let got = block["count"].as_i64().expect("a count");
            assert!(
                (got - want).abs() <= 2,
                "{place}: block {key} has {got} points, truth {want}"
            );
        }
    }
    for stage in ["horizontal", "vertical", "drag"] {
        assert_eq!(
            found["stages"][stage]["strategy"], expected["stages"][stage],
            "{place}: {stage}"
        );
    }
}
