//! MCAP records: Schema and Channel records parsed from their bytes with every length checked
//! against the bytes present before anything is allocated, and chunks (none, zstd, lz4)
//! decompressed into buffers no larger than they declare. [`super::index`] walks the file.

use crate::formats::FormatError;
use std::sync::Arc;

/// A channel of a bag, as its Channel and Schema records (or a ROS 1 connection, or a sqlite3
/// topic) describe it.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct ChannelInfo {
    pub topic: String,
    pub schema: String,
    /// `cdr`, `ros1`, `protobuf`, `json`, ...
    pub encoding: String,
    /// The schema record's encoding and data, kept for Foxglove's schemas only
    /// ([`SchemaRecord::keeps_data`]): `protobuf` with a `FileDescriptorSet`, `jsonschema`.
    pub schema_record: Option<Arc<SchemaRecord>>,
}

/// An MCAP schema record's encoding and data.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct SchemaRecord {
    pub encoding: String,
    pub data: Vec<u8>,
}

impl SchemaRecord {
    /// Whether the data of a schema named `name` is kept: Foxglove's (`foxglove.RawImage`,
    /// ...) are decoded by it; a ROS message definition is not needed.
    pub fn keeps_data(name: &str) -> bool {
        name.starts_with("foxglove.")
    }
}

/// An MCAP record the index keeps: a schema's name, a channel.
pub(super) enum McapRecord {
    Schema {
        id: u16,
        name: String,
        /// Its encoding and data, when [`SchemaRecord::keeps_data`].
        record: Option<SchemaRecord>,
    },
    Channel {
        id: u16,
        schema_id: u16,
        topic: String,
        message_encoding: String,
    },
    Other,
}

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
    fn string(&mut self, what: &str) -> Result<String, FormatError> {
        let length = self.u32(what)? as usize;
        Ok(String::from_utf8_lossy(self.take(length, what)?).into_owned())
    }

    /// A schema record after its id: the name, and the encoding and data when
    /// [`SchemaRecord::keeps_data`] (each length checked against the record's bytes first).
    fn schema(&mut self, id: u16) -> Result<McapRecord, FormatError> {
        let name = self.string("schema name")?;
        let record = if SchemaRecord::keeps_data(&name) {
            let encoding = self.string("schema encoding")?;
            let length = self.u32("schema data")? as usize;
            let data = self.take(length, "schema data")?.to_vec();
            Some(SchemaRecord { encoding, data })
        } else {
            None
        };
        Ok(McapRecord::Schema { id, name, record })
    }
}

/// Parses the records of `bytes` (a data section without magic), every length checked
/// against the bytes present before anything is allocated.
pub(super) fn parse_records(
    bytes: &[u8],
) -> impl Iterator<Item = Result<McapRecord, FormatError>> + '_ {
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
                0x03 => {
                    let id = body.u16("schema id").map_err(fail)?;
                    body.schema(id).map_err(fail)?
                }
                0x04 => McapRecord::Channel {
                    id: body.u16("channel id").map_err(fail)?,
                    schema_id: body.u16("channel schema id").map_err(fail)?,
                    topic: body.string("channel topic").map_err(fail)?,
                    message_encoding: body.string("channel message encoding").map_err(fail)?,
                },
                _ => McapRecord::Other,
            })
        })();
        if parsed.is_err() {
            failed = true;
        }
        Some(parsed)
    })
}

/// Decompresses a chunk's records into exactly `size` bytes.
pub(super) fn inflate<'a>(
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
