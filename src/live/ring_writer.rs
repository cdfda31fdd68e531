//! The ring's messages written as rosbag2 writes a bag: a ROS 2 MCAP (profile `ros2`, each
//! topic a channel of `cdr` messages with its `ros2msg` schema and its offered QoS, the
//! messages byte for byte at their arrival times) and the folder's `metadata.yaml` (version
//! 9: each topic's QoS a list, as rosbag2 writes it since Jazzy).

use super::TopicQos;
use super::ring::{RingMessage, RingTopic};
use crate::formats::FormatError;
use crate::formats::bag::definitions::ros2_definition;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::sync::Arc;

fn write_error(error: mcap::McapError) -> FormatError {
    FormatError::new(format!("cannot write the bag: {error}"))
}

/// `messages` (in arrival order) as a ROS 2 MCAP into `out`; `metadata`, when given, is the
/// folder's `metadata.yaml`, also kept in the file as rosbag2's MCAP storage keeps it.
pub(super) fn write_mcap<W: Write + Seek>(
    out: &mut W,
    topics: &BTreeMap<Arc<str>, RingTopic>,
    messages: &[&RingMessage],
    metadata: Option<&str>,
) -> Result<(), FormatError> {
    let options = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("pushdrag ", env!("CARGO_PKG_VERSION")))
        .compression(None);
    let mut writer = options.create(out).map_err(write_error)?;
    let mut channels: BTreeMap<&str, u16> = BTreeMap::new();
    for (name, topic) in topics {
        let definition = ros2_definition(&topic.schema).unwrap_or_default();
        let schema = writer
            .add_schema(&topic.schema, "ros2msg", definition.as_bytes())
            .map_err(write_error)?;
        let channel_metadata =
            BTreeMap::from([("offered_qos_profiles".to_owned(), qos_yaml_text(topic.qos))]);
        let channel = writer
            .add_channel(schema, name, "cdr", &channel_metadata)
            .map_err(write_error)?;
        channels.insert(name, channel);
    }
    for (sequence, message) in messages.iter().enumerate() {
        let Some(&channel_id) = channels.get(&*message.topic) else {
            continue;
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: u32::try_from(sequence).unwrap_or(u32::MAX),
            log_time: message.received_ns,
            publish_time: message.received_ns,
        };
        writer
            .write_to_known_channel(&header, &message.data)
            .map_err(write_error)?;
    }
    if let Some(metadata) = metadata {
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "rosbag2".to_owned(),
                metadata: BTreeMap::from([("serialized_metadata".to_owned(), metadata.to_owned())]),
            })
            .map_err(write_error)?;
    }
    writer.finish().map(|_summary| ()).map_err(write_error)
}

/// A duration ROS 2 calls infinite, as rosbag2 writes it.
const INFINITE: &str = "sec: 9223372036\n  nsec: 854775807";

/// The lines of one QoS profile (without the list's dash), each indented by `indent`.
fn qos_lines(qos: TopicQos, indent: &str) -> String {
    let reliability = if qos.reliable {
        "reliable"
    } else {
        "best_effort"
    };
    let durability = if qos.transient_local {
        "transient_local"
    } else {
        "volatile"
    };
    let infinite = INFINITE.replace('\n', &format!("\n{indent}"));
    format!(
        "history: keep_last\n{indent}depth: {}\n{indent}reliability: {reliability}\n\
         {indent}durability: {durability}\n{indent}deadline:\n{indent}  {infinite}\n\
         {indent}lifespan:\n{indent}  {infinite}\n{indent}liveliness: automatic\n\
         {indent}liveliness_lease_duration:\n{indent}  {infinite}\n\
         {indent}avoid_ros_namespace_conventions: false\n",
        qos.depth
    )
}

/// The QoS as the YAML text rosbag2 puts in an MCAP channel's `offered_qos_profiles`.
fn qos_yaml_text(qos: TopicQos) -> String {
    format!("- {}", qos_lines(qos, "  ")).trim_end().to_owned()
}

/// The rosbag2 `metadata.yaml` of a folder of one MCAP file `file_name` holding `messages`.
pub(super) fn metadata_yaml(
    file_name: &str,
    topics: &BTreeMap<Arc<str>, RingTopic>,
    messages: &[&RingMessage],
) -> String {
    let start = messages.iter().map(|m| m.received_ns).min().unwrap_or(0);
    let end = messages.iter().map(|m| m.received_ns).max().unwrap_or(0);
    let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
    for message in messages {
        *counts.entry(&message.topic).or_default() += 1;
    }
    let mut listed = String::new();
    for (name, topic) in topics {
        let count = counts.get(&**name).copied().unwrap_or(0);
        listed.push_str(&format!(
            "  - topic_metadata:\n      name: {}\n      type: {}\n      \
             serialization_format: cdr\n      offered_qos_profiles:\n        - {}      \
             type_description_hash: \"\"\n    message_count: {count}\n",
            yaml_string(name),
            yaml_string(&topic.schema),
            qos_lines(topic.qos, "          ")
        ));
    }
    let duration = end - start;
    let count = messages.len();
    format!(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
         duration:\n    nanoseconds: {duration}\n  starting_time:\n    \
         nanoseconds_since_epoch: {start}\n  message_count: {count}\n  \
         topics_with_message_count:\n{listed}  compression_format: \"\"\n  \
         compression_mode: \"\"\n  relative_file_paths:\n    - {file}\n  files:\n    \
         - path: {file}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      \
         duration:\n        nanoseconds: {duration}\n      message_count: {count}\n  \
         custom_data: ~\n  ros_distro: \"\"\n",
        file = yaml_string(file_name),
    )
}

/// A YAML scalar that reads back as `text` (double-quoted, escaped).
fn yaml_string(text: &str) -> String {
    let mut quoted = String::with_capacity(text.len() + 2);
    quoted.push('"');
    for c in text.chars() {
        match c {
            '"' => quoted.push_str("\\\""),
            '\\' => quoted.push_str("\\\\"),
            c if c.is_control() => quoted.push_str(&format!("\\u{:04x}", c as u32)),
            c => quoted.push(c),
        }
    }
    quoted.push('"');
    quoted
}
