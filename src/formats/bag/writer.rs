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
