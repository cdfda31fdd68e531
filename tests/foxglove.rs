//! MCAP files in Foxglove's own schemas (`foxglove.RawImage`, `CompressedImage`,
//! `CameraCalibration`, `FrameTransform(s)`, `PointCloud`), in protobuf and JSON, through the
//! real binary: a small scene written here (the descriptor set built from Foxglove's field
//! names and numbers) is read as its ROS twin would be, and hostile files (a truncated
//! FileDescriptorSet, a field longer than its message, deep nesting, wrong JSON types) are
//! refused with one `error:` line. The ignored tier has Python write the same scene as a
//! `synth` ROS 2 image bag with the `foxglove-sdk` (protobuf) and the `mcap` writer (JSON),
//! and the plans must be equal: `PUSHDRAG_PYTHON=V/bin/python cargo test --test foxglove --
//! --ignored`.

mod common;

use common::bounded::run_bounded;
use common::{pushdrag_stdout, scratch};
use prost_reflect::prost::Message as _;
use prost_reflect::prost_types::{
    DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet,
    field_descriptor_proto::{Label, Type},
};
use prost_reflect::{DescriptorPool, DynamicMessage, Value};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::Command;

fn field(
    name: &str,
    number: i32,
    kind: Type,
    type_name: Option<&str>,
    repeated: bool,
) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_owned()),
        number: Some(number),
        label: Some(if repeated {
            Label::Repeated
        } else {
            Label::Optional
        } as i32),
        r#type: Some(kind as i32),
        type_name: type_name.map(str::to_owned),
        json_name: None,
        ..FieldDescriptorProto::default()
    }
}

fn file(
    name: &str,
    package: &str,
    dependency: &[&str],
    messages: Vec<DescriptorProto>,
) -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some(name.to_owned()),
        package: Some(package.to_owned()),
        dependency: dependency.iter().map(|d| (*d).to_owned()).collect(),
        message_type: messages,
        syntax: Some("proto3".to_owned()),
        ..FileDescriptorProto::default()
    }
}

fn message(name: &str, fields: Vec<FieldDescriptorProto>) -> DescriptorProto {
    DescriptorProto {
        name: Some(name.to_owned()),
        field: fields,
        ..DescriptorProto::default()
    }
}

/// `foxglove.RawImage` and `foxglove.CameraCalibration` with `google.protobuf.Timestamp`, as
/// Foxglove's `.proto` files number them.
fn descriptor_set(schema: &str) -> Vec<u8> {
    let timestamp = file(
        "google/protobuf/timestamp.proto",
        "google.protobuf",
        &[],
        vec![message(
            "Timestamp",
            vec![
                field("seconds", 1, Type::Int64, None, false),
                field("nanos", 2, Type::Int32, None, false),
            ],
        )],
    );
    let stamp = || {
        field(
            "timestamp",
            1,
            Type::Message,
            Some(".google.protobuf.Timestamp"),
            false,
        )
    };
    let schema_file = match schema {
        "foxglove.RawImage" => file(
            "foxglove/RawImage.proto",
            "foxglove",
            &["google/protobuf/timestamp.proto"],
            vec![message(
                "RawImage",
                vec![
                    stamp(),
                    field("frame_id", 7, Type::String, None, false),
                    field("width", 2, Type::Fixed32, None, false),
                    field("height", 3, Type::Fixed32, None, false),
                    field("encoding", 4, Type::String, None, false),
                    field("step", 5, Type::Fixed32, None, false),
                    field("data", 6, Type::Bytes, None, false),
                ],
            )],
        ),
        _ => file(
            "foxglove/CameraCalibration.proto",
            "foxglove",
            &["google/protobuf/timestamp.proto"],
            vec![message(
                "CameraCalibration",
                vec![
                    stamp(),
                    field("frame_id", 9, Type::String, None, false),
                    field("width", 2, Type::Fixed32, None, false),
                    field("height", 3, Type::Fixed32, None, false),
                    field("distortion_model", 4, Type::String, None, false),
                    field("D", 5, Type::Double, None, true),
                    field("K", 6, Type::Double, None, true),
                    field("R", 7, Type::Double, None, true),
                    field("P", 8, Type::Double, None, true),
                ],
            )],
        ),
    };
    FileDescriptorSet {
        file: vec![timestamp, schema_file],
    }
    .encode_to_vec()
}

const WIDTH: u32 = 4;
const HEIGHT: u32 = 3;
const STAMP_S: i64 = 1_765_000_000;

/// A protobuf message of `schema` with `fields` set.
fn protobuf_message(schema: &str, fields: &[(&str, Value)]) -> Vec<u8> {
    let pool = DescriptorPool::decode(descriptor_set(schema).as_slice()).expect("descriptors");
    let descriptor = pool.get_message_by_name(schema).expect("message");
    let mut message = DynamicMessage::new(descriptor.clone());
    let timestamp_descriptor = pool
        .get_message_by_name("google.protobuf.Timestamp")
        .expect("timestamp");
    let mut timestamp = DynamicMessage::new(timestamp_descriptor);
    timestamp.set_field_by_name("seconds", Value::I64(STAMP_S));
    timestamp.set_field_by_name("nanos", Value::I32(5));
    message.set_field_by_name("timestamp", Value::Message(timestamp));
    for (name, value) in fields {
        message.set_field_by_name(name, value.clone());
    }
    message.encode_to_vec()
}

/// A 4 x 3 depth image (every pixel at 0.5 m, one with no return) in millimetres.
fn depth_pixels() -> Vec<u8> {
    (0..WIDTH * HEIGHT)
        .flat_map(|pixel| if pixel == 5 { 0u16 } else { 500u16 }.to_le_bytes())
        .collect()
}

fn depth_image_fields() -> Vec<(&'static str, Value)> {
    vec![
        (
            "frame_id",
            Value::String("camera_depth_optical_frame".to_owned()),
        ),
        ("width", Value::U32(WIDTH)),
        ("height", Value::U32(HEIGHT)),
        ("encoding", Value::String("16UC1".to_owned())),
        ("step", Value::U32(WIDTH * 2)),
        ("data", Value::Bytes(depth_pixels().into())),
    ]
}

fn calibration_fields() -> Vec<(&'static str, Value)> {
    let doubles = |values: &[f64]| Value::List(values.iter().map(|v| Value::F64(*v)).collect());
    vec![
        (
            "frame_id",
            Value::String("camera_depth_optical_frame".to_owned()),
        ),
        ("width", Value::U32(WIDTH)),
        ("height", Value::U32(HEIGHT)),
        ("distortion_model", Value::String("plumb_bob".to_owned())),
        ("D", doubles(&[0.0; 5])),
        ("K", doubles(&[2.0, 0.0, 1.5, 0.0, 2.0, 1.0, 0.0, 0.0, 1.0])),
    ]
}

/// One channel of a crafted MCAP: topic, schema name, schema encoding and data, message
/// encoding, and its messages.
struct Crafted {
    topic: &'static str,
    schema: &'static str,
    schema_encoding: &'static str,
    schema_data: Vec<u8>,
    message_encoding: &'static str,
    messages: Vec<Vec<u8>>,
}

fn write_mcap(path: &Path, channels: &[Crafted]) {
    let mut writer = mcap::Writer::new(Cursor::new(Vec::new())).expect("writer");
    for (number, channel) in channels.iter().enumerate() {
        let schema_id = writer
            .add_schema(
                channel.schema,
                channel.schema_encoding,
                &channel.schema_data,
            )
            .expect("schema");
        let channel_id = writer
            .add_channel(
                schema_id,
                channel.topic,
                channel.message_encoding,
                &BTreeMap::new(),
            )
            .expect("channel");
        for (sequence, data) in channel.messages.iter().enumerate() {
            let log_time = STAMP_S as u64 * 1_000_000_000 + sequence as u64 * 1000 + number as u64;
            writer
                .write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id,
                        sequence: sequence as u32,
                        log_time,
                        publish_time: log_time,
                    },
                    data,
                )
                .expect("message");
        }
    }
    writer.finish().expect("finish");
    let bytes = writer.into_inner().into_inner();
    std::fs::write(path, bytes).expect("write mcap");
}

fn protobuf_channel(topic: &'static str, schema: &'static str, messages: Vec<Vec<u8>>) -> Crafted {
    Crafted {
        topic,
        schema,
        schema_encoding: "protobuf",
        schema_data: descriptor_set(schema),
        message_encoding: "protobuf",
        messages,
    }
}

fn json_channel(topic: &'static str, schema: &'static str, messages: Vec<String>) -> Crafted {
    Crafted {
        topic,
        schema,
        schema_encoding: "jsonschema",
        schema_data: format!(r#"{{"title":"{schema}","type":"object"}}"#).into_bytes(),
        message_encoding: "json",
        messages: messages.into_iter().map(String::into_bytes).collect(),
    }
}

const DEPTH_TOPIC: &str = "/camera/depth/image_rect_raw";
const INFO_TOPIC: &str = "/camera/depth/camera_info";

/// The small scene in protobuf: the depth image and its calibration.
fn protobuf_scene(depth: Vec<u8>, calibration_descriptors: Option<Vec<u8>>) -> Vec<Crafted> {
    let mut calibration = protobuf_channel(
        INFO_TOPIC,
        "foxglove.CameraCalibration",
        vec![protobuf_message(
            "foxglove.CameraCalibration",
            &calibration_fields(),
        )],
    );
    if let Some(descriptors) = calibration_descriptors {
        calibration.schema_data = descriptors;
    }
    vec![
        protobuf_channel(DEPTH_TOPIC, "foxglove.RawImage", vec![depth]),
        calibration,
    ]
}

fn json_depth(width: &str, data: &str) -> String {
    format!(
        r#"{{"timestamp":{{"sec":{STAMP_S},"nsec":5}},"frame_id":"camera_depth_optical_frame",
        "width":{width},"height":{HEIGHT},"encoding":"16UC1","step":{},"data":"{data}"}}"#,
        WIDTH * 2
    )
}

fn json_calibration() -> String {
    format!(
        r#"{{"timestamp":{{"sec":{STAMP_S},"nsec":5}},"frame_id":"camera_depth_optical_frame",
        "width":{WIDTH},"height":{HEIGHT},"distortion_model":"plumb_bob","D":[0,0,0,0,0],
        "K":[2,0,1.5,0,2,1,0,0,1],"R":[1,0,0,0,1,0,0,0,1],"P":[2,0,1.5,0,0,2,1,0,0,0,1,0]}}"#
    )
}

fn base64_of(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn json_scene(depth: String) -> Vec<Crafted> {
    vec![
        json_channel(DEPTH_TOPIC, "foxglove.RawImage", vec![depth]),
        json_channel(
            INFO_TOPIC,
            "foxglove.CameraCalibration",
            vec![json_calibration()],
        ),
    ]
}

fn crafted(test: &str, channels: &[Crafted]) -> PathBuf {
    let path = scratch(test).join("foxglove.mcap");
    write_mcap(&path, channels);
    path
}

/// The depth image deprojected as `info` reports it: 12 points, 11 with a return, all at
/// z = 0.5 m, x from (0 - 1.5) * 0.5 / 2 to (3 - 1.5) * 0.5 / 2.
fn assert_info_of_scene(path: &Path, encoding: &str) {
    let path_text = path.to_string_lossy();
    let info = String::from_utf8(pushdrag_stdout(&["info", &path_text])).expect("utf-8");
    assert!(info.contains(&format!("mcap ({encoding})")), "{info}");
    assert!(info.contains("foxglove.RawImage"), "{info}");
    assert!(info.contains("foxglove.CameraCalibration"), "{info}");
    assert!(info.contains("12 points (11 finite), 4 x 3"), "{info}");
    assert!(
        info.contains("x -0.375..0.375  y -0.250..0.250  z 0.500..0.500"),
        "{info}"
    );
    assert!(
        info.contains("frame_id camera_depth_optical_frame"),
        "{info}"
    );
    assert!(
        info.contains(&format!("stamp {STAMP_S}000000005 ns")),
        "{info}"
    );
}

#[test]
fn a_protobuf_depth_image_and_calibration_deproject_as_ros_messages_do() {
    let depth = protobuf_message("foxglove.RawImage", &depth_image_fields());
    let path = crafted("fox-protobuf-scene", &protobuf_scene(depth, None));
    assert_info_of_scene(&path, "protobuf");
}

#[test]
fn a_json_depth_image_and_calibration_deproject_as_ros_messages_do() {
    let depth = json_depth(&WIDTH.to_string(), &base64_of(&depth_pixels()));
    let path = crafted("fox-json-scene", &json_scene(depth));
    assert_info_of_scene(&path, "json");
}

fn refused(path: &Path, words: &[&str]) {
    let path_text = path.to_string_lossy();
    for command in [
        &["info", &path_text][..],
        &["plan", "--cloud", &path_text, "--json"],
    ] {
        let mut words = words.to_vec();
        words.push(&path_text);
        run_bounded(command, &[]).assert_refused(&words);
    }
}

#[test]
fn a_truncated_file_descriptor_set_is_refused() {
    let depth = protobuf_message("foxglove.RawImage", &depth_image_fields());
    let whole = descriptor_set("foxglove.CameraCalibration");
    let cut = whole[..whole.len() / 2].to_vec();
    let path = crafted("fox-cut-descriptors", &protobuf_scene(depth, Some(cut)));
    refused(&path, &[INFO_TOPIC, "FileDescriptorSet is not valid"]);
}

#[test]
fn a_descriptor_set_without_the_schema_is_refused() {
    let depth = protobuf_message("foxglove.RawImage", &depth_image_fields());
    let other = descriptor_set("foxglove.RawImage");
    let path = crafted("fox-wrong-descriptors", &protobuf_scene(depth, Some(other)));
    refused(&path, &[INFO_TOPIC, "does not define it"]);
}

/// A file of a syntax prost-reflect does not know: refused (prost-reflect 0.16.5 itself panics
/// on it, found by the proptest below).
#[test]
fn a_descriptor_set_of_an_unknown_syntax_is_refused() {
    let depth = protobuf_message("foxglove.RawImage", &depth_image_fields());
    let mut set =
        FileDescriptorSet::decode(descriptor_set("foxglove.CameraCalibration").as_slice())
            .expect("descriptors");
    set.file[1].syntax = Some("proto4".to_owned());
    let path = crafted(
        "fox-syntax-descriptors",
        &protobuf_scene(depth, Some(set.encode_to_vec())),
    );
    refused(&path, &[INFO_TOPIC, "syntax `proto4`"]);
}

/// A field that claims a gibibyte where a few bytes are: refused, nothing allocated for it
/// (the run is under a 1 GiB address-space limit).
#[test]
fn a_field_longer_than_its_message_is_refused() {
    let mut depth = protobuf_message("foxglove.RawImage", &depth_image_fields()[..5]);
    // Field 6 (data), length-delimited, 1 GiB declared, 12 bytes present.
    depth.push(6 << 3 | 2);
    let mut length = 1u64 << 30;
    while length >= 0x80 {
        depth.push((length as u8 & 0x7f) | 0x80);
        length >>= 7;
    }
    depth.push(length as u8);
    depth.extend([0u8; 12]);
    let path = crafted("fox-long-field", &protobuf_scene(depth, None));
    refused(
        &path,
        &[DEPTH_TOPIC, "not a valid foxglove.RawImage message"],
    );
}

/// 100,000 nested groups of an unknown field: prost's recursion limit, not the stack.
#[test]
fn deeply_nested_protobuf_groups_are_refused() {
    let mut depth = protobuf_message("foxglove.RawImage", &depth_image_fields());
    let start_group_15 = 15 << 3 | 3;
    depth.extend(std::iter::repeat_n(start_group_15, 100_000));
    let path = crafted("fox-deep-protobuf", &protobuf_scene(depth, None));
    refused(&path, &[DEPTH_TOPIC, "recursion limit"]);
}

#[test]
fn deeply_nested_json_is_refused() {
    let deep = format!(
        r#"{{"timestamp":{{"sec":1,"nsec":0}},"frame_id":{}{}}}"#,
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    let path = crafted("fox-deep-json", &json_scene(deep));
    refused(&path, &[DEPTH_TOPIC, "recursion limit"]);
}

#[test]
fn wrong_types_in_json_are_refused() {
    let wide = json_depth("\"wide\"", &base64_of(&depth_pixels()));
    let path = crafted("fox-json-type", &json_scene(wide));
    refused(&path, &[DEPTH_TOPIC, "field width", "a string"]);
    let not_base64 = json_depth(&WIDTH.to_string(), "%%%");
    let path = crafted("fox-json-base64", &json_scene(not_base64));
    refused(&path, &[DEPTH_TOPIC, "not base64"]);
    let short = json_depth(&WIDTH.to_string(), &base64_of(&depth_pixels()[..6]));
    let path = crafted("fox-json-short", &json_scene(short));
    refused(&path, &[DEPTH_TOPIC, "data bytes"]);
}

/// A protobuf schema named as Foxglove's but in an encoding pushdrag does not read.
#[test]
fn a_foxglove_schema_in_another_encoding_is_refused() {
    let depth = protobuf_message("foxglove.RawImage", &depth_image_fields());
    let mut channels = protobuf_scene(depth, None);
    channels[0].schema_encoding = "flatbuffer";
    let path = crafted("fox-flatbuffer", &channels);
    refused(&path, &[DEPTH_TOPIC, "flatbuffer"]);
}

// The ignored tier: Python's Foxglove writers against a `synth` ROS 2 image bag.

const CONVERT: &str = include_str!("foxglove_convert.py");

fn python() -> std::ffi::OsString {
    std::env::var_os("PUSHDRAG_PYTHON")
        .expect("set PUSHDRAG_PYTHON to a python with foxglove-sdk, mcap and mcap-ros2-support")
}

fn plan_json(bag: &Path) -> String {
    String::from_utf8(pushdrag_stdout(&[
        "plan",
        "--cloud",
        &bag.to_string_lossy(),
        "--json",
    ]))
    .expect("utf-8")
}

/// `synth`'s image bag (with `extra` arguments) re-written as Foxglove messages by Python, in
/// protobuf and JSON: each plans exactly as the ROS 2 bag does.
fn foxglove_twins_plan_as_the_ros_bag(test: &str, extra: &[&str]) {
    let folder = scratch(test);
    let session = folder.join("session");
    let session_text = session.to_string_lossy().into_owned();
    let mut args = vec![
        "synth",
        "--scenario",
        "fig4a-single-push",
        "--image-bag",
        "mcap",
        "--out",
        &session_text,
    ];
    args.extend(extra);
    pushdrag_stdout(&args);
    let ros_bag = session.join("bag/bag_0.mcap");
    let expected = plan_json(&session.join("bag"));
    assert!(expected.contains("\"targets\""), "{expected}");
    for (mode, encoding) in [("protobuf", "protobuf"), ("json", "json")] {
        let twin = folder.join(format!("foxglove-{mode}.mcap"));
        let output = Command::new(python())
            .arg("-c")
            .arg(CONVERT)
            .arg(&ros_bag)
            .arg(&twin)
            .arg(mode)
            .output()
            .expect("python runs");
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let info =
            String::from_utf8(pushdrag_stdout(&["info", &twin.to_string_lossy()])).expect("utf-8");
        assert!(info.contains(&format!("mcap ({encoding})")), "{info}");
        assert!(
            info.contains("foxglove.RawImage") || info.contains("foxglove.CompressedImage"),
            "{info}"
        );
        assert!(info.contains("foxglove.FrameTransforms"), "{info}");
        assert_eq!(plan_json(&twin), expected, "{mode}");
    }
}

#[test]
#[ignore = "needs PUSHDRAG_PYTHON with foxglove-sdk, mcap and mcap-ros2-support; run with --ignored"]
fn foxglove_recordings_plan_as_the_same_scenes_ros2_bag() {
    foxglove_twins_plan_as_the_ros_bag("fox-python-raw", &[]);
}

#[test]
#[ignore = "needs PUSHDRAG_PYTHON with foxglove-sdk, mcap and mcap-ros2-support; run with --ignored"]
fn compressed_images_on_a_moving_camera_plan_as_the_ros2_bag() {
    foxglove_twins_plan_as_the_ros_bag("fox-python-compressed", &["--compressed", "--moving"]);
}

/// A JSON `PointCloud` (x y z FLOAT32, one type by its name) placed by its `pose`, and TF
/// from single `FrameTransform`s.
#[test]
fn a_json_point_cloud_is_placed_by_its_pose() {
    let points: Vec<u8> = [[0.0f32, 0.0, 0.5], [0.1, 0.2, 0.3]]
        .iter()
        .flatten()
        .flat_map(|value| value.to_le_bytes())
        .collect();
    let cloud = format!(
        r#"{{"timestamp":{{"sec":{STAMP_S},"nsec":7}},"frame_id":"lidar",
        "pose":{{"position":{{"x":1,"y":0,"z":0}},"orientation":{{"x":0,"y":0,"z":0,"w":1}}}},
        "point_stride":12,"fields":[{{"name":"x","offset":0,"type":7}},
        {{"name":"y","offset":4,"type":"FLOAT32"}},{{"name":"z","offset":8,"type":7}}],
        "data":"{}"}}"#,
        base64_of(&points)
    );
    let transform = format!(
        r#"{{"timestamp":{{"sec":{STAMP_S},"nsec":0}},"parent_frame_id":"base_link",
        "child_frame_id":"lidar","translation":{{"x":0,"y":0,"z":1}},
        "rotation":{{"x":0,"y":0,"z":0,"w":1}}}}"#
    );
    let path = crafted(
        "fox-json-cloud",
        &[
            json_channel("/lidar/points", "foxglove.PointCloud", vec![cloud]),
            json_channel("/tf_static", "foxglove.FrameTransform", vec![transform]),
        ],
    );
    let path_text = path.to_string_lossy();
    let info = String::from_utf8(pushdrag_stdout(&["info", &path_text])).expect("utf-8");
    assert!(info.contains("2 points (2 finite)"), "{info}");
    assert!(
        info.contains("x 1.000..1.100  y 0.000..0.200  z 0.300..0.500"),
        "{info}"
    );
    assert!(info.contains("foxglove.PointCloud"), "{info}");
    assert!(info.contains("base_link -> lidar"), "{info}");
    let bad_type = r#"{"point_stride":12,"fields":[{"name":"x","offset":0,"type":"FLOAT128"}]}"#;
    let path = crafted(
        "fox-json-cloud-type",
        &[json_channel(
            "/lidar/points",
            "foxglove.PointCloud",
            vec![bad_type.to_owned()],
        )],
    );
    refused(&path, &["/lidar/points", "FLOAT128"]);
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;
    use pushdrag::formats::bag::foxglove::Wire;
    use pushdrag::formats::bag::{ChannelInfo, SchemaRecord};
    use std::sync::Arc;

    fn wire(descriptors: Vec<u8>) -> Result<Wire, String> {
        Wire::of(&ChannelInfo {
            topic: "/depth".to_owned(),
            schema: "foxglove.RawImage".to_owned(),
            encoding: "protobuf".to_owned(),
            schema_record: Some(Arc::new(SchemaRecord {
                encoding: "protobuf".to_owned(),
                data: descriptors,
            })),
        })
        .map_err(|error| error.message)
    }

    fn spoiled(mut bytes: Vec<u8>, cuts: &[(usize, u8)], keep: usize) -> Vec<u8> {
        for (at, value) in cuts {
            if !bytes.is_empty() {
                let at = at % bytes.len();
                bytes[at] = *value;
            }
        }
        bytes.truncate(keep.min(bytes.len()));
        bytes
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// A spoiled descriptor set or message is decoded or refused, never a panic.
        #[test]
        fn spoiled_descriptors_and_messages_never_panic(
            descriptor_spoils in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..4),
            descriptor_keep in any::<usize>(),
            message_spoils in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
            message_keep in any::<usize>(),
        ) {
            let descriptors = spoiled(descriptor_set("foxglove.RawImage"), &descriptor_spoils, descriptor_keep);
            let message = spoiled(
                protobuf_message("foxglove.RawImage", &depth_image_fields()),
                &message_spoils,
                message_keep,
            );
            if let Ok(wire) = wire(descriptors) {
                if let Ok(image) = wire.image(true, &message) {
                    let _ = image.depth_pixels();
                }
                let _ = wire.header(&message);
            }
        }
    }
}
