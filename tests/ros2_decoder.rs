//! The ROS 2 bags pushdrag writes, decoded by an independent reader: the `mcap` Python
//! library with `mcap-ros2-support` (the decoder Foxglove maintains), named by
//! `PUSHDRAG_PYTHON`. `.ci/run` installs both in a virtual environment; by hand:
//! `PUSHDRAG_PYTHON=V/bin/python cargo test --test ros2_decoder -- --ignored`.

mod common;

use common::pushdrag_stdout;
use pushdrag::formats::bag::{Detection, FrameToWrite, write_bag};
use pushdrag::model::Cloud;
use std::process::Command;

const CHECK: &str = r#"
import sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    assert reader.get_header().profile == "ros2"
    seen = []
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        if schema.name == "sensor_msgs/msg/PointCloud2":
            assert channel.topic == "/camera/points"
            assert decoded.header.frame_id == "camera_color_optical_frame"
            assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (1700000000, 123456789)
            assert (decoded.width, decoded.height, decoded.point_step) == (2, 2, 16)
            assert [(f.name, f.offset, f.datatype) for f in decoded.fields] == [
                ("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("rgb", 12, 6)]
            import struct
            x, y, z, rgb = struct.unpack_from("<fffI", bytes(decoded.data), 0)
            assert abs(x - 0.1) < 1e-6 and abs(z - 0.3) < 1e-6 and rgb == 0xFF0000
            assert not decoded.is_dense
            seen.append("cloud")
        elif schema.name == "vision_msgs/msg/Detection3DArray":
            d = decoded.detections[0]
            assert d.id == "berry-1"
            assert d.results[0].hypothesis.class_id == "ripe"
            assert abs(d.bbox.size.z - 0.04) < 1e-12 and abs(d.bbox.center.position.x - 0.1) < 1e-12
            seen.append("detections")
    assert seen == ["cloud", "detections"], seen
print("ok")
"#;

#[test]
#[ignore = "needs PUSHDRAG_PYTHON with the mcap and mcap-ros2-support packages; run with --ignored"]
fn an_independent_ros2_decoder_reads_our_bags() {
    let python = std::env::var_os("PUSHDRAG_PYTHON")
        .expect("set PUSHDRAG_PYTHON to a python with mcap and mcap-ros2-support");
    let cloud = Cloud {
        positions: vec![
            [0.1, 0.2, 0.3],
            [f32::NAN, 1.0, 2.0],
            [4.0, 5.0, 6.0],
            [7.0, 8.0, 9.0],
        ],
        colours: Some(vec![[255, 0, 0], [0, 255, 0], [0, 0, 255], [9, 9, 9]]),
        organized: Some((2, 2)),
        frame_id: "camera_color_optical_frame".to_owned(),
        timestamp_ns: Some(1_700_000_000_123_456_789),
    };
    let detections = [Detection {
        id: "berry-1".to_owned(),
        class_id: "ripe".to_owned(),
        score: 0.9,
        center: [0.1, 0.2, 0.3],
        size: [0.03, 0.03, 0.04],
        orientation: pushdrag::formats::bag::detection3d::IDENTITY_ORIENTATION,
        frame_id: "camera_depth_optical_frame".to_owned(),
    }];
    let frames = [FrameToWrite {
        cloud: &cloud,
        detections: &detections,
    }];
    let bytes = write_bag(&frames, "/camera/points", "/detections").expect("writes");
    let folder = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let bag = folder.join("ros2-decoder-check.mcap");
    std::fs::write(&bag, bytes).expect("write bag");
    let output = Command::new(python)
        .arg("-c")
        .arg(CHECK)
        .arg(&bag)
        .output()
        .expect("python runs");
    assert!(
        output.status.success(),
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), "ok");
}

/// An image bag's messages as rosbags reads them: per topic, the count, and per depth image
/// the stamp and the pixels with a return (raw 16UC1 only).
const ROSBAGS_CHECK: &str = r#"
import sys, json
from pathlib import Path
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
import numpy as np
out = {"topics": {}, "depth": []}
with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
    # vision_msgs is not in the typestore for sqlite3 bags; MCAP and ROS 1 carry definitions.
    connections = [c for c in reader.connections if "Detection" not in c.msgtype or sys.argv[1].endswith(".mcap")]
    for connection, _, raw in reader.messages(connections=connections):
        message = reader.deserialize(raw, connection.msgtype)
        out["topics"][connection.topic] = out["topics"].get(connection.topic, 0) + 1
        if "aligned_depth" in connection.topic and connection.msgtype.endswith("/Image"):
            depth = np.frombuffer(bytes(message.data), dtype="<u2")
            stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
            out["depth"].append([stamp, int((depth > 0).sum())])
print(json.dumps(out))
"#;

/// The image bags `synth --image-bag` writes (MCAP and sqlite3 folders, ROS 1 bags), read by
/// the independent `rosbags` library: every message decodes, and the raw depth images have
/// the stamps and returns pushdrag reads.
#[test]
#[ignore = "needs PUSHDRAG_PYTHON with rosbags and numpy; run with --ignored"]
fn rosbags_reads_our_image_bags() {
    let python = std::env::var_os("PUSHDRAG_PYTHON").expect("set PUSHDRAG_PYTHON");
    let folder = common::scratch("rosbags");
    for (container, compressed, bag) in [
        ("mcap", true, "bag/bag_0.mcap"),
        ("sqlite3", false, "bag"),
        ("ros1", false, "bag.bag"),
    ] {
        let out = folder.join(container);
        let mut args = vec![
            "synth".to_owned(),
            "--scenario".to_owned(),
            "fig8a-drag".to_owned(),
            "--image-bag".to_owned(),
            container.to_owned(),
            "--moving".to_owned(),
            "--out".to_owned(),
            out.to_string_lossy().into_owned(),
        ];
        if compressed {
            args.push("--compressed".to_owned());
        }
        let synth = Command::new(env!("CARGO_BIN_EXE_pushdrag"))
            .args(&args)
            .output()
            .expect("synth runs");
        assert!(
            synth.status.success(),
            "{}",
            String::from_utf8_lossy(&synth.stderr)
        );
        let path = out.join(bag);
        let read = Command::new(&python)
            .args(["-c", ROSBAGS_CHECK])
            .arg(&path)
            .output()
            .expect("python runs");
        assert!(
            read.status.success(),
            "{container}: {}",
            String::from_utf8_lossy(&read.stderr)
        );
        let theirs: serde_json::Value = serde_json::from_slice(&read.stdout).expect("JSON");
        let info = Command::new(env!("CARGO_BIN_EXE_pushdrag"))
            .args(["info", "--json"])
            .arg(&path)
            .output()
            .expect("info runs");
        assert!(
            info.status.success(),
            "{}",
            String::from_utf8_lossy(&info.stderr)
        );
        let ours: serde_json::Value = serde_json::from_slice(&info.stdout).expect("JSON");
        for topic in ours["topics"].as_array().expect("topics") {
            let name = topic["topic"].as_str().expect("a name");
            if name.contains("detections") && container == "sqlite3" {
                continue;
            }
            assert_eq!(
                theirs["topics"][name].as_u64().unwrap_or(0),
                topic["messages"],
                "{container} {name}"
            );
        }
        if !compressed {
            let depth = theirs["depth"].as_array().expect("depth");
            assert_eq!(depth.len(), 2, "{container}");
            for (frame, stamp_and_returns) in
                ours["frames"].as_array().expect("frames").iter().zip(depth)
            {
                assert_eq!(frame["stamp_ns"], stamp_and_returns[0], "{container}");
                assert_eq!(frame["finite"], stamp_and_returns[1], "{container}");
            }
        }
    }
}

/// Runs `script` with `PUSHDRAG_PYTHON` on `file`; the JSON it prints.
fn python_json(script: &str, file: &std::path::Path) -> serde_json::Value {
    let python = std::env::var_os("PUSHDRAG_PYTHON").expect("set PUSHDRAG_PYTHON");
    let output = Command::new(&python)
        .args(["-c", script, &file.to_string_lossy()])
        .output()
        .expect("python runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("JSON")
}

/// `params --format ros2`, read by the YAML parser `rosbags` brings (ruamel.yaml): one node,
/// `ros__parameters` holding every key of `params` with its value, counts as integers and
/// lengths as floats (what `rclcpp` types them as).
#[test]
#[ignore = "needs PUSHDRAG_PYTHON with rosbags (ruamel.yaml); run with --ignored"]
fn the_ros2_parameter_file_parses_with_every_key() {
    let yaml = pushdrag_stdout(&[
        "params", "--format", "ros2", "--set", "t_h=6", "--set", "a_h=0.03",
    ]);
    let folder = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("ros2-params");
    std::fs::create_dir_all(&folder).expect("folder");
    let file = folder.join("pushdrag.yaml");
    std::fs::write(&file, &yaml).expect("written");
    let script = r#"
import sys, json
from ruamel.yaml import YAML
document = YAML(typ="safe").load(open(sys.argv[1]))
assert list(document) == ["pushdrag"], list(document)
parameters = document["pushdrag"]["ros__parameters"]
print(json.dumps({key: [value, type(value).__name__] for key, value in parameters.items()}))
"#;
    let parsed = python_json(script, &file);
    let params = pushdrag::model::Params {
        t_h: 6,
        a_h: 0.03,
        ..Default::default()
    };
    let keys: Vec<&str> = pushdrag::model::PARAM_SPECS
        .iter()
        .map(|spec| spec.name())
        .collect();
    assert_eq!(
        parsed.as_object().expect("an object").len(),
        keys.len(),
        "{parsed}"
    );
    for spec in pushdrag::model::PARAM_SPECS {
        let entry = &parsed[spec.name()];
        match params.value(spec.key) {
            pushdrag::model::ParamValue::Count(count) => {
                assert_eq!(entry[0], serde_json::json!(count), "{}", spec.name());
                assert_eq!(entry[1], "int", "{}", spec.name());
            }
            pushdrag::model::ParamValue::Positive(length) => {
                assert_eq!(entry[0].as_f64(), Some(length), "{}", spec.name());
                assert_eq!(entry[1], "float", "{}", spec.name());
            }
        }
    }
}

/// `plan --cloud BAG --frame-out base_link --path-mcap OUT.mcap`: each target's path as a
/// `nav_msgs/Path` in base_link, decoded by `mcap-ros2-support`, its poses the JSON's
/// `frame_out` waypoints, stamped from the frame's stamp on.
#[test]
#[ignore = "needs PUSHDRAG_PYTHON with the mcap and mcap-ros2-support packages; run with --ignored"]
fn the_planned_path_decodes_as_a_nav_msgs_path() {
    let folder = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("ros2-path");
    std::fs::create_dir_all(&folder).expect("folder");
    let mcap = folder.join("path.mcap");
    let bag = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sessions/robot-fig4a-single-push/bag");
    let stdout = pushdrag_stdout(&[
        "plan",
        "--cloud",
        &bag.to_string_lossy(),
        "--frame",
        "1",
        "--frame-out",
        "base_link",
        "--path-mcap",
        &mcap.to_string_lossy(),
        "--json",
    ]);
    let plan: serde_json::Value = serde_json::from_slice(&stdout).expect("JSON");
    let script = r#"
import sys, json
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
paths = []
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    assert reader.get_header().profile == "ros2"
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        assert schema.name == "nav_msgs/msg/Path", schema.name
        paths.append({
            "topic": channel.topic,
            "frame": decoded.header.frame_id,
            "stamp": decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec,
            "poses": [[p.pose.position.x, p.pose.position.y, p.pose.position.z,
                       p.header.stamp.sec * 10**9 + p.header.stamp.nanosec, p.pose.orientation.w]
                      for p in decoded.poses],
        })
print(json.dumps(paths))
"#;
    let paths = python_json(script, &mcap);
    let targets = plan["targets"].as_array().expect("targets");
    assert_eq!(paths.as_array().expect("paths").len(), targets.len());
    let stamp = plan["stamp_ns"].as_u64().expect("a stamp");
    for (path, target) in paths.as_array().expect("paths").iter().zip(targets) {
        let id = target["id"].as_str().expect("an id");
        assert_eq!(path["topic"], format!("/pushdrag/target_{id}/path"));
        assert_eq!(path["frame"], "base_link");
        assert_eq!(path["stamp"].as_u64(), Some(stamp));
        let waypoints = target["frame_out"]["waypoints"]
            .as_array()
            .expect("waypoints");
        let poses = path["poses"].as_array().expect("poses");
        assert_eq!(poses.len(), waypoints.len());
        for (pose, waypoint) in poses.iter().zip(waypoints) {
            for axis in 0..3 {
                assert_eq!(pose[axis].as_f64(), waypoint["position"][axis].as_f64());
            }
            let t = waypoint["t"].as_f64().expect("t");
            assert_eq!(pose[3].as_u64(), Some(stamp + (t * 1e9).round() as u64));
            assert_eq!(pose[4].as_f64(), Some(1.0), "identity orientation");
        }
    }
}
