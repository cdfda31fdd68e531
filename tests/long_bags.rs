//! Long bags open by their index: opening reads record headers, message headers and the
//! small topics, never a frame's points; a frame is decoded when it is asked for, so a
//! damaged frame spoils only itself and memory does not grow with the bag's length.
mod common;
use common::counting::{CountingAllocator, peak_while};
use common::{pushdrag, scratch};
use pushdrag::formats::bag::OpenBag;
use pushdrag::formats::bag::writer::BagWriter;
use pushdrag::formats::bag::{Detection, FrameToWrite};
use pushdrag::model::Cloud;
use std::path::{Path, PathBuf};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;
/// A frame's PointCloud2 data: x, y, z, rgb as 16 bytes a point.
const FRAME_BYTES: isize = (WIDTH * HEIGHT * 16) as isize;
const FIRST_STAMP_NS: u64 = 1_765_000_000_000_000_000;

/// Frame `index`: a wall 0.5 m + 1 mm per frame ahead of the camera.
fn frame_cloud(index: u32) -> Cloud {
    let depth = 0.5 + 0.001 * index as f32;
    Cloud {
        positions: (0..WIDTH * HEIGHT)
            .map(|pixel| {
                let u = (pixel % WIDTH) as f32 - WIDTH as f32 / 2.0;
                let v = (pixel / WIDTH) as f32 - HEIGHT as f32 / 2.0;
                [u * 0.002, v * 0.002, depth]
            })
            .collect(),
        colours: Some(vec![[200, 30, 40]; (WIDTH * HEIGHT) as usize]),
        organized: Some((WIDTH, HEIGHT)),
        frame_id: "camera_depth_optical_frame".to_owned(),
        timestamp_ns: Some(FIRST_STAMP_NS + u64::from(index) * 33_333_333),
    }
}

/// Writes a bag of `frames` frames, its chunks zstd-compressed or not.
fn write_bag(path: &Path, frames: u32, compressed: bool) {
    let file = std::fs::File::create(path).expect("creates the bag");
    let detections = [Detection {
        id: "1".to_owned(),
        class_id: "ripe".to_owned(),
        score: 1.0,
        center: [0.0, 0.0, 0.5],
        size: [0.03, 0.03, 0.03],
        orientation: pushdrag::formats::bag::detection3d::IDENTITY_ORIENTATION,
        frame_id: "camera_depth_optical_frame".to_owned(),
    }];
    let mut writer = BagWriter::new(
        std::io::BufWriter::new(file),
        "/camera/depth/color/points",
        Some("/detections"),
        compressed,
    )
    .expect("starts the bag");
    for index in 0..frames {
        writer
            .write(&FrameToWrite {
                cloud: &frame_cloud(index),
                detections: &detections,
            })
            .expect("writes a frame");
    }
    use std::io::Write;
    writer.finish().expect("finishes").flush().expect("flushes");
}

fn bag_in(test: &str, frames: u32, compressed: bool) -> PathBuf {
    let path = scratch(test).join("long.mcap");
    write_bag(&path, frames, compressed);
    path
}

/// Where the `point_step, row_step, data length` fields of each frame's PointCloud2 are.
fn data_lengths_at(bytes: &[u8]) -> Vec<usize> {
    let point_step = 16u32;
    let mut pattern = point_step.to_le_bytes().to_vec();
    pattern.extend_from_slice(&(point_step * WIDTH).to_le_bytes());
    pattern.extend_from_slice(&(point_step * WIDTH * HEIGHT).to_le_bytes());
    bytes
        .windows(pattern.len())
        .enumerate()
        .filter(|(_, window)| *window == pattern.as_slice())
        .map(|(at, _)| at + 8)
        .collect()
}

#[test]
fn opening_a_bag_reads_no_frame_whole() {
    for compressed in [false, true] {
        let path = bag_in(&format!("long-bag-open-{compressed}"), 40, compressed);
        let file_length = std::fs::metadata(&path).expect("written").len() as isize;
        let (bag, open_peak) =
            peak_while(|| OpenBag::open(&path, None, &mut |_| {}).expect("opens"));
        assert_eq!(bag.frames().len(), 40);
        let stamps: Vec<u64> = bag.frames().iter().map(|f| f.stamp_ns).collect();
        assert_eq!(stamps[0], FIRST_STAMP_NS);
        assert_eq!(stamps[39], FIRST_STAMP_NS + 39 * 33_333_333);
        // A compressed chunk is decompressed whole (the mcap writer closes a chunk at 1 MiB
        // compressed, which holds all of these easily compressed frames); an uncompressed
        // one is walked by its record headers.
        if !compressed {
            assert!(
                open_peak < FRAME_BYTES,
                "opening took {open_peak} bytes at its peak (a frame is {FRAME_BYTES}, the file \
                 {file_length})"
            );
        }
        // Decoding every frame in turn holds a frame or two, not the bag.
        let (depths, decode_peak) = peak_while(|| {
            (0..40)
                .map(|number| {
                    let frame = bag.frame(number, None).expect("decodes");
                    assert_eq!(frame.detections.len(), 1);
                    frame.cloud.positions[0][2]
                })
                .collect::<Vec<f32>>()
        });
        assert!((depths[39] - 0.539).abs() < 1e-6, "{}", depths[39]);
        if !compressed {
            assert!(
                decode_peak < 8 * FRAME_BYTES,
                "decoding took {decode_peak} bytes at its peak (the file is {file_length})"
            );
        }
    }
}

#[test]
fn a_damaged_frame_fails_only_when_it_is_asked_for() {
    let path = bag_in("long-bag-damaged", 3, false);
    let mut bytes = std::fs::read(&path).expect("reads");
    let lengths = data_lengths_at(&bytes);
    assert_eq!(lengths.len(), 3, "one PointCloud2 a frame");
    // Frame 1's data claims far more bytes than its message holds.
    bytes[lengths[1]..lengths[1] + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(&path, &bytes).expect("writes");
    let bag = path.to_string_lossy().into_owned();
    let plan = |frame: &str| {
        // A box on the frame's wall (a typed box outside the cloud is refused).
        let index: u32 = frame.parse().expect("a frame number");
        let wall = f64::from(0.5 + 0.001 * index as f32);
        let target = format!("0,0,{wall},0.03,0.03,0.03");
        pushdrag(&[
            "plan", "--cloud", &bag, "--frame", frame, "--target", &target, "--json",
        ])
    };
    for frame in ["0", "2"] {
        let output = plan(frame);
        assert!(
            output.status.success(),
            "frame {frame}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let output = plan("1");
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.starts_with(&format!(
            "error: {bag}: topic /camera/depth/color/points: message 1: "
        )) && stderr.lines().count() == 1,
        "{stderr}"
    );
}

/// A D435-sized frame (640 x 480, 4.9 MB: many reads of `info`'s piece reader) whose every
/// seventh point has no return, and one point per frame far out.
fn large_frame(index: u32) -> Cloud {
    let (width, height) = (640u32, 480u32);
    let positions = (0..width * height)
        .map(|pixel| {
            if pixel % 7 == 3 {
                [f32::NAN; 3]
            } else if pixel == 1000 + index {
                [-2.5 - index as f32, 1.0, 9.0]
            } else {
                let u = (pixel % width) as f32 - width as f32 / 2.0;
                let v = (pixel / width) as f32 - height as f32 / 2.0;
                [u * 0.001, v * 0.001, 0.4 + 0.01 * index as f32]
            }
        })
        .collect();
    Cloud {
        positions,
        colours: Some(vec![[10, 200, 30]; (width * height) as usize]),
        organized: Some((width, height)),
        frame_id: "camera_depth_optical_frame".to_owned(),
        timestamp_ns: Some(FIRST_STAMP_NS + u64::from(index) * 33_333_333),
    }
}

#[test]
fn info_counts_frames_read_in_place_as_frames_decompressed_whole() {
    let folder = scratch("long-bag-info-in-place");
    let mut infos = Vec::new();
    for compressed in [false, true] {
        let path = folder.join(format!("large-{compressed}.mcap"));
        let file = std::fs::File::create(&path).expect("creates the bag");
        let mut writer = BagWriter::new(
            std::io::BufWriter::new(file),
            "/camera/depth/color/points",
            None,
            compressed,
        )
        .expect("starts the bag");
        for index in 0..3 {
            writer
                .write(&FrameToWrite {
                    cloud: &large_frame(index),
                    detections: &[],
                })
                .expect("writes a frame");
        }
        use std::io::Write;
        writer.finish().expect("finishes").flush().expect("flushes");
        let output = pushdrag(&["info", "--json", &path.to_string_lossy()]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let info: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
        infos.push(info);
    }
    let points = 640 * 480;
    let finite = (0..points).filter(|pixel| pixel % 7 != 3).count();
    for info in &infos {
        let frames = info["frames"].as_array().expect("frames");
        assert_eq!(frames.len(), 3);
        for frame in frames {
            assert_eq!(frame["points"], points);
            assert_eq!(frame["finite"].as_u64(), Some(finite as u64), "{frame}");
        }
        // The far point of the last frame is the low x; every frame's is the high z.
        assert_eq!(info["bounds"]["min"][0].as_f64(), Some(-4.5));
        assert_eq!(info["bounds"]["max"][2].as_f64(), Some(9.0));
        assert_eq!(info["finite"].as_u64(), Some(3 * finite as u64));
    }
    // Read in place (uncompressed chunks) or decompressed whole: the same frames and bounds.
    for key in [
        "frames", "bounds", "points", "finite", "fields", "width", "height",
    ] {
        assert_eq!(infos[0][key], infos[1][key], "{key}");
    }
}

#[test]
fn info_names_the_first_damaged_frame_whichever_worker_found_it() {
    let path = bag_in("long-bag-info-first-damage", 12, false);
    let mut bytes = std::fs::read(&path).expect("reads");
    let lengths = data_lengths_at(&bytes);
    assert_eq!(lengths.len(), 12, "one PointCloud2 a frame");
    // Frames 3 and 8 claim far more data than their messages hold: shared out between two
    // workers, one meets frame 3 and the other frame 8.
    for damaged in [3, 8] {
        bytes[lengths[damaged]..lengths[damaged] + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    }
    std::fs::write(&path, &bytes).expect("writes");
    let bag = path.to_string_lossy().into_owned();
    let output = pushdrag(&["info", "--json", &bag]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.starts_with(&format!(
            "error: {bag}: topic /camera/depth/color/points: message 3: "
        )) && stderr.lines().count() == 1,
        "{stderr}"
    );
}
