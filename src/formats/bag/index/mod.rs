//! A bag opened by where its messages are, not by their bytes: one walk over the record
//! headers of each file (MCAP, ROS 1) or the rows of its `messages` table (sqlite3) notes
//! every message's channel, receive time and place, and a message's bytes are read when they
//! are asked for. An uncompressed chunk is walked by reading its record headers only; a
//! compressed one is decompressed once on the walk and again when a message in it is read,
//! the last two kept. Memory grows with the number of messages, not their size. Records are
//! walked here rather than by the mcap crate's reader, which sizes buffers by untrusted
//! string and record lengths (found by this project's robustness tests).

mod walk;

use super::container::{BagPart, Container};
use super::records::{ChannelInfo, chunk_limit};
use super::{records, ros1, sqlite};
use crate::formats::{FileError, FormatError};
use std::borrow::Cow;
use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use walk::{
    FileSource, Memory, PartIndex, Source, walk_mcap, walk_mcap_file, walk_ros1, walk_ros1_file,
};

/// What [`BagIndex::visit_in_place_order`] calls with each message's place in the list and
/// its bytes.
pub type MessageVisit<'v> = dyn FnMut(usize, &[u8]) -> Result<(), FormatError> + 'v;

/// Where a message's bytes are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Location {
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

/// A message that lies whole in one of a bag's files: `length` bytes at `offset` of a file
/// of `size` bytes.
pub struct FileSpan<'b> {
    file: &'b File,
    size: u64,
    offset: u64,
    length: u64,
    path: &'b Path,
}

impl FileSpan<'_> {
    /// The message's length, checked against the file's: the walk checked it when it found
    /// the message, and it is checked again, as the file may have shrunk since.
    pub fn length(&self) -> Result<usize, FileError> {
        let fits = self
            .offset
            .checked_add(self.length)
            .is_some_and(|end| end <= self.size);
        usize::try_from(self.length)
            .ok()
            .filter(|_| fits)
            .ok_or_else(|| {
                FormatError::new(format!("byte {}: a message runs past the end", self.offset))
                    .in_file(self.path)
            })
    }

    /// Fills `bytes` from the message's byte `at` (which, with `bytes`, lies within the
    /// message).
    pub fn read_at(&self, at: usize, bytes: &mut [u8]) -> Result<(), FileError> {
        let offset = self.offset.saturating_add(at as u64);
        let inside = (at as u64)
            .checked_add(bytes.len() as u64)
            .is_some_and(|end| end <= self.length);
        if !inside {
            return Err(
                FormatError::new(format!("byte {offset}: a read runs past its message"))
                    .in_file(self.path),
            );
        }
        self.file.read_exact_at(bytes, offset).map_err(|error| {
            FormatError::new(format!("byte {offset}: cannot read: {error}")).in_file(self.path)
        })
    }
}

/// A compressed chunk: where its compressed bytes are and what they decompress to.
#[derive(Clone, Debug)]
pub(super) struct ChunkRef {
    pub(super) part: u16,
    pub(super) offset: u64,
    pub(super) length: u64,
    pub(super) size: u64,
    pub(super) compression: String,
    pub(super) container: Container,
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
    /// The first bytes (or all) of each message in a compressed chunk, by (chunk, offset).
    kept: BTreeMap<(u32, u64), Vec<u8>>,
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
            kept: BTreeMap::new(),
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
            kept: BTreeMap::new(),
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
        self.kept.extend(
            walked.kept.into_iter().map(|((chunk, offset), bytes)| {
                ((chunk.saturating_add(chunk_base), offset), bytes)
            }),
        );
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
        visit: &mut MessageVisit<'_>,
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

    /// [`BagIndex::read`] into `buffer` (replacing what it held): a message read in place
    /// from the file reuses the buffer's memory, so a reader of frame after frame does not
    /// fault in fresh pages for each.
    pub fn read_into(&self, message: &MessageRef, buffer: &mut Vec<u8>) -> Result<(), FileError> {
        if let Some(span) = self.file_span(message) {
            let length = span.length()?;
            // Filled whole by the read: only a longer buffer needs zeroing first.
            buffer.resize(length, 0);
            return span.read_at(0, buffer);
        }
        *buffer = self.read(message)?;
        Ok(())
    }

    /// The place of a message that lies whole, uncompressed, in one of the bag's files, to be
    /// read piece by piece; `None` for a message of a compressed chunk or a sqlite3 row.
    pub fn file_span(&self, message: &MessageRef) -> Option<FileSpan<'_>> {
        let Location::Span {
            part,
            chunk: None,
            offset,
            length,
        } = message.location
        else {
            return None;
        };
        match self.files.get(usize::from(part)) {
            Some(Opened::File { file, length: size }) => Some(FileSpan {
                file,
                size: *size,
                offset,
                length,
                path: &self.path,
            }),
            _ => None,
        }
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
                // What the walk kept: a small message whole, or a long one's first bytes.
                if let Some(kept) = self.kept.get(&(chunk, offset))
                    && (kept.len() as u64) >= length
                {
                    return Ok(kept[..length as usize].to_vec());
                }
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

pub(super) fn inflate<'a>(
    chunk: &ChunkRef,
    compressed: &'a [u8],
) -> Result<Cow<'a, [u8]>, FormatError> {
    let size = chunk.size as usize;
    match chunk.container {
        Container::Ros1 => ros1::inflate(chunk.compression.as_bytes(), compressed, size),
        _ => records::inflate(&chunk.compression, compressed, size),
    }
}
