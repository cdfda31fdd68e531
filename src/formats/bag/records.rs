//! MCAP framing: records (Schema, Channel, Message, Chunk) parsed from bytes in memory with
//! every length checked against the bytes present before anything is allocated, and chunks
//! (none, zstd, lz4) decompressed once each into buffers no larger than they declare.

use super::MCAP_MAGIC;
use crate::formats::FormatError;
use std::collections::BTreeMap;

/// A channel of a bag, as its Channel and Schema records (or a ROS 1 connection, or a sqlite3
/// topic) describe it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    pub topic: String,
    pub schema: String,
    /// `cdr`, `ros1`, ...
    pub encoding: String,
}

/// An MCAP record this reader uses, borrowed from the file or a decompressed chunk.
enum McapRecord<'a> {
    Schema {
        id: u16,
        name: String,
    },
    Channel {
        id: u16,
        schema_id: u16,
        topic: String,
        message_encoding: String,
    },
    Message {
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        data: &'a [u8],
    },
    Chunk {
        uncompressed_size: u64,
        compression: String,
        records: &'a [u8],
    },
    Other,
}

/// What [`for_each_message`] calls for each message: channel id, channel, log time, data.
type MessageVisitor<'v> = dyn FnMut(u32, &ChannelInfo, u64, &[u8]) -> Result<(), FormatError> + 'v;

/// The most a bag's chunks may claim to decompress to: 4x the file plus 64 MiB.
pub(super) fn chunk_limit(file_length: usize) -> u64 {
    (file_length as u64).saturating_mul(4) + 64 * 1024 * 1024
}

/// A bounds-checked little-endian reader over one record's body.
struct RecordBody<'a> {
    bytes: &'a [u8],
    position: usize,
}

impl<'a> RecordBody<'a> {
    fn take(&mut self, length: usize, what: &str) -> Result<&'a [u8], FormatError> {
        let slice = self
            .bytes
            .get(self.position..self.position.saturating_add(length))
            .ok_or_else(|| FormatError::new(format!("{what} runs past the end of its record")))?;
        self.position += length;
        Ok(slice)
    }
    fn u16(&mut self, what: &str) -> Result<u16, FormatError> {
        let raw = self.take(2, what)?;
        Ok(u16::from_le_bytes([raw[0], raw[1]]))
    }
    fn u32(&mut self, what: &str) -> Result<u32, FormatError> {
        let raw = self.take(4, what)?;
        Ok(u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]))
    }
    fn u64(&mut self, what: &str) -> Result<u64, FormatError> {
        let raw = self.take(8, what)?;
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(raw);
        Ok(u64::from_le_bytes(bytes))
    }
    fn string(&mut self, what: &str) -> Result<String, FormatError> {
        let length = self.u32(what)? as usize;
        Ok(String::from_utf8_lossy(self.take(length, what)?).into_owned())
    }
    fn rest(&mut self) -> &'a [u8] {
        let rest = &self.bytes[self.position.min(self.bytes.len())..];
        self.position = self.bytes.len();
        rest
    }
}

/// Parses the records of `bytes` (a data section without magic), every length checked
/// against the bytes present before anything is allocated.
fn parse_records(bytes: &[u8]) -> impl Iterator<Item = Result<McapRecord<'_>, FormatError>> + '_ {
    let mut position = 0usize;
    let mut failed = false;
    std::iter::from_fn(move || {
        if failed || position >= bytes.len() {
            return None;
        }
        let record_start = position;
        let parsed = (|| {
            let header = bytes.get(position..position + 9).ok_or_else(|| {
                FormatError::new(format!("byte {record_start}: a record header is cut off"))
            })?;
            let opcode = header[0];
            let mut length = [0u8; 8];
            length.copy_from_slice(&header[1..9]);
            let length = u64::from_le_bytes(length);
            let body_start = position + 9;
            let body = usize::try_from(length)
                .ok()
                .and_then(|length| bytes.get(body_start..body_start.checked_add(length)?))
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "byte {record_start}: record of {length} bytes runs past the end ({} \
                         bytes left)",
                        bytes.len() - body_start.min(bytes.len())
                    ))
                })?;
            position = body_start + body.len();
            let mut body = RecordBody {
                bytes: body,
                position: 0,
            };
            let fail =
                |error: FormatError| FormatError::new(format!("byte {record_start}: {error}"));
            Ok(match opcode {
                0x03 => McapRecord::Schema {
                    id: body.u16("schema id").map_err(fail)?,
                    name: body.string("schema name").map_err(fail)?,
                },
                0x04 => McapRecord::Channel {
                    id: body.u16("channel id").map_err(fail)?,
                    schema_id: body.u16("channel schema id").map_err(fail)?,
                    topic: body.string("channel topic").map_err(fail)?,
                    message_encoding: body.string("channel message encoding").map_err(fail)?,
                },
                0x05 => McapRecord::Message {
                    channel_id: body.u16("message channel id").map_err(fail)?,
                    sequence: body.u32("message sequence").map_err(fail)?,
                    log_time: body.u64("message log time").map_err(fail)?,
                    data: {
                        body.u64("message publish time").map_err(fail)?;
                        body.rest()
                    },
                },
                0x06 => {
                    body.take(16, "chunk start and end times").map_err(fail)?;
                    let uncompressed_size = body.u64("chunk uncompressed size").map_err(fail)?;
                    body.u32("chunk crc").map_err(fail)?;
                    let compression = body.string("chunk compression").map_err(fail)?;
                    let records_length = body.u64("chunk records length").map_err(fail)?;
                    let records = usize::try_from(records_length)
                        .map_err(|_| fail(FormatError::new("chunk records length overflows")))
                        .and_then(|length| body.take(length, "chunk records").map_err(fail))?;
                    McapRecord::Chunk {
                        uncompressed_size,
                        compression,
                        records,
                    }
                }
                _ => McapRecord::Other,
            })
        })();
        if parsed.is_err() {
            failed = true;
        }
        Some(parsed)
    })
}

/// Visits every message of a bag in file order, with its channel id, channel and log time.
/// Records are parsed here rather than by the mcap crate's reader, which sizes buffers by
/// untrusted string and record lengths (found by this project's robustness tests). Chunks
/// decompress into buffers no larger than their declared size, which may not exceed 4x the
/// file plus 64 MiB.
pub(super) fn for_each_message(
    bytes: &[u8],
    mut visit: impl FnMut(u32, &ChannelInfo, u64, &[u8]) -> Result<(), FormatError>,
) -> Result<BTreeMap<u32, ChannelInfo>, FormatError> {
    struct State {
        schemas: BTreeMap<u16, String>,
        channels: BTreeMap<u32, ChannelInfo>,
        chunk_limit: u64,
    }
    fn walk(
        records: &[u8],
        state: &mut State,
        visit: &mut MessageVisitor<'_>,
        in_chunk: bool,
    ) -> Result<(), FormatError> {
        for record in parse_records(records) {
            let record = record.map_err(|error| {
                if in_chunk {
                    FormatError::new(format!("in a chunk: {error}"))
                } else {
                    error
                }
            })?;
            match record {
                McapRecord::Schema { id, name } => {
                    state.schemas.insert(id, name);
                }
                McapRecord::Channel {
                    id,
                    schema_id,
                    topic,
                    message_encoding,
                } => {
                    let schema = state.schemas.get(&schema_id).cloned().unwrap_or_default();
                    state.channels.insert(
                        u32::from(id),
                        ChannelInfo {
                            topic,
                            schema,
                            encoding: message_encoding,
                        },
                    );
                }
                McapRecord::Message {
                    channel_id,
                    sequence,
                    log_time,
                    data,
                } => {
                    let channel = state.channels.get(&u32::from(channel_id)).ok_or_else(|| {
                        FormatError::new(format!(
                            "message {sequence} is on channel {channel_id}, which no Channel \
                             record declares"
                        ))
                    })?;
                    visit(u32::from(channel_id), channel, log_time, data)?;
                }
                McapRecord::Chunk {
                    uncompressed_size,
                    compression,
                    records,
                } => {
                    if in_chunk {
                        return Err(FormatError::new("a chunk inside a chunk"));
                    }
                    if uncompressed_size > state.chunk_limit {
                        return Err(FormatError::new(format!(
                            "a chunk claims {uncompressed_size} uncompressed bytes, more than \
                             the file can hold"
                        )));
                    }
                    let size = uncompressed_size as usize;
                    let inflated = inflate(&compression, records, size)?;
                    walk(&inflated, state, visit, true)?;
                }
                McapRecord::Other => {}
            }
        }
        Ok(())
    }
    let body = bytes
        .strip_prefix(MCAP_MAGIC)
        .ok_or_else(|| FormatError::new("not an MCAP file: no MCAP magic at the start"))?;
    // The end magic is optional here: a bag cut short still gives the frames it holds up to
    // the first damaged record, which is then the error.
    let body = body.strip_suffix(MCAP_MAGIC).unwrap_or(body);
    let mut state = State {
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        chunk_limit: chunk_limit(bytes.len()),
    };
    walk(body, &mut state, &mut visit, false)?;
    Ok(state.channels)
}

/// Decompresses a chunk's records into exactly `size` bytes.
fn inflate<'a>(
    compression: &str,
    records: &'a [u8],
    size: usize,
) -> Result<std::borrow::Cow<'a, [u8]>, FormatError> {
    let inflated: std::borrow::Cow<'a, [u8]> = match compression {
        "" => records.into(),
        "zstd" => zstd::bulk::decompress(records, size)
            .map_err(|error| FormatError::new(format!("zstd chunk: {error}")))?
            .into(),
        "lz4" => {
            use std::io::Read;
            let decoder = lz4::Decoder::new(records)
                .map_err(|error| FormatError::new(format!("lz4 chunk: {error}")))?;
            let mut out = Vec::with_capacity(size);
            decoder
                .take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|error| FormatError::new(format!("lz4 chunk: {error}")))?;
            out.into()
        }
        other => {
            return Err(FormatError::new(format!(
                "a chunk uses compression `{other}`, not zstd or lz4"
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
