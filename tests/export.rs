//! `pushdrag export` through the real binary: a frame's cloud written as PCD and PLY reads back
//! (through our own readers) as exactly the cloud `plan` plans on, in the RoI frame or the
//! sensor's; the PCD planned as a cloud file gives the bag's truth; bad requests get one
//! `error:` line and leave every file as it was.
//!
//! The ignored tier reads the files with independent readers: PCL 1.13's `PCDReader` (a small
//! C++ program compiled here against `libpcl-dev`, cached under the target folder) and
//! `plyfile` (PyPI, in `PUSHDRAG_PYTHON`); with `PUSHDRAG_INTEROP_DATA` also the bags of
//! `../shared/data/realsense_ros`. By hand:
//! `PUSHDRAG_PYTHON=V/bin/python PUSHDRAG_INTEROP_DATA=../shared/data cargo test --test export -- --ignored`.

mod common;

use common::bounded::run_bounded;
use pushdrag::formats::pcd::read_pcd;
use pushdrag::formats::ply::read_ply;
use pushdrag::input::{OpenOptions, open_input_with, read_cloud};
use pushdrag::model::Cloud;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The generated inputs: a name and the `synth` arguments after `--out DIR`. A new kind of
/// recording (another container, distortion, unaligned depth) is one line here.
const GENERATED: &[(&str, &[&str])] = &[
    (
        "single-registered-plumb-bob",
        &[
            "--scenario",
            "fig4a-single-push",
            "--image-bag",
            "mcap",
            "--colour-pose",
            "0.015,-0.001,0.002,0.01,-0.015,0.008",
            "--colour-size",
            "640x360",
            "--distortion",
            "plumb_bob",
        ],
    ),
    (
        "drag-mcap",
        &["--scenario", "fig8a-drag", "--image-bag", "mcap"],
    ),
    (
        "single-sqlite-compressed-moving",
        &[
            "--scenario",
            "fig4a-single-push",
            "--image-bag",
            "sqlite3",
            "--compressed",
            "--moving",
        ],
    ),
    (
        "zigzag-ros1-shifted",
        &[
            "--scenario",
            "fig8b-zigzag",
            "--image-bag",
            "ros1",
            "--camera-shift",
            "0.01,-0.015,0.005",
        ],
    ),
];

/// A generated input: its bag and its truth.
struct Generated {
    bag: PathBuf,
    truth: Value,
}

/// Writes the generated input `name` under a scratch folder of `test`.
fn generate(test: &str, name: &str, synth_args: &[&str]) -> Generated {
    let folder = common::scratch(&format!("export-{test}-{name}"));
    let out = folder.join("session");
    let out_text = out.to_string_lossy().into_owned();
    let mut args = vec!["synth", "--out", &out_text];
    args.extend_from_slice(synth_args);
    common::pushdrag_stdout(&args);
    let bag = if out.join("bag.bag").is_file() {
        out.join("bag.bag")
    } else {
        out.join("bag")
    };
    let truth = serde_json::from_slice(&std::fs::read(out.join("truth.json")).expect("truth"))
        .expect("truth is JSON");
    Generated { bag, truth }
}

/// Runs `pushdrag export INPUT ARGS...`; its stdout once it succeeded.
fn export(input: &Path, args: &[&str]) -> String {
    let input_text = input.to_string_lossy().into_owned();
    let mut all = vec!["export", &input_text];
    all.extend_from_slice(args);
    let run = run_bounded(&all, &[]);
    run.assert_success();
    run.stdout
}

/// The cloud `plan` plans on: frame `frame` of `input` in the RoI frame.
fn planned_cloud(input: &Path, frame: usize) -> Cloud {
    let opened = open_input_with(input, &OpenOptions::default()).expect("the input opens");
    opened
        .frame(frame)
        .expect("the frame")
        .cloud_in_roi
        .as_ref()
        .clone()
}

fn same_bits(a: &[f32; 3], b: &[f32; 3]) -> bool {
    (0..3).all(|axis| a[axis].to_bits() == b[axis].to_bits())
}

fn finite(p: &[f32; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// `written` holds exactly `expected`'s points, grid and colours (a PCD).
fn assert_pcd_holds(written: &Path, expected: &Cloud) {
    let file = read_pcd(&std::fs::read(written).expect("written")).expect("our reader reads it");
    assert_eq!(file.encoding, "binary", "{}", written.display());
    assert_eq!(file.fields, ["x", "y", "z", "rgb"]);
    assert!(
        expected.organized.is_some(),
        "a depth image's cloud is organized"
    );
    assert_eq!(file.cloud.organized, expected.organized);
    assert_eq!(file.cloud.len(), expected.len());
    let mismatched = file
        .cloud
        .positions
        .iter()
        .zip(&expected.positions)
        .filter(|(a, b)| !same_bits(a, b))
        .count();
    assert_eq!(mismatched, 0, "{}: positions differ", written.display());
    assert_eq!(file.cloud.colours, expected.colours);
    assert!(
        file.cloud.finite_count() < file.cloud.len(),
        "NaN points kept"
    );
}

/// `written` holds exactly `expected`'s finite points, in order, with their colours (a PLY).
fn assert_ply_holds(written: &Path, expected: &Cloud) {
    let file = read_ply(&std::fs::read(written).expect("written")).expect("our reader reads it");
    assert_eq!(file.encoding, "binary_little_endian");
    assert_eq!(file.fields, ["x", "y", "z", "red", "green", "blue"]);
    let keep: Vec<usize> = (0..expected.len())
        .filter(|&i| finite(&expected.positions[i]))
        .collect();
    assert_eq!(file.cloud.len(), keep.len(), "{}", written.display());
    assert!(
        keep.iter()
            .zip(&file.cloud.positions)
            .all(|(&i, read)| same_bits(&expected.positions[i], read))
    );
    let colours = expected.colours.as_ref().expect("colour");
    let wanted: Vec<[u8; 3]> = keep.iter().map(|&i| colours[i]).collect();
    assert_eq!(file.cloud.colours, Some(wanted));
}

/// The truth's box as `--target CX,CY,CZ,SX,SY,SZ`.
fn truth_box(truth: &Value) -> String {
    let target = &truth["target_roi"];
    ["center", "size"]
        .iter()
        .flat_map(|key| target[key].as_array().expect("numbers").clone())
        .map(|v| v.as_f64().expect("a number").to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// The exported PCD of frame `frame`, planned as a plain cloud file with the truth's box,
/// counts what the truth counts and decides what it decides.
fn assert_pcd_plans_as_truth(pcd: &Path, truth: &Value, frame: usize) {
    let pcd_text = pcd.to_string_lossy().into_owned();
    let target = truth_box(truth);
    let plan: Value = serde_json::from_slice(&common::pushdrag_stdout(&[
        "plan", "--cloud", &pcd_text, "--target", &target, "--json",
    ]))
    .expect("plan prints JSON");
    common::truth::assert_counts_and_stages(&plan, &truth["frames"][frame], &pcd_text);
}

#[test]
fn every_generated_frame_exports_as_the_cloud_plan_uses() {
    for (name, synth_args) in GENERATED {
        let generated = generate("roundtrip", name, synth_args);
        let folder = generated.bag.parent().expect("a folder").to_owned();
        let frames = generated.truth["frames"].as_array().expect("frames").len();
        assert!(frames >= 2, "{name}");
        for frame in 0..frames {
            let frame_text = frame.to_string();
            let pcd = folder.join(format!("frame{frame}.pcd"));
            let ply = folder.join(format!("frame{frame}.ply"));
            let planned = planned_cloud(&generated.bag, frame);
            for out in [&pcd, &ply] {
                let printed = export(
                    &generated.bag,
                    &["--frame", &frame_text, "-o", &out.to_string_lossy()],
                );
                assert!(printed.contains("RoI frame"), "{printed}");
            }
            assert_pcd_holds(&pcd, &planned);
            assert_ply_holds(&ply, &planned);
            assert_eq!(
                planned.finite_count() as u64,
                generated.truth["frames"][frame]["finite_points"]
                    .as_u64()
                    .expect("a count"),
                "{name} frame {frame}"
            );
            assert_pcd_plans_as_truth(&pcd, &generated.truth, frame);
        }
    }
}

#[test]
fn the_camera_frame_keeps_the_optical_frame() {
    let (name, synth_args) = GENERATED[1];
    let generated = generate("camera", name, synth_args);
    let folder = generated.bag.parent().expect("a folder").to_owned();
    let pcd = folder.join("camera.pcd");
    let ply = folder.join("camera.ply");
    for out in [&pcd, &ply] {
        let printed = export(
            &generated.bag,
            &[
                "--frame",
                "1",
                "--camera-frame",
                "-o",
                &out.to_string_lossy(),
            ],
        );
        assert!(printed.contains("optical_frame"), "{printed}");
    }
    let in_sensor = read_cloud(&generated.bag, 1, None).expect("the frame in its sensor frame");
    assert_pcd_holds(&pcd, &in_sensor);
    assert_ply_holds(&ply, &in_sensor);
    // The camera moves: the RoI frame's cloud is the sensor's moved by that frame's pose.
    let opened = open_input_with(&generated.bag, &OpenOptions::default()).expect("opens");
    let frame = opened.frame(1).expect("frame 1");
    let roi_from_camera = frame.camera.expect("placed by TF").roi_from_camera;
    let mut worst: f64 = 0.0;
    for (camera, roi) in in_sensor
        .positions
        .iter()
        .zip(&frame.cloud_in_roi.positions)
    {
        if finite(camera) {
            let moved = roi_from_camera
                * nalgebra::Point3::new(camera[0] as f64, camera[1] as f64, camera[2] as f64);
            for axis in 0..3 {
                worst = worst.max((moved[axis] - roi[axis] as f64).abs());
            }
        }
    }
    assert!(worst < 1e-5, "{worst} m apart");
    // The VIEWPOINT of the RoI frame's PCD is that camera pose.
    let roi_pcd = folder.join("roi.pcd");
    export(
        &generated.bag,
        &["--frame", "1", "-o", &roi_pcd.to_string_lossy()],
    );
    let header =
        String::from_utf8_lossy(&std::fs::read(&roi_pcd).expect("written")[..400]).into_owned();
    let viewpoint: Vec<f64> = header
        .lines()
        .find_map(|line| line.strip_prefix("VIEWPOINT "))
        .expect("a VIEWPOINT line")
        .split(' ')
        .map(|v| v.parse().expect("a number"))
        .collect();
    let t = roi_from_camera.translation.vector;
    assert!((viewpoint[0] - t.x).abs() < 1e-12 && (viewpoint[1] - t.y).abs() < 1e-12);
}

#[test]
fn an_unorganized_cloud_exports_with_height_one() {
    let folder = common::scratch("export-unorganized");
    let input = folder.join("cloud.ply");
    let cloud = Cloud {
        positions: vec![[0.0, 0.1, 0.2], [0.3, 0.4, 0.5], [f32::NAN, 0.0, 0.0]],
        colours: Some(vec![[10, 20, 30], [40, 50, 60], [70, 80, 90]]),
        ..Cloud::default()
    };
    std::fs::write(&input, pushdrag::formats::ply::write_ply(&cloud)).expect("written");
    let pcd = folder.join("out.pcd");
    export(&input, &["-o", &pcd.to_string_lossy()]);
    let text = std::fs::read(&pcd).expect("written");
    let header = String::from_utf8_lossy(&text).into_owned();
    assert!(header.contains("WIDTH 3\nHEIGHT 1\n"), "{header}");
    let read = read_pcd(&text).expect("reads").cloud;
    assert_eq!(read.colours, cloud.colours);
    assert!(same_bits(&read.positions[1], &cloud.positions[1]));
    let ply = folder.join("out.PLY");
    export(&input, &["-o", &ply.to_string_lossy()]);
    assert_eq!(
        read_ply(&std::fs::read(&ply).expect("written"))
            .expect("reads")
            .cloud
            .len(),
        2
    );
}

#[test]
fn a_point_cloud2_bag_exports_its_own_grid() {
    let folder = common::scratch("export-pointcloud2");
    let session = folder.join("session");
    common::pushdrag_stdout(&[
        "synth",
        "--scenario",
        "fig8b-zigzag",
        "--frames",
        "2",
        "--out",
        &session.to_string_lossy(),
    ]);
    let bag = session.join("cloud.mcap");
    for camera_frame in [false, true] {
        let pcd = folder.join(format!("out-{camera_frame}.pcd"));
        let ply = folder.join(format!("out-{camera_frame}.ply"));
        for out in [&pcd, &ply] {
            let out_text = out.to_string_lossy().into_owned();
            let mut args = vec!["--frame", "1", "-o", &out_text];
            if camera_frame {
                args.push("--camera-frame");
            }
            export(&bag, &args);
        }
        let expected = if camera_frame {
            read_cloud(&bag, 1, None).expect("the frame in its sensor frame")
        } else {
            planned_cloud(&bag, 1)
        };
        let bytes = std::fs::read(&pcd).expect("written");
        let (width, height) = expected.dimensions();
        let header = String::from_utf8_lossy(&bytes[..300.min(bytes.len())]).into_owned();
        assert!(
            header.contains(&format!("WIDTH {width}\nHEIGHT {height}\n")),
            "{header}"
        );
        let read = read_pcd(&bytes).expect("reads").cloud;
        assert_eq!(read.len(), expected.len());
        assert!(
            read.positions
                .iter()
                .zip(&expected.positions)
                .all(|(a, b)| same_bits(a, b))
        );
        assert_eq!(read.colours, expected.colours);
        let read = read_ply(&std::fs::read(&ply).expect("written"))
            .expect("reads")
            .cloud;
        assert_eq!(read.len(), expected.finite_count());
    }
}

#[test]
fn a_session_exports_through_its_extrinsics_unfiltered() {
    let folder = common::scratch("export-session");
    let session = folder.join("session");
    let session_text = session.to_string_lossy().into_owned();
    common::pushdrag_stdout(&["synth", "--scenario", "fig8a-drag", "--out", &session_text]);
    let pcd = folder.join("out.pcd");
    export(&session, &["-o", &pcd.to_string_lossy()]);
    let planned = planned_cloud(&session, 0);
    let read = read_pcd(&std::fs::read(&pcd).expect("written"))
        .expect("reads")
        .cloud;
    assert_eq!(read.len(), planned.len());
    assert!(
        read.positions
            .iter()
            .zip(&planned.positions)
            .all(|(a, b)| same_bits(a, b))
    );
    // In the camera frame: the session's cloud file as it is, within float rounding.
    let camera = folder.join("camera.pcd");
    export(
        &session,
        &["--camera-frame", "-o", &camera.to_string_lossy()],
    );
    let read = read_pcd(&std::fs::read(&camera).expect("written"))
        .expect("reads")
        .cloud;
    let original = read_cloud(&session.join("cloud.pcd"), 0, None).expect("the session's cloud");
    let worst = read
        .positions
        .iter()
        .zip(&original.positions)
        .filter(|(a, _)| finite(a))
        .flat_map(|(a, b)| (0..3).map(move |axis| (a[axis] - b[axis]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "{worst} m from the session's own cloud");
}

#[test]
fn bad_requests_are_refused_and_leave_files_as_they_were() {
    let folder = common::scratch("export-refused");
    let generated = generate("refused", GENERATED[0].0, GENERATED[0].1);
    let bag = generated.bag.to_string_lossy().into_owned();
    let kept = folder.join("kept.pcd");
    std::fs::write(&kept, "someone's file").expect("written");
    let kept_text = kept.to_string_lossy().into_owned();
    let cloud = folder.join("cloud.ply");
    std::fs::write(
        &cloud,
        pushdrag::formats::ply::write_ply(&Cloud {
            positions: vec![[0.0, 0.0, 1.0]],
            ..Cloud::default()
        }),
    )
    .expect("written");
    let cloud_text = cloud.to_string_lossy().into_owned();
    let truncated = folder.join("truncated.pcd");
    let whole = std::fs::read(&cloud).expect("read");
    let mut cut = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n\
        WIDTH 1000000000\nHEIGHT 1000\nPOINTS 1000000000000\nDATA binary\n"
        .to_vec();
    cut.extend_from_slice(&whole[..8]);
    std::fs::write(&truncated, cut).expect("written");
    let truncated_text = truncated.to_string_lossy().into_owned();
    let folder_text = folder.to_string_lossy().into_owned();
    let missing = folder.join("missing.mcap").to_string_lossy().into_owned();
    let txt = folder.join("out.txt").to_string_lossy().into_owned();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec![&bag, "-o", &txt], vec!["out.txt", ".pcd or .ply"]),
        (
            vec![&bag, "--frame", "9", "-o", &kept_text],
            vec!["no frame 9"],
        ),
        (
            vec![&bag, "--roi-frame", "nowhere", "-o", &kept_text],
            vec!["nowhere"],
        ),
        (
            vec![&cloud_text, "-o", &cloud_text],
            vec!["cloud.ply", "the input itself"],
        ),
        (vec![&bag, "-o", &folder_text], vec!["is a folder"]),
        (
            vec![&truncated_text, "-o", &kept_text],
            vec!["truncated.pcd"],
        ),
        (vec![&missing, "-o", &kept_text], vec!["missing.mcap"]),
    ];
    for (args, words) in cases {
        let mut all = vec!["export"];
        all.extend(args);
        run_bounded(&all, &[]).assert_refused(&words);
        assert_eq!(
            std::fs::read_to_string(&kept).expect("kept"),
            "someone's file",
            "{all:?}"
        );
        assert_eq!(std::fs::read(&cloud).expect("kept"), whole);
    }
    let leftovers: Vec<String> = std::fs::read_dir(&folder)
        .expect("listed")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".tmp") || name == "out.txt")
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // Named with -o, an existing file is replaced (as `record -o` does).
    export(&generated.bag, &["-o", &kept_text]);
    assert!(read_pcd(&std::fs::read(&kept).expect("written")).is_ok());
}

/// The independent readers' tier (ignored: it needs libpcl-dev, g++ and plyfile).
#[path = "export/independent.rs"]
mod independent;
