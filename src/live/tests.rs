//! The live names and the frame source, fed messages the tests make.

use super::source::{HELD_BUDGET, MESSAGE_LIMIT, SETTLE_NS, SILENT_TOPIC_NS};
use super::*;
use crate::formats::bag::OpenBag;
use crate::formats::bag::image_writer::{
    CAMERA_INFO, IMAGE, MessageToWrite, encode_camera_info, encode_image, write_mcap,
};
use crate::perception::deproject::Intrinsics;

const DEPTH: &str = "/camera/camera/aligned_depth_to_color/image_raw";
const DEPTH_INFO: &str = "/camera/camera/aligned_depth_to_color/camera_info";
const COLOUR: &str = "/camera/camera/color/image_raw";

fn intrinsics() -> Intrinsics {
    Intrinsics {
        fx: 6.0,
        fy: 6.0,
        cx: 4.0,
        cy: 3.0,
        width: 8,
        height: 6,
    }
}

fn depth_image(stamp_ns: u64) -> Vec<u8> {
    let pixels: Vec<u8> = (0..48u16).flat_map(|i| (400 + i).to_le_bytes()).collect();
    encode_image(stamp_ns, "cam", 8, 6, "16UC1", 16, &pixels, true)
}

fn message(topic: &str, schema: &str, data: Vec<u8>, received_ns: u64) -> LiveMessage {
    let qos = MessageKind::of(schema).map_or(
        TopicQos {
            reliable: false,
            transient_local: false,
            depth: 5,
        },
        |kind| TopicQos::of(topic, kind),
    );
    LiveMessage {
        topic: topic.to_owned(),
        schema: schema.to_owned(),
        data: data.into(),
        received_ns,
        qos,
    }
}

/// A camera_info, then a depth image at `stamp_ns`, as a graph sends them.
fn camera_messages(stamp_ns: u64) -> Vec<LiveMessage> {
    vec![
        message(
            DEPTH_INFO,
            CAMERA_INFO,
            encode_camera_info(stamp_ns, "cam", &intrinsics(), true),
            stamp_ns,
        ),
        message(DEPTH, IMAGE, depth_image(stamp_ns), stamp_ns),
    ]
}

#[test]
fn a_live_frame_is_the_frame_a_bag_of_the_same_messages_gives() {
    let mut frames = LiveFrames::new();
    let messages = camera_messages(1_000_000_000);
    for message in messages.clone() {
        frames.push(message);
    }
    let ready = frames.next_ready(1_000_000_000).expect("a frame is ready");
    assert_eq!((ready.number, ready.stamp_ns), (0, 1_000_000_000));
    let live_frame = ready.bag.frame(0, None).expect("decodes");
    let bag_frame = recorded(&messages).frame(0, None).expect("decodes");
    assert_eq!(live_frame.cloud, bag_frame.cloud);
    assert_eq!(live_frame.intrinsics, bag_frame.intrinsics);
    assert!(frames.next_ready(u64::MAX).is_none(), "each frame once");
}

/// A colour image of the depth image's size, every pixel `shade`.
fn colour_image(stamp_ns: u64, shade: u8) -> Vec<u8> {
    let pixels = vec![shade; 8 * 6 * 3];
    encode_image(stamp_ns, "cam", 8, 6, "rgb8", 24, &pixels, true)
}

/// A recorded bag of `messages` (images and camera_infos), as a bag file holds them.
fn recorded(messages: &[LiveMessage]) -> OpenBag {
    let bag: Vec<MessageToWrite> = messages
        .iter()
        .map(|m| MessageToWrite {
            topic: m.topic.clone(),
            schema: if m.schema == IMAGE {
                IMAGE
            } else {
                CAMERA_INFO
            },
            time_ns: m.received_ns,
            data: m.data.to_vec(),
        })
        .collect();
    OpenBag::from_bytes(write_mcap(&bag).expect("a bag"), None).expect("opens")
}

fn colour_messages_in(bag: &OpenBag) -> u64 {
    bag.topics
        .iter()
        .find(|t| t.topic == COLOUR)
        .map_or(0, |t| t.messages)
}

#[test]
fn a_frame_takes_the_colour_images_a_bag_could_pick_and_is_coloured_as_the_bag_is() {
    let stamp_ns: u64 = 2_000_000_000;
    // A ring of colour images around the depth stamp: two within the 20 ms match window
    // (8 ms before, 15 ms after: the nearer is picked), the others up to 200 ms away.
    let mut messages = Vec::new();
    for (offset_ms, shade) in [(-200i64, 10u8), (-100, 20), (-41, 30), (-8, 40), (15, 50)] {
        let at = stamp_ns.saturating_add_signed(offset_ms * 1_000_000);
        messages.push(message(COLOUR, IMAGE, colour_image(at, shade), at));
    }
    messages.extend(camera_messages(stamp_ns));
    let mut frames = LiveFrames::new();
    for message in messages.clone() {
        frames.push(message);
    }
    let ready = frames
        .next_ready(stamp_ns + SETTLE_NS)
        .expect("a frame is ready");
    assert_eq!(
        colour_messages_in(&ready.bag),
        2,
        "only the images within the window"
    );
    let live_frame = ready.bag.frame(0, None).expect("decodes");
    let bag_frame = recorded(&messages).frame(0, None).expect("decodes");
    assert_eq!(live_frame.cloud, bag_frame.cloud);
    assert_eq!(ready.bag.notes, recorded(&messages).notes);
    let colours = live_frame.cloud.colours.as_ref().expect("coloured");
    assert!(
        colours.iter().all(|c| *c == [40, 40, 40]),
        "coloured from the nearest image"
    );

    // No image within the window, the nearest 300 ms away (farther than the 200 ms every
    // image was taken from before): it still goes with the frame, so the frame has no colour
    // for the reason a recording gives, and only it is copied.
    let far_ns: u64 = 3_000_000_000;
    let at = far_ns - 300_000_000;
    let mut messages = vec![
        message(
            COLOUR,
            IMAGE,
            colour_image(at - 100_000_000, 70),
            at - 100_000_000,
        ),
        message(COLOUR, IMAGE, colour_image(at, 60), at),
    ];
    messages.extend(camera_messages(far_ns));
    let mut frames = LiveFrames::new();
    for message in messages.clone() {
        frames.push(message);
    }
    let ready = frames
        .next_ready(far_ns + SETTLE_NS)
        .expect("a frame is ready");
    assert_eq!(colour_messages_in(&ready.bag), 1);
    let whole = recorded(&messages);
    let live_frame = ready.bag.frame(0, None).expect("decodes");
    let bag_frame = whole.frame(0, None).expect("decodes");
    assert_eq!(live_frame.cloud, bag_frame.cloud);
    assert!(
        live_frame.cloud.colours.is_none(),
        "no image within the window"
    );
    assert_eq!(ready.bag.notes, whole.notes);
    assert_eq!(ready.bag.cameras, whole.cameras);
}

#[test]
fn a_frame_waits_for_its_colour_image_until_the_settle_time() {
    let mut frames = LiveFrames::new();
    frames.found_topic(COLOUR, IMAGE, 5_000_000_000);
    for message in camera_messages(5_000_000_000) {
        frames.push(message);
    }
    // The colour topic is known and has sent nothing yet: the frame waits for it, past the
    // settle time while the topic was found only just now (the graph is being joined)...
    assert!(frames.next_ready(5_000_000_000).is_none());
    assert!(frames.next_ready(5_000_000_000 + SETTLE_NS).is_none());
    // ...but not once the topic has been silent for longer.
    assert!(frames.next_ready(5_000_000_000 + SILENT_TOPIC_NS).is_some());
}

#[test]
fn a_colour_topic_silent_since_long_ago_is_not_waited_for() {
    let mut frames = LiveFrames::new();
    frames.found_topic(COLOUR, IMAGE, 1_000_000_000);
    for message in camera_messages(5_000_000_000) {
        frames.push(message);
    }
    assert!(frames.next_ready(5_000_000_000).is_some());
}

#[test]
fn when_planning_is_behind_the_newest_frame_wins_and_the_rest_are_counted() {
    let mut frames = LiveFrames::new();
    for stamp_ns in [1_000_000_000, 1_033_000_000, 1_066_000_000] {
        for message in camera_messages(stamp_ns) {
            frames.push(message);
        }
    }
    let ready = frames.next_ready(2_000_000_000).expect("a frame is ready");
    assert_eq!((ready.number, ready.stamp_ns), (2, 1_066_000_000));
    assert_eq!(frames.counts.dropped, 2);
    assert!(frames.next_ready(3_000_000_000).is_none());
}

#[test]
fn malformed_oversized_and_unknown_messages_are_refused_and_named() {
    let mut frames = LiveFrames::new();
    // A header whose frame_id claims 2 GiB.
    let mut hostile = vec![0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0];
    hostile.extend_from_slice(&0x7fff_ffffu32.to_le_bytes());
    frames.push(message(DEPTH, IMAGE, hostile, 1));
    frames.push(message(DEPTH, IMAGE, vec![0; MESSAGE_LIMIT + 1], 2));
    frames.push(message("/chatter", "std_msgs/msg/String", vec![0; 8], 3));
    frames.push(message(DEPTH, IMAGE, vec![0, 1], 4));
    let notes = frames.take_notes();
    assert_eq!(frames.counts.refused, 4, "{notes:?}");
    assert!(
        notes[0].starts_with(&format!("{DEPTH}: malformed message")),
        "{notes:?}"
    );
    assert!(notes[1].contains("over the 64 MiB limit"), "{notes:?}");
    assert!(
        notes[2].contains("std_msgs/msg/String is not read"),
        "{notes:?}"
    );
    assert_eq!(frames.held_bytes(), 0);
    assert!(frames.next_ready(u64::MAX).is_none());
}

#[test]
fn a_frame_that_cannot_be_made_is_named_and_the_next_still_is() {
    let mut frames = LiveFrames::new();
    // A depth image cut short after its header.
    let mut cut = depth_image(1_000_000_000);
    cut.truncate(40);
    frames.push(message(DEPTH, IMAGE, cut, 1_000_000_000));
    assert!(frames.next_ready(u64::MAX).is_none());
    let notes = frames.take_notes();
    assert!(
        notes
            .iter()
            .any(|n| n.starts_with(&format!("{DEPTH}: frame 0"))),
        "{notes:?}"
    );
    for message in camera_messages(2_000_000_000) {
        frames.push(message);
    }
    let ready = frames.next_ready(u64::MAX).expect("the next frame");
    assert_eq!(ready.number, 1);
}

#[test]
fn held_messages_stay_within_their_rings_and_the_budget() {
    let mut frames = LiveFrames::new();
    let big = encode_image(
        1,
        "colour",
        1024,
        1024,
        "mono8",
        1024,
        &vec![7; 1 << 20],
        true,
    );
    for received_ns in 0..100 {
        frames.push(message(COLOUR, IMAGE, big.clone(), received_ns));
    }
    assert!(
        frames.held_bytes() <= 8 * big.len(),
        "{}",
        frames.held_bytes()
    );
    assert!(frames.held_bytes() <= HELD_BUDGET);
}

#[test]
fn ros_2_names_map_onto_dds_and_back() {
    assert_eq!(dds_topic_name("/tf_static"), "rt/tf_static");
    assert_eq!(
        ros_topic_name("rt/camera/color/image_raw").as_deref(),
        Some("/camera/color/image_raw")
    );
    assert_eq!(ros_topic_name("rq/node/get_parametersRequest"), None);
    assert_eq!(ros_topic_name("rt/"), None);
    assert_eq!(
        ros_type_name("tf2_msgs::msg::dds_::TFMessage_").as_deref(),
        Some("tf2_msgs/msg/TFMessage")
    );
    assert_eq!(ros_type_name("tf2_msgs::msg::TFMessage"), None);
    assert_eq!(ros_type_name("a b::msg::dds_::X_"), None);
    assert_eq!(
        dds_type_name("vision_msgs/msg/Detection3DArray").as_deref(),
        Some("vision_msgs::msg::dds_::Detection3DArray_")
    );
}

#[test]
fn a_namespace_holds_its_own_topics_and_tf() {
    assert!(in_namespace("/robot1/camera/depth", Some("/robot1")));
    assert!(in_namespace("/robot1/camera/depth", Some("robot1/")));
    assert!(!in_namespace("/robot10/camera/depth", Some("/robot1")));
    assert!(in_namespace("/tf_static", Some("/robot1")));
    assert!(in_namespace("/anything", None));
}

#[test]
fn a_camera_info_that_changes_mid_stream_is_named_and_the_new_one_used() {
    let mut frames = LiveFrames::new();
    for message in camera_messages(1_000_000_000) {
        frames.push(message);
    }
    let first = frames.next_ready(1_000_000_000).expect("the first frame");
    let intrinsics_of = |ready: &ReadyFrame| {
        ready
            .bag
            .frame(0, None)
            .expect("decodes")
            .intrinsics
            .expect("intrinsics")
    };
    assert_eq!(intrinsics_of(&first).fx, 6.0);
    assert!(frames.take_notes().is_empty());
    // The driver recalibrated: fx 6 -> 7.
    let recalibrated = Intrinsics {
        fx: 7.0,
        ..intrinsics()
    };
    frames.push(message(
        DEPTH_INFO,
        CAMERA_INFO,
        encode_camera_info(2_000_000_000, "cam", &recalibrated, true),
        2_000_000_000,
    ));
    frames.push(message(
        DEPTH,
        IMAGE,
        depth_image(2_000_000_000),
        2_000_000_000,
    ));
    let notes = frames.take_notes();
    assert!(
        notes.len() == 1
            && notes[0].starts_with(&format!(
                "{DEPTH_INFO}: the camera_info changed mid-stream (8x6 fx 6 "
            ))
            && notes[0].contains("-> 8x6 fx 7 "),
        "{notes:?}"
    );
    let second = frames.next_ready(2_000_000_000).expect("the second frame");
    assert_eq!(intrinsics_of(&second).fx, 7.0, "the camera_info in effect");
}
