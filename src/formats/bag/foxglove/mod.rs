//! Foxglove's own schemas in MCAP (`foxglove.RawImage`, `CompressedImage`,
//! `CameraCalibration`, `FrameTransform(s)`, `PointCloud`), in protobuf (the schema record holds
//! a `FileDescriptorSet`, read by [`protobuf`] with `prost-reflect`'s dynamic messages) or
//! JSON (schema encoding `jsonschema`, read by [`json`]), turned into what the ROS readers
//! make of their messages ([`messages`]), so that the frames of a Foxglove recording are
//! assembled as a ROS bag's. [`Wire`] is how any channel's messages are serialized.

mod json;
mod messages;
mod node;
mod protobuf;

use super::camera_info::{CameraInfo, decode_camera_info};
use super::image::{ImageMessage, decode_compressed_image, decode_image};
use super::point_cloud2::{
    CloudSummary, DecodedCloud, decode_point_cloud2, summarize_point_cloud2,
};
use super::records::ChannelInfo;
use super::serialization::{MessageError, decode_header};
use super::tf_message::{StampedTransform, decode_tf_message};
use crate::formats::FormatError;
use node::Node;

/// A Foxglove schema pushdrag reads, by its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FoxgloveSchema {
    RawImage,
    CompressedImage,
    CameraCalibration,
    FrameTransform,
    FrameTransforms,
    PointCloud,
}

impl FoxgloveSchema {
    /// The schema named `name` (`foxglove.RawImage`, ...), if pushdrag reads it.
    pub fn of_name(name: &str) -> Option<FoxgloveSchema> {
        Some(match name {
            "foxglove.RawImage" => FoxgloveSchema::RawImage,
            "foxglove.CompressedImage" => FoxgloveSchema::CompressedImage,
            "foxglove.CameraCalibration" => FoxgloveSchema::CameraCalibration,
            "foxglove.FrameTransform" => FoxgloveSchema::FrameTransform,
            "foxglove.FrameTransforms" => FoxgloveSchema::FrameTransforms,
            "foxglove.PointCloud" => FoxgloveSchema::PointCloud,
            _ => return None,
        })
    }

    /// The ROS 2 type the schema is read as (frames classify channels by it).
    pub fn ros_type(self) -> &'static str {
        match self {
            FoxgloveSchema::RawImage => "sensor_msgs/msg/Image",
            FoxgloveSchema::CompressedImage => "sensor_msgs/msg/CompressedImage",
            FoxgloveSchema::CameraCalibration => "sensor_msgs/msg/CameraInfo",
            FoxgloveSchema::FrameTransform | FoxgloveSchema::FrameTransforms => {
                "tf2_msgs/msg/TFMessage"
            }
            FoxgloveSchema::PointCloud => "sensor_msgs/msg/PointCloud2",
        }
    }
}

/// How a Foxglove channel's messages are serialized.
#[derive(Clone, Debug)]
enum Codec {
    /// Protobuf, the message type found in the channel's `FileDescriptorSet`.
    Protobuf(prost_reflect::MessageDescriptor),
    Json,
}

/// How a channel's messages are serialized, and so how they are decoded.
#[derive(Clone, Debug)]
pub struct Wire(Serialization);

#[derive(Clone, Debug)]
enum Serialization {
    /// A ROS message: CDR (ROS 2) when `cdr`, else ROS 1.
    Ros { cdr: bool },
    Foxglove {
        schema: FoxgloveSchema,
        codec: Codec,
    },
}

/// Whether a channel is one of Foxglove's schemas pushdrag reads, in an encoding it reads.
pub fn is_foxglove(channel: &ChannelInfo) -> bool {
    FoxgloveSchema::of_name(&channel.schema).is_some()
        && matches!(channel.encoding.as_str(), "protobuf" | "json")
}

impl Wire {
    /// A ROS message's wire: CDR when `cdr`, else ROS 1.
    pub fn ros(cdr: bool) -> Wire {
        Wire(Serialization::Ros { cdr })
    }

    /// How `channel`'s messages are serialized: `cdr`, `ros1`, or a Foxglove schema in
    /// `protobuf` (its descriptor set read and checked here) or `json`.
    pub fn of(channel: &ChannelInfo) -> Result<Wire, FormatError> {
        let topic = &channel.topic;
        match channel.encoding.as_str() {
            "cdr" => return Ok(Wire::ros(true)),
            "ros1" => return Ok(Wire::ros(false)),
            _ => {}
        }
        let Some(schema) = FoxgloveSchema::of_name(&channel.schema) else {
            return Err(FormatError::new(format!(
                "topic {topic}: message encoding `{}` is neither cdr nor ros1",
                channel.encoding
            )));
        };
        let record = channel.schema_record.as_deref();
        let schema_encoding = record.map_or("", |r| r.encoding.as_str());
        let codec = match (channel.encoding.as_str(), schema_encoding) {
            ("protobuf", "protobuf") => {
                let data = record.map_or(&[][..], |r| r.data.as_slice());
                Codec::Protobuf(
                    protobuf::message_descriptor(data, &channel.schema)
                        .map_err(|error| FormatError::new(format!("topic {topic}: {error}")))?,
                )
            }
            ("json", "jsonschema" | "") => Codec::Json,
            (message, schema) => {
                return Err(FormatError::new(format!(
                    "topic {topic}: {} in message encoding `{message}` with schema encoding \
                     `{schema}`: pushdrag reads protobuf with a protobuf schema, or json",
                    channel.schema
                )));
            }
        };
        Ok(Wire(Serialization::Foxglove { schema, codec }))
    }

    /// Whether a message's header (stamp and frame id) needs the whole message: a Foxglove
    /// image's `frame_id` comes after its data.
    pub fn header_needs_whole_message(&self) -> bool {
        matches!(self.0, Serialization::Foxglove { .. })
    }

    /// The CDR flag of a ROS message (`None` for a Foxglove one).
    pub fn ros_cdr(&self) -> Option<bool> {
        match self.0 {
            Serialization::Ros { cdr } => Some(cdr),
            Serialization::Foxglove { .. } => None,
        }
    }

    /// A Foxglove message decoded into a tree, checked to be of `wanted` schemas.
    fn foxglove(&self, data: &[u8]) -> Result<(FoxgloveSchema, Node), MessageError> {
        match &self.0 {
            Serialization::Ros { .. } => Err(MessageError::Invalid(
                "a ROS message is not a Foxglove message".to_owned(),
            )),
            Serialization::Foxglove { schema, codec } => {
                let tree = match codec {
                    Codec::Protobuf(descriptor) => protobuf::decode(descriptor, data)?,
                    Codec::Json => json::decode(data)?,
                };
                Ok((*schema, tree))
            }
        }
    }

    /// A message's header: its stamp and frame id.
    pub fn header(&self, data: &[u8]) -> Result<(u64, String), MessageError> {
        match self.0 {
            Serialization::Ros { cdr } => decode_header(data, cdr),
            Serialization::Foxglove { .. } => {
                let (_, mut message) = self.foxglove(data)?;
                messages::header(&mut message)
            }
        }
    }

    /// A `tf2_msgs/TFMessage`, or a Foxglove `FrameTransform(s)`.
    pub fn transforms(&self, data: &[u8]) -> Result<Vec<StampedTransform>, MessageError> {
        match self.0 {
            Serialization::Ros { cdr } => decode_tf_message(data, cdr),
            Serialization::Foxglove { .. } => {
                let (schema, message) = self.foxglove(data)?;
                messages::transforms(schema, message)
            }
        }
    }

    /// A `sensor_msgs/CameraInfo`, or a Foxglove `CameraCalibration`.
    pub fn camera_info(&self, data: &[u8]) -> Result<CameraInfo, MessageError> {
        match self.0 {
            Serialization::Ros { cdr } => decode_camera_info(data, cdr),
            Serialization::Foxglove { .. } => {
                let (schema, message) = self.foxglove(data)?;
                messages::camera_info(schema, message)
            }
        }
    }

    /// An image message: a ROS `Image` (when `raw`) or `CompressedImage`, or a Foxglove
    /// `RawImage` or `CompressedImage` (its pixels then owned).
    pub fn image<'a>(&self, raw: bool, data: &'a [u8]) -> Result<ImageMessage<'a>, MessageError> {
        match self.0 {
            Serialization::Ros { cdr } if raw => decode_image(data, cdr).map(ImageMessage::Raw),
            Serialization::Ros { cdr } => {
                decode_compressed_image(data, cdr).map(ImageMessage::Compressed)
            }
            Serialization::Foxglove { .. } => {
                let (schema, message) = self.foxglove(data)?;
                messages::image(schema, message)
            }
        }
    }

    /// A `sensor_msgs/PointCloud2`, or a Foxglove `PointCloud` (its points placed by its
    /// `pose` in its `frame_id`).
    pub fn point_cloud(&self, data: &[u8]) -> Result<DecodedCloud, MessageError> {
        match self.0 {
            Serialization::Ros { cdr } => decode_point_cloud2(data, cdr),
            Serialization::Foxglove { .. } => {
                let (schema, message) = self.foxglove(data)?;
                messages::point_cloud(schema, message)
            }
        }
    }

    /// A point cloud message's points counted and bounded.
    pub fn cloud_summary(&self, data: &[u8]) -> Result<CloudSummary, MessageError> {
        match self.0 {
            Serialization::Ros { cdr } => summarize_point_cloud2(data, cdr),
            Serialization::Foxglove { .. } => {
                let decoded = self.point_cloud(data)?;
                Ok(messages::summary_of(decoded))
            }
        }
    }
}

#[cfg(test)]
mod tests;
