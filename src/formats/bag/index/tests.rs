use super::part::{MESSAGE_BYTES, Meter, PartIndex};
use super::walk::Memory;
use super::{ChunkRef, Container};
use crate::formats::bag::frames::FRAME_BYTES;
use crate::formats::bag::records::ChannelInfo;
use crate::formats::budget::Budget;

const MIB: u64 = 1024 * 1024;
const GIB: u64 = 1024 * MIB;

fn channel(topic: &str, schema: &str) -> ChannelInfo {
    ChannelInfo {
        topic: topic.to_owned(),
        schema: schema.to_owned(),
        encoding: "cdr".to_owned(),
        schema_record: None,
    }
}

fn read_by_pushdrag(channel: &ChannelInfo) -> bool {
    !channel.schema.starts_with("sensor_msgs/msg/Imu")
}

/// An hour at 30 fps of a RealSense bag as rosbag2 records it (aligned depth, colour, their
/// two camera_infos, detections, TF at 100 Hz and an IMU at 200 Hz, in compressed chunks of
/// one frame each, 40 GiB of files inflating 3 times) is indexed within the default budget:
/// each message's entry is made as the walk makes it, its bytes a borrowed stand-in.
#[test]
fn an_hour_of_frames_at_30_fps_is_indexed_within_the_default_budget() {
    let budget = Budget::default();
    let mut meter = Meter::new(budget, 40 * GIB);
    let mut walked = PartIndex::new(0, &mut meter, read_by_pushdrag);
    let channels = [
        (
            "/camera/aligned_depth_to_color/image_raw",
            "sensor_msgs/msg/Image",
            30,
            614_400,
        ),
        (
            "/camera/color/image_raw",
            "sensor_msgs/msg/Image",
            30,
            921_600,
        ),
        (
            "/camera/aligned_depth_to_color/camera_info",
            "sensor_msgs/msg/CameraInfo",
            30,
            400,
        ),
        (
            "/camera/color/camera_info",
            "sensor_msgs/msg/CameraInfo",
            30,
            400,
        ),
        ("/detections", "vision_msgs/msg/Detection3DArray", 30, 300),
        ("/tf", "tf2_msgs/msg/TFMessage", 100, 200),
        ("/camera/imu", "sensor_msgs/msg/Imu", 200, 300),
    ];
    for (id, (topic, schema, _, _)) in channels.iter().enumerate() {
        walked
            .add_channel(id as u32, channel(topic, schema))
            .expect("a channel");
    }
    let frame_bytes = vec![0u8; 1 << 20];
    let chunk_bytes = Memory(&frame_bytes);
    let seconds = 3600u64;
    for second in 0..seconds {
        for (id, (_, _, rate, length)) in channels.iter().enumerate() {
            for tick in 0..*rate {
                let log_time = second * 1_000_000_000 + tick * 1_000_000_000 / rate;
                // The frames lie in chunks of their own; the small messages beside them.
                let chunk = if *length > 100_000 {
                    let size = *length as u64 + 64;
                    walked
                        .meter
                        .charge_chunk(size / 3, size)
                        .expect("a frame's chunk");
                    walked
                        .add_chunk(ChunkRef {
                            part: 0,
                            offset: 0,
                            length: size / 3,
                            size,
                            compression: "zstd".to_owned(),
                            container: Container::Mcap,
                        })
                        .expect("a chunk")
                } else {
                    0
                };
                walked
                    .add_message(
                        &chunk_bytes,
                        id as u32,
                        log_time,
                        Some(chunk),
                        (0, *length as u64),
                    )
                    .expect("within the budget");
            }
        }
    }
    let kept_places = walked.messages.len() as u64;
    assert_eq!(kept_places, seconds * (30 * 5 + 100));
    assert_eq!(walked.counts[&6], seconds * 200, "the IMU is counted");
    // The depth frames listed, as opening charges them.
    let frames = seconds * 30;
    walked
        .meter
        .charge(frames * FRAME_BYTES, "listing the frames")
        .expect("within the budget");
    // 900,000 messages at MESSAGE_BYTES and 108,000 frames at FRAME_BYTES: 430 MB of the
    // 671 MB, beside the room of two chunks (134 MB) and what was kept (at most 67 MB).
    assert!(kept_places * MESSAGE_BYTES + frames * FRAME_BYTES < 430_000_000);
}

/// The same messages with a budget of 64 MiB are refused, in one line naming it.
#[test]
fn a_bag_past_its_budget_is_refused_naming_it() {
    let mut meter = Meter::new(Budget { bytes: 64 * MIB }, 1 << 20);
    let mut walked = PartIndex::new(0, &mut meter, read_by_pushdrag);
    walked
        .add_channel(
            0,
            channel("/camera/color/image_raw", "sensor_msgs/msg/Image"),
        )
        .expect("a channel");
    walked
        .add_channel(1, channel("/camera/imu", "sensor_msgs/msg/Imu"))
        .expect("a channel");
    let bytes = [0u8; 16];
    for number in 0..10_000_000u64 {
        walked
            .add_message(&Memory(&bytes), 1, number, None, (0, 16))
            .expect("an unread channel's messages are only counted");
    }
    let refused = (0..10_000_000u64)
        .map(|number| walked.add_message(&Memory(&bytes), 0, number, Some(0), (0, 16)))
        .find_map(Result::err)
        .expect("refused");
    assert!(
        refused.message.contains("budget of 64 MiB")
            && refused.message.contains("PUSHDRAG_BAG_BUDGET"),
        "{}",
        refused.message
    );
    // The kept bytes stopped at a tenth of the budget.
    assert!(walked.kept.len() as u64 * 80 <= 64 * MIB / 10 + 80);
}

/// Compressed chunks together inflating past a quarter of the budget and 32 times the file
/// are refused,
/// though each is under the limit of one chunk.
#[test]
fn chunks_inflating_past_the_bag_budget_are_refused() {
    let mut meter = Meter::new(Budget { bytes: 640 * MIB }, 100_000);
    let refused = (0..1000)
        .map(|_| meter.charge_chunk(1000, 32 * MIB))
        .position(|charged| charged.is_err())
        .expect("refused");
    assert_eq!(refused, 5, "160 MiB + 3.2 MB hold 5 chunks of 32 MiB");
    let mut meter = Meter::new(Budget { bytes: 640 * MIB }, 100_000);
    let one_chunk = meter
        .charge_chunk(1000, 65 * MIB)
        .expect_err("a chunk past a tenth");
    assert!(
        one_chunk.message.contains("budget"),
        "{}",
        one_chunk.message
    );
}
