//! Live: a running ROS 2 robot's messages, read from its DDS graph (feature `live`, module
//! `dds`: RTPS over UDP, ROS 2's names and QoS, read-only), made into frames exactly as a
//! bag's ([`source`]), held for the last minute in a byte-bounded [`ring`] that is saved as a
//! ROS 2 bag, counted for the operator ([`status`]), all of it driven by one
//! [`session::LiveSession`] that the CLI and the app share. `publish`, `node_params` and
//! `services` are `pushdrag node`'s side (its own topics and its parameters), `param_client`
//! the app's client of a node's parameters.

#[cfg(feature = "live")]
pub mod dds;
#[cfg(feature = "live")]
pub mod node_params;
#[cfg(feature = "live")]
pub mod param_client;
#[cfg(feature = "live")]
pub mod publish;
pub mod ring;
mod ring_writer;
#[cfg(feature = "live")]
pub mod services;
#[cfg(feature = "live")]
pub mod session;
pub mod source;
// Its counters are the session's (feature `live`); its status types are shared with the app.
#[cfg_attr(not(feature = "live"), allow(dead_code))]
pub mod status;

pub use ring::{MessageRing, SaveError, SavedBag};
#[cfg(feature = "live")]
pub use session::{LiveSession, LiveSettings, Turn};
pub use source::{Counts, LiveFrames, ReadyFrame};
pub use status::{LatencySummary, LiveStatus, TopicStatus};

use std::sync::Arc;

/// One message as it came off the graph: its ROS 2 topic and type, its CDR bytes with their
/// 4-byte encapsulation header, as a ROS 2 bag would hold them (shared, not copied, by the
/// frame source and the ring), and the QoS it was read with.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveMessage {
    /// `/camera/camera/color/image_raw`.
    pub topic: String,
    /// `sensor_msgs/msg/Image`.
    pub schema: String,
    pub data: Arc<[u8]>,
    /// When it arrived, in nanoseconds since the Unix epoch.
    pub received_ns: u64,
    pub qos: TopicQos,
}

/// The QoS of a topic, as a ROS 2 publisher offers it and a rosbag2 `metadata.yaml` notes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TopicQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (a late joiner gets the last `depth` messages), else volatile.
    pub transient_local: bool,
    /// Keep last `depth`.
    pub depth: u32,
}

impl TopicQos {
    /// What ROS 2's publishers of `topic` offer: `/tf_static` reliable and transient local
    /// (depth 100, as tf2's static broadcaster), `/tf` reliable (100), sensor data best effort
    /// (depth 5, ROS 2's sensor data profile).
    pub fn of(topic: &str, kind: MessageKind) -> TopicQos {
        match (topic, kind) {
            ("/tf_static", _) => TopicQos {
                reliable: true,
                transient_local: true,
                depth: 100,
            },
            (_, MessageKind::Tf) => TopicQos {
                reliable: true,
                transient_local: false,
                depth: 100,
            },
            _ => TopicQos {
                reliable: false,
                transient_local: false,
                depth: 5,
            },
        }
    }
}

/// The message types a frame is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MessageKind {
    PointCloud2,
    Image,
    CompressedImage,
    CameraInfo,
    Tf,
    Detections,
}

impl MessageKind {
    /// The kind of a ROS 2 type (`sensor_msgs/msg/Image`); none for a type frames do not use.
    pub fn of(schema: &str) -> Option<MessageKind> {
        Some(match schema {
            "sensor_msgs/msg/PointCloud2" => MessageKind::PointCloud2,
            "sensor_msgs/msg/Image" => MessageKind::Image,
            "sensor_msgs/msg/CompressedImage" => MessageKind::CompressedImage,
            "sensor_msgs/msg/CameraInfo" => MessageKind::CameraInfo,
            "tf2_msgs/msg/TFMessage" => MessageKind::Tf,
            "vision_msgs/msg/Detection3DArray" => MessageKind::Detections,
            _ => return None,
        })
    }

    /// Whether the graph sends these as sensor data (best effort) rather than reliably.
    pub fn is_sensor_data(self) -> bool {
        !matches!(self, MessageKind::Tf)
    }
}

/// A ROS 2 topic as DDS names it: `/tf` -> `rt/tf`.
pub fn dds_topic_name(ros_topic: &str) -> String {
    format!("rt/{}", ros_topic.trim_start_matches('/'))
}

/// The ROS 2 topic of a DDS topic (`rt/tf` -> `/tf`); none for a topic that is not a ROS 2
/// topic (services are `rq/`, `rr/`; DDS's own have no prefix).
pub fn ros_topic_name(dds_topic: &str) -> Option<String> {
    dds_topic
        .strip_prefix("rt/")
        .filter(|rest| !rest.is_empty())
        .map(|rest| format!("/{rest}"))
}

/// The ROS 2 type of a DDS type: `sensor_msgs::msg::dds_::Image_` -> `sensor_msgs/msg/Image`.
pub fn ros_type_name(dds_type: &str) -> Option<String> {
    let (package, rest) = dds_type.split_once("::msg::dds_::")?;
    let name = rest.strip_suffix('_')?;
    let valid = |part: &str| {
        !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    (valid(package) && valid(name)).then(|| format!("{package}/msg/{name}"))
}

/// The DDS type of a ROS 2 type: `sensor_msgs/msg/Image` -> `sensor_msgs::msg::dds_::Image_`.
pub fn dds_type_name(ros_type: &str) -> Option<String> {
    let (package, name) = ros_type.split_once("/msg/")?;
    Some(format!("{package}::msg::dds_::{name}_"))
}

/// Whether `topic` is in namespace `namespace` (`/robot1` holds `/robot1/camera/...`);
/// `/tf` and `/tf_static` are in every namespace, as the robot's TF is one tree.
pub fn in_namespace(topic: &str, namespace: Option<&str>) -> bool {
    match namespace.map(|ns| ns.trim_end_matches('/')) {
        None | Some("") => true,
        Some(namespace) => {
            let namespace = format!("/{}", namespace.trim_start_matches('/'));
            topic == "/tf"
                || topic == "/tf_static"
                || topic
                    .strip_prefix(&namespace)
                    .is_some_and(|rest| rest.starts_with('/'))
        }
    }
}

#[cfg(test)]
mod tests;
