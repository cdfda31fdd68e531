//! What the walk of one file of a bag gathers (its channels, the place of each message of a
//! channel pushdrag reads, a count of every channel's messages), everything charged to the
//! bag's one [`Meter`]: a bag that would need more than its budget is refused, however its
//! messages are spread over chunks and files.

use super::walk::Source;
use super::{ChunkRef, Location};
use crate::formats::FormatError;
use crate::formats::bag::records::{ChannelInfo, SchemaRecord};
use crate::formats::budget::{Budget, size_text};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

/// What is held for each message the index keeps the place of: its entry in the walk and in
/// the index (each with room to grow), and what opening makes of it (the list of messages to
/// read, a frame's stamp and frame id).
pub(super) const MESSAGE_BYTES: u64 = 384;
/// What a channel or schema costs beyond its text, in each of the copies made of it.
const CHANNEL_BYTES: u64 = 128;
/// How many copies of a channel are held (the walk's, the index's, opening's two).
const CHANNEL_COPIES: u64 = 4;
/// What the index holds for each compressed chunk (its place and compression).
const CHUNK_BYTES: u64 = 96;
/// What a kept message costs beyond its bytes (its entry in the map).
const KEPT_ENTRY_BYTES: u64 = 64;

/// A message in a compressed chunk at most this long is kept whole on the walk; of a longer
/// one, this many first bytes.
pub(super) const KEPT_BYTES: u64 = 4096;

/// The budget of one bag, and what its walk has taken of it.
#[derive(Debug)]
pub(super) struct Meter {
    budget: Budget,
    /// Bytes held: the decompressed chunks' room, every entry, channel and kept byte.
    used: u64,
    kept: u64,
    inflated: u64,
    inflation_limit: u64,
    messages: u64,
}

impl Meter {
    /// The meter of a bag of `file_bytes` bytes in all, with room for the decompressed
    /// chunks (the one walked, or the two cached) set aside.
    pub(super) fn new(budget: Budget, file_bytes: u64) -> Meter {
        let mut meter = Meter {
            budget,
            used: 0,
            kept: 0,
            inflated: 0,
            inflation_limit: budget.inflation_limit(file_bytes),
            messages: 0,
        };
        meter.used = 2 * meter.chunk_limit();
        meter
    }

    /// The most one chunk may decompress to: a tenth of the budget.
    pub(super) fn chunk_limit(&self) -> u64 {
        self.budget.bytes / 10
    }

    fn take(
        &mut self,
        bytes: u64,
        needs: impl FnOnce(&Meter) -> String,
    ) -> Result<(), FormatError> {
        self.used = self.used.saturating_add(bytes);
        if self.used > self.budget.bytes {
            return Err(self.budget.exceeded(&needs(self)));
        }
        Ok(())
    }

    /// Charges `bytes` more, held for what `needs` says.
    pub(super) fn charge(&mut self, bytes: u64, needs: &str) -> Result<(), FormatError> {
        self.take(bytes, |_| needs.to_owned())
    }

    /// Charges one more message whose place is kept.
    pub(super) fn charge_message(&mut self) -> Result<(), FormatError> {
        self.messages += 1;
        self.take(MESSAGE_BYTES, |meter| {
            format!(
                "indexing needs more than {} messages of the channels pushdrag reads",
                meter.messages
            )
        })
    }

    /// Charges a channel or schema of `text_bytes` bytes of text.
    pub(super) fn charge_channel(&mut self, text_bytes: u64) -> Result<(), FormatError> {
        let bytes = text_bytes.saturating_add(CHANNEL_BYTES) * CHANNEL_COPIES;
        self.take(bytes, |_| "its channels and schemas need more".to_owned())
    }

    /// Whether `length` more bytes of a message may be kept (at most a tenth of the budget
    /// is, and only while the budget has room: past that, a message is read again from its
    /// chunk); charges them if so.
    fn keep(&mut self, length: u64) -> bool {
        let bytes = length + KEPT_ENTRY_BYTES;
        let fits =
            self.kept + bytes <= self.budget.bytes / 10 && self.used + bytes <= self.budget.bytes;
        if fits {
            self.kept += bytes;
            self.used += bytes;
        }
        fits
    }

    /// Charges a compressed chunk of `compressed` bytes that decompresses to `size`: no
    /// chunk may decompress to more than [`Meter::chunk_limit`], nor all of them together to
    /// more than [`Budget::inflation_limit`] of the bag's size.
    pub(super) fn charge_chunk(&mut self, compressed: u64, size: u64) -> Result<(), FormatError> {
        self.take(CHUNK_BYTES, |_| "its chunks need more".to_owned())?;
        let limit = self.chunk_limit();
        if size > limit || compressed > limit + limit / 64 {
            return Err(self.budget.exceeded(&format!(
                "a chunk of {} decompresses to {}, more than the {} a chunk may",
                size_text(compressed),
                size_text(size),
                size_text(limit)
            )));
        }
        self.inflated = self.inflated.saturating_add(size);
        if self.inflated > self.inflation_limit {
            return Err(self.budget.exceeded(&format!(
                "its chunks decompress to more than {} in all",
                size_text(self.inflation_limit)
            )));
        }
        Ok(())
    }
}

/// Whether the index keeps the place of a channel's messages (else it counts them only).
pub type Retain = fn(&ChannelInfo) -> bool;

/// What the walk of one file gathers, with the file's own channel ids.
pub(super) struct PartIndex<'m> {
    pub(super) part: u16,
    /// Schema id -> its name, and its record when it is kept.
    pub(super) schemas: BTreeMap<u16, (String, Option<Arc<SchemaRecord>>)>,
    pub(super) channels: BTreeMap<u32, ChannelInfo>,
    pub(super) messages: Vec<(u32, u64, Location)>,
    /// How many messages each channel has, kept or not.
    pub(super) counts: BTreeMap<u32, u64>,
    pub(super) chunks: Vec<ChunkRef>,
    /// The most a chunk of this file may claim to decompress to.
    pub(super) limit: u64,
    /// Of each message in a compressed chunk, by (chunk, offset): the message whole when it
    /// is small, else its first bytes (its header), so that opening need not decompress the
    /// chunk again.
    pub(super) kept: BTreeMap<(u32, u64), Vec<u8>>,
    pub(super) meter: &'m mut Meter,
    retain: Retain,
    /// The channels `retain` refused: their messages are counted only.
    unread: BTreeSet<u32>,
}

impl<'m> PartIndex<'m> {
    pub(super) fn new(part: u16, meter: &'m mut Meter, retain: Retain) -> PartIndex<'m> {
        PartIndex {
            part,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            messages: Vec::new(),
            counts: BTreeMap::new(),
            chunks: Vec::new(),
            limit: 0,
            kept: BTreeMap::new(),
            meter,
            retain,
            unread: BTreeSet::new(),
        }
    }

    /// Notes a schema's name (and its record, when it is kept).
    pub(super) fn add_schema(
        &mut self,
        id: u16,
        name: String,
        record: Option<SchemaRecord>,
    ) -> Result<(), FormatError> {
        let record = record.map(Arc::new);
        let noted = (name, record);
        if self.schemas.get(&id) != Some(&noted) {
            let data = noted
                .1
                .as_ref()
                .map_or(0, |r| r.encoding.len() + r.data.len());
            self.meter.charge_channel((noted.0.len() + data) as u64)?;
            self.schemas.insert(id, noted);
        }
        Ok(())
    }

    /// Notes a channel (a ROS 1 bag repeats its connections in every chunk: charged once).
    pub(super) fn add_channel(&mut self, id: u32, channel: ChannelInfo) -> Result<(), FormatError> {
        if self.channels.get(&id) != Some(&channel) {
            let text = channel.topic.len() + channel.schema.len() + channel.encoding.len();
            self.meter.charge_channel(text as u64)?;
            if (self.retain)(&channel) {
                self.unread.remove(&id);
            } else {
                self.unread.insert(id);
            }
            self.channels.insert(id, channel);
        }
        Ok(())
    }

    /// Notes a message at `offset..offset + length` of `source` (in compressed chunk
    /// `chunk`, or in the file): counted, and its place kept unless its channel is one
    /// pushdrag does not read; its first bytes kept too when it is in a compressed chunk and
    /// the budget has room.
    pub(super) fn add_message(
        &mut self,
        source: &dyn Source,
        channel: u32,
        log_time: u64,
        chunk: Option<u32>,
        (offset, length): (u64, u64),
    ) -> Result<(), FormatError> {
        *self.counts.entry(channel).or_default() += 1;
        // A message of an undeclared channel is kept, to be refused when the walk ends.
        if self.unread.contains(&channel) {
            return Ok(());
        }
        self.meter.charge_message()?;
        let kept_length = length.min(KEPT_BYTES);
        if let Some(chunk) = chunk
            && self.meter.keep(kept_length)
        {
            let kept = source.bytes(offset, kept_length, "a message")?;
            self.kept.insert((chunk, offset), kept.into_owned());
        }
        self.messages.push((
            channel,
            log_time,
            Location::Span {
                part: self.part,
                chunk,
                offset,
                length,
            },
        ));
        Ok(())
    }

    /// Notes a row of a sqlite3 file's `messages` table.
    pub(super) fn add_row(
        &mut self,
        channel: u32,
        log_time: u64,
        id: i64,
    ) -> Result<(), FormatError> {
        *self.counts.entry(channel).or_default() += 1;
        if self.unread.contains(&channel) {
            return Ok(());
        }
        self.meter.charge_message()?;
        let part = self.part;
        self.messages
            .push((channel, log_time, Location::Row { part, id }));
        Ok(())
    }

    /// Notes a compressed chunk; returns its number in this file.
    pub(super) fn add_chunk(&mut self, chunk: ChunkRef) -> Result<u32, FormatError> {
        let number = u32::try_from(self.chunks.len())
            .map_err(|_| FormatError::new("more than 2^32 chunks"))?;
        self.chunks.push(chunk);
        Ok(number)
    }
}
