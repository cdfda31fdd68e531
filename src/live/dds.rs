//! The DDS side of live (feature `live`): a read-only participant on the robot's ROS 2
//! domain (RustDDS: RTPS over UDP, SPDP/SEDP discovery), a reader for each ROS 2 topic a
//! frame is made of (found by discovery, `rt/` + topic, `pkg::msg::dds_::Type_`) with the QoS
//! the robot publishes with (sensor data best effort and keep last; `/tf` reliable;
//! `/tf_static` reliable and transient local, so a late joiner still gets it). Payloads are
//! kept as the bytes a bag would hold (CDR with its encapsulation header): nothing is decoded
//! here. No writer is ever made on a robot's topic. `ROS_LOCALHOST_ONLY=1` keeps RTPS on the
//! loopback (vendor/rustdds's patch).

use super::{
    LiveMessage, MessageKind, TopicQos, dds_topic_name, dds_type_name, in_namespace,
    ros_topic_name, ros_type_name,
};
use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter, SimpleDataReader};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, QosPolicies, QosPolicyBuilder,
    RepresentationIdentifier, Subscriber, TopicKind,
};
use std::collections::BTreeSet;
use std::sync::Arc;

/// The highest domain id whose ports fit in UDP's (7400 + 250 x id + 11).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Why the graph could not be joined.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    #[error("ROS_DOMAIN_ID={0:?} is not a domain id (0 to {MAX_DOMAIN_ID})")]
    DomainVariable(String),
    #[error("--domain {0}: a domain id is 0 to {MAX_DOMAIN_ID}")]
    Domain(u16),
    #[error("cannot join DDS domain {domain}: {message}")]
    Join { domain: u16, message: String },
    #[error("cannot subscribe to {topic}: {message}")]
    Subscribe { topic: String, message: String },
    #[error("cannot publish on {topic}: {message}")]
    Publish { topic: String, message: String },
}

/// The domain to join: `--domain` when given, else `ROS_DOMAIN_ID`, else 0.
pub fn domain_id(given: Option<u16>) -> Result<u16, DdsError> {
    if let Some(domain) = given {
        return (domain <= MAX_DOMAIN_ID)
            .then_some(domain)
            .ok_or(DdsError::Domain(domain));
    }
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(text) if text.trim().is_empty() => Ok(0),
        Ok(text) => text
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|domain| *domain <= MAX_DOMAIN_ID)
            .ok_or(DdsError::DomainVariable(text)),
    }
}

/// A payload as it came: the encapsulation header, then the serialized message.
pub struct RawPayload(pub Arc<[u8]>);

/// Keeps a payload's bytes (little or big endian CDR), decoding nothing.
pub struct RawCdr;

#[derive(Clone)]
pub struct RawDecoder;

impl Decode<RawPayload> for RawDecoder {
    type Error = std::convert::Infallible;

    fn decode_bytes(
        self,
        input_bytes: &[u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawPayload, Self::Error> {
        let header = encoding.to_bytes();
        // Two copies of whole slices: collected from a chain of byte iterators, the 2 MB of a
        // frame were copied a byte at a time (2 % of the live process's time).
        let mut joined = Vec::with_capacity(header.len() + 2 + input_bytes.len());
        joined.extend_from_slice(&header);
        joined.extend_from_slice(&[0, 0]);
        joined.extend_from_slice(input_bytes);
        Ok(RawPayload(Arc::from(joined)))
    }
}

impl DeserializerAdapter<RawPayload> for RawCdr {
    type Error = std::convert::Infallible;
    type Decoded = RawPayload;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }

    fn transform_decoded(decoded: RawPayload) -> RawPayload {
        decoded
    }
}

impl DefaultDecoder<RawPayload> for RawCdr {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

/// The QoS a reader asks for: `qos`, what the robot's publishers offer.
pub fn reader_qos(qos: TopicQos) -> QosPolicies {
    let reliability = if qos.reliable {
        Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        }
    } else {
        Reliability::BestEffort
    };
    let durability = if qos.transient_local {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    };
    QosPolicyBuilder::new()
        .reliability(reliability)
        .durability(durability)
        .history(History::KeepLast {
            depth: i32::try_from(qos.depth).unwrap_or(i32::MAX),
        })
        .build()
}

/// A reader of one ROS 2 topic.
struct TopicReader {
    topic: String,
    schema: String,
    qos: TopicQos,
    reader: SimpleDataReader<RawPayload, RawCdr>,
}

/// The ROS 2 type of `/tf` and `/tf_static`.
const TF_SCHEMA: &str = "tf2_msgs/msg/TFMessage";

/// A topic the graph has, as discovery found it.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct FoundTopic {
    pub topic: String,
    pub schema: String,
}

/// The robot's graph, joined read-only.
pub struct Graph {
    participant: DomainParticipant,
    subscriber: Subscriber,
    namespace: Option<String>,
    readers: Vec<TopicReader>,
    found: BTreeSet<String>,
    /// Every ROS 2 topic in the namespace discovery has found, read or not
    /// (`ros2 topic list -t`).
    graph_topics: BTreeSet<FoundTopic>,
}

impl Graph {
    /// Joins domain `domain`; only topics in `namespace` (and `/tf`, `/tf_static`) are read.
    pub fn join(domain: u16, namespace: Option<&str>) -> Result<Graph, DdsError> {
        let participant = DomainParticipantBuilder::new(domain)
            .build()
            .map_err(|error| DdsError::Join {
                domain,
                message: error.to_string(),
            })?;
        let subscriber = participant
            .create_subscriber(&QosPolicyBuilder::new().build())
            .map_err(|error| DdsError::Join {
                domain,
                message: error.to_string(),
            })?;
        let mut graph = Graph {
            participant,
            subscriber,
            namespace: namespace.map(str::to_owned),
            readers: Vec::new(),
            found: BTreeSet::new(),
            graph_topics: BTreeSet::new(),
        };
        // The transforms' readers before any writer is found: RustDDS matches a reader made
        // later with writers it already knows only through a notification that can reach
        // its event loop before the reader does, and then never; a reliable reader that is
        // not matched never answers the writer's heartbeats, so a late joiner never got
        // `/tf_static`'s transient-local history (seen on the wire: Cyclone's heartbeats for
        // it unanswered for 9 s). A reader made first is matched as each writer is found.
        for topic in ["/tf_static", "/tf"] {
            graph.read(topic, TF_SCHEMA, &dds_topic_name(topic))?;
        }
        Ok(graph)
    }

    /// A reader of `topic` (ROS 2 name and type; DDS name `dds_topic`) with the QoS its
    /// publishers use.
    fn read(&mut self, topic: &str, schema: &str, dds_topic: &str) -> Result<(), DdsError> {
        let (Some(kind), Some(dds_type)) = (MessageKind::of(schema), dds_type_name(schema)) else {
            return Ok(());
        };
        if !self.found.insert(dds_topic.to_owned()) {
            return Ok(());
        }
        let fail = |error: String| DdsError::Subscribe {
            topic: topic.to_owned(),
            message: error,
        };
        let topic_qos = TopicQos::of(topic, kind);
        let qos = reader_qos(topic_qos);
        let dds_topic_handle = self
            .participant
            .create_topic(dds_topic.to_owned(), dds_type, &qos, TopicKind::NoKey)
            .map_err(|e| fail(e.to_string()))?;
        let reader = self
            .subscriber
            .create_simple_datareader_no_key::<RawPayload, RawCdr>(&dds_topic_handle, Some(qos))
            .map_err(|e| fail(e.to_string()))?;
        self.readers.push(TopicReader {
            topic: topic.to_owned(),
            schema: schema.to_owned(),
            qos: topic_qos,
            reader,
        });
        Ok(())
    }

    /// The participant the graph was joined with (`pushdrag node` writes its own topics on it:
    /// one participant per process, as RustDDS recommends).
    pub fn participant(&self) -> &DomainParticipant {
        &self.participant
    }

    /// The GUIDs of the readers made so far (for `pushdrag node`'s graph entry).
    pub fn reader_guids(&self) -> Vec<[u8; 16]> {
        self.readers
            .iter()
            .map(|reader| reader.reader.guid().to_bytes())
            .collect()
    }

    /// Every ROS 2 topic of the graph discovery has found so far, with its type, whether
    /// frames use it or not.
    pub fn graph_topics(&self) -> &BTreeSet<FoundTopic> {
        &self.graph_topics
    }

    /// The topics discovery has found since the last call that frames are made of, each now
    /// with a reader.
    pub fn discover(&mut self) -> Result<Vec<FoundTopic>, DdsError> {
        let mut new = Vec::new();
        let discovered: Vec<(String, String)> = self
            .participant
            .discovered_topics()
            .into_iter()
            .map(|d| (d.topic_name().clone(), d.type_name().clone()))
            .collect();
        for (dds_topic, dds_type) in discovered {
            let (Some(topic), Some(schema)) =
                (ros_topic_name(&dds_topic), ros_type_name(&dds_type))
            else {
                continue;
            };
            if !in_namespace(&topic, self.namespace.as_deref()) {
                continue;
            }
            // `ros2 topic list -t` (in the namespace): every ROS 2 topic, read or not.
            let found = FoundTopic {
                topic: topic.clone(),
                schema: schema.clone(),
            };
            let first_time = self.graph_topics.insert(found.clone());
            if MessageKind::of(&schema).is_none() {
                continue;
            }
            self.read(&topic, &schema, &dds_topic)?;
            if first_time {
                new.push(found);
            }
        }
        Ok(new)
    }

    /// Every message waiting in the readers (at most `most` per topic), in `out`; a sample
    /// that cannot be taken is named in `notes`.
    pub fn take(
        &mut self,
        most: usize,
        received_ns: u64,
        out: &mut Vec<LiveMessage>,
        notes: &mut Vec<String>,
    ) {
        for reader in &self.readers {
            for _ in 0..most {
                match reader.reader.try_take_one() {
                    Ok(Some(change)) => out.push(LiveMessage {
                        topic: reader.topic.clone(),
                        schema: reader.schema.clone(),
                        data: change.into_value().0,
                        received_ns,
                        qos: reader.qos,
                    }),
                    Ok(None) => break,
                    Err(error) => {
                        notes.push(format!("{}: a sample refused: {error}", reader.topic))
                    }
                }
            }
        }
    }
}
