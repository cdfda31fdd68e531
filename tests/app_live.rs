//! The app's live view without a window and without DDS: a bag's own messages (the shipped
//! robot bag's, sqlite3 with JPEG, compressedDepth and a moving camera; the real-image
//! `realsense_ros` bag in the ignored tier), played over and over as a live stream, go into
//! the library's frame source and ring as a graph's would, and the workbench's live job plans
//! and shows each frame; then pause (the ring's snapshot opened as a bag), scrub, tune, back
//! to live and save, each checked against the bag opened as a file.
#![cfg(all(feature = "record", feature = "live"))]

mod common;

use pushdrag::app::Action;
use pushdrag::app::live::{LiveSource, Showing};
use pushdrag::app::live_job::LiveFeed;
use pushdrag::app::workbench::Workbench;
use pushdrag::formats::bag::image_writer::encode_tf_message;
use pushdrag::formats::bag::tf_message::decode_tf_message;
use pushdrag::input::OpenOptions;
use pushdrag::live::{
    LatencySummary, LiveFrames, LiveMessage, LiveStatus, MessageKind, MessageRing, SavedBag,
    TopicQos, TopicStatus, Turn,
};
use pushdrag::model::{ParamKey, ParamValue, Params};
use pushdrag::perception::hsi::HsiFilter;
use pushdrag::planner::Strategy;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const PATIENCE: Duration = Duration::from_secs(120);

/// One message of a bag: its topic, type, log time and CDR bytes.
#[derive(Clone)]
struct BagMessage {
    topic: String,
    schema: String,
    time_ns: u64,
    data: Vec<u8>,
}

/// The messages of a rosbag2 sqlite3 file, in log-time order.
fn sqlite_messages(db3: &Path) -> Vec<BagMessage> {
    let connection =
        rusqlite::Connection::open_with_flags(db3, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
            .expect("the bag opens");
    let mut statement = connection
        .prepare(
            "SELECT topics.name, topics.type, messages.timestamp, messages.data FROM messages \
             JOIN topics ON messages.topic_id = topics.id ORDER BY messages.timestamp, messages.id",
        )
        .expect("a rosbag2 database");
    statement
        .query_map([], |row| {
            Ok(BagMessage {
                topic: row.get(0)?,
                schema: row.get(1)?,
                time_ns: u64::try_from(row.get::<_, i64>(2)?).unwrap_or(0),
                data: row.get(3)?,
            })
        })
        .expect("reads")
        .collect::<Result<_, _>>()
        .expect("every row")
}

/// The messages of a ROS 2 MCAP file, in log-time order.
fn mcap_messages(mcap_file: &Path) -> Vec<BagMessage> {
    let bytes = std::fs::read(mcap_file).expect("the bag reads");
    let mut messages: Vec<BagMessage> = mcap::MessageStream::new(&bytes)
        .expect("an MCAP file")
        .map(|message| {
            let message = message.expect("a message");
            BagMessage {
                topic: message.channel.topic.clone(),
                schema: message
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                time_ns: message.log_time,
                data: message.data.into_owned(),
            }
        })
        .collect();
    messages.sort_by_key(|m| m.time_ns);
    messages
}

/// A frame candidate: the depth topic's messages (the frames of these bags).
fn is_depth(message: &BagMessage) -> bool {
    message.topic.contains("depth")
        && !message.topic.ends_with("camera_info")
        && MessageKind::of(&message.schema)
            .is_some_and(|k| matches!(k, MessageKind::Image | MessageKind::CompressedImage))
}

/// `data` with every header stamp moved on by `shift_ns` (a TFMessage's transforms too,
/// but never `/tf_static`'s).
fn shifted(message: &BagMessage, shift_ns: u64) -> Vec<u8> {
    if shift_ns == 0 || message.topic == "/tf_static" {
        return message.data.clone();
    }
    if MessageKind::of(&message.schema) == Some(MessageKind::Tf) {
        let mut transforms = decode_tf_message(&message.data, true).expect("a TFMessage");
        for transform in &mut transforms {
            transform.stamp_ns += shift_ns;
        }
        return encode_tf_message(&transforms, true);
    }
    // A std_msgs/Header first: sec (i32) and nanosec (u32), little-endian CDR.
    let mut data = message.data.clone();
    assert_eq!(&data[..2], &[0, 1], "little-endian CDR");
    let sec = i32::from_le_bytes(data[4..8].try_into().expect("4 bytes"));
    let nanosec = u32::from_le_bytes(data[8..12].try_into().expect("4 bytes"));
    let stamp_ns = sec as u64 * 1_000_000_000 + nanosec as u64 + shift_ns;
    data[4..8].copy_from_slice(&((stamp_ns / 1_000_000_000) as i32).to_le_bytes());
    data[8..12].copy_from_slice(&((stamp_ns % 1_000_000_000) as u32).to_le_bytes());
    data
}

/// Every message a stream sent: its topic and bytes.
type Sent = Arc<Mutex<Vec<(String, Vec<u8>)>>>;

/// A live stream of a bag's messages, played over and over (each round's stamps moved on by
/// the bag's length), taken in by the library's frame source and ring as a graph's messages
/// are; it sends frames only as far as the test allows (`frames_allowed`).
struct BagStream {
    messages: Vec<BagMessage>,
    /// The bag's length plus a frame: how far each round's stamps move on.
    period_ns: u64,
    next: usize,
    depth_sent: usize,
    frames_allowed: Arc<AtomicUsize>,
    frames: LiveFrames,
    ring: MessageRing,
    received: u64,
    planned: u64,
    latencies_ns: Vec<u64>,
    topics: Vec<(String, String, u64, u64)>,
    /// Every message sent, by topic: count and bytes (what a saved bag must hold).
    sent: Sent,
}

impl BagStream {
    fn new(messages: Vec<BagMessage>, frames_allowed: Arc<AtomicUsize>) -> BagStream {
        let first = messages.first().map_or(0, |m| m.time_ns);
        let last = messages.last().map_or(0, |m| m.time_ns);
        BagStream {
            period_ns: last - first + 100_000_000,
            messages,
            next: 0,
            depth_sent: 0,
            frames_allowed,
            frames: LiveFrames::new(),
            ring: MessageRing::new(Duration::from_secs(60), 1 << 30),
            received: 0,
            planned: 0,
            latencies_ns: Vec::new(),
            topics: Vec::new(),
            sent: Arc::default(),
        }
    }

    /// The next message, unless it is a frame the test does not allow yet.
    fn next_message(&mut self, now_ns: u64) -> Option<LiveMessage> {
        let count = self.messages.len();
        let (round, index) = (self.next / count, self.next % count);
        let message = &self.messages[index];
        // /tf_static is sent once: a late joiner's transient-local sample.
        if round > 0 && message.topic == "/tf_static" {
            self.next += 1;
            return self.next_message(now_ns);
        }
        if is_depth(message) {
            if self.depth_sent >= self.frames_allowed.load(Ordering::SeqCst) {
                return None;
            }
            self.depth_sent += 1;
        }
        self.next += 1;
        let kind = MessageKind::of(&message.schema).expect("a frame's message type");
        Some(LiveMessage {
            topic: message.topic.clone(),
            schema: message.schema.clone(),
            data: shifted(message, round as u64 * self.period_ns).into(),
            received_ns: now_ns,
            qos: TopicQos::of(&message.topic, kind),
        })
    }
}

impl LiveFeed for BagStream {
    fn turn(&mut self, now_ns: u64) -> Turn {
        let mut idle = true;
        while let Some(message) = self.next_message(now_ns) {
            idle = false;
            self.received += 1;
            match self.topics.iter_mut().find(|t| t.0 == message.topic) {
                Some(topic) => {
                    topic.2 += 1;
                    topic.3 += message.data.len() as u64;
                }
                None => self.topics.push((
                    message.topic.clone(),
                    message.schema.clone(),
                    1,
                    message.data.len() as u64,
                )),
            }
            if let Ok(mut sent) = self.sent.lock() {
                sent.push((message.topic.clone(), message.data.to_vec()));
            }
            self.ring.push(&message);
            self.frames.push(message);
        }
        let ready = self.frames.next_ready(now_ns);
        Turn {
            ready,
            notes: self.frames.take_notes(),
            idle,
        }
    }

    fn mark_planned(&mut self, received_ns: u64, now_ns: u64) {
        self.planned += 1;
        self.latencies_ns.push(now_ns.saturating_sub(received_ns));
    }

    fn status(&self, _now_ns: u64) -> LiveStatus {
        let mut sorted = self.latencies_ns.clone();
        sorted.sort_unstable();
        let at = |q: f64| {
            (!sorted.is_empty())
                .then(|| sorted[((sorted.len() - 1) as f64 * q) as usize] as f64 / 1e6)
        };
        LiveStatus {
            topics: self
                .topics
                .iter()
                .map(|(topic, schema, messages, bytes)| TopicStatus {
                    topic: topic.clone(),
                    schema: schema.clone(),
                    messages: *messages,
                    rate_hz: None,
                    bytes: *bytes,
                })
                .collect(),
            camera: None,
            missing: Vec::new(),
            latency: LatencySummary {
                p50_ms: at(0.5),
                p99_ms: at(0.99),
                samples: self.latencies_ns.len() as u64,
            },
            planned: self.planned,
            dropped: self.frames.counts.dropped,
            refused: self.frames.counts.refused,
            received: self.received,
            buffer_dropped: self.ring.over_budget(),
            held_bytes: self.ring.held_bytes(),
            budget_bytes: self.ring.budget_bytes(),
            held_span_s: self
                .ring
                .span()
                .map_or(0.0, |(first, last)| (last - first) as f64 / 1e9),
        }
    }

    fn snapshot_mcap(&self, since_ns: u64) -> Result<Vec<u8>, String> {
        self.ring.snapshot_mcap(since_ns).map_err(|e| e.to_string())
    }

    fn save_rosbag2(&self, since_ns: u64, folder: &Path) -> Result<SavedBag, String> {
        self.ring
            .save_rosbag2(since_ns, folder)
            .map_err(|e| e.to_string())
    }

    fn held_span(&self) -> Option<(u64, u64)> {
        self.ring.span()
    }
}

/// A workbench whose viewer feed is dropped (the live view's state is what is checked).
fn workbench() -> Workbench {
    Workbench::new(Arc::new(|_: &[rerun::log::LogMsg]| {}))
}

/// The three strategies of every target of an analysis.
fn decisions(workbench: &Workbench) -> Vec<(String, [Strategy; 3])> {
    let view = workbench.view.as_ref().expect("a view");
    strategies_of(&view.analysis)
}

fn strategies_of(
    analysis: &pushdrag::perception::pipeline::FrameAnalysis,
) -> Vec<(String, [Strategy; 3])> {
    analysis
        .targets
        .iter()
        .map(|(id, target)| {
            (
                id.clone(),
                [
                    Strategy::Horizontal(target.plan.horizontal.strategy),
                    Strategy::Vertical(target.plan.vertical.strategy),
                    Strategy::Drag(target.plan.drag.strategy),
                ],
            )
        })
        .collect()
}

/// Frame `frame` of the bag opened as a file, planned as the app plans a bag opened alone.
fn bag_decisions(bag: &Path, frame: usize, params: &Params) -> Vec<(String, [Strategy; 3])> {
    let input = pushdrag::input::open_input_with(
        bag,
        &OpenOptions {
            detection_tolerance: Some(Duration::from_millis(50)),
            ..OpenOptions::default()
        },
    )
    .expect("the bag opens");
    let analysis = input
        .analyse(frame, &HsiFilter::default(), params)
        .expect("plans");
    strategies_of(&analysis)
}

fn shown_number(workbench: &Workbench) -> Option<usize> {
    workbench
        .live
        .as_ref()
        .and_then(|live| live.last_shown)
        .map(|shown| shown.number)
}

/// Starts the live view on `messages`; the frames the stream may send, and what it sent.
fn start(workbench: &mut Workbench, messages: Vec<BagMessage>) -> (Arc<AtomicUsize>, Sent) {
    let allowed = Arc::new(AtomicUsize::new(0));
    let stream = BagStream::new(messages, allowed.clone());
    let sent = stream.sent.clone();
    workbench.start_live(LiveSource {
        label: "ros2:test".to_owned(),
        open: Box::new(move || Ok(Box::new(stream) as Box<dyn LiveFeed>)),
        options: OpenOptions::default(),
    });
    (allowed, sent)
}

/// Lets the stream send frames up to `frames` and waits until frame `frames - 1` is shown.
fn show_frame(workbench: &mut Workbench, allowed: &AtomicUsize, frames: usize) {
    allowed.store(frames, Ordering::SeqCst);
    assert!(
        workbench.wait_for_live(PATIENCE, |w| shown_number(w) == Some(frames - 1)),
        "live frame {} shown; the log: {:?}, messages: {:?}",
        frames - 1,
        workbench.live.as_ref().map(|l| &l.log),
        workbench.messages
    );
}

/// The whole round: live frames shown as planned from the bag; pause on the buffer (a bag of
/// the frames held), scrub and tune on it while the stream goes on into the ring; back to live
/// under the new tuning; save the last seconds as a bag that opens with the frames sent.
fn live_round(bag: &Path, messages: Vec<BagMessage>, frames_in_bag: usize, test: &str) {
    let mut workbench = workbench();
    let (allowed, sent) = start(&mut workbench, messages);
    let defaults = Params::default();
    // Each live frame is shown as the bag's own frame is planned.
    for frame in 0..frames_in_bag {
        show_frame(&mut workbench, &allowed, frame + 1);
        assert_eq!(
            decisions(&workbench),
            bag_decisions(bag, frame, &defaults),
            "live frame {frame}"
        );
        assert!(!decisions(&workbench).is_empty(), "the frame has a target");
    }
    assert!(
        workbench.wait_for_live(PATIENCE, |w| w
            .live
            .as_ref()
            .and_then(|l| l.status.as_ref())
            .is_some_and(|s| s.latency.samples == frames_in_bag as u64)),
        "each frame shown is one latency sample"
    );
    let live = workbench.live.as_ref().expect("live");
    assert_eq!(live.shown, frames_in_bag as u64);
    let status = live.status.as_ref().expect("a status");
    assert_eq!(status.planned, frames_in_bag as u64);
    assert!(status.held_bytes > 0 && status.held_bytes <= status.budget_bytes);

    // Pause: the buffer is a bag of the frames held, the newest shown.
    workbench.apply(Action::PauseLive);
    assert!(
        workbench.wait_for_live(PATIENCE, |w| matches!(
            w.live.as_ref().map(|l| &l.showing),
            Some(Showing::Paused { .. })
        )),
        "paused: {:?}",
        workbench.messages
    );
    let view = workbench.view.as_ref().expect("the paused view");
    assert_eq!(view.frames.len(), frames_in_bag, "every frame held");
    assert_eq!(view.frame, frames_in_bag - 1, "the newest shown");
    assert_eq!(
        decisions(&workbench),
        bag_decisions(bag, frames_in_bag - 1, &defaults)
    );

    // Live frames keep arriving into the ring while paused; the view stays.
    let received_before = workbench
        .live
        .as_ref()
        .and_then(|l| l.status.as_ref())
        .map_or(0, |s| s.received);
    allowed.store(frames_in_bag + 1, Ordering::SeqCst);
    assert!(
        workbench.wait_for_live(PATIENCE, |w| w.live.as_ref().is_some_and(|l| l
            .counted
            .while_paused
            >= 1
            && l.status
                .as_ref()
                .is_some_and(|s| s.received > received_before))),
        "a frame arrived while paused"
    );
    assert_eq!(
        workbench.view.as_ref().map(|v| v.frames.len()),
        Some(frames_in_bag),
        "the paused view stays"
    );

    // Scrub back to the first frame: as the bag's.
    workbench.apply(Action::SetFrame(0));
    assert!(workbench.wait_for_load(PATIENCE));
    assert_eq!(workbench.view.as_ref().map(|v| v.frame), Some(0));
    assert_eq!(decisions(&workbench), bag_decisions(bag, 0, &defaults));

    // Tune on it: every block needs 100000 points to count as occupied.
    let mut tuned = defaults.clone();
    tuned
        .set_value(ParamKey::MinPoints, ParamValue::Count(100_000))
        .expect("a valid value");
    let tuned_decisions = bag_decisions(bag, 0, &tuned);
    assert_ne!(
        tuned_decisions,
        bag_decisions(bag, 0, &defaults),
        "the tuning changes the decision (else this test proves nothing)"
    );
    workbench.apply(Action::SetParam(
        ParamKey::MinPoints,
        ParamValue::Count(100_000),
    ));
    assert!(workbench.wait_for_load(PATIENCE));
    assert_eq!(decisions(&workbench), tuned_decisions);

    // Back to live: the next live frame, planned under the tuning of now.
    workbench.apply(Action::BackToLive);
    let next = frames_in_bag + 2;
    show_frame(&mut workbench, &allowed, next);
    let view = workbench.view.as_ref().expect("live again");
    assert_eq!(view.frames.len(), 1, "a live frame");
    assert_eq!(
        view.params.value(ParamKey::MinPoints),
        ParamValue::Count(100_000)
    );
    assert_eq!(
        decisions(&workbench),
        bag_decisions(bag, (next - 1) % frames_in_bag, &tuned),
        "planned under the tuning made while paused"
    );

    // Save the last minute: a ROS 2 bag of every message sent, and the bug report.
    let scratch = common::scratch(test);
    workbench.reports_folder = scratch.join("reports");
    let folder = scratch.join("saved");
    workbench.apply(Action::SaveLive {
        seconds: 60.0,
        folder: folder.clone(),
    });
    assert!(
        workbench.wait_for_live(PATIENCE, |w| w
            .live
            .as_ref()
            .is_some_and(|l| l.saving.is_none())),
        "saved"
    );
    assert_eq!(
        workbench.live.as_ref().and_then(|l| l.saved.clone()),
        Some(folder.clone()),
        "{:?}",
        workbench.messages
    );
    let saved = pushdrag::input::open_input(&folder).expect("the saved bag opens");
    // Every frame whose depth message was sent (the last may wait for its /tf in the bag).
    let depth_sent = sent
        .lock()
        .expect("not poisoned")
        .iter()
        .filter(|(topic, _)| topic.contains("depth") && !topic.ends_with("camera_info"))
        .count();
    assert!(
        (depth_sent - 1..=depth_sent).contains(&saved.frames.len()),
        "{} frames saved of {depth_sent} sent",
        saved.frames.len()
    );
    assert!(workbench.wait_for_saves(PATIENCE));
    let report = workbench.last_report.clone().expect("a bug report");
    assert!(report.starts_with(scratch.join("reports")) && report.is_file());
}

#[test]
fn a_live_stream_is_shown_paused_scrubbed_tuned_resumed_and_saved() {
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/robot-fig4a-single-push/bag");
    let messages = sqlite_messages(&bag.join("bag_0.db3"));
    live_round(&bag, messages, 3, "app-live-round");
}

#[test]
#[ignore = "needs PUSHDRAG_INTEROP_DATA=../shared/data; run with --ignored"]
fn a_real_image_bag_streamed_live_is_shown_as_the_bag() {
    let data = PathBuf::from(
        std::env::var_os("PUSHDRAG_INTEROP_DATA")
            .expect("set PUSHDRAG_INTEROP_DATA to the shared data folder (../shared/data)"),
    );
    let bag = data.join("realsense_ros/d435_drag_mcap");
    let messages = mcap_messages(&bag.join("d435_drag_mcap.mcap"));
    live_round(&bag, messages, 2, "app-live-real-bag");
}

#[test]
fn a_live_source_that_cannot_be_joined_says_why_and_leaves_the_view() {
    let mut workbench = workbench();
    workbench.start_live(LiveSource {
        label: "ros2:test".to_owned(),
        open: Box::new(|| Err("no interface to join on".to_owned())),
        options: OpenOptions::default(),
    });
    assert!(workbench.wait_for_live(PATIENCE, |w| {
        w.live
            .as_ref()
            .is_some_and(|l| l.failed.is_some() && !l.is_running())
    }));
    assert!(workbench.view.is_none());
    assert!(
        workbench
            .messages
            .iter()
            .any(|m| m.is_error && m.text.contains("no interface to join on")),
        "{:?}",
        workbench.messages
    );
}
