//! The node's side of DDS (`pushdrag node`, feature `live`): writers on the node's own topics
//! only (`~/decisions`, `~/target_{id}/path`, `~/blocks`, under the node's namespace and name)
//! and on ROS 2's shared ones every node writes (`/diagnostics`, `/rosout`,
//! `/parameter_events`), never on a robot's camera or TF topic. A message is written as the CDR body pushdrag already encodes for bags; the
//! writer adds the encapsulation header (CDR little endian) as ROS 2's middleware does.

use super::dds::DdsError;
use super::{dds_topic_name, dds_type_name};
use bytes::Bytes;
use rustdds::no_key::{DataWriter, SerializerAdapter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, Publisher, QosPolicies, QosPolicyBuilder, RTPSEntity,
    RepresentationIdentifier, TopicKind,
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

/// The QoS of the node's topics: ROS 2's default (reliable, volatile, keep last 10); its
/// services' too.
pub fn node_qos() -> QosPolicies {
    reliable_qos(false, 10)
}

/// A reliable QoS, transient local when `latched`, keeping the last `depth`.
fn reliable_qos(latched: bool, depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .durability(if latched {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth })
        .build()
}

/// The ROS 2 types of the node's other topics.
pub const MARKER_ARRAY_ROS2: &str = "visualization_msgs/msg/MarkerArray";
pub const DIAGNOSTIC_ARRAY_ROS2: &str = "diagnostic_msgs/msg/DiagnosticArray";
pub const LOG_ROS2: &str = "rcl_interfaces/msg/Log";
pub const PARAMETER_EVENT_ROS2: &str = "rcl_interfaces/msg/ParameterEvent";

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
    blocks: DataWriter<CdrBody, CdrBodyOut>,
    diagnostics: DataWriter<CdrBody, CdrBodyOut>,
    rosout: DataWriter<CdrBody, CdrBodyOut>,
    parameter_events: DataWriter<CdrBody, CdrBodyOut>,
    graph_entries: DataWriter<CdrBody, CdrBodyOut>,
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
        let blocks_topic = private_topic(namespace, name, "blocks");
        let blocks = writer(participant, &publisher, &blocks_topic, MARKER_ARRAY_ROS2)?;
        let diagnostics = writer(
            participant,
            &publisher,
            "/diagnostics",
            DIAGNOSTIC_ARRAY_ROS2,
        )?;
        // rclcpp's `/rosout` QoS: reliable, transient local, the last 1000.
        let rosout = writer_with(
            participant,
            &publisher,
            "/rosout",
            LOG_ROS2,
            reliable_qos(true, 1000),
        )?;
        // rclcpp's parameter events QoS: reliable, volatile, the last 1000.
        let parameter_events = writer_with(
            participant,
            &publisher,
            "/parameter_events",
            PARAMETER_EVENT_ROS2,
            reliable_qos(false, 1000),
        )?;
        // rmw_dds_common's graph topic: reliable, transient local, the last one.
        let graph_entries = dds_writer(
            participant,
            &publisher,
            "ros_discovery_info",
            "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_",
            reliable_qos(true, 1),
        )
        .map_err(|message| fail("ros_discovery_info", message))?;
        let outputs = NodeOutputs {
            participant: participant.clone(),
            publisher,
            namespace: namespace.map(str::to_owned),
            name: name.to_owned(),
            decisions,
            paths: BTreeMap::new(),
            blocks,
            diagnostics,
            rosout,
            parameter_events,
            graph_entries,
        };
        Ok(outputs)
    }

    /// The ROS 2 name of the decisions topic.
    pub fn decisions_topic(&self) -> String {
        private_topic(self.namespace.as_deref(), &self.name, "decisions")
    }

    /// The node's full name (`/NAMESPACE/NAME`).
    pub fn full_name(&self) -> String {
        match self.namespace.as_deref().map(|ns| ns.trim_matches('/')) {
            None | Some("") => format!("/{}", self.name),
            Some(namespace) => format!("/{namespace}/{}", self.name),
        }
    }

    /// The GUIDs of the node's writers (for its graph entry).
    pub fn writer_guids(&self) -> Vec<[u8; 16]> {
        [
            &self.decisions,
            &self.blocks,
            &self.diagnostics,
            &self.rosout,
            &self.parameter_events,
        ]
        .into_iter()
        .chain(self.paths.values())
        .map(|writer| writer.guid().to_bytes())
        .collect()
    }

    /// Publishes the participant's graph entry on `ros_discovery_info`.
    pub fn publish_graph_entry(&self, payload: &[u8]) -> Result<(), DdsError> {
        Self::write_payload(&self.graph_entries, "ros_discovery_info", payload)
    }

    /// The node's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// How many target paths have a writer.
    pub fn path_writers(&self) -> usize {
        self.paths.len()
    }

    /// The node's logger name on `/rosout`, as rclcpp names it (`robot1.planner`).
    pub fn logger_name(&self) -> String {
        self.full_name().trim_start_matches('/').replace('/', ".")
    }

    /// The publisher the node's writers belong to (its services' replies too).
    pub fn publisher(&self) -> &Publisher {
        &self.publisher
    }

    /// Writes `payload` (with its encapsulation header) on the writer of `topic`.
    fn write_payload(
        writer: &DataWriter<CdrBody, CdrBodyOut>,
        topic: &str,
        payload: &[u8],
    ) -> Result<(), DdsError> {
        writer
            .write(CdrBody(body_of_payload(payload)), None)
            .map_err(|e| DdsError::Publish {
                topic: topic.to_owned(),
                message: e.to_string(),
            })
    }

    /// Publishes a frame's `MarkerArray` on `~/blocks`.
    pub fn publish_blocks(&self, payload: &[u8]) -> Result<(), DdsError> {
        let topic = private_topic(self.namespace.as_deref(), &self.name, "blocks");
        Self::write_payload(&self.blocks, &topic, payload)
    }

    /// Publishes a `DiagnosticArray` on `/diagnostics`.
    pub fn publish_diagnostics(&self, payload: &[u8]) -> Result<(), DdsError> {
        Self::write_payload(&self.diagnostics, "/diagnostics", payload)
    }

    /// Publishes a `Log` on `/rosout`.
    pub fn publish_log(&self, payload: &[u8]) -> Result<(), DdsError> {
        Self::write_payload(&self.rosout, "/rosout", payload)
    }

    /// Publishes a `ParameterEvent` on `/parameter_events`.
    pub fn publish_parameter_event(&self, payload: &[u8]) -> Result<(), DdsError> {
        Self::write_payload(&self.parameter_events, "/parameter_events", payload)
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

/// A writer of ROS 2 topic `topic` of type `ros_type` with the node's QoS.
fn writer(
    participant: &DomainParticipant,
    publisher: &Publisher,
    topic: &str,
    ros_type: &str,
) -> Result<DataWriter<CdrBody, CdrBodyOut>, DdsError> {
    writer_with(participant, publisher, topic, ros_type, node_qos())
}

/// [`writer`] with QoS `qos`.
fn writer_with(
    participant: &DomainParticipant,
    publisher: &Publisher,
    topic: &str,
    ros_type: &str,
    qos: QosPolicies,
) -> Result<DataWriter<CdrBody, CdrBodyOut>, DdsError> {
    let fail = |message: String| DdsError::Publish {
        topic: topic.to_owned(),
        message,
    };
    let dds_type = dds_type_name(ros_type).ok_or_else(|| fail(format!("type {ros_type}")))?;
    dds_writer(
        participant,
        publisher,
        &dds_topic_name(topic),
        &dds_type,
        qos,
    )
    .map_err(fail)
}

/// A writer of DDS topic `dds_topic` of DDS type `dds_type` (also a service's `rr/` topic).
pub fn dds_writer(
    participant: &DomainParticipant,
    publisher: &Publisher,
    dds_topic: &str,
    dds_type: &str,
    qos: QosPolicies,
) -> Result<DataWriter<CdrBody, CdrBodyOut>, String> {
    let dds_topic = participant
        .create_topic(
            dds_topic.to_owned(),
            dds_type.to_owned(),
            &qos,
            TopicKind::NoKey,
        )
        .map_err(|e| e.to_string())?;
    publisher
        .create_datawriter_no_key::<CdrBody, CdrBodyOut>(&dds_topic, Some(qos))
        .map_err(|e| e.to_string())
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
