//! Rerun recordings: the paper's three cases recorded by the real `pushdrag record`, decoded
//! with the rerun crate's own decoder, and checked against the plan; odd inputs still give a
//! valid recording whose document says what is odd.
#![cfg(feature = "record")]

mod common;

use common::{asset, pushdrag, scratch};
use pushdrag::model::{BlockCounts, BlockName, Cloud, Layer, Params, TargetBox};
use pushdrag::planner;
use pushdrag::record::{FrameRecord, RecordContext, TargetRecord, log_frame};
use pushdrag::roi::{Roi, count_points};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// Every data chunk of a recording, by entity path (blueprint chunks left out).
fn chunks_of(messages: Vec<LogMsg>) -> BTreeMap<String, Vec<Chunk>> {
    let mut chunks: BTreeMap<String, Vec<Chunk>> = BTreeMap::new();
    for message in messages {
        if let LogMsg::ArrowMsg(store_id, arrow_msg) = &message {
            if !store_id.is_recording() {
                continue;
            }
            let chunk = Chunk::from_arrow_msg(arrow_msg).expect("a valid chunk");
            chunks
                .entry(
                    chunk
                        .entity_path()
                        .to_string()
                        .trim_start_matches('/')
                        .to_owned(),
                )
                .or_default()
                .push(chunk);
        }
    }
    chunks
}

fn decode_file(path: &Path) -> Vec<LogMsg> {
    let file = std::fs::File::open(path).expect("the recording exists");
    DecoderApp::decode_eager(std::io::BufReader::new(file))
        .expect("an .rrd file")
        .map(|message| message.expect("every message decodes"))
        .collect()
}

/// All values of one component over the chunks of an entity.
fn values<C: rerun::Component>(
    chunks: &[Chunk],
    descriptor: rerun::ComponentDescriptor,
) -> Vec<Vec<C>> {
    chunks
        .iter()
        .flat_map(|chunk| {
            chunk
                .iter_component::<C>(descriptor.component)
                .map(|batch| batch.to_vec())
                .collect::<Vec<_>>()
        })
        .collect()
}

fn close(a: [f32; 3], b: &Value) -> bool {
    let b: Vec<f64> = b
        .as_array()
        .expect("xyz")
        .iter()
        .filter_map(Value::as_f64)
        .collect();
    (0..3).all(|i| (f64::from(a[i]) - b[i]).abs() < 1e-6)
}

fn check_case(name: &str) {
    let folder = scratch(&format!("recording-{name}"));
    let rrd = folder.join(format!("{name}.rrd"));
    let occupancy = asset(&format!("{name}.json"));
    let output = pushdrag(&[
        "record",
        "--occupancy",
        &occupancy,
        "-o",
        &rrd.to_string_lossy(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let printed = String::from_utf8_lossy(&output.stdout);
    assert!(
        printed.starts_with("wrote ") && printed.contains(" MB"),
        "{printed}"
    );
    let plan_output = pushdrag(&["plan", "--occupancy", &occupancy, "--json"]);
    let plan: Value = serde_json::from_slice(&plan_output.stdout).expect("plan JSON");
    let chunks = chunks_of(decode_file(&rrd));
    check_target(&chunks, "1", &plan);
}

/// Checks one target of a decoded recording against its plan JSON: 36 block entities with
/// the plan's occupancy, the stage paths, the gripper's poses and the decision document.
fn check_target(chunks: &BTreeMap<String, Vec<Chunk>>, id: &str, plan: &Value) {
    // 36 block entities, each an outline (the fruit and the path stay visible through
    // them), named with its count; the occupied ones, exactly where the plan says, are in the
    // light fill's batch and labelled near-white, the free ones' labels hidden.
    let blocks: Vec<&String> = chunks
        .keys()
        .filter(|p| p.starts_with(&format!("targets/{id}/roi/layer")))
        .collect();
    assert_eq!(blocks.len(), 36, "{blocks:?}");
    let mut occupied_labels = Vec::new();
    for layer in Layer::ALL {
        for (index, block) in BlockName::ALL.into_iter().enumerate() {
            let path = format!("targets/{id}/roi/layer{}/{block}", layer.number());
            let fill: Vec<Vec<rerun::components::FillMode>> =
                values(&chunks[&path], rerun::Boxes3D::descriptor_fill_mode());
            assert_eq!(
                fill.last().and_then(|f| f.first()).copied(),
                Some(rerun::components::FillMode::MajorWireframe),
                "{path}"
            );
            let labels: Vec<Vec<rerun::components::Text>> =
                values(&chunks[&path], rerun::Boxes3D::descriptor_labels());
            let count = plan["layers"][layer.index()]["blocks"][index]["count"].clone();
            assert_eq!(labels[0][0].as_str(), format!("{block} {count}"));
            if plan["layers"][layer.index()]["blocks"][index]["occupied"] == true {
                occupied_labels.push(format!("{block} {count}"));
            }
        }
    }
    let filled: Vec<Vec<rerun::components::HalfSize3D>> = values(
        &chunks[&format!("targets/{id}/roi/occupied_fill")],
        rerun::Boxes3D::descriptor_half_sizes(),
    );
    assert_eq!(filled.last().map_or(0, Vec::len), occupied_labels.len());
    let labelled: Vec<Vec<rerun::components::Text>> = values(
        &chunks[&format!("targets/{id}/labels/occupied")],
        rerun::Points3D::descriptor_labels(),
    );
    let labelled: Vec<&str> = labelled
        .last()
        .map(|texts| texts.iter().map(|t| t.as_str()).collect())
        .unwrap_or_default();
    assert_eq!(labelled, occupied_labels);
    let shown: Vec<Vec<rerun::components::ShowLabels>> = values(
        &chunks[&format!("targets/{id}/labels/free")],
        rerun::Points3D::descriptor_show_labels(),
    );
    assert_eq!(
        shown.last().and_then(|s| s.first()).map(|s| s.0.0),
        Some(false),
        "the free blocks' labels hidden"
    );

    // The three stage paths are the plan's polyline, cut at the stage changes.
    let waypoints = plan["waypoints"].as_array().expect("waypoints");
    let mut expected: [Vec<&Value>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for (index, waypoint) in waypoints.iter().enumerate() {
        let stage = match waypoint["stage"].as_str() {
            Some("horizontal") => 0,
            Some("vertical") => 1,
            _ => 2,
        };
        if expected[stage].is_empty() && stage > 0 {
            expected[stage].push(&waypoints[index - 1]["position"]);
        }
        expected[stage].push(&waypoint["position"]);
    }
    for (stage, expected) in expected.iter().enumerate() {
        let path = format!("targets/{id}/plan/stage{}", stage + 1);
        let strips: Vec<Vec<rerun::components::LineStrip3D>> =
            values(&chunks[&path], rerun::LineStrips3D::descriptor_strips());
        let strip = &strips[0][0].0;
        assert_eq!(strip.len(), expected.len(), "{path}");
        for (vertex, position) in strip.iter().zip(expected) {
            assert!(
                close([vertex.x(), vertex.y(), vertex.z()], position),
                "{path}"
            );
        }
    }

    // Gripper poses on `pick`, the last one at the last waypoint, at >= 30 samples a second.
    let gripper = &chunks[&format!("targets/{id}/gripper")];
    let mut poses: Vec<(i64, [f32; 3])> = Vec::new();
    for chunk in gripper {
        let component = rerun::Transform3D::descriptor_translation().component;
        let times: Vec<i64> = chunk
            .iter_component_indices("pick".into(), component)
            .map(|(time, _)| time.as_i64())
            .collect();
        let translations: Vec<Vec<rerun::components::Translation3D>> = chunk
            .iter_component(component)
            .map(|b| b.to_vec())
            .collect();
        for (time, translation) in times.into_iter().zip(translations) {
            let t = translation[0].0;
            poses.push((time, [t.x(), t.y(), t.z()]));
        }
    }
    poses.sort_by_key(|(time, _)| *time);
    let last_waypoint = waypoints.last().expect("a waypoint");
    let (last_time, last_position) = *poses.last().expect("gripper poses");
    assert!(
        close(last_position, &last_waypoint["position"]),
        "last pose {last_position:?}"
    );
    let duration = last_waypoint["t"].as_f64().expect("t");
    assert!((last_time as f64 / 1e9 - duration).abs() < 1e-6);
    assert!(
        poses.len() as f64 >= 30.0 * duration,
        "{} poses over {duration} s",
        poses.len()
    );

    // The decision document.
    let documents: Vec<Vec<rerun::components::Text>> = values(
        &chunks[&format!("targets/{id}/decision")],
        rerun::TextDocument::descriptor_text(),
    );
    let document = documents[0][0].as_str();
    for stage in ["horizontal", "vertical", "drag"] {
        let strategy = plan["stages"][stage]["strategy"]
            .as_str()
            .expect("strategy");
        assert!(
            document.contains(&format!("{strategy}.**")),
            "{stage} {strategy}\n{document}"
        );
    }
    assert!(
        document.contains("**Layer 4**") && document.contains("| `t_h` | 4 |"),
        "{document}"
    );
}

#[test]
fn fig4a_recording_matches_its_plan() {
    check_case("fig4a-single-push");
}

#[test]
fn fig8a_recording_matches_its_plan() {
    check_case("fig8a-drag");
}

#[test]
fn fig8b_recording_matches_its_plan() {
    check_case("fig8b-zigzag");
}

/// Records one target over `cloud` in memory and returns the decision document.
fn document_for(cloud: &Cloud, counts_override: Option<BlockCounts>) -> String {
    let params = Params::default();
    let roi = Roi::new(
        TargetBox::new([0.0, 0.0, 0.0], [0.03, 0.03, 0.04]).expect("t"),
        &params,
    );
    let counts = counts_override.unwrap_or_else(|| count_points(&roi, &cloud.positions));
    let plan = planner::plan(&roi, &counts, &params);
    let (rec, storage) = rerun::RecordingStreamBuilder::new("odd")
        .memory()
        .expect("memory sink");
    let context = RecordContext {
        title: "odd input",
        params: &params,
        outcomes: &[],
    };
    let targets = [TargetRecord {
        id: "1",
        roi: &roi,
        counts: &counts,
        plan: &plan,
        contacts: None,
        executed: None,
        robustness: None,
    }];
    log_frame(
        &rec,
        &context,
        &FrameRecord {
            camera: None,
            frame: None,
            cloud: Some(cloud),
            targets: &targets,
            filter: None,
        },
    )
    .expect("records");
    rec.flush_blocking().expect("flushes");
    let chunks = chunks_of(storage.take());
    assert!(chunks.contains_key("cloud") && chunks.contains_key("targets/1/gripper"));
    let documents: Vec<Vec<rerun::components::Text>> = values(
        &chunks["targets/1/decision"],
        rerun::TextDocument::descriptor_text(),
    );
    documents[0][0].as_str().to_owned()
}

#[test]
fn odd_inputs_give_recordings_that_say_so() {
    let empty = Cloud::default();
    assert!(document_for(&empty, None).contains("The cloud is empty"));
    let far = Cloud {
        positions: vec![[5.0, 5.0, 5.0]; 100],
        ..Cloud::default()
    };
    assert!(document_for(&far, None).contains("No cloud point lies in this target's 36 blocks"));
    let nan = Cloud {
        positions: (0..1000)
            .map(|i| {
                if i % 3 == 0 {
                    [0.04, 0.0, -0.035]
                } else {
                    [f32::NAN; 3]
                }
            })
            .collect(),
        ..Cloud::default()
    };
    assert!(document_for(&nan, None).contains("666 of 1000 points have no finite position"));
    let all = BlockCounts {
        counts: [[50; 9]; 4],
    };
    assert!(document_for(&far, Some(all)).contains("All 36 blocks are occupied"));
}

#[test]
fn a_session_recording_has_the_filtered_points_and_the_outcome() {
    use pushdrag::formats::pcd::{PcdEncoding, write_pcd};
    let folder = scratch("recording-session");
    let session = folder.join("session-b");
    std::fs::create_dir_all(&session).expect("folder");
    let mut positions = vec![[0.04f32, 0.0, -0.035]; 12];
    let mut colours = vec![[205u8, 205, 210]; 12];
    positions.extend([[0.0, 0.0, 0.035]; 12]);
    colours.extend([[60, 150, 50]; 12]);
    positions.push([0.3, 0.3, 0.3]);
    colours.push([120, 60, 40]);
    let cloud = Cloud {
        positions,
        colours: Some(colours),
        ..Cloud::default()
    };
    std::fs::write(
        session.join("cloud.pcd"),
        write_pcd(&cloud, PcdEncoding::Binary),
    )
    .expect("cloud");
    std::fs::write(
        session.join("session.toml"),
        "name = \"session-b\"\n[cloud]\npath = \"cloud.pcd\"\n[[targets]]\nid = \"a\"\n\
         center = [0.0, 0.0, 0.0]\nsize = [0.03, 0.03, 0.04]\n[targets.outcome]\n\
         drag = \"failure\"\ncause = \"leaf captured\"\ncause_tag = \"leaf\"\n",
    )
    .expect("session.toml");
    let rrd = folder.join("session-b.rrd");
    let output = pushdrag(&[
        "record",
        &session.to_string_lossy(),
        "-o",
        &rrd.to_string_lossy(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let chunks = chunks_of(decode_file(&rrd));
    let filtered: Vec<Vec<rerun::components::Position3D>> = values(
        &chunks["cloud/filtered"],
        rerun::Points3D::descriptor_positions(),
    );
    assert_eq!(filtered[0].len(), 12, "the silver points");
    let kept: Vec<Vec<rerun::components::Position3D>> =
        values(&chunks["cloud"], rerun::Points3D::descriptor_positions());
    assert_eq!(kept[0].len(), 13);
    let documents: Vec<Vec<rerun::components::Text>> = values(
        &chunks["targets/a/decision"],
        rerun::TextDocument::descriptor_text(),
    );
    let document = documents[0][0].as_str();
    assert!(document.starts_with("# session-b — target a"), "{document}");
    assert!(
        document.contains(
            "The HSI filter dropped 12 of 25 finite points (silver table 12, black tube 0)"
        ),
        "{document}"
    );
    assert!(
        document.contains("- drag: failure") && document.contains("leaf captured (`leaf`)"),
        "{document}"
    );
}

#[test]
fn every_shipped_session_records_as_it_plans() {
    let folders = common::shipped_sessions();
    assert!(!folders.is_empty());
    let out = scratch("recording-shipped");
    for session in folders {
        let name = session
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let rrd = out.join(format!("{name}.rrd"));
        let output = pushdrag(&[
            "record",
            &session.to_string_lossy(),
            "-o",
            &rrd.to_string_lossy(),
        ]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let plan_output = pushdrag(&["plan", &session.to_string_lossy(), "--json"]);
        let plan: Value = serde_json::from_slice(&plan_output.stdout).expect("plan JSON");
        let chunks = chunks_of(decode_file(&rrd));
        assert!(
            chunks.contains_key("cloud") && chunks.contains_key("cloud/filtered"),
            "{name}"
        );
        for target in plan["targets"].as_array().expect("targets") {
            let id = target["id"].as_str().expect("id");
            check_target(&chunks, id, target);
        }
    }
}

/// A robot's bag records its deprojected cloud in the RoI frame and the camera: its pose
/// from TF on `camera` and its pinhole on `camera/image`.
#[test]
fn a_robot_bag_recording_has_the_camera_pose_and_pinhole() {
    use common::tiny_bag::{self, Spoil};
    use pushdrag::formats::bag::image_writer::{metadata_yaml, write_mcap};
    let folder = scratch("recording-robot-bag");
    let bag = folder.join("bag");
    std::fs::create_dir_all(&bag).expect("bag folder");
    let messages = tiny_bag::messages(true, Spoil::default());
    std::fs::write(
        bag.join("bag_0.mcap"),
        write_mcap(&messages).expect("writes"),
    )
    .expect("saved");
    std::fs::write(
        bag.join("metadata.yaml"),
        metadata_yaml("bag_0.mcap", "mcap", &messages),
    )
    .expect("saved");
    let rrd = folder.join("bag.rrd");
    let output = pushdrag(&[
        "record",
        "--cloud",
        &bag.to_string_lossy(),
        "-o",
        &rrd.to_string_lossy(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let chunks = chunks_of(decode_file(&rrd));
    let translations: Vec<Vec<rerun::components::Translation3D>> = values(
        &chunks["camera"],
        rerun::Transform3D::descriptor_translation(),
    );
    assert_eq!(translations.len(), 2, "one pose a frame");
    // camera_link is 0.1 m ahead of base_link and 0.2 m up: ahead is +y in the RoI frame.
    let at = translations[0][0].0;
    assert!(
        (at.x()).abs() < 1e-6 && (at.y() - 0.1).abs() < 1e-6 && (at.z() - 0.2).abs() < 1e-6,
        "{at:?}"
    );
    let pinholes: Vec<Vec<rerun::components::PinholeProjection>> = values(
        &chunks["camera/image"],
        rerun::Pinhole::descriptor_image_from_camera(),
    );
    // Column-major: fx first, cx and cy in the third column.
    let projection = pinholes[0][0].0.0;
    assert_eq!(
        (projection[0], projection[6], projection[7]),
        (6.0, 3.5, 2.5)
    );
    let positions: Vec<Vec<rerun::components::Position3D>> =
        values(&chunks["cloud"], rerun::Points3D::descriptor_positions());
    // 48 pixels, every 7th without depth; the cloud lies ahead of the camera (+y).
    assert_eq!(positions[0].len(), 48 - 7);
    assert!(
        positions[0].iter().all(|p| p.y() > 0.35),
        "ahead of the robot"
    );
    // Each frame sits on `ros_time` at its header stamp, and on `frame` at its index.
    let bag_stamps: Vec<i64> = pushdrag::formats::bag::OpenBag::open(&bag, None, &mut |_| {})
        .expect("opens")
        .frames()
        .iter()
        .map(|frame| frame.stamp_ns as i64)
        .collect();
    assert_eq!(bag_stamps.len(), 2);
    for entity in ["camera", "cloud"] {
        let times_on = |timeline: &'static str| {
            let mut times: Vec<i64> = chunks[entity]
                .iter()
                .filter_map(|chunk| {
                    chunk
                        .timelines()
                        .get(&rerun::TimelineName::from(timeline))
                        .map(|column| column.times_raw().to_vec())
                })
                .flatten()
                .collect();
            times.sort_unstable();
            times.dedup();
            times
        };
        assert_eq!(times_on("ros_time"), bag_stamps, "{entity}");
        assert_eq!(times_on("frame"), [0, 1], "{entity}");
    }
    // The decisions over time: one value a frame of each series, on ros_time.
    let entities: Vec<&String> = chunks.keys().collect();
    for series in ["horizontal", "vertical", "drag", "n_h", "occupied/layer4"] {
        let path = format!("series/1/{series}");
        let scalars: Vec<Vec<rerun::components::Scalar>> = values(
            chunks
                .get(&path)
                .unwrap_or_else(|| panic!("{path} in {entities:?}")),
            rerun::Scalars::descriptor_scalars(),
        );
        assert_eq!(scalars.len(), 2, "{path}");
    }
    // The camera's view: the colour image under the pinhole, the blocks projected onto it.
    let images: Vec<Vec<rerun::components::ImageFormat>> = values(
        &chunks["camera/image/colour"],
        rerun::Image::descriptor_format(),
    );
    assert_eq!(images.len(), 2, "an image a frame");
    assert_eq!((images[0][0].width, images[0][0].height), (8, 6));
    // And the depth image, in millimetres along the optical axis as the bag has it (every
    // 7th pixel without a return).
    let depth_formats: Vec<Vec<rerun::components::ImageFormat>> = values(
        &chunks["camera/image/depth"],
        rerun::DepthImage::descriptor_format(),
    );
    assert_eq!(depth_formats.len(), 2, "a depth image a frame");
    assert_eq!(
        (depth_formats[0][0].width, depth_formats[0][0].height),
        (8, 6)
    );
    let depth_buffers: Vec<Vec<rerun::components::ImageBuffer>> = values(
        &chunks["camera/image/depth"],
        rerun::DepthImage::descriptor_buffer(),
    );
    let depth_mm: Vec<u16> = depth_buffers[0][0]
        .0
        .chunks_exact(2)
        .map(|pair| u16::from_le_bytes([pair[0], pair[1]]))
        .collect();
    let written: Vec<u16> = (0..48u16)
        .map(|i| if i % 7 == 0 { 0 } else { 300 + i })
        .collect();
    assert_eq!(depth_mm, written);
    let strips: Vec<Vec<rerun::components::LineStrip2D>> = values(
        &chunks["camera/image/targets/1/blocks"],
        rerun::LineStrips2D::descriptor_strips(),
    );
    let fruit: Vec<Vec<rerun::components::LineStrip2D>> = values(
        &chunks["camera/image/targets/1/fruit"],
        rerun::LineStrips2D::descriptor_strips(),
    );
    assert_eq!(
        fruit[0].len(),
        12,
        "the fruit box's 12 edges, all in front of the camera"
    );
    assert!(!strips[0].is_empty());
}

/// A bag with the gripper's frame on /tf: `record --gripper-frame` logs the arm's executed
/// path beside the plan, and each decision document gives the largest deviation per stage
/// (the generated arm strays 3 mm from the plan in the middle of stage 2 only).
#[test]
fn the_arms_executed_path_is_recorded_with_its_deviation_per_stage() {
    let folder = scratch("recording-executed-path");
    let session = folder.join("session");
    common::synth_session_with_arm(&session);
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(session.join("truth.json")).expect("truth"))
            .expect("JSON");
    assert_eq!(truth["gripper"]["frame"], "gripper_link");
    let rrd = folder.join("executed.rrd");
    let bag = session.join("bag").to_string_lossy().into_owned();
    let output = pushdrag(&[
        "record",
        "--cloud",
        &bag,
        "--gripper-frame",
        "gripper_link",
        "-o",
        &rrd.to_string_lossy(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let chunks = chunks_of(decode_file(&rrd));
    let strips: Vec<Vec<rerun::components::LineStrip3D>> = values(
        &chunks["arm/executed"],
        rerun::LineStrips3D::descriptor_strips(),
    );
    assert!(
        strips[0][0].0.len() > 20,
        "a sample every 20 ms of the pick"
    );
    let gripper_times: usize = chunks["arm/gripper"]
        .iter()
        .filter_map(|chunk| {
            chunk
                .timelines()
                .get(&rerun::TimelineName::from("ros_time"))
        })
        .map(|column| column.times_raw().len())
        .sum();
    assert_eq!(
        gripper_times,
        strips[0][0].0.len(),
        "one pose per sample on ros_time"
    );
    let documents: Vec<Vec<rerun::components::Text>> = values(
        &chunks["targets/1/decision"],
        rerun::TextDocument::descriptor_text(),
    );
    let document = documents
        .last()
        .and_then(|d| d.first())
        .expect("a document")
        .as_str();
    assert!(document.contains("## Executed path"), "{document}");
    let deviation_of = |stage: &str| -> f64 {
        let line = document
            .lines()
            .find(|line| line.starts_with(&format!("- {stage}:")))
            .unwrap_or_else(|| panic!("{stage} in {document}"));
        line.rsplit(": ")
            .next()
            .and_then(|text| text.strip_suffix(" mm"))
            .and_then(|text| text.parse().ok())
            .unwrap_or_else(|| panic!("a distance in {line}"))
    };
    // The arm follows the plan of the generator's truth; the recorded plan is made from the
    // decoded bag, whose fruit centre lies within a millimetre of it (0.2 mm here).
    let stray = deviation_of("stage 2 vertical");
    assert!((stray - 3.0).abs() < 0.5, "stage 2 strays 3 mm: {stray}");
    for stage in ["stage 1 horizontal", "stage 3 drag"] {
        let deviation = deviation_of(stage);
        assert!(deviation < 0.5, "{stage} follows the plan: {deviation}");
    }
    // The session synth wrote names the gripper frame: `record SESSION` logs the same path.
    let session_toml = std::fs::read_to_string(session.join("session.toml")).expect("session.toml");
    assert!(
        session_toml.contains("gripper_frame = \"gripper_link\""),
        "{session_toml}"
    );
    let from_session = folder.join("from-session.rrd");
    let output = pushdrag(&[
        "record",
        &session.to_string_lossy(),
        "-o",
        &from_session.to_string_lossy(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let session_chunks = chunks_of(decode_file(&from_session));
    let session_strips: Vec<Vec<rerun::components::LineStrip3D>> = values(
        &session_chunks["arm/executed"],
        rerun::LineStrips3D::descriptor_strips(),
    );
    assert_eq!(
        session_strips, strips,
        "the session's gripper_frame, the same path"
    );
    // A session's gripper frame that is not on /tf is refused naming session.toml's key.
    std::fs::write(
        session.join("session.toml"),
        session_toml.replace(
            "gripper_frame = \"gripper_link\"",
            "gripper_frame = \"tool0\"",
        ),
    )
    .expect("write");
    let wrong = pushdrag(&[
        "record",
        &session.to_string_lossy(),
        "-o",
        &folder.join("wrong.rrd").to_string_lossy(),
    ]);
    assert_eq!(wrong.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&wrong.stderr);
    assert!(
        stderr.starts_with(&format!(
            "error: {}: gripper_frame: the gripper frame tool0 does not move on /tf",
            session.join("session.toml").display()
        )) && stderr.lines().count() == 1,
        "{stderr}"
    );
    // A frame that is not on /tf is refused with the tree.
    let missing = pushdrag(&[
        "record",
        "--cloud",
        &bag,
        "--gripper-frame",
        "tool0",
        "-o",
        &folder.join("missing.rrd").to_string_lossy(),
    ]);
    assert_eq!(missing.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(
        stderr.starts_with(&format!(
            "error: {bag}: --gripper-frame: the gripper frame tool0 does not move on /tf"
        )) && stderr.lines().count() == 1,
        "{stderr}"
    );
}
