//! Robot recordings as realsense2_camera writes them, through the real binary: image bags
//! that `pushdrag synth --image-bag` writes (MCAP and sqlite3 folders, ROS 1 bags; raw and
//! compressed; still and moving cameras) give their truth over seeds and camera poses; a
//! session points at a bag folder; bad bags give one `error:` line naming the file and place.

mod common;

use common::tiny_bag::{self, Spoil};
use pushdrag::formats::bag::image_writer::{metadata_yaml, write_mcap, write_ros1, write_sqlite};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A small deterministic generator (xorshift64).
fn generator(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed.max(1);
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

/// Generated bags over seeds, poses, containers and encodings each give their truth.
#[test]
fn generated_image_bags_give_their_truth_over_seeds_and_poses() {
    let mut next = generator(0x5eed_0001);
    let scenarios = [
        "fig4a-single-push",
        "fig8a-drag",
        "fig8b-zigzag",
        "isolated-berry",
    ];
    let cases = [
        ("mcap", false, false),
        ("sqlite3", true, true),
        ("ros1", false, true),
        ("mcap", true, false),
    ];
    let mut checked = 0;
    for (index, (container, compressed, moving)) in cases.into_iter().enumerate() {
        let scenario = scenarios[next() as usize % scenarios.len()];
        let seed = (next() % 1000).to_string();
        // Up to 2 cm either way, in the RoI frame.
        let shift: Vec<String> = (0..3)
            .map(|_| format!("{:.4}", (next() % 4001) as f64 / 100_000.0 - 0.02))
            .collect();
        let shift = shift.join(",");
        let folder = common::scratch(&format!("robot-bag-{index}"));
        let folder_text = folder.to_string_lossy().into_owned();
        let mut args = vec![
            "synth",
            "--scenario",
            scenario,
            "--seed",
            &seed,
            "--out",
            &folder_text,
            "--image-bag",
            container,
            "--camera-shift",
            &shift,
        ];
        if compressed {
            args.push("--compressed");
        }
        if moving {
            args.extend(["--moving", "--frames", "3"]);
        }
        let output = common::pushdrag(&args);
        assert!(
            output.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let truth: Value = serde_json::from_str(
            &std::fs::read_to_string(folder.join("truth.json")).expect("truth written"),
        )
        .expect("truth is JSON");
        let bag = if container == "ros1" {
            folder.join("bag.bag")
        } else {
            folder.join("bag")
        };
        // ROS 1 bags carry no detections: the truth's box is given.
        checked += common::truth::check_bag_against_truth(&bag, &truth, container == "ros1");
    }
    assert!(checked >= 9, "frames checked: {checked}");
}

fn write_tiny(folder: &Path, container: &str, spoil: Spoil) -> PathBuf {
    std::fs::create_dir_all(folder).expect("scratch");
    let messages = tiny_bag::messages(container != "ros1", spoil);
    match container {
        "ros1" => {
            let path = folder.join("tiny.bag");
            std::fs::write(&path, write_ros1(&messages, "lz4").expect("writes")).expect("saved");
            path
        }
        storage => {
            let bag = folder.join("bag");
            let _ = std::fs::remove_dir_all(&bag);
            std::fs::create_dir_all(&bag).expect("bag folder");
            let name = if storage == "sqlite3" {
                "bag_0.db3"
            } else {
                "bag_0.mcap"
            };
            if storage == "sqlite3" {
                write_sqlite(&bag.join(name), &messages).expect("writes");
            } else {
                std::fs::write(bag.join(name), write_mcap(&messages).expect("writes"))
                    .expect("saved");
            }
            std::fs::write(
                bag.join("metadata.yaml"),
                metadata_yaml(name, storage, &messages),
            )
            .expect("saved");
            bag
        }
    }
}

fn error_of(args: &[&str]) -> String {
    let output = common::pushdrag(args);
    assert_eq!(output.status.code(), Some(2), "{args:?}");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(
        stderr.starts_with("error: ") && stderr.lines().count() == 1,
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"));
    stderr
}

#[test]
fn bad_bags_are_one_line_naming_the_file_and_the_place() {
    let folder = common::scratch("robot-bag-errors");
    let bag = write_tiny(
        &folder.join("encoding"),
        "ros1",
        Spoil {
            bad_encoding: true,
            ..Spoil::default()
        },
    );
    let bag_text = bag.to_string_lossy().into_owned();
    let stderr = error_of(&["info", &bag_text]);
    assert!(
        stderr.contains(&format!(
            "{bag_text}: /camera/camera/aligned_depth_to_color/image_raw: message 1: encoding 16UC3 \
             is not a depth encoding"
        )),
        "{stderr}"
    );
    let bag = write_tiny(
        &folder.join("no-base"),
        "mcap",
        Spoil {
            no_base_link: true,
            ..Spoil::default()
        },
    );
    let bag_text = bag.to_string_lossy().into_owned();
    let stderr = error_of(&["plan", "--cloud", &bag_text, "--json"]);
    assert!(
        stderr.contains(
            "no transform from camera_color_optical_frame to base_link: the TF tree has \
             camera_link -> camera_color_optical_frame only"
        ),
        "{stderr}"
    );
    assert!(stderr.contains(&bag_text), "{stderr}");
    // The same bag with the RoI fixed to a frame it has plans.
    let output = common::pushdrag(&[
        "plan",
        "--cloud",
        &bag_text,
        "--roi-frame",
        "camera_link",
        "--json",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let bag = write_tiny(
        &folder.join("bomb"),
        "sqlite3",
        Spoil {
            compressed: true,
            bomb: true,
            ..Spoil::default()
        },
    );
    let stderr = error_of(&["info", &bag.to_string_lossy()]);
    assert!(
        stderr.contains("message 1") && stderr.contains("60000x60000"),
        "{stderr}"
    );
}

#[test]
fn tiny_bags_of_every_container_read_alike() {
    let folder = common::scratch("robot-bag-alike");
    let mut finite = Vec::new();
    for (container, compressed) in [
        ("mcap", false),
        ("sqlite3", true),
        ("ros1", false),
        ("mcap", true),
    ] {
        let bag = write_tiny(
            &folder.join(format!("{container}-{compressed}")),
            container,
            Spoil {
                compressed,
                ..Spoil::default()
            },
        );
        let output = common::pushdrag(&["info", "--json", &bag.to_string_lossy()]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let info: Value = serde_json::from_slice(&output.stdout).expect("JSON");
        assert_eq!(
            info["frames"].as_array().map(Vec::len),
            Some(2),
            "{container}"
        );
        assert_eq!(
            info["tf"]["tree"],
            "base_link -> camera_link -> camera_color_optical_frame"
        );
        assert_eq!(info["frames"][1]["stamp_ns"], 1_765_000_000_066_666_666u64);
        finite.push(info["finite"].clone());
    }
    assert!(
        finite.windows(2).all(|pair| pair[0] == pair[1]),
        "{finite:?}"
    );
}

#[test]
fn a_session_points_at_a_bag_folder_and_names_its_roi_frame() {
    let folder = common::scratch("robot-bag-session");
    write_tiny(&folder, "mcap", Spoil::default());
    let session =
        "name = \"tiny\"\nroi_frame = \"base_link\"\n\n[cloud]\npath = \"bag\"\nframe = 1\n";
    std::fs::write(folder.join("session.toml"), session).expect("session");
    let folder_text = folder.to_string_lossy().into_owned();
    let output = common::pushdrag(&["plan", &folder_text, "--json"]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let plan: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    // The detection (0, 0, 0.32) in the optical frame: 0.32 m ahead of camera_link, which is
    // 0.1 m ahead of base_link and 0.2 m up; ahead is +y in the RoI frame.
    let center = &plan["targets"][0]["target"]["center"];
    let near = |value: &Value, want: f64| (value.as_f64().expect("a number") - want).abs() < 1e-9;
    assert!(
        near(&center[0], 0.0) && near(&center[1], 0.42) && near(&center[2], 0.2),
        "{center}"
    );
    std::fs::write(
        folder.join("session.toml"),
        session.replace("base_link", "wrist"),
    )
    .expect("session");
    let stderr = error_of(&["plan", &folder_text]);
    assert!(
        stderr.contains("no transform from camera_color_optical_frame to wrist"),
        "{stderr}"
    );
}

/// A ROS 2 bag folder split into several files (as `ros2 bag record --max-bag-size` leaves
/// it) reads as one bag, its files in the order metadata.yaml lists them.
#[test]
fn a_bag_split_into_several_files_reads_as_one() {
    let folder = common::scratch("robot-bag-split").join("bag");
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).expect("bag folder");
    let messages = tiny_bag::messages(true, Spoil::default());
    // The second frame's messages in a second file, the first frame's (and TF) in the first.
    let split = messages.len() - 5;
    std::fs::write(
        folder.join("bag_0.mcap"),
        write_mcap(&messages[..split]).expect("writes"),
    )
    .expect("saved");
    write_sqlite(&folder.join("bag_1.db3"), &messages[split..]).expect("writes");
    let metadata = metadata_yaml("bag_0.mcap", "mcap", &messages)
        .replace("  - bag_0.mcap\n", "  - bag_0.mcap\n  - bag_1.db3\n");
    std::fs::write(folder.join("metadata.yaml"), metadata).expect("saved");
    let output = common::pushdrag(&["info", "--json", &folder.to_string_lossy()]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let info: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let frames = info["frames"].as_array().expect("frames");
    assert_eq!(frames.len(), 2, "one frame from each file");
    assert_eq!(frames[0]["stamp_ns"], 1_765_000_000_033_333_333u64);
    assert_eq!(frames[1]["stamp_ns"], 1_765_000_000_066_666_666u64);
    assert_eq!(frames[1]["detections"], 1);
    let depth_topic = info["topics"]
        .as_array()
        .expect("topics")
        .iter()
        .find(|t| t["topic"] == "/camera/camera/aligned_depth_to_color/image_raw")
        .expect("the depth topic once");
    assert_eq!(depth_topic["messages"], 2);
}
