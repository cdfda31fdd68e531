//! Unit tests of the Foxglove readers: JSON messages into ROS structures, bad input refused.

use super::*;

fn json_channel(schema: &str) -> Wire {
    Wire::of(&ChannelInfo {
        topic: "/t".to_owned(),
        schema: schema.to_owned(),
        encoding: "json".to_owned(),
        schema_record: None,
    })
    .expect("a json channel")
}

#[test]
fn a_json_frame_transform_is_a_tf_transform() {
    let wire = json_channel("foxglove.FrameTransform");
    let message = br#"{"timestamp":{"sec":2,"nsec":5},"parent_frame_id":"base_link",
        "child_frame_id":"cam","translation":{"x":1,"y":2,"z":3},
        "rotation":{"x":0,"y":0,"z":0,"w":2}}"#;
    let transforms = wire.transforms(message).expect("decodes");
    assert_eq!(transforms.len(), 1);
    let transform = &transforms[0];
    assert_eq!(transform.stamp_ns, 2_000_000_005);
    assert_eq!(
        (transform.parent.as_str(), transform.child.as_str()),
        ("base_link", "cam")
    );
    assert_eq!(transform.parent_from_child.translation.vector.z, 3.0);
    assert!((transform.parent_from_child.rotation.w - 1.0).abs() < 1e-12);
}

#[test]
fn a_json_raw_image_carries_its_base64_pixels() {
    let wire = json_channel("foxglove.RawImage");
    let message = br#"{"timestamp":{"sec":1,"nsec":0},"frame_id":"depth","width":2,"height":1,
        "encoding":"16UC1","step":4,"data":"6APQBw=="}"#;
    let image = wire.image(true, message).expect("decodes");
    let depth = image.depth().expect("depth");
    assert_eq!(depth.depth_m, vec![1.0, 2.0]);
    assert_eq!(image.frame_id(), "depth");
}

#[test]
fn wrong_json_types_and_deep_nesting_are_refused() {
    let wire = json_channel("foxglove.CameraCalibration");
    let wrong_width = br#"{"width":"wide","K":[1,0,0,0,1,0,0,0,1]}"#;
    let error = wire
        .camera_info(wrong_width)
        .expect_err("refused")
        .to_string();
    assert!(error.contains("field width"), "{error}");
    let deep = format!("{}{}", "{\"a\":".repeat(100_000), "}".repeat(100_000));
    let error = wire
        .camera_info(deep.as_bytes())
        .expect_err("refused")
        .to_string();
    assert!(error.contains("recursion limit"), "{error}");
    let short_k = br#"{"K":[1,2,3]}"#;
    assert!(wire.camera_info(short_k).is_err());
}

#[test]
fn a_protobuf_channel_without_a_descriptor_set_is_refused() {
    let error = Wire::of(&ChannelInfo {
        topic: "/t".to_owned(),
        schema: "foxglove.RawImage".to_owned(),
        encoding: "protobuf".to_owned(),
        schema_record: Some(std::sync::Arc::new(super::super::records::SchemaRecord {
            encoding: "protobuf".to_owned(),
            data: vec![0x0a, 0x50, 0x01],
        })),
    })
    .expect_err("refused")
    .to_string();
    assert!(error.contains("FileDescriptorSet is not valid"), "{error}");
}
