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

fn bag(name: &str) -> PathBuf {
    common::replay::realsense_bag(name)
}

/// What one replay left: live's lines and stderr, its exit status, the peer's log, the
/// scratch folder it ran in.
struct Replay {
    lines: Vec<Value>,
    stderr: String,
    live_status: String,
    peer_log: String,
    links: String,
    /// live's `VmRSS` and `VmHWM` lines before the SIGINT.
    memory: String,
    out: PathBuf,
}

/// Runs tests/live/replay.sh in the private namespace on `domain`, in `mode`.
/// `rate`: the replay's speed (1 = as recorded; slower where a debug build decodes JPEG).
fn replay(test: &str, bag: &Path, domain: u16, mode: &str, rate: f64) -> Replay {
    replay_with(test, bag, domain, mode, rate, "", "")
}

/// [`replay_with`] with more environment variables (for the wrapper, the peer and live).
fn replay_in(
    test: &str,
    bag: &Path,
    domain: u16,
    rate: f64,
    peer_args: &str,
    env: &[(&str, &str)],
) -> Replay {
    run_replay(test, bag, domain, "plain", rate, peer_args, "", env)
}

/// [`replay`] with more arguments for the peer and for `pushdrag live` (`{out}` in
/// `live_args` is the scratch folder).
fn replay_with(
    test: &str,
    bag: &Path,
    domain: u16,
    mode: &str,
    rate: f64,
    peer_args: &str,
    live_args: &str,
) -> Replay {
    run_replay(test, bag, domain, mode, rate, peer_args, live_args, &[])
}

#[allow(clippy::too_many_arguments)]
fn run_replay(
    test: &str,
    bag: &Path,
    domain: u16,
    mode: &str,
    rate: f64,
    peer_args: &str,
    live_args: &str,
    env: &[(&str, &str)],
) -> Replay {
    let out = common::scratch(test);
    let mut env: Vec<(&str, String)> = env.iter().map(|(k, v)| (*k, (*v).to_owned())).collect();
    env.push(("PEER_RATE", rate.to_string()));
    env.push(("PEER_ARGS", peer_args.to_owned()));
    env.push((
        "LIVE_ARGS",
        live_args.replace("{out}", &out.to_string_lossy()),
    ));
    let status = common::replay::run_replay_script(&out, bag, domain, mode, &env);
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
        memory: read("live.mem"),
        out,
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

/// The peer's `peer: sent TOPIC TYPE COUNT BYTES SHA256` lines, as `sent ...` lines.
fn sent_by_peer(peer_log: &str) -> Vec<String> {
    peer_log
        .lines()
        .filter_map(|line| line.strip_prefix("peer: "))
        .filter(|line| line.starts_with("sent "))
        .map(str::to_owned)
        .collect()
}

/// The `live: status {json}` lines of stderr, parsed.
fn statuses(stderr: &str) -> Vec<Value> {
    stderr
        .lines()
        .filter_map(|line| line.strip_prefix("live: status "))
        .map(|json| serde_json::from_str(json).expect("a status is one JSON document"))
        .collect()
}

/// What rosbags reads of a bag folder (tests/live/bag_digest.py).
fn rosbags_digest(dir: &Path) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live/bag_digest.py");
    let output = std::process::Command::new(common::replay::python())
        .arg(script)
        .arg(dir)
        .output()
        .expect("python runs");
    assert!(
        output.status.success(),
        "rosbags cannot open {}: {}",
        dir.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("UTF-8")
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn the_saved_last_seconds_are_the_messages_the_peer_sent_and_plan_as_the_bag() {
    let bag = bag("d435_single_db3");
    let replay = replay_with(
        "live_saved",
        &bag,
        21,
        "plain",
        0.5,
        "",
        "--save-on-exit {out}/saved --status-every 1",
    );
    assert_eq!(replay.live_status, "0", "{}", replay.stderr);
    let saved = replay.out.join("saved");
    assert!(
        replay
            .stderr
            .contains(&format!("as a ROS 2 bag at {}", saved.display())),
        "{}",
        replay.stderr
    );
    // rosbags reads the very messages the peer sent: counts, types, bytes.
    let digest = rosbags_digest(&saved);
    let read: Vec<&str> = digest.lines().filter(|l| l.starts_with("sent ")).collect();
    let sent = sent_by_peer(&replay.peer_log);
    assert!(!sent.is_empty(), "{}", replay.peer_log);
    assert_eq!(read, sent, "peer: {}", replay.peer_log);
    // And the QoS they were offered with.
    assert!(
        digest.contains("qos /tf_static reliable transient_local 100"),
        "{digest}"
    );
    assert!(
        digest.contains("qos /camera/camera/color/image_raw/compressed best_effort volatile 5"),
        "{digest}"
    );
    // pushdrag plans the saved bag as the original, frame by frame.
    for frame in 0..3 {
        let mut saved_plan = plan_of(&saved, frame);
        let mut original = plan_of(&bag, frame);
        // The notes name the bag read.
        saved_plan["notes"] = Value::Null;
        original["notes"] = Value::Null;
        assert_eq!(saved_plan, original, "frame {frame}");
    }
    // The status lines: every topic with its type, the camera, the buffer's bytes.
    let last = statuses(&replay.stderr).pop().expect("a status line");
    let topics = last["topics"].as_array().expect("topics");
    assert!(
        topics.iter().any(|t| t["topic"] == "/tf"
            && t["schema"] == "tf2_msgs/msg/TFMessage"
            && t["messages"].as_u64() > Some(0)),
        "{last}"
    );
    assert!(last["held_bytes"].as_u64() > Some(0), "{last}");
    assert_eq!(last["budget_bytes"], 1024 * 1024 * 1024, "{last}");
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn a_publisher_killed_and_restarted_is_survived() {
    let bag = bag("d435_single_db3");
    let replay = replay("live_restart", &bag, 22, "restart", 0.5);
    assert_eq!(replay.live_status, "0", "{}", replay.stderr);
    assert!(
        replay.peer_log.contains("peer: readers matched"),
        "the second peer found live: {}",
        replay.peer_log
    );
    // The second run's frames (numbered after the first run's) are planned as the bag's.
    let second: Vec<&Value> = replay
        .lines
        .iter()
        .filter(|line| line["frame"].as_u64() >= Some(3))
        .collect();
    assert!(!second.is_empty(), "{}", replay.stderr);
    for line in second {
        let number = line["frame"].as_u64().expect("a number") as usize;
        let mut expected = plan_of(&bag, number - 3);
        expected["frame"] = Value::from(number);
        assert_eq!(*line, expected, "frame {number}");
    }
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn a_flooding_publisher_keeps_memory_within_the_budget_and_drops_are_shown() {
    let bag = bag("d435_drag_mcap");
    let replay = replay_with(
        "live_flood",
        &bag,
        23,
        "plain",
        1.0,
        "--flood 600",
        "--buffer-budget 32 --status-every 0.5",
    );
    assert_eq!(replay.live_status, "0", "{}", replay.stderr);
    assert!(
        replay.peer_log.contains("peer: flooded 600"),
        "{}",
        replay.peer_log
    );
    let last = statuses(&replay.stderr).pop().expect("a status line");
    assert!(
        last["held_bytes"].as_u64() <= Some(32 * 1024 * 1024),
        "{last}"
    );
    assert!(last["buffer_dropped"].as_u64() > Some(0), "{last}");
    // 600 images of 1.2 MB came (720 MB); live's peak stays near its budgets: the buffer's 32
    // MiB, the frame source's rings, RustDDS's cache and reassembly, the code. Measured 240-244
    // MB (debug build with the viewer); 274-635 MB while RustDDS read every datagram waiting
    // in its socket before handling any (vendor/rustdds/PATCHES.md, patch 6).
    let peak_kib: u64 = replay
        .memory
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM read from /proc");
    assert!(
        peak_kib < 320 * 1024,
        "peak {peak_kib} kB: {}",
        replay.memory
    );
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn a_camera_info_that_changes_mid_stream_is_named_and_survived() {
    let bag = bag("d435_drag_mcap");
    let replay = replay("live_change_info", &bag, 24, "change-info", 1.0);
    assert!(
        replay.peer_log.contains("peer: camera_info changed"),
        "{}",
        replay.peer_log
    );
    assert_eq!(replay.live_status, "0", "{}", replay.stderr);
    let info = "/camera/camera/aligned_depth_to_color/camera_info";
    assert!(
        replay.stderr.contains(&format!(
            "live: {info}: the camera_info changed mid-stream (848x480"
        )),
        "{}",
        replay.stderr
    );
    // The second pass (its camera_info as before) is planned as the bag.
    let last = replay.lines.last().expect("a planned frame");
    let number = last["frame"].as_u64().expect("a number") as usize;
    let mut expected = plan_of(&bag, 1);
    expected["frame"] = Value::from(number);
    assert_eq!(*last, expected, "{}", replay.stderr);
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn ros_localhost_only_keeps_rtps_on_the_loopback() {
    // The namespace has an interface besides the loopback (a veth pair inside it); the peer
    // talks on the loopback only. RustDDS, as upstream, prefers the other interface: the
    // peer never meets live. With ROS_LOCALHOST_ONLY=1 live keeps to the loopback and does.
    let bag = bag("d435_single_db3");
    let veth = ("PUSHDRAG_NETNS_VETH", "1");
    let elsewhere = replay_in("live_not_localhost", &bag, 25, 0.5, "--wait 6", &[veth]);
    assert!(elsewhere.links.contains(": v0@v1:"), "{}", elsewhere.links);
    assert!(
        elsewhere.peer_log.contains("peer: no reader matched"),
        "without ROS_LOCALHOST_ONLY live is on v0: {}",
        elsewhere.peer_log
    );
    let localhost = replay_in(
        "live_localhost_only",
        &bag,
        26,
        0.5,
        "",
        &[veth, ("ROS_LOCALHOST_ONLY", "1")],
    );
    assert!(
        localhost.peer_log.contains("peer: readers matched"),
        "{}",
        localhost.peer_log
    );
    assert_every_frame_received(&localhost, &bag, 3);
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

#[test]
fn a_save_folder_that_exists_or_a_bad_buffer_is_refused_before_joining() {
    let existing = common::scratch("live_save_exists");
    let existing = existing.to_string_lossy();
    common::bounded::run_bounded(
        &[
            "live",
            "--domain",
            "3",
            "--json-lines",
            "--save-on-exit",
            &existing,
        ],
        &[],
    )
    .assert_refused(&["--save-on-exit", "already exists"]);
    common::bounded::run_bounded(
        &["live", "--domain", "3", "--json-lines", "--buffer", "0"],
        &[],
    )
    .assert_refused(&["--buffer 0", "above 0"]);
    common::bounded::run_bounded(
        &[
            "live",
            "--domain",
            "3",
            "--json-lines",
            "--buffer-budget",
            "0",
        ],
        &[],
    )
    .assert_refused(&["--buffer-budget 0"]);
}
