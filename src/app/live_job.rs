//! The live job: a ROS 2 graph's frames planned in the background and streamed to the UI
//! thread. The job owns the live feed (a [`LiveSession`](crate::live::session::LiveSession)
//! joined on its own thread, or any other [`LiveFeed`]): each turn it takes what arrived,
//! plans the frame that is ready under the tuning it was last sent, and hands the planned
//! frame over; the window answers with when it showed it (one latency sample). The ring of
//! raw messages stays on this thread: a snapshot of it, or a ROS 2 bag of its last seconds, is
//! asked for over the job's request channel and handed back as an event. When the window is
//! behind, the newest frame wins: a ready frame is not planned while two planned ones wait.

use super::jobs::JobContext;
use super::log_parts::whole_cloud;
use super::view::Tuning;
use crate::input::{CameraPose, FrameSource, OpenOptions, bag_input};
use crate::live::{LiveStatus, ReadyFrame, SavedBag, Turn};
use crate::perception::pipeline::FrameAnalysis;
use crate::record::PreparedLog;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::Receiver;
use std::time::Duration;

/// What the live job reads from: a ROS 2 graph's session, or (tests, benchmarks) any
/// source of the same turns.
pub trait LiveFeed: Send {
    /// Takes what arrived; the frame ready to plan, if any (see `LiveSession::turn`).
    fn turn(&mut self, now_ns: u64) -> Turn;
    /// One latency sample: a frame whose depth message arrived at `received_ns` was shown.
    fn mark_planned(&mut self, received_ns: u64, now_ns: u64);
    fn status(&self, now_ns: u64) -> LiveStatus;
    /// The held messages since `since_ns` as an in-memory ROS 2 MCAP.
    fn snapshot_mcap(&self, since_ns: u64) -> Result<Vec<u8>, String>;
    /// The held messages since `since_ns` as a ROS 2 bag folder at `folder`.
    fn save_rosbag2(&self, since_ns: u64, folder: &Path) -> Result<SavedBag, String>;
    /// The first and last arrival held in the ring.
    fn held_span(&self) -> Option<(u64, u64)>;
}

impl LiveFeed for crate::live::LiveSession {
    fn turn(&mut self, now_ns: u64) -> Turn {
        crate::live::LiveSession::turn(self, now_ns)
    }

    fn mark_planned(&mut self, received_ns: u64, now_ns: u64) {
        crate::live::LiveSession::mark_planned(self, received_ns, now_ns);
    }

    fn status(&self, now_ns: u64) -> LiveStatus {
        crate::live::LiveSession::status(self, now_ns)
    }

    fn snapshot_mcap(&self, since_ns: u64) -> Result<Vec<u8>, String> {
        self.ring()
            .snapshot_mcap(since_ns)
            .map_err(|e| e.to_string())
    }

    fn save_rosbag2(&self, since_ns: u64, folder: &Path) -> Result<SavedBag, String> {
        self.ring()
            .save_rosbag2(since_ns, folder)
            .map_err(|e| e.to_string())
    }

    fn held_span(&self) -> Option<(u64, u64)> {
        self.ring().span()
    }
}

/// Opens the feed on the job's thread (a DDS participant is made where it is used).
pub type OpenFeed = Box<dyn FnOnce() -> Result<Box<dyn LiveFeed>, String> + Send>;

/// What the window asks of the live job.
pub(super) enum LiveRequest {
    /// Plan the next frames under this tuning.
    Tune(Tuning),
    /// Plan frames (showing live) or not (paused: they only go into the ring).
    Showing(bool),
    /// The frame whose depth message arrived at `received_ns` was shown at `shown_ns`.
    Shown { received_ns: u64, shown_ns: u64 },
    /// A snapshot of the ring's last `seconds` (all it holds when `None`).
    Snapshot { seconds: Option<f64> },
    /// The ring's last `seconds` as a ROS 2 bag folder at `folder`.
    Save { seconds: f64, folder: PathBuf },
}

/// A planned live frame, ready to show.
pub(super) struct LiveFrame {
    /// Its number since the feed started.
    pub(super) number: usize,
    pub(super) stamp_ns: u64,
    /// When its depth message arrived.
    pub(super) received_ns: u64,
    /// The one-frame bag it was planned from.
    pub(super) frames: Arc<FrameSource>,
    pub(super) camera: Option<CameraPose>,
    pub(super) analysis: FrameAnalysis,
    pub(super) cloud: PreparedLog,
    pub(super) tuning: Tuning,
    /// How the frame was placed (TF, the camera chosen).
    pub(super) notes: Vec<String>,
}

/// A snapshot of the ring: its MCAP bytes and the arrival span it covers.
pub(super) struct Snapshot {
    pub(super) bytes: Vec<u8>,
    pub(super) span: Option<(u64, u64)>,
}

/// What the live job hands back.
pub(super) enum LiveEvent {
    /// The feed could not be opened (the job has ended).
    Failed(String),
    Frame(Box<LiveFrame>),
    Status(Box<LiveStatus>, Counted),
    /// What the operator should hear about (a bad message named, a frame that failed).
    Notes(Vec<String>),
    Snapshot(Result<Snapshot, String>),
    Saved(Result<SavedBag, String>),
}

/// What the job counted beyond the feed's status.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counted {
    /// Frames ready but not planned: the window was behind (two planned frames waiting).
    pub behind: u64,
    /// Frames ready while paused (kept in the ring only).
    pub while_paused: u64,
    /// Frames whose planning failed (said in the log).
    pub failed: u64,
}

/// Planned frames handed over and not yet taken by the window, at most.
pub(super) const IN_FLIGHT: usize = 2;

/// How often the feed's status is handed over.
const STATUS_EVERY_NS: u64 = 250_000_000;

/// How long the job sleeps when nothing arrived.
const IDLE: Duration = Duration::from_millis(2);

/// What a live job is started with.
pub(super) struct LiveJob {
    pub(super) open: OpenFeed,
    /// The name frames are planned under (`ros2:0`): the bag's label in their notes.
    pub(super) label: PathBuf,
    pub(super) options: OpenOptions,
    pub(super) tuning: Tuning,
    pub(super) requests: Receiver<LiveRequest>,
    /// Planned frames handed over and not yet taken (the window decrements it).
    pub(super) in_flight: Arc<AtomicUsize>,
}

/// Nanoseconds since the Unix epoch.
pub(super) fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |since| {
            u64::try_from(since.as_nanos()).unwrap_or(u64::MAX)
        })
}

/// Where the ring's last `seconds` start, measured back from its newest message.
fn since_of(span: Option<(u64, u64)>, seconds: Option<f64>) -> u64 {
    match (span, seconds) {
        (Some((first, last)), Some(seconds)) if seconds.is_finite() && seconds >= 0.0 => {
            let back = Duration::from_secs_f64(seconds.min(1e6)).as_nanos();
            last.saturating_sub(u64::try_from(back).unwrap_or(u64::MAX))
                .max(first)
        }
        _ => 0,
    }
}

/// Runs the live job until it is cancelled (the window stopped live or closed).
pub(super) fn run_live_job(job: LiveJob, context: &JobContext<LiveEvent>) {
    let LiveJob {
        open,
        label,
        options,
        mut tuning,
        requests,
        in_flight,
    } = job;
    context.say(format!("joining {}", label.display()));
    let mut feed = match open() {
        Ok(feed) => feed,
        Err(error) => {
            context.send(LiveEvent::Failed(error));
            return;
        }
    };
    context.say(format!("live on {}", label.display()));
    let mut showing = true;
    let mut counted = Counted::default();
    let mut status_at = 0u64;
    while !context.is_cancelled() {
        for request in requests.try_iter() {
            let event = match request {
                LiveRequest::Tune(tuned) => {
                    tuning = tuned;
                    None
                }
                LiveRequest::Showing(live) => {
                    showing = live;
                    None
                }
                LiveRequest::Shown {
                    received_ns,
                    shown_ns,
                } => {
                    feed.mark_planned(received_ns, shown_ns);
                    None
                }
                LiveRequest::Snapshot { seconds } => {
                    let span = feed.held_span();
                    let since_ns = since_of(span, seconds);
                    Some(LiveEvent::Snapshot(
                        feed.snapshot_mcap(since_ns)
                            .map(|bytes| Snapshot { bytes, span }),
                    ))
                }
                LiveRequest::Save { seconds, folder } => {
                    let since_ns = since_of(feed.held_span(), Some(seconds));
                    Some(LiveEvent::Saved(feed.save_rosbag2(since_ns, &folder)))
                }
            };
            if let Some(event) = event
                && !context.send(event)
            {
                return;
            }
        }
        let now = now_ns();
        let Turn { ready, notes, idle } = feed.turn(now);
        if !notes.is_empty() && !context.send(LiveEvent::Notes(notes)) {
            return;
        }
        if let Some(ready) = ready {
            if !showing {
                counted.while_paused += 1;
            } else if in_flight.load(Ordering::Acquire) >= IN_FLIGHT {
                counted.behind += 1;
            } else {
                match plan_live_frame(ready, &label, &options, &tuning) {
                    Ok(frame) => {
                        in_flight.fetch_add(1, Ordering::AcqRel);
                        if !context.send(LiveEvent::Frame(Box::new(frame))) {
                            return;
                        }
                    }
                    Err(why) => {
                        counted.failed += 1;
                        if !context.send(LiveEvent::Notes(vec![why])) {
                            return;
                        }
                    }
                }
            }
        }
        if now.saturating_sub(status_at) >= STATUS_EVERY_NS {
            status_at = now;
            if !context.send(LiveEvent::Status(Box::new(feed.status(now)), counted)) {
                return;
            }
        }
        if idle {
            std::thread::sleep(IDLE);
        }
    }
}

/// Plans a ready frame as a bag frame is planned in the app: the frame's targets (its
/// detections, else the detector), the filter, the counts and plans, the cloud's entities.
fn plan_live_frame(
    ready: ReadyFrame,
    label: &Path,
    options: &OpenOptions,
    tuning: &Tuning,
) -> Result<LiveFrame, String> {
    let ReadyFrame {
        number,
        bag,
        stamp_ns,
        received_ns,
    } = ready;
    let topic = bag.cloud_topic.clone();
    let failed = |why: String| format!("{topic}: frame {number} (stamp {stamp_ns} ns): {why}");
    let input = bag_input(bag, label, options);
    // A frame's bag is in memory: its errors name no file.
    let shown = input.frame(0).map_err(|e| failed(e.message))?;
    let analysis = input
        .analyse(0, &tuning.hsi_filter, &tuning.params)
        .map_err(|e| failed(e.message))?;
    let cloud = whole_cloud(&analysis, &tuning.params, shown.camera.as_ref());
    Ok(LiveFrame {
        number,
        stamp_ns,
        received_ns,
        frames: input.frames,
        camera: shown.camera,
        analysis,
        cloud,
        tuning: tuning.clone(),
        notes: input.notes,
    })
}

#[cfg(test)]
mod tests {
    use super::since_of;

    #[test]
    fn live_job_the_last_seconds_start_back_from_the_newest_message() {
        let span = Some((1_000_000_000, 11_000_000_000));
        assert_eq!(since_of(span, Some(4.0)), 7_000_000_000);
        assert_eq!(
            since_of(span, Some(60.0)),
            1_000_000_000,
            "no earlier than held"
        );
        assert_eq!(since_of(span, None), 0);
        assert_eq!(since_of(None, Some(4.0)), 0);
        assert_eq!(since_of(span, Some(f64::NAN)), 0);
    }
}
