//! Reading a bag's messages from where the walk found them: in place in a file, from a
//! compressed chunk (the last two decompressed kept), or from a sqlite3 row.

use super::walk::{FileSource, Memory, Source};
use super::{BagIndex, CACHED_CHUNKS, ChunkRef, Location, MessageRef, MessageVisit, Opened};
use crate::formats::bag::container::Container;
use crate::formats::bag::{records, ros1};
use crate::formats::positional::read_exact_at;
use crate::formats::{FileError, FileErrorKind, FormatError};
use std::borrow::Cow;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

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
        read_exact_at(self.file, bytes, offset).map_err(|error| {
            FormatError::caused_by(format_args!("byte {offset}: cannot read"), error)
                .of_kind(FileErrorKind::Io)
                .in_file(self.path)
        })
    }
}

impl BagIndex {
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
