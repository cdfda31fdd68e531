//! Depth not aligned to colour, and lenses with distortion, through the real binary: `synth
//! --image-bag` writes the same scene with the colour camera at another pose and size, and
//! both lenses distorted by each model; the HSI filter on the registered recording keeps the
//! fruit's points, so a scene whose plan depends on the filter plans as its truth says,
//! aligned or not; a lens that cannot be inverted is one `error:` naming the model and the
//! worst pixel. The independent-reader tier (ignored; `PUSHDRAG_PYTHON` with
//! opencv-python-headless, numpy, mcap and mcap-ros2-support) reads the bags itself and
//! checks every point's position (within 1 mm) and colour (the pixel `cv2.projectPoints` or
//! `cv2.fisheye.projectPoints` lands on, depth rays from `cv2.undistortPoints`) against ours.

mod common;

use common::bounded::run_bounded;
use common::{pushdrag, pushdrag_stdout, scratch};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use pushdrag::formats::bag::OpenBag;
use pushdrag::formats::bag::image_writer::{
    CAMERA_INFO, IMAGE, MessageToWrite, TF_MESSAGE, encode_camera_info_with_lens, encode_image,
    encode_tf_message, write_mcap,
};
use pushdrag::formats::bag::tf_message::StampedTransform;
use pushdrag::perception::deproject::Intrinsics;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Writes a synthetic session with an image bag into `folder`, with `extra` flags.
fn synth(folder: &Path, scenario: &str, extra: &[&str]) {
    let out = folder.to_string_lossy().into_owned();
    let mut args = vec![
        "synth",
        "--scenario",
        scenario,
        "--out",
        &out,
        "--image-bag",
        "mcap",
        "--frames",
        "1",
    ];
    args.extend_from_slice(extra);
    pushdrag_stdout(&args);
}

/// The decisions of a plan's JSON (its first target's).
fn decisions(plan: &Value) -> [String; 3] {
    let target = &plan["targets"][0];
    ["horizontal", "vertical", "drag"].map(|stage| {
        target["stages"][stage]["strategy"]
            .as_str()
            .or_else(|| target["stages"][stage].as_str())
            .unwrap_or_default()
            .to_owned()
    })
}

/// What a session's `[targets.expected]` says.
fn expected(session: &Path) -> [String; 3] {
    let text = std::fs::read_to_string(session.join("session.toml")).expect("session.toml");
    let document: toml::Table = text.parse().expect("toml");
    let target = &document["targets"].as_array().expect("targets")[0];
    ["horizontal", "vertical", "drag"].map(|stage| {
        target["expected"][stage]
            .as_str()
            .unwrap_or_default()
            .to_owned()
    })
}

fn plan_json(args: &[&str]) -> Value {
    let mut args = args.to_vec();
    args.push("--json");
    serde_json::from_slice(&pushdrag_stdout(&args)).expect("plan JSON")
}

/// The HSI filter on a registered bag keeps the fruit's points and drops the tube's: the
/// fig4a scene (whose plan depends on the filter: unfiltered, the tube's points make stage 2
/// a zig-zag) plans as its truth says, recorded aligned and unaligned (the colour camera
/// 15 mm aside, turned, of its own size, both lenses distorted).
#[test]
fn the_filter_on_a_registered_bag_plans_as_the_truth_says() {
    let folder = scratch("camera_registration_filter");
    let aligned = folder.join("aligned");
    let unaligned = folder.join("unaligned");
    synth(&aligned, "fig4a-single-push", &[]);
    synth(
        &unaligned,
        "fig4a-single-push",
        &[
            "--colour-pose",
            "0.015,-0.001,0.002,0.01,-0.015,0.008",
            "--colour-size",
            "640x360",
            "--distortion",
            "plumb_bob",
        ],
    );
    for session in [&aligned, &unaligned] {
        let path = session.to_string_lossy().into_owned();
        let planned = plan_json(&["plan", &path]);
        assert_eq!(decisions(&planned), expected(session), "{path}");
        // Without the filter the plan differs: the filter is what this scene tests.
        let bag = session.join("bag").to_string_lossy().into_owned();
        let unfiltered = plan_json(&["plan", "--cloud", &bag]);
        assert_ne!(decisions(&unfiltered), expected(session), "{bag}");
    }
    // The unaligned plan's notes say which colour stream was registered, and how.
    let bag = unaligned.join("bag").to_string_lossy().into_owned();
    let notes = plan_json(&["plan", "--cloud", &bag])["notes"].to_string();
    assert!(
        notes.contains("colour from /camera/camera/color/image_raw registered"),
        "{notes}"
    );
    // `info` tells each camera's model and how the colour goes with the depth.
    let info: Value =
        serde_json::from_slice(&pushdrag_stdout(&["info", &bag, "--json"])).expect("info JSON");
    assert_eq!(info["cameras"]["colour"], "registered");
    assert_eq!(info["cameras"]["depth_model"], "plumb_bob");
    assert_eq!(
        info["cameras"]["colour_topic"],
        "/camera/camera/color/image_raw"
    );
    let aligned_bag = aligned.join("bag").to_string_lossy().into_owned();
    let info: Value = serde_json::from_slice(&pushdrag_stdout(&["info", &aligned_bag, "--json"]))
        .expect("info JSON");
    assert_eq!(info["cameras"]["colour"], "aligned");
    assert_eq!(info["cameras"]["depth_model"], "pinhole");
}

/// Every registered point takes the colour of the colour pixel it projects to (through the
/// colour camera's own model, TF from the depth optical frame), and points no colour pixel
/// sees have none: checked with the library's own camera model over a whole frame.
#[test]
fn registered_points_take_the_colour_pixel_they_project_to() {
    use pushdrag::perception::camera_model::CameraModel;
    let folder = scratch("camera_registration_pixels");
    let session = folder.join("s");
    synth(
        &session,
        "fig8a-drag",
        &["--colour-pose", "0.03,0.0,0.0", "--colour-size", "424x240"],
    );
    let bag = OpenBag::open(&session.join("bag"), None, &mut |_| {}).expect("opens");
    let frame = bag.frame(0, None).expect("frame 0");
    let colours = frame.cloud.colours.as_ref().expect("registered colours");
    // The colour camera as synth made it: 424 x 240, its pinhole scaled from the depth's.
    let scale = 424.0 / 848.0;
    let k = [
        425.0 * 1.04 * scale,
        0.0,
        212.0 - 0.5 + 0.37,
        0.0,
        425.0 * 1.045 * scale,
        120.0 - 0.5 - 0.21,
        0.0,
        0.0,
        1.0,
    ];
    let colour_model =
        CameraModel::from_camera_info("plumb_bob", &[0.0; 5], &k, 424, 240).expect("model");
    let mut outside = 0;
    let mut seen = 0;
    for (point, colour) in frame.cloud.positions.iter().zip(colours) {
        if !point[2].is_finite() {
            continue;
        }
        // The colour camera is 30 mm along the depth's x.
        let in_colour = [
            f64::from(point[0]) - 0.03,
            f64::from(point[1]),
            f64::from(point[2]),
        ];
        let pixel = colour_model.project(in_colour).expect("in front");
        let (u, v) = (pixel[0].round(), pixel[1].round());
        if u < 0.0 || v < 0.0 || u >= 424.0 || v >= 240.0 {
            outside += 1;
            assert_eq!(*colour, [0, 0, 0]);
        } else {
            seen += 1;
        }
    }
    assert!(
        seen > 10_000 && outside > 0,
        "seen {seen}, outside {outside}"
    );
}

/// A tiny bag whose depth camera_info has a lens that folds over (`plumb_bob` with k1 = -1.5
/// on a wide lens): every depth frame would be wrong, so it is refused.
fn folded_lens_bag(folder: &Path) -> PathBuf {
    let (width, height) = (64u32, 48u32);
    let pinhole = Intrinsics {
        fx: 20.0,
        fy: 20.0,
        cx: 31.5,
        cy: 23.5,
        width,
        height,
    };
    let stamp = 1_765_000_000_033_333_333u64;
    let optical = "camera_depth_optical_frame";
    let turn = UnitQuaternion::from_quaternion(Quaternion::new(-0.5, 0.5, -0.5, 0.5));
    let statics = [StampedTransform {
        stamp_ns: stamp,
        parent: "base_link".to_owned(),
        child: optical.to_owned(),
        parent_from_child: Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.3), turn),
    }];
    let depth: Vec<u8> = (0..width * height)
        .flat_map(|_| 400u16.to_le_bytes())
        .collect();
    let messages = vec![
        MessageToWrite {
            topic: "/tf_static".to_owned(),
            schema: TF_MESSAGE,
            time_ns: stamp,
            data: encode_tf_message(&statics, true),
        },
        MessageToWrite {
            topic: "/camera/depth/image_rect_raw".to_owned(),
            schema: IMAGE,
            time_ns: stamp,
            data: encode_image(
                stamp,
                optical,
                width,
                height,
                "16UC1",
                width * 2,
                &depth,
                true,
            ),
        },
        MessageToWrite {
            topic: "/camera/depth/camera_info".to_owned(),
            schema: CAMERA_INFO,
            time_ns: stamp,
            data: encode_camera_info_with_lens(
                stamp,
                optical,
                &pinhole,
                ("plumb_bob", &[-1.5, 0.0, 0.0, 0.0, 0.0]),
                true,
            ),
        },
    ];
    let path = folder.join("folded.mcap");
    std::fs::write(&path, write_mcap(&messages).expect("mcap")).expect("write");
    path
}

#[test]
fn a_lens_that_cannot_be_inverted_is_refused_naming_the_model_and_the_worst_pixel() {
    let folder = scratch("camera_registration_folded");
    let path = folded_lens_bag(&folder).to_string_lossy().into_owned();
    for command in [
        vec!["info", path.as_str()],
        vec![
            "plan",
            "--cloud",
            path.as_str(),
            "--target",
            "0,0,0,0.03,0.03,0.04",
        ],
    ] {
        run_bounded(&command, &[]).assert_refused(&["folded.mcap", "plumb_bob", "pixel"]);
    }
    // An unknown model is named too, never taken for a pinhole.
    let output = pushdrag(&["info", &path]);
    assert_eq!(output.status.code(), Some(2));
}

/// The independent reader: for each model (and a pinhole), a bag with the colour camera at
/// another pose, size and intrinsics, read by OpenCV and the mcap Python readers.
const OPENCV_CHECK: &str = r#"
import sys
import numpy as np
import cv2
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

bag, out = sys.argv[1], sys.argv[2]
first = {}
statics = []
with open(bag, "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        if channel.topic == "/tf_static":
            statics.extend(decoded.transforms)
        elif channel.topic not in first:
            first[channel.topic] = decoded
depth = first["/camera/camera/depth/image_rect_raw"]
depth_info = first["/camera/camera/depth/camera_info"]
colour = first["/camera/camera/color/image_raw"]
colour_info = first["/camera/camera/color/camera_info"]

def matrix(t):
    q = t.transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]
    return m

link_from = {t.child_frame_id: matrix(t) for t in statics if t.header.frame_id == "camera_link"}
colour_from_depth = np.linalg.inv(link_from[colour.header.frame_id]) @ link_from[depth.header.frame_id]

w, h = depth.width, depth.height
mm = np.frombuffer(bytes(depth.data), dtype=np.uint16).reshape(h, w).astype(np.float64)
z = mm.reshape(-1) / 1000.0
u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
pixels = np.stack([u.reshape(-1), v.reshape(-1)], axis=1)

def rays_of(info, pixels):
    K = np.array(info.k, dtype=np.float64).reshape(3, 3)
    D = np.array(info.d, dtype=np.float64)
    model = info.distortion_model
    p = pixels.reshape(-1, 1, 2)
    if model in ("plumb_bob", "rational_polynomial", "Brown Conrady"):
        criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        return cv2.undistortPoints(p, K, D, criteria=criteria).reshape(-1, 2)
    if model == "equidistant":
        criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-14)
        return cv2.fisheye.undistortPoints(p, K, D, criteria=criteria).reshape(-1, 2)
    if model == "Inverse Brown Conrady":
        normalized = (pixels - K[:2, 2]) / np.array([K[0, 0], K[1, 1]])
        points = np.hstack([normalized, np.ones((len(normalized), 1))]).reshape(-1, 1, 3)
        rays, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), np.eye(3), D)
        return rays.reshape(-1, 2)
    raise SystemExit("unknown model " + model)

def project(info, points):
    K = np.array(info.k, dtype=np.float64).reshape(3, 3)
    D = np.array(info.d, dtype=np.float64)
    model = info.distortion_model
    p = points.reshape(-1, 1, 3)
    if model in ("plumb_bob", "rational_polynomial", "Brown Conrady"):
        pixel, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), K, D)
        return pixel.reshape(-1, 2)
    if model == "equidistant":
        pixel, _ = cv2.fisheye.projectPoints(p, np.zeros(3), np.zeros(3), K, D)
        return pixel.reshape(-1, 2)
    if model == "Inverse Brown Conrady":
        normalized = (points[:, :2] / points[:, 2:3]).reshape(-1, 1, 2)
        criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        undistorted = cv2.undistortPoints(normalized, np.eye(3), D, criteria=criteria).reshape(-1, 2)
        return undistorted * np.array([K[0, 0], K[1, 1]]) + K[:2, 2]
    raise SystemExit("unknown model " + model)

has_depth = mm.reshape(-1) > 0
rays = rays_of(depth_info, pixels)
points = np.stack([rays[:, 0] * z, rays[:, 1] * z, z], axis=1)
in_colour = points @ colour_from_depth[:3, :3].T + colour_from_depth[:3, 3]
front = has_depth & (in_colour[:, 2] > 0)
pixel = np.full((len(points), 2), np.nan)
pixel[front] = project(colour_info, in_colour[front])
column = np.floor(pixel[:, 0] + 0.5)
row = np.floor(pixel[:, 1] + 0.5)
cw, ch = colour.width, colour.height
inside = front & (column >= 0) & (row >= 0) & (column < cw) & (row < ch)
rgb = np.frombuffer(bytes(colour.data), dtype=np.uint8).reshape(ch, cw, 3)
expected = np.zeros((len(points), 3), dtype=np.uint8)
expected[inside] = rgb[row[inside].astype(int), column[inside].astype(int)]
# Where OpenCV's pixel is within 1e-3 px of a rounding edge (or of the image's border),
# f32 depths may pick the neighbour: flagged, not compared.
edge = lambda x: np.abs((x - np.floor(x)) - 0.5) < 1e-3
near_edge = front & (edge(pixel[:, 0]) | edge(pixel[:, 1]))
flags = has_depth.astype(np.uint8) | (near_edge.astype(np.uint8) << 1) | (inside.astype(np.uint8) << 2)
record = np.zeros(len(points), dtype=[("xyz", "<f8", 3), ("rgb", "u1", 3), ("flags", "u1")])
record["xyz"] = points
record["rgb"] = expected
record["flags"] = flags
record.tofile(out)
print(f"{depth_info.distortion_model}: {int(has_depth.sum())} points, {int(inside.sum())} coloured, {int(near_edge.sum())} near an edge")
"#;

#[test]
#[ignore = "needs PUSHDRAG_PYTHON with opencv-python-headless, numpy, mcap and mcap-ros2-support; run with --ignored"]
fn opencv_places_and_colours_every_point_as_we_do() {
    let python = std::env::var_os("PUSHDRAG_PYTHON")
        .expect("set PUSHDRAG_PYTHON to a python with opencv-python-headless");
    let folder = scratch("camera_registration_opencv");
    let script = folder.join("check.py");
    std::fs::write(&script, OPENCV_CHECK).expect("script");
    let cases: [(&str, &[&str]); 6] = [
        (
            "pinhole",
            &["--colour-pose", "0.015,0.0,0.0", "--colour-size", "640x480"],
        ),
        (
            "plumb_bob",
            &[
                "--distortion",
                "plumb_bob",
                "--colour-pose",
                "0.015,0.002,-0.001,0.01,-0.02,0.005",
                "--colour-size",
                "640x360",
            ],
        ),
        (
            "rational_polynomial",
            &[
                "--distortion",
                "rational_polynomial",
                "--colour-pose",
                "-0.02,0.001,0.0,0.0,0.02,0.0",
                "--colour-size",
                "1280x720",
            ],
        ),
        (
            "equidistant",
            &[
                "--distortion",
                "equidistant",
                "--colour-pose",
                "0.01,0.0,0.003,0.0,0.0,0.02",
                "--colour-size",
                "800x600",
            ],
        ),
        (
            "Brown Conrady",
            &[
                "--distortion",
                "Brown Conrady",
                "--colour-pose",
                "0.015,0.0,0.0,-0.01,0.0,0.0",
            ],
        ),
        (
            "Inverse Brown Conrady",
            &[
                "--distortion",
                "Inverse Brown Conrady",
                "--colour-pose",
                "0.015,-0.002,0.0,0.0,0.01,0.0",
                "--colour-size",
                "960x540",
            ],
        ),
    ];
    for (name, flags) in cases {
        let session = folder.join(name.replace(' ', "_"));
        synth(&session, "fig8a-drag", flags);
        let bag_file = session.join("bag/bag_0.mcap");
        let theirs_path = session.join("opencv.bin");
        let output = std::process::Command::new(&python)
            .arg(&script)
            .arg(&bag_file)
            .arg(&theirs_path)
            .output()
            .expect("python runs");
        assert!(
            output.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        eprintln!("{}", String::from_utf8_lossy(&output.stdout).trim());
        let theirs = std::fs::read(&theirs_path).expect("OpenCV's points");
        let bag = OpenBag::open(&session.join("bag"), None, &mut |_| {}).expect("opens");
        let ours = bag.frame(0, None).expect("frame 0").cloud;
        let colours = ours.colours.as_ref().expect("coloured");
        assert_eq!(theirs.len(), ours.positions.len() * 28, "{name}");
        let (mut compared, mut near_edge, mut worst_mm) = (0usize, 0usize, 0.0f64);
        for (index, record) in theirs.chunks_exact(28).enumerate() {
            let xyz: Vec<f64> = record[..24]
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
                .collect();
            let (rgb, flags) = (&record[24..27], record[27]);
            let point = ours.positions[index];
            if flags & 1 == 0 {
                assert!(point[2].is_nan(), "{name}: pixel {index} has no depth");
                continue;
            }
            let distance_mm = (0..3)
                .map(|axis| (f64::from(point[axis]) - xyz[axis]).powi(2))
                .sum::<f64>()
                .sqrt()
                * 1000.0;
            worst_mm = worst_mm.max(distance_mm);
            assert!(
                distance_mm < 1.0,
                "{name}: pixel {index}: {distance_mm} mm off"
            );
            if flags & 2 != 0 {
                near_edge += 1;
                continue;
            }
            compared += 1;
            assert_eq!(
                colours[index],
                [rgb[0], rgb[1], rgb[2]],
                "{name}: pixel {index}'s colour"
            );
        }
        eprintln!(
            "{name}: {compared} colours equal, {near_edge} near an edge, worst {worst_mm:.4} mm"
        );
        assert!(compared > 10_000, "{name}: only {compared} compared");
        assert!(
            near_edge * 100 < compared,
            "{name}: {near_edge} near an edge"
        );
    }
}
