//! The real `pushdrag` binary: the paper's cases of docs/method.md section 13 through
//! `plan --occupancy`, the JSON contract, `params`, and every kind of bad input.

mod common;

use common::{asset, pushdrag, scratch};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn plan_json(args: &[&str]) -> Value {
    let output = pushdrag(args);
    assert!(
        output.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("plan --json prints JSON")
}

fn vec2(value: &Value) -> (f64, f64) {
    let pair = value.as_array().expect("an [x, y] pair");
    (
        pair[0].as_f64().expect("number"),
        pair[1].as_f64().expect("number"),
    )
}

#[test]
fn fig4a_five_free_blocks_give_a_single_push() {
    let plan = plan_json(&[
        "plan",
        "--occupancy",
        &asset("fig4a-single-push.json"),
        "--json",
    ]);
    let horizontal = &plan["stages"]["horizontal"];
    assert_eq!(horizontal["strategy"], "single");
    assert_eq!(horizontal["n_h"], 5);
    assert_eq!(
        horizontal["group"],
        serde_json::json!(["R_F", "R_C", "R_R"])
    );
    let (x, y) = vec2(&horizontal["direction"]);
    assert!(
        (x - 0.05).abs() < 1e-12 && y.abs() < 1e-12,
        "towards +x: {x} {y}"
    );
    assert_eq!(plan["stages"]["vertical"]["strategy"], "straight");
    assert_eq!(plan["stages"]["drag"]["strategy"], "none");
}

#[test]
fn fig8a_drag_goes_front_right_then_back() {
    let plan = plan_json(&["plan", "--occupancy", &asset("fig8a-drag.json"), "--json"]);
    assert_eq!(plan["stages"]["horizontal"]["strategy"], "none");
    assert_eq!(plan["stages"]["vertical"]["strategy"], "straight");
    let drag = &plan["stages"]["drag"];
    assert_eq!(drag["strategy"], "drag");
    let (x, y) = vec2(&drag["direction"]);
    assert!(x > 0.0 && y < 0.0, "front-right: {x} {y}");
    assert!(
        ((x * x + y * y).sqrt() - 0.05).abs() < 1e-12,
        "|D_drag| = l"
    );
    // The polyline: under the fruit, its top, the drag position, back over the centre.
    let waypoints = plan["waypoints"].as_array().expect("waypoints");
    assert_eq!(waypoints.len(), 4);
    let last = waypoints[3]["position"].as_array().expect("position");
    assert!(last[0].as_f64().expect("x").abs() < 1e-12);
    assert!((last[2].as_f64().expect("z") - (0.02 + 0.03)).abs() < 1e-12);
    assert_eq!(waypoints[2]["stage"], "drag");
}

#[test]
fn fig8b_zigzag_from_left_rear_and_zigzag_up() {
    let plan = plan_json(&["plan", "--occupancy", &asset("fig8b-zigzag.json"), "--json"]);
    let horizontal = &plan["stages"]["horizontal"];
    assert_eq!(horizontal["strategy"], "zigzag");
    assert_eq!(horizontal["n_h"], 2);
    let (x, y) = vec2(&horizontal["direction"]);
    assert!(x > 0.0 && y < 0.0, "towards the right-front: {x} {y}");
    assert_eq!(plan["stages"]["vertical"]["strategy"], "zigzag");
    let stage1 = plan["waypoints"]
        .as_array()
        .expect("waypoints")
        .iter()
        .filter(|w| w["stage"] == "horizontal")
        .count();
    assert_eq!(stage1, 5 + 1, "n_hp + 1 vertices");
}

#[test]
fn json_follows_the_contract() {
    let plan = plan_json(&["plan", "--occupancy", &asset("fig8a-drag.json"), "--json"]);
    let params = plan["params"].as_object().expect("params");
    for key in [
        "t_h",
        "r",
        "a_h",
        "n_hp",
        "l",
        "a_v",
        "n_vp",
        "h_drag",
        "min_points",
        "block_margin",
        "layer1_height",
        "layer4_height",
        "speed",
    ] {
        assert!(params.contains_key(key), "params.{key}");
    }
    let layers = plan["layers"].as_array().expect("layers");
    let order = [
        "L_F", "C_F", "R_F", "L_C", "C_C", "R_C", "L_R", "C_R", "R_R",
    ];
    for (index, layer) in layers.iter().enumerate() {
        assert_eq!(layer["layer"], index + 1);
        let blocks = layer["blocks"].as_array().expect("blocks");
        let names: Vec<&str> = blocks
            .iter()
            .map(|b| b["name"].as_str().expect("name"))
            .collect();
        assert_eq!(names, order);
        for block in blocks {
            let occupied = block["occupied"].as_bool().expect("occupied");
            assert_eq!(block["count"], if occupied { 10 } else { 0 });
            assert_eq!(block["min"].as_array().map(Vec::len), Some(3));
            assert_eq!(block["max"].as_array().map(Vec::len), Some(3));
        }
    }
    assert_eq!(layers.len(), 4);
    assert_eq!(layers[0]["blocks"][4]["occupied"], true, "layer 1 C_C");
    for stage in ["horizontal", "vertical", "drag"] {
        let reason = plan["stages"][stage]["reason"].as_str().expect("reason");
        assert!(reason.starts_with("layer"), "{stage}: {reason}");
    }
    assert!(plan["stages"]["vertical"]["axis"].is_array());
    let waypoint = &plan["waypoints"][0];
    assert_eq!(waypoint["t"], 0.0);
    assert_eq!(waypoint["stage"], "horizontal");
}

#[test]
fn overrides_and_params_files_change_the_plan() {
    let folder = scratch("cli-overrides");
    let fig4a = asset("fig4a-single-push.json");
    let plan = plan_json(&["plan", "--occupancy", &fig4a, "--set", "t_h=6", "--json"]);
    assert_eq!(plan["stages"]["horizontal"]["strategy"], "zigzag");
    assert_eq!(plan["params"]["t_h"], 6);

    let params_file = folder.join("params.toml");
    std::fs::write(&params_file, "t_h = 6\nr = 0.04\n").expect("write params");
    let params_path = params_file.to_string_lossy();
    let plan = plan_json(&[
        "plan",
        "--occupancy",
        &fig4a,
        "--params",
        &params_path,
        "--json",
    ]);
    assert_eq!(plan["stages"]["horizontal"]["strategy"], "zigzag");
    let (x, y) = vec2(&plan["stages"]["horizontal"]["direction"]);
    assert!(((x * x + y * y).sqrt() - 0.04).abs() < 1e-12);
    // --set wins over the file.
    let args = [
        "plan",
        "--occupancy",
        &fig4a,
        "--params",
        &params_path,
        "--set",
        "t_h=4",
        "--json",
    ];
    assert_eq!(
        plan_json(&args)["stages"]["horizontal"]["strategy"],
        "single"
    );
}

#[test]
fn params_prints_toml_that_reads_back() {
    let folder = scratch("cli-params");
    let output = pushdrag(&["params", "--set", "a_h=0.025", "--set", "n_vp=6"]);
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).expect("utf-8");
    assert!(text.contains("a_h = 0.025"), "{text}");
    assert!(text.contains("t_h = 4"), "{text}");
    let file = folder.join("effective.toml");
    std::fs::write(&file, &text).expect("write");
    let again = pushdrag(&["params", "--params", &file.to_string_lossy()]);
    assert!(again.status.success());
    assert_eq!(String::from_utf8(again.stdout).expect("utf-8"), text);
}

/// The ROS 2 parameter file names the node and is indented under `ros__parameters` (the
/// independent YAML parse is in `tests/ros2_decoder.rs`); a node name YAML or ROS would
/// misread is refused.
#[test]
fn params_for_a_ros2_node() {
    let output = pushdrag(&["params", "--format", "ros2", "--node", "/harvester/planner"]);
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).expect("utf-8");
    assert!(
        text.contains("\n/harvester/planner:\n  ros__parameters:\n")
            && text.contains("\n    t_h: 4 "),
        "{text}"
    );
    let bad = pushdrag(&["params", "--format", "ros2", "--node", "a: b"]);
    assert_eq!(bad.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        stderr.starts_with("error: --node: `a: b` is not a ROS 2 node name")
            && stderr.lines().count() == 1,
        "{stderr}"
    );
}

/// `--frame-out base_link`: a bag's waypoints in the robot's frame, read as REP 103 (RoI x is
/// base_link's -y, RoI y its x, z the same); a frame that is not on TF is refused.
#[test]
fn a_bags_plan_in_the_robots_frame() {
    let bag = format!(
        "{}/sessions/robot-fig4a-single-push/bag",
        env!("CARGO_MANIFEST_DIR")
    );
    let output = pushdrag(&[
        "plan",
        "--cloud",
        &bag,
        "--frame-out",
        "base_link",
        "--json",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let plan: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let target = &plan["targets"][0];
    assert_eq!(target["frame_out"]["frame"], "base_link");
    let in_roi = target["waypoints"].as_array().expect("waypoints");
    let in_base = target["frame_out"]["waypoints"]
        .as_array()
        .expect("waypoints");
    assert_eq!(in_roi.len(), in_base.len());
    for (roi, base) in in_roi.iter().zip(in_base) {
        let at = |value: &serde_json::Value, axis: usize| {
            value["position"][axis].as_f64().expect("a coordinate")
        };
        assert!((at(roi, 0) + at(base, 1)).abs() < 1e-9, "{roi} {base}");
        assert!((at(roi, 1) - at(base, 0)).abs() < 1e-9, "{roi} {base}");
        assert!((at(roi, 2) - at(base, 2)).abs() < 1e-9, "{roi} {base}");
        assert_eq!(roi["stage"], base["stage"]);
    }
    let missing = pushdrag(&["plan", "--cloud", &bag, "--frame-out", "tool0", "--json"]);
    assert_eq!(missing.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(
        stderr.starts_with(&format!("error: {bag}: --frame-out: ")) && stderr.lines().count() == 1,
        "{stderr}"
    );
}

/// `plan --robustness N --seed S` on a shipped session: a seeded run repeats exactly; each
/// stage's shares add up to one, the nominal plan's strategy has the largest; each block's
/// points to flip follow from its count. (The split and the 100 % cases are unit tests of
/// `perception::robustness`.) An occupancy file (no points to count) is refused.
#[test]
fn plan_robustness_of_a_shipped_session() {
    let session = format!("{}/sessions/fig4a-single-push", env!("CARGO_MANIFEST_DIR"));
    let run = |seed: &str| {
        let output = pushdrag(&[
            "plan",
            &session,
            "--json",
            "--robustness",
            "100",
            "--seed",
            seed,
        ]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&output.stdout).expect("JSON")
    };
    let first = run("5");
    assert_eq!(first, run("5"), "a seed repeats exactly");
    assert_ne!(first, run("6"), "another seed, other samples");
    for target in first["targets"].as_array().expect("targets") {
        let robustness = &target["robustness"];
        assert_eq!(robustness["samples"], 100);
        for (stage, shares) in robustness["stages"].as_object().expect("stages") {
            let shares = shares.as_object().expect("shares");
            let total: f64 = shares.values().filter_map(serde_json::Value::as_f64).sum();
            assert!((total - 1.0).abs() < 1e-12, "{stage}");
            let nominal = target["stages"][stage]["strategy"]
                .as_str()
                .expect("a strategy");
            let top = shares
                .values()
                .filter_map(serde_json::Value::as_f64)
                .fold(0.0, f64::max);
            assert_eq!(shares[nominal].as_f64(), Some(top), "{stage}: {shares:?}");
        }
        for layer in target["layers"].as_array().expect("layers") {
            let number = layer["layer"].as_u64().expect("a layer");
            for block in layer["blocks"].as_array().expect("blocks") {
                let count = block["count"].as_u64().expect("a count");
                let flip = if count >= 10 { count - 9 } else { 10 - count };
                let name = block["name"].as_str().expect("a name");
                assert_eq!(
                    robustness["points_to_flip"][format!("layer{number}")][name],
                    flip,
                    "layer {number} {name}"
                );
            }
        }
    }
    let too_many = pushdrag(&["plan", &session, "--json", "--robustness", "1000000"]);
    assert_eq!(too_many.status.code(), Some(2), "samples are bounded");
    let occupancy = pushdrag(&[
        "plan",
        "--occupancy",
        &asset("fig8a-drag.json"),
        "--json",
        "--robustness",
        "10",
    ]);
    assert_eq!(occupancy.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&occupancy.stderr).starts_with("error: --robustness needs a cloud")
    );
}

#[test]
fn readable_summary_names_stages_and_reasons() {
    let output = pushdrag(&["plan", "--occupancy", &asset("fig8a-drag.json")]);
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).expect("utf-8");
    assert!(text.contains("stage 1 horizontal: none"), "{text}");
    assert!(text.contains("stage 3 drag:       drag"), "{text}");
    assert!(text.contains("front-right"), "{text}");
    assert!(text.contains("waypoints (4"), "{text}");
}

/// Runs `args` and checks the bad-input contract: status 2, one `error:` line naming `names`.
fn assert_bad_input(args: &[&str], names: &str, detail: &str) {
    let output = pushdrag(args);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(output.stdout.is_empty(), "{args:?}: nothing on stdout");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: one line: {stderr}");
    assert!(lines[0].starts_with("error: "), "{stderr}");
    assert!(
        lines[0].contains(names),
        "{args:?}: names {names}: {stderr}"
    );
    assert!(
        lines[0].contains(detail),
        "{args:?}: says {detail}: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn malformed_inputs_exit_2_with_one_error_line() {
    let folder = scratch("cli-malformed");
    let target = r#""target": { "center": [0, 0, 0], "size": [0.03, 0.03, 0.04] }"#;
    let cases = [
        ("not-json.json", "this is not json".to_owned(), "expected"),
        ("empty.json", String::new(), "EOF"),
        (
            "wrong-types.json",
            r#"{ "target": { "center": "middle", "size": [1, 1, 1] }, "occupied": {} }"#.into(),
            "invalid type",
        ),
        (
            "unknown-block.json",
            format!("{{ {target}, \"occupied\": {{ \"4\": [\"X_Y\"] }} }}"),
            "unknown block `X_Y`",
        ),
        (
            "layer-5.json",
            format!("{{ {target}, \"occupied\": {{ \"5\": [\"C_C\"] }} }}"),
            "layer \"5\"",
        ),
        (
            "zero-size.json",
            r#"{ "target": { "center": [0, 0, 0], "size": [0.03, 0, 0.04] }, "occupied": {} }"#
                .into(),
            "size",
        ),
        (
            "truncated.json",
            format!("{{ {target}, \"occupied\": {{ \"4\": [\"C_"),
            "EOF",
        ),
    ];
    for (name, text, detail) in cases {
        let path = folder.join(name);
        std::fs::write(&path, text).expect("write case");
        assert_bad_input(
            &["plan", "--occupancy", &path.to_string_lossy(), "--json"],
            name,
            detail,
        );
    }
    let good = asset("fig8a-drag.json");
    assert_bad_input(
        &["plan", "--occupancy", &good, "--set", "r=-0.05"],
        "--set r=-0.05",
        "range",
    );
    assert_bad_input(
        &["plan", "--occupancy", &good, "--set", "t_h=9"],
        "--set t_h=9",
        "0..=8",
    );
    assert_bad_input(
        &["plan", "--occupancy", &good, "--set", "bogus=1"],
        "--set bogus=1",
        "unknown parameter `bogus`",
    );
    assert_bad_input(
        &["plan", "--occupancy", &good, "--set", "t_h"],
        "--set t_h",
        "KEY=VALUE",
    );
    let missing = folder.join("missing.json");
    assert_bad_input(
        &["plan", "--occupancy", &missing.to_string_lossy()],
        "missing.json",
        "cannot open",
    );
    let bad_params = folder.join("bad-params.toml");
    std::fs::write(&bad_params, "t_h = 4\nr = -1.0\n").expect("write");
    assert_bad_input(
        &[
            "plan",
            "--occupancy",
            &good,
            "--params",
            &bad_params.to_string_lossy(),
        ],
        "bad-params.toml",
        "r = -1.0 is out of range",
    );
    let unknown_key = folder.join("unknown-key.toml");
    std::fs::write(&unknown_key, "t_h = 4\nspeeed = 1.0\n").expect("write");
    assert_bad_input(
        &["params", "--params", &unknown_key.to_string_lossy()],
        "unknown-key.toml",
        "line 2: unknown field `speeed`",
    );
}

fn write_cloud_fixture(folder: &Path) -> PathBuf {
    use pushdrag::formats::pcd::{PcdEncoding, write_pcd};
    use pushdrag::model::Cloud;
    // Target at the origin, 30 x 30 x 40 mm: blocks 40 mm wide. Twelve points in layer 4's
    // R_C (x = +40 mm, z = -35 mm), three in layer 1's C_C, one NaN, one in the target.
    let mut positions = vec![[0.04f32, 0.0, -0.035]; 12];
    positions.extend([[0.0, 0.0, 0.035]; 3]);
    positions.push([f32::NAN, 0.0, 0.0]);
    positions.push([0.0, 0.0, 0.0]);
    let cloud = Cloud {
        positions,
        ..Cloud::default()
    };
    let path = folder.join("cloud.pcd");
    std::fs::write(&path, write_pcd(&cloud, PcdEncoding::BinaryCompressed)).expect("write");
    path
}

#[test]
fn plan_from_a_cloud_counts_real_points() {
    let folder = scratch("cli-plan-cloud");
    let cloud = write_cloud_fixture(&folder);
    let cloud = cloud.to_string_lossy();
    let target = "0,0,0,0.03,0.03,0.04";
    let plan = plan_json(&["plan", "--cloud", &cloud, "--target", target, "--json"]);
    let count =
        |layer: usize, block: usize| plan["layers"][layer]["blocks"][block]["count"].clone();
    assert_eq!(count(3, 5), 12, "layer 4 R_C");
    assert_eq!(plan["layers"][3]["blocks"][5]["occupied"], true);
    assert_eq!(count(0, 4), 3, "layer 1 C_C, below min_points");
    assert_eq!(plan["stages"]["horizontal"]["strategy"], "single");
    assert_eq!(plan["stages"]["drag"]["strategy"], "none");
    let two = plan_json(&[
        "plan",
        "--cloud",
        &cloud,
        "--target",
        target,
        "--target",
        "1,1,1,0.03,0.03,0.04",
        "--json",
    ]);
    assert_eq!(two["targets"].as_array().map(Vec::len), Some(2));
    assert_eq!(two["targets"][0]["id"], "1");
    assert_eq!(two["targets"][0]["layers"][3]["blocks"][5]["count"], 12);
    assert_eq!(
        two["targets"][1]["stages"]["horizontal"]["strategy"],
        "none"
    );
}

#[test]
fn info_describes_a_cloud() {
    let folder = scratch("cli-info");
    let cloud = write_cloud_fixture(&folder);
    let output = pushdrag(&["info", "--json", &cloud.to_string_lossy()]);
    assert!(output.status.success());
    let info: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(info["format"], "pcd");
    assert_eq!(info["encoding"], "binary_compressed");
    assert_eq!(info["fields"], serde_json::json!(["x", "y", "z"]));
    assert_eq!(
        (info["points"].clone(), info["finite"].clone()),
        (17.into(), 16.into())
    );
    assert_eq!(
        (info["width"].clone(), info["height"].clone()),
        (17.into(), 1.into())
    );
    assert_eq!(info["colour"], false);
    assert_eq!(
        info["bounds"]["max"][0].as_f64().map(|v| v as f32),
        Some(0.04f32)
    );
    let text = pushdrag(&["info", &cloud.to_string_lossy()]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("17 (16 finite)"));
}

#[test]
fn bad_clouds_and_targets_exit_2_naming_the_place() {
    let folder = scratch("cli-bad-clouds");
    let header = "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4\nTYPE F F F U\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 4\n";
    let bad = folder.join("cloud.pcd");
    std::fs::write(&bad, header).expect("write");
    let bad = bad.to_string_lossy();
    assert_bad_input(
        &["info", &bad],
        "cloud.pcd: line 3: FIELDS lists 4 fields but SIZE 3",
        "SIZE 3",
    );
    let target = "0,0,0,0.03,0.03,0.04";
    assert_bad_input(
        &["plan", "--cloud", &bad, "--target", target],
        "cloud.pcd",
        "line 3",
    );
    let good = write_cloud_fixture(&folder);
    let good = good.to_string_lossy();
    assert_bad_input(
        &["plan", "--cloud", &good, "--target", "1,2,3"],
        "--target 1,2,3",
        "six numbers",
    );
    assert_bad_input(
        &["plan", "--cloud", &good, "--target", "0,0,0,0,1,1"],
        "--target",
        "size",
    );
    let text = folder.join("notes.txt");
    std::fs::write(&text, "hello").expect("write");
    assert_bad_input(
        &["info", &text.to_string_lossy()],
        "notes.txt",
        "not a point cloud",
    );
    assert_bad_input(
        &["info", &folder.join("gone.ply").to_string_lossy()],
        "gone.ply",
        "cannot open",
    );
    // A folder that is not a bag (here, a session's): said so, not "Is a directory".
    let session = folder.join("a-session");
    std::fs::create_dir_all(&session).expect("folder");
    assert_bad_input(
        &["info", &session.to_string_lossy()],
        "a-session",
        "is a folder, not a file",
    );
}

/// A session folder: a cloud with twelve silver (table) points in layer 4's R_C of target 1
/// and twelve green (leaf) points in its layer 1 C_C, and `session.toml` with `extra` added.
fn write_session(folder: &Path, extra: &str) -> PathBuf {
    use pushdrag::formats::pcd::{PcdEncoding, write_pcd};
    use pushdrag::model::Cloud;
    let mut positions = vec![[0.04f32, 0.0, -0.035]; 12];
    let mut colours = vec![[205u8, 205, 210]; 12];
    positions.extend([[0.0, 0.0, 0.035]; 12]);
    colours.extend([[60, 150, 50]; 12]);
    positions.push([0.3, 0.3, 0.3]);
    colours.push([0, 0, 0]);
    positions.push([-0.3, -0.3, -0.3]);
    colours.push([0, 0, 0]);
    let cloud = Cloud {
        positions,
        colours: Some(colours),
        ..Cloud::default()
    };
    let session = folder.join("session-a");
    std::fs::create_dir_all(&session).expect("folder");
    std::fs::write(
        session.join("cloud.pcd"),
        write_pcd(&cloud, PcdEncoding::BinaryCompressed),
    )
    .expect("cloud");
    let text = format!(
        "name = \"session-a\"\ndescription = \"test\"\n[cloud]\npath = \"cloud.pcd\"\n{extra}\n\
         [[targets]]\nid = \"1\"\ncenter = [0.0, 0.0, 0.0]\nsize = [0.03, 0.03, 0.04]\n\
         [[targets]]\nid = \"far\"\ncenter = [0.2, 0.2, 0.2]\nsize = [0.03, 0.03, 0.04]\n"
    );
    std::fs::write(session.join("session.toml"), text).expect("session.toml");
    session
}

#[test]
fn plan_a_session_with_its_filter() {
    let folder = scratch("cli-plan-session");
    let session = write_session(&folder, "");
    let session = session.to_string_lossy();
    let plan = plan_json(&["plan", &session, "--json"]);
    assert_eq!(plan["session"], "session-a");
    let targets = plan["targets"].as_array().expect("targets");
    assert_eq!(targets.len(), 2);
    assert_eq!(targets[0]["id"], "1");
    // The silver table points are filtered out; the green leaf is an obstacle above.
    assert_eq!(targets[0]["layers"][3]["blocks"][5]["count"], 0);
    assert_eq!(targets[0]["stages"]["horizontal"]["strategy"], "none");
    assert_eq!(targets[0]["layers"][0]["blocks"][4]["count"], 12);
    assert_eq!(targets[0]["stages"]["drag"]["strategy"], "drag");
    let one = plan_json(&["plan", &session, "--target", "far", "--json"]);
    assert_eq!(one["targets"].as_array().map(Vec::len), Some(1));
    assert_eq!(one["targets"][0]["id"], "far");
    assert_bad_input(
        &["plan", &session, "--target", "nope"],
        "session.toml",
        "no target `nope`",
    );

    // Without the filter rules the table points count, and stage 1 pushes.
    let unfiltered = write_session(
        &scratch("cli-plan-session-unfiltered"),
        "[hsi_filter]\nrule = []\n",
    );
    let plan = plan_json(&["plan", &unfiltered.to_string_lossy(), "--json"]);
    assert_eq!(plan["targets"][0]["layers"][3]["blocks"][5]["count"], 12);
    assert_eq!(
        plan["targets"][0]["stages"]["horizontal"]["strategy"],
        "single"
    );
}

#[test]
fn a_session_target_outside_the_cloud_is_refused() {
    let folder = scratch("cli-session-outside");
    let session = write_session(&folder, "");
    let text = std::fs::read_to_string(session.join("session.toml")).expect("read");
    std::fs::write(
        session.join("session.toml"),
        text.replace("[0.2, 0.2, 0.2]", "[5.0, 0.2, 0.2]"),
    )
    .expect("write");
    assert_bad_input(
        &["plan", &session.to_string_lossy(), "--json"],
        "session.toml",
        "target far: centre (5.000, 0.200, 0.200) is outside the cloud's bounds",
    );
}
