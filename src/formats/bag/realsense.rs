//! A synthetic scene's recording ([`crate::perception::synth::recording`]) as a
//! `realsense2_camera` bag holds it: each message encoded (raw `rgb8` and `16UC1`, or JPEG and
//! compressedDepth PNG; CDR or ROS 1), in time order, for the writers of
//! [`super::image_writer`].

use super::detection3d::encode_detection3d_array;
use super::image_writer::{
    CAMERA_INFO, COMPRESSED_IMAGE, DETECTION3D_ARRAY, IMAGE, MessageToWrite, TF_MESSAGE,
    encode_camera_info, encode_compressed_image, encode_image, encode_png16, encode_tf_message,
};
use crate::perception::synth::Scene;
use crate::perception::synth::recording::{
    OPTICAL_FRAME, PublishedMessage, RecordingOptions, SceneMessage, record_scene,
};

/// The bag's messages in time order, and its truth.
pub struct Recording {
    pub messages: Vec<MessageToWrite>,
    pub truth: serde_json::Value,
}

fn jpeg(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90);
    let _ = encoder.encode(rgb, width, height, image::ExtendedColorType::Rgb8);
    out
}

/// Records `scene` as `options` say, every message encoded as the bag holds it.
pub fn encode_scene(scene: &Scene, options: &RecordingOptions) -> Recording {
    let mut messages = Vec::new();
    let truth = record_scene(scene, options, &mut |published| {
        messages.push(encode_message(published, options));
    });
    messages.sort_by_key(|m| m.time_ns);
    Recording { messages, truth }
}

/// One published message's bytes: CDR unless `options.ros1`, images compressed when
/// `options.compressed`.
fn encode_message(published: PublishedMessage, options: &RecordingOptions) -> MessageToWrite {
    let cdr = !options.ros1;
    let (schema, data) = match published.message {
        SceneMessage::Transforms(transforms) => (TF_MESSAGE, encode_tf_message(&transforms, cdr)),
        SceneMessage::Colour {
            stamp_ns,
            width,
            height,
            rgb,
        } if options.compressed => (
            COMPRESSED_IMAGE,
            encode_compressed_image(
                stamp_ns,
                OPTICAL_FRAME,
                "rgb8; jpeg compressed bgr8",
                &jpeg(width, height, &rgb),
                cdr,
            ),
        ),
        SceneMessage::Colour {
            stamp_ns,
            width,
            height,
            rgb,
        } => (
            IMAGE,
            encode_image(
                stamp_ns,
                OPTICAL_FRAME,
                width,
                height,
                "rgb8",
                width * 3,
                &rgb,
                cdr,
            ),
        ),
        SceneMessage::Depth {
            stamp_ns,
            width,
            height,
            depth_mm,
        } if options.compressed => {
            // compressedDepth: a 12-byte header (the depth quantization, unused for 16UC1)
            // before the PNG.
            let mut depth = vec![0u8; 12];
            depth.extend(encode_png16(width, height, &depth_mm));
            (
                COMPRESSED_IMAGE,
                encode_compressed_image(
                    stamp_ns,
                    OPTICAL_FRAME,
                    "16UC1; compressedDepth png",
                    &depth,
                    cdr,
                ),
            )
        }
        SceneMessage::Depth {
            stamp_ns,
            width,
            height,
            depth_mm,
        } => {
            let depth_bytes: Vec<u8> = depth_mm.iter().flat_map(|d| d.to_le_bytes()).collect();
            (
                IMAGE,
                encode_image(
                    stamp_ns,
                    OPTICAL_FRAME,
                    width,
                    height,
                    "16UC1",
                    width * 2,
                    &depth_bytes,
                    cdr,
                ),
            )
        }
        SceneMessage::CameraInfo {
            stamp_ns,
            intrinsics,
        } => (
            CAMERA_INFO,
            encode_camera_info(stamp_ns, OPTICAL_FRAME, &intrinsics, cdr),
        ),
        SceneMessage::Detections {
            stamp_ns,
            detections,
        } => (
            DETECTION3D_ARRAY,
            encode_detection3d_array(&detections, stamp_ns, OPTICAL_FRAME),
        ),
    };
    MessageToWrite {
        topic: published.topic,
        schema,
        time_ns: published.time_ns,
        data,
    }
}
