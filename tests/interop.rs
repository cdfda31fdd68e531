//! Interoperability with real third-party files: every file of the folder named by
//! `PUSHDRAG_INTEROP_DATA` (the project's `../shared/data`) must give what its MANIFEST.md
//! states, through the real `pushdrag info --json`. The files are never copied into the
//! project. Run with
//! `PUSHDRAG_INTEROP_DATA=../shared/data cargo test --test interop -- --ignored`.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

struct Expectation {
    file: String,
    expect: String,
    points: Option<u64>,
    finite: Option<u64>,
    fields: String,
}

/// The rows of the manifest's main table.
fn manifest(folder: &Path) -> Vec<Expectation> {
    let text = std::fs::read_to_string(folder.join("MANIFEST.md")).expect("MANIFEST.md reads");
    text.lines()
        .filter(|line| {
            line.starts_with("| ") && !line.starts_with("| file") && !line.starts_with("|---")
        })
        .map(|line| {
            line.trim()
                .trim_matches('|')
                .split(" | ")
                .map(str::trim)
                .collect::<Vec<_>>()
        })
        .filter(|cells| cells.len() >= 5 && matches!(cells[1], "ok" | "error" | "any"))
        .map(|cells| Expectation {
            file: cells[0].to_owned(),
            expect: cells[1].to_owned(),
            points: cells[2].parse().ok(),
            finite: cells[3].parse().ok(),
            fields: cells[4].to_owned(),
        })
        .collect()
}

/// A topic as the manifest lists it: `(topic, schema, encoding, messages)`.
type ManifestTopic = (String, String, String, u64);

/// An MCAP row's topics `(topic, schema, encoding, messages)` and the frames' `(points,
/// finite)` given after `frames:`.
fn parse_topics(cell: &str) -> (Vec<ManifestTopic>, Vec<(u64, u64)>) {
    let mut frames = Vec::new();
    let mut rest = cell.to_owned();
    if let Some(start) = rest.find(" frames: ") {
        let after = &rest[start + " frames: ".len()..];
        let end = after.find(", /").unwrap_or(after.len());
        for frame in after[..end].split("; ") {
            let numbers: Vec<u64> = frame
                .split(|c: char| !c.is_ascii_digit())
                .filter_map(|t| t.parse().ok())
                .collect();
            frames.push((numbers[0], numbers[1]));
        }
        rest = format!("{}{}", &rest[..start], &after[end..]);
    }
    let topics = rest
        .split("), ")
        .map(|entry| {
            let entry = entry.trim_end_matches(')');
            let (topic, inner) = entry
                .split_once(" (")
                .expect("topic (schema, encoding, count)");
            let parts: Vec<&str> = inner.split(", ").collect();
            (
                topic.to_owned(),
                parts[0].to_owned(),
                parts[1].to_owned(),
                parts[2].parse().expect("message count"),
            )
        })
        .collect();
    (topics, frames)
}

fn info(path: &Path) -> (bool, Value, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_pushdrag"))
        .args(["info", "--json"])
        .arg(path)
        .output()
        .expect("pushdrag runs");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{}: {stderr}", path.display());
    if output.status.success() {
        let json = serde_json::from_slice(&output.stdout).expect("info --json prints JSON");
        (true, json, stderr)
    } else {
        assert_eq!(
            output.status.code(),
            Some(2),
            "{}: {stderr}",
            path.display()
        );
        (false, Value::Null, stderr)
    }
}

fn data_folder() -> PathBuf {
    let folder = std::env::var_os("PUSHDRAG_INTEROP_DATA")
        .expect("set PUSHDRAG_INTEROP_DATA to the shared data folder (../shared/data)");
    let folder = PathBuf::from(folder);
    // Relative to where `cargo test` was started, which is the crate's folder.
    if folder.is_absolute() {
        folder
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(folder)
    }
}

#[test]
#[ignore = "needs PUSHDRAG_INTEROP_DATA=../shared/data; run with --ignored"]
fn every_manifest_file_reads_as_stated() {
    let folder = data_folder();
    let rows = manifest(&folder);
    assert!(rows.len() >= 50, "the manifest lists {} files", rows.len());
    let mut failures = Vec::new();
    for row in &rows {
        let path = folder.join(&row.file);
        let (ok, json, stderr) = info(&path);
        let mut check = |condition: bool, what: String| {
            if !condition {
                failures.push(format!("{}: {what}", row.file));
            }
        };
        match row.expect.as_str() {
            "error" => {
                check(!ok, "should be refused".to_owned());
                if !ok {
                    let line = stderr.trim();
                    check(
                        line.starts_with("error: ") && !line.contains('\n'),
                        format!("one error line: {line}"),
                    );
                    check(
                        line.contains(&row.file.rsplit('/').next().unwrap_or_default().to_owned()),
                        format!("names the file: {line}"),
                    );
                    if row.file.ends_with(".mcap") {
                        // A bag without point clouds: the error lists its topics.
                        let (topics, _) = parse_topics(&row.fields);
                        for (topic, ..) in topics {
                            check(line.contains(&topic), format!("lists {topic}: {line}"));
                        }
                    }
                }
            }
            "any" => {}
            _ => {
                check(ok, format!("should open: {}", stderr.trim()));
                if !ok {
                    continue;
                }
                if row.file.ends_with(".mcap") {
                    let (topics, frames) = parse_topics(&row.fields);
                    let listed: Vec<ManifestTopic> = json["topics"]
                        .as_array()
                        .map(|all| {
                            all.iter()
                                .map(|t| {
                                    (
                                        t["topic"].as_str().unwrap_or_default().to_owned(),
                                        t["schema"].as_str().unwrap_or_default().to_owned(),
                                        t["encoding"].as_str().unwrap_or_default().to_owned(),
                                        t["messages"].as_u64().unwrap_or_default(),
                                    )
                                })
                                .collect()
                        })
                        .unwrap_or_default();
                    let mut expected_topics = topics.clone();
                    let mut listed_sorted = listed.clone();
                    expected_topics.sort();
                    listed_sorted.sort();
                    check(
                        listed_sorted == expected_topics,
                        format!("topics {listed:?}, manifest {topics:?}"),
                    );
                    let got: Vec<(u64, u64)> = json["frames"]
                        .as_array()
                        .map(|all| {
                            all.iter()
                                .map(|f| {
                                    (
                                        f["points"].as_u64().unwrap_or(0),
                                        f["finite"].as_u64().unwrap_or(0),
                                    )
                                })
                                .collect()
                        })
                        .unwrap_or_default();
                    check(
                        got == frames,
                        format!("frames {got:?}, manifest {frames:?}"),
                    );
                    check(
                        Some(got.len() as u64) == row.points,
                        format!("{} frames, manifest {:?}", got.len(), row.points),
                    );
                } else {
                    check(
                        json["points"].as_u64() == row.points,
                        format!("points {} vs {:?}", json["points"], row.points),
                    );
                    check(
                        json["finite"].as_u64() == row.finite,
                        format!("finite {} vs {:?}", json["finite"], row.finite),
                    );
                    let fields: Vec<&str> = json["fields"]
                        .as_array()
                        .map(|all| all.iter().filter_map(Value::as_str).collect())
                        .unwrap_or_default();
                    check(
                        fields.join(", ") == row.fields,
                        format!("fields {fields:?} vs {}", row.fields),
                    );
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
#[ignore = "needs PUSHDRAG_INTEROP_DATA=../shared/data; run with --ignored"]
fn a_real_cloud_plans_through_the_cli() {
    let folder = data_folder();
    let bag = folder.join("ros2_bags/ros2_mug_le.mcap");
    let output = Command::new(env!("CARGO_BIN_EXE_pushdrag"))
        .args([
            "plan",
            "--json",
            "--frame",
            "1",
            "--target",
            "0.0,0.0,1.0,0.05,0.05,0.05",
            "--cloud",
        ])
        .arg(&bag)
        .output()
        .expect("pushdrag runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let plan: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let counted: u64 = plan["layers"]
        .as_array()
        .expect("layers")
        .iter()
        .flat_map(|layer| layer["blocks"].as_array().cloned().unwrap_or_default())
        .map(|block| block["count"].as_u64().unwrap_or(0))
        .sum();
    assert!(counted > 0, "the mug scene has points around (0, 0, 1)");
}

/// The robot bags of `realsense_ros/` (MCAP folder, sqlite3 folder with JPEG and
/// compressedDepth and a moving camera, ROS 1 bag) give their truth through the real binary,
/// every frame.
#[test]
#[ignore = "needs PUSHDRAG_INTEROP_DATA=../shared/data; run with --ignored"]
fn robot_bags_give_their_truth() {
    let folder = data_folder().join("realsense_ros");
    let mut checked = 0;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&folder)
        .expect("realsense_ros lists")
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|path| path.to_string_lossy().ends_with(".truth.json"))
        .collect();
    entries.sort();
    for truth_path in entries {
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(&truth_path).expect("truth reads"))
                .expect("truth is JSON");
        let name = truth_path.to_string_lossy().replace(".truth.json", "");
        // A ROS 2 bag is a folder of that name; a ROS 1 bag is that name with `.bag`.
        let folder_bag = PathBuf::from(&name);
        let bag = if folder_bag.exists() {
            folder_bag
        } else {
            PathBuf::from(format!("{name}.bag"))
        };
        let has_detections = truth["topics"].get("det").is_some();
        checked += common::truth::check_bag_against_truth(&bag, &truth, !has_detections);
    }
    assert!(checked >= 7, "frames checked: {checked}");
}
