//! One way in: every input path plans a frame the same way. A target box given for a robot's
//! bag is checked against the frame's cloud as a session's targets are (`plan --cloud BAG`
//! and `record --cloud BAG` planned a box typed in the wrong frame without a word), and the
//! ways of naming a session (its folder, its file) plan alike.

mod common;

use common::bounded::run_bounded;
use std::path::PathBuf;

fn bundled(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn robot_bag() -> String {
    bundled("sessions/robot-fig4a-single-push/bag")
        .display()
        .to_string()
}

/// Five metres off: in no frame of the bag's cloud.
const FAR_TARGET: &str = "5,5,5,0.03,0.03,0.04";

#[test]
fn a_target_outside_a_bags_cloud_is_refused_by_plan() {
    let bag = robot_bag();
    run_bounded(
        &["plan", "--cloud", &bag, "--target", FAR_TARGET, "--json"],
        &[],
    )
    .assert_refused(&["bag", "target 1", "outside the cloud's bounds"]);
}

#[test]
fn a_target_inside_a_bags_cloud_is_planned() {
    let bag = robot_bag();
    let run = run_bounded(
        &[
            "plan",
            "--cloud",
            &bag,
            "--target",
            "0,0,0,0.034,0.034,0.044",
            "--json",
        ],
        &[],
    );
    run.assert_success();
    let plan: serde_json::Value = serde_json::from_str(&run.stdout).expect("JSON");
    assert_eq!(plan["targets"][0]["id"], "1");
    assert_eq!(plan["frame"], 0);
}

#[cfg(feature = "record")]
#[test]
fn a_target_outside_a_bags_cloud_is_refused_by_record() {
    let bag = robot_bag();
    let folder = std::env::temp_dir().join(format!("pushdrag-one-way-in-{}", std::process::id()));
    std::fs::create_dir_all(&folder).expect("scratch folder");
    let output = folder.join("far.rrd");
    let output_text = output.display().to_string();
    run_bounded(
        &[
            "record",
            "--cloud",
            &bag,
            "--target",
            FAR_TARGET,
            "-o",
            &output_text,
        ],
        &[],
    )
    .assert_refused(&["bag", "target 1", "outside the cloud's bounds"]);
    assert!(!output.exists(), "no recording is left of a refused input");
    std::fs::remove_dir_all(&folder).ok();
}

#[test]
fn a_session_plans_alike_by_its_folder_and_by_its_file() {
    let folder = bundled("sessions/fig8a-drag");
    let file = folder.join("session.toml");
    let by_folder = run_bounded(&["plan", &folder.display().to_string(), "--json"], &[]);
    let by_file = run_bounded(&["plan", &file.display().to_string(), "--json"], &[]);
    by_folder.assert_success();
    by_file.assert_success();
    assert_eq!(by_folder.stdout, by_file.stdout);
}

#[test]
fn a_missing_target_id_is_refused_against_the_session() {
    let folder = bundled("sessions/fig8a-drag");
    run_bounded(
        &[
            "plan",
            &folder.display().to_string(),
            "--target",
            "no-such-id",
        ],
        &[],
    )
    .assert_refused(&["session.toml", "no target `no-such-id`"]);
}
