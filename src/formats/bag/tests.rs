//! Round trips and edge cases of the bag reader and writer.

use super::serialization::CdrWriter;
use super::*;
use crate::model::Cloud;

fn sample_cloud() -> Cloud {
    Cloud {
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
    }
}

#[test]
fn point_cloud2_round_trips() {
    let cloud = sample_cloud();
    let bytes = encode_point_cloud2(&cloud, 1_700_000_000_123_456_789);
    let decoded = decode_point_cloud2(&bytes, true).expect("decodes");
    assert_eq!((decoded.width, decoded.height), (2, 2));
    assert_eq!(decoded.fields, ["x", "y", "z", "rgb"]);
    let decoded = decoded.cloud;
    assert_eq!(decoded.colours, cloud.colours);
    assert_eq!(decoded.frame_id, cloud.frame_id);
    assert_eq!(decoded.timestamp_ns, cloud.timestamp_ns);
    assert_eq!(decoded.positions[0], cloud.positions[0]);
    assert!(decoded.positions[1][0].is_nan());
    for cut in 0..bytes.len() {
        assert!(
            decode_point_cloud2(&bytes[..cut], true).is_err(),
            "cut at {cut}"
        );
    }
}

#[test]
fn point_step_smaller_than_a_field_is_named() {
    let mut out = CdrWriter::new();
    out.header(0, "camera");
    out.u32(1);
    out.u32(1);
    out.u32(4);
    for (name, offset, datatype) in [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("rgb", 16, 7)] {
        out.string(name);
        out.u32(offset);
        out.u8(datatype);
        out.u32(1);
    }
    out.u8(0);
    out.u32(16);
    out.u32(16);
    out.u32(16);
    out.bytes.extend_from_slice(&[0; 16]);
    out.u8(1);
    let error = decode_point_cloud2(&out.bytes, true)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert_eq!(error, "point_step 16 smaller than field rgb end 20");
}

#[test]
fn big_endian_cdr_decodes() {
    // A one-point cloud in big-endian CDR, written by hand.
    let mut bytes = vec![0x00, 0x00, 0x00, 0x00];
    let push_u32 = |bytes: &mut Vec<u8>, value: u32| {
        while !(bytes.len() - 4).is_multiple_of(4) {
            bytes.push(0);
        }
        bytes.extend_from_slice(&value.to_be_bytes());
    };
    let push_string = |bytes: &mut Vec<u8>, text: &str| {
        push_u32(bytes, text.len() as u32 + 1);
        bytes.extend_from_slice(text.as_bytes());
        bytes.push(0);
    };
    push_u32(&mut bytes, 7); // sec
    push_u32(&mut bytes, 5); // nanosec
    push_string(&mut bytes, "f");
    push_u32(&mut bytes, 1);
    push_u32(&mut bytes, 1);
    push_u32(&mut bytes, 3);
    for (name, offset) in [("x", 0), ("y", 4), ("z", 8)] {
        push_string(&mut bytes, name);
        push_u32(&mut bytes, offset);
        bytes.push(7);
        push_u32(&mut bytes, 1);
    }
    bytes.push(1); // is_bigendian
    push_u32(&mut bytes, 12);
    push_u32(&mut bytes, 12);
    push_u32(&mut bytes, 12);
    for value in [1.5f32, -2.0, 3.25] {
        bytes.extend_from_slice(&value.to_be_bytes());
    }
    bytes.push(1);
    let decoded = decode_point_cloud2(&bytes, true).expect("big-endian CDR");
    assert_eq!(decoded.cloud.positions, [[1.5, -2.0, 3.25]]);
    assert_eq!(decoded.cloud.timestamp_ns, Some(7_000_000_005));
}

#[test]
fn bag_round_trips_with_detections() {
    let cloud = sample_cloud();
    let detections = vec![Detection {
        id: "berry-1".to_owned(),
        class_id: "ripe".to_owned(),
        score: 0.9,
        center: [0.1, 0.2, 0.3],
        size: [0.03, 0.03, 0.04],
        orientation: super::detection3d::IDENTITY_ORIENTATION,
        frame_id: cloud.frame_id.clone(),
    }];
    let frames = [
        FrameToWrite {
            cloud: &cloud,
            detections: &detections,
        },
        FrameToWrite {
            cloud: &Cloud {
                timestamp_ns: Some(1_700_000_001_000_000_000),
                ..cloud.clone()
            },
            detections: &[],
        },
    ];
    let bytes = write_bag(&frames, "/camera/points", "/detections").expect("writes");
    let bag = read_bag(&bytes, None).expect("reads");
    assert_eq!(bag.cloud_topic, "/camera/points");
    assert_eq!(bag.detection_topic.as_deref(), Some("/detections"));
    assert_eq!(bag.frames.len(), 2);
    assert_eq!(bag.frames[0].detections, detections);
    assert!(bag.frames[1].detections.is_empty());
    assert_eq!(bag.topics.len(), 2);
    assert_eq!(bag.topics[0].messages, 2);
    let error = read_bag(&bytes, Some("/nope")).expect_err("no such topic");
    assert!(error.to_string().contains("/camera/points"), "{error}");
    let error = read_bag(&bytes, Some("/detections")).expect_err("not a cloud");
    assert!(
        error.to_string().contains("not sensor_msgs/PointCloud2"),
        "{error}"
    );
}

#[test]
fn a_summary_counts_and_bounds_what_the_decoder_reads() {
    let mut cloud = sample_cloud();
    cloud.organized = None;
    cloud.positions.push([f32::NAN, 1.0, 2.0]);
    cloud.positions.push([-3.0, 9.0, 0.5]);
    if let Some(colours) = cloud.colours.as_mut() {
        colours.extend([[1, 2, 3], [4, 5, 6]]);
    }
    let message = encode_point_cloud2(&cloud, 42);
    let decoded = decode_point_cloud2(&message, true).expect("decodes");
    let summary = summarize_point_cloud2(&message, true).expect("summarizes");
    assert_eq!(summary.points, decoded.cloud.len());
    assert_eq!(summary.finite, decoded.cloud.finite_count());
    assert_eq!(
        summary.finite,
        cloud.len() - 2,
        "the NaN points are not finite"
    );
    assert_eq!(summary.bounds, decoded.cloud.bounds());
    assert_eq!(summary.bounds.map(|(low, _)| low[0]), Some(-3.0));
    assert_eq!(summary.fields, decoded.fields);
    assert_eq!(
        (summary.width, summary.height),
        (decoded.width, decoded.height)
    );
    assert_eq!(summary.colour, decoded.cloud.colours.is_some());
    assert_eq!(summary.stamp_ns, 42);
    // A message cut short is refused as the decoder refuses it.
    let cut = &message[..message.len() - 8];
    assert!(summarize_point_cloud2(cut, true).is_err());
    assert!(decode_point_cloud2(cut, true).is_err());
}
