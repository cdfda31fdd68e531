//! ROS bags in MCAP, split the way the data is: [`records`] (MCAP framing and chunks),
//! [`serialization`] (CDR and ROS 1 bytes), one module per message ([`point_cloud2`],
//! [`detection3d`]), and a thin reader ([`read_bag`]: the channel table and the frames of a
//! PointCloud2 topic with their detections, every chunk decompressed once) and [`writer`].

pub mod detection3d;
pub mod point_cloud2;
mod records;
pub mod serialization;
pub mod writer;

pub use detection3d::{Detection, decode_detection3d_array, encode_detection3d_array};
pub use point_cloud2::{DecodedCloud, decode_point_cloud2, encode_point_cloud2};
pub use serialization::MessageError;
pub use writer::{FrameToWrite, write_bag};

use super::FormatError;
use crate::model::Cloud;
use records::for_each_message;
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
    let is_cloud_schema = |schema: &str| schema == POINT_CLOUD2_ROS2 || schema == POINT_CLOUD2_ROS1;
    // One pass: message counts per channel, and the frames of every PointCloud2 channel that
    // may be the one wanted (the only one, or the one named) with the detections.
    let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
    let mut frames_by_channel: BTreeMap<u16, Vec<Frame>> = BTreeMap::new();
    let mut detections_by_channel: BTreeMap<u16, Vec<(u64, u64, Vec<Detection>)>> = BTreeMap::new();
    let channels = for_each_message(bytes, |channel_id, channel, log_time, data| {
        *counts.entry(channel_id).or_default() += 1;
        let wanted = topic.is_none_or(|wanted| wanted == channel.topic);
        if is_cloud_schema(&channel.schema) && wanted {
            let cdr = channel.encoding == "cdr";
            if !cdr && channel.encoding != "ros1" {
                return Err(FormatError::new(format!(
                    "topic {}: message encoding `{}` is neither cdr nor ros1",
                    channel.topic, channel.encoding
                )));
            }
            let frames = frames_by_channel.entry(channel_id).or_default();
            let decoded = decode_point_cloud2(data, cdr).map_err(|error| {
                FormatError::new(format!(
                    "topic {}: message {}: {error}",
                    channel.topic,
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
        } else if channel.schema == DETECTION3D_ARRAY_ROS2 && channel.encoding == "cdr" {
            let messages = detections_by_channel.entry(channel_id).or_default();
            let (stamp, detections) = decode_detection3d_array(data).map_err(|error| {
                FormatError::new(format!(
                    "topic {}: message {}: {error}",
                    channel.topic,
                    messages.len()
                ))
            })?;
            messages.push((stamp, log_time, detections));
        }
        Ok(())
    })?;
    let topics: Vec<TopicInfo> = channels
        .iter()
        .map(|(&id, channel)| TopicInfo {
            topic: channel.topic.clone(),
            schema: channel.schema.clone(),
            encoding: channel.encoding.clone(),
            messages: counts.get(&id).copied().unwrap_or(0),
        })
        .collect();
    let cloud_channels: Vec<u16> = channels
        .iter()
        .filter(|(_, c)| is_cloud_schema(&c.schema))
        .map(|(&id, _)| id)
        .collect();
    let cloud_channel = match topic {
        Some(wanted) => {
            let (&id, found) = channels
                .iter()
                .find(|(_, c)| c.topic == wanted)
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "no topic {wanted}; the bag has {}",
                        topics_text(&topics)
                    ))
                })?;
            if !is_cloud_schema(&found.schema) {
                return Err(FormatError::new(format!(
                    "topic {wanted} is {}, not sensor_msgs/PointCloud2",
                    found.schema
                )));
            }
            id
        }
        None => match cloud_channels[..] {
            [only] => only,
            [] => {
                return Err(FormatError::new(format!(
                    "no sensor_msgs/PointCloud2 topic; the bag has {}",
                    topics_text(&topics)
                )));
            }
            _ => {
                let names: Vec<&str> = cloud_channels
                    .iter()
                    .filter_map(|id| channels.get(id))
                    .map(|c| c.topic.as_str())
                    .collect();
                return Err(FormatError::new(format!(
                    "several PointCloud2 topics ({}): choose one with --topic",
                    names.join(", ")
                )));
            }
        },
    };
    let cloud_topic = channels
        .get(&cloud_channel)
        .map(|c| c.topic.clone())
        .unwrap_or_default();
    let mut frames = frames_by_channel.remove(&cloud_channel).unwrap_or_default();
    // The first Detection3DArray channel is the detector's.
    let detection = detections_by_channel.into_iter().next();
    let detection_topic = detection
        .as_ref()
        .and_then(|(id, _)| channels.get(id))
        .map(|c| c.topic.clone());
    for (stamp, log_time, detections) in detection.map(|(_, d)| d).unwrap_or_default() {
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
        cloud_topic,
        detection_topic,
        frames,
    })
}

#[cfg(test)]
mod tests;
