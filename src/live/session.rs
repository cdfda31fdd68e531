//! The one way into a live graph, shared by `pushdrag live` and the app: a [`LiveSession`]
//! joins the graph read-only, and each [`LiveSession::turn`] asks discovery for new topics
//! (every 100 ms), takes the messages waiting, holds each in the frame source and the
//! [`MessageRing`] (their bytes shared), counts them, and hands back the newest frame ready to
//! plan. The caller plans it and says when with [`LiveSession::mark_planned`] (one latency
//! sample: the frame's depth message arriving to its plan shown).

use super::LiveMessage;
use super::dds::{DdsError, Graph};
use super::ring::{DEFAULT_BUDGET_BYTES, DEFAULT_KEEP, MessageRing};
use super::source::{LiveFrames, ReadyFrame};
use super::status::{LatencySamples, LiveStatus, TopicCounter, TopicStatus, missing};
use crate::formats::bag::OpenBag;
use std::collections::BTreeMap;
use std::time::Duration;

/// How often discovery is asked for new topics.
pub const DISCOVERY_EVERY_NS: u64 = 100_000_000;

/// The most messages taken from one topic per turn.
const TAKE_PER_TOPIC: usize = 16;

/// Where the robot is and how much of it to keep.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveSettings {
    /// The ROS 2 domain id (see [`super::dds::domain_id`]).
    pub domain: u16,
    /// Only the topics under this namespace (and `/tf`, `/tf_static`) are read.
    pub namespace: Option<String>,
    /// The TF frame the RoI frame is fixed to (default `base_link`); for the caller's
    /// [`crate::input::OpenOptions`].
    pub roi_frame: Option<String>,
    /// How long the ring keeps messages (default 60 s).
    pub buffer: Duration,
    /// The most bytes the ring holds (default 1 GiB).
    pub buffer_budget_bytes: usize,
}

impl Default for LiveSettings {
    fn default() -> LiveSettings {
        LiveSettings {
            domain: 0,
            namespace: None,
            roi_frame: None,
            buffer: DEFAULT_KEEP,
            buffer_budget_bytes: DEFAULT_BUDGET_BYTES,
        }
    }
}

/// What one turn brought.
pub struct Turn {
    /// The newest frame ready to plan, if one is.
    pub ready: Option<ReadyFrame>,
    /// What the operator should hear of: a refused message, a frame that failed, discovery.
    pub notes: Vec<String>,
    /// Nothing arrived (the caller may sleep a little).
    pub idle: bool,
}

/// A live graph, joined.
pub struct LiveSession {
    graph: Graph,
    frames: LiveFrames,
    ring: MessageRing,
    topics: BTreeMap<String, TopicCounter>,
    last_discovery_ns: Option<u64>,
    arrived: Vec<LiveMessage>,
    latency: LatencySamples,
    planned: u64,
    /// The frame topic and its companions, in words, from the last frame made.
    camera: Option<String>,
    frame_topic: Option<String>,
}

impl LiveSession {
    /// Joins the graph of `settings.domain` (read-only: no writer is ever made).
    pub fn join(settings: &LiveSettings) -> Result<LiveSession, DdsError> {
        let graph = Graph::join(settings.domain, settings.namespace.as_deref())?;
        Ok(LiveSession {
            graph,
            frames: LiveFrames::new(),
            ring: MessageRing::new(settings.buffer, settings.buffer_budget_bytes),
            topics: BTreeMap::new(),
            last_discovery_ns: None,
            arrived: Vec::new(),
            latency: LatencySamples::default(),
            planned: 0,
            camera: None,
            frame_topic: None,
        })
    }

    /// One turn at `now_ns` (nanoseconds since the Unix epoch): discovery when due, the
    /// waiting messages taken in, the newest frame ready.
    pub fn turn(&mut self, now_ns: u64) -> Turn {
        let mut notes = Vec::new();
        if self
            .last_discovery_ns
            .is_none_or(|at| now_ns.saturating_sub(at) >= DISCOVERY_EVERY_NS)
        {
            self.last_discovery_ns = Some(now_ns);
            match self.graph.discover() {
                Ok(found) => {
                    for topic in found {
                        self.frames.found_topic(&topic.topic, &topic.schema, now_ns);
                    }
                }
                Err(error) => notes.push(error.to_string()),
            }
            for topic in self.graph.graph_topics() {
                self.topics
                    .entry(topic.topic.clone())
                    .or_insert_with(|| TopicCounter::new(&topic.schema, now_ns));
            }
        }
        self.graph
            .take(TAKE_PER_TOPIC, now_ns, &mut self.arrived, &mut notes);
        let idle = self.arrived.is_empty();
        for message in std::mem::take(&mut self.arrived) {
            self.take_in(message);
        }
        let ready = self.frames.next_ready(now_ns);
        if let Some(ready) = &ready {
            self.camera = Some(camera_in_words(&ready.bag));
            self.frame_topic = Some(ready.bag.cloud_topic.clone());
        }
        notes.extend(self.frames.take_notes());
        Turn { ready, notes, idle }
    }

    /// Holds one message (the ring and the frame source share its bytes) and counts it.
    pub fn take_in(&mut self, message: LiveMessage) {
        self.topics
            .entry(message.topic.clone())
            .or_insert_with(|| TopicCounter::new(&message.schema, message.received_ns))
            .count(message.data.len(), message.received_ns);
        self.ring.push(&message);
        self.frames.push(message);
    }

    /// A frame whose depth message arrived at `received_ns` was planned (or shown) at
    /// `now_ns`.
    pub fn mark_planned(&mut self, received_ns: u64, now_ns: u64) {
        self.planned += 1;
        self.latency.add(now_ns.saturating_sub(received_ns));
    }

    /// The status at `now_ns`.
    pub fn status(&self, now_ns: u64) -> LiveStatus {
        let counts = self.frames.counts;
        let topics = self
            .topics
            .iter()
            .map(|(name, counter)| TopicStatus {
                topic: name.clone(),
                schema: counter.schema.clone(),
                messages: counter.messages,
                rate_hz: counter.rate_hz(now_ns),
                bytes: counter.bytes,
            })
            .collect();
        LiveStatus {
            topics,
            camera: self.camera.clone(),
            missing: missing(&self.topics, self.frame_topic.as_deref(), now_ns),
            latency: self.latency.summary(),
            planned: self.planned,
            dropped: counts.dropped,
            refused: counts.refused,
            received: counts.messages,
            buffer_dropped: self.ring.over_budget(),
            held_bytes: self.ring.held_bytes(),
            budget_bytes: self.ring.budget_bytes(),
            held_span_s: self
                .ring
                .span()
                .map_or(0.0, |(first, last)| (last - first) as f64 / 1e9),
        }
    }

    /// The messages held of the last seconds.
    pub fn ring(&self) -> &MessageRing {
        &self.ring
    }

    /// The graph's participant (for `pushdrag node`'s own writers).
    pub fn participant(&self) -> &rustdds::DomainParticipant {
        self.graph.participant()
    }

    /// The participant's GUID (its graph entry's GID).
    pub fn participant_guid(&self) -> [u8; 16] {
        use rustdds::RTPSEntity;
        self.graph.participant().guid().to_bytes()
    }

    /// The GUIDs of the session's readers (`pushdrag node`'s graph entry).
    pub fn reader_guids(&self) -> Vec<[u8; 16]> {
        self.graph.reader_guids()
    }
}

/// A frame's topic and its companions, in words.
fn camera_in_words(bag: &OpenBag) -> String {
    let colour = bag
        .colour_topic
        .as_deref()
        .map_or("no colour".to_owned(), |topic| format!("colour {topic}"));
    let detections = bag
        .detection_topic
        .as_deref()
        .map_or("no detections".to_owned(), |topic| {
            format!("detections {topic}")
        });
    let tf = if bag.tf.is_empty() { "no TF" } else { "TF" };
    format!("{}, {colour}, {detections}, {tf}", bag.cloud_topic)
}
