//! The live frame source without DDS: a recorded bag's messages pushed into `LiveFrames` in
//! their log order, as a graph would deliver them, make the frames the bag itself makes,
//! placed through the same TF (`/tf_static` only, as realsense2_camera publishes it), with
//! the same notes.

mod common;

use pushdrag::formats::bag::OpenBag;
use pushdrag::input::{Input, OpenOptions, bag_input};
use pushdrag::live::{LiveFrames, LiveMessage, MessageKind, TopicQos};
use std::path::{Path, PathBuf};

/// Every message of an MCAP, as the graph would have sent them (arrival = log time).
fn messages_of(mcap_path: &Path) -> Vec<LiveMessage> {
    let bytes = std::fs::read(mcap_path).expect("the bag reads");
    mcap::MessageStream::new(&bytes)
        .expect("an MCAP")
        .map(|message| {
            let message = message.expect("a message");
            let topic = message.channel.topic.clone();
            let schema = message
                .channel
                .schema
                .as_ref()
                .map(|schema| schema.name.clone())
                .unwrap_or_default();
            let qos = TopicQos::of(
                &topic,
                MessageKind::of(&schema).unwrap_or(MessageKind::Image),
            );
            LiveMessage {
                topic,
                schema,
                data: message.data.into_owned().into(),
                received_ns: message.log_time,
                qos,
            }
        })
        .collect()
}

/// The frames live makes of `messages`, each as an input (as `pushdrag live` opens it). Every
/// topic is found by discovery before the first message arrives, and the source is asked for
/// a ready frame every 2 ms, as `pushdrag live`'s loop does.
fn live_inputs(messages: Vec<LiveMessage>, options: &OpenOptions) -> Vec<(usize, Input)> {
    let mut frames = LiveFrames::new();
    let mut inputs = Vec::new();
    let label = PathBuf::from("ros2:0");
    let first_ns = messages.first().map_or(0, |m| m.received_ns);
    for message in &messages {
        frames.found_topic(&message.topic, &message.schema, first_ns);
    }
    let mut last_ns = first_ns;
    for message in messages {
        while last_ns + 2_000_000 < message.received_ns {
            last_ns += 2_000_000;
            while let Some(ready) = frames.next_ready(last_ns) {
                inputs.push((ready.number, bag_input(ready.bag, &label, options)));
            }
        }
        last_ns = message.received_ns;
        frames.push(message);
        while let Some(ready) = frames.next_ready(last_ns) {
            inputs.push((ready.number, bag_input(ready.bag, &label, options)));
        }
    }
    while let Some(ready) = frames.next_ready(last_ns.saturating_add(10_000_000_000)) {
        inputs.push((ready.number, bag_input(ready.bag, &label, options)));
    }
    let notes = frames.take_notes();
    assert!(notes.is_empty(), "live's notes: {notes:?}");
    inputs
}

/// Positions bit for bit (NaN where there was no depth equals NaN).
fn bits(positions: &[[f32; 3]]) -> Vec<[u32; 3]> {
    positions
        .iter()
        .map(|p| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()])
        .collect()
}

fn options() -> OpenOptions {
    OpenOptions {
        detection_tolerance: Some(std::time::Duration::from_millis(50)),
        ..OpenOptions::default()
    }
}

/// Each live frame is placed and noted as the bag's own frame of the same number.
fn assert_live_frames_are_the_bags(bag_folder: &Path, messages: &[LiveMessage], frames: usize) {
    let options = options();
    let recorded =
        pushdrag::input::open_input_with(bag_folder, &options).expect("the recorded bag opens");
    let live = live_inputs(messages.to_vec(), &options);
    assert_eq!(live.len(), frames, "one live frame per recorded frame");
    for (number, input) in &live {
        assert_eq!(input.notes, recorded.notes, "frame {number}: the notes");
        let live_frame = input.frame(0).expect("the live frame decodes");
        let recorded_frame = recorded.frame(*number).expect("the bag's frame decodes");
        let (live_cloud, recorded_cloud) = (&live_frame.cloud_in_roi, &recorded_frame.cloud_in_roi);
        assert!(
            bits(&live_cloud.positions) == bits(&recorded_cloud.positions)
                && live_cloud.colours == recorded_cloud.colours
                && (
                    live_cloud.organized,
                    &live_cloud.frame_id,
                    live_cloud.timestamp_ns
                ) == (
                    recorded_cloud.organized,
                    &recorded_cloud.frame_id,
                    recorded_cloud.timestamp_ns
                ),
            "frame {number}: the cloud in the RoI frame differs (first points {:?} against {:?})",
            live_cloud.positions.iter().find(|p| p[0].is_finite()),
            recorded_cloud.positions.iter().find(|p| p[0].is_finite()),
        );
        assert_eq!(
            live_frame.notes, recorded_frame.notes,
            "frame {number}: the frame's notes"
        );
    }
}

/// `messages` with every `/tf_static` message arriving `late_ns` after the last of the
/// others: a transient-local reader's history comes after its match, while the camera's
/// best-effort images flow at once.
fn tf_static_late(messages: Vec<LiveMessage>, late_ns: u64) -> Vec<LiveMessage> {
    let (mut statics, mut others): (Vec<_>, Vec<_>) =
        messages.into_iter().partition(|m| m.topic == "/tf_static");
    let last_ns = others.last().map_or(0, |m| m.received_ns);
    for message in &mut statics {
        message.received_ns = last_ns + late_ns;
    }
    others.extend(statics);
    others
}

#[test]
fn a_generated_image_bag_with_only_tf_static_is_placed_through_tf_live() {
    let out = common::scratch("live_frames_tf_static");
    let session = out.join("session");
    common::pushdrag_stdout(&[
        "synth",
        "--scenario",
        "fig4a-single-push",
        "--image-bag",
        "mcap",
        "--frames",
        "2",
        "--out",
        &session.to_string_lossy(),
    ]);
    let bag_folder = session.join("bag");
    let mcap_path = std::fs::read_dir(&bag_folder)
        .expect("the bag folder")
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .find(|path| path.extension().is_some_and(|e| e == "mcap"))
        .expect("an MCAP in the bag folder");
    let opened = OpenBag::open(&bag_folder, None, &mut |_| {}).expect("opens");
    assert!(!opened.tf.is_empty(), "the generated bag has TF");
    assert_live_frames_are_the_bags(&bag_folder, &messages_of(&mcap_path), 2);
    // /tf_static 200 ms after the frames: they wait for it (it was found, and is silent).
    let late = tf_static_late(messages_of(&mcap_path), 200_000_000);
    assert_live_frames_are_the_bags(&bag_folder, &late, 2);
}

#[test]
#[ignore = "needs PUSHDRAG_INTEROP_DATA (../shared/data); run with --ignored"]
fn a_real_realsense_bag_is_placed_through_its_tf_static_live() {
    let data = std::env::var_os("PUSHDRAG_INTEROP_DATA")
        .expect("set PUSHDRAG_INTEROP_DATA to the shared data folder (../shared/data)");
    let bag_folder = Path::new(&data).join("realsense_ros/d435_drag_mcap");
    let messages = messages_of(&bag_folder.join("d435_drag_mcap.mcap"));
    assert_live_frames_are_the_bags(&bag_folder, &messages, 2);
    assert_live_frames_are_the_bags(&bag_folder, &tf_static_late(messages, 200_000_000), 2);
}
