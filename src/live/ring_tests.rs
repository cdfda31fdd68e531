//! The ring: what it keeps, what it lets go, and the bags it writes.

use super::*;
use crate::formats::bag::OpenBag;
use crate::formats::bag::image_writer::{
    CAMERA_INFO, IMAGE, TF_MESSAGE, encode_camera_info, encode_image,
};
use crate::live::{MessageKind, TopicQos};
use crate::perception::deproject::Intrinsics;

const SECOND: u64 = 1_000_000_000;
const DEPTH: &str = "/camera/camera/depth/image_rect_raw";
const DEPTH_INFO: &str = "/camera/camera/depth/camera_info";

fn message(topic: &str, schema: &str, data: Vec<u8>, received_ns: u64) -> LiveMessage {
    let kind = MessageKind::of(schema).expect("a frame type");
    LiveMessage {
        topic: topic.to_owned(),
        schema: schema.to_owned(),
        data: data.into(),
        received_ns,
        qos: TopicQos::of(topic, kind),
    }
}

fn depth_image(stamp_ns: u64) -> Vec<u8> {
    let pixels: Vec<u8> = (0..48u16).flat_map(|i| (400 + i).to_le_bytes()).collect();
    encode_image(stamp_ns, "cam", 8, 6, "16UC1", 16, &pixels, true)
}

fn camera_info(stamp_ns: u64) -> Vec<u8> {
    let intrinsics = Intrinsics {
        fx: 6.0,
        fy: 6.0,
        cx: 4.0,
        cy: 3.0,
        width: 8,
        height: 6,
    };
    encode_camera_info(stamp_ns, "cam", &intrinsics, true)
}

fn blob(len: usize, at: u64) -> LiveMessage {
    message(DEPTH, IMAGE, vec![1; len], at)
}

#[test]
fn messages_older_than_the_time_kept_go_first() {
    let mut ring = MessageRing::new(Duration::from_secs(2), usize::MAX);
    for second in 0..5 {
        ring.push(&blob(10, second * SECOND));
    }
    // Kept: those within 2 s of the newest (at 4 s): 2, 3, 4.
    assert_eq!(ring.len(), 3);
    assert_eq!(ring.span(), Some((2 * SECOND, 4 * SECOND)));
    assert_eq!(ring.held_bytes(), 30);
    assert_eq!(ring.over_budget(), 0);
}

#[test]
fn the_byte_budget_is_never_passed_and_what_it_cost_is_counted() {
    let mut ring = MessageRing::new(Duration::from_secs(60), 1000);
    for n in 0..100 {
        ring.push(&blob(300, n));
        assert!(ring.held_bytes() <= 1000, "{}", ring.held_bytes());
    }
    assert_eq!(ring.len(), 3);
    assert_eq!(ring.over_budget(), 97);
    assert_eq!(ring.budget_bytes(), 1000);
}

#[test]
fn the_ring_shares_the_bytes_it_was_given() {
    let mut ring = MessageRing::new(Duration::from_secs(60), usize::MAX);
    let message = blob(1000, 1);
    ring.push(&message);
    assert_eq!(std::sync::Arc::strong_count(&message.data), 2);
}

#[test]
fn static_transforms_are_kept_whatever_their_age() {
    let mut ring = MessageRing::new(Duration::from_secs(1), usize::MAX);
    ring.push(&message(
        "/tf_static",
        TF_MESSAGE,
        vec![0, 1, 0, 0, 0, 0, 0, 0],
        0,
    ));
    for second in 1..10 {
        ring.push(&blob(10, second * SECOND));
    }
    let kept: Vec<&str> = ring.since(0).iter().map(|m| &*m.topic).collect();
    assert_eq!(kept, ["/tf_static", DEPTH, DEPTH]);
    // Even when only the last second is asked for.
    assert_eq!(ring.since(9 * SECOND).len(), 2);
}

#[test]
fn a_snapshot_opens_as_a_bag_of_every_frame_held() {
    let mut ring = MessageRing::new(Duration::from_secs(60), usize::MAX);
    for n in 0..3 {
        let at = SECOND + n * SECOND / 30;
        ring.push(&message(DEPTH_INFO, CAMERA_INFO, camera_info(at), at));
        ring.push(&message(DEPTH, IMAGE, depth_image(at), at));
    }
    let bag = OpenBag::from_bytes(ring.snapshot_mcap(0).expect("a snapshot"), None)
        .expect("opens as a bag");
    assert_eq!(bag.cloud_topic, DEPTH);
    assert_eq!(bag.frames().len(), 3);
    // Since the second frame's arrival: two frames.
    let later = ring
        .snapshot_mcap(SECOND + SECOND / 30)
        .expect("a snapshot");
    assert_eq!(
        OpenBag::from_bytes(later.as_slice(), None)
            .expect("opens")
            .frames()
            .len(),
        2
    );
}

#[test]
fn a_saved_bag_is_a_rosbag2_folder_with_the_messages_byte_for_byte() {
    let scratch = std::env::temp_dir().join(format!("pushdrag-ring-{}", std::process::id()));
    std::fs::remove_dir_all(&scratch).ok();
    std::fs::create_dir_all(&scratch).expect("scratch");
    let mut ring = MessageRing::new(Duration::from_secs(60), usize::MAX);
    let image = depth_image(SECOND);
    ring.push(&message(
        DEPTH_INFO,
        CAMERA_INFO,
        camera_info(SECOND),
        SECOND,
    ));
    ring.push(&message(DEPTH, IMAGE, image.clone(), SECOND));
    let dir = scratch.join("last_minute");
    let saved = ring.save_rosbag2(0, &dir).expect("saved");
    assert_eq!((saved.messages, saved.topics), (2, 2));
    let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).expect("metadata.yaml");
    assert!(yaml.contains("version: 9"), "{yaml}");
    assert!(
        yaml.contains("relative_file_paths:\n    - \"last_minute_0.mcap\""),
        "{yaml}"
    );
    assert!(yaml.contains("reliability: best_effort"), "{yaml}");
    let mcap = std::fs::read(dir.join("last_minute_0.mcap")).expect("the MCAP file");
    let bag = OpenBag::from_bytes(mcap.as_slice(), None).expect("opens");
    assert_eq!(bag.frames().len(), 1);
    let stored: Vec<Vec<u8>> = mcap::MessageStream::new(&mcap)
        .expect("an MCAP")
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == DEPTH)
        .map(|m| m.data.into_owned())
        .collect();
    assert_eq!(stored, [image]);
    // Never into a folder that is there: what is in it stays as it was.
    let error = ring.save_rosbag2(0, &dir).expect_err("refused");
    assert!(matches!(error, SaveError::Exists(_)), "{error}");
    assert_eq!(
        std::fs::read(dir.join("last_minute_0.mcap")).expect("still there"),
        mcap
    );
    // No temporary folder is left beside it.
    let names: Vec<String> = std::fs::read_dir(&scratch)
        .expect("listing")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["last_minute"]);
    std::fs::remove_dir_all(&scratch).ok();
}
