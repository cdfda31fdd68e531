//! The walk over a bag file's records that finds every message: MCAP records (Schema,
//! Channel, Message, Chunk, up to DataEnd) and ROS 1 records (connections, message data,
//! chunks), each length checked against the bytes present before anything is read. An
//! uncompressed chunk is walked in place by its record headers; a compressed one is
//! decompressed (no larger than it declares, at most 4x the file plus 64 MiB and a tenth of
//! the bag's budget, all chunks together within it: [`super::part::Meter`]) and walked in
//! memory.

use super::ChunkRef;
use super::part::PartIndex;
use super::read::inflate;
use crate::formats::FormatError;
use crate::formats::bag::container::Container;
use crate::formats::bag::records::{ChannelInfo, McapRecord, chunk_limit, parse_records};
use crate::formats::bag::ros1;
use crate::formats::positional::read_exact_at;
use std::borrow::Cow;
use std::fs::File;

/// Bytes to walk: a file read piece by piece, or a decompressed chunk in memory.
pub(super) trait Source {
    fn len(&self) -> u64;
    /// `length` bytes at `offset`, refused when they run past the end.
    fn bytes(&self, offset: u64, length: u64, what: &str) -> Result<Cow<'_, [u8]>, FormatError>;
}

pub(super) struct FileSource<'f> {
    pub(super) file: &'f File,
    pub(super) length: u64,
}

fn past_end(what: &str, offset: u64, length: u64, size: u64) -> FormatError {
    FormatError::new(format!(
        "byte {offset}: {what} of {length} bytes runs past the end ({} bytes left)",
        size.saturating_sub(offset)
    ))
}

impl Source for FileSource<'_> {
    fn len(&self) -> u64 {
        self.length
    }
    fn bytes(&self, offset: u64, length: u64, what: &str) -> Result<Cow<'_, [u8]>, FormatError> {
        if offset
            .checked_add(length)
            .is_none_or(|end| end > self.length)
        {
            return Err(past_end(what, offset, length, self.length));
        }
        let mut buffer = vec![0u8; length as usize];
        read_exact_at(self.file, &mut buffer, offset)
            .map_err(|error| FormatError::new(format!("byte {offset}: cannot read: {error}")))?;
        Ok(Cow::Owned(buffer))
    }
}

/// Bytes in memory: a decompressed chunk, or a whole bag handed over.
pub(super) struct Memory<'m>(pub(super) &'m [u8]);

impl Source for Memory<'_> {
    fn len(&self) -> u64 {
        self.0.len() as u64
    }
    fn bytes(&self, offset: u64, length: u64, what: &str) -> Result<Cow<'_, [u8]>, FormatError> {
        offset
            .checked_add(length)
            .and_then(|end| {
                self.0
                    .get(usize::try_from(offset).ok()?..usize::try_from(end).ok()?)
            })
            .map(Cow::Borrowed)
            .ok_or_else(|| past_end(what, offset, length, self.len()))
    }
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([bytes[at], bytes[at + 1]])
}
fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}
fn u64_at(bytes: &[u8], at: usize) -> u64 {
    let mut raw = [0u8; 8];
    raw.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(raw)
}

const MCAP_SCHEMA: u8 = 0x03;
const MCAP_CHANNEL: u8 = 0x04;
const MCAP_MESSAGE: u8 = 0x05;
const MCAP_CHUNK: u8 = 0x06;
const MCAP_DATA_END: u8 = 0x0F;
/// The longest name of a chunk's compression taken (`zstd`, `lz4`).
const MCAP_COMPRESSION_NAME: u64 = 64;
/// A Message record's fields before its data: channel id, sequence, log and publish time.
const MCAP_MESSAGE_HEADER: u64 = 2 + 4 + 8 + 8;

/// Walks an MCAP file's data section, up to its DataEnd record.
pub(super) fn walk_mcap_file(
    file: &FileSource<'_>,
    walked: &mut PartIndex<'_>,
    progress: &mut dyn FnMut(f32),
) -> Result<(), FormatError> {
    let magic = crate::formats::bag::MCAP_MAGIC;
    let length = file.len();
    let start = file.bytes(0, (magic.len() as u64).min(length), "the magic")?;
    if start.as_ref() != magic {
        return Err(FormatError::new(
            "not an MCAP file: no MCAP magic at the start",
        ));
    }
    let end_magic = length
        .checked_sub(magic.len() as u64)
        .filter(|&at| at >= magic.len() as u64)
        .and_then(|at| file.bytes(at, magic.len() as u64, "the end magic").ok())
        .is_some_and(|bytes| bytes.as_ref() == magic);
    let end = if end_magic {
        length - magic.len() as u64
    } else {
        length
    };
    let limit = chunk_limit(usize::try_from(length).unwrap_or(usize::MAX));
    walked.limit = limit;
    walk_mcap(file, magic.len() as u64, end, None, false, walked, progress)
}

/// Walks the MCAP records of `source[start..end]`; `chunk` is the compressed chunk they were
/// decompressed from (`None`: the file itself).
pub(super) fn walk_mcap(
    source: &dyn Source,
    start: u64,
    end: u64,
    chunk: Option<u32>,
    inside_chunk: bool,
    walked: &mut PartIndex<'_>,
    progress: &mut dyn FnMut(f32),
) -> Result<(), FormatError> {
    let in_chunk = |error: FormatError| match chunk {
        Some(_) => error.within("in a chunk"),
        None => error,
    };
    let mut position = start;
    while position < end {
        let record_start = position;
        let header = source
            .bytes(position, 9.min(end - position), "a record header")
            .map_err(in_chunk)?;
        if header.len() < 9 {
            return Err(in_chunk(FormatError::new(format!(
                "byte {record_start}: a record header is cut off"
            ))));
        }
        let opcode = header[0];
        let body_length = u64_at(&header, 1);
        let body_start = position + 9;
        if body_start
            .checked_add(body_length)
            .is_none_or(|body_end| body_end > end)
        {
            return Err(in_chunk(FormatError::new(format!(
                "byte {record_start}: record of {body_length} bytes runs past the end ({} bytes \
                 left)",
                end - body_start.min(end)
            ))));
        }
        position = body_start + body_length;
        let fail =
            |error: &str| in_chunk(FormatError::new(format!("byte {record_start}: {error}")));
        match opcode {
            MCAP_SCHEMA | MCAP_CHANNEL => {
                if body_length > walked.meter.chunk_limit() {
                    return Err(fail(&format!(
                        "a record of {body_length} bytes describes a channel"
                    )));
                }
                let record = source
                    .bytes(record_start, 9 + body_length, "a record")
                    .map_err(in_chunk)?;
                for parsed in parse_records(&record) {
                    match parsed.map_err(in_chunk)? {
                        McapRecord::Schema { id, name, record } => {
                            walked.add_schema(id, name, record).map_err(in_chunk)?;
                        }
                        McapRecord::Channel {
                            id,
                            schema_id,
                            topic,
                            message_encoding,
                        } => {
                            let (schema, schema_record) =
                                walked.schemas.get(&schema_id).cloned().unwrap_or_default();
                            walked
                                .add_channel(
                                    u32::from(id),
                                    ChannelInfo {
                                        topic,
                                        schema,
                                        encoding: message_encoding,
                                        schema_record,
                                    },
                                )
                                .map_err(in_chunk)?;
                        }
                        _ => {}
                    }
                }
            }
            MCAP_MESSAGE => {
                if body_length < MCAP_MESSAGE_HEADER {
                    return Err(fail("message header runs past the end of its record"));
                }
                let fields = source
                    .bytes(body_start, MCAP_MESSAGE_HEADER, "a message header")
                    .map_err(in_chunk)?;
                let channel = u32::from(u16_at(&fields, 0));
                let log_time = u64_at(&fields, 6);
                walked
                    .add_message(
                        source,
                        channel,
                        log_time,
                        chunk,
                        (
                            body_start + MCAP_MESSAGE_HEADER,
                            body_length - MCAP_MESSAGE_HEADER,
                        ),
                    )
                    .map_err(in_chunk)?;
            }
            MCAP_CHUNK => {
                if inside_chunk {
                    return Err(fail("a chunk inside a chunk"));
                }
                // start and end times, uncompressed size, crc, compression's length.
                const FIXED: u64 = 8 + 8 + 8 + 4 + 4;
                if body_length < FIXED {
                    return Err(fail("chunk header runs past the end of its record"));
                }
                let fixed = source.bytes(body_start, FIXED, "a chunk header")?;
                let size = u64_at(&fixed, 16);
                let compression_length = u64::from(u32_at(&fixed, 28));
                if compression_length > MCAP_COMPRESSION_NAME {
                    return Err(fail(&format!(
                        "a chunk's compression is named in {compression_length} bytes"
                    )));
                }
                if FIXED + compression_length + 8 > body_length {
                    return Err(fail("chunk compression runs past the end of its record"));
                }
                let compression = String::from_utf8_lossy(&source.bytes(
                    body_start + FIXED,
                    compression_length,
                    "a chunk's compression",
                )?)
                .into_owned();
                let records_at = body_start + FIXED + compression_length;
                let records_length = u64_at(&source.bytes(records_at, 8, "a chunk")?, 0);
                let records_start = records_at + 8;
                if records_start
                    .checked_add(records_length)
                    .is_none_or(|records_end| records_end > position)
                {
                    return Err(fail("chunk records run past the end of its record"));
                }
                if size > walked.limit {
                    return Err(fail(&format!(
                        "a chunk claims {size} uncompressed bytes, more than the file can hold"
                    )));
                }
                if compression.is_empty() {
                    if size != records_length {
                        return Err(fail(&format!(
                            "an uncompressed chunk holds {records_length} bytes, not the \
                             declared {size}"
                        )));
                    }
                    walk_mcap(
                        source,
                        records_start,
                        records_start + records_length,
                        None,
                        true,
                        walked,
                        &mut |_| {},
                    )
                    .map_err(|error| error.within("in a chunk"))?;
                } else {
                    let chunk_ref = ChunkRef {
                        part: walked.part,
                        offset: records_start,
                        length: records_length,
                        size,
                        compression,
                        container: Container::Mcap,
                    };
                    walked
                        .meter
                        .charge_chunk(records_length, size)
                        .map_err(|error| {
                            in_chunk(error.within(format_args!("byte {record_start}")))
                        })?;
                    let compressed = source.bytes(records_start, records_length, "a chunk")?;
                    let inflated = inflate(&chunk_ref, &compressed)?;
                    let number = walked.add_chunk(chunk_ref)?;
                    walk_mcap(
                        &Memory(inflated.as_ref()),
                        0,
                        size,
                        Some(number),
                        true,
                        walked,
                        &mut |_| {},
                    )?;
                }
            }
            MCAP_DATA_END if !inside_chunk => break,
            _ => {}
        }
        if !inside_chunk {
            progress(position as f32 / end.max(1) as f32);
        }
    }
    Ok(())
}

/// Walks a ROS 1 bag's records.
pub(super) fn walk_ros1_file(
    file: &FileSource<'_>,
    walked: &mut PartIndex<'_>,
    progress: &mut dyn FnMut(f32),
) -> Result<(), FormatError> {
    let magic = ros1::ROS1_MAGIC;
    let start = file.bytes(0, (magic.len() as u64).min(file.len()), "the magic")?;
    if start.as_ref() != magic {
        return Err(FormatError::new(
            "not a ROS 1 bag: no `#ROSBAG V2.0` line at the start",
        ));
    }
    let limit = chunk_limit(usize::try_from(file.len()).unwrap_or(usize::MAX));
    walked.limit = limit;
    walk_ros1(
        file,
        magic.len() as u64,
        file.len(),
        None,
        false,
        walked,
        progress,
    )
}

/// Walks the ROS 1 records of `source[start..end]`; `chunk` is the compressed chunk they
/// were decompressed from (`None`: the file itself).
pub(super) fn walk_ros1(
    source: &dyn Source,
    start: u64,
    end: u64,
    chunk: Option<u32>,
    inside_chunk: bool,
    walked: &mut PartIndex<'_>,
    progress: &mut dyn FnMut(f32),
) -> Result<(), FormatError> {
    let mut position = start;
    while position < end {
        let record_start = position;
        let cut = |what: &str| FormatError::new(format!("byte {record_start}: {what} is cut off"));
        if end - position < 4 {
            return Err(cut("a record header"));
        }
        let header_length = u64::from(u32_at(&source.bytes(position, 4, "a record")?, 0));
        let header_start = position + 4;
        if header_start + header_length + 4 > end {
            return Err(FormatError::new(format!(
                "byte {record_start}: a record header of {header_length} bytes runs past the end"
            )));
        }
        if header_length > walked.meter.chunk_limit() {
            return Err(FormatError::new(format!(
                "byte {record_start}: a record header of {header_length} bytes"
            )));
        }
        let header = source.bytes(header_start, header_length, "a record header")?;
        let data_length_at = header_start + header_length;
        let data_length = u64::from(u32_at(&source.bytes(data_length_at, 4, "a record")?, 0));
        let data_start = data_length_at + 4;
        if data_start + data_length > end {
            return Err(FormatError::new(format!(
                "byte {record_start}: a record body of {data_length} bytes runs past the end ({} \
                 bytes left)",
                end - data_start
            )));
        }
        position = data_start + data_length;
        let record_base = usize::try_from(record_start).unwrap_or(usize::MAX);
        let record = ros1::Record {
            fields: ros1::header_fields(&header, record_base)?,
            body: &[],
            start: record_base,
        };
        match record.op()? {
            ros1::OP_MESSAGE_DATA => {
                let connection = record.u32_field("conn")?;
                let time = ros1::time_field(&record)?;
                walked.add_message(source, connection, time, chunk, (data_start, data_length))?;
            }
            ros1::OP_CONNECTION => {
                if data_length > walked.meter.chunk_limit() {
                    return Err(FormatError::new(format!(
                        "byte {record_start}: a connection record of {data_length} bytes"
                    )));
                }
                let body = source.bytes(data_start, data_length, "a connection record")?;
                let record = ros1::Record {
                    body: &body,
                    ..record
                };
                let (id, info) = ros1::connection_info(&record)?;
                walked.add_channel(id, info)?;
            }
            ros1::OP_CHUNK if !inside_chunk => {
                let size = u64::from(record.u32_field("size")?);
                if size > walked.limit {
                    return Err(FormatError::new(format!(
                        "byte {record_start}: a chunk claims {size} uncompressed bytes, more \
                         than the file can hold"
                    )));
                }
                let compression = record.required("compression")?;
                let in_chunk = |error: FormatError| {
                    error.within(format_args!("in the chunk at byte {record_start}"))
                };
                if compression == b"none" {
                    if size != data_length {
                        return Err(FormatError::new(format!(
                            "byte {record_start}: a chunk decompresses to {data_length} bytes, \
                             not the declared {size}"
                        )));
                    }
                    walk_ros1(
                        source,
                        data_start,
                        position,
                        None,
                        true,
                        walked,
                        &mut |_| {},
                    )
                    .map_err(in_chunk)?;
                } else {
                    let chunk_ref = ChunkRef {
                        part: walked.part,
                        offset: data_start,
                        length: data_length,
                        size,
                        compression: String::from_utf8_lossy(compression).into_owned(),
                        container: Container::Ros1,
                    };
                    let at_chunk =
                        |e: FormatError| FormatError::new(format!("byte {record_start}: {e}"));
                    walked
                        .meter
                        .charge_chunk(data_length, size)
                        .map_err(at_chunk)?;
                    let compressed = source.bytes(data_start, data_length, "a chunk")?;
                    let inflated = inflate(&chunk_ref, &compressed).map_err(at_chunk)?;
                    let number = walked.add_chunk(chunk_ref)?;
                    walk_ros1(
                        &Memory(inflated.as_ref()),
                        0,
                        size,
                        Some(number),
                        true,
                        walked,
                        &mut |_| {},
                    )
                    .map_err(in_chunk)?;
                }
            }
            _ => {}
        }
        if !inside_chunk {
            progress(position as f32 / end.max(1) as f32);
        }
    }
    Ok(())
}
