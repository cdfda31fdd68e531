//! Stamps a recording gets wrong, through the real binary: a detection far from its frame's
//! stamp is not that frame's, and one near it is placed with TF at its own stamp; a pick
//! attempt is found by the stamp it was saved with, so a bag trimmed of its first frames
//! still counts each label on its own frame, and an attempt no frame has is orphaned
//! (named by `report` and `plan`, never counted on another frame).

mod common;

use common::bounded::run_bounded;
use nalgebra::Isometry3;
use pushdrag::formats::bag::detection3d::{Detection, IDENTITY_ORIENTATION};
use pushdrag::formats::bag::image_writer::{
    DETECTION3D_ARRAY, MessageToWrite, TF_MESSAGE, encode_tf_message, write_mcap,
};
use pushdrag::formats::bag::tf_message::StampedTransform;
use pushdrag::formats::bag::{
    FrameToWrite, POINT_CLOUD2_ROS2, encode_detection3d_array, encode_point_cloud2, write_bag,
};
use pushdrag::model::Cloud;
use std::path::Path;

const START: u64 = 1_765_000_000_000_000_000;
const MS: u64 = 1_000_000;

fn json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout).expect("JSON on stdout")
}

/// Points around a berry 0.3 m ahead of the camera (x forward in `camera`).
fn camera_cloud(stamp_ns: u64) -> Cloud {
    let mut positions = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            positions.push([0.3, -0.1 + 0.02 * i as f32, -0.1 + 0.02 * j as f32]);
        }
    }
    Cloud {
        positions,
        frame_id: "camera".to_owned(),
        timestamp_ns: Some(stamp_ns),
        ..Cloud::default()
    }
}

/// A bag whose camera rides forward at 1 m/s on `/tf` (base_link -> camera), with two
/// PointCloud2 frames (at START and START + 500 ms) and one Detection3DArray stamped 10 ms
/// after the first frame: a berry 0.3 m ahead of the camera.
fn moving_camera_bag() -> Vec<u8> {
    let mut messages = Vec::new();
    for step in 0..=70u64 {
        let stamp_ns = START + step * 10 * MS;
        let forward = (step * 10) as f64 / 1000.0;
        let transform = StampedTransform {
            stamp_ns,
            parent: "base_link".to_owned(),
            child: "camera".to_owned(),
            parent_from_child: Isometry3::translation(forward, 0.0, 0.0),
        };
        messages.push(MessageToWrite {
            topic: "/tf".to_owned(),
            schema: TF_MESSAGE,
            time_ns: stamp_ns,
            data: encode_tf_message(&[transform], true),
        });
        if step == 0 || step == 50 {
            messages.push(MessageToWrite {
                topic: "/camera/points".to_owned(),
                schema: POINT_CLOUD2_ROS2,
                time_ns: stamp_ns,
                data: encode_point_cloud2(&camera_cloud(stamp_ns), stamp_ns),
            });
        }
        if step == 1 {
            let berry = Detection {
                id: "7".to_owned(),
                class_id: "ripe".to_owned(),
                score: 0.9,
                center: [0.3, 0.0, 0.0],
                orientation: IDENTITY_ORIENTATION,
                size: [0.03, 0.03, 0.04],
                frame_id: "camera".to_owned(),
            };
            messages.push(MessageToWrite {
                topic: "/detections".to_owned(),
                schema: DETECTION3D_ARRAY,
                time_ns: stamp_ns,
                data: encode_detection3d_array(&[berry], stamp_ns, "camera"),
            });
        }
    }
    messages.sort_by_key(|m| m.time_ns);
    write_mcap(&messages).expect("writes")
}

fn plan_frame(bag: &Path, frame: &str, extra: &[&str]) -> common::bounded::Bounded {
    let bag = bag.to_string_lossy();
    let mut args = vec!["plan", "--cloud", &bag, "--frame", frame, "--json"];
    args.extend_from_slice(extra);
    run_bounded(&args, &[])
}

/// The detection, stamped 10 ms after the frame, is placed where the camera was then
/// (10 mm further forward: +y in the RoI frame), not where it was at the frame's stamp.
#[test]
fn a_detection_is_placed_with_tf_at_its_own_stamp() {
    let folder = common::scratch("stamps-own-stamp");
    let bag = folder.join("moving.mcap");
    std::fs::write(&bag, moving_camera_bag()).expect("written");
    let planned = plan_frame(&bag, "0", &[]);
    planned.assert_success();
    let plan = json(&planned.stdout);
    let center = &plan["targets"][0]["target"]["center"];
    let forward = center[1].as_f64().expect("y");
    // REP 103: y_roi = x_base_link = 0.3 (ahead of the camera) + 0.01 (the camera at 10 ms).
    assert!(
        (forward - 0.31).abs() < 1e-6,
        "the berry is placed at the detection's stamp: {center}"
    );
}

/// Half a second after the only detection, the frame has none of its own: `plan` says how
/// far the nearest was, and a wider tolerance takes it.
#[test]
fn a_detection_far_from_the_frames_stamp_is_not_that_frames() {
    let folder = common::scratch("stamps-far-detection");
    let bag = folder.join("moving.mcap");
    std::fs::write(&bag, moving_camera_bag()).expect("written");
    plan_frame(&bag, "1", &[]).assert_refused(&[
        "no detections",
        "no detection within 50 ms",
        "the nearest is 490 ms away",
    ]);
    let widened = plan_frame(&bag, "1", &["--detection-tolerance-ms", "600"]);
    widened.assert_success();
    let plan = json(&widened.stdout);
    assert_eq!(plan["targets"][0]["id"], "7", "{plan}");
}

/// Frame `n` of the recording: stamped `START + n * 100 ms`, with a leaf under the berry's
/// right (an obstacle of the horizontal push) only in frame 3. Two far points keep the
/// berry's centre within the cloud's bounds.
fn recorded_frame(n: u64) -> Cloud {
    let mut positions = vec![[-0.2, -0.2, -0.2], [0.2, 0.2, 0.2]];
    if n == 3 {
        positions.extend((0..30).map(|i| [0.04, -0.01 + 0.0005 * i as f32, -0.035]));
    }
    Cloud {
        positions,
        frame_id: "roi".to_owned(),
        timestamp_ns: Some(START + n * 100 * MS),
        ..Cloud::default()
    }
}

/// The recording's frames `first..6` as a bag (frames before `first` dropped, as a trimmed
/// or re-exported bag has them).
fn write_recording(path: &Path, first: u64) {
    let clouds: Vec<Cloud> = (first..6).map(recorded_frame).collect();
    let frames: Vec<FrameToWrite<'_>> = clouds
        .iter()
        .map(|cloud| FrameToWrite {
            cloud,
            detections: &[],
        })
        .collect();
    let bytes = write_bag(&frames, "/points", "/detections").expect("writes");
    std::fs::write(path, bytes).expect("written");
}

/// A session on the recording: berry 1 at the origin, an attempt at frame 3 (the leaf: its
/// push succeeded) and one at frame 0 (no obstacle: left out), each with its frame's stamp.
fn write_session(folder: &Path) {
    std::fs::create_dir_all(folder).expect("folder");
    write_recording(&folder.join("cloud.mcap"), 0);
    let session = format!(
        r#"name = "trimmed"
description = "pick attempts saved with their frames' stamps"

[cloud]
path = "cloud.mcap"
frame = 0

[[targets]]
id = "1"
center = [0.0, 0.0, 0.0]
size = [0.03, 0.03, 0.04]

[[attempts]]
frame = 3
stamp = {three}
target = "1"
[attempts.outcome]
horizontal = "success"
whole = "success"

[[attempts]]
frame = 0
stamp = {zero}
target = "1"
[attempts.outcome]
whole = "failure"
"#,
        three = START + 300 * MS,
        zero = START,
    );
    std::fs::write(folder.join("session.toml"), session).expect("written");
}

fn report_json(folder: &Path) -> serde_json::Value {
    let folder = folder.to_string_lossy();
    let report = run_bounded(&["report", &folder, "--json"], &[]);
    report.assert_success();
    json(&report.stdout)
}

/// The bag trimmed of its first two frames: the attempt saved at frame 3 is found at its
/// stamp (now frame 1) and counts its push; the one at frame 0 has no frame any more, and
/// is named as orphaned by `report` (text and JSON) and `plan`, not counted on frame 0.
#[test]
fn a_trimmed_bag_counts_each_attempt_on_its_own_frame_and_names_orphans() {
    let folder = common::scratch("stamps-trimmed");
    let session = folder.join("trimmed");
    write_session(&session);

    let whole = report_json(&folder);
    let stages = &whole["groups"][0]["stages"];
    assert_eq!(stages["horizontal"]["attempts"], 1, "{whole}");
    assert_eq!(whole["groups"][0]["without_obstacles"], 1, "{whole}");
    assert_eq!(whole["orphaned_attempts"], serde_json::json!([]));

    // Re-exported without its first two frames.
    write_recording(&session.join("cloud.mcap"), 2);
    let trimmed = report_json(&folder);
    let stages = &trimmed["groups"][0]["stages"];
    assert_eq!(stages["horizontal"]["attempts"], 1, "{trimmed}");
    assert_eq!(stages["horizontal"]["successes"], 1, "{trimmed}");
    assert_eq!(stages["whole"]["attempts"], 1, "{trimmed}");
    assert_eq!(stages["whole"]["successes"], 1, "{trimmed}");
    assert_eq!(
        trimmed["groups"][0]["without_obstacles"], 0,
        "the orphan is not counted on another frame: {trimmed}"
    );
    assert_eq!(trimmed["bag_attempts"], 1, "{trimmed}");
    let orphans = trimmed["orphaned_attempts"].as_array().expect("a list");
    assert_eq!(orphans.len(), 1, "{trimmed}");
    assert_eq!(orphans[0]["frame"], 0);
    assert_eq!(orphans[0]["stamp_ns"], START);
    assert_eq!(orphans[0]["target"], "1");

    let folder_text = folder.to_string_lossy();
    let text = run_bounded(&["report", &folder_text], &[]);
    text.assert_success();
    let text = text.stdout.clone();
    assert!(
        text.contains("1 orphaned pick attempt")
            && text.contains(&format!("attempt 1 @ frame 0 (stamp {START} ns")),
        "{text}"
    );

    let session_text = session.to_string_lossy();
    let plan = run_bounded(&["plan", &session_text, "--json"], &[]);
    plan.assert_success();
    let plan = json(&plan.stdout);
    let notes = plan["notes"].as_array().expect("notes");
    assert!(
        notes.iter().any(|note| {
            let note = note.as_str().unwrap_or_default();
            note.contains("attempt 1 @ frame 0") && note.contains("orphaned")
        }),
        "{plan}"
    );
}

/// An attempt saved without a stamp (an older session) is still found by its index, and
/// `plan` says so.
#[test]
fn an_attempt_saved_without_a_stamp_is_found_by_its_index_with_a_note() {
    let folder = common::scratch("stamps-unstamped");
    let session = folder.join("trimmed");
    write_session(&session);
    let file = session.join("session.toml");
    let text = std::fs::read_to_string(&file).expect("read");
    let unstamped: String = text
        .lines()
        .filter(|line| !line.starts_with("stamp = "))
        .map(|line| format!("{line}\n"))
        .collect();
    std::fs::write(&file, unstamped).expect("written");
    let whole = report_json(&folder);
    assert_eq!(whole["groups"][0]["stages"]["horizontal"]["attempts"], 1);
    assert_eq!(whole["orphaned_attempts"], serde_json::json!([]));
    let session_text = session.to_string_lossy();
    let plan = run_bounded(&["plan", &session_text, "--json"], &[]);
    plan.assert_success();
    let plan = json(&plan.stdout);
    assert!(
        plan["notes"]
            .as_array()
            .expect("notes")
            .iter()
            .any(|note| note
                .as_str()
                .unwrap_or_default()
                .contains("found by frame index")),
        "{plan}"
    );
}

/// The app, driven through its state (no window): attempts found by their stamps, orphans
/// named in the panel, and target boxes edited on disk planned anew when it reads the
/// session again.
#[cfg(feature = "record")]
mod app {
    use super::{START, write_recording, write_session};
    use pushdrag::app::Action;
    use pushdrag::app::workbench::Workbench;
    use pushdrag::formats::session::StageOutcome;
    use std::path::Path;
    use std::sync::Arc;
    use std::time::Duration;

    fn opened(path: &Path) -> Workbench {
        let mut workbench = Workbench::new(Arc::new(|_: &[rerun::log::LogMsg]| {}));
        workbench.apply(Action::OpenPath(path.to_owned()));
        loaded(&mut workbench);
        workbench
    }

    fn loaded(workbench: &mut Workbench) {
        assert!(workbench.wait_for_load(Duration::from_secs(120)), "in time");
        let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
        assert!(errors.is_empty(), "{errors:?}");
    }

    /// In a bag trimmed of its first two frames, the attempt saved at frame 3 shows at its
    /// stamp's frame (1), and frame 0 shows the target's own label, not the orphan's; the
    /// panel names the orphan.
    #[test]
    fn the_app_finds_attempts_by_stamp_and_names_orphans() {
        let folder = crate::common::scratch("stamps-app-trimmed");
        let session = folder.join("trimmed");
        write_session(&session);
        write_recording(&session.join("cloud.mcap"), 2);
        let mut workbench = opened(&session);
        workbench.apply(Action::SetFrame(1));
        loaded(&mut workbench);
        assert_eq!(
            workbench.shown_outcome("1").horizontal,
            StageOutcome::Success,
            "frame 1 holds the attempt saved at frame 3"
        );
        workbench.apply(Action::SetFrame(0));
        loaded(&mut workbench);
        assert_eq!(
            workbench.shown_outcome("1").whole,
            StageOutcome::Unknown,
            "the orphan's label is not shown on frame 0"
        );
        let view = workbench.view.as_ref().expect("a view");
        let orphans = view.orphan_notes();
        assert_eq!(orphans.len(), 1, "{orphans:?}");
        assert!(
            orphans[0].contains(&format!("attempt 1 @ frame 0 (stamp {START} ns)")),
            "{orphans:?}"
        );
    }

    /// A session whose target box is edited on disk while the app shows it: reading it
    /// again plans the box saved now.
    #[test]
    fn a_target_box_edited_on_disk_is_planned_anew_on_reload() {
        let folder = crate::common::scratch("stamps-app-reload");
        let session = folder.join("trimmed");
        write_session(&session);
        let mut workbench = opened(&session);
        // Frame 3: the leaf under the berry's right.
        workbench.apply(Action::SetFrame(3));
        loaded(&mut workbench);
        let target_of = |workbench: &Workbench| {
            let view = workbench.view.as_ref().expect("a view");
            let (_, planned) = view.target().expect("a target");
            (planned.roi.target.center.x, planned.counts)
        };
        let (x_before, counts_before) = target_of(&workbench);
        assert_eq!(x_before, 0.0);
        let file = session.join("session.toml");
        let text = std::fs::read_to_string(&file).expect("read");
        let moved = text.replacen("center = [0.0, 0.0, 0.0]", "center = [0.04, 0.0, 0.0]", 1);
        assert_ne!(moved, text);
        std::fs::write(&file, moved).expect("written");
        workbench.apply(Action::ReloadLabels);
        loaded(&mut workbench);
        let (x_after, counts_after) = target_of(&workbench);
        assert!(
            (x_after - 0.04).abs() < 1e-12,
            "re-planned at the box saved now"
        );
        assert_eq!(
            workbench.last_update.as_ref().map(|u| u.what),
            Some("targets read again, recounted and re-planned")
        );
        assert_ne!(
            counts_after, counts_before,
            "the leaf is under the box's centre now"
        );
    }
}
