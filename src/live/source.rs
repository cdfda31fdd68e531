//! A live graph's messages made into frames exactly as a bag's: each message is held in a
//! bounded ring of its topic; a depth image (or PointCloud2) waits until its companions
//! (colour image, detections, `/tf` after its stamp) have arrived or a short settle time has
//! passed, and is then written with what it needs into a small in-memory ROS 2 MCAP, which
//! [`OpenBag`] opens by the very rules of a recorded bag (the camera chosen, the camera_info
//! of its own namespace, the colour image and detections nearest its stamp, TF). When planning
//! is behind, the newest waiting frame wins and the others are counted as dropped.

use super::{LiveMessage, MessageKind};
use crate::formats::FormatError;
use crate::formats::bag::OpenBag;
use crate::formats::bag::camera_info::decode_camera_info;
use crate::formats::bag::frames::{DETECTION_TOLERANCE_NS, MATCH_WINDOW_NS};
use crate::formats::bag::serialization::decode_header;
use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;

/// The largest message kept (a 4K RGBA image is 33 MB); a larger one is dropped and named.
pub const MESSAGE_LIMIT: usize = 64 * 1024 * 1024;

/// The most all held messages may take together.
pub const HELD_BUDGET: usize = 512 * 1024 * 1024;

/// How long a frame waits for its companions at most.
pub const SETTLE_NS: u64 = 300_000_000;

/// A caller that has not asked for a frame for this long was busy planning: the frames that
/// became ready meanwhile are a backlog (the loop asks every few milliseconds when idle).
pub const BEHIND_NS: u64 = 10_000_000;

/// A topic that has never sent a message is waited for only this long after it was found.
pub const SILENT_TOPIC_NS: u64 = 1_000_000_000;

/// Frames waiting for their companions at most; an older one is dropped when a newer arrives.
const WAITING_FRAMES: usize = 4;

/// How many messages each kind of topic keeps.
fn ring_length(kind: MessageKind, topic: &str) -> usize {
    match kind {
        MessageKind::Tf if topic == "/tf_static" => 256,
        MessageKind::Tf => 1024,
        MessageKind::CameraInfo => 8,
        MessageKind::Image | MessageKind::CompressedImage | MessageKind::PointCloud2 => 8,
        MessageKind::Detections => 64,
    }
}

/// One held message: its header stamp (0 for a TFMessage), arrival and bytes.
#[derive(Clone)]
struct Held {
    stamp_ns: u64,
    received_ns: u64,
    data: Arc<[u8]>,
}

/// A topic of the graph as the source knows it.
struct Topic {
    schema: String,
    kind: MessageKind,
    found_ns: u64,
    held: VecDeque<Held>,
}

/// A frame waiting for its companions.
struct Waiting {
    topic: String,
    message: Held,
}

/// A frame ready to plan: a one-frame bag of its messages, its number since the source
/// started and when its depth message arrived.
pub struct ReadyFrame {
    pub number: usize,
    pub bag: OpenBag,
    pub stamp_ns: u64,
    pub received_ns: u64,
}

/// What the source has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub messages: u64,
    /// Frames never planned: a newer frame was ready first.
    pub dropped: u64,
    /// Messages refused (malformed header, oversized, unknown type).
    pub refused: u64,
}

/// The frame source of a live graph.
#[derive(Default)]
pub struct LiveFrames {
    topics: BTreeMap<String, Topic>,
    held_bytes: usize,
    waiting: VecDeque<Waiting>,
    frames_seen: usize,
    /// The topic the frames come from, once a frame has shown which one the rules choose.
    frame_topic: Option<String>,
    /// When [`LiveFrames::next_ready`] was last called.
    last_asked_ns: Option<u64>,
    pub counts: Counts,
    /// What the operator should hear about (a refused message, a frame that failed).
    notes: Vec<String>,
    /// Each camera_info topic's calibration as last received, in words.
    calibrations: BTreeMap<String, String>,
}

/// Whether a topic's messages are frame candidates (depth images, PointCloud2).
fn is_frame_candidate(kind: MessageKind, topic: &str) -> bool {
    match kind {
        MessageKind::PointCloud2 => true,
        MessageKind::Image | MessageKind::CompressedImage => {
            topic.to_ascii_lowercase().contains("depth")
        }
        _ => false,
    }
}

impl LiveFrames {
    pub fn new() -> LiveFrames {
        LiveFrames::default()
    }

    /// A topic found on the graph (before or without any message).
    pub fn found_topic(&mut self, topic: &str, schema: &str, now_ns: u64) {
        let Some(kind) = MessageKind::of(schema) else {
            return;
        };
        self.topics
            .entry(topic.to_owned())
            .or_insert_with(|| Topic {
                schema: schema.to_owned(),
                kind,
                found_ns: now_ns,
                held: VecDeque::new(),
            });
    }

    /// The notes gathered since the last call.
    pub fn take_notes(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notes)
    }

    /// How many bytes the held messages take.
    pub fn held_bytes(&self) -> usize {
        self.held_bytes
    }

    /// Takes one message in: held in its topic's ring, or waiting as a frame.
    pub fn push(&mut self, message: LiveMessage) {
        self.counts.messages += 1;
        let Some(kind) = MessageKind::of(&message.schema) else {
            self.refuse(
                &message.topic,
                format!("type {} is not read", message.schema),
            );
            return;
        };
        if message.data.len() > MESSAGE_LIMIT {
            self.refuse(
                &message.topic,
                format!(
                    "a message of {} bytes is over the {} MiB limit: dropped",
                    message.data.len(),
                    MESSAGE_LIMIT / (1024 * 1024)
                ),
            );
            return;
        }
        let stamp_ns = if kind == MessageKind::Tf {
            0
        } else {
            match decode_header(&message.data, true) {
                Ok((stamp_ns, _)) => stamp_ns,
                Err(error) => {
                    self.refuse(&message.topic, format!("malformed message: {error}"));
                    return;
                }
            }
        };
        if kind == MessageKind::CameraInfo
            && !self.calibration_checked(&message.topic, &message.data)
        {
            return;
        }
        self.found_topic(&message.topic, &message.schema, message.received_ns);
        let held = Held {
            stamp_ns,
            received_ns: message.received_ns,
            data: message.data,
        };
        let is_frame = is_frame_candidate(kind, &message.topic)
            && self
                .frame_topic
                .as_ref()
                .is_none_or(|chosen| *chosen == message.topic);
        if is_frame {
            if self.waiting.len() >= WAITING_FRAMES {
                self.waiting.pop_front();
                self.counts.dropped += 1;
            }
            self.waiting.push_back(Waiting {
                topic: message.topic.clone(),
                message: held.clone(),
            });
        }
        self.hold(&message.topic, kind, held);
    }

    /// Whether a camera_info can be used; one that changes the topic's calibration is named
    /// (frames from then on are made with the camera_info nearest their stamp).
    fn calibration_checked(&mut self, topic: &str, data: &[u8]) -> bool {
        let info = match decode_camera_info(data, true) {
            Ok(info) => info,
            Err(error) => {
                self.refuse(topic, format!("malformed camera_info: {error}"));
                return false;
            }
        };
        let now = format!(
            "{}x{} fx {} fy {} cx {} cy {} {} {:?} in {}",
            info.width,
            info.height,
            info.k[0],
            info.k[4],
            info.k[2],
            info.k[5],
            info.distortion_model,
            info.distortion,
            info.frame_id
        );
        if let Some(before) = self.calibrations.get(topic)
            && *before != now
        {
            self.notes.push(format!(
                "{topic}: the camera_info changed mid-stream ({before} -> {now}); each frame is \
                 made with the camera_info nearest its stamp"
            ));
        }
        self.calibrations.insert(topic.to_owned(), now);
        true
    }

    fn refuse(&mut self, topic: &str, why: String) {
        self.counts.refused += 1;
        self.notes.push(format!("{topic}: {why}"));
    }

    fn hold(&mut self, topic: &str, kind: MessageKind, held: Held) {
        let Some(entry) = self.topics.get_mut(topic) else {
            return;
        };
        self.held_bytes += held.data.len();
        entry.held.push_back(held);
        while entry.held.len() > ring_length(kind, topic) {
            if let Some(old) = entry.held.pop_front() {
                self.held_bytes -= old.data.len();
            }
        }
        // Over the budget: the oldest image messages go first (never a transform).
        while self.held_bytes > HELD_BUDGET {
            let oldest = self
                .topics
                .values_mut()
                .filter(|t| t.kind != MessageKind::Tf && !t.held.is_empty())
                .min_by_key(|t| t.held.front().map_or(u64::MAX, |h| h.received_ns));
            match oldest.and_then(|t| t.held.pop_front()) {
                Some(old) => self.held_bytes -= old.data.len(),
                None => break,
            }
        }
    }

    /// Whether a topic is still to deliver what the waiting frame needs: a colour image or
    /// detections near its stamp, a `/tf` sample after it, or anything at all from a topic
    /// found but silent so far (a `camera_info`, `/tf_static`: a transient-local reader's
    /// history comes some time after it matched, while best-effort images flow at once).
    fn still_awaited(&self, waiting: &Waiting, now_ns: u64) -> bool {
        let stamp_ns = waiting.message.stamp_ns;
        self.topics.iter().any(|(name, topic)| {
            if *name == waiting.topic || is_frame_candidate(topic.kind, name) {
                return false;
            }
            if topic.held.is_empty() {
                return is_silent_in_grace(topic, now_ns);
            }
            let window = match topic.kind {
                MessageKind::Image | MessageKind::CompressedImage => MATCH_WINDOW_NS,
                MessageKind::Detections => DETECTION_TOLERANCE_NS,
                MessageKind::Tf if name == "/tf" => 0,
                // Taken whole, whenever it came.
                MessageKind::Tf | MessageKind::CameraInfo | MessageKind::PointCloud2 => {
                    return false;
                }
            };
            if topic.kind == MessageKind::Tf {
                // A /tf sample after the stamp, so the transform is interpolated, not refused.
                return !tf_reaches(&topic.held, stamp_ns);
            }
            !topic
                .held
                .iter()
                .any(|h| h.stamp_ns.saturating_add(window) >= stamp_ns)
        })
    }

    /// Whether a companion topic was found only just now and has sent nothing yet: a frame
    /// waits for it past the settle time (only while the graph is being joined).
    fn awaits_a_silent_topic(&self, waiting: &Waiting, now_ns: u64) -> bool {
        self.topics.iter().any(|(name, topic)| {
            *name != waiting.topic
                && !is_frame_candidate(topic.kind, name)
                && topic.held.is_empty()
                && is_silent_in_grace(topic, now_ns)
        })
    }

    /// The next frame to plan at `now_ns`, or none. When the caller was away (planning)
    /// longer than [`BEHIND_NS`] since it last asked, the frames that became ready meanwhile
    /// are a backlog: the newest wins and the older ones are dropped. Frames that became
    /// ready together while it kept asking (one late companion completing several) are each
    /// handed out, oldest first. Waiting frames older than the one handed out are dropped.
    pub fn next_ready(&mut self, now_ns: u64) -> Option<ReadyFrame> {
        let behind = self
            .last_asked_ns
            .is_none_or(|asked_ns| now_ns.saturating_sub(asked_ns) > BEHIND_NS);
        self.last_asked_ns = Some(now_ns);
        let is_ready = |waiting: &Waiting| {
            let settled = now_ns.saturating_sub(waiting.message.received_ns) >= SETTLE_NS
                && !self.awaits_a_silent_topic(waiting, now_ns);
            settled || !self.still_awaited(waiting, now_ns)
        };
        let ready_at = if behind {
            self.waiting.iter().rposition(is_ready)
        } else {
            self.waiting.iter().position(is_ready)
        }?;
        let older = ready_at;
        for _ in 0..older {
            self.waiting.pop_front();
        }
        self.counts.dropped += older as u64;
        let waiting = self.waiting.pop_front()?;
        let number = self.frames_seen + older;
        self.frames_seen += older + 1;
        match self.one_frame_bag(&waiting) {
            Ok(Some(bag)) => Some(ReadyFrame {
                number,
                bag,
                stamp_ns: waiting.message.stamp_ns,
                received_ns: waiting.message.received_ns,
            }),
            Ok(None) => {
                // Another topic's depth images are the frames: not a frame after all.
                self.frames_seen -= 1;
                None
            }
            Err(error) => {
                self.notes.push(format!(
                    "{}: frame {number} (stamp {} ns): {error}",
                    waiting.topic, waiting.message.stamp_ns
                ));
                None
            }
        }
    }

    /// The bag of one frame: every known topic as a channel, the frame's message on its
    /// own, and what goes with it from the other topics' rings.
    fn one_frame_bag(&mut self, waiting: &Waiting) -> Result<Option<OpenBag>, FormatError> {
        let stamp_ns = waiting.message.stamp_ns;
        let mut messages: Vec<(&str, &Held)> = Vec::new();
        for (name, topic) in &self.topics {
            if *name == waiting.topic {
                messages.push((name, &waiting.message));
                continue;
            }
            if is_frame_candidate(topic.kind, name) {
                continue;
            }
            if topic.kind == MessageKind::CameraInfo {
                // The calibration in effect: the camera_info nearest the frame (the newest of
                // equals), not whichever the ring still holds first.
                let nearest = topic
                    .held
                    .iter()
                    .rev()
                    .min_by_key(|held| held.stamp_ns.abs_diff(stamp_ns));
                messages.extend(nearest.map(|h| (name.as_str(), h)));
                continue;
            }
            if matches!(
                topic.kind,
                MessageKind::Image | MessageKind::CompressedImage
            ) {
                messages.extend(images_for(&topic.held, stamp_ns).map(|h| (name.as_str(), h)));
                continue;
            }
            messages.extend(topic.held.iter().map(|h| (name.as_str(), h)));
        }
        let bytes = write_mcap(&self.topics, &messages)?;
        let bag = OpenBag::from_bytes(bytes, None)?;
        self.frame_topic = Some(bag.cloud_topic.clone());
        if bag.cloud_topic != waiting.topic || bag.frames().len() != 1 {
            return Ok(None);
        }
        Ok(Some(bag))
    }
}

/// The images of a colour topic's ring a frame stamped `stamp_ns` takes: those within the
/// match window, in the order they came, of which a bag's rule picks the nearest (the first
/// of equals), as it would from the whole recording; else the nearest one, so that the topic
/// is not empty, as it is not in a recording, and the frame has no colour for the reason a
/// recording gives. Every image of a ring (8 of 1.2 MB at 30 Hz, all within 200 ms) was
/// copied into the frame's bag before: a quarter of the live process's time.
fn images_for(held: &VecDeque<Held>, stamp_ns: u64) -> impl Iterator<Item = &Held> {
    let within = move |h: &&Held| h.stamp_ns.abs_diff(stamp_ns) <= MATCH_WINDOW_NS;
    let nearest = match held.iter().any(|h| within(&h)) {
        true => None,
        false => held.iter().min_by_key(|h| h.stamp_ns.abs_diff(stamp_ns)),
    };
    held.iter().filter(within).chain(nearest)
}

/// Whether `topic` was found less than [`SILENT_TOPIC_NS`] ago (it holds nothing yet).
fn is_silent_in_grace(topic: &Topic, now_ns: u64) -> bool {
    now_ns.saturating_sub(topic.found_ns) < SILENT_TOPIC_NS
}

/// Whether the `/tf` samples reach past `stamp_ns` (a TFMessage's first transform stamp).
fn tf_reaches(held: &VecDeque<Held>, stamp_ns: u64) -> bool {
    held.iter().any(|h| {
        crate::formats::bag::tf_message::decode_tf_message(&h.data, true)
            .ok()
            .is_some_and(|transforms| transforms.iter().any(|t| t.stamp_ns >= stamp_ns))
    })
}

fn mcap_error(error: mcap::McapError) -> FormatError {
    FormatError::new(format!("cannot assemble the frame: {error}"))
}

/// A ROS 2 MCAP (uncompressed) of `messages`, every topic of `topics` a channel.
fn write_mcap(
    topics: &BTreeMap<String, Topic>,
    messages: &[(&str, &Held)],
) -> Result<Vec<u8>, FormatError> {
    let options = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .use_chunks(false);
    // Room for every message and its record up front: grown by doubling, the buffer was
    // copied and faulted in again several times a frame.
    let capacity = (messages.iter())
        .map(|(topic, held)| held.data.len() + topic.len() + 64)
        .chain(
            topics
                .iter()
                .map(|(name, topic)| 2 * (name.len() + topic.schema.len()) + 128),
        )
        .sum::<usize>()
        + 4096;
    let mut writer = options
        .create(std::io::Cursor::new(Vec::with_capacity(capacity)))
        .map_err(mcap_error)?;
    let mut channels: BTreeMap<&str, u16> = BTreeMap::new();
    let metadata = BTreeMap::new();
    for (name, topic) in topics {
        let schema = writer
            .add_schema(&topic.schema, "ros2msg", b"")
            .map_err(mcap_error)?;
        let channel = writer
            .add_channel(schema, name, "cdr", &metadata)
            .map_err(mcap_error)?;
        channels.insert(name, channel);
    }
    for (sequence, (topic, held)) in messages.iter().enumerate() {
        let Some(&channel_id) = channels.get(topic) else {
            continue;
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: sequence as u32,
            log_time: held.received_ns,
            publish_time: held.received_ns,
        };
        writer
            .write_to_known_channel(&header, &held.data)
            .map_err(mcap_error)?;
    }
    writer.finish().map_err(mcap_error)?;
    Ok(writer.into_inner().into_inner())
}
