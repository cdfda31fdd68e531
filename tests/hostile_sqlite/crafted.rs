//! The crafted files of `hostile_sqlite`: a realsense-style bag's messages, a bag folder
//! whose recorder died with its last frames in the `-wal`, and a `.db3` whose pages loop.

use super::common::tiny_bag;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use pushdrag::formats::bag::detection3d::Detection;
use pushdrag::formats::bag::image_writer::{
    CAMERA_INFO, DETECTION3D_ARRAY, IMAGE, MessageToWrite, TF_MESSAGE, encode_camera_info,
    encode_image, encode_tf_message, metadata_yaml,
};
use pushdrag::formats::bag::tf_message::StampedTransform;
use pushdrag::perception::deproject::Intrinsics;
use rusqlite::Connection;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const WIDTH: u32 = tiny_bag::WIDTH;
const HEIGHT: u32 = tiny_bag::HEIGHT;
const OPTICAL: &str = tiny_bag::OPTICAL;
pub const DEPTH_TOPIC: &str = "/camera/camera/aligned_depth_to_color/image_raw";

/// A realsense-style bag of `frames` frames (colour, depth, both camera_infos and a
/// detection each), with `/tf_static` first.
pub fn bag_messages(frames: u64) -> Vec<MessageToWrite> {
    let start = 1_765_000_000_000_000_000u64;
    let pinhole = Intrinsics {
        fx: 6.0,
        fy: 6.0,
        cx: 3.5,
        cy: 2.5,
        width: WIDTH,
        height: HEIGHT,
    };
    let turn = UnitQuaternion::from_quaternion(Quaternion::new(-0.5, 0.5, -0.5, 0.5));
    let statics = [
        StampedTransform {
            stamp_ns: start,
            parent: "camera_link".to_owned(),
            child: OPTICAL.to_owned(),
            parent_from_child: Isometry3::from_parts(Translation3::identity(), turn),
        },
        StampedTransform {
            stamp_ns: start,
            parent: "base_link".to_owned(),
            child: "camera_link".to_owned(),
            parent_from_child: Isometry3::translation(0.1, 0.0, 0.2),
        },
    ];
    let mut out = vec![MessageToWrite {
        topic: "/tf_static".to_owned(),
        schema: TF_MESSAGE,
        time_ns: start,
        data: encode_tf_message(&statics, true),
    }];
    for frame in 0..frames {
        let stamp = start + (frame + 1) * 33_333_333;
        let depth: Vec<u8> = (0..WIDTH * HEIGHT)
            .map(|i| if i % 7 == 0 { 0 } else { 300 + i as u16 })
            .flat_map(u16::to_le_bytes)
            .collect();
        let rgb: Vec<u8> = (0..WIDTH * HEIGHT * 3).map(|i| (i * 5) as u8).collect();
        let info = encode_camera_info(stamp, OPTICAL, &pinhole, true);
        let detection = Detection {
            id: "1".to_owned(),
            class_id: "ripe".to_owned(),
            score: 1.0,
            center: [0.0, 0.0, 0.32],
            orientation: [0.0, 0.0, 0.0, 1.0],
            size: [0.03, 0.03, 0.04],
            frame_id: OPTICAL.to_owned(),
        };
        let messages = [
            (
                "/camera/camera/color/image_raw",
                IMAGE,
                encode_image(stamp, OPTICAL, WIDTH, HEIGHT, "rgb8", WIDTH * 3, &rgb, true),
            ),
            (
                "/camera/camera/color/camera_info",
                CAMERA_INFO,
                info.clone(),
            ),
            (
                DEPTH_TOPIC,
                IMAGE,
                encode_image(
                    stamp,
                    OPTICAL,
                    WIDTH,
                    HEIGHT,
                    "16UC1",
                    WIDTH * 2,
                    &depth,
                    true,
                ),
            ),
            (
                "/camera/camera/aligned_depth_to_color/camera_info",
                CAMERA_INFO,
                info,
            ),
            (
                "/detections",
                DETECTION3D_ARRAY,
                pushdrag::formats::bag::encode_detection3d_array(&[detection], stamp, OPTICAL),
            ),
        ];
        for (topic, schema, data) in messages {
            out.push(MessageToWrite {
                topic: topic.to_owned(),
                schema,
                time_ns: stamp,
                data,
            });
        }
    }
    out
}

/// A rosbag2-like bag folder written in WAL mode whose recorder "died": 2 frames
/// checkpointed into the `.db3`, 4 more only in its `-wal` (and `-shm` when `with_shm`),
/// copied aside while the writer was still open. Returns the bag folder.
pub fn bag_of_a_recorder_that_died(folder: &Path, with_shm: bool) -> PathBuf {
    let writer_folder = folder.join("writer");
    std::fs::create_dir_all(&writer_folder).expect("writer folder");
    let written = writer_folder.join("bag_0.db3");
    let messages = bag_messages(6);
    let writer = Connection::open(&written).expect("opens");
    writer
        .execute_batch(
            "PRAGMA journal_mode = WAL; PRAGMA wal_autocheckpoint = 0; \
             CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT \
             NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL); \
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
             timestamp INTEGER NOT NULL, data BLOB NOT NULL); \
             CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
        )
        .expect("makes the tables");
    let mut topics: BTreeMap<String, i64> = BTreeMap::new();
    // tf_static and two frames of five messages, then a checkpoint, then the rest.
    let checkpointed = 1 + 2 * 5;
    for (number, message) in messages.iter().enumerate() {
        if number == checkpointed {
            writer
                .execute_batch("PRAGMA wal_checkpoint(TRUNCATE);")
                .expect("checkpoints");
        }
        let next = topics.len() as i64 + 1;
        let topic_id = *topics.entry(message.topic.clone()).or_insert(next);
        if topic_id == next {
            writer
                .execute(
                    "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '')",
                    rusqlite::params![topic_id, message.topic, message.schema],
                )
                .expect("a topic");
        }
        writer
            .execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                rusqlite::params![topic_id, message.time_ns as i64, message.data],
            )
            .expect("a message");
    }
    let bag = folder.join("bag");
    std::fs::create_dir_all(&bag).expect("bag folder");
    let mut suffixes = vec!["", "-wal"];
    if with_shm {
        suffixes.push("-shm");
    }
    for suffix in suffixes {
        std::fs::copy(
            writer_folder.join(format!("bag_0.db3{suffix}")),
            bag.join(format!("bag_0.db3{suffix}")),
        )
        .expect("copies the recorder's file while it is open");
    }
    drop(writer);
    std::fs::write(
        bag.join("metadata.yaml"),
        metadata_yaml("bag_0.db3", "sqlite3", &messages),
    )
    .expect("metadata");
    assert!(
        std::fs::metadata(bag.join("bag_0.db3-wal"))
            .expect("a -wal")
            .len()
            > 0,
        "the last frames are in the -wal"
    );
    bag
}

/// A `.db3` of 512-byte pages whose `messages` b-tree is rewritten into a chain of interior
/// pages each pointing all its children at the next: a file of a few hundred pages whose
/// scan meets the same leaf some 10^7 times, as SQLite checks no page is shared (only
/// `integrity_check` would). No index on `timestamp`, so a sorted read would sort them all.
pub fn db3_whose_pages_loop(path: &Path) {
    const PAGE: usize = 512;
    let connection = Connection::open(path).expect("opens");
    connection
        .execute_batch(
            "PRAGMA page_size = 512; \
             CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT \
             NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL); \
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
             timestamp INTEGER NOT NULL, data BLOB NOT NULL); \
             INSERT INTO topics VALUES (1, '/chatter', 'std_msgs/msg/String', 'cdr', ''); \
             WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 2000) \
             INSERT INTO messages(topic_id, timestamp, data) SELECT 1, i, x'' FROM n;",
        )
        .expect("writes the tables");
    let root: i64 = connection
        .query_row(
            "SELECT rootpage FROM sqlite_schema WHERE name = 'messages'",
            [],
            |row| row.get(0),
        )
        .expect("the root page");
    drop(connection);
    let mut bytes = std::fs::read(path).expect("reads");
    let at = |page: u32| (page as usize - 1) * PAGE;
    let root_at = at(root as u32);
    assert_eq!(bytes[root_at], 0x05, "the root is an interior page");
    let cells = usize::from(u16::from_be_bytes([bytes[root_at + 3], bytes[root_at + 4]]));
    assert!(cells > 8, "the root has {cells} children");
    let child = |bytes: &[u8], cell: usize| {
        let pointer = root_at + 12 + 2 * cell;
        let offset = usize::from(u16::from_be_bytes([bytes[pointer], bytes[pointer + 1]]));
        let start = root_at + offset;
        (
            start,
            u32::from_be_bytes(bytes[start..start + 4].try_into().expect("4 bytes")),
        )
    };
    // Children 1..=3 become the chain; child 4 stays a leaf, at its end.
    let chain: Vec<u32> = (1..=4).map(|cell| child(&bytes, cell).1).collect();
    for cell in 1..cells {
        let (start, _) = child(&bytes, cell);
        bytes[start..start + 4].copy_from_slice(&chain[0].to_be_bytes());
    }
    bytes[root_at + 8..root_at + 12].copy_from_slice(&chain[0].to_be_bytes());
    for pair in chain.windows(2) {
        let (page, next) = (at(pair[0]), pair[1]);
        let fan_out = 60usize;
        let content = PAGE - 5 * fan_out;
        let mut interior = vec![0u8; PAGE];
        interior[0] = 0x05;
        interior[3..5].copy_from_slice(&(fan_out as u16).to_be_bytes());
        interior[5..7].copy_from_slice(&(content as u16).to_be_bytes());
        interior[8..12].copy_from_slice(&next.to_be_bytes());
        for cell in 0..fan_out {
            let offset = content + 5 * cell;
            interior[12 + 2 * cell..14 + 2 * cell].copy_from_slice(&(offset as u16).to_be_bytes());
            interior[offset..offset + 4].copy_from_slice(&next.to_be_bytes());
            interior[offset + 4] = (cell + 1) as u8;
        }
        bytes[page..page + PAGE].copy_from_slice(&interior);
    }
    std::fs::write(path, bytes).expect("writes the loop");
}
