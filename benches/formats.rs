//! Reading a D435-sized cloud (407,040 points with rgb) from memory: binary PCD, binary PLY
//! and binary_compressed PCD, next to a plain copy of the same bytes; and one frame of a
//! robot's image bag (848 x 480 aligned depth and colour, raw, or JPEG and compressedDepth
//! PNG) decoded, deprojected and moved into the RoI frame, next to the plain decode of the
//! same images.

mod common;

use common::d435_sized_coloured_cloud;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pushdrag::formats::pcd::{PcdEncoding, read_pcd, write_pcd};
use pushdrag::formats::ply::{read_ply, write_ply};
use std::hint::black_box;

fn formats(c: &mut Criterion) {
    let cloud = d435_sized_coloured_cloud();
    let pcd_binary = write_pcd(&cloud, PcdEncoding::Binary);
    let pcd_compressed = write_pcd(&cloud, PcdEncoding::BinaryCompressed);
    let ply_binary = write_ply(&cloud);
    let decompressed_bytes = (cloud.len() * 16) as u64;

    let mut group = c.benchmark_group("read_407040_points");
    group.throughput(Throughput::Bytes(pcd_binary.len() as u64));
    group.bench_function("memcpy_pcd_binary_bytes", |b| {
        b.iter(|| black_box(&pcd_binary).to_vec())
    });
    group.bench_function("pcd_binary", |b| {
        b.iter(|| read_pcd(black_box(&pcd_binary)).map(|f| f.cloud.len()))
    });
    group.throughput(Throughput::Bytes(ply_binary.len() as u64));
    group.bench_function("memcpy_ply_binary_bytes", |b| {
        b.iter(|| black_box(&ply_binary).to_vec())
    });
    group.bench_function("ply_binary", |b| {
        b.iter(|| read_ply(black_box(&ply_binary)).map(|f| f.cloud.len()))
    });
    // Throughput of binary_compressed is counted in decompressed bytes.
    group.throughput(Throughput::Bytes(decompressed_bytes));
    group.bench_function("pcd_binary_compressed", |b| {
        b.iter(|| read_pcd(black_box(&pcd_compressed)).map(|f| f.cloud.len()))
    });
    group.finish();
}

/// The depth and colour messages of one frame of a realsense-style bag of a synthetic scene.
fn image_frame(compressed: bool) -> (Vec<u8>, Vec<u8>) {
    use pushdrag::formats::bag::realsense::{RecordingOptions, record_scene};
    use pushdrag::perception::synth::{Scenario, scene};
    let options = RecordingOptions {
        frames: 1,
        seed: 1,
        compressed,
        moving: false,
        ros1: false,
        camera_shift: [0.0; 3],
        gripper: false,
    };
    let recording = record_scene(&scene(Scenario::Fig8aDrag), &options);
    let find = |part: &str| {
        recording
            .messages
            .iter()
            .find(|m| m.topic.contains(part) && m.topic.contains("image_raw"))
            .map(|m| m.data.clone())
            .expect("the message is recorded")
    };
    (find("aligned_depth"), find("color"))
}

fn image_frames(c: &mut Criterion) {
    use pushdrag::formats::bag::image::{ImageMessage, decode_compressed_image, decode_image};
    use pushdrag::perception::deproject::deproject_into;
    use pushdrag::perception::extrinsics::roi_from_camera_pose;
    use pushdrag::perception::synth::intrinsics;
    let pinhole = intrinsics();
    let roi_from_camera = roi_from_camera_pose([0.0, -0.25, -0.1], -1.19, 0.0, 0.0);
    let mut group = c.benchmark_group("image_frame_848x480");
    for compressed in [false, true] {
        let (depth_bytes, colour_bytes) = image_frame(compressed);
        fn decode(bytes: &[u8], compressed: bool) -> ImageMessage<'_> {
            if compressed {
                ImageMessage::Compressed(decode_compressed_image(bytes, true).expect("decodes"))
            } else {
                ImageMessage::Raw(decode_image(bytes, true).expect("decodes"))
            }
        }
        let name = if compressed {
            "jpeg_compressed_depth_png"
        } else {
            "raw_16uc1_rgb8"
        };
        group.bench_function(format!("{name}_plain_decode"), |b| {
            b.iter(|| {
                let depth = decode(black_box(&depth_bytes), compressed)
                    .depth()
                    .expect("depth");
                let colour = decode(black_box(&colour_bytes), compressed)
                    .colour()
                    .expect("colour");
                (depth.depth_m.len(), colour.rgb.len())
            })
        });
        group.bench_function(format!("{name}_decode_deproject_to_roi"), |b| {
            b.iter(|| {
                let depth = decode(black_box(&depth_bytes), compressed)
                    .depth()
                    .expect("depth");
                let colour = decode(black_box(&colour_bytes), compressed)
                    .colour()
                    .expect("colour");
                deproject_into(&depth, &pinhole, Some(colour), &roi_from_camera)
                    .expect("deprojects")
                    .len()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, formats, image_frames);
criterion_main!(benches);
