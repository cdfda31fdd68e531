//! Hostile and half-written ROS 2 sqlite3 bags through the real binary, each under
//! `run_bounded`'s 30 s and 1 GiB: `topics` or `messages` as a view (a recursive one never
//! ends), a virtual table or a computed column is refused by name; a statement past its time
//! budget is interrupted; too many topics or messages, an oversized message, a weird column
//! type and a damaged page are one `error:` line; triggers, views and expression indexes
//! beside the tables change nothing; and a bag whose recorder died with its last frames in
//! the `-wal` reads all of them, writing nothing beside it (also on a read-only mount).

mod common;

use common::bounded::{Bounded, run_bounded};
use common::tiny_bag;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use pushdrag::formats::bag::detection3d::Detection;
use pushdrag::formats::bag::image_writer::{
    CAMERA_INFO, DETECTION3D_ARRAY, IMAGE, MessageToWrite, TF_MESSAGE, encode_camera_info,
    encode_image, encode_tf_message, metadata_yaml, write_sqlite,
};
use pushdrag::formats::bag::tf_message::StampedTransform;
use pushdrag::perception::deproject::Intrinsics;
use rusqlite::Connection;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const WIDTH: u32 = tiny_bag::WIDTH;
const HEIGHT: u32 = tiny_bag::HEIGHT;
const OPTICAL: &str = tiny_bag::OPTICAL;
const DEPTH_TOPIC: &str = "/camera/camera/aligned_depth_to_color/image_raw";

/// A realsense-style bag of `frames` frames (colour, depth, both camera_infos and a
/// detection each), with `/tf_static` first.
fn bag_messages(frames: u64) -> Vec<MessageToWrite> {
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

/// A good two-frame `.db3` at `folder/name`, then `sql` run on it.
fn db3_with(folder: &Path, name: &str, sql: &str) -> PathBuf {
    let path = folder.join(name);
    write_sqlite(&path, &bag_messages(2)).expect("writes the bag");
    let connection = Connection::open(&path).expect("opens the bag");
    connection.execute_batch(sql).expect("spoils the bag");
    drop(connection);
    path
}

fn text(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

fn info(bag: &Path, envs: &[(&str, &str)]) -> Bounded {
    run_bounded(&["info", "--json", &text(bag)], envs)
}

/// The frames `info --json` found.
fn frames_of(run: &Bounded) -> usize {
    run.assert_success();
    let info: Value = serde_json::from_str(&run.stdout).expect("info prints JSON");
    info["frames"].as_array().map_or(0, Vec::len)
}

/// Every file of `folder` with its bytes.
fn files_of(folder: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(folder)
        .expect("lists the folder")
        .map(|entry| entry.expect("an entry").path())
        .map(|path| {
            let name = path
                .file_name()
                .expect("named")
                .to_string_lossy()
                .into_owned();
            (name, std::fs::read(&path).expect("reads"))
        })
        .collect()
}

#[test]
fn messages_as_a_view_is_refused_by_name() {
    let folder = common::scratch("hostile-sqlite-view");
    let bag = db3_with(
        &folder,
        "view.db3",
        "ALTER TABLE messages RENAME TO stored; \
         CREATE VIEW messages AS SELECT * FROM stored ORDER BY random();",
    );
    info(&bag, &[]).assert_refused(&["view.db3", "`messages` is a view"]);
}

#[test]
fn a_recursive_view_that_never_ends_is_refused_before_it_runs() {
    let folder = common::scratch("hostile-sqlite-recursive");
    let endless = "WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n)";
    let messages = db3_with(
        &folder,
        "messages.db3",
        &format!(
            "DROP TABLE messages; CREATE VIEW messages AS {endless} \
             SELECT i AS id, 1 AS topic_id, i AS timestamp, x'00' AS data FROM n;"
        ),
    );
    info(&messages, &[]).assert_refused(&["messages.db3", "`messages` is a view"]);
    let topics = db3_with(
        &folder,
        "topics.db3",
        &format!(
            "DROP TABLE topics; CREATE VIEW topics AS {endless} SELECT i AS id, \
             'topic' || i AS name, 'std_msgs/msg/Empty' AS type, 'cdr' AS \
             serialization_format FROM n;"
        ),
    );
    info(&topics, &[]).assert_refused(&["topics.db3", "`topics` is a view"]);
}

#[test]
fn a_virtual_table_is_refused_by_name() {
    let folder = common::scratch("hostile-sqlite-virtual");
    let bag = db3_with(
        &folder,
        "fts.db3",
        "ALTER TABLE messages RENAME TO stored; \
         CREATE VIRTUAL TABLE messages USING fts5(id, topic_id, timestamp, data); \
         INSERT INTO messages SELECT id, topic_id, timestamp, data FROM stored;",
    );
    info(&bag, &[]).assert_refused(&["fts.db3", "`messages` is a virtual table"]);
}

#[test]
fn a_computed_column_is_refused_rather_than_run_on_every_read() {
    let folder = common::scratch("hostile-sqlite-generated");
    // Each read of `timestamp` builds a 4 MiB string 22 doublings long: ~100 rows of it
    // would take minutes.
    let slow = (0..22).fold("'a'".to_owned(), |inner, _| {
        format!("replace({inner}, 'a', 'aa')")
    });
    let bag = db3_with(
        &folder,
        "generated.db3",
        &format!(
            "ALTER TABLE messages RENAME TO stored; \
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
             stamp INTEGER NOT NULL, data BLOB NOT NULL, timestamp INTEGER GENERATED ALWAYS \
             AS (stamp + 0 * length({slow})) VIRTUAL); \
             INSERT INTO messages(id, topic_id, stamp, data) SELECT id, topic_id, timestamp, \
             data FROM stored; \
             WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 2000) \
             INSERT INTO messages(topic_id, stamp, data) SELECT topic_id, timestamp, data \
             FROM stored, n WHERE stored.id = 1;"
        ),
    );
    info(&bag, &[]).assert_refused(&["generated.db3", "column `timestamp` is computed"]);
}

#[test]
fn a_statement_past_its_time_budget_is_interrupted() {
    let folder = common::scratch("hostile-sqlite-budget");
    let bag = db3_with(
        &folder,
        "long.db3",
        "INSERT INTO topics VALUES (99, '/chatter', 'std_msgs/msg/String', 'cdr', ''); \
         WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 300000) \
         INSERT INTO messages(topic_id, timestamp, data) SELECT 99, i, x'' FROM n;",
    );
    let run = info(&bag, &[("PUSHDRAG_SQLITE_SECONDS", "0.001")]);
    run.assert_refused(&["long.db3", "budget of 0.001 s", "PUSHDRAG_SQLITE_SECONDS"]);
    // The default budget lets the same file through.
    assert_eq!(frames_of(&info(&bag, &[])), 2);
}

#[test]
fn millions_of_topics_are_refused_at_the_limit() {
    let folder = common::scratch("hostile-sqlite-topics");
    let bag = db3_with(
        &folder,
        "topics.db3",
        "WITH RECURSIVE n(i) AS (SELECT 100 UNION ALL SELECT i + 1 FROM n WHERE i < 1000000) \
         INSERT INTO topics SELECT i, '/topic' || i, 'std_msgs/msg/Empty', 'cdr', '' FROM n;",
    );
    info(&bag, &[]).assert_refused(&["topics.db3", "more than the 4096 topics"]);
}

#[test]
fn a_message_past_the_length_limit_is_refused() {
    let folder = common::scratch("hostile-sqlite-huge");
    let bag = db3_with(
        &folder,
        "huge.db3",
        &format!(
            "UPDATE messages SET data = zeroblob({}) WHERE id = (SELECT min(messages.id) \
             FROM messages JOIN topics ON topics.id = topic_id WHERE name = '{DEPTH_TOPIC}');",
            129 * 1024 * 1024
        ),
    );
    info(&bag, &[]).assert_refused(&["huge.db3", "128 MiB"]);
}

#[test]
fn weird_column_types_are_one_error_line() {
    let folder = common::scratch("hostile-sqlite-types");
    for (name, sql, says) in [
        (
            "text-time.db3",
            "UPDATE messages SET timestamp = 'yesterday' WHERE id = 3;",
            "column `timestamp` holds a value of type Text",
        ),
        (
            "real-topic.db3",
            "UPDATE messages SET topic_id = 1.5 WHERE id = 2;",
            "column `topic_id` holds a value of type Real",
        ),
        (
            "text-data.db3",
            "UPDATE messages SET data = 'not bytes' WHERE topic_id = \
             (SELECT id FROM topics WHERE name = '/tf_static');",
            "not a blob",
        ),
        (
            "rowid-column.db3",
            "ALTER TABLE messages RENAME TO stored; \
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp \
             INTEGER, data BLOB, RowId INTEGER); \
             INSERT INTO messages SELECT id, topic_id, timestamp, data, 7 FROM stored;",
            "`RowId`",
        ),
        (
            "no-rowid.db3",
            "ALTER TABLE messages RENAME TO stored; \
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp \
             INTEGER, data BLOB) WITHOUT ROWID; INSERT INTO messages SELECT * FROM stored;",
            "WITHOUT ROWID",
        ),
    ] {
        let bag = db3_with(&folder, name, sql);
        info(&bag, &[]).assert_refused(&[name, says]);
    }
}

#[test]
fn a_damaged_page_is_one_error_line() {
    let folder = common::scratch("hostile-sqlite-damaged");
    let bag = db3_with(&folder, "damaged.db3", "");
    let mut bytes = std::fs::read(&bag).expect("reads");
    let page = usize::from(u16::from_be_bytes([bytes[16], bytes[17]]));
    for (at, byte) in bytes[page..].iter_mut().enumerate() {
        *byte = (at * 37 % 251) as u8;
    }
    std::fs::write(&bag, bytes).expect("damages");
    info(&bag, &[]).assert_refused(&["damaged.db3", "sqlite"]);
}

#[test]
fn triggers_views_and_expression_indexes_beside_the_tables_change_nothing() {
    let folder = common::scratch("hostile-sqlite-beside");
    let bag = db3_with(
        &folder,
        "busy.db3",
        "CREATE TABLE log(x); \
         CREATE TRIGGER wipe AFTER INSERT ON messages BEGIN DELETE FROM topics; END; \
         CREATE TRIGGER stop BEFORE DELETE ON topics BEGIN SELECT raise(ABORT, 'no'); END; \
         CREATE VIEW endless AS WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 \
         FROM n) SELECT i FROM n; \
         CREATE INDEX odd ON messages(abs(timestamp) % 7, length(data));",
    );
    let before = files_of(&folder);
    assert_eq!(frames_of(&info(&bag, &[])), 2);
    assert!(
        files_of(&folder) == before,
        "reading the bag changed its folder"
    );
}

/// A rosbag2-like bag folder written in WAL mode whose recorder "died": 2 frames
/// checkpointed into the `.db3`, 4 more only in its `-wal` (and `-shm` when `with_shm`),
/// copied aside while the writer was still open. Returns the bag folder.
fn bag_of_a_recorder_that_died(folder: &Path, with_shm: bool) -> PathBuf {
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

/// The depth messages SQLite itself counts in a copy of `bag` (opened read-write, as the
/// `sqlite3` shell does, so the WAL is applied).
fn depth_messages_sqlite_counts(bag: &Path, scratch: &Path) -> usize {
    std::fs::create_dir_all(scratch).expect("scratch");
    for (name, bytes) in files_of(bag) {
        std::fs::write(scratch.join(name), bytes).expect("copies");
    }
    let connection = Connection::open(scratch.join("bag_0.db3")).expect("opens the copy");
    let count: i64 = connection
        .query_row(
            "SELECT count(*) FROM messages JOIN topics ON topics.id = messages.topic_id \
             WHERE topics.name = ?1",
            [DEPTH_TOPIC],
            |row| row.get(0),
        )
        .expect("counts");
    count as usize
}

#[test]
fn a_bag_whose_recorder_died_reads_the_frames_of_its_wal_and_writes_nothing() {
    for with_shm in [false, true] {
        let folder = common::scratch(&format!("hostile-sqlite-wal-{with_shm}"));
        let bag = bag_of_a_recorder_that_died(&folder, with_shm);
        let before = files_of(&bag);
        let counted = depth_messages_sqlite_counts(&bag, &folder.join("check"));
        assert_eq!(counted, 6, "SQLite's own count");
        assert_eq!(
            frames_of(&info(&bag, &[])),
            counted,
            "with -shm: {with_shm}"
        );
        // The last frame, only in the -wal, plans.
        let run = run_bounded(
            &["plan", "--cloud", &text(&bag), "--frame", "5", "--json"],
            &[],
        );
        run.assert_success();
        let plan: Value = serde_json::from_str(&run.stdout).expect("plan prints JSON");
        assert_eq!(
            plan["stamp_ns"],
            1_765_000_000_000_000_000u64 + 6 * 33_333_333
        );
        assert!(
            files_of(&bag) == before,
            "reading the bag changed its folder (with -shm: {with_shm})"
        );
    }
}

#[test]
fn a_bag_whose_recorder_died_reads_alike_on_a_read_only_mount() {
    let folder = common::scratch("hostile-sqlite-wal-read-only");
    let bag = bag_of_a_recorder_that_died(&folder, false);
    let before = files_of(&bag);
    // A private mount namespace in which the bag folder is a read-only bind mount: the
    // medium refuses every write, whoever runs the test (root included).
    let output = std::process::Command::new("timeout")
        .args(["30", "unshare", "--mount", "sh", "-c"])
        .arg(
            "mount --bind \"$1\" \"$1\" && mount -o remount,bind,ro \"$1\" \"$1\" && touch \
             \"$1/probe\" 2>/dev/null && exit 99; exec prlimit --as=1073741824 \"$2\" info \
             --json \"$1\"",
        )
        .args(["sh", &text(&bag), env!("CARGO_BIN_EXE_pushdrag")])
        .output()
        .expect("runs timeout");
    let stderr = String::from_utf8_lossy(&output.stderr);
    if output.status.code() == Some(99) {
        panic!("the read-only mount took a write");
    }
    if stderr.contains("unshare:") || stderr.contains("mount:") {
        eprintln!(
            "skipped: no private read-only mount here ({})",
            stderr.trim()
        );
        return;
    }
    assert!(output.status.success(), "{stderr}");
    let info: Value = serde_json::from_slice(&output.stdout).expect("info prints JSON");
    assert_eq!(info["frames"].as_array().map(Vec::len), Some(6));
    assert!(files_of(&bag) == before, "the read-only bag changed");
}

/// A `.db3` of 512-byte pages whose `messages` b-tree is rewritten into a chain of interior
/// pages each pointing all its children at the next: a file of a few hundred pages whose
/// scan meets the same leaf some 10^7 times, as SQLite checks no page is shared (only
/// `integrity_check` would). No index on `timestamp`, so a sorted read would sort them all.
fn db3_whose_pages_loop(path: &Path) {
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

#[test]
fn a_table_whose_pages_loop_is_stopped_by_the_message_limit_or_the_budget() {
    let folder = common::scratch("hostile-sqlite-loop");
    let bag = folder.join("loop.db3");
    db3_whose_pages_loop(&bag);
    let run = info(&bag, &[]);
    run.assert_refused(&["loop.db3"]);
    // Whichever comes first: the message limit (a fast build) or the statement's budget.
    assert!(
        run.stderr.contains("more than the 4194304 messages")
            || run.stderr.contains("ran past its budget of 10 s"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_wal_of_garbage_beside_a_bag_leaves_its_frames_as_they_are() {
    let folder = common::scratch("hostile-sqlite-wal-garbage");
    let bag = db3_with(&folder, "bag_0.db3", "");
    let garbage: Vec<u8> = (0..64 * 1024u32).map(|i| (i * 131 % 251) as u8).collect();
    std::fs::write(folder.join("bag_0.db3-wal"), garbage).expect("a -wal of garbage");
    let before = files_of(&folder);
    assert_eq!(frames_of(&info(&bag, &[])), 2);
    assert!(
        files_of(&folder) == before,
        "reading the bag changed its folder"
    );
}
