//! Hostile and half-written ROS 2 sqlite3 bags through the real binary, each under
//! `run_bounded`'s 30 s and 1 GiB: `topics` or `messages` as a view (a recursive one never
//! ends), a virtual table or a computed column is refused by name; a statement past its time
//! budget is interrupted; too many topics or messages, an oversized message, a weird column
//! type and a damaged page are one `error:` line; triggers, views and expression indexes
//! beside the tables change nothing; and a bag whose recorder died with its last frames in
//! the `-wal` reads all of them, writing nothing beside it (also on a read-only mount).

mod common;
#[path = "hostile_sqlite/crafted.rs"]
mod crafted;

use common::bounded::{Bounded, run_bounded};
use crafted::{DEPTH_TOPIC, bag_messages, bag_of_a_recorder_that_died, db3_whose_pages_loop};
use pushdrag::formats::bag::image_writer::write_sqlite;
use rusqlite::Connection;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

#[test]
fn a_wal_that_cannot_be_read_is_refused_by_its_name_with_what_to_do() {
    let folder = common::scratch("hostile-sqlite-wal-unreadable");
    let bag = bag_of_a_recorder_that_died(&folder, false);
    let db3 = bag.join("bag_0.db3");
    let wal = bag.join("bag_0.db3-wal");
    // A -wal that is a symbolic link: SQLite opens it without following links.
    std::fs::rename(&wal, folder.join("aside-wal")).expect("moves the -wal aside");
    std::os::unix::fs::symlink(folder.join("aside-wal"), &wal).expect("links it");
    info(&bag, &[]).assert_refused(&["bag_0.db3-wal", "wal_checkpoint"]);
    // A -wal that is a folder.
    std::fs::remove_file(&wal).expect("unlinks");
    std::fs::create_dir(&wal).expect("a folder");
    info(&db3, &[]).assert_refused(&["bag_0.db3-wal", "is not a file"]);
}
