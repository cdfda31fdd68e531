//! A tiny realsense-style image bag (8 x 6 pixels, two frames) built with the library's
//! encoders, for tests that need a bag small enough to truncate at every byte.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use pushdrag::formats::bag::detection3d::Detection;
use pushdrag::formats::bag::image_writer::{
    CAMERA_INFO, COMPRESSED_IMAGE, DETECTION3D_ARRAY, IMAGE, MessageToWrite, TF_MESSAGE,
    encode_camera_info, encode_compressed_image, encode_image, encode_tf_message,
};
use pushdrag::formats::bag::tf_message::StampedTransform;
use pushdrag::perception::deproject::Intrinsics;

pub const WIDTH: u32 = 8;
pub const HEIGHT: u32 = 6;
pub const OPTICAL: &str = "camera_color_optical_frame";

/// What to leave out or spoil.
#[derive(Clone, Copy, Default)]
pub struct Spoil {
    /// No base_link -> camera_link link.
    pub no_base_link: bool,
    /// Frame 1's depth claims encoding 16UC3.
    pub bad_encoding: bool,
    /// Depth as compressedDepth PNG, colour as PNG.
    pub compressed: bool,
    /// Frame 1's depth PNG claims 60000 x 60000 pixels.
    pub bomb: bool,
}

fn png_16(depth_mm: &[u16]) -> Vec<u8> {
    pushdrag::formats::bag::image_writer::encode_png16(WIDTH, HEIGHT, depth_mm)
}

fn png_rgb(rgb: &[u8]) -> Vec<u8> {
    let image = image::RgbImage::from_raw(WIDTH, HEIGHT, rgb.to_vec()).expect("sized");
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut out, image::ImageFormat::Png)
        .expect("encodes");
    out.into_inner()
}

/// A PNG whose IHDR claims 60000 x 60000 (CRC fixed up, so that only the size is hostile).
pub fn png_bomb() -> Vec<u8> {
    let mut png = png_16(&[1; (WIDTH * HEIGHT) as usize]);
    png[16..20].copy_from_slice(&60000u32.to_be_bytes());
    png[20..24].copy_from_slice(&60000u32.to_be_bytes());
    let crc = png[12..29].iter().fold(!0u32, |crc, &byte| {
        (0..8).fold(crc ^ u32::from(byte), |crc, _| {
            if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            }
        })
    });
    png[29..33].copy_from_slice(&(!crc).to_be_bytes());
    png
}

/// The bag's messages (CDR when `cdr`, else ROS 1) in time order.
pub fn messages(cdr: bool, spoil: Spoil) -> Vec<MessageToWrite> {
    let start = 1_765_000_000_000_000_000u64;
    let pinhole = Intrinsics {
        fx: 6.0,
        fy: 6.0,
        cx: 3.5,
        cy: 2.5,
        width: WIDTH,
        height: HEIGHT,
    };
    let turn = UnitQuaternion::from_quaternion(Quaternion::new(-0.5, 0.5, -0.5, 0.5));
    let mut statics = vec![StampedTransform {
        stamp_ns: start,
        parent: "camera_link".to_owned(),
        child: OPTICAL.to_owned(),
        parent_from_child: Isometry3::from_parts(Translation3::identity(), turn),
    }];
    if !spoil.no_base_link {
        statics.push(StampedTransform {
            stamp_ns: start,
            parent: "base_link".to_owned(),
            child: "camera_link".to_owned(),
            parent_from_child: Isometry3::translation(0.1, 0.0, 0.2),
        });
    }
    let mut out = vec![MessageToWrite {
        topic: "/tf_static".to_owned(),
        schema: TF_MESSAGE,
        time_ns: start,
        data: encode_tf_message(&statics, cdr),
    }];
    for frame in 0..2u64 {
        let stamp = start + (frame + 1) * 33_333_333;
        let depth_mm: Vec<u16> = (0..WIDTH * HEIGHT)
            .map(|i| if i % 7 == 0 { 0 } else { 300 + i as u16 })
            .collect();
        let rgb: Vec<u8> = (0..WIDTH * HEIGHT * 3).map(|i| (i * 5) as u8).collect();
        let (depth_schema, depth, colour_schema, colour) = if spoil.compressed {
            let mut depth = vec![0u8; 12];
            if spoil.bomb && frame == 1 {
                depth.extend(png_bomb());
            } else {
                depth.extend(png_16(&depth_mm));
            }
            (
                COMPRESSED_IMAGE,
                encode_compressed_image(stamp, OPTICAL, "16UC1; compressedDepth png", &depth, cdr),
                COMPRESSED_IMAGE,
                encode_compressed_image(stamp, OPTICAL, "png", &png_rgb(&rgb), cdr),
            )
        } else {
            let encoding = if spoil.bad_encoding && frame == 1 {
                "16UC3"
            } else {
                "16UC1"
            };
            let bytes: Vec<u8> = depth_mm.iter().flat_map(|d| d.to_le_bytes()).collect();
            (
                IMAGE,
                encode_image(
                    stamp,
                    OPTICAL,
                    WIDTH,
                    HEIGHT,
                    encoding,
                    WIDTH * 2,
                    &bytes,
                    cdr,
                ),
                IMAGE,
                encode_image(stamp, OPTICAL, WIDTH, HEIGHT, "rgb8", WIDTH * 3, &rgb, cdr),
            )
        };
        let info = encode_camera_info(stamp, OPTICAL, &pinhole, cdr);
        let suffix = if spoil.compressed {
            ("/compressed", "/compressedDepth")
        } else {
            ("", "")
        };
        for (topic, schema, data) in [
            (
                format!("/camera/camera/color/image_raw{}", suffix.0),
                colour_schema,
                colour,
            ),
            (
                "/camera/camera/color/camera_info".to_owned(),
                CAMERA_INFO,
                info.clone(),
            ),
            (
                format!(
                    "/camera/camera/aligned_depth_to_color/image_raw{}",
                    suffix.1
                ),
                depth_schema,
                depth,
            ),
            (
                "/camera/camera/aligned_depth_to_color/camera_info".to_owned(),
                CAMERA_INFO,
                info,
            ),
        ] {
            out.push(MessageToWrite {
                topic,
                schema,
                time_ns: stamp,
                data,
            });
        }
        if cdr {
            let detection = Detection {
                id: "1".to_owned(),
                class_id: "ripe".to_owned(),
                score: 1.0,
                center: [0.0, 0.0, 0.32],
                orientation: [0.0, 0.0, 0.0, 1.0],
                size: [0.03, 0.03, 0.04],
                frame_id: OPTICAL.to_owned(),
            };
            out.push(MessageToWrite {
                topic: "/detections".to_owned(),
                schema: DETECTION3D_ARRAY,
                time_ns: stamp,
                data: pushdrag::formats::bag::encode_detection3d_array(
                    &[detection],
                    stamp,
                    OPTICAL,
                ),
            });
        }
    }
    out
}
