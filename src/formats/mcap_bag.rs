//! ROS bags in MCAP: `sensor_msgs/msg/PointCloud2` frames in CDR (ROS 2, either byte order)
//! or ROS 1 serialization, `vision_msgs/msg/Detection3DArray` detections, and a ROS 2 bag
//! writer.

use super::FormatError;
use super::scalar::Scalar;
use crate::model::{Cloud, pack_rgb, unpack_rgb};
use std::collections::BTreeMap;

pub const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
pub const POINT_CLOUD2_ROS2: &str = "sensor_msgs/msg/PointCloud2";
pub const POINT_CLOUD2_ROS1: &str = "sensor_msgs/PointCloud2";
pub const DETECTION3D_ARRAY_ROS2: &str = "vision_msgs/msg/Detection3DArray";

/// One channel of a bag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicInfo {
    pub topic: String,
    pub schema: String,
    pub encoding: String,
    pub messages: u64,
}

/// A 3D detection (an axis-aligned box; the orientation is not used).
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    pub id: String,
    pub class_id: String,
    pub score: f64,
    pub center: [f64; 3],
    pub size: [f64; 3],
}

/// One PointCloud2 message of the chosen topic.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The cloud, with `frame_id` and the header stamp as `timestamp_ns`.
    pub cloud: Cloud,
    pub width: u32,
    pub height: u32,
    /// PointField names in message order.
    pub fields: Vec<String>,
    pub log_time_ns: u64,
    /// Detections whose header stamp matches this frame's (else the latest before it).
    pub detections: Vec<Detection>,
}

impl Frame {
    /// The detections as target boxes with their ids (those with a valid size).
    pub fn detected_targets(&self) -> Vec<(String, crate::model::TargetBox)> {
        self.detections
            .iter()
            .filter_map(|d| {
                crate::model::TargetBox::new(d.center, d.size)
                    .ok()
                    .map(|t| (d.id.clone(), t))
            })
            .collect()
    }
}

/// A bag's channel table and the frames of its point cloud topic.
#[derive(Clone, Debug, PartialEq)]
pub struct Bag {
    pub topics: Vec<TopicInfo>,
    pub cloud_topic: String,
    pub detection_topic: Option<String>,
    pub frames: Vec<Frame>,
}

/// A reader of ROS message bytes: CDR (aligned, either byte order, after its 4-byte
/// encapsulation header) or ROS 1 (little endian, packed).
struct Message<'a> {
    data: &'a [u8],
    position: usize,
    origin: usize,
    big_endian: bool,
    aligned: bool,
    /// CDR strings count their NUL terminator; ROS 1 strings do not have one.
    nul_terminated: bool,
}

impl<'a> Message<'a> {
    fn cdr(data: &'a [u8]) -> Result<Message<'a>, String> {
        let header = data.get(..4).ok_or("message shorter than its CDR header")?;
        let big_endian = match header[1] {
            0x00 | 0x02 => true,
            0x01 | 0x03 => false,
            other => return Err(format!("unknown CDR encapsulation kind {other}")),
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

    fn ros1(data: &'a [u8]) -> Message<'a> {
        Message {
            data,
            position: 0,
            origin: 0,
            big_endian: false,
            aligned: false,
            nul_terminated: false,
        }
    }

    fn take(&mut self, size: usize, what: &str) -> Result<&'a [u8], String> {
        if self.aligned {
            let misalignment = (self.position - self.origin) % size.clamp(1, 8);
            if misalignment != 0 {
                self.position += size.clamp(1, 8) - misalignment;
            }
        }
        let bytes = self
            .data
            .get(self.position..self.position.saturating_add(size))
            .ok_or_else(|| format!("message ends in {what}"))?;
        self.position += size;
        Ok(bytes)
    }

    fn bytes(&mut self, length: usize, what: &str) -> Result<&'a [u8], String> {
        let bytes = self
            .data
            .get(self.position..self.position.saturating_add(length))
            .ok_or_else(|| {
                format!(
                    "{what} of {length} bytes runs past the message's end ({} bytes left)",
                    self.data.len().saturating_sub(self.position)
                )
            })?;
        self.position += length;
        Ok(bytes)
    }

    fn u8(&mut self, what: &str) -> Result<u8, String> {
        Ok(self.take(1, what)?[0])
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let raw = self.take(4, what)?;
        let raw = [raw[0], raw[1], raw[2], raw[3]];
        Ok(if self.big_endian {
            u32::from_be_bytes(raw)
        } else {
            u32::from_le_bytes(raw)
        })
    }

    fn f64(&mut self, what: &str) -> Result<f64, String> {
        let raw = self.take(8, what)?;
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(raw);
        Ok(if self.big_endian {
            f64::from_be_bytes(bytes)
        } else {
            f64::from_le_bytes(bytes)
        })
    }

    fn string(&mut self, what: &str) -> Result<String, String> {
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
    fn sequence(&mut self, minimum: usize, what: &str) -> Result<usize, String> {
        let length = self.u32(what)? as usize;
        let left = self.data.len().saturating_sub(self.position);
        if length.saturating_mul(minimum.max(1)) > left {
            return Err(format!(
                "{what} claims {length} elements but only {left} bytes are left"
            ));
        }
        Ok(length)
    }

    /// std_msgs/Header: the stamp in nanoseconds and the frame id.
    fn header(&mut self) -> Result<(u64, String), String> {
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

struct PointField {
    name: String,
    offset: usize,
    scalar: Scalar,
    count: usize,
}

fn scalar_of_datatype(datatype: u8) -> Option<Scalar> {
    Some(match datatype {
        1 => Scalar::I8,
        2 => Scalar::U8,
        3 => Scalar::I16,
        4 => Scalar::U16,
        5 => Scalar::I32,
        6 => Scalar::U32,
        7 => Scalar::F32,
        8 => Scalar::F64,
        _ => return None,
    })
}

/// Decodes a PointCloud2 message (CDR when `cdr`, else ROS 1).
pub fn decode_point_cloud2(data: &[u8], cdr: bool) -> Result<DecodedCloud, String> {
    let mut message = if cdr {
        Message::cdr(data)?
    } else {
        Message::ros1(data)
    };
    let (stamp, frame_id) = message.header()?;
    let height = message.u32("height")?;
    let width = message.u32("width")?;
    let field_count = message.sequence(13, "fields")?;
    let mut fields = Vec::with_capacity(field_count);
    for _ in 0..field_count {
        let name = message.string("field name")?;
        let offset = message.u32("field offset")? as usize;
        let datatype = message.u8("field datatype")?;
        let count = message.u32("field count")? as usize;
        let scalar = scalar_of_datatype(datatype)
            .ok_or_else(|| format!("field {name}: datatype {datatype} is not 1..8"))?;
        fields.push(PointField {
            name,
            offset,
            scalar,
            count,
        });
    }
    let is_bigendian = message.u8("is_bigendian")? != 0;
    let point_step = message.u32("point_step")? as usize;
    let row_step = message.u32("row_step")? as usize;
    let data_length = message.sequence(1, "data")?;
    let cloud_data = message.bytes(data_length, "data")?;
    // is_dense only promises that no point is NaN; the points are read either way.
    message.u8("is_dense")?;

    let find = |name: &str| fields.iter().find(|f| f.name == name);
    let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        return Err(format!(
            "fields have no x, y and z (they are {})",
            names.join(", ")
        ));
    };
    let colour = find("rgb")
        .or_else(|| find("rgba"))
        .filter(|f| f.scalar.size() == 4);
    for field in [Some(x), Some(y), Some(z), colour].into_iter().flatten() {
        let end = field.offset + field.scalar.size() * field.count.max(1);
        if end > point_step {
            return Err(format!(
                "point_step {point_step} smaller than field {} end {end}",
                field.name
            ));
        }
    }
    let (width_usize, height_usize) = (width as usize, height as usize);
    if width_usize.saturating_mul(point_step) > row_step {
        return Err(format!(
            "row_step {row_step} is smaller than width {width} x point_step {point_step}"
        ));
    }
    let needed = if height_usize == 0 || width_usize == 0 {
        0
    } else {
        (height_usize - 1)
            .saturating_mul(row_step)
            .saturating_add(width_usize * point_step)
    };
    if needed > cloud_data.len() {
        return Err(format!(
            "data holds {} bytes but {height} rows of row_step {row_step} need {needed}",
            cloud_data.len()
        ));
    }
    let points = width_usize * height_usize;
    let mut positions = Vec::with_capacity(points);
    let mut colours = colour.map(|_| Vec::with_capacity(points));
    for row in 0..height_usize {
        let row_data = &cloud_data[row * row_step..];
        for column in 0..width_usize {
            let point = &row_data[column * point_step..];
            let value =
                |field: &PointField| field.scalar.read_f32(&point[field.offset..], is_bigendian);
            positions.push([value(x), value(y), value(z)]);
            if let (Some(colours), Some(field)) = (colours.as_mut(), colour) {
                colours.push(unpack_rgb(
                    field.scalar.read_bits(&point[field.offset..], is_bigendian),
                ));
            }
        }
    }
    let cloud = Cloud {
        positions,
        colours,
        organized: (height > 1).then_some((width, height)),
        frame_id,
        timestamp_ns: Some(stamp),
    };
    Ok(DecodedCloud {
        cloud,
        width,
        height,
        fields: fields.into_iter().map(|f| f.name).collect(),
    })
}

/// A decoded PointCloud2 message.
pub struct DecodedCloud {
    pub cloud: Cloud,
    pub width: u32,
    pub height: u32,
    pub fields: Vec<String>,
}

/// Decodes a vision_msgs/msg/Detection3DArray (ROS 2, vision_msgs 4) in CDR.
pub fn decode_detection3d_array(data: &[u8]) -> Result<(u64, Vec<Detection>), String> {
    let mut message = Message::cdr(data)?;
    let (stamp, _) = message.header()?;
    let count = message.sequence(16, "detections")?;
    let mut detections = Vec::with_capacity(count);
    for index in 0..count {
        message.header()?;
        let results = message.sequence(8, "results")?;
        let mut best = (String::new(), f64::NEG_INFINITY);
        for _ in 0..results {
            let class_id = message.string("hypothesis.class_id")?;
            let score = message.f64("hypothesis.score")?;
            for _ in 0..7 + 36 {
                message.f64("pose")?;
            }
            if score > best.1 {
                best = (class_id, score);
            }
        }
        let mut center = [0.0; 3];
        for value in &mut center {
            *value = message.f64("bbox.center.position")?;
        }
        for _ in 0..4 {
            message.f64("bbox.center.orientation")?;
        }
        let mut size = [0.0; 3];
        for value in &mut size {
            *value = message.f64("bbox.size")?;
        }
        let id = message.string("id")?;
        detections.push(Detection {
            id: if id.is_empty() { index.to_string() } else { id },
            class_id: best.0,
            score: if best.1.is_finite() { best.1 } else { 0.0 },
            center,
            size,
        });
    }
    Ok((stamp, detections))
}

/// A channel of a bag, as its Channel and Schema records describe it.
#[derive(Clone, Debug)]
struct ChannelInfo {
    topic: String,
    schema: String,
    encoding: String,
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
type MessageVisitor<'v> = dyn FnMut(u16, &ChannelInfo, u64, &[u8]) -> Result<(), FormatError> + 'v;

/// A bounds-checked little-endian reader over one record's body.
struct RecordBody<'a> {
    bytes: &'a [u8],
    position: usize,
}

impl<'a> RecordBody<'a> {
    fn take(&mut self, length: usize, what: &str) -> Result<&'a [u8], String> {
        let slice = self
            .bytes
            .get(self.position..self.position.saturating_add(length))
            .ok_or_else(|| format!("{what} runs past the end of its record"))?;
        self.position += length;
        Ok(slice)
    }
    fn u16(&mut self, what: &str) -> Result<u16, String> {
        let raw = self.take(2, what)?;
        Ok(u16::from_le_bytes([raw[0], raw[1]]))
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let raw = self.take(4, what)?;
        Ok(u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]))
    }
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let raw = self.take(8, what)?;
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(raw);
        Ok(u64::from_le_bytes(bytes))
    }
    fn string(&mut self, what: &str) -> Result<String, String> {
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
fn parse_records(bytes: &[u8]) -> impl Iterator<Item = Result<McapRecord<'_>, String>> + '_ {
    let mut position = 0usize;
    let mut failed = false;
    std::iter::from_fn(move || {
        if failed || position >= bytes.len() {
            return None;
        }
        let record_start = position;
        let parsed = (|| {
            let header = bytes
                .get(position..position + 9)
                .ok_or_else(|| format!("byte {record_start}: a record header is cut off"))?;
            let opcode = header[0];
            let mut length = [0u8; 8];
            length.copy_from_slice(&header[1..9]);
            let length = u64::from_le_bytes(length);
            let body_start = position + 9;
            let body = usize::try_from(length)
                .ok()
                .and_then(|length| bytes.get(body_start..body_start.checked_add(length)?))
                .ok_or_else(|| {
                    format!(
                        "byte {record_start}: record of {length} bytes runs past the end ({} \
                         bytes left)",
                        bytes.len() - body_start.min(bytes.len())
                    )
                })?;
            position = body_start + body.len();
            let mut body = RecordBody {
                bytes: body,
                position: 0,
            };
            let fail = |error: String| format!("byte {record_start}: {error}");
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
                        .map_err(|_| fail("chunk records length overflows".to_owned()))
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
fn for_each_message(
    bytes: &[u8],
    mut visit: impl FnMut(u16, &ChannelInfo, u64, &[u8]) -> Result<(), FormatError>,
) -> Result<BTreeMap<u16, ChannelInfo>, FormatError> {
    struct State {
        schemas: BTreeMap<u16, String>,
        channels: BTreeMap<u16, ChannelInfo>,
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
                FormatError::new(if in_chunk {
                    format!("in a chunk: {error}")
                } else {
                    error
                })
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
                        id,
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
                    let channel = state.channels.get(&channel_id).ok_or_else(|| {
                        FormatError::new(format!(
                            "message {sequence} is on channel {channel_id}, which no Channel \
                             record declares"
                        ))
                    })?;
                    visit(channel_id, channel, log_time, data)?;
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
        chunk_limit: (bytes.len() as u64).saturating_mul(4) + 64 * 1024 * 1024,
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

fn topics_text(topics: &[TopicInfo]) -> String {
    if topics.is_empty() {
        return "none".to_owned();
    }
    topics
        .iter()
        .map(|t| format!("{} ({}, {} messages)", t.topic, t.schema, t.messages))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Reads a bag: its channel table, and every PointCloud2 frame of `topic` (default: the only
/// PointCloud2 topic), with the detections of the bag's Detection3DArray topic if any.
pub fn read_bag(bytes: &[u8], topic: Option<&str>) -> Result<Bag, FormatError> {
    // First pass: the channel table with message counts.
    let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
    let channels = for_each_message(bytes, |channel_id, _, _, _| {
        *counts.entry(channel_id).or_default() += 1;
        Ok(())
    })?;
    let topics: BTreeMap<u16, TopicInfo> = channels
        .iter()
        .map(|(&id, channel)| {
            (
                id,
                TopicInfo {
                    topic: channel.topic.clone(),
                    schema: channel.schema.clone(),
                    encoding: channel.encoding.clone(),
                    messages: counts.get(&id).copied().unwrap_or(0),
                },
            )
        })
        .collect();
    let topics: Vec<TopicInfo> = topics.into_values().collect();
    let is_cloud = |t: &TopicInfo| t.schema == POINT_CLOUD2_ROS2 || t.schema == POINT_CLOUD2_ROS1;
    let cloud_topic = match topic {
        Some(wanted) => {
            let found = topics.iter().find(|t| t.topic == wanted).ok_or_else(|| {
                FormatError::new(format!(
                    "no topic {wanted}; the bag has {}",
                    topics_text(&topics)
                ))
            })?;
            if !is_cloud(found) {
                return Err(FormatError::new(format!(
                    "topic {wanted} is {}, not sensor_msgs/PointCloud2",
                    found.schema
                )));
            }
            found.clone()
        }
        None => {
            let clouds: Vec<&TopicInfo> = topics.iter().filter(|t| is_cloud(t)).collect();
            match clouds[..] {
                [only] => only.clone(),
                [] => {
                    return Err(FormatError::new(format!(
                        "no sensor_msgs/PointCloud2 topic; the bag has {}",
                        topics_text(&topics)
                    )));
                }
                _ => {
                    let names: Vec<&str> = clouds.iter().map(|t| t.topic.as_str()).collect();
                    return Err(FormatError::new(format!(
                        "several PointCloud2 topics ({}): choose one with --topic",
                        names.join(", ")
                    )));
                }
            }
        }
    };
    let detection_topic = topics
        .iter()
        .find(|t| t.schema == DETECTION3D_ARRAY_ROS2 && t.encoding == "cdr")
        .map(|t| t.topic.clone());

    // Second pass: decode the frames and detections.
    let mut frames = Vec::new();
    let mut detection_messages: Vec<(u64, u64, Vec<Detection>)> = Vec::new();
    for_each_message(bytes, |_, channel, log_time, data| {
        let channel_topic = channel.topic.as_str();
        if channel_topic == cloud_topic.topic {
            let cdr = channel.encoding == "cdr";
            if !cdr && channel.encoding != "ros1" {
                return Err(FormatError::new(format!(
                    "topic {}: message encoding `{}` is neither cdr nor ros1",
                    cloud_topic.topic, channel.encoding
                )));
            }
            let decoded = decode_point_cloud2(data, cdr).map_err(|error| {
                FormatError::new(format!(
                    "topic {}: message {}: {error}",
                    cloud_topic.topic,
                    frames.len()
                ))
            })?;
            frames.push(Frame {
                cloud: decoded.cloud,
                width: decoded.width,
                height: decoded.height,
                fields: decoded.fields,
                log_time_ns: log_time,
                detections: Vec::new(),
            });
        } else if Some(channel_topic) == detection_topic.as_deref() {
            let (stamp, detections) = decode_detection3d_array(data).map_err(|error| {
                FormatError::new(format!(
                    "topic {channel_topic}: message {}: {error}",
                    detection_messages.len()
                ))
            })?;
            detection_messages.push((stamp, log_time, detections));
        }
        Ok(())
    })?;
    for (stamp, log_time, detections) in detection_messages {
        let by_stamp = frames
            .iter()
            .position(|f| f.cloud.timestamp_ns == Some(stamp));
        let by_time = || frames.iter().rposition(|f| f.log_time_ns <= log_time);
        if let Some(index) = by_stamp.or_else(by_time) {
            frames[index].detections.extend(detections);
        }
    }
    Ok(Bag {
        topics,
        cloud_topic: cloud_topic.topic,
        detection_topic,
        frames,
    })
}

const HEADER_DEFINITION: &str =
    "================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

const POINT_CLOUD2_DEFINITION: &str = "std_msgs/Header header
uint32 height
uint32 width
sensor_msgs/PointField[] fields
bool is_bigendian
uint32 point_step
uint32 row_step
uint8[] data
bool is_dense
";

const POINT_FIELD_DEFINITION: &str =
    "================================================================================
MSG: sensor_msgs/PointField
uint8 INT8=1
uint8 UINT8=2
uint8 INT16=3
uint8 UINT16=4
uint8 INT32=5
uint8 UINT32=6
uint8 FLOAT32=7
uint8 FLOAT64=8
string name
uint32 offset
uint8 datatype
uint32 count
";

const DETECTION3D_ARRAY_DEFINITION: &str = "std_msgs/Header header
vision_msgs/Detection3D[] detections
";

const DETECTION3D_DEFINITIONS: &str =
    "================================================================================
MSG: vision_msgs/Detection3D
std_msgs/Header header
vision_msgs/ObjectHypothesisWithPose[] results
vision_msgs/BoundingBox3D bbox
string id
================================================================================
MSG: vision_msgs/ObjectHypothesisWithPose
vision_msgs/ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose
================================================================================
MSG: vision_msgs/ObjectHypothesis
string class_id
float64 score
================================================================================
MSG: geometry_msgs/PoseWithCovariance
geometry_msgs/Pose pose
float64[36] covariance
================================================================================
MSG: geometry_msgs/Pose
geometry_msgs/Point position
geometry_msgs/Quaternion orientation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
================================================================================
MSG: vision_msgs/BoundingBox3D
geometry_msgs/Pose center
geometry_msgs/Vector3 size
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
";

/// A CDR little-endian writer with alignment relative to the end of its 4-byte header.
struct CdrWriter {
    bytes: Vec<u8>,
}

impl CdrWriter {
    fn new() -> CdrWriter {
        CdrWriter {
            bytes: vec![0x00, 0x01, 0x00, 0x00],
        }
    }
    fn align(&mut self, size: usize) {
        while !(self.bytes.len() - 4).is_multiple_of(size) {
            self.bytes.push(0);
        }
    }
    fn u8(&mut self, value: u8) {
        self.bytes.push(value);
    }
    fn u32(&mut self, value: u32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    fn f64(&mut self, value: f64) {
        self.align(8);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    fn string(&mut self, text: &str) {
        self.u32(text.len() as u32 + 1);
        self.bytes.extend_from_slice(text.as_bytes());
        self.bytes.push(0);
    }
    fn header(&mut self, stamp_ns: u64, frame_id: &str) {
        self.u32((stamp_ns / 1_000_000_000) as u32);
        self.u32((stamp_ns % 1_000_000_000) as u32);
        self.string(frame_id);
    }
}

/// Encodes a cloud as a PointCloud2 in CDR little endian: x y z FLOAT32 and, with colour,
/// rgb UINT32 (point_step 16), organized when the cloud is.
pub fn encode_point_cloud2(cloud: &Cloud, stamp_ns: u64) -> Vec<u8> {
    let (width, height) = match cloud.organized {
        Some((width, height)) => (width, height),
        None => (cloud.len() as u32, 1),
    };
    let has_colour = cloud.colours.is_some();
    let point_step: u32 = if has_colour { 16 } else { 12 };
    let mut out = CdrWriter::new();
    out.header(stamp_ns, &cloud.frame_id);
    out.u32(height);
    out.u32(width);
    let mut fields = vec![("x", 0u32, 7u8), ("y", 4, 7), ("z", 8, 7)];
    if has_colour {
        fields.push(("rgb", 12, 6));
    }
    out.u32(fields.len() as u32);
    for (name, offset, datatype) in fields {
        out.string(name);
        out.u32(offset);
        out.u8(datatype);
        out.u32(1);
    }
    out.u8(0); // is_bigendian
    out.u32(point_step);
    out.u32(point_step * width);
    out.u32(point_step * cloud.len() as u32);
    for (index, p) in cloud.positions.iter().enumerate() {
        for value in p {
            out.bytes.extend_from_slice(&value.to_le_bytes());
        }
        if let Some(colours) = &cloud.colours {
            let colour = colours.get(index).copied().unwrap_or([0; 3]);
            out.bytes.extend_from_slice(&pack_rgb(colour).to_le_bytes());
        }
    }
    let dense = cloud
        .positions
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite()));
    out.u8(u8::from(dense));
    out.bytes
}

/// Encodes detections as a vision_msgs/msg/Detection3DArray in CDR little endian.
pub fn encode_detection3d_array(
    detections: &[Detection],
    stamp_ns: u64,
    frame_id: &str,
) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.header(stamp_ns, frame_id);
    out.u32(detections.len() as u32);
    for detection in detections {
        out.header(stamp_ns, frame_id);
        out.u32(1);
        out.string(&detection.class_id);
        out.f64(detection.score);
        for value in detection.center {
            out.f64(value);
        }
        for value in [0.0, 0.0, 0.0, 1.0] {
            out.f64(value);
        }
        for _ in 0..36 {
            out.f64(0.0);
        }
        for value in detection.center {
            out.f64(value);
        }
        for value in [0.0, 0.0, 0.0, 1.0] {
            out.f64(value);
        }
        for value in detection.size {
            out.f64(value);
        }
        out.string(&detection.id);
    }
    out.bytes
}

/// A frame to write: the cloud (its `timestamp_ns` is the header stamp and log time) and
/// its detections.
pub struct FrameToWrite<'a> {
    pub cloud: &'a Cloud,
    pub detections: &'a [Detection],
}

/// Writes a ROS 2 bag (MCAP, profile ros2, CDR, zstd chunks): PointCloud2 frames on
/// `cloud_topic` and, when any frame has detections, Detection3DArray on `detection_topic`.
pub fn write_bag(
    frames: &[FrameToWrite<'_>],
    cloud_topic: &str,
    detection_topic: &str,
) -> Result<Vec<u8>, FormatError> {
    let write = || -> Result<Vec<u8>, mcap::McapError> {
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("pushdrag ", env!("CARGO_PKG_VERSION")));
        let mut writer = options.create(std::io::Cursor::new(Vec::new()))?;
        let cloud_definition =
            format!("{POINT_CLOUD2_DEFINITION}{HEADER_DEFINITION}{POINT_FIELD_DEFINITION}");
        let cloud_schema =
            writer.add_schema(POINT_CLOUD2_ROS2, "ros2msg", cloud_definition.as_bytes())?;
        let metadata = BTreeMap::new();
        let cloud_channel = writer.add_channel(cloud_schema, cloud_topic, "cdr", &metadata)?;
        let detection_channel = if frames.iter().any(|f| !f.detections.is_empty()) {
            let definition = format!(
                "{DETECTION3D_ARRAY_DEFINITION}{HEADER_DEFINITION}{DETECTION3D_DEFINITIONS}"
            );
            let schema =
                writer.add_schema(DETECTION3D_ARRAY_ROS2, "ros2msg", definition.as_bytes())?;
            Some(writer.add_channel(schema, detection_topic, "cdr", &metadata)?)
        } else {
            None
        };
        for (sequence, frame) in frames.iter().enumerate() {
            let stamp = frame
                .cloud
                .timestamp_ns
                .unwrap_or(sequence as u64 * 100_000_000);
            let header = mcap::records::MessageHeader {
                channel_id: cloud_channel,
                sequence: sequence as u32,
                log_time: stamp,
                publish_time: stamp,
            };
            writer.write_to_known_channel(&header, &encode_point_cloud2(frame.cloud, stamp))?;
            if let Some(channel_id) = detection_channel {
                let data = encode_detection3d_array(frame.detections, stamp, &frame.cloud.frame_id);
                let header = mcap::records::MessageHeader {
                    channel_id,
                    ..header
                };
                writer.write_to_known_channel(&header, &data)?;
            }
        }
        writer.finish()?;
        Ok(writer.into_inner().into_inner())
    };
    write().map_err(|error| FormatError::new(format!("cannot write the MCAP bag: {error}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_cloud() -> Cloud {
        Cloud {
            positions: vec![
                [0.1, 0.2, 0.3],
                [f32::NAN, 1.0, 2.0],
                [4.0, 5.0, 6.0],
                [7.0, 8.0, 9.0],
            ],
            colours: Some(vec![[255, 0, 0], [0, 255, 0], [0, 0, 255], [9, 9, 9]]),
            organized: Some((2, 2)),
            frame_id: "camera_color_optical_frame".to_owned(),
            timestamp_ns: Some(1_700_000_000_123_456_789),
        }
    }

    #[test]
    fn point_cloud2_round_trips() {
        let cloud = sample_cloud();
        let bytes = encode_point_cloud2(&cloud, 1_700_000_000_123_456_789);
        let decoded = decode_point_cloud2(&bytes, true).expect("decodes");
        assert_eq!((decoded.width, decoded.height), (2, 2));
        assert_eq!(decoded.fields, ["x", "y", "z", "rgb"]);
        let decoded = decoded.cloud;
        assert_eq!(decoded.colours, cloud.colours);
        assert_eq!(decoded.frame_id, cloud.frame_id);
        assert_eq!(decoded.timestamp_ns, cloud.timestamp_ns);
        assert_eq!(decoded.positions[0], cloud.positions[0]);
        assert!(decoded.positions[1][0].is_nan());
        for cut in 0..bytes.len() {
            assert!(
                decode_point_cloud2(&bytes[..cut], true).is_err(),
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn point_step_smaller_than_a_field_is_named() {
        let mut out = CdrWriter::new();
        out.header(0, "camera");
        out.u32(1);
        out.u32(1);
        out.u32(4);
        for (name, offset, datatype) in [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("rgb", 16, 7)] {
            out.string(name);
            out.u32(offset);
            out.u8(datatype);
            out.u32(1);
        }
        out.u8(0);
        out.u32(16);
        out.u32(16);
        out.u32(16);
        out.bytes.extend_from_slice(&[0; 16]);
        out.u8(1);
        let error = decode_point_cloud2(&out.bytes, true)
            .err()
            .unwrap_or_default();
        assert_eq!(error, "point_step 16 smaller than field rgb end 20");
    }

    #[test]
    fn big_endian_cdr_decodes() {
        // A one-point cloud in big-endian CDR, written by hand.
        let mut bytes = vec![0x00, 0x00, 0x00, 0x00];
        let push_u32 = |bytes: &mut Vec<u8>, value: u32| {
            while !(bytes.len() - 4).is_multiple_of(4) {
                bytes.push(0);
            }
            bytes.extend_from_slice(&value.to_be_bytes());
        };
        let push_string = |bytes: &mut Vec<u8>, text: &str| {
            push_u32(bytes, text.len() as u32 + 1);
            bytes.extend_from_slice(text.as_bytes());
            bytes.push(0);
        };
        push_u32(&mut bytes, 7); // sec
        push_u32(&mut bytes, 5); // nanosec
        push_string(&mut bytes, "f");
        push_u32(&mut bytes, 1);
        push_u32(&mut bytes, 1);
        push_u32(&mut bytes, 3);
        for (name, offset) in [("x", 0), ("y", 4), ("z", 8)] {
            push_string(&mut bytes, name);
            push_u32(&mut bytes, offset);
            bytes.push(7);
            push_u32(&mut bytes, 1);
        }
        bytes.push(1); // is_bigendian
        push_u32(&mut bytes, 12);
        push_u32(&mut bytes, 12);
        push_u32(&mut bytes, 12);
        for value in [1.5f32, -2.0, 3.25] {
            bytes.extend_from_slice(&value.to_be_bytes());
        }
        bytes.push(1);
        let decoded = decode_point_cloud2(&bytes, true).expect("big-endian CDR");
        assert_eq!(decoded.cloud.positions, [[1.5, -2.0, 3.25]]);
        assert_eq!(decoded.cloud.timestamp_ns, Some(7_000_000_005));
    }

    #[test]
    fn bag_round_trips_with_detections() {
        let cloud = sample_cloud();
        let detections = vec![Detection {
            id: "berry-1".to_owned(),
            class_id: "ripe".to_owned(),
            score: 0.9,
            center: [0.1, 0.2, 0.3],
            size: [0.03, 0.03, 0.04],
        }];
        let frames = [
            FrameToWrite {
                cloud: &cloud,
                detections: &detections,
            },
            FrameToWrite {
                cloud: &Cloud {
                    timestamp_ns: Some(1_700_000_001_000_000_000),
                    ..cloud.clone()
                },
                detections: &[],
            },
        ];
        let bytes = write_bag(&frames, "/camera/points", "/detections").expect("writes");
        let bag = read_bag(&bytes, None).expect("reads");
        assert_eq!(bag.cloud_topic, "/camera/points");
        assert_eq!(bag.detection_topic.as_deref(), Some("/detections"));
        assert_eq!(bag.frames.len(), 2);
        assert_eq!(bag.frames[0].detections, detections);
        assert!(bag.frames[1].detections.is_empty());
        assert_eq!(bag.topics.len(), 2);
        assert_eq!(bag.topics[0].messages, 2);
        let error = read_bag(&bytes, Some("/nope")).expect_err("no such topic");
        assert!(error.to_string().contains("/camera/points"), "{error}");
        let error = read_bag(&bytes, Some("/detections")).expect_err("not a cloud");
        assert!(
            error.to_string().contains("not sensor_msgs/PointCloud2"),
            "{error}"
        );
    }
}
