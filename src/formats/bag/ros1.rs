//! ROS 1 bags (format 2.0), parsed from bytes in memory: records of a length-prefixed header
//! of `name=value` fields and a length-prefixed body; chunks (none, bz2, lz4) decompressed
//! once each into buffers no larger than they declare; connection records give each message's
//! topic and type. Every length is checked against the bytes present before anything is
//! allocated.

use super::records::{ChannelInfo, chunk_limit};
use crate::formats::FormatError;
use std::collections::BTreeMap;

pub const ROS1_MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MESSAGE_DATA: u8 = 0x02;
const OP_CHUNK: u8 = 0x05;
const OP_CONNECTION: u8 = 0x07;

/// `name=value` header fields, borrowed.
type Fields<'a> = Vec<(&'a [u8], &'a [u8])>;

/// One record: its header fields and body, borrowed.
struct Record<'a> {
    fields: Fields<'a>,
    body: &'a [u8],
    start: usize,
}

impl<'a> Record<'a> {
    fn field(&self, name: &str) -> Option<&'a [u8]> {
        self.fields
            .iter()
            .find(|(field, _)| *field == name.as_bytes())
            .map(|(_, value)| *value)
    }

    fn required(&self, name: &str) -> Result<&'a [u8], FormatError> {
        self.field(name).ok_or_else(|| {
            FormatError::new(format!(
                "byte {}: a record has no `{name}` field",
                self.start
            ))
        })
    }

    fn u32_field(&self, name: &str) -> Result<u32, FormatError> {
        let value = self.required(name)?;
        let raw: [u8; 4] = value.try_into().map_err(|_| {
            FormatError::new(format!(
                "byte {}: field `{name}` has {} bytes, not 4",
                self.start,
                value.len()
            ))
        })?;
        Ok(u32::from_le_bytes(raw))
    }

    fn op(&self) -> Result<u8, FormatError> {
        match self.required("op")? {
            [op] => Ok(*op),
            other => Err(FormatError::new(format!(
                "byte {}: field `op` has {} bytes, not 1",
                self.start,
                other.len()
            ))),
        }
    }
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let raw = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]))
}

/// The records of `bytes`, each length checked against the bytes present.
fn records(bytes: &[u8], base: usize) -> impl Iterator<Item = Result<Record<'_>, FormatError>> {
    let mut position = 0usize;
    let mut failed = false;
    std::iter::from_fn(move || {
        if failed || position >= bytes.len() {
            return None;
        }
        let start = base + position;
        let cut = |what: &str| FormatError::new(format!("byte {start}: {what} is cut off"));
        let parsed = (|| {
            let header_length = u32_at(bytes, position).ok_or_else(|| cut("a record header"))?;
            let header_start = position + 4;
            let header = bytes
                .get(header_start..header_start.saturating_add(header_length as usize))
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "byte {start}: a record header of {header_length} bytes runs past the end"
                    ))
                })?;
            let body_length_at = header_start + header.len();
            let body_length = u32_at(bytes, body_length_at).ok_or_else(|| cut("a record"))?;
            let body_start = body_length_at + 4;
            let body = bytes
                .get(body_start..body_start.saturating_add(body_length as usize))
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "byte {start}: a record body of {body_length} bytes runs past the end \
                         ({} bytes left)",
                        bytes.len().saturating_sub(body_start)
                    ))
                })?;
            position = body_start + body.len();
            Ok(Record {
                fields: header_fields(header, start)?,
                body,
                start,
            })
        })();
        failed = parsed.is_err();
        Some(parsed)
    })
}

/// `name=value` fields, each after its u32 length.
fn header_fields(mut header: &[u8], start: usize) -> Result<Fields<'_>, FormatError> {
    let mut fields = Vec::new();
    while !header.is_empty() {
        let length = u32_at(header, 0).ok_or_else(|| {
            FormatError::new(format!("byte {start}: a header field length is cut off"))
        })? as usize;
        let field = header
            .get(4..4usize.saturating_add(length))
            .ok_or_else(|| {
                FormatError::new(format!(
                    "byte {start}: a header field of {length} bytes runs past its header"
                ))
            })?;
        let equals = field
            .iter()
            .position(|&b| b == b'=')
            .ok_or_else(|| FormatError::new(format!("byte {start}: a header field has no `=`")))?;
        fields.push((&field[..equals], &field[equals + 1..]));
        header = &header[4 + length..];
    }
    Ok(fields)
}

/// The `name=value` fields of a connection record's body (topic, type, ...), as text.
fn connection_info(record: &Record<'_>) -> Result<(u32, ChannelInfo), FormatError> {
    let id = record.u32_field("conn")?;
    let body_fields = header_fields(record.body, record.start)?;
    let text = |name: &str| {
        body_fields
            .iter()
            .find(|(field, _)| *field == name.as_bytes())
            .map(|(_, value)| String::from_utf8_lossy(value).into_owned())
    };
    let topic = text("topic")
        .or_else(|| {
            record
                .field("topic")
                .map(|t| String::from_utf8_lossy(t).into_owned())
        })
        .unwrap_or_default();
    Ok((
        id,
        ChannelInfo {
            topic,
            schema: text("type").unwrap_or_default(),
            encoding: "ros1".to_owned(),
        },
    ))
}

/// Decompresses a chunk's records into exactly `size` bytes.
fn inflate<'a>(
    compression: &[u8],
    data: &'a [u8],
    size: usize,
) -> Result<std::borrow::Cow<'a, [u8]>, FormatError> {
    use std::io::Read;
    let read_all = |reader: &mut dyn Read, name: &str| {
        let mut out = Vec::with_capacity(size);
        reader
            .take(size as u64 + 1)
            .read_to_end(&mut out)
            .map_err(|error| FormatError::new(format!("{name} chunk: {error}")))?;
        Ok::<_, FormatError>(out)
    };
    let inflated: std::borrow::Cow<'a, [u8]> = match compression {
        b"none" => data.into(),
        b"bz2" => read_all(&mut bzip2::read::BzDecoder::new(data), "bz2")?.into(),
        b"lz4" => {
            let mut decoder = lz4::Decoder::new(data)
                .map_err(|error| FormatError::new(format!("lz4 chunk: {error}")))?;
            read_all(&mut decoder, "lz4")?.into()
        }
        other => {
            return Err(FormatError::new(format!(
                "a chunk uses compression `{}`, not none, bz2 or lz4",
                String::from_utf8_lossy(other)
            )));
        }
    };
    if inflated.len() != size {
        return Err(FormatError::new(format!(
            "a chunk decompresses to {} bytes, not the declared {size}",
            inflated.len()
        )));
    }
    Ok(inflated)
}

/// Visits every message of a ROS 1 bag in file order, with its connection id, connection and
/// receive time; returns the connections.
pub(super) fn for_each_message(
    bytes: &[u8],
    mut visit: impl FnMut(u32, &ChannelInfo, u64, &[u8]) -> Result<(), FormatError>,
) -> Result<BTreeMap<u32, ChannelInfo>, FormatError> {
    let body = bytes
        .strip_prefix(ROS1_MAGIC)
        .ok_or_else(|| FormatError::new("not a ROS 1 bag: no `#ROSBAG V2.0` line at the start"))?;
    let base = ROS1_MAGIC.len();
    let limit = chunk_limit(bytes.len());
    // Connection records sit in the chunks before their messages and again after the last
    // chunk; those after it are read first, so that a message never waits for its topic.
    let mut connections: BTreeMap<u32, ChannelInfo> = BTreeMap::new();
    for record in records(body, base) {
        let Ok(record) = record else { break };
        if record.op() == Ok(OP_CONNECTION) {
            let (id, info) = connection_info(&record)?;
            connections.insert(id, info);
        }
    }
    let mut visit_message = |record: &Record<'_>, connections: &BTreeMap<u32, ChannelInfo>| {
        let id = record.u32_field("conn")?;
        let time = record.required("time")?;
        let time: [u8; 8] = time.try_into().map_err(|_| {
            FormatError::new(format!(
                "byte {}: field `time` is not 8 bytes",
                record.start
            ))
        })?;
        let seconds = u32::from_le_bytes([time[0], time[1], time[2], time[3]]);
        let nanoseconds = u32::from_le_bytes([time[4], time[5], time[6], time[7]]);
        let time_ns = u64::from(seconds) * 1_000_000_000 + u64::from(nanoseconds);
        let connection = connections.get(&id).ok_or_else(|| {
            FormatError::new(format!(
                "byte {}: a message is on connection {id}, which no connection record declares",
                record.start
            ))
        })?;
        visit(id, connection, time_ns, record.body)
    };
    for record in records(body, base) {
        let record = record?;
        match record.op()? {
            OP_CHUNK => {
                let size = u64::from(record.u32_field("size")?);
                if size > limit {
                    return Err(FormatError::new(format!(
                        "byte {}: a chunk claims {size} uncompressed bytes, more than the file \
                         can hold",
                        record.start
                    )));
                }
                let compression = record.required("compression")?;
                let inflated = inflate(compression, record.body, size as usize)
                    .map_err(|e| FormatError::new(format!("byte {}: {e}", record.start)))?;
                for inner in records(&inflated, 0) {
                    let inner = inner.map_err(|error| {
                        FormatError::new(format!("in the chunk at byte {}: {error}", record.start))
                    })?;
                    match inner.op()? {
                        OP_CONNECTION => {
                            let (id, info) = connection_info(&inner)?;
                            connections.insert(id, info);
                        }
                        OP_MESSAGE_DATA => visit_message(&inner, &connections)?,
                        _ => {}
                    }
                }
            }
            OP_CONNECTION => {
                let (id, info) = connection_info(&record)?;
                connections.insert(id, info);
            }
            OP_MESSAGE_DATA => visit_message(&record, &connections)?,
            _ => {}
        }
    }
    Ok(connections)
}
