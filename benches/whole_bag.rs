//! Planning every frame of a bag, as the app's whole-bag plan does on its own thread: each
//! frame decoded, placed in the RoI frame, filtered, counted and planned, for a bag of
//! 848 x 480 PointCloud2 frames with rgb (uncompressed chunks, rosbag2's default) and for a
//! realsense-style bag of JPEG colour and compressedDepth PNG with the camera on /tf. Ten
//! frames an iteration; the goal is 150 frames in 5 s on one core (33 ms a frame).

use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::formats::bag::FrameToWrite;
use pushdrag::formats::bag::image_writer::{metadata_yaml, write_mcap};
use pushdrag::formats::bag::realsense::{RecordingOptions, record_scene};
use pushdrag::formats::bag::writer::BagWriter;
use pushdrag::input::open_input;
use pushdrag::model::Params;
use pushdrag::perception::hsi::HsiFilter;
use pushdrag::perception::synth::{Scenario, render, scene};
use std::path::{Path, PathBuf};

const FRAMES: u32 = 10;

fn folder() -> PathBuf {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-whole-bag");
    std::fs::create_dir_all(&folder).expect("a scratch folder");
    folder
}

/// A bag of `FRAMES` PointCloud2 renderings with the target's detection.
fn cloud_bag(folder: &Path) -> PathBuf {
    let scene = scene(Scenario::Fig4aSinglePush);
    let detections = pushdrag::formats::bag::realsense::scene_detections(&scene);
    let path = folder.join("clouds.mcap");
    let file = std::fs::File::create(&path).expect("creates the bag");
    let mut writer = BagWriter::new(
        std::io::BufWriter::new(file),
        "/camera/depth/color/points",
        Some("/detections"),
        false,
    )
    .expect("starts the bag");
    for index in 0..FRAMES {
        let mut cloud = render(&scene, 1 + u64::from(index)).cloud_in_camera;
        cloud.timestamp_ns = Some(1_760_000_000_000_000_000 + u64::from(index) * 33_333_333);
        writer
            .write(&FrameToWrite {
                cloud: &cloud,
                detections: &detections,
            })
            .expect("writes a frame");
    }
    use std::io::Write;
    writer.finish().expect("finishes").flush().expect("flushes");
    path
}

/// A realsense-style bag folder of `FRAMES` JPEG + compressedDepth frames, the camera moving.
fn image_bag(folder: &Path) -> PathBuf {
    let options = RecordingOptions {
        frames: FRAMES,
        seed: 1,
        compressed: true,
        moving: true,
        ros1: false,
        camera_shift: [0.0; 3],
        gripper: false,
    };
    let recording = record_scene(&scene(Scenario::Fig4aSinglePush), &options);
    let bag = folder.join("images");
    std::fs::create_dir_all(&bag).expect("the bag folder");
    std::fs::write(
        bag.join("bag_0.mcap"),
        write_mcap(&recording.messages).expect("writes"),
    )
    .expect("saved");
    std::fs::write(
        bag.join("metadata.yaml"),
        metadata_yaml("bag_0.mcap", "mcap", &recording.messages),
    )
    .expect("saved");
    bag
}

fn whole_bag(c: &mut Criterion) {
    let folder = folder();
    let bags = [
        ("point_cloud2", cloud_bag(&folder)),
        ("jpeg_compressed_depth", image_bag(&folder)),
    ];
    let params = Params::default();
    let filter = HsiFilter::default();
    let mut group = c.benchmark_group("plan_10_frames");
    group.sample_size(10);
    for (name, path) in &bags {
        let input = open_input(path).expect("opens");
        assert_eq!(input.frames.len(), FRAMES as usize);
        group.bench_function(*name, |b| {
            b.iter(|| {
                (0..FRAMES as usize)
                    .map(|frame| {
                        input
                            .analyse(frame, &filter, &params)
                            .map(|analysis| analysis.targets.len())
                            .unwrap_or(0)
                    })
                    .sum::<usize>()
            })
        });
    }
    group.finish();
    std::fs::remove_dir_all(&folder).ok();
}

criterion_group!(benches, whole_bag);
criterion_main!(benches);
