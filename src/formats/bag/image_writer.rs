//! Writing realsense-style image bags: `sensor_msgs/Image`, `CompressedImage`, `CameraInfo`
//! and `tf2_msgs/TFMessage` encoded in CDR or ROS 1, and the messages written as a ROS 2 MCAP
//! file, a ROS 2 sqlite3 bag (`.db3` with the `topics` and `messages` tables rosbag2 reads),
//! or a ROS 1 bag (format 2.0, one lz4 chunk, with its index records).

use super::definitions::{ros1_definition, ros2_definition};
use super::serialization::CdrWriter;
use super::tf_message::StampedTransform;
use crate::formats::FormatError;
use crate::perception::deproject::Intrinsics;
use std::collections::BTreeMap;
use std::path::Path;

/// A message to write: its topic, ROS 2 type name, time and serialized bytes.
#[derive(Clone, Debug)]
pub struct MessageToWrite {
    pub topic: String,
    /// `sensor_msgs/msg/Image`, ...
    pub schema: &'static str,
    pub time_ns: u64,
    pub data: Vec<u8>,
}

pub const IMAGE: &str = "sensor_msgs/msg/Image";
pub const COMPRESSED_IMAGE: &str = "sensor_msgs/msg/CompressedImage";
pub const CAMERA_INFO: &str = "sensor_msgs/msg/CameraInfo";
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
pub const DETECTION3D_ARRAY: &str = "vision_msgs/msg/Detection3DArray";

/// A `sensor_msgs/Image` of `pixels` (rows of `step` bytes).
#[allow(clippy::too_many_arguments)]
pub fn encode_image(
    stamp_ns: u64,
    frame_id: &str,
    width: u32,
    height: u32,
    encoding: &str,
    step: u32,
    pixels: &[u8],
    cdr: bool,
) -> Vec<u8> {
    let mut out = CdrWriter::of(cdr);
    out.header(stamp_ns, frame_id);
    out.u32(height);
    out.u32(width);
    out.string(encoding);
    out.u8(0);
    out.u32(step);
    out.byte_sequence(pixels);
    out.bytes
}

/// A 16-bit greyscale PNG of `depth_mm` (what compressedDepth holds after its header);
/// empty when the size does not match the pixels.
pub fn encode_png16(width: u32, height: u32, depth_mm: &[u16]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    if let Some(image) =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(width, height, depth_mm.to_vec())
    {
        let _ = image.write_to(&mut out, image::ImageFormat::Png);
    }
    out.into_inner()
}

/// A `sensor_msgs/CompressedImage`.
pub fn encode_compressed_image(
    stamp_ns: u64,
    frame_id: &str,
    format: &str,
    data: &[u8],
    cdr: bool,
) -> Vec<u8> {
    let mut out = CdrWriter::of(cdr);
    out.header(stamp_ns, frame_id);
    out.string(format);
    out.byte_sequence(data);
    out.bytes
}

/// A `sensor_msgs/CameraInfo`: `plumb_bob` with zero coefficients, `K` of `intrinsics`.
pub fn encode_camera_info(
    stamp_ns: u64,
    frame_id: &str,
    intrinsics: &Intrinsics,
    cdr: bool,
) -> Vec<u8> {
    encode_camera_info_with_lens(
        stamp_ns,
        frame_id,
        intrinsics,
        ("plumb_bob", &[0.0; 5]),
        cdr,
    )
}

/// A `sensor_msgs/CameraInfo` with its lens: `distortion_model` and `d` as `lens` gives them.
pub fn encode_camera_info_with_lens(
    stamp_ns: u64,
    frame_id: &str,
    intrinsics: &Intrinsics,
    (distortion_model, d): (&str, &[f64]),
    cdr: bool,
) -> Vec<u8> {
    let Intrinsics {
        fx,
        fy,
        cx,
        cy,
        width,
        height,
    } = *intrinsics;
    let mut out = CdrWriter::of(cdr);
    out.header(stamp_ns, frame_id);
    out.u32(height);
    out.u32(width);
    out.string(distortion_model);
    out.u32(d.len() as u32);
    for &coefficient in d {
        out.f64(coefficient);
    }
    for value in [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0] {
        out.f64(value);
    }
    for value in [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] {
        out.f64(value);
    }
    for value in [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0] {
        out.f64(value);
    }
    for value in [0, 0, 0, 0, 0, 0] {
        out.u32(value);
    }
    out.u8(0);
    out.bytes
}

/// A `tf2_msgs/TFMessage` of `transforms`.
pub fn encode_tf_message(transforms: &[StampedTransform], cdr: bool) -> Vec<u8> {
    let mut out = CdrWriter::of(cdr);
    out.u32(transforms.len() as u32);
    for transform in transforms {
        out.header(transform.stamp_ns, &transform.parent);
        out.string(&transform.child);
        let translation = transform.parent_from_child.translation.vector;
        let rotation = transform.parent_from_child.rotation;
        for value in [
            translation.x,
            translation.y,
            translation.z,
            rotation.i,
            rotation.j,
            rotation.k,
            rotation.w,
        ] {
            out.f64(value);
        }
    }
    out.bytes
}

fn write_error(error: impl std::fmt::Display) -> FormatError {
    FormatError::new(format!("cannot write the bag: {error}"))
}

/// The messages as a ROS 2 MCAP file (profile ros2, CDR, zstd chunks), each schema with its
/// full `ros2msg` definition.
pub fn write_mcap(messages: &[MessageToWrite]) -> Result<Vec<u8>, FormatError> {
    let options = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("pushdrag ", env!("CARGO_PKG_VERSION")));
    let mut writer = options
        .create(std::io::Cursor::new(Vec::new()))
        .map_err(write_error)?;
    let mut channels: BTreeMap<String, u16> = BTreeMap::new();
    for (sequence, message) in messages.iter().enumerate() {
        let channel_id = match channels.get(&message.topic) {
            Some(&id) => id,
            None => {
                let definition = ros2_definition(message.schema).unwrap_or_default();
                let schema = writer
                    .add_schema(message.schema, "ros2msg", definition.as_bytes())
                    .map_err(write_error)?;
                let id = writer
                    .add_channel(schema, &message.topic, "cdr", &BTreeMap::new())
                    .map_err(write_error)?;
                channels.insert(message.topic.clone(), id);
                id
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: sequence as u32,
            log_time: message.time_ns,
            publish_time: message.time_ns,
        };
        writer
            .write_to_known_channel(&header, &message.data)
            .map_err(write_error)?;
    }
    writer.finish().map_err(write_error)?;
    Ok(writer.into_inner().into_inner())
}

/// The messages as a rosbag2 sqlite3 file at `path` (which must not exist yet).
pub fn write_sqlite(path: &Path, messages: &[MessageToWrite]) -> Result<(), FormatError> {
    let connection = rusqlite::Connection::open(path).map_err(write_error)?;
    connection
        .execute_batch(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
             serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL); \
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
             timestamp INTEGER NOT NULL, data BLOB NOT NULL); \
             CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
        )
        .map_err(write_error)?;
    let mut topics: BTreeMap<String, i64> = BTreeMap::new();
    for message in messages {
        let next = topics.len() as i64 + 1;
        let topic_id = *topics.entry(message.topic.clone()).or_insert_with(|| next);
        if topic_id == next {
            connection
                .execute(
                    "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '')",
                    rusqlite::params![topic_id, message.topic, message.schema],
                )
                .map_err(write_error)?;
        }
        connection
            .execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                rusqlite::params![topic_id, message.time_ns as i64, message.data],
            )
            .map_err(write_error)?;
    }
    Ok(())
}

/// A rosbag2 `metadata.yaml` for one bag file of `storage` (`mcap`, `sqlite3`).
pub fn metadata_yaml(file_name: &str, storage: &str, messages: &[MessageToWrite]) -> String {
    let start = messages.iter().map(|m| m.time_ns).min().unwrap_or(0);
    let end = messages.iter().map(|m| m.time_ns).max().unwrap_or(0);
    let mut counts: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    for message in messages {
        *counts.entry((&message.topic, message.schema)).or_default() += 1;
    }
    let mut topics = String::new();
    for ((topic, schema), count) in counts {
        topics.push_str(&format!(
            "  - topic_metadata:\n      name: {topic}\n      type: {schema}\n      \
             serialization_format: cdr\n      offered_qos_profiles: ''\n    message_count: \
             {count}\n"
        ));
    }
    format!(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: {storage}\n  \
         duration:\n    nanoseconds: {}\n  starting_time:\n    nanoseconds_since_epoch: {start}\n  \
         message_count: {}\n  topics_with_message_count:\n{topics}  compression_format: ''\n  \
         compression_mode: ''\n  relative_file_paths:\n  - {file_name}\n",
        end - start,
        messages.len()
    )
}

/// ROS 1 type names of the ROS 2 ones (`sensor_msgs/msg/Image` -> `sensor_msgs/Image`).
fn ros1_type(schema: &str) -> String {
    schema.replacen("/msg/", "/", 1)
}

fn ros1_record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], body: &[u8]) {
    let mut header = Vec::new();
    for (name, value) in fields {
        header.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
        header.extend_from_slice(name.as_bytes());
        header.push(b'=');
        header.extend_from_slice(value);
    }
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&header);
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(body);
}

/// The messages (in ROS 1 serialization) as an indexed ROS 1 bag: the bag header (padded to
/// 4096 bytes, as rosbag writes it), one chunk (`compression`: `none` or `lz4`) with the
/// connections and messages, the chunk's index records, then the connection records and the
/// chunk info that the bag header's `index_pos` points at.
pub fn write_ros1(messages: &[MessageToWrite], compression: &str) -> Result<Vec<u8>, FormatError> {
    // topic -> (id, type)
    let mut connections: BTreeMap<String, (u32, String)> = BTreeMap::new();
    // id -> (time, offset in the chunk) of each message
    let mut index: BTreeMap<u32, Vec<(u64, u32)>> = BTreeMap::new();
    let mut chunk = Vec::new();
    let connection_record = |out: &mut Vec<u8>, id: u32, topic: &str, kind: &str| {
        let (definition, md5sum) = ros1_definition(kind).unwrap_or((String::new(), "*"));
        let mut body = Vec::new();
        for (name, value) in [
            ("topic", topic),
            ("type", kind),
            ("md5sum", md5sum),
            ("message_definition", definition.as_str()),
        ] {
            body.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
            body.extend_from_slice(name.as_bytes());
            body.push(b'=');
            body.extend_from_slice(value.as_bytes());
        }
        ros1_record(
            out,
            &[
                ("op", &[0x07]),
                ("conn", &id.to_le_bytes()),
                ("topic", topic.as_bytes()),
            ],
            &body,
        );
    };
    let time_bytes = |time_ns: u64| {
        let mut time = ((time_ns / 1_000_000_000) as u32).to_le_bytes().to_vec();
        time.extend_from_slice(&((time_ns % 1_000_000_000) as u32).to_le_bytes());
        time
    };
    for message in messages {
        let next = connections.len() as u32;
        let (id, _) = connections
            .entry(message.topic.clone())
            .or_insert_with(|| (next, ros1_type(message.schema)))
            .clone();
        if id == next {
            connection_record(&mut chunk, id, &message.topic, &ros1_type(message.schema));
        }
        index
            .entry(id)
            .or_default()
            .push((message.time_ns, chunk.len() as u32));
        ros1_record(
            &mut chunk,
            &[
                ("op", &[0x02]),
                ("conn", &id.to_le_bytes()),
                ("time", &time_bytes(message.time_ns)),
            ],
            &message.data,
        );
    }
    let compressed = match compression {
        "none" => chunk.clone(),
        "lz4" => {
            use std::io::Write;
            let mut encoder = lz4::EncoderBuilder::new()
                .build(Vec::new())
                .map_err(write_error)?;
            encoder.write_all(&chunk).map_err(write_error)?;
            let (bytes, result) = encoder.finish();
            result.map_err(write_error)?;
            bytes
        }
        other => {
            return Err(FormatError::new(format!(
                "ROS 1 chunks: no compression `{other}`"
            )));
        }
    };
    const BAG_HEADER_LENGTH: usize = 4096;
    let bag_header = |index_pos: u64| {
        let mut record = Vec::new();
        let connection_count = connections.len() as u32;
        ros1_record(
            &mut record,
            &[
                ("op", &[0x03]),
                ("index_pos", &index_pos.to_le_bytes()),
                ("conn_count", &connection_count.to_le_bytes()),
                ("chunk_count", &1u32.to_le_bytes()),
            ],
            &[],
        );
        // Padded with spaces to 4096 bytes, the body's length counting the padding.
        let padding = BAG_HEADER_LENGTH.saturating_sub(record.len());
        let body_length_at = record.len() - 4;
        record[body_length_at..].copy_from_slice(&(padding as u32).to_le_bytes());
        record.extend(std::iter::repeat_n(b' ', padding));
        record
    };
    let mut out = super::ros1::ROS1_MAGIC.to_vec();
    out.extend(bag_header(0));
    let chunk_position = out.len() as u64;
    ros1_record(
        &mut out,
        &[
            ("op", &[0x05]),
            ("compression", compression.as_bytes()),
            ("size", &(chunk.len() as u32).to_le_bytes()),
        ],
        &compressed,
    );
    for (id, entries) in &index {
        let mut body = Vec::new();
        for (time_ns, offset) in entries {
            body.extend(time_bytes(*time_ns));
            body.extend_from_slice(&offset.to_le_bytes());
        }
        ros1_record(
            &mut out,
            &[
                ("op", &[0x04]),
                ("ver", &1u32.to_le_bytes()),
                ("conn", &id.to_le_bytes()),
                ("count", &(entries.len() as u32).to_le_bytes()),
            ],
            &body,
        );
    }
    let index_position = out.len() as u64;
    for (topic, (id, kind)) in &connections {
        connection_record(&mut out, *id, topic, kind);
    }
    let start = messages.iter().map(|m| m.time_ns).min().unwrap_or(0);
    let end = messages.iter().map(|m| m.time_ns).max().unwrap_or(0);
    let mut counts = Vec::new();
    for (id, entries) in &index {
        counts.extend_from_slice(&id.to_le_bytes());
        counts.extend_from_slice(&(entries.len() as u32).to_le_bytes());
    }
    ros1_record(
        &mut out,
        &[
            ("op", &[0x06]),
            ("ver", &1u32.to_le_bytes()),
            ("chunk_pos", &chunk_position.to_le_bytes()),
            ("start_time", &time_bytes(start)),
            ("end_time", &time_bytes(end)),
            ("count", &(index.len() as u32).to_le_bytes()),
        ],
        &counts,
    );
    let header = bag_header(index_position);
    let at = super::ros1::ROS1_MAGIC.len();
    out[at..at + header.len()].copy_from_slice(&header);
    Ok(out)
}
