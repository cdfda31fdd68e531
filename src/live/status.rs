//! What the operator sees of a live graph: each topic with its type, count, bytes and rate
//! (as `ros2 topic hz` measures it: over a sliding window of arrival times), the camera the
//! frames come from, what is missing in words, arrival-to-planned latency (p50, p99) and the
//! buffer's bytes against its budget.

use super::MessageKind;
use serde::Serialize;
use std::collections::{BTreeMap, VecDeque};

/// The arrival times a topic's rate is measured over: at most this many...
const RATE_WINDOW_MESSAGES: usize = 1000;
/// ...and only those of the last this many nanoseconds (a silent topic has no rate).
const RATE_WINDOW_NS: u64 = 5_000_000_000;
/// The latency samples kept for the percentiles (the newest).
const LATENCY_SAMPLES: usize = 1000;
/// A topic silent this long after it was found is said to be silent.
const SILENT_NS: u64 = 2_000_000_000;

/// One topic of the graph.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopicStatus {
    pub topic: String,
    pub schema: String,
    pub messages: u64,
    /// Messages per second over the last seconds; none before two arrivals or when silent.
    pub rate_hz: Option<f64>,
    pub bytes: u64,
}

/// Arrival to planned (or shown), in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LatencySummary {
    pub p50_ms: Option<f64>,
    pub p99_ms: Option<f64>,
    /// Samples taken since the start (the percentiles are of the newest 1000).
    pub samples: u64,
}

/// The whole status of a live session.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiveStatus {
    pub topics: Vec<TopicStatus>,
    /// The frame topic chosen and its companions, in words.
    pub camera: Option<String>,
    /// What the frames lack, in words.
    pub missing: Vec<String>,
    pub latency: LatencySummary,
    pub planned: u64,
    /// Frames never planned (a newer one was ready first).
    pub dropped: u64,
    /// Messages refused (malformed, oversized, unknown type).
    pub refused: u64,
    /// Messages received.
    pub received: u64,
    /// Messages the buffer let go of before their time, as its budget was reached.
    pub buffer_dropped: u64,
    pub held_bytes: usize,
    pub budget_bytes: usize,
    /// From the first to the last arrival held, in seconds.
    pub held_span_s: f64,
}

/// The counts of one topic.
#[derive(Clone, Debug, Default)]
pub(super) struct TopicCounter {
    pub schema: String,
    pub found_ns: u64,
    pub messages: u64,
    pub bytes: u64,
    arrivals: VecDeque<u64>,
}

impl TopicCounter {
    pub fn new(schema: &str, found_ns: u64) -> TopicCounter {
        TopicCounter {
            schema: schema.to_owned(),
            found_ns,
            ..TopicCounter::default()
        }
    }

    pub fn count(&mut self, bytes: usize, received_ns: u64) {
        self.messages += 1;
        self.bytes += bytes as u64;
        self.arrivals.push_back(received_ns);
        if self.arrivals.len() > RATE_WINDOW_MESSAGES {
            self.arrivals.pop_front();
        }
    }

    /// The rate over the arrivals of the last [`RATE_WINDOW_NS`] before `now_ns`.
    pub fn rate_hz(&self, now_ns: u64) -> Option<f64> {
        let since = now_ns.saturating_sub(RATE_WINDOW_NS);
        let start = self.arrivals.partition_point(|t| *t < since);
        let first = *self.arrivals.get(start)?;
        let last = *self.arrivals.back()?;
        let intervals = self.arrivals.len() - start - 1;
        (intervals > 0 && last > first).then(|| intervals as f64 * 1e9 / (last - first) as f64)
    }

    fn last_ns(&self) -> Option<u64> {
        self.arrivals.back().copied()
    }
}

/// The newest latency samples.
#[derive(Clone, Debug, Default)]
pub(super) struct LatencySamples {
    newest_ms: VecDeque<f64>,
    taken: u64,
}

impl LatencySamples {
    pub fn add(&mut self, nanoseconds: u64) {
        self.taken += 1;
        self.newest_ms.push_back(nanoseconds as f64 / 1e6);
        if self.newest_ms.len() > LATENCY_SAMPLES {
            self.newest_ms.pop_front();
        }
    }

    pub fn summary(&self) -> LatencySummary {
        let mut sorted: Vec<f64> = self.newest_ms.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        LatencySummary {
            p50_ms: percentile(&sorted, 0.50),
            p99_ms: percentile(&sorted, 0.99),
            samples: self.taken,
        }
    }
}

/// The nearest-rank percentile of sorted values.
fn percentile(sorted: &[f64], fraction: f64) -> Option<f64> {
    let rank = (fraction * sorted.len() as f64).ceil() as usize;
    sorted.get(rank.max(1) - 1).copied()
}

/// The topics of one of the kinds `wanted`.
fn of_kind<'t>(
    topics: &'t BTreeMap<String, TopicCounter>,
    wanted: &'static [MessageKind],
) -> impl Iterator<Item = &'t str> + 't {
    topics
        .iter()
        .filter(move |(_, t)| MessageKind::of(&t.schema).is_some_and(|k| wanted.contains(&k)))
        .map(|(name, _)| name.as_str())
}

fn is_depth(topic: &str) -> bool {
    topic.to_ascii_lowercase().contains("depth")
}

/// What a live graph lacks for its frames, by the rules a bag's frames are made by: a depth
/// image (or PointCloud2) topic; a depth image's own camera_info (in its namespace); a colour
/// image; TF; detections. A topic found but silent is named too.
pub(super) fn missing(
    topics: &BTreeMap<String, TopicCounter>,
    frame_topic: Option<&str>,
    now_ns: u64,
) -> Vec<String> {
    let kind_of = |name: &str| topics.get(name).and_then(|t| MessageKind::of(&t.schema));
    let of_kind = |wanted: &'static [MessageKind]| of_kind(topics, wanted);
    const IMAGES: &[MessageKind] = &[MessageKind::Image, MessageKind::CompressedImage];
    let images = IMAGES;
    let mut missing = Vec::new();
    let depth = frame_topic.map(str::to_owned).or_else(|| {
        of_kind(IMAGES)
            .find(|name| is_depth(name))
            .or_else(|| of_kind(&[MessageKind::PointCloud2]).next())
            .map(str::to_owned)
    });
    let Some(depth) = depth else {
        missing.push(
            "no depth image or PointCloud2 topic on the graph: is the camera driver running?"
                .to_owned(),
        );
        return missing;
    };
    if kind_of(&depth).is_some_and(|k| images.contains(&k)) {
        // Where its camera_info is, by the bag's own rule.
        let namespace = crate::formats::bag::frames::camera_namespace(&depth);
        let info = format!("{namespace}/camera_info");
        match topics.get(&info) {
            None => missing.push(format!(
                "no camera_info on {namespace}: is the camera driver running?"
            )),
            Some(counter) if counter.messages == 0 => missing.push(format!(
                "{info} has sent nothing yet: {depth} cannot be deprojected without it"
            )),
            Some(_) => {}
        }
    }
    if !of_kind(IMAGES).any(|name| !is_depth(name)) {
        missing.push("no colour image topic: the cloud is planned uncoloured".to_owned());
    }
    let tf_sent = ["/tf_static", "/tf"]
        .iter()
        .any(|name| topics.get(*name).is_some_and(|t| t.messages > 0));
    if !tf_sent {
        missing.push(
            "no TF (/tf_static, /tf): the cloud is taken to be in the RoI frame already".to_owned(),
        );
    }
    if of_kind(&[MessageKind::Detections]).next().is_none() {
        missing.push(
            "no vision_msgs/msg/Detection3DArray topic: the frames have no detections".to_owned(),
        );
    }
    for (name, counter) in topics {
        let quiet_since = counter.last_ns().unwrap_or(counter.found_ns);
        let is_static = name == "/tf_static";
        if !is_static
            && MessageKind::of(&counter.schema).is_some()
            && now_ns.saturating_sub(quiet_since) >= SILENT_NS
        {
            let seconds = now_ns.saturating_sub(quiet_since) as f64 / 1e9;
            missing.push(format!("{name}: nothing for {seconds:.0} s"));
        }
    }
    missing
}

#[cfg(test)]
#[path = "status_tests.rs"]
mod tests;
