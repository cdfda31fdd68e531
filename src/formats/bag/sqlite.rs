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

/// Visits every message of a `.db3` bag in time order, with its topic id, topic and time.
pub(super) fn for_each_message(
    path: &Path,
    mut visit: impl FnMut(u32, &ChannelInfo, u64, &[u8]) -> Result<(), FormatError>,
) -> Result<BTreeMap<u32, ChannelInfo>, FormatError> {
    let connection = Connection::open_with_flags(
        uri(path),
        OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_URI
            | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(sqlite_error)?;
    let mut topics: BTreeMap<u32, ChannelInfo> = BTreeMap::new();
    {
        let mut statement = connection
            .prepare("SELECT id, name, type, serialization_format FROM topics")
            .map_err(sqlite_error)?;
        let mut rows = statement.query([]).map_err(sqlite_error)?;
        while let Some(row) = rows.next().map_err(sqlite_error)? {
            let id: i64 = row.get(0).map_err(sqlite_error)?;
            let id = u32::try_from(id)
                .map_err(|_| FormatError::new(format!("topics: id {id} is out of range")))?;
            topics.insert(
                id,
                ChannelInfo {
                    topic: row.get(1).map_err(sqlite_error)?,
                    schema: row.get(2).map_err(sqlite_error)?,
                    encoding: row.get(3).map_err(sqlite_error)?,
                },
            );
        }
    }
    let mut statement = connection
        .prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")
        .map_err(sqlite_error)?;
    let mut rows = statement.query([]).map_err(sqlite_error)?;
    let mut index = 0usize;
    while let Some(row) = rows.next().map_err(sqlite_error)? {
        let topic_id: i64 = row.get(0).map_err(sqlite_error)?;
        let timestamp: i64 = row.get(1).map_err(sqlite_error)?;
        let data = row.get_ref(2).map_err(sqlite_error)?;
        let data = data
            .as_blob()
            .map_err(|_| FormatError::new(format!("messages: row {index}: data is not a blob")))?;
        let topic = u32::try_from(topic_id)
            .ok()
            .and_then(|id| topics.get(&id).map(|topic| (id, topic)));
        let Some((id, topic)) = topic else {
            return Err(FormatError::new(format!(
                "messages: row {index} is on topic {topic_id}, which the topics table lacks"
            )));
        };
        visit(id, topic, timestamp.max(0) as u64, data)?;
        index += 1;
    }
    Ok(topics)
}
