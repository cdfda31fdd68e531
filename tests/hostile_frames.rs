//! Frames that must not give a confident plan, through the real binary under the bounded
//! run (30 s, 1 GiB): a depth stream with another camera's camera_info, or one of another
//! frame, is refused unless `--camera-info` forces it (and the notes say so); a cloud with no
//! finite point in the RoI frame, or non-finite extrinsics, is refused; and a `/tf` of a
//! million samples of one link in descending stamp order opens in bounded time. Every file
//! is crafted here.

mod common;

use common::bounded::run_bounded;
use common::tiny_bag::{self, OPTICAL, Spoil};
use nalgebra::Isometry3;
use pushdrag::formats::bag::image_writer::{
    CAMERA_INFO, MessageToWrite, TF_MESSAGE, encode_camera_info, encode_image, encode_tf_message,
    write_mcap, write_ros1,
};
use pushdrag::formats::bag::tf_message::StampedTransform;
use pushdrag::perception::deproject::Intrinsics;
use serde_json::Value;
use std::path::{Path, PathBuf};

const DEPTH_TOPIC: &str = "/camera/camera/aligned_depth_to_color/image_raw";
const DEPTH_INFO: &str = "/camera/camera/aligned_depth_to_color/camera_info";
const COLOUR_INFO: &str = "/camera/camera/color/camera_info";
/// A box round the tiny bag's detection, in the RoI frame (base_link read as REP 103).
const TARGET: &str = "0.0,0.42,0.2,0.03,0.03,0.04";

/// The tiny bag's pinhole.
fn pinhole() -> Intrinsics {
    Intrinsics {
        fx: 6.0,
        fy: 6.0,
        cx: 3.5,
        cy: 2.5,
        width: tiny_bag::WIDTH,
        height: tiny_bag::HEIGHT,
    }
}

/// Writes `messages` as an MCAP in a scratch folder of its own.
fn write_bag(test: &str, messages: &[MessageToWrite]) -> PathBuf {
    let path = common::scratch(test).join("bag.mcap");
    std::fs::write(&path, write_mcap(messages).expect("writes")).expect("saved");
    path
}

fn text(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

/// The tiny bag's messages with the depth camera_info's re-encoded by `encode` (none: left
/// out).
fn with_depth_info(encode: &dyn Fn(u64) -> Option<Vec<u8>>) -> Vec<MessageToWrite> {
    tiny_bag::messages(true, Spoil::default())
        .into_iter()
        .filter_map(|mut message| {
            if message.topic == DEPTH_INFO {
                message.data = encode(message.time_ns)?;
            }
            Some(message)
        })
        .collect()
}

/// A depth stream whose own camera_info is missing while the colour camera's is there is
/// refused, naming both topics and both frames (it was deprojected with the colour camera's
/// intrinsics, silently); `--camera-info` forces it, and the plan's notes say so.
#[test]
fn a_depth_stream_without_its_own_camera_info_is_refused_unless_forced() {
    let bag = write_bag("hostile-frames-no-own-info", &with_depth_info(&|_| None));
    let bag_text = text(&bag);
    let refused = run_bounded(
        &["plan", "--cloud", &bag_text, "--target", TARGET, "--json"],
        &[],
    );
    refused.assert_refused(&[
        &bag_text,
        DEPTH_TOPIC,
        COLOUR_INFO,
        OPTICAL,
        "--camera-info",
    ]);
    run_bounded(&["info", &bag_text, "--json"], &[]).assert_refused(&[DEPTH_TOPIC, COLOUR_INFO]);

    let forced = run_bounded(
        &[
            "plan",
            "--cloud",
            &bag_text,
            "--target",
            TARGET,
            "--camera-info",
            COLOUR_INFO,
            "--json",
        ],
        &[],
    );
    forced.assert_success();
    let plan: Value = serde_json::from_str(&forced.stdout).expect("JSON");
    let notes: Vec<&str> = plan["notes"]
        .as_array()
        .expect("notes")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(
        notes
            .iter()
            .any(|note| note.contains("forced") && note.contains(COLOUR_INFO)),
        "the notes say which camera_info was forced: {notes:?}"
    );
    let info = run_bounded(
        &["info", &bag_text, "--camera-info", COLOUR_INFO, "--json"],
        &[],
    );
    info.assert_success();
}

/// A camera_info of the depth image's own namespace but of another frame is refused, naming
/// both frames (it was used as if it were the image's own).
#[test]
fn a_camera_info_of_another_frame_is_refused() {
    let other_frame = "camera_depth_optical_frame";
    let bag = write_bag(
        "hostile-frames-other-frame",
        &with_depth_info(&|stamp| Some(encode_camera_info(stamp, other_frame, &pinhole(), true))),
    );
    let bag_text = text(&bag);
    run_bounded(
        &["plan", "--cloud", &bag_text, "--target", TARGET, "--json"],
        &[],
    )
    .assert_refused(&[&bag_text, DEPTH_TOPIC, DEPTH_INFO, OPTICAL, other_frame]);
    // The aligned bags realsense2_camera writes (the same frame on both) still plan.
    let aligned = write_bag(
        "hostile-frames-aligned",
        &tiny_bag::messages(true, Spoil::default()),
    );
    let plan = run_bounded(
        &[
            "plan",
            "--cloud",
            &text(&aligned),
            "--target",
            TARGET,
            "--json",
        ],
        &[],
    );
    plan.assert_success();
    assert!(!plan.stdout.contains("forced"), "{}", plan.stdout);
}

/// The tiny bag with every depth pixel 0 (no return): no finite point in any frame.
fn blind_messages() -> Vec<MessageToWrite> {
    let (width, height) = (tiny_bag::WIDTH, tiny_bag::HEIGHT);
    let zeros = vec![0u8; (width * height * 2) as usize];
    tiny_bag::messages(true, Spoil::default())
        .into_iter()
        .map(|mut message| {
            if message.topic == DEPTH_TOPIC {
                message.data = encode_image(
                    message.time_ns,
                    OPTICAL,
                    width,
                    height,
                    "16UC1",
                    width * 2,
                    &zeros,
                    true,
                );
            }
            message
        })
        .collect()
}

/// A bag whose depth images hold no return at all is refused, frame named: its plan said
/// "no obstacle" of a camera that saw nothing.
#[test]
fn a_bag_frame_with_no_finite_point_is_refused() {
    let bag = write_bag("hostile-frames-blind-bag", &blind_messages());
    let bag_text = text(&bag);
    run_bounded(
        &["plan", "--cloud", &bag_text, "--target", TARGET, "--json"],
        &[],
    )
    .assert_refused(&[&bag_text, "frame 0", "no finite point"]);
    // With its detections as targets, too.
    run_bounded(&["plan", "--cloud", &bag_text, "--json"], &[])
        .assert_refused(&[&bag_text, "no finite point"]);
}

/// A camera_info whose K holds a NaN is refused, naming the topic.
#[test]
fn a_camera_info_with_a_nan_focal_length_is_refused() {
    let nan_pinhole = Intrinsics {
        fx: f64::NAN,
        ..pinhole()
    };
    let messages: Vec<MessageToWrite> = tiny_bag::messages(true, Spoil::default())
        .into_iter()
        .map(|mut message| {
            if message.schema == CAMERA_INFO {
                message.data = encode_camera_info(message.time_ns, OPTICAL, &nan_pinhole, true);
            }
            message
        })
        .collect();
    let bag = write_bag("hostile-frames-nan-k", &messages);
    let bag_text = text(&bag);
    run_bounded(
        &["plan", "--cloud", &bag_text, "--target", TARGET, "--json"],
        &[],
    )
    .assert_refused(&[&bag_text, DEPTH_TOPIC, "NaN"]);
}

/// An ASCII PLY of `points` (x y z red green blue).
fn write_ply(path: &Path, points: &[[&str; 6]]) {
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
         end_header\n",
        points.len()
    );
    for point in points {
        text.push_str(&point.join(" "));
        text.push('\n');
    }
    std::fs::write(path, text).expect("saved");
}

/// Green leaf points around the origin, in layer 4 under the target.
fn leaf_points() -> Vec<[&'static str; 6]> {
    vec![
        ["0.03", "0.0", "-0.035", "40", "160", "40"],
        ["0.031", "0.001", "-0.035", "40", "160", "40"],
        ["0.032", "0.002", "-0.036", "40", "160", "40"],
        ["-0.1", "-0.1", "-0.2", "40", "160", "40"],
        ["0.1", "0.1", "0.2", "40", "160", "40"],
    ]
}

/// A cloud file with no finite point, or none at all, is refused for `plan --cloud`: its
/// plan said "no obstacle" of a cloud that holds nothing. Some NaN points are fine.
#[test]
fn a_cloud_file_with_no_finite_point_is_refused() {
    let folder = common::scratch("hostile-frames-nan-cloud");
    let all_nan = folder.join("all_nan.ply");
    write_ply(&all_nan, &[["nan", "nan", "nan", "0", "0", "0"]; 50]);
    let target = "0.0,0.0,0.0,0.03,0.03,0.04";
    run_bounded(
        &[
            "plan",
            "--cloud",
            &text(&all_nan),
            "--target",
            target,
            "--json",
        ],
        &[],
    )
    .assert_refused(&[&text(&all_nan), "no finite point", "all 50 points"]);
    let empty = folder.join("empty.ply");
    write_ply(&empty, &[]);
    run_bounded(
        &[
            "plan",
            "--cloud",
            &text(&empty),
            "--target",
            target,
            "--json",
        ],
        &[],
    )
    .assert_refused(&[&text(&empty), "no finite point"]);
    // Some NaN points, and a target whose RoI holds nothing: a plan.
    let some_nan = folder.join("some_nan.ply");
    let mut points = leaf_points();
    points.push(["nan", "nan", "nan", "0", "0", "0"]);
    write_ply(&some_nan, &points);
    run_bounded(
        &[
            "plan",
            "--cloud",
            &text(&some_nan),
            "--target",
            target,
            "--json",
        ],
        &[],
    )
    .assert_success();
    let far_target = "0.09,0.09,0.15,0.03,0.03,0.04";
    run_bounded(
        &[
            "plan",
            "--cloud",
            &text(&some_nan),
            "--target",
            far_target,
            "--json",
        ],
        &[],
    )
    .assert_success();
}

/// A session folder with `cloud.ply` of `points` and the session.toml `extra` lines.
fn session_with(test: &str, points: &[[&str; 6]], extra: &str) -> PathBuf {
    let folder = common::scratch(test);
    write_ply(&folder.join("cloud.ply"), points);
    std::fs::write(
        folder.join("session.toml"),
        format!(
            "name = \"{test}\"\ndescription = \"crafted\"\n\n[cloud]\npath = \"cloud.ply\"\n\n\
             {extra}\n[[targets]]\nid = \"1\"\ncenter = [0.0, 0.0, 0.0]\n\
             size = [0.03, 0.03, 0.04]\nsource = \"manual\"\n"
        ),
    )
    .expect("saved");
    folder
}

/// A session whose cloud has no finite point, whose extrinsics hold a NaN, or whose HSI
/// filter keeps no point is refused by `plan SESSION`, naming the file and what is wrong.
#[test]
fn a_session_with_nothing_to_plan_on_is_refused() {
    let all_nan = session_with(
        "hostile-frames-session-nan",
        &[["nan", "nan", "nan", "0", "0", "0"]; 20],
        "",
    );
    run_bounded(&["plan", &text(&all_nan), "--json"], &[])
        .assert_refused(&["cloud.ply", "no finite point"]);

    let nan_extrinsics = session_with(
        "hostile-frames-session-nan-pose",
        &leaf_points(),
        "[roi_from_camera]\ntranslation = [nan, 0.0, 0.0]\nrpy = [0.0, 0.0, 0.0]\n",
    );
    run_bounded(&["plan", &text(&nan_extrinsics), "--json"], &[]).assert_refused(&[
        "session.toml",
        "roi_from_camera.translation",
        "finite",
    ]);

    let filtered_out = session_with(
        "hostile-frames-session-filtered",
        &leaf_points(),
        "[[hsi_filter.rule]]\nname = \"everything\"\naction = \"drop\"\n",
    );
    run_bounded(&["plan", &text(&filtered_out), "--json"], &[])
        .assert_refused(&["session.toml", "HSI filter keeps no point"]);

    // The same session with the default filter plans.
    let fine = session_with("hostile-frames-session-fine", &leaf_points(), "");
    run_bounded(&["plan", &text(&fine), "--json"], &[]).assert_success();
}

/// How many `/tf` samples the long-TF bag holds.
const SAMPLES: u64 = 1_000_000;

/// A `/tf` of a million samples of base_link -> camera_link in one message, in descending
/// stamp order, spanning the tiny bag's frames, opens and plans within the bounded run (its
/// sorted insertion was quadratic: minutes). The bag is ROS 1, uncompressed: the 90 MB
/// message is what it claims to be, no chunk inflates it.
#[test]
fn a_million_tf_samples_in_descending_order_open_in_bounded_time() {
    let ros1_bag = |test: &str, messages: &[MessageToWrite]| {
        let path = common::scratch(test).join("bag.bag");
        std::fs::write(&path, write_ros1(messages, "none").expect("writes")).expect("saved");
        path
    };
    let messages = tiny_bag::messages(
        false,
        Spoil {
            no_base_link: true,
            ..Spoil::default()
        },
    );
    let start = messages.first().map_or(0, |m| m.time_ns);
    // 100 ns apart over 100 ms: both frames (33 and 67 ms in) fall inside.
    let samples: Vec<StampedTransform> = (0..SAMPLES)
        .rev()
        .map(|i| StampedTransform {
            stamp_ns: start + 100 * i,
            parent: "base_link".to_owned(),
            child: "camera_link".to_owned(),
            parent_from_child: Isometry3::translation(0.1, 0.0, 0.2),
        })
        .collect();
    let mut with_tf = messages;
    with_tf.insert(
        1,
        MessageToWrite {
            topic: "/tf".to_owned(),
            schema: TF_MESSAGE,
            time_ns: start,
            data: encode_tf_message(&samples, false),
        },
    );
    drop(samples);
    let bag = ros1_bag("hostile-frames-long-tf", &with_tf);
    drop(with_tf);
    let bag_text = text(&bag);
    let plan = run_bounded(
        &[
            "plan", "--cloud", &bag_text, "--frame", "1", "--target", TARGET, "--json",
        ],
        &[],
    );
    plan.assert_success();
    let planned: Value = serde_json::from_str(&plan.stdout).expect("JSON");
    assert_eq!(planned["frame"], 1);
    // The same plan as the bag whose link is on /tf_static.
    let still = ros1_bag(
        "hostile-frames-still-tf",
        &tiny_bag::messages(false, Spoil::default()),
    );
    let still_plan = run_bounded(
        &[
            "plan",
            "--cloud",
            &text(&still),
            "--frame",
            "1",
            "--target",
            TARGET,
            "--json",
        ],
        &[],
    );
    still_plan.assert_success();
    let still_planned: Value = serde_json::from_str(&still_plan.stdout).expect("JSON");
    assert_eq!(planned["layers"], still_planned["layers"]);
    assert_eq!(planned["stages"], still_planned["stages"]);
    assert!(
        planned["layers"].to_string().contains("\"count\":"),
        "{}",
        plan.stdout
    );
}

/// `record` refuses what `plan` refuses: a cloud with no finite point, a bag frame with none,
/// a session whose filter keeps none, a depth stream with another camera's camera_info; and
/// says on its output line which camera_info `--camera-info` forced.
#[cfg(feature = "record")]
#[test]
fn record_refuses_frames_with_nothing_to_plan_on() {
    let folder = common::scratch("hostile-frames-record");
    let out = text(&folder.join("out.rrd"));
    let all_nan = folder.join("all_nan.ply");
    write_ply(&all_nan, &[["nan", "nan", "nan", "0", "0", "0"]; 10]);
    let target = "0.0,0.0,0.0,0.03,0.03,0.04";
    run_bounded(
        &[
            "record",
            "--cloud",
            &text(&all_nan),
            "--target",
            target,
            "-o",
            &out,
        ],
        &[],
    )
    .assert_refused(&[&text(&all_nan), "no finite point"]);
    let blind = write_bag("hostile-frames-record-blind", &blind_messages());
    run_bounded(&["record", "--cloud", &text(&blind), "-o", &out], &[]).assert_refused(&[
        &text(&blind),
        "frame 0",
        "no finite point",
    ]);
    let filtered_out = session_with(
        "hostile-frames-record-filtered",
        &leaf_points(),
        "[[hsi_filter.rule]]\nname = \"everything\"\naction = \"drop\"\n",
    );
    run_bounded(&["record", &text(&filtered_out), "-o", &out], &[])
        .assert_refused(&["session.toml", "HSI filter keeps no point"]);
    assert!(!folder.join("out.rrd").exists(), "nothing written");

    let no_own_info = write_bag(
        "hostile-frames-record-no-own-info",
        &with_depth_info(&|_| None),
    );
    run_bounded(&["record", "--cloud", &text(&no_own_info), "-o", &out], &[]).assert_refused(&[
        DEPTH_TOPIC,
        COLOUR_INFO,
        "--camera-info",
    ]);
    let forced = run_bounded(
        &[
            "record",
            "--cloud",
            &text(&no_own_info),
            "--camera-info",
            COLOUR_INFO,
            "-o",
            &out,
        ],
        &[],
    );
    forced.assert_success();
    assert!(
        forced.stdout.contains("forced") && forced.stdout.contains(COLOUR_INFO),
        "{}",
        forced.stdout
    );
}
