//! The live view's actions: a live source started as a streaming job (`live_job`), each
//! planned frame shown at once as a bag frame is shown (the 3D view, the camera view, the
//! decision), the newest winning when the window is behind; pause (the ring's snapshot opened
//! as a bag of many frames, scrubbed and tuned like any bag while live frames keep arriving
//! into the ring), back to live, and the last seconds saved as a ROS 2 bag with a bug report of
//! the frame shown. Tuning while live applies to the next live frames too. The state is in
//! `live_state`.

use super::jobs::JobRunner;
use super::live_job::{
    Counted, LiveEvent, LiveFrame, LiveJob, LiveRequest, Snapshot, now_ns, run_live_job,
};
use super::live_state::PausedBag;
pub use super::live_state::{LOG_LINES, LiveSource, LiveView, RATE_WINDOW, Showing, ShownFrame};
use super::log_parts::whole_cloud;
use super::retune_job::Redo;
use super::workbench::{Tuning, Update, View, Workbench};
use crate::formats::bag::OpenBag;
use crate::input::bag_input;
use crate::model::Params;
use crate::perception::hsi::HsiFilter;
use crate::record::CloudFacts;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

impl Workbench {
    /// Starts showing a live source: its frames planned in the background under the tuning
    /// of now (the defaults when nothing is open) and shown as they come. A live source
    /// shown already is stopped.
    pub fn start_live(&mut self, source: LiveSource) {
        self.stop_live();
        let tuning = self.view.as_ref().map_or_else(
            || Tuning {
                params: Params::default(),
                hsi_filter: HsiFilter::default(),
            },
            |view| Tuning {
                params: view.params.clone(),
                hsi_filter: view.hsi_filter.clone(),
            },
        );
        let (requests, received) = channel();
        let in_flight = Arc::new(AtomicUsize::new(0));
        let job = LiveJob {
            open: source.open,
            label: PathBuf::from(&source.label),
            options: source.options.clone(),
            tuning: tuning.clone(),
            requests: received,
            in_flight: in_flight.clone(),
        };
        let mut runner = JobRunner::new("pushdrag-live");
        if let Err(error) = runner
            .start_streaming(format!("joining {}", source.label), move |context| {
                run_live_job(job, context)
            })
        {
            self.error(format!("error: {error}"));
            return;
        }
        self.live = Some(LiveView {
            path: PathBuf::from(&source.label),
            label: source.label,
            showing: Showing::Live,
            status: None,
            counted: Counted::default(),
            skipped: 0,
            shown: 0,
            last_shown: None,
            shown_at: VecDeque::new(),
            log: VecDeque::new(),
            failed: None,
            saved: None,
            saving: None,
            pauses: 0,
            options: source.options,
            tuning,
            job: runner,
            requests,
            in_flight,
            opening: JobRunner::new("pushdrag-live-pause"),
        });
    }

    /// Stops the live source (its job leaves the graph); the view shown stays.
    pub fn stop_live(&mut self) {
        self.live = None;
    }

    /// Pauses on the frames the ring holds: its snapshot is opened as a bag of many frames
    /// (the last one shown), while live frames keep arriving into the ring.
    pub fn pause_live(&mut self) {
        let Some(live) = &mut self.live else { return };
        if matches!(live.showing, Showing::Pausing | Showing::Paused { .. }) {
            return;
        }
        live.ask(LiveRequest::Showing(false));
        live.ask(LiveRequest::Snapshot { seconds: None });
        live.showing = Showing::Pausing;
    }

    /// Shows the live frames again (the next planned one at once).
    pub fn back_to_live(&mut self) {
        let Some(live) = &mut self.live else { return };
        live.opening.cancel();
        live.showing = Showing::Live;
        live.ask(LiveRequest::Showing(true));
    }

    /// Saves the ring's last `seconds` as a ROS 2 bag folder at `folder` (which must not
    /// exist), and writes a bug report of the frame shown.
    pub fn save_live(&mut self, seconds: f64, folder: PathBuf) {
        let Some(live) = &mut self.live else {
            self.error("error: no live source to save");
            return;
        };
        if !seconds.is_finite() || seconds <= 0.0 {
            self.error(format!("error: cannot save the last {seconds} s"));
            return;
        }
        live.saving = Some(folder.clone());
        live.ask(LiveRequest::Save { seconds, folder });
        if self.view.is_some() {
            self.start_report();
        }
    }

    /// Something else is opened: live frames no longer replace the view (back to live
    /// shows them again).
    pub(super) fn leave_live(&mut self) {
        if let Some(live) = &mut self.live
            && live.showing != Showing::Elsewhere
        {
            live.opening.cancel();
            live.showing = Showing::Elsewhere;
            live.ask(LiveRequest::Showing(false));
        }
    }

    /// The view's tuning goes to the live job: the next live frames are planned under it.
    pub(super) fn follow_tuning_in_live(&mut self) {
        let (Some(live), Some(view)) = (&mut self.live, &self.view) else {
            return;
        };
        let tuning = Tuning {
            params: view.params.clone(),
            hsi_filter: view.hsi_filter.clone(),
        };
        if tuning != live.tuning {
            live.tuning = tuning.clone();
            live.ask(LiveRequest::Tune(tuning));
        }
    }

    /// Takes what the live job and the snapshot being opened handed back; returns whether
    /// anything changed.
    pub(super) fn poll_live(&mut self) -> bool {
        let Some(live) = &mut self.live else {
            return false;
        };
        let mut newest: Option<Box<LiveFrame>> = None;
        let mut events = Vec::new();
        while let Some(event) = live.job.try_take() {
            match event {
                LiveEvent::Frame(frame) => {
                    live.in_flight.fetch_sub(1, Ordering::AcqRel);
                    if newest.replace(frame).is_some() {
                        live.skipped += 1;
                    }
                }
                other => events.push(other),
            }
        }
        let opened = live.opening.try_take();
        let changed = newest.is_some() || !events.is_empty() || opened.is_some();
        for event in events {
            self.install_live_event(event);
        }
        if let Some(frame) = newest {
            self.install_live_frame(*frame);
        }
        if let Some(opened) = opened {
            self.install_paused(opened);
        }
        changed
    }

    fn install_live_event(&mut self, event: LiveEvent) {
        let Some(live) = &mut self.live else { return };
        match event {
            LiveEvent::Failed(why) => {
                live.note(why.clone());
                live.failed = Some(why.clone());
                let text = format!("error: {}: {why}", live.label);
                self.error(text);
            }
            LiveEvent::Frame(_) => {}
            LiveEvent::Status(status, counted) => {
                live.status = Some(*status);
                live.counted = counted;
            }
            LiveEvent::Notes(notes) => {
                for text in notes {
                    live.note(text);
                }
            }
            LiveEvent::Snapshot(result) => self.open_snapshot(result),
            LiveEvent::Saved(result) => {
                let folder = live.saving.take().unwrap_or_default();
                match result {
                    Ok(_) => {
                        live.saved = Some(folder.clone());
                        self.info(format!(
                            "saved the live buffer as a ROS 2 bag: {}",
                            folder.display()
                        ));
                    }
                    Err(why) => self.error(format!("error: {}: {why}", folder.display())),
                }
            }
        }
    }

    /// Shows a planned live frame, unless the view is paused or elsewhere, or the tuning
    /// changed since it was planned (the next frame is planned under the new one).
    fn install_live_frame(&mut self, frame: LiveFrame) {
        let Some(live) = &mut self.live else { return };
        if live.showing != Showing::Live {
            live.skipped += 1;
            return;
        }
        let live_view = self.view.as_ref().filter(|view| view.path == live.path);
        let tuning_now = live_view.map_or_else(
            || live.tuning.clone(),
            |view| Tuning {
                params: view.params.clone(),
                hsi_filter: view.hsi_filter.clone(),
            },
        );
        if frame.tuning != tuning_now {
            live.skipped += 1;
            return;
        }
        let selected_target = live_view.map_or(0, |view| view.selected_target);
        if live_view.is_some() {
            // A change being redone on the frame before: this frame has it already.
            self.runtime.retunes.cancel();
            self.runtime.retuning = None;
        }
        let title = format!("{} frame {}", live.label, frame.number);
        let path = live.path.clone();
        let saved = Tuning {
            params: Params::default(),
            hsi_filter: HsiFilter::default(),
        };
        self.view = Some(View {
            entry: 0,
            path,
            cloud_facts: CloudFacts::of(&frame.analysis.cloud_in_roi),
            session: None,
            title,
            frames: frame.frames,
            cloud_path: PathBuf::from(&live.label),
            camera: frame.camera,
            frame: 0,
            selected_target: selected_target.min(frame.analysis.targets.len().saturating_sub(1)),
            analysis: frame.analysis,
            params: frame.tuning.params,
            hsi_filter: frame.tuning.hsi_filter,
            saved_params: saved.params,
            saved_filter: saved.hsi_filter,
            hovered: None,
            sample_times: Vec::new(),
            executed: None,
        });
        if live.shown == 0 {
            for text in frame.notes {
                live.note(text);
            }
        }
        self.playback.from = 0.0;
        self.log_new_recording_or_say(&frame.cloud);
        // Shown: its entities are handed to the viewer.
        let shown_ns = now_ns();
        let latency = Duration::from_nanos(shown_ns.saturating_sub(frame.received_ns));
        self.last_update = Some(Update {
            what: "live frame shown",
            elapsed: latency,
        });
        let Some(live) = &mut self.live else { return };
        live.shown += 1;
        live.count_shown(Instant::now());
        live.ask(LiveRequest::Shown {
            received_ns: frame.received_ns,
            shown_ns,
        });
        live.last_shown = Some(ShownFrame {
            number: frame.number,
            stamp_ns: frame.stamp_ns,
            received_ns: frame.received_ns,
            latency,
        });
    }

    /// A pause that could not be made: back to live, and the error said.
    fn pause_failed(&mut self, why: &str) {
        let Some(live) = &mut self.live else { return };
        live.showing = Showing::Live;
        live.ask(LiveRequest::Showing(true));
        let text = format!("error: {}: cannot pause: {why}", live.label);
        self.error(text);
    }

    /// Opens the ring's snapshot as a bag, in the background: its last frame analysed under
    /// the tuning of now.
    fn open_snapshot(&mut self, result: Result<Snapshot, String>) {
        let Some(live) = &mut self.live else { return };
        if live.showing != Showing::Pausing {
            return;
        }
        let snapshot = match result {
            Ok(snapshot) => snapshot,
            Err(why) => return self.pause_failed(&why),
        };
        live.pauses += 1;
        let label = live.paused_path(live.pauses);
        let options = live.options.clone();
        let tuning = self.view.as_ref().map_or_else(
            || live.tuning.clone(),
            |view| Tuning {
                params: view.params.clone(),
                hsi_filter: view.hsi_filter.clone(),
            },
        );
        let started = live
            .opening
            .start("opening the live buffer", move |context| {
                context.say("opening the live buffer");
                let bag =
                    OpenBag::from_bytes(snapshot.bytes.as_slice(), None).map_err(|e| e.message)?;
                let input = bag_input(bag, &label, &options);
                let frame = input
                    .frames
                    .len()
                    .checked_sub(1)
                    .ok_or("the buffer holds no frame")?;
                let shown = input.frame(frame).map_err(|e| e.message)?;
                let analysis = input
                    .analyse(frame, &tuning.hsi_filter, &tuning.params)
                    .map_err(|e| e.message)?;
                let cloud = whole_cloud(&analysis, &tuning.params, shown.camera.as_ref());
                Ok(PausedBag {
                    frames: input.frames,
                    frame,
                    camera: shown.camera,
                    analysis,
                    cloud,
                    tuning,
                    span: snapshot.span,
                })
            });
        if let Err(error) = started {
            live.showing = Showing::Live;
            live.ask(LiveRequest::Showing(true));
            self.error(format!("error: {error}"));
        }
    }

    /// Shows the opened snapshot as a bag; the tuning changed meanwhile is redone on it.
    fn install_paused(&mut self, opened: Result<PausedBag, String>) {
        let Some(live) = &mut self.live else { return };
        if live.showing != Showing::Pausing {
            return;
        }
        let paused = match opened {
            Ok(paused) => paused,
            Err(why) => return self.pause_failed(&why),
        };
        live.showing = Showing::Paused {
            frames: paused.frames.len(),
            span: paused.span,
        };
        let path = live.paused_path(live.pauses);
        let title = format!("{} (paused)", live.label);
        let (params, hsi_filter, selected_target) = match &self.view {
            Some(view) => (
                view.params.clone(),
                view.hsi_filter.clone(),
                view.selected_target,
            ),
            None => (
                paused.tuning.params.clone(),
                paused.tuning.hsi_filter.clone(),
                0,
            ),
        };
        let tuned_meanwhile =
            params != paused.tuning.params || hsi_filter != paused.tuning.hsi_filter;
        self.view = Some(View {
            entry: 0,
            path: path.clone(),
            cloud_facts: CloudFacts::of(&paused.analysis.cloud_in_roi),
            session: None,
            title,
            frames: paused.frames,
            cloud_path: path,
            camera: paused.camera,
            frame: paused.frame,
            selected_target: selected_target.min(paused.analysis.targets.len().saturating_sub(1)),
            analysis: paused.analysis,
            params,
            hsi_filter,
            saved_params: Params::default(),
            saved_filter: HsiFilter::default(),
            hovered: None,
            sample_times: Vec::new(),
            executed: None,
        });
        self.last_update = None;
        self.playback.from = 0.0;
        self.log_new_recording_or_say(&paused.cloud);
        if tuned_meanwhile {
            self.start_retune(Redo::Filter, Instant::now());
        }
    }

    /// Polls until `done` holds or `timeout` passes (tests, benchmarks; the window polls on
    /// its own); returns whether it held.
    pub fn wait_for_live(&mut self, timeout: Duration, done: impl Fn(&Workbench) -> bool) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            self.poll();
            if done(self) {
                return true;
            }
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}
