//! ROS 2 sqlite3 bags (`.db3`, rosbag2's default storage before Iron): the `topics` table
//! gives each topic's name, type and serialization, `messages` the messages in time order.
//! Read through SQLite itself (`rusqlite`, bundled), opened read-only and immutable so that a
//! bag on a read-only disk opens and nothing is written beside it; a damaged file is SQLite's
//! error, in one line.

use super::records::ChannelInfo;
use crate::formats::FormatError;
use rusqlite::{Connection, OpenFlags};
use std::collections::BTreeMap;
use std::path::Path;

/// The first bytes of every SQLite 3 database.
pub const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// A `file:` URI for `path`, every byte but unreserved ones percent-encoded.
fn uri(path: &Path) -> String {
    let mut uri = String::from("file:");
    for &byte in path.as_os_str().as_encoded_bytes() {
        if byte.is_ascii_alphanumeric() || b"/-_.~".contains(&byte) {
            uri.push(char::from(byte));
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri.push_str("?immutable=1");
    uri
}

fn sqlite_error(error: rusqlite::Error) -> FormatError {
    FormatError::new(format!("sqlite: {}", error.to_string().replace('\n', " ")))
}

/// An open `.db3` bag: its topics, and its messages read by row.
pub(super) struct Reader {
    connection: Connection,
    /// Topic id -> topic.
    pub(super) channels: BTreeMap<u32, ChannelInfo>,
}

impl Reader {
    /// Opens a `.db3` file read-only and reads its `topics` table.
    pub(super) fn open(path: &Path) -> Result<Reader, FormatError> {
        let connection = Connection::open_with_flags(
            uri(path),
            OpenFlags::SQLITE_OPEN_READ_ONLY
                | OpenFlags::SQLITE_OPEN_URI
                | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(sqlite_error)?;
        let mut channels: BTreeMap<u32, ChannelInfo> = BTreeMap::new();
        {
            let mut statement = connection
                .prepare("SELECT id, name, type, serialization_format FROM topics")
                .map_err(sqlite_error)?;
            let mut rows = statement.query([]).map_err(sqlite_error)?;
            while let Some(row) = rows.next().map_err(sqlite_error)? {
                let id: i64 = row.get(0).map_err(sqlite_error)?;
                let id = u32::try_from(id)
                    .map_err(|_| FormatError::new(format!("topics: id {id} is out of range")))?;
                channels.insert(
                    id,
                    ChannelInfo {
                        topic: row.get(1).map_err(sqlite_error)?,
                        schema: row.get(2).map_err(sqlite_error)?,
                        encoding: row.get(3).map_err(sqlite_error)?,
                    },
                );
            }
        }
        Ok(Reader {
            connection,
            channels,
        })
    }

    /// Every message's row id, topic id and time, in time order (their data not read).
    pub(super) fn rows(&self) -> Result<Vec<(i64, u32, u64)>, FormatError> {
        let mut statement = self
            .connection
            .prepare("SELECT id, topic_id, timestamp FROM messages ORDER BY timestamp, id")
            .map_err(sqlite_error)?;
        let mut rows = statement.query([]).map_err(sqlite_error)?;
        let mut found = Vec::new();
        while let Some(row) = rows.next().map_err(sqlite_error)? {
            let id: i64 = row.get(0).map_err(sqlite_error)?;
            let topic_id: i64 = row.get(1).map_err(sqlite_error)?;
            let timestamp: i64 = row.get(2).map_err(sqlite_error)?;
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
        self.blob("SELECT data FROM messages WHERE id = ?1", id, None)
    }

    /// The first `most` bytes of message row `id`'s data.
    pub(super) fn prefix(&self, id: i64, most: u64) -> Result<Vec<u8>, FormatError> {
        let most = i64::try_from(most).unwrap_or(i64::MAX);
        self.blob(
            "SELECT substr(data, 1, ?2) FROM messages WHERE id = ?1",
            id,
            Some(most),
        )
    }

    fn blob(&self, query: &str, id: i64, most: Option<i64>) -> Result<Vec<u8>, FormatError> {
        let mut statement = self
            .connection
            .prepare_cached(query)
            .map_err(sqlite_error)?;
        let mut rows = match most {
            Some(most) => statement.query([id, most]),
            None => statement.query([id]),
        }
        .map_err(sqlite_error)?;
        let row = rows
            .next()
            .map_err(sqlite_error)?
            .ok_or_else(|| FormatError::new(format!("messages: no row {id}")))?;
        let data = row.get_ref(0).map_err(sqlite_error)?;
        data.as_blob()
            .map(<[u8]>::to_vec)
            .map_err(|_| FormatError::new(format!("messages: row {id}: data is not a blob")))
    }
}
