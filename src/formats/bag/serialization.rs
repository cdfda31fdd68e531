//! ROS message serializations: a bounds-checked reader of CDR (ROS 2: aligned, either byte
//! order, after a 4-byte encapsulation header) and ROS 1 (little endian, packed) bytes, and a
//! CDR little-endian writer.

/// What is wrong with a message's bytes.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MessageError {
    /// The bytes end inside a field.
    #[error("message ends in {0}")]
    Truncated(String),
    /// A length claims more bytes than are left.
    #[error("{what} of {length} bytes runs past the message's end ({left} bytes left)")]
    PastEnd {
        what: String,
        length: usize,
        left: usize,
    },
    /// A sequence claims more elements than the bytes left can hold.
    #[error("{what} claims {length} elements but only {left} bytes are left")]
    TooManyElements {
        what: String,
        length: usize,
        left: usize,
    },
    /// The fields are read, but their values make no message of this type.
    #[error("{0}")]
    Invalid(String),
}

/// A reader of ROS message bytes: CDR (aligned, either byte order, after its 4-byte
/// encapsulation header) or ROS 1 (little endian, packed).
pub(crate) struct Message<'a> {
    data: &'a [u8],
    position: usize,
    origin: usize,
    big_endian: bool,
    aligned: bool,
    /// CDR strings count their NUL terminator; ROS 1 strings do not have one.
    nul_terminated: bool,
}

impl<'a> Message<'a> {
    pub(crate) fn cdr(data: &'a [u8]) -> Result<Message<'a>, MessageError> {
        let header = data
            .get(..4)
            .ok_or_else(|| MessageError::Truncated("its CDR header".to_owned()))?;
        let big_endian = match header[1] {
            0x00 | 0x02 => true,
            0x01 | 0x03 => false,
            other => {
                return Err(MessageError::Invalid(format!(
                    "unknown CDR encapsulation kind {other}"
                )));
            }
        };
        Ok(Message {
            data,
            position: 4,
            origin: 4,
            big_endian,
            aligned: true,
            nul_terminated: true,
        })
    }

    /// A reader of CDR bytes when `cdr`, else of ROS 1 bytes.
    pub(crate) fn of(data: &'a [u8], cdr: bool) -> Result<Message<'a>, MessageError> {
        if cdr {
            Message::cdr(data)
        } else {
            Ok(Message::ros1(data))
        }
    }

    pub(crate) fn ros1(data: &'a [u8]) -> Message<'a> {
        Message {
            data,
            position: 0,
            origin: 0,
            big_endian: false,
            aligned: false,
            nul_terminated: false,
        }
    }

    /// How many of the message's bytes have been read.
    pub(crate) fn position(&self) -> usize {
        self.position
    }

    pub(crate) fn take(&mut self, size: usize, what: &str) -> Result<&'a [u8], MessageError> {
        if self.aligned {
            let misalignment = (self.position - self.origin) % size.clamp(1, 8);
            if misalignment != 0 {
                self.position += size.clamp(1, 8) - misalignment;
            }
        }
        let bytes = self
            .data
            .get(self.position..self.position.saturating_add(size))
            .ok_or_else(|| MessageError::Truncated(what.to_owned()))?;
        self.position += size;
        Ok(bytes)
    }

    pub(crate) fn bytes(&mut self, length: usize, what: &str) -> Result<&'a [u8], MessageError> {
        let bytes = self
            .data
            .get(self.position..self.position.saturating_add(length))
            .ok_or_else(|| MessageError::PastEnd {
                what: what.to_owned(),
                length,
                left: self.data.len().saturating_sub(self.position),
            })?;
        self.position += length;
        Ok(bytes)
    }

    pub(crate) fn u8(&mut self, what: &str) -> Result<u8, MessageError> {
        Ok(self.take(1, what)?[0])
    }

    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, MessageError> {
        let raw = self.take(4, what)?;
        let raw = [raw[0], raw[1], raw[2], raw[3]];
        Ok(if self.big_endian {
            u32::from_be_bytes(raw)
        } else {
            u32::from_le_bytes(raw)
        })
    }

    pub(crate) fn f64(&mut self, what: &str) -> Result<f64, MessageError> {
        let raw = self.take(8, what)?;
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(raw);
        Ok(if self.big_endian {
            f64::from_be_bytes(bytes)
        } else {
            f64::from_le_bytes(bytes)
        })
    }

    pub(crate) fn u64(&mut self, what: &str) -> Result<u64, MessageError> {
        let raw = self.take(8, what)?;
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(raw);
        Ok(if self.big_endian {
            u64::from_be_bytes(bytes)
        } else {
            u64::from_le_bytes(bytes)
        })
    }

    pub(crate) fn i64(&mut self, what: &str) -> Result<i64, MessageError> {
        Ok(self.u64(what)? as i64)
    }

    pub(crate) fn bool(&mut self, what: &str) -> Result<bool, MessageError> {
        Ok(self.u8(what)? != 0)
    }

    pub(crate) fn string(&mut self, what: &str) -> Result<String, MessageError> {
        let length = self.u32(what)? as usize;
        let bytes = self.bytes(length, what)?;
        let text = if self.nul_terminated {
            bytes.strip_suffix(&[0]).unwrap_or(bytes)
        } else {
            bytes
        };
        Ok(String::from_utf8_lossy(text).into_owned())
    }

    /// A sequence length, checked against the bytes left (`minimum` bytes an element).
    pub(crate) fn sequence(&mut self, minimum: usize, what: &str) -> Result<usize, MessageError> {
        let length = self.u32(what)? as usize;
        let left = self.data.len().saturating_sub(self.position);
        if length.saturating_mul(minimum.max(1)) > left {
            return Err(MessageError::TooManyElements {
                what: what.to_owned(),
                length,
                left,
            });
        }
        Ok(length)
    }

    /// std_msgs/Header: the stamp in nanoseconds and the frame id.
    pub(crate) fn header(&mut self) -> Result<(u64, String), MessageError> {
        if !self.aligned {
            self.u32("header.seq")?;
        }
        let seconds = self.u32("header.stamp.sec")?;
        let nanoseconds = self.u32("header.stamp.nanosec")?;
        let seconds = if self.aligned {
            i64::from(seconds as i32)
        } else {
            i64::from(seconds)
        };
        let stamp = (seconds.max(0) as u64)
            .saturating_mul(1_000_000_000)
            .saturating_add(u64::from(nanoseconds));
        let frame_id = self.string("header.frame_id")?;
        Ok((stamp, frame_id))
    }
}

/// The `std_msgs/Header` a message starts with (PointCloud2, Image, CompressedImage,
/// CameraInfo, ...): its stamp in nanoseconds and frame id. `data` may be the message's
/// first bytes only.
pub fn decode_header(data: &[u8], cdr: bool) -> Result<(u64, String), MessageError> {
    Message::of(data, cdr)?.header()
}

/// A writer of ROS message bytes: CDR little endian (alignment relative to the end of its
/// 4-byte header; strings with their NUL) or ROS 1 (packed; strings without NUL; a header
/// with `seq`).
pub(crate) struct CdrWriter {
    pub(crate) bytes: Vec<u8>,
    ros1: bool,
}

impl CdrWriter {
    pub(crate) fn new() -> CdrWriter {
        CdrWriter {
            bytes: vec![0x00, 0x01, 0x00, 0x00],
            ros1: false,
        }
    }
    /// A writer of CDR when `cdr`, else of ROS 1 bytes.
    pub(crate) fn of(cdr: bool) -> CdrWriter {
        if cdr {
            CdrWriter::new()
        } else {
            CdrWriter {
                bytes: Vec::new(),
                ros1: true,
            }
        }
    }
    pub(crate) fn align(&mut self, size: usize) {
        if self.ros1 {
            return;
        }
        while !(self.bytes.len() - 4).is_multiple_of(size) {
            self.bytes.push(0);
        }
    }
    pub(crate) fn u8(&mut self, value: u8) {
        self.bytes.push(value);
    }
    pub(crate) fn u32(&mut self, value: u32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    pub(crate) fn f64(&mut self, value: f64) {
        self.align(8);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    pub(crate) fn u64(&mut self, value: u64) {
        self.align(8);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    pub(crate) fn i64(&mut self, value: i64) {
        self.u64(value as u64);
    }
    pub(crate) fn bool(&mut self, value: bool) {
        self.bytes.push(u8::from(value));
    }
    pub(crate) fn f32(&mut self, value: f32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    /// A sequence's length (saturated: no message of ours holds 4 G elements).
    pub(crate) fn length(&mut self, length: usize) {
        self.u32(u32::try_from(length).unwrap_or(u32::MAX));
    }
    pub(crate) fn string(&mut self, text: &str) {
        if self.ros1 {
            self.u32(text.len() as u32);
            self.bytes.extend_from_slice(text.as_bytes());
        } else {
            self.u32(text.len() as u32 + 1);
            self.bytes.extend_from_slice(text.as_bytes());
            self.bytes.push(0);
        }
    }
    /// A `uint8[]`: its length, then the bytes.
    pub(crate) fn byte_sequence(&mut self, data: &[u8]) {
        self.u32(data.len() as u32);
        self.bytes.extend_from_slice(data);
    }
    pub(crate) fn header(&mut self, stamp_ns: u64, frame_id: &str) {
        if self.ros1 {
            self.u32(0);
        }
        self.u32((stamp_ns / 1_000_000_000) as u32);
        self.u32((stamp_ns % 1_000_000_000) as u32);
        self.string(frame_id);
    }
}
