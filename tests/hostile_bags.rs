//! Bags and recordings crafted to need far more memory than their size, opened through the
//! real binary under 30 s and 1 GiB of address space: each is refused in one line naming the
//! budget (`PUSHDRAG_BAG_BUDGET`), or opened with the right content.

mod common;

use common::bounded::run_bounded;
use common::scratch;
use pushdrag::formats::bag::encode_point_cloud2;
use pushdrag::model::Cloud;
use std::io::Write;
use std::path::Path;

/// 32 chunks of 32 MiB: 1 GiB of records in all, each chunk under the limit of one.
const CHUNKS: usize = 32;
const CHUNK_BYTES: usize = 32 << 20;

// MCAP, written record by record.

fn mcap_record(op: u8, body: &[u8]) -> Vec<u8> {
    let mut record = vec![op];
    record.extend((body.len() as u64).to_le_bytes());
    record.extend(body);
    record
}

fn mcap_string(text: &str) -> Vec<u8> {
    let mut bytes = (text.len() as u32).to_le_bytes().to_vec();
    bytes.extend(text.as_bytes());
    bytes
}

fn mcap_schema(id: u16, name: &str) -> Vec<u8> {
    let mut body = id.to_le_bytes().to_vec();
    body.extend(mcap_string(name));
    body.extend(mcap_string("ros2msg"));
    body.extend(0u32.to_le_bytes());
    mcap_record(0x03, &body)
}

fn mcap_channel(id: u16, schema: u16, topic: &str) -> Vec<u8> {
    let mut body = id.to_le_bytes().to_vec();
    body.extend(schema.to_le_bytes());
    body.extend(mcap_string(topic));
    body.extend(mcap_string("cdr"));
    body.extend(0u32.to_le_bytes());
    mcap_record(0x04, &body)
}

fn mcap_message(channel: u16, log_time: u64, data: &[u8]) -> Vec<u8> {
    let mut body = channel.to_le_bytes().to_vec();
    body.extend(0u32.to_le_bytes());
    body.extend(log_time.to_le_bytes());
    body.extend(log_time.to_le_bytes());
    body.extend(data);
    mcap_record(0x05, &body)
}

fn mcap_chunk(uncompressed_size: usize, compressed: &[u8]) -> Vec<u8> {
    let mut body = 0u64.to_le_bytes().to_vec();
    body.extend(u64::MAX.to_le_bytes());
    body.extend((uncompressed_size as u64).to_le_bytes());
    body.extend(0u32.to_le_bytes());
    body.extend(mcap_string("zstd"));
    body.extend((compressed.len() as u64).to_le_bytes());
    body.extend(compressed);
    mcap_record(0x06, &body)
}

/// Empty messages on `channel` filling `size` bytes of records.
fn empty_messages(channel: u16, size: usize) -> Vec<u8> {
    let one = mcap_message(channel, 1_000_000_000, &[]);
    one.repeat(size / one.len())
}

/// A PointCloud2 of three points, frame `camera`.
fn small_cloud() -> Vec<u8> {
    let cloud = Cloud {
        positions: vec![[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.0, 0.1, 0.6]],
        colours: None,
        organized: None,
        frame_id: "camera".to_owned(),
        timestamp_ns: Some(1_000_000_000),
    };
    encode_point_cloud2(&cloud, 1_000_000_000)
}

/// An MCAP: a PointCloud2 channel (0) with one frame unless `no_frame`, the channel
/// `topic` of `schema` (1), and `chunks` zstd chunks each of `records` inflated.
fn mcap_bomb(
    path: &Path,
    schema: &str,
    topic: &str,
    records: &[u8],
    chunks: usize,
    no_frame: bool,
) {
    let compressed = zstd::bulk::compress(records, 3).expect("compresses");
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    let mut header = mcap_string("ros2");
    header.extend(mcap_string("hostile_bags"));
    bytes.extend(mcap_record(0x01, &header));
    bytes.extend(mcap_schema(1, "sensor_msgs/msg/PointCloud2"));
    bytes.extend(mcap_schema(2, schema));
    bytes.extend(mcap_channel(0, 1, "/points"));
    bytes.extend(mcap_channel(1, 2, topic));
    if !no_frame {
        bytes.extend(mcap_message(0, 1_000_000_000, &small_cloud()));
    }
    let chunk = mcap_chunk(records.len(), &compressed);
    for _ in 0..chunks {
        bytes.extend(&chunk);
    }
    bytes.extend(mcap_record(0x0F, &0u32.to_le_bytes()));
    bytes.extend(b"\x89MCAP0\r\n");
    std::fs::write(path, bytes).expect("bag written");
}

fn text(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

/// The reported defect: a 96 KB MCAP whose zstd chunks, each under the per-chunk limit,
/// inflate to 1 GiB of empty messages on an image channel. `info` grew past 3.4 GB and
/// aborted; now it is refused at once, naming the budget.
#[test]
fn tiny_image_messages_inflating_to_a_gib_are_refused_naming_the_budget() {
    let folder = scratch("hostile_image_bomb");
    let bag = folder.join("image_bomb.mcap");
    let records = empty_messages(1, CHUNK_BYTES);
    mcap_bomb(
        &bag,
        "sensor_msgs/msg/Image",
        "/camera/color/image_raw",
        &records,
        CHUNKS,
        false,
    );
    assert!(std::fs::metadata(&bag).expect("written").len() < 200_000);
    for args in [
        vec!["info", text(&bag)],
        vec!["info", text(&bag), "--json"],
        vec![
            "plan",
            "--cloud",
            text(&bag),
            "--target",
            "0,0,0.5,0.03,0.03,0.04",
            "--json",
        ],
    ] {
        let run = run_bounded(&args, &[]);
        run.assert_refused(&[
            "image_bomb.mcap",
            "budget of 640 MiB",
            "PUSHDRAG_BAG_BUDGET",
        ]);
    }
}

/// The budget is one knob: a smaller one refuses a bag the default opens, and says so.
#[test]
fn the_budget_is_set_by_pushdrag_bag_budget() {
    let folder = scratch("hostile_budget_knob");
    let bag = folder.join("images.mcap");
    // 200,000 empty image messages: 77 MB of index at the default, more than 16 MiB.
    let records = empty_messages(1, 200_000 * 31);
    mcap_bomb(
        &bag,
        "sensor_msgs/msg/Image",
        "/camera/color/image_raw",
        &records,
        1,
        false,
    );
    let opened = run_bounded(&["info", text(&bag)], &[]);
    opened.assert_success();
    assert!(
        opened.stdout.contains("200000 messages"),
        "{}",
        opened.stdout
    );
    let refused = run_bounded(&["info", text(&bag)], &[("PUSHDRAG_BAG_BUDGET", "16MiB")]);
    refused.assert_refused(&["images.mcap", "budget of 16 MiB", "PUSHDRAG_BAG_BUDGET"]);
    let nonsense = run_bounded(&["info", text(&bag)], &[("PUSHDRAG_BAG_BUDGET", "plenty")]);
    nonsense.assert_refused(&["images.mcap", "PUSHDRAG_BAG_BUDGET", "not a size"]);
}

/// Five million messages on a channel pushdrag does not read (an IMU) beside one frame, in
/// 40 KB of zstd chunks: counted, not indexed, so `info` prints the frame and the count
/// within the bounds (the index grew past 1 GiB before).
#[test]
fn many_messages_on_an_unread_channel_are_counted_not_kept() {
    let folder = scratch("hostile_unread_channel");
    let bag = folder.join("imu_flood.mcap");
    let records = empty_messages(1, 1_000_000 * 31);
    mcap_bomb(&bag, "sensor_msgs/msg/Imu", "/imu", &records, 5, false);
    let run = run_bounded(&["info", text(&bag), "--json"], &[]);
    run.assert_success();
    let info: serde_json::Value = serde_json::from_str(&run.stdout).expect("JSON");
    let topics = info["topics"].as_array().expect("topics");
    let imu = topics
        .iter()
        .find(|t| t["topic"] == "/imu")
        .expect("the IMU topic");
    assert_eq!(imu["messages"], 5_000_000);
    assert_eq!(info["frames"].as_array().map(Vec::len), Some(1));
    assert_eq!(info["points"], 3);
}

/// The same flood inflating to 1 GiB in all (each chunk under the limit of one): refused as
/// soon as the chunks together pass a quarter of the budget and 32 times the file, not
/// walked to the end.
#[test]
fn chunks_inflating_past_the_budget_in_all_are_refused() {
    let folder = scratch("hostile_inflation");
    let bag = folder.join("inflation.mcap");
    let records = empty_messages(1, CHUNK_BYTES);
    mcap_bomb(&bag, "sensor_msgs/msg/Imu", "/imu", &records, CHUNKS, true);
    let run = run_bounded(&["info", text(&bag)], &[]);
    run.assert_refused(&[
        "inflation.mcap",
        "decompress to more than",
        "PUSHDRAG_BAG_BUDGET",
    ]);
}

/// A depth bag just under the default budget: 400,000 one-pixel depth frames (and their
/// camera_info), which opening indexes, reads the header of and lists as frames, and `info`
/// deprojects and prints one by one: opened within 30 s and 1 GiB, as every charge to the
/// budget is at least what is held. Three times as many frames (which took 840 MB and 15 s
/// before, at the edge of 1 GiB) are refused when the frames are listed.
#[test]
fn a_depth_bag_just_under_the_budget_stays_within_the_bounds() {
    use pushdrag::formats::bag::image_writer::{encode_camera_info, encode_image};
    use pushdrag::perception::deproject::Intrinsics;
    let folder = scratch("hostile_under_budget");
    let bag = folder.join("depth_flood.mcap");
    let pinhole = Intrinsics {
        fx: 1.0,
        fy: 1.0,
        cx: 0.5,
        cy: 0.5,
        width: 1,
        height: 1,
    };
    let depth = encode_image(
        1_000_000_000,
        "camera",
        1,
        1,
        "16UC1",
        2,
        &[0xe8, 0x03],
        true,
    );
    let frames = mcap_message(1, 1_000_000_000, &depth).repeat(200_000);
    let compressed = zstd::bulk::compress(&frames, 3).expect("compresses");
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    bytes.extend(mcap_schema(1, "sensor_msgs/msg/CameraInfo"));
    bytes.extend(mcap_schema(2, "sensor_msgs/msg/Image"));
    bytes.extend(mcap_channel(0, 1, "/camera/depth/camera_info"));
    bytes.extend(mcap_channel(1, 2, "/camera/depth/image_rect_raw"));
    let info = encode_camera_info(1_000_000_000, "camera", &pinhole, true);
    bytes.extend(mcap_message(0, 1_000_000_000, &info));
    for _ in 0..2 {
        bytes.extend(mcap_chunk(frames.len(), &compressed));
    }
    bytes.extend(mcap_record(0x0F, &0u32.to_le_bytes()));
    bytes.extend(b"\x89MCAP0\r\n");
    std::fs::write(&bag, bytes).expect("bag written");
    let run = run_bounded(&["info", text(&bag)], &[]);
    run.assert_success();
    assert!(
        run.stdout.contains("400000 messages  <- frames"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout
            .contains("  399999: stamp 1000000000 ns, 1 points"),
        "{}",
        run.stdout
    );
    let more = bag.with_file_name("more_frames.mcap");
    let mut bytes = std::fs::read(&bag).expect("the bag");
    let data_end = bytes.len() - 8 - 13;
    let chunk = mcap_chunk(frames.len(), &compressed);
    for _ in 0..4 {
        bytes.splice(data_end..data_end, chunk.iter().copied());
    }
    std::fs::write(&more, bytes).expect("bag written");
    let run = run_bounded(&["info", text(&more)], &[]);
    run.assert_refused(&[
        "more_frames.mcap",
        "listing 1200000 frames",
        "PUSHDRAG_BAG_BUDGET",
    ]);
}

// ROS 1, written record by record.

fn ros1_record(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
    let mut header = Vec::new();
    for (name, value) in fields {
        header.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        header.extend(name.as_bytes());
        header.push(b'=');
        header.extend(*value);
    }
    let mut record = (header.len() as u32).to_le_bytes().to_vec();
    record.extend(header);
    record.extend((data.len() as u32).to_le_bytes());
    record.extend(data);
    record
}

/// A ROS 1 bag of 32 lz4 chunks, each of 32 MiB of empty messages on an image connection.
#[test]
fn a_ros1_bag_of_lz4_chunks_of_tiny_image_messages_is_refused_naming_the_budget() {
    let folder = scratch("hostile_ros1_bomb");
    let bag = folder.join("image_bomb.bag");
    let conn = 0u32.to_le_bytes();
    let mut time = 1u32.to_le_bytes().to_vec();
    time.extend(0u32.to_le_bytes());
    let connection_fields = ros1_record(
        &[
            ("topic", b"/camera/color/image_raw"),
            ("type", b"sensor_msgs/Image"),
        ],
        &[],
    );
    // A connection's data is its fields without the lengths' record frame.
    let connection_data = connection_fields[4..connection_fields.len() - 4].to_vec();
    let mut records = ros1_record(
        &[
            ("op", &[0x07]),
            ("conn", &conn),
            ("topic", b"/camera/color/image_raw"),
        ],
        &connection_data,
    );
    let message = ros1_record(&[("op", &[0x02]), ("conn", &conn), ("time", &time)], &[]);
    records.extend(message.repeat((CHUNK_BYTES - records.len()) / message.len()));
    let mut encoder = lz4::EncoderBuilder::new()
        .build(Vec::new())
        .expect("an lz4 encoder");
    encoder.write_all(&records).expect("compresses");
    let (compressed, finished) = encoder.finish();
    finished.expect("compressed");
    let size = (records.len() as u32).to_le_bytes();
    let chunk = ros1_record(
        &[("op", &[0x05]), ("compression", b"lz4"), ("size", &size)],
        &compressed,
    );
    let mut bytes = b"#ROSBAG V2.0\n".to_vec();
    for _ in 0..CHUNKS {
        bytes.extend(&chunk);
    }
    std::fs::write(&bag, bytes).expect("bag written");
    let run = run_bounded(&["info", text(&bag)], &[]);
    run.assert_refused(&["image_bomb.bag", "budget of 640 MiB", "PUSHDRAG_BAG_BUDGET"]);
}

// Rerun recordings.

/// A protobuf varint.
#[cfg(feature = "record")]
fn varint(mut value: u64) -> Vec<u8> {
    let mut bytes = Vec::new();
    while value >= 0x80 {
        bytes.push((value as u8) | 0x80);
        value >>= 7;
    }
    bytes.push(value as u8);
    bytes
}

/// A bug report someone sends: a real recording's stream header, then one LZ4 data message
/// of 4.2 MB claiming 256 times as much (all LZ4 can grow to, so it passed the check of each
/// message). Rerun's decoder sized its buffer by the claim and the process aborted; the
/// claims are now checked against the budget before anything is decoded.
#[cfg(feature = "record")]
#[test]
fn a_recording_claiming_256_times_its_size_is_refused_before_decoding() {
    let folder = scratch("hostile_recording");
    let real = folder.join("real.rrd");
    let occupancy = common::asset("fig4a-single-push.json");
    let recorded = run_bounded(
        &["record", "--occupancy", &occupancy, "-o", text(&real)],
        &[],
    );
    recorded.assert_success();
    let stream = std::fs::read(&real).expect("a recording");
    let payload = 4_200_000usize;
    // compression LZ4 (2), uncompressed size (3), encoding Arrow IPC (4), payload (5).
    let mut message = vec![0x10, 2, 0x18];
    message.extend(varint(payload as u64 * 256));
    message.extend([0x20, 1, 0x2a]);
    message.extend(varint(payload as u64));
    message.extend(vec![0u8; payload]);
    let mut bytes = stream[..12].to_vec();
    bytes.extend(2u64.to_le_bytes());
    bytes.extend((message.len() as u64).to_le_bytes());
    bytes.extend(message);
    bytes.extend([0u8; 16]);
    let bomb = folder.join("bug_report.rrd");
    std::fs::write(&bomb, bytes).expect("written");
    let run = run_bounded(&["plan", text(&bomb), "--json"], &[]);
    run.assert_refused(&["bug_report.rrd", "budget of 640 MiB", "PUSHDRAG_BAG_BUDGET"]);
}
