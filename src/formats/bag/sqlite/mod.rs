//! ROS 2 sqlite3 bags (`.db3`, rosbag2's default storage before Iron): the `topics` table
//! gives each topic's name, type and serialization, `messages` the messages. Read through
//! SQLite itself (`rusqlite`, bundled) as an untrusted file ([`untrusted`]), read-only and
//! writing nothing beside it: without a `-wal` file, opened immutable (a bag on a read-only
//! disk opens); with one (a recorder that died, rosbag2's `resilient` preset), its frames
//! are read as the `sqlite3` shell and `rosbags` read them, the WAL index kept in memory, so
//! no `-shm` is made and neither the `.db3` nor its `-wal` is touched. A damaged or hostile
//! file is an error in one line.

mod untrusted;

use super::records::ChannelInfo;
use crate::formats::FormatError;
use rusqlite::{Connection, OpenFlags};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use untrusted::Budget;

/// The first bytes of every SQLite 3 database.
pub const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";
/// The most topics a bag file may have.
pub const MAX_TOPICS: usize = 4096;
/// The most bytes of topic names, types and serializations a bag file may have.
const TOPIC_TEXT_LIMIT: usize = 16 * 1024 * 1024;
/// The most messages one bag file may have.
pub const MAX_MESSAGES: usize = 4 * 1024 * 1024;

/// A `file:` URI for `path` (every byte but unreserved ones percent-encoded) with `query`.
fn uri(path: &Path, query: &str) -> String {
    let mut uri = String::from("file:");
    for &byte in path.as_os_str().as_encoded_bytes() {
        if byte.is_ascii_alphanumeric() || b"/-_.~".contains(&byte) {
            uri.push(char::from(byte));
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri.push('?');
    uri.push_str(query);
    uri
}

/// The write-ahead log SQLite keeps beside the database at `path`.
pub fn wal_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push("-wal");
    PathBuf::from(name)
}

/// Checks that `path` starts as a SQLite database does. (SQLite deletes the `-wal` of an
/// empty database file, so a file without a header never reaches it.)
fn check_magic(path: &Path) -> Result<(), FormatError> {
    let mut first_bytes = Vec::with_capacity(SQLITE_MAGIC.len());
    std::fs::File::open(path)
        .and_then(|file| {
            file.take(SQLITE_MAGIC.len() as u64)
                .read_to_end(&mut first_bytes)
        })
        .map_err(|error| FormatError::new(format!("cannot read: {error}")))?;
    if first_bytes != SQLITE_MAGIC {
        return Err(FormatError::new(
            "not a sqlite3 database: no `SQLite format 3` header",
        ));
    }
    Ok(())
}

/// An open `.db3` bag: its topics, and its messages read by row.
pub(super) struct Reader {
    connection: Connection,
    budget: Budget,
    /// Topic id -> topic.
    pub(super) channels: BTreeMap<u32, ChannelInfo>,
}

impl Reader {
    /// Opens a `.db3` file read-only (with its `-wal` when there is one), checks its tables
    /// and reads its `topics` table.
    pub(super) fn open(path: &Path) -> Result<Reader, FormatError> {
        check_magic(path)?;
        let budget = Budget::from_environment()?;
        let wal = wal_path(path);
        let wal_length = match std::fs::metadata(&wal) {
            Ok(found) if found.is_file() => found.len(),
            Ok(_) => {
                return Err(FormatError::new(format!(
                    "its write-ahead log {} is not a file",
                    wal.display()
                )));
            }
            Err(_) => 0,
        };
        if wal_length > crate::formats::CLOUD_FILE_LIMIT {
            return Err(FormatError::new(format!(
                "its write-ahead log {} is {wal_length} bytes, more than the {} a bag file may \
                 have: checkpoint it on a writable copy (sqlite3 COPY.db3 'PRAGMA \
                 wal_checkpoint')",
                wal.display(),
                crate::formats::CLOUD_FILE_LIMIT
            )));
        }
        let with_wal = wal_length > 0;
        // Without a WAL the file is all there is: immutable, no locks, nothing written. With
        // one, no locks either (`unix-none`), and the WAL index in memory.
        let query = if with_wal {
            "mode=ro&vfs=unix-none"
        } else {
            "immutable=1"
        };
        let in_wal = |error: FormatError| {
            if with_wal {
                FormatError::new(format!(
                    "{error} (reading it with its write-ahead log {}; if that cannot be read, \
                     checkpoint it on a writable copy: sqlite3 COPY.db3 'PRAGMA \
                     wal_checkpoint')",
                    wal.display()
                ))
            } else {
                error
            }
        };
        let mut connection = Connection::open_with_flags(
            uri(path, query),
            OpenFlags::SQLITE_OPEN_READ_ONLY
                | OpenFlags::SQLITE_OPEN_URI
                | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|error| in_wal(budget.error(error)))?;
        untrusted::harden(&mut connection, &budget).map_err(|error| budget.error(error))?;
        if with_wal {
            untrusted::read_wal_in_memory(&connection).map_err(|error| budget.error(error))?;
        }
        for (table, by_rowid) in [("topics", false), ("messages", true)] {
            untrusted::check_stored_table(&connection, &budget, table, by_rowid).map_err(in_wal)?;
        }
        let mut reader = Reader {
            connection,
            budget,
            channels: BTreeMap::new(),
        };
        reader.channels = reader.topics()?;
        Ok(reader)
    }

    fn topics(&self) -> Result<BTreeMap<u32, ChannelInfo>, FormatError> {
        let error = |error| self.budget.error(error);
        self.budget.arm();
        let mut channels: BTreeMap<u32, ChannelInfo> = BTreeMap::new();
        let mut statement = self
            .connection
            .prepare("SELECT id, name, type, serialization_format FROM topics")
            .map_err(error)?;
        let mut rows = statement.query([]).map_err(error)?;
        let mut text_bytes = 0usize;
        while let Some(row) = rows.next().map_err(error)? {
            if channels.len() == MAX_TOPICS {
                return Err(FormatError::new(format!(
                    "topics: more than the {MAX_TOPICS} topics a bag file may have"
                )));
            }
            let id: i64 = row.get(0).map_err(error)?;
            let id = u32::try_from(id)
                .map_err(|_| FormatError::new(format!("topics: id {id} is out of range")))?;
            let channel = ChannelInfo {
                topic: row.get(1).map_err(error)?,
                schema: row.get(2).map_err(error)?,
                encoding: row.get(3).map_err(error)?,
                schema_record: None,
            };
            text_bytes += channel.topic.len() + channel.schema.len() + channel.encoding.len();
            if text_bytes > TOPIC_TEXT_LIMIT {
                return Err(FormatError::new(format!(
                    "topics: names and types longer than the {} MiB a bag file may have",
                    TOPIC_TEXT_LIMIT >> 20
                )));
            }
            channels.insert(id, channel);
        }
        Ok(channels)
    }

    /// Every message's row id, topic id and time, in row order (their data not read): a
    /// plain scan, so that neither a sort nor a file's index is trusted to end.
    pub(super) fn rows(&self) -> Result<Vec<(i64, u32, u64)>, FormatError> {
        let error = |error| self.budget.error(error);
        self.budget.arm();
        let mut statement = self
            .connection
            .prepare("SELECT rowid, topic_id, timestamp FROM messages")
            .map_err(error)?;
        let mut rows = statement.query([]).map_err(error)?;
        let mut found = Vec::new();
        while let Some(row) = rows.next().map_err(error)? {
            if found.len() == MAX_MESSAGES {
                return Err(FormatError::new(format!(
                    "messages: more than the {MAX_MESSAGES} messages a bag file may have \
                     (split it: ros2 bag convert)"
                )));
            }
            let id: i64 = row.get(0).map_err(error)?;
            let topic_id: i64 = row.get(1).map_err(error)?;
            let timestamp: i64 = row.get(2).map_err(error)?;
            let topic = u32::try_from(topic_id)
                .ok()
                .filter(|id| self.channels.contains_key(id))
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "messages: row {id} is on topic {topic_id}, which the topics table lacks"
                    ))
                })?;
            found.push((id, topic, timestamp.max(0) as u64));
        }
        Ok(found)
    }

    /// The data of message row `id`.
    pub(super) fn data(&self, id: i64) -> Result<Vec<u8>, FormatError> {
        self.blob("SELECT data FROM messages WHERE rowid = ?1", id, None)
    }

    /// The first `most` bytes of message row `id`'s data.
    pub(super) fn prefix(&self, id: i64, most: u64) -> Result<Vec<u8>, FormatError> {
        let most = i64::try_from(most).unwrap_or(i64::MAX);
        self.blob(
            "SELECT substr(data, 1, ?2) FROM messages WHERE rowid = ?1",
            id,
            Some(most),
        )
    }

    fn blob(&self, query: &str, id: i64, most: Option<i64>) -> Result<Vec<u8>, FormatError> {
        let error = |error| self.budget.error(error);
        self.budget.arm();
        let mut statement = self.connection.prepare_cached(query).map_err(error)?;
        let mut rows = match most {
            Some(most) => statement.query([id, most]),
            None => statement.query([id]),
        }
        .map_err(error)?;
        let row = rows
            .next()
            .map_err(error)?
            .ok_or_else(|| FormatError::new(format!("messages: no row {id}")))?;
        let data = row.get_ref(0).map_err(error)?;
        data.as_blob()
            .map(<[u8]>::to_vec)
            .map_err(|_| FormatError::new(format!("messages: row {id}: data is not a blob")))
    }
}
