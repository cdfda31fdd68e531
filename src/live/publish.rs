//! The node's side of DDS (`pushdrag node`, feature `live`): writers on the node's own topics
//! only (`~/decisions`, `~/target_{id}/path`, under the node's namespace and name), never on a
//! robot's topic. A message is written as the CDR body pushdrag already encodes for bags; the
//! writer adds the encapsulation header (CDR little endian) as ROS 2's middleware does.

use super::dds::DdsError;
use super::{dds_topic_name, dds_type_name};
use bytes::Bytes;
use rustdds::no_key::{DataWriter, SerializerAdapter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, Publisher, QosPolicies, QosPolicyBuilder, RepresentationIdentifier,
    TopicKind,
};
use std::collections::BTreeMap;

/// The ROS 2 type of a decision document.
pub const STRING_ROS2: &str = "std_msgs/msg/String";

/// The most target paths the node keeps a writer for; a target past them is named, not
/// published (a detector that numbers every detection anew would otherwise make writers
/// without end).
pub const MOST_PATH_TOPICS: usize = 64;

/// A message's CDR body (little endian, without the encapsulation header).
pub struct CdrBody(pub Vec<u8>);

/// Writes a [`CdrBody`] as it is.
pub struct CdrBodyOut;

impl SerializerAdapter<CdrBody> for CdrBodyOut {
    type Error = std::convert::Infallible;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &CdrBody) -> Result<Bytes, Self::Error> {
        Ok(Bytes::copy_from_slice(&value.0))
    }
}

/// The body of a `std_msgs/String`: its length with the terminating NUL, the bytes, the NUL.
pub fn string_body(text: &str) -> Vec<u8> {
    let mut body = Vec::with_capacity(text.len() + 5);
    let length = u32::try_from(text.len() + 1).unwrap_or(u32::MAX);
    body.extend_from_slice(&length.to_le_bytes());
    body.extend_from_slice(text.as_bytes());
    body.push(0);
    body
}

/// The body of a bag payload (which starts with the 4-byte encapsulation header).
pub fn body_of_payload(payload: &[u8]) -> Vec<u8> {
    payload.get(4..).unwrap_or_default().to_vec()
}

/// The QoS of the node's topics: ROS 2's default (reliable, volatile, keep last 10).
fn node_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
        .build()
}

/// The fully qualified name of a node's private topic `~/suffix`.
pub fn private_topic(namespace: Option<&str>, name: &str, suffix: &str) -> String {
    let namespace = namespace.unwrap_or("").trim_matches('/');
    let suffix = suffix.trim_start_matches('/');
    match namespace {
        "" => format!("/{name}/{suffix}"),
        namespace => format!("/{namespace}/{name}/{suffix}"),
    }
}

/// The node's writers.
pub struct NodeOutputs {
    participant: DomainParticipant,
    publisher: Publisher,
    namespace: Option<String>,
    name: String,
    decisions: DataWriter<CdrBody, CdrBodyOut>,
    paths: BTreeMap<String, DataWriter<CdrBody, CdrBodyOut>>,
}

impl NodeOutputs {
    /// The writers of node `name` in `namespace`, on `participant`.
    pub fn new(
        participant: &DomainParticipant,
        namespace: Option<&str>,
        name: &str,
    ) -> Result<NodeOutputs, DdsError> {
        let fail = |topic: &str, message: String| DdsError::Publish {
            topic: topic.to_owned(),
            message,
        };
        let publisher = participant
            .create_publisher(&node_qos())
            .map_err(|e| fail("the node's publisher", e.to_string()))?;
        let decisions_topic = private_topic(namespace, name, "decisions");
        let decisions = writer(participant, &publisher, &decisions_topic, STRING_ROS2)?;
        let mut outputs = NodeOutputs {
            participant: participant.clone(),
            publisher,
            namespace: namespace.map(str::to_owned),
            name: name.to_owned(),
            decisions,
            paths: BTreeMap::new(),
        };
        if std::env::var_os("DEBUG_PRE").is_some() {
            let topic = private_topic(namespace, name, "target_1/path");
            let w = writer(participant, &outputs.publisher, &topic, crate::formats::bag::path_writer::PATH_ROS2)?;
            outputs.paths.insert(topic, w);
        }
        Ok(outputs)
    }

    /// The ROS 2 name of the decisions topic.
    pub fn decisions_topic(&self) -> String {
        private_topic(self.namespace.as_deref(), &self.name, "decisions")
    }

    /// Publishes one frame's decision document.
    pub fn publish_decision(&self, json: &str) -> Result<(), DdsError> {
        self.decisions
            .write(CdrBody(string_body(json)), None)
            .map_err(|e| DdsError::Publish {
                topic: self.decisions_topic(),
                message: e.to_string(),
            })
    }

    /// Publishes a target's `nav_msgs/Path` (a bag payload) on `~/target_{id}/path`.
    pub fn publish_path(&mut self, target_id: &str, payload: &[u8]) -> Result<(), DdsError> {
        let topic = private_topic(
            self.namespace.as_deref(),
            &self.name,
            &format!("target_{target_id}/path"),
        );
        if !self.paths.contains_key(&topic) {
            if self.paths.len() >= MOST_PATH_TOPICS {
                return Err(DdsError::Publish {
                    topic,
                    message: format!("more than {MOST_PATH_TOPICS} targets' paths"),
                });
            }
            let path_writer = writer(
                &self.participant,
                &self.publisher,
                &topic,
                crate::formats::bag::path_writer::PATH_ROS2,
            )?;
            self.paths.insert(topic.clone(), path_writer);
        }
        let Some(path_writer) = self.paths.get(&topic) else {
            return Ok(());
        };
        path_writer
            .write(CdrBody(body_of_payload(payload)), None)
            .map_err(|e| DdsError::Publish {
                topic,
                message: e.to_string(),
            })
    }
}

/// A writer of ROS 2 topic `topic` of type `ros_type`.
fn writer(
    participant: &DomainParticipant,
    publisher: &Publisher,
    topic: &str,
    ros_type: &str,
) -> Result<DataWriter<CdrBody, CdrBodyOut>, DdsError> {
    let fail = |message: String| DdsError::Publish {
        topic: topic.to_owned(),
        message,
    };
    let dds_type = dds_type_name(ros_type).ok_or_else(|| fail(format!("type {ros_type}")))?;
    let qos = node_qos();
    let dds_topic = participant
        .create_topic(dds_topic_name(topic), dds_type, &qos, TopicKind::NoKey)
        .map_err(|e| fail(e.to_string()))?;
    publisher
        .create_datawriter_no_key::<CdrBody, CdrBodyOut>(&dds_topic, Some(qos))
        .map_err(|e| fail(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_string_is_its_length_with_the_nul_then_its_bytes() {
        assert_eq!(string_body("ab"), vec![3, 0, 0, 0, b'a', b'b', 0]);
        assert_eq!(string_body(""), vec![1, 0, 0, 0, 0]);
    }

    #[test]
    fn private_topics_are_under_the_namespace_and_the_node() {
        assert_eq!(
            private_topic(None, "pushdrag", "decisions"),
            "/pushdrag/decisions"
        );
        assert_eq!(
            private_topic(Some("/robot1/"), "planner", "target_3/path"),
            "/robot1/planner/target_3/path"
        );
    }
}
