//! `pushdrag live --json-lines` against an independent DDS peer: Eclipse Cyclone DDS's Python
//! binding (tests/live/peer.py) replays a bag of `../shared/data/realsense_ros/` with ROS 2's
//! names and QoS at its recorded rate, and each line live prints must be the document
//! `plan --cloud BAG --frame N --json` prints. Every run is inside a private network namespace
//! holding only the loopback (tests/live/netns.sh; root), so no packet leaves the machine.
//! Ignored tier: needs `PUSHDRAG_LIVE_PYTHON` (a python with cyclonedds and rosbags) and
//! `PUSHDRAG_INTEROP_DATA` (../shared/data), run by .ci/run.

#![cfg(feature = "live")]

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> String {
    std::env::var("PUSHDRAG_LIVE_PYTHON")
        .expect("set PUSHDRAG_LIVE_PYTHON to a python with cyclonedds and rosbags")
}

fn bag(name: &str) -> PathBuf {
    let data = std::env::var_os("PUSHDRAG_INTEROP_DATA")
        .expect("set PUSHDRAG_INTEROP_DATA to the shared data folder (../shared/data)");
    Path::new(&data).join("realsense_ros").join(name)
}

/// What one replay left: live's lines and stderr, its exit status, the peer's log.
struct Replay {
    lines: Vec<Value>,
    stderr: String,
    live_status: String,
    peer_log: String,
    links: String,
}

/// Runs tests/live/replay.sh in the private namespace on `domain`, in `mode`.
/// `rate`: the replay's speed (1 = as recorded; slower where a debug build decodes JPEG).
fn replay(test: &str, bag: &Path, domain: u16, mode: &str, rate: f64) -> Replay {
    let out = common::scratch(test);
    let scripts = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live");
    let status = Command::new("timeout")
        .env("PEER_RATE", rate.to_string())
        .arg("120")
        .arg(scripts.join("netns.sh"))
        .arg(scripts.join("replay.sh"))
        .arg(env!("CARGO_BIN_EXE_pushdrag"))
        .arg(python())
        .arg(bag)
        .arg(domain.to_string())
        .arg(&out)
        .arg(mode)
        .status()
        .expect("the namespace wrapper runs");
    let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap_or_default();
    assert!(
        status.success(),
        "the private namespace run failed ({status}): {}\npeer: {}\nlive: {}",
        read("links.txt"),
        read("peer.log"),
        read("live.err")
    );
    let lines = read("live.jsonl")
        .lines()
        .map(|line| serde_json::from_str(line).expect("each line is one JSON document"))
        .collect();
    Replay {
        lines,
        stderr: read("live.err"),
        live_status: read("live.rc").trim().to_owned(),
        peer_log: read("peer.log"),
        links: read("links.txt"),
    }
}

/// `plan --cloud BAG --frame N --json`, parsed.
fn plan_of(bag: &Path, frame: usize) -> Value {
    let stdout = common::pushdrag_stdout(&[
        "plan",
        "--cloud",
        &bag.to_string_lossy(),
        "--frame",
        &frame.to_string(),
        "--json",
    ]);
    serde_json::from_slice(&stdout).expect("plan prints JSON")
}

/// Every frame of the bag, planned live, is the bag's plan of that frame.
fn assert_each_frame_planned_as_the_bag(replay: &Replay, bag: &Path, frames: usize) {
    assert_eq!(
        replay.live_status, "0",
        "SIGINT ends live cleanly: {}",
        replay.stderr
    );
    assert_eq!(
        replay.lines.len(),
        frames,
        "one line per frame; live said: {}\npeer: {}",
        replay.stderr,
        replay.peer_log
    );
    for line in &replay.lines {
        let number = line["frame"].as_u64().expect("a frame number") as usize;
        assert_eq!(*line, plan_of(bag, number), "frame {number}");
    }
}

/// Every message the peer sent was received, and every frame planned or counted as dropped
/// (newest wins when planning is behind, as on a loaded machine).
fn assert_every_frame_received(replay: &Replay, bag: &Path, frames: usize) {
    assert_eq!(
        replay.live_status, "0",
        "SIGINT ends live cleanly: {}",
        replay.stderr
    );
    let sent = replay
        .peer_log
        .lines()
        .find_map(|line| line.strip_prefix("peer: replayed "))
        .and_then(|rest| rest.split(' ').next())
        .expect("the peer says how many it sent");
    let summary = format!(
        "{} frames planned, {} dropped (planning behind), {sent} messages received, 0 refused",
        replay.lines.len(),
        frames - replay.lines.len()
    );
    assert!(
        replay.stderr.contains(&summary),
        "{summary}\n{}",
        replay.stderr
    );
    for line in &replay.lines {
        let number = line["frame"].as_u64().expect("a frame number") as usize;
        assert_eq!(*line, plan_of(bag, number), "frame {number}");
    }
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn a_replayed_bag_is_planned_live_frame_by_frame_as_the_bag_is() {
    let bag = bag("d435_drag_mcap");
    let replay = replay("live_replay", &bag, 17, "plain", 1.0);
    // Only the loopback was there.
    assert_eq!(
        replay.links.lines().count(),
        1,
        "interfaces: {}",
        replay.links
    );
    assert!(replay.links.contains(": lo:"), "{}", replay.links);
    assert_each_frame_planned_as_the_bag(&replay, &bag, 2);
    assert!(
        replay.stderr.contains("2 frames planned, 0 dropped"),
        "{}",
        replay.stderr
    );
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn compressed_images_and_a_moving_camera_are_planned_as_the_bag_is() {
    // JPEG colour, compressedDepth PNG, the camera on /tf; a sqlite3 bag.
    let bag = bag("d435_single_db3");
    let replay = replay("live_compressed", &bag, 18, "plain", 0.2);
    assert_every_frame_received(&replay, &bag, 3);
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn a_late_joiner_still_gets_tf_static() {
    // The peer sends /tf_static (transient local) two seconds before live starts, and never
    // again: without it the plans would have no TF and differ.
    let bag = bag("d435_drag_mcap");
    let replay = replay("live_late", &bag, 19, "late", 1.0);
    assert!(
        replay
            .peer_log
            .contains("/tf_static sent before any reader"),
        "{}",
        replay.peer_log
    );
    assert_each_frame_planned_as_the_bag(&replay, &bag, 2);
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn malformed_messages_from_the_wire_are_survived_and_named() {
    let bag = bag("d435_drag_mcap");
    let replay = replay("live_hostile", &bag, 20, "hostile", 1.0);
    assert!(
        replay.peer_log.contains("hostile messages sent"),
        "{}",
        replay.peer_log
    );
    assert_eq!(replay.live_status, "0", "{}", replay.stderr);
    let depth = "/camera/camera/aligned_depth_to_color/image_raw";
    // The cut-short image and the 100000 x 100000 one each fail as a frame, named.
    for number in [1, 2] {
        assert!(
            replay
                .stderr
                .lines()
                .any(|line| line.starts_with(&format!("live: {depth}: frame {number} "))),
            "frame {number}: {}",
            replay.stderr
        );
    }
    // Both good frames are still planned as the bag's (the bad ones took numbers 1 and 2).
    assert_eq!(replay.lines.len(), 2, "{}", replay.stderr);
    assert_eq!(replay.lines[0], plan_of(&bag, 0));
    let mut expected = plan_of(&bag, 1);
    expected["frame"] = Value::from(3);
    assert_eq!(replay.lines[1], expected);
}

#[test]
fn a_domain_out_of_range_or_a_bad_ros_domain_id_is_refused_before_joining() {
    common::bounded::run_bounded(&["live", "--domain", "233", "--json-lines"], &[])
        .assert_refused(&["--domain 233", "0 to 232"]);
    common::bounded::run_bounded(&["live", "--json-lines"], &[("ROS_DOMAIN_ID", "robot")])
        .assert_refused(&["ROS_DOMAIN_ID=\"robot\"", "not a domain id"]);
}

#[test]
fn live_without_json_lines_says_what_to_give() {
    common::bounded::run_bounded(&["live", "--domain", "3"], &[]).assert_refused(&["--json-lines"]);
}
