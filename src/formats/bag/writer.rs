//! Writing a ROS 2 bag (MCAP, profile ros2, CDR, zstd chunks) with the `mcap` crate's writer:
//! PointCloud2 frames and their Detection3DArray.

use super::detection3d::{
    DETECTION3D_ARRAY_DEFINITION, DETECTION3D_DEFINITIONS, Detection, encode_detection3d_array,
};
use super::point_cloud2::{POINT_CLOUD2_DEFINITION, POINT_FIELD_DEFINITION, encode_point_cloud2};
use super::{DETECTION3D_ARRAY_ROS2, POINT_CLOUD2_ROS2};
use crate::formats::FormatError;
use crate::model::Cloud;
use std::collections::BTreeMap;

pub(super) const HEADER_DEFINITION: &str =
    "================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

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
    let with_detections = frames.iter().any(|f| !f.detections.is_empty());
    let detection_topic = with_detections.then_some(detection_topic);
    let mut writer = BagWriter::new(
        std::io::Cursor::new(Vec::new()),
        cloud_topic,
        detection_topic,
        true,
    )?;
    for frame in frames {
        writer.write(frame)?;
    }
    Ok(writer.finish()?.into_inner())
}

fn write_error(error: mcap::McapError) -> FormatError {
    FormatError::new(format!("cannot write the MCAP bag: {error}"))
}

/// A ROS 2 bag (MCAP, profile ros2, CDR) written a frame at a time, so that a long bag
/// never sits in memory whole.
pub struct BagWriter<W: std::io::Write + std::io::Seek> {
    writer: mcap::Writer<W>,
    cloud_channel: u16,
    detection_channel: Option<u16>,
    sequence: u32,
}

impl<W: std::io::Write + std::io::Seek> BagWriter<W> {
    /// Starts a bag on `out`: PointCloud2 on `cloud_topic`, Detection3DArray on
    /// `detection_topic` when given; chunks zstd-compressed when `compressed` (rosbag2's
    /// default is uncompressed).
    pub fn new(
        out: W,
        cloud_topic: &str,
        detection_topic: Option<&str>,
        compressed: bool,
    ) -> Result<BagWriter<W>, FormatError> {
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("pushdrag ", env!("CARGO_PKG_VERSION")))
            .compression(compressed.then_some(mcap::Compression::Zstd));
        let mut writer = options.create(out).map_err(write_error)?;
        let cloud_definition =
            format!("{POINT_CLOUD2_DEFINITION}{HEADER_DEFINITION}{POINT_FIELD_DEFINITION}");
        let cloud_schema = writer
            .add_schema(POINT_CLOUD2_ROS2, "ros2msg", cloud_definition.as_bytes())
            .map_err(write_error)?;
        let metadata = BTreeMap::new();
        let cloud_channel = writer
            .add_channel(cloud_schema, cloud_topic, "cdr", &metadata)
            .map_err(write_error)?;
        let detection_channel = match detection_topic {
            Some(topic) => {
                let definition = format!(
                    "{DETECTION3D_ARRAY_DEFINITION}{HEADER_DEFINITION}{DETECTION3D_DEFINITIONS}"
                );
                let schema = writer
                    .add_schema(DETECTION3D_ARRAY_ROS2, "ros2msg", definition.as_bytes())
                    .map_err(write_error)?;
                Some(
                    writer
                        .add_channel(schema, topic, "cdr", &metadata)
                        .map_err(write_error)?,
                )
            }
            None => None,
        };
        Ok(BagWriter {
            writer,
            cloud_channel,
            detection_channel,
            sequence: 0,
        })
    }

    /// Writes one frame (and its detections, when the bag has their topic).
    pub fn write(&mut self, frame: &FrameToWrite<'_>) -> Result<(), FormatError> {
        let stamp = frame
            .cloud
            .timestamp_ns
            .unwrap_or(u64::from(self.sequence) * 100_000_000);
        let header = mcap::records::MessageHeader {
            channel_id: self.cloud_channel,
            sequence: self.sequence,
            log_time: stamp,
            publish_time: stamp,
        };
        self.writer
            .write_to_known_channel(&header, &encode_point_cloud2(frame.cloud, stamp))
            .map_err(write_error)?;
        if let Some(channel_id) = self.detection_channel {
            let data = encode_detection3d_array(frame.detections, stamp, &frame.cloud.frame_id);
            let header = mcap::records::MessageHeader {
                channel_id,
                ..header
            };
            self.writer
                .write_to_known_channel(&header, &data)
                .map_err(write_error)?;
        }
        self.sequence += 1;
        Ok(())
    }

    /// Writes the summary and hands back the output.
    pub fn finish(mut self) -> Result<W, FormatError> {
        self.writer.finish().map_err(write_error)?;
        Ok(self.writer.into_inner())
    }
}
