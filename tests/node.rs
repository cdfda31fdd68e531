//! `pushdrag node` against independent DDS peers (Eclipse Cyclone DDS's Python binding, in a
//! private network namespace holding only the loopback): one replays a
//! `../shared/data/realsense_ros/` bag as the camera, one subscribes to every topic the node
//! publishes (tests/live/node_listener.py), and one calls its parameter services as
//! rmw_cyclonedds does (tests/live/node_params.py). Each decision must be the document
//! `plan --cloud BAG --frame N --frame-out base_link --json` prints, with the parameters the
//! node had then. Ignored tier, as tests/live.rs: root, `PUSHDRAG_LIVE_PYTHON`,
//! `PUSHDRAG_INTEROP_DATA`; run by .ci/run.

#![cfg(feature = "live")]

mod common;

use serde_json::Value;
use std::path::Path;

/// The bag's plan of `frame` in base_link, with `sets` (`KEY=VALUE`) applied.
fn plan_of(bag: &Path, frame: u64, sets: &[&str]) -> Value {
    let bag = bag.to_string_lossy();
    let frame = frame.to_string();
    let mut args = vec![
        "plan",
        "--cloud",
        &bag,
        "--frame",
        &frame,
        "--frame-out",
        "base_link",
        "--json",
    ];
    for set in sets {
        args.extend(["--set", set]);
    }
    serde_json::from_slice(&common::pushdrag_stdout(&args)).expect("plan prints JSON")
}

/// The positions of a decision's waypoints in its `--frame-out` frame.
fn waypoint_positions(decision: &Value) -> Value {
    decision["frame_out"]["waypoints"]
        .as_array()
        .expect("waypoints")
        .iter()
        .map(|waypoint| waypoint["position"].clone())
        .collect()
}

fn json_lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|line| serde_json::from_str(line).expect("one JSON document a line"))
        .collect()
}

/// The lines the listener received on `topic`.
fn on<'a>(received: &'a [Value], topic: &str) -> Vec<&'a Value> {
    received
        .iter()
        .filter(|line| line["topic"] == topic)
        .collect()
}

/// The lines on `topic`, each with the decision of its frame: the one with its stamp received
/// nearest to it (both replays have the same stamps, seconds apart; DDS does not order one
/// writer's samples against another's, so the decision may come just after).
fn with_decisions<'a>(received: &'a [Value], topic: &str) -> Vec<(&'a Value, &'a Value)> {
    received
        .iter()
        .enumerate()
        .filter(|(_, line)| line["topic"] == topic)
        .map(|(at, line)| {
            let stamp = match &line["markers"] {
                Value::Array(markers) => &markers[0]["stamp_ns"],
                _ => &line["stamp_ns"],
            };
            let (_, decision) = received
                .iter()
                .enumerate()
                .filter(|(_, d)| d["decision"]["stamp_ns"] == *stamp)
                .min_by_key(|(index, _)| index.abs_diff(at))
                .unwrap_or_else(|| panic!("no decision of the {topic} at stamp {stamp}"));
            (line, &decision["decision"])
        })
        .collect()
}

#[test]
#[ignore = "needs root, PUSHDRAG_LIVE_PYTHON and PUSHDRAG_INTEROP_DATA; run with --ignored"]
fn the_node_publishes_every_frame_and_is_tuned_through_its_ros2_parameters() {
    // JPEG and compressedDepth colour: three frames, whose horizontal push is a single one
    // at the default t_h = 4 and a zig-zag at t_h = 8.
    let bag = common::replay::realsense_bag("d435_single_db3");
    let out = common::scratch("node_params");
    let params_file = out.join("planner.yaml");
    std::fs::write(
        &params_file,
        "/**:\n  ros__parameters:\n    a_v: 0.012  # the robot's own\n",
    )
    .expect("the parameter file is written");
    let calls = "--describe t_h,a_h --types t_h,a_h --list --set t_h=8 --set t_h=99 \
                 --atomic t_h=2,a_h=7.0 --garbage --get t_h,a_h";
    let status = common::replay::run_replay_script(
        &out,
        &bag,
        43,
        "node",
        &[
            ("PEER_RATE", "0.2".to_owned()),
            ("NODE_NAME", "planner".to_owned()),
            ("NODE_TARGETS", "1".to_owned()),
            ("NODE_PARAMS", calls.to_owned()),
            (
                "LIVE_ARGS",
                format!("--name planner --params {}", params_file.display()),
            ),
        ],
    );
    let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap_or_default();
    let stderr = read("live.err");
    assert!(
        status.success(),
        "{status}: {stderr}\n{}",
        read("params.err")
    );
    assert_eq!(
        read("live.rc").trim(),
        "0",
        "SIGINT ends the node: {stderr}"
    );
    assert_eq!(read("params.rc").trim(), "0", "{}", read("params.err"));

    // The parameter services answered as rclcpp's do.
    let replies = json_lines(&out.join("params.jsonl"));
    let reply = |service: &str, call: &str| -> &Value {
        &replies
            .iter()
            .find(|r| r["service"] == service && r["call"] == call)
            .unwrap_or_else(|| panic!("no reply of {service} {call}: {replies:?}"))["reply"]
    };
    let described = &reply("describe_parameters", "t_h,a_h")["descriptors"];
    assert_eq!(described[0]["type"], 2, "t_h is an integer");
    assert_eq!(described[0]["integer_range"][0]["to_value"], 8);
    assert_eq!(described[1]["type"], 3, "a_h is a double");
    assert_eq!(described[1]["floating_point_range"][0]["to_value"], 1.0);
    assert_eq!(
        reply("get_parameter_types", "t_h,a_h")["types"],
        serde_json::json!([2, 3])
    );
    assert_eq!(reply("list_parameters", "")["result"]["names"][0], "t_h");
    assert_eq!(
        reply("set_parameters", "t_h=8")["results"][0]["successful"],
        true
    );
    let refused = &reply("set_parameters", "t_h=99")["results"][0];
    assert_eq!(refused["successful"], false);
    assert_eq!(refused["reason"], "t_h = 99 is out of range (0..=8)");
    let atomic = &reply("set_parameters_atomically", "t_h=2,a_h=7.0")["result"];
    assert_eq!(atomic["successful"], false);
    assert!(
        atomic["reason"]
            .as_str()
            .is_some_and(|r| r.starts_with("a_h = 7")),
        "{atomic}"
    );
    assert_eq!(
        reply("get_parameters", "")["replies"],
        0,
        "a request cut short gets no reply"
    );
    // Neither the refused value nor the atomic set that held one changed anything.
    let values = &reply("get_parameters", "t_h,a_h")["values"];
    assert_eq!(values[0]["integer_value"], 8);
    assert_eq!(values[1]["double_value"], 0.02);
    assert!(
        stderr.contains("is not one"),
        "the cut request is named: {stderr}"
    );

    // Every frame of both replays was planned or counted dropped, and each decision is the
    // bag's plan with the parameters of its time: the file's a_v, then t_h = 8 as well.
    let received = json_lines(&out.join("node.jsonl"));
    let decisions: Vec<&Value> = on(&received, "/planner/decisions")
        .into_iter()
        .map(|line| &line["decision"])
        .collect();
    let dropped = 6 - decisions.len();
    assert!(
        stderr.contains(&format!(
            "{} frames planned, {dropped} dropped (planning behind)",
            decisions.len()
        )),
        "every decision planned reached the listener: {stderr}"
    );
    let mut strategies = Vec::new();
    for decision in &decisions {
        let frame = decision["frame"].as_u64().expect("a frame number");
        let sets: &[&str] = if frame < 3 {
            &["a_v=0.012"]
        } else {
            &["a_v=0.012", "t_h=8"]
        };
        let mut expected = plan_of(&bag, frame % 3, sets);
        expected["frame"] = Value::from(frame);
        assert_eq!(**decision, expected, "frame {frame}");
        strategies.push((
            frame >= 3,
            decision["stages"]["horizontal"]["strategy"].clone(),
        ));
    }
    assert!(
        strategies.contains(&(false, Value::from("single"))),
        "{strategies:?}"
    );
    assert!(
        strategies.contains(&(true, Value::from("zigzag"))),
        "{strategies:?}"
    );

    // Each path is its decision's waypoints in base_link (a subscriber may miss the first
    // message of a writer made as its target is first seen, as with any DDS writer).
    let paths = with_decisions(&received, "/planner/target_1/path");
    assert!(paths.len() + 1 >= decisions.len(), "{} paths", paths.len());
    for (path, decision) in &paths {
        assert_eq!(path["frame_id"], "base_link");
        assert_eq!(path["positions"], waypoint_positions(decision));
    }

    // The blocks: a DELETEALL, then per target its 36 blocks (the occupied ones filled),
    // its fruit and its path.
    let arrays = with_decisions(&received, "/planner/blocks");
    assert!(
        arrays.len() + 1 >= decisions.len(),
        "{} marker arrays",
        arrays.len()
    );
    for (array, decision) in &arrays {
        let markers = array["markers"].as_array().expect("markers");
        assert_eq!(markers.len(), 1 + 36 + 2);
        assert_eq!(markers[0]["action"], 3, "DELETEALL first");
        let occupied_in_decision = decision["layers"]
            .as_array()
            .expect("layers")
            .iter()
            .flat_map(|layer| layer["blocks"].as_array().expect("blocks").iter())
            .filter(|block| block["occupied"] == true)
            .count();
        let filled = markers
            .iter()
            .filter(|m| m["ns"] == "target_1/blocks" && m["alpha"].as_f64() > Some(0.5))
            .count();
        assert_eq!(filled, occupied_in_decision);
        let path = markers
            .iter()
            .find(|m| m["ns"] == "target_1/path")
            .expect("a path");
        assert_eq!(path["type"], 4, "a line strip");
        assert_eq!(path["points"], waypoint_positions(decision));
        assert!(markers.iter().all(|m| m["frame_id"] == "base_link"));
        // The same bytes read with ROS 2 Humble's own MarkerArray definition (rosbags).
        let humble = array["humble"].as_array().expect("read as Humble's");
        assert_eq!(humble.len(), markers.len());
        for (ours, theirs) in markers.iter().zip(humble) {
            assert_eq!(ours["ns"], theirs["ns"]);
            assert_eq!(ours["type"], theirs["type"]);
            assert_eq!(
                ours["points"].as_array().map(Vec::len),
                theirs["points"].as_u64().map(|n| n as usize)
            );
            assert_eq!(
                (&theirs["text"], &theirs["mesh_resource"]),
                (&Value::from(""), &Value::from(""))
            );
        }
    }

    // The change on /parameter_events, the node's lines on /rosout, its counters on
    // /diagnostics.
    assert!(
        on(&received, "/parameter_events")
            .iter()
            .any(|event| event["node"] == "/planner" && event["changed"]["t_h"] == 8),
        "{received:?}"
    );
    let rosout = on(&received, "/rosout");
    assert!(rosout.iter().any(|log| log["name"] == "planner"
        && log["level"] == 20
        && log["msg"] == "parameters set: t_h=8"));
    assert!(rosout.iter().any(|log| {
        log["level"] == 30
            && log["msg"]
                .as_str()
                .is_some_and(|msg| msg.contains("t_h = 99 is out of range"))
    }));
    // The graph entry ROS 2's tools list the node from: this node, under the root namespace,
    // with its readers (the camera's, the services') and writers.
    let entry = on(&received, "ros_discovery_info")
        .last()
        .copied()
        .expect("a graph entry");
    let node = &entry["nodes"][0];
    assert_eq!(
        (&node["namespace"], &node["name"]),
        (&Value::from("/"), &Value::from("planner"))
    );
    assert!(node["readers"].as_u64() >= Some(6 + 2), "{entry}");
    assert!(node["writers"].as_u64() >= Some(5 + 6 + 1), "{entry}");
    let diagnostics = on(&received, "/diagnostics");
    let last = diagnostics.last().expect("diagnostics");
    assert_eq!(last["status"][0]["name"], "pushdrag: /planner");
    assert_eq!(
        last["status"][0]["values"]["frames planned"],
        decisions.len().to_string()
    );
    // The frames dropped when planning was behind (newest wins) are counted there too.
    assert_eq!(
        last["status"][0]["values"]["frames dropped (planning behind)"],
        dropped.to_string()
    );
}

#[test]
fn a_bad_name_or_parameter_file_is_refused_before_joining() {
    // Bounded: a refusal that regressed would join DDS and run on; this ends it in 30 s.
    common::bounded::run_bounded(&["node", "--name", "1planner"], &[])
        .assert_refused(&["--name \"1planner\""]);

    let out = common::scratch("node_bad_params");
    let file = out.join("bad.yaml");
    std::fs::write(&file, "/**:\n  ros__parameters:\n    a_h: 2\n").expect("written");
    let path = file.to_string_lossy();
    let refused = common::bounded::run_bounded(&["node", "--params", &path], &[]);
    refused.assert_refused(&[&path, "line 3: a_h: `2` is an integer"]);

    // A hostile file: thousands of `**` parts in one key (a backtracking match of node names
    // took seconds per line), then many lines under it.
    let stars = "/**".repeat(20_000);
    let hostile = format!(
        "{stars}/x:\n  ros__parameters:\n{}",
        "    t_h: 1\n".repeat(2_000)
    );
    let file = out.join("hostile.yaml");
    std::fs::write(&file, hostile).expect("written");
    let path = file.to_string_lossy();
    common::bounded::run_bounded(&["node", "--params", &path], &[])
        .assert_refused(&[&path, "parts"]);
}
