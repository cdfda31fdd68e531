//! Writing planned gripper paths as `nav_msgs/Path` messages in a ROS 2 MCAP (profile ros2,
//! CDR), one topic per target, for the robot's own tools (RViz2, Foxglove, a planner node).

use super::serialization::CdrWriter;
use crate::formats::FormatError;
use std::collections::BTreeMap;

/// The ROS 2 type name of a path.
pub const PATH_ROS2: &str = "nav_msgs/msg/Path";

/// One path to write: its topic, frame, the header stamp, and each pose's stamp and position
/// (the orientation is left as identity: the plan gives positions only).
pub struct PathToWrite<'a> {
    pub topic: &'a str,
    pub frame_id: &'a str,
    pub stamp_ns: u64,
    pub poses: &'a [(u64, [f64; 3])],
}

/// Encodes one `nav_msgs/Path` in CDR little endian.
pub fn encode_path(path: &PathToWrite<'_>) -> Vec<u8> {
    let mut out = CdrWriter::new();
    out.header(path.stamp_ns, path.frame_id);
    out.u32(u32::try_from(path.poses.len()).unwrap_or(u32::MAX));
    for (stamp_ns, position) in path.poses {
        out.header(*stamp_ns, path.frame_id);
        for value in position {
            out.f64(*value);
        }
        for value in [0.0, 0.0, 0.0, 1.0] {
            out.f64(value);
        }
    }
    out.bytes
}

/// A ROS 2 MCAP holding each path on its topic, logged at its header stamp.
pub fn write_paths(paths: &[PathToWrite<'_>]) -> Result<Vec<u8>, FormatError> {
    let failed =
        |error: mcap::McapError| FormatError::new(format!("cannot write the MCAP: {error}"));
    let options = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("pushdrag ", env!("CARGO_PKG_VERSION")));
    let mut writer = options
        .create(std::io::Cursor::new(Vec::new()))
        .map_err(failed)?;
    let definition = super::definitions::ros2_definition(PATH_ROS2).unwrap_or_default();
    let schema = writer
        .add_schema(PATH_ROS2, "ros2msg", definition.as_bytes())
        .map_err(failed)?;
    let mut channels: BTreeMap<&str, u16> = BTreeMap::new();
    for (sequence, path) in paths.iter().enumerate() {
        let channel_id = match channels.get(path.topic) {
            Some(channel) => *channel,
            None => {
                let channel = writer
                    .add_channel(schema, path.topic, "cdr", &BTreeMap::new())
                    .map_err(failed)?;
                channels.insert(path.topic, channel);
                channel
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: u32::try_from(sequence).unwrap_or(u32::MAX),
            log_time: path.stamp_ns,
            publish_time: path.stamp_ns,
        };
        writer
            .write_to_known_channel(&header, &encode_path(path))
            .map_err(failed)?;
    }
    writer.finish().map_err(failed)?;
    Ok(writer.into_inner().into_inner())
}
