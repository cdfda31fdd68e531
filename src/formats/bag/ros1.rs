//! ROS 1 bags (format 2.0): a record is a length-prefixed header of `name=value` fields and
//! a length-prefixed body; connection records give each message's topic and type; chunks
//! (none, bz2, lz4) decompress into buffers no larger than they declare. Every length is
//! checked against the bytes present before anything is allocated; [`super::index`] walks
//! the file.

use super::records::ChannelInfo;
use crate::formats::FormatError;

pub const ROS1_MAGIC: &[u8] = b"#ROSBAG V2.0\n";

pub(super) const OP_MESSAGE_DATA: u8 = 0x02;
pub(super) const OP_CHUNK: u8 = 0x05;
pub(super) const OP_CONNECTION: u8 = 0x07;

/// `name=value` header fields, borrowed.
pub(super) type Fields<'a> = Vec<(&'a [u8], &'a [u8])>;

/// One record: its header fields and body, borrowed.
pub(super) struct Record<'a> {
    pub(super) fields: Fields<'a>,
    pub(super) body: &'a [u8],
    pub(super) start: usize,
}

impl<'a> Record<'a> {
    pub(super) fn field(&self, name: &str) -> Option<&'a [u8]> {
        self.fields
            .iter()
            .find(|(field, _)| *field == name.as_bytes())
            .map(|(_, value)| *value)
    }

    pub(super) fn required(&self, name: &str) -> Result<&'a [u8], FormatError> {
        self.field(name).ok_or_else(|| {
            FormatError::new(format!(
                "byte {}: a record has no `{name}` field",
                self.start
            ))
        })
    }

    pub(super) fn u32_field(&self, name: &str) -> Result<u32, FormatError> {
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

    pub(super) fn op(&self) -> Result<u8, FormatError> {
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

/// `name=value` fields, each after its u32 length.
pub(super) fn header_fields(mut header: &[u8], start: usize) -> Result<Fields<'_>, FormatError> {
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
pub(super) fn connection_info(record: &Record<'_>) -> Result<(u32, ChannelInfo), FormatError> {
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
            schema_record: None,
        },
    ))
}

/// A message data record's `time` field (seconds and nanoseconds) in nanoseconds.
pub(super) fn time_field(record: &Record<'_>) -> Result<u64, FormatError> {
    let time = record.required("time")?;
    let time: [u8; 8] = time.try_into().map_err(|_| {
        FormatError::new(format!(
            "byte {}: field `time` is not 8 bytes",
            record.start
        ))
    })?;
    let seconds = u32::from_le_bytes([time[0], time[1], time[2], time[3]]);
    let nanoseconds = u32::from_le_bytes([time[4], time[5], time[6], time[7]]);
    Ok(u64::from(seconds) * 1_000_000_000 + u64::from(nanoseconds))
}

/// Decompresses a chunk's records into exactly `size` bytes.
pub(super) fn inflate<'a>(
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
