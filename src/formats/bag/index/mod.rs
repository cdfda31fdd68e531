//! A bag opened by where its messages are, not by their bytes: one walk over the record
//! headers of each file (MCAP, ROS 1) or the rows of its `messages` table (sqlite3) notes
//! every message's channel, receive time and place, and a message's bytes are read when they
//! are asked for. An uncompressed chunk is walked by reading its record headers only; a
//! compressed one is decompressed once on the walk and again when a message in it is read,
//! the last two kept. Memory grows with the number of messages of the channels pushdrag
//! reads, not their size, and all of it is charged to one budget per bag ([`part::Meter`],
//! [`crate::formats::budget`]): a bag that needs more is refused. Records are
//! walked here rather than by the mcap crate's reader, which sizes buffers by untrusted
//! string and record lengths (found by this project's robustness tests).

mod part;
mod read;
#[cfg(test)]
mod tests;
mod walk;

pub use read::FileSpan;

use super::container::{BagPart, Container};
use super::records::{ChannelInfo, chunk_limit};
use super::{ros1, sqlite};
use crate::formats::budget::Budget;
use crate::formats::{FileError, FormatError};
use part::{Meter, PartIndex};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use walk::{FileSource, Memory, Source, walk_mcap, walk_mcap_file, walk_ros1, walk_ros1_file};

pub use part::Retain;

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
    /// Channel key -> its messages in receive-time order (none kept for a channel the
    /// walk was told not to retain).
    pub messages: BTreeMap<u32, Vec<MessageRef>>,
    /// Channel key -> how many messages it has.
    counts: BTreeMap<u32, u64>,
    chunks: Vec<ChunkRef>,
    /// The first bytes (or all) of each message in a compressed chunk, by (chunk, offset).
    kept: BTreeMap<(u32, u64), Vec<u8>>,
    /// The last decompressed chunks read.
    cache: Mutex<VecDeque<(u32, Arc<Vec<u8>>)>>,
    /// The bag's budget, what the walk took of it.
    meter: Meter,
}

/// How many decompressed chunks are kept.
const CACHED_CHUNKS: usize = 2;

impl BagIndex {
    /// Walks `parts` (the files of the bag at `path`) under the budget
    /// [`Budget::from_env`] sets, keeping the place of the messages of the channels `retain`
    /// accepts (counting the others'), and calling `progress` with the fraction of bytes
    /// walked.
    pub fn open(
        path: &Path,
        parts: &[BagPart],
        retain: Retain,
        progress: &mut dyn FnMut(f32),
    ) -> Result<BagIndex, FileError> {
        let budget = Budget::from_env().map_err(|error| error.in_file(path))?;
        let file_bytes = parts
            .iter()
            .filter_map(|part| std::fs::metadata(&part.path).ok())
            .map(|metadata| metadata.len())
            .fold(0u64, u64::saturating_add);
        let mut meter = Meter::new(budget, file_bytes);
        let container = parts.first().map_or(Container::Mcap, |part| part.container);
        let mut index = BagIndex::empty(path, container, parts.len(), budget);
        let total = parts.len().max(1) as f32;
        for (number, part) in parts.iter().enumerate() {
            let part_number = u16::try_from(number)
                .map_err(|_| FileError::over_budget(path, "more than 65535 files in one bag"))?;
            let mut walked = PartIndex::new(part_number, &mut meter, retain);
            let in_part = |error: FormatError| error.in_file(&part.path);
            let opened = match part.container {
                Container::Sqlite => {
                    let reader = sqlite::Reader::open(&part.path).map_err(in_part)?;
                    for (id, channel) in &reader.channels {
                        walked.add_channel(*id, channel.clone()).map_err(in_part)?;
                    }
                    for (id, channel, time) in reader.rows().map_err(in_part)? {
                        walked.add_row(channel, time, id).map_err(in_part)?;
                    }
                    Opened::Sqlite(Mutex::new(reader))
                }
                container => {
                    let file = File::open(&part.path)
                        .map_err(|error| FileError::io(&part.path, "cannot open", error))?;
                    let length = file
                        .metadata()
                        .map_err(|error| FileError::io(&part.path, "cannot read", error))?
                        .len();
                    if length > crate::formats::CLOUD_FILE_LIMIT {
                        return Err(FileError::over_budget(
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
                    .map_err(in_part)?;
                    Opened::File { file, length }
                }
            };
            index.files.push(opened);
            index.merge(walked, &part.path)?;
            progress((number + 1) as f32 / total);
        }
        index.meter = meter;
        index.sort();
        Ok(index)
    }

    /// Walks a bag held in memory (an MCAP or ROS 1 file's bytes), named `path` in errors,
    /// as [`BagIndex::open`] walks a file.
    pub fn from_bytes(
        path: &Path,
        container: Container,
        bytes: Vec<u8>,
        retain: Retain,
    ) -> Result<BagIndex, FormatError> {
        let budget = Budget::from_env()?;
        let mut meter = Meter::new(budget, bytes.len() as u64);
        let mut walked = PartIndex::new(0, &mut meter, retain);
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
        let mut index = BagIndex::empty(path, container, 0, budget);
        index
            .merge(walked, path)
            .map_err(FileError::into_format_error)?;
        index.meter = meter;
        index.files.push(Opened::Memory(bytes));
        index.sort();
        Ok(index)
    }

    fn empty(path: &Path, container: Container, files: usize, budget: Budget) -> BagIndex {
        BagIndex {
            meter: Meter::new(budget, 0),
            path: path.to_owned(),
            container,
            files: Vec::with_capacity(files),
            channels: BTreeMap::new(),
            messages: BTreeMap::new(),
            counts: BTreeMap::new(),
            chunks: Vec::new(),
            kept: BTreeMap::new(),
            cache: Mutex::new(VecDeque::new()),
        }
    }

    fn sort(&mut self) {
        for messages in self.messages.values_mut() {
            messages.sort_by_key(|message| message.log_time);
        }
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

    /// Charges `bytes` more to the bag's budget, held by its reader for what `needs` says
    /// (e.g. a list of its frames); refused past the budget.
    pub fn charge(&mut self, bytes: u64, needs: &str) -> Result<(), FormatError> {
        self.meter.charge(bytes, needs)
    }

    /// How many messages channel `key` has (its places kept or not).
    pub fn message_count(&self, key: u32) -> u64 {
        self.counts.get(&key).copied().unwrap_or(0)
    }

    /// Takes one part's channels and messages in: a channel with the topic, type and
    /// serialization of an earlier part's shares its key (split files of one recording),
    /// while two channels of one part stay apart.
    fn merge(&mut self, walked: PartIndex<'_>, part_path: &Path) -> Result<(), FileError> {
        // Each earlier channel's keys, smallest last, to be taken once each.
        let mut earlier: HashMap<&ChannelInfo, Vec<u32>> = HashMap::new();
        for (key, channel) in self.channels.iter().rev() {
            earlier.entry(channel).or_default().push(*key);
        }
        let mut keys: BTreeMap<u32, u32> = BTreeMap::new();
        let mut added: Vec<(u32, ChannelInfo)> = Vec::new();
        let mut next_key = self.channels.keys().next_back().map_or(0, |last| last + 1);
        for (local, channel) in &walked.channels {
            let key = match earlier.get_mut(channel).and_then(Vec::pop) {
                Some(key) => key,
                None => {
                    added.push((next_key, channel.clone()));
                    next_key += 1;
                    next_key - 1
                }
            };
            keys.insert(*local, key);
        }
        self.channels.extend(added);
        let undeclared = |local: u32| {
            FileError::malformed(
                part_path,
                format!("a message is on channel {local}, which no channel record declares"),
            )
        };
        for (local, count) in &walked.counts {
            let key = keys.get(local).ok_or_else(|| undeclared(*local))?;
            *self.counts.entry(*key).or_default() += count;
        }
        let chunk_base = u32::try_from(self.chunks.len()).unwrap_or(u32::MAX);
        for (local, log_time, location) in walked.messages {
            let channel = *keys.get(&local).ok_or_else(|| undeclared(local))?;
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
}
