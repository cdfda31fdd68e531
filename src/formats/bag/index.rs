//! A bag opened by where its messages are, not by their bytes: one walk over the record
//! headers of each file (MCAP, ROS 1) or the rows of its `messages` table (sqlite3) notes
//! every message's channel, receive time and place, and a message's bytes are read when they
//! are asked for. An uncompressed chunk is walked by reading its record headers only; a
//! compressed one is decompressed once on the walk and again when a message in it is read,
//! the last two kept. Memory grows with the number of messages, not their size. Records are
//! walked here rather than by the mcap crate's reader, which sizes buffers by untrusted
//! string and record lengths (found by this project's robustness tests).

use super::container::{BagPart, Container};
use super::records::{ChannelInfo, McapRecord, chunk_limit, parse_records};
use super::{records, ros1, sqlite};
use crate::formats::{FileError, FormatError};
use std::borrow::Cow;
use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Where a message's bytes are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Location {
    /// `length` bytes at `offset` of a part's file, or of a decompressed chunk.
    Span {
        part: u16,
        chunk: Option<u32>,
        offset: u64,
        length: u64,
    },
    /// Row `id` of a sqlite3 part's `messages` table.
    Row { part: u16, id: i64 },
}

/// One message of a bag: its channel key, receive time and place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MessageRef {
    pub channel: u32,
    pub log_time: u64,
    location: Location,
}

impl MessageRef {
    /// The message's length in bytes, when the container tells it without reading it.
    pub fn length(&self) -> Option<u64> {
        match self.location {
            Location::Span { length, .. } => Some(length),
            Location::Row { .. } => None,
        }
    }
}

/// A compressed chunk: where its compressed bytes are and what they decompress to.
#[derive(Clone, Debug)]
struct ChunkRef {
    part: u16,
    offset: u64,
    length: u64,
    size: u64,
    compression: String,
    container: Container,
}

/// An open file of a bag.
enum Opened {
    File {
        file: File,
        length: u64,
    },
    /// A bag handed over in memory (an MCAP or ROS 1 file's bytes).
    Memory(Vec<u8>),
    Sqlite(Mutex<sqlite::Reader>),
}

/// A bag's channels and the place of every message, its files kept open.
pub struct BagIndex {
    path: PathBuf,
    container: Container,
    files: Vec<Opened>,
    /// Channel key -> channel (split files of one recording share keys).
    pub channels: BTreeMap<u32, ChannelInfo>,
    /// Channel key -> its messages in receive-time order.
    pub messages: BTreeMap<u32, Vec<MessageRef>>,
    chunks: Vec<ChunkRef>,
    /// The last decompressed chunks read.
    cache: Mutex<VecDeque<(u32, Arc<Vec<u8>>)>>,
}

/// How many decompressed chunks are kept.
const CACHED_CHUNKS: usize = 2;

impl BagIndex {
    /// Walks `parts` (the files of the bag at `path`), calling `progress` with the fraction
    /// of bytes walked.
    pub fn open(
        path: &Path,
        parts: &[BagPart],
        progress: &mut dyn FnMut(f32),
    ) -> Result<BagIndex, FileError> {
        let container = parts.first().map_or(Container::Mcap, |part| part.container);
        let mut index = BagIndex {
            path: path.to_owned(),
            container,
            files: Vec::with_capacity(parts.len()),
            channels: BTreeMap::new(),
            messages: BTreeMap::new(),
            chunks: Vec::new(),
            cache: Mutex::new(VecDeque::new()),
        };
        let total = parts.len().max(1) as f32;
        for (number, part) in parts.iter().enumerate() {
            let part_number = u16::try_from(number)
                .map_err(|_| FileError::new(path, "more than 65535 files in one bag"))?;
            let mut walked = PartIndex::new(part_number);
            let opened = match part.container {
                Container::Sqlite => {
                    let reader = sqlite::Reader::open(&part.path)
                        .map_err(|error| error.in_file(&part.path))?;
                    walked.channels = reader.channels.clone();
                    for (id, channel, time) in
                        reader.rows().map_err(|error| error.in_file(&part.path))?
                    {
                        walked.messages.push((
                            channel,
                            time,
                            Location::Row {
                                part: part_number,
                                id,
                            },
                        ));
                    }
                    Opened::Sqlite(Mutex::new(reader))
                }
                container => {
                    let file = File::open(&part.path).map_err(|error| {
                        FileError::new(&part.path, format!("cannot open: {error}"))
                    })?;
                    let length = file
                        .metadata()
                        .map_err(|error| {
                            FileError::new(&part.path, format!("cannot read: {error}"))
                        })?
                        .len();
                    if length > crate::formats::CLOUD_FILE_LIMIT {
                        return Err(FileError::new(
                            &part.path,
                            format!(
                                "is {length} bytes, more than the {} a bag file may have",
                                crate::formats::CLOUD_FILE_LIMIT
                            ),
                        ));
                    }
                    let source = FileSource {
                        file: &file,
                        length,
                    };
                    let mut on_progress = |fraction: f32| {
                        progress((number as f32 + fraction) / total);
                    };
                    match container {
                        Container::Mcap => walk_mcap_file(&source, &mut walked, &mut on_progress),
                        _ => walk_ros1_file(&source, &mut walked, &mut on_progress),
                    }
                    .map_err(|error| error.in_file(&part.path))?;
                    Opened::File { file, length }
                }
            };
            index.files.push(opened);
            index.merge(walked, &part.path)?;
            progress((number + 1) as f32 / total);
        }
        for messages in index.messages.values_mut() {
            messages.sort_by_key(|message| message.log_time);
        }
        Ok(index)
    }

    /// Walks a bag held in memory (an MCAP or ROS 1 file's bytes), named `path` in errors.
    pub fn from_bytes(
        path: &Path,
        container: Container,
        bytes: Vec<u8>,
    ) -> Result<BagIndex, FormatError> {
        let mut walked = PartIndex::new(0);
        walked.limit = chunk_limit(bytes.len());
        let magic_length = match container {
            Container::Mcap => super::MCAP_MAGIC.len(),
            Container::Ros1 => ros1::ROS1_MAGIC.len(),
            Container::Sqlite => {
                return Err(FormatError::new("a sqlite3 bag is read from its file"));
            }
        };
        let memory = Memory(&bytes);
        let source: &dyn Source = &memory;
        match container {
            Container::Mcap => {
                if !bytes.starts_with(super::MCAP_MAGIC) {
                    return Err(FormatError::new(
                        "not an MCAP file: no MCAP magic at the start",
                    ));
                }
                let end = match bytes.strip_suffix(super::MCAP_MAGIC) {
                    Some(body) if body.len() >= magic_length => body.len(),
                    _ => bytes.len(),
                };
                walk_mcap(
                    source,
                    magic_length as u64,
                    end as u64,
                    None,
                    false,
                    &mut walked,
                    &mut |_| {},
                )?;
            }
            _ => {
                if !bytes.starts_with(ros1::ROS1_MAGIC) {
                    return Err(FormatError::new(
                        "not a ROS 1 bag: no `#ROSBAG V2.0` line at the start",
                    ));
                }
                walk_ros1(
                    source,
                    magic_length as u64,
                    bytes.len() as u64,
                    None,
                    false,
                    &mut walked,
                    &mut |_| {},
                )?;
            }
        }
        let mut index = BagIndex {
            path: path.to_owned(),
            container,
            files: vec![Opened::Memory(bytes)],
            channels: BTreeMap::new(),
            messages: BTreeMap::new(),
            chunks: Vec::new(),
            cache: Mutex::new(VecDeque::new()),
        };
        index
            .merge(walked, path)
            .map_err(|error| FormatError::new(error.message))?;
        for messages in index.messages.values_mut() {
            messages.sort_by_key(|message| message.log_time);
        }
        Ok(index)
    }

    /// The container of the bag's first file.
    pub fn container(&self) -> Container {
        self.container
    }

    /// The bag's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The messages of channel `key` (none for an unknown key).
    pub fn messages_of(&self, key: u32) -> &[MessageRef] {
        self.messages
            .get(&key)
            .map(Vec::as_slice)
            .unwrap_or_default()
    }

    /// Takes one part's channels and messages in: a channel with the topic, type and
    /// serialization of an earlier part's shares its key (split files of one recording),
    /// while two channels of one part stay apart.
    fn merge(&mut self, walked: PartIndex, part_path: &Path) -> Result<(), FileError> {
        let earlier: Vec<u32> = self.channels.keys().copied().collect();
        let mut keys: BTreeMap<u32, u32> = BTreeMap::new();
        for (local, channel) in &walked.channels {
            let taken: Vec<u32> = keys.values().copied().collect();
            let key = earlier
                .iter()
                .copied()
                .find(|key| !taken.contains(key) && self.channels.get(key) == Some(channel))
                .unwrap_or_else(|| {
                    let key = self.channels.keys().next_back().map_or(0, |last| last + 1);
                    self.channels.insert(key, channel.clone());
                    key
                });
            keys.insert(*local, key);
        }
        let chunk_base = u32::try_from(self.chunks.len()).unwrap_or(u32::MAX);
        for (local, log_time, location) in walked.messages {
            let Some(&channel) = keys.get(&local) else {
                return Err(FileError::new(
                    part_path,
                    format!("a message is on channel {local}, which no channel record declares"),
                ));
            };
            let location = match location {
                Location::Span {
                    part,
                    chunk,
                    offset,
                    length,
                } => Location::Span {
                    part,
                    chunk: chunk.map(|c| c.saturating_add(chunk_base)),
                    offset,
                    length,
                },
                row => row,
            };
            self.messages.entry(channel).or_default().push(MessageRef {
                channel,
                log_time,
                location,
            });
        }
        for key in keys.values() {
            self.messages.entry(*key).or_default();
        }
        self.chunks.extend(walked.chunks);
        Ok(())
    }

    /// The first `most` bytes of one message (all of it when shorter): enough for its
    /// header without reading a large message whole.
    pub fn read_prefix(&self, message: &MessageRef, most: u64) -> Result<Vec<u8>, FileError> {
        let location = match message.location {
            Location::Span {
                part,
                chunk,
                offset,
                length,
            } => Location::Span {
                part,
                chunk,
                offset,
                length: length.min(most),
            },
            Location::Row { part, id } => {
                return match self.files.get(usize::from(part)) {
                    Some(Opened::Sqlite(reader)) => reader
                        .lock()
                        .map_err(|_| FormatError::new("the sqlite3 reader failed earlier"))
                        .and_then(|reader| reader.prefix(id, most)),
                    _ => Err(FormatError::new("a message refers to a file the bag lacks")),
                }
                .map_err(|error| error.in_file(&self.path));
            }
        };
        self.read_location(location)
            .map_err(|error| error.in_file(&self.path))
    }

    /// Reads many messages (each whole, or its first `most` bytes) in the order they sit in
    /// the bag, so that a compressed chunk is decompressed once for all of them; `visit`
    /// hears each one's position in `wanted` and its bytes.
    pub fn visit_in_place_order(
        &self,
        wanted: &[(MessageRef, Option<u64>)],
        visit: &mut dyn FnMut(usize, &[u8]) -> Result<(), FormatError>,
    ) -> Result<(), FileError> {
        let place = |message: &MessageRef| match message.location {
            Location::Span {
                part,
                chunk,
                offset,
                ..
            } => (part, chunk.map_or(0, |c| u64::from(c) + 1), offset),
            Location::Row { part, id } => (part, 0, id.max(0) as u64),
        };
        let mut order: Vec<usize> = (0..wanted.len()).collect();
        order.sort_by_key(|&at| place(&wanted[at].0));
        for at in order {
            let (message, most) = &wanted[at];
            let bytes = match most {
                Some(most) => self.read_prefix(message, *most)?,
                None => self.read(message)?,
            };
            visit(at, &bytes).map_err(|error| error.in_file(&self.path))?;
        }
        Ok(())
    }

    /// The bytes of one message.
    pub fn read(&self, message: &MessageRef) -> Result<Vec<u8>, FileError> {
        self.read_location(message.location)
            .map_err(|error| error.in_file(&self.path))
    }

    fn read_location(&self, location: Location) -> Result<Vec<u8>, FormatError> {
        match location {
            Location::Span {
                part,
                chunk: None,
                offset,
                length,
            } => match self.files.get(usize::from(part)) {
                Some(Opened::File { file, length: size }) => FileSource {
                    file,
                    length: *size,
                }
                .bytes(offset, length, "a message")
                .map(Cow::into_owned),
                Some(Opened::Memory(bytes)) => Memory(bytes)
                    .bytes(offset, length, "a message")
                    .map(Cow::into_owned),
                _ => Err(FormatError::new("a message refers to a file the bag lacks")),
            },
            Location::Span {
                chunk: Some(chunk),
                offset,
                length,
                ..
            } => {
                let inflated = self.chunk(chunk)?;
                offset
                    .checked_add(length)
                    .and_then(|end| inflated.get(offset as usize..end as usize))
                    .map(<[u8]>::to_vec)
                    .ok_or_else(|| FormatError::new("a message runs past the end of its chunk"))
            }
            Location::Row { part, id } => match self.files.get(usize::from(part)) {
                Some(Opened::Sqlite(reader)) => reader
                    .lock()
                    .map_err(|_| FormatError::new("the sqlite3 reader failed earlier"))?
                    .data(id),
                _ => Err(FormatError::new("a message refers to a file the bag lacks")),
            },
        }
    }

    /// Chunk `number` decompressed (from the cache when it was read lately).
    fn chunk(&self, number: u32) -> Result<Arc<Vec<u8>>, FormatError> {
        if let Ok(cache) = self.cache.lock()
            && let Some((_, inflated)) = cache.iter().find(|(n, _)| *n == number)
        {
            return Ok(inflated.clone());
        }
        let chunk = self
            .chunks
            .get(number as usize)
            .ok_or_else(|| FormatError::new("a message refers to a chunk the bag lacks"))?;
        let compressed = match self.files.get(usize::from(chunk.part)) {
            Some(Opened::File { file, length }) => FileSource {
                file,
                length: *length,
            }
            .bytes(chunk.offset, chunk.length, "a chunk")?
            .into_owned(),
            Some(Opened::Memory(bytes)) => Memory(bytes)
                .bytes(chunk.offset, chunk.length, "a chunk")?
                .into_owned(),
            _ => return Err(FormatError::new("a chunk refers to a file the bag lacks")),
        };
        let inflated = Arc::new(inflate(chunk, &compressed)?.into_owned());
        if let Ok(mut cache) = self.cache.lock() {
            if cache.len() >= CACHED_CHUNKS {
                cache.pop_front();
            }
            cache.push_back((number, inflated.clone()));
        }
        Ok(inflated)
    }
}

fn inflate<'a>(chunk: &ChunkRef, compressed: &'a [u8]) -> Result<Cow<'a, [u8]>, FormatError> {
    let size = chunk.size as usize;
    match chunk.container {
        Container::Ros1 => ros1::inflate(chunk.compression.as_bytes(), compressed, size),
        _ => records::inflate(&chunk.compression, compressed, size),
    }
}

/// What the walk of one file gathers, with the file's own channel ids.
struct PartIndex {
    part: u16,
    schemas: BTreeMap<u16, String>,
    channels: BTreeMap<u32, ChannelInfo>,
    messages: Vec<(u32, u64, Location)>,
    chunks: Vec<ChunkRef>,
    /// The most a chunk of this file may decompress to.
    limit: u64,
}

impl PartIndex {
    fn new(part: u16) -> PartIndex {
        PartIndex {
            part,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            messages: Vec::new(),
            chunks: Vec::new(),
            limit: 0,
        }
    }

    /// Notes a compressed chunk; returns its number in this file.
    fn add_chunk(&mut self, chunk: ChunkRef) -> Result<u32, FormatError> {
        let number = u32::try_from(self.chunks.len())
            .map_err(|_| FormatError::new("more than 2^32 chunks"))?;
        self.chunks.push(chunk);
        Ok(number)
    }
}

/// Bytes to walk: a file read piece by piece, or a decompressed chunk in memory.
trait Source {
    fn len(&self) -> u64;
    /// `length` bytes at `offset`, refused when they run past the end.
    fn bytes(&self, offset: u64, length: u64, what: &str) -> Result<Cow<'_, [u8]>, FormatError>;
}

struct FileSource<'f> {
    file: &'f File,
    length: u64,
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
        self.file
            .read_exact_at(&mut buffer, offset)
            .map_err(|error| FormatError::new(format!("byte {offset}: cannot read: {error}")))?;
        Ok(Cow::Owned(buffer))
    }
}

/// Bytes in memory: a decompressed chunk, or a whole bag handed over.
struct Memory<'m>(&'m [u8]);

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
/// A Message record's fields before its data: channel id, sequence, log and publish time.
const MCAP_MESSAGE_HEADER: u64 = 2 + 4 + 8 + 8;

/// Walks an MCAP file's data section, up to its DataEnd record.
fn walk_mcap_file(
    file: &FileSource<'_>,
    walked: &mut PartIndex,
    progress: &mut dyn FnMut(f32),
) -> Result<(), FormatError> {
    let magic = super::MCAP_MAGIC;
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
fn walk_mcap(
    source: &dyn Source,
    start: u64,
    end: u64,
    chunk: Option<u32>,
    inside_chunk: bool,
    walked: &mut PartIndex,
    progress: &mut dyn FnMut(f32),
) -> Result<(), FormatError> {
    let in_chunk = |error: FormatError| match chunk {
        Some(_) => FormatError::new(format!("in a chunk: {error}")),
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
                let record = source
                    .bytes(record_start, 9 + body_length, "a record")
                    .map_err(in_chunk)?;
                for parsed in parse_records(&record) {
                    match parsed.map_err(in_chunk)? {
                        McapRecord::Schema { id, name } => {
                            walked.schemas.insert(id, name);
                        }
                        McapRecord::Channel {
                            id,
                            schema_id,
                            topic,
                            message_encoding,
                        } => {
                            let schema =
                                walked.schemas.get(&schema_id).cloned().unwrap_or_default();
                            walked.channels.insert(
                                u32::from(id),
                                ChannelInfo {
                                    topic,
                                    schema,
                                    encoding: message_encoding,
                                },
                            );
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
                walked.messages.push((
                    channel,
                    log_time,
                    Location::Span {
                        part: walked.part,
                        chunk,
                        offset: body_start + MCAP_MESSAGE_HEADER,
                        length: body_length - MCAP_MESSAGE_HEADER,
                    },
                ));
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
                    .map_err(|error| FormatError::new(format!("in a chunk: {error}")))?;
                } else {
                    let chunk_ref = ChunkRef {
                        part: walked.part,
                        offset: records_start,
                        length: records_length,
                        size,
                        compression,
                        container: Container::Mcap,
                    };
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
fn walk_ros1_file(
    file: &FileSource<'_>,
    walked: &mut PartIndex,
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
fn walk_ros1(
    source: &dyn Source,
    start: u64,
    end: u64,
    chunk: Option<u32>,
    inside_chunk: bool,
    walked: &mut PartIndex,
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
                walked.messages.push((
                    connection,
                    time,
                    Location::Span {
                        part: walked.part,
                        chunk,
                        offset: data_start,
                        length: data_length,
                    },
                ));
            }
            ros1::OP_CONNECTION => {
                let body = source.bytes(data_start, data_length, "a connection record")?;
                let record = ros1::Record {
                    body: &body,
                    ..record
                };
                let (id, info) = ros1::connection_info(&record)?;
                walked.channels.insert(id, info);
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
                    FormatError::new(format!("in the chunk at byte {record_start}: {error}"))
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
                    let compressed = source.bytes(data_start, data_length, "a chunk")?;
                    let inflated = inflate(&chunk_ref, &compressed)
                        .map_err(|e| FormatError::new(format!("byte {record_start}: {e}")))?;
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
