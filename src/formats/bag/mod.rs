//! ROS bags, split the way the data is: containers ([`container`]: a ROS 2 folder, MCAP
//! records in [`records`], sqlite3 in [`sqlite`], ROS 1 in [`ros1`]), [`index`] (where every
//! message of a bag is, found by one walk over its record headers), [`serialization`] (CDR
//! and ROS 1 bytes), one module per message ([`point_cloud2`], [`image`], [`camera_info`],
//! [`tf_message`], [`detection3d`]), [`frames`] (a bag's frames: each PointCloud2, or each
//! depth image deprojected with its camera_info and coloured, with its detections and the
//! TF buffer, decoded when asked for); the writers: [`writer`] (PointCloud2 bags),
//! [`image_writer`] (realsense-style image bags), [`path_writer`] (planned paths) and
//! [`realsense`] (a synthetic scene's recording encoded).

pub mod camera_info;
pub mod container;
pub mod definitions;
pub mod detection3d;
pub mod foxglove;
pub mod frames;
pub mod image;
pub mod image_writer;
pub mod index;
pub mod path_writer;
pub mod point_cloud2;
pub mod realsense;
mod records;
pub mod ros1;
pub mod serialization;
mod sqlite;
pub mod tf_message;
pub mod writer;
mod xyz_bounds;

pub use detection3d::{Detection, decode_detection3d_array, encode_detection3d_array};
pub use point_cloud2::{
    CloudSummary, DecodedCloud, decode_point_cloud2, encode_point_cloud2, summarize_point_cloud2,
};
pub use serialization::MessageError;
pub use writer::{FrameToWrite, write_bag};

pub use frames::{
    Channels, FrameRef, FrameSummary, OpenBag, read_bag, read_bag_at, read_bag_placed,
};
pub use records::{ChannelInfo, SchemaRecord};

use crate::model::Cloud;
use crate::perception::deproject::Intrinsics;
use crate::perception::tf::TfBuffer;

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

/// One frame of a bag: a PointCloud2 message, or a depth image deprojected.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The cloud in its sensor frame, with `frame_id` and the header stamp as
    /// `timestamp_ns`.
    pub cloud: Cloud,
    pub width: u32,
    pub height: u32,
    /// PointField names in message order (`x, y, z` and `rgb` for a deprojected image).
    pub fields: Vec<String>,
    pub log_time_ns: u64,
    /// Detections of this frame's stamp (the array nearest it, within the bag's tolerance),
    /// each in its own frame, stamped as `detection_match` says.
    pub detections: Vec<Detection>,
    /// How the detections were found (their array's stamp), or how far the nearest was.
    pub detection_match: frames::DetectionMatch,
    /// The pinhole the depth image was deprojected with (none for a PointCloud2).
    pub intrinsics: Option<Intrinsics>,
    /// The transform the cloud was moved by as it was read (`None`: in its sensor frame).
    pub placed: Option<nalgebra::Isometry3<f64>>,
}

/// An image topic of a bag, as its first message describes it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImageTopic {
    pub topic: String,
    /// `16UC1`, `rgb8`, `rgb8; jpeg compressed bgr8`, `16UC1; compressedDepth png`, ...
    pub encoding: String,
    pub width: u32,
    pub height: u32,
    pub depth: bool,
}

/// A bag's channel table, its frames, the image topics and the TF buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct Bag {
    pub container: container::Container,
    pub topics: Vec<TopicInfo>,
    /// The PointCloud2 or depth image topic the frames come from.
    pub cloud_topic: String,
    /// The colour image topic that coloured depth frames, if any.
    pub colour_topic: Option<String>,
    pub detection_topic: Option<String>,
    pub frames: Vec<Frame>,
    pub images: Vec<ImageTopic>,
    /// `/tf_static` and `/tf` (empty when the bag has no TF).
    pub tf: TfBuffer,
}

pub(crate) fn topics_text(topics: &[TopicInfo]) -> String {
    if topics.is_empty() {
        return "none".to_owned();
    }
    topics
        .iter()
        .map(|t| format!("{} ({}, {} messages)", t.topic, t.schema, t.messages))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests;
