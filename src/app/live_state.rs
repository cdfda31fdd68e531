//! The live view's state, apart from its actions (`live`): the source to start, what is
//! shown of it (live, paused on the ring's snapshot, elsewhere), the feed's status and the
//! job's counts, the log, and the runtime handles (the live job, its request channel, the
//! snapshot being opened).

use super::jobs::JobRunner;
use super::live_job::{Counted, LiveEvent, LiveFeed, LiveRequest, OpenFeed};
use super::view::Tuning;
use crate::input::{CameraPose, FrameSource, OpenOptions};
use crate::live::{LiveSettings, LiveStatus};
use crate::perception::pipeline::FrameAnalysis;
use crate::record::PreparedLog;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

/// The most lines the live log keeps (the oldest go first).
pub const LOG_LINES: usize = 200;

/// The window the rate of shown frames is measured over.
pub const RATE_WINDOW: Duration = Duration::from_secs(2);

/// A live source to start: where its frames come from and how they are placed.
pub struct LiveSource {
    /// What the source is called in the panel and in the frames' notes (`ros2:0`).
    pub label: String,
    /// Opens the feed, on the job's own thread.
    pub open: OpenFeed,
    pub options: OpenOptions,
}

impl LiveSource {
    /// A running ROS 2 graph, joined over DDS with `settings`.
    pub fn ros2(settings: LiveSettings) -> LiveSource {
        let options = OpenOptions {
            roi_frame: settings.roi_frame.clone(),
            detection_tolerance: Some(Duration::from_millis(50)),
            ..OpenOptions::default()
        };
        let label = match &settings.namespace {
            Some(namespace) => format!("ros2:{} {namespace}", settings.domain),
            None => format!("ros2:{}", settings.domain),
        };
        LiveSource {
            label,
            open: Box::new(move || {
                crate::live::LiveSession::join(&settings)
                    .map(|session| Box::new(session) as Box<dyn LiveFeed>)
                    .map_err(|e| e.to_string())
            }),
            options,
        }
    }
}

/// What the view shows of the live source.
#[derive(Clone, Debug, PartialEq)]
pub enum Showing {
    /// Each planned frame, as it arrives.
    Live,
    /// Paused: the ring's snapshot asked for, not shown yet.
    Pausing,
    /// Paused on the ring's snapshot (a bag of `frames` frames over `span`, arrival times).
    Paused {
        frames: usize,
        span: Option<(u64, u64)>,
    },
    /// Something else was opened: live frames go into the ring only.
    Elsewhere,
}

/// The live frame shown last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShownFrame {
    pub number: usize,
    pub stamp_ns: u64,
    pub received_ns: u64,
    /// From its depth message's arrival to its analysis installed and handed to the viewer.
    pub latency: Duration,
}

/// A snapshot being opened as a bag (in the background).
pub(super) struct PausedBag {
    pub(super) frames: Arc<FrameSource>,
    pub(super) frame: usize,
    pub(super) camera: Option<CameraPose>,
    pub(super) analysis: FrameAnalysis,
    pub(super) cloud: PreparedLog,
    pub(super) tuning: Tuning,
    pub(super) span: Option<(u64, u64)>,
}

/// The live source and what the panel shows of it.
pub struct LiveView {
    pub label: String,
    pub showing: Showing,
    /// The feed's status as last handed over.
    pub status: Option<LiveStatus>,
    /// What the job counted beyond it (frames not planned: the window behind, paused).
    pub counted: Counted,
    /// Frames planned and taken by the window but not shown: a newer one came in the same
    /// poll, or the tuning had changed since they were planned.
    pub skipped: u64,
    pub shown: u64,
    pub last_shown: Option<ShownFrame>,
    /// When the frames of the last [`RATE_WINDOW`] were shown.
    pub(super) shown_at: VecDeque<Instant>,
    /// The notes of the feed and the job, the newest last ([`LOG_LINES`] at most).
    pub log: VecDeque<String>,
    /// Why the source could not be joined, once it failed.
    pub failed: Option<String>,
    /// The bag folder saved last.
    pub saved: Option<PathBuf>,
    /// A save asked for and not answered yet.
    pub saving: Option<PathBuf>,
    /// How many snapshots were opened (each paused view is an input of its own).
    pub(super) pauses: u64,
    /// The path the live frames' views are known by.
    pub(super) path: PathBuf,
    pub(super) options: OpenOptions,
    /// The tuning the job plans with (the view's, sent on every change).
    pub(super) tuning: Tuning,
    pub(super) job: JobRunner<LiveEvent>,
    pub(super) requests: Sender<LiveRequest>,
    pub(super) in_flight: Arc<AtomicUsize>,
    pub(super) opening: JobRunner<Result<PausedBag, String>>,
}

impl LiveView {
    /// Whether the live job runs (it ends when the source could not be joined).
    pub fn is_running(&self) -> bool {
        self.job.is_running()
    }

    /// How many frames a second were shown over the last [`RATE_WINDOW`] (none before two).
    pub fn shown_rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.shown_at.front()?, self.shown_at.back()?);
        let seconds = last.duration_since(*first).as_secs_f64();
        (self.shown_at.len() >= 2 && seconds > 0.0)
            .then(|| (self.shown_at.len() - 1) as f64 / seconds)
    }

    pub(super) fn count_shown(&mut self, at: Instant) {
        self.shown_at.push_back(at);
        while self
            .shown_at
            .front()
            .is_some_and(|first| at.duration_since(*first) > RATE_WINDOW)
        {
            self.shown_at.pop_front();
        }
    }

    /// Whether the view shows the live frames.
    pub fn is_live(&self) -> bool {
        self.showing == Showing::Live
    }

    /// The path of the paused view of snapshot `pause`.
    pub(super) fn paused_path(&self, pause: u64) -> PathBuf {
        PathBuf::from(format!("{} paused {pause}", self.label))
    }

    pub(super) fn note(&mut self, text: String) {
        if self.log.len() >= LOG_LINES {
            self.log.pop_front();
        }
        self.log.push_back(text);
    }

    pub(super) fn ask(&self, request: LiveRequest) {
        // A job that ended has nobody to ask: nothing to do.
        let _ = self.requests.send(request);
    }
}
