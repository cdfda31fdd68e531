//! The window: pushdrag's eframe app with the panel and the embedded Rerun viewer, and the
//! screenshot mode.

use super::Action;
use super::panel;
use super::workbench::{self, ViewerCommand, Workbench};
use rerun::external::re_log_channel::{self, LogSource};
use rerun::external::{eframe, egui, re_viewer};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How the window is opened.
#[derive(Clone, Debug)]
pub struct ViewOptions {
    /// A session folder, a folder of sessions, or a cloud file.
    pub path: PathBuf,
    /// Save a screenshot of the whole window here once the data is shown, then exit.
    pub screenshot: Option<PathBuf>,
    /// The window's inner size in points.
    pub window_size: [f32; 2],
    /// Plan every Nth frame of a bag once it is open (the screenshot waits for it).
    pub plan_every: Option<usize>,
    /// Applied once the first entry is shown (`view --set K=V --ab`).
    pub start: Vec<super::action::Action>,
    /// A live ROS 2 graph to show instead of `path` (`view ros2:N`).
    #[cfg(feature = "live")]
    pub live: Option<crate::live::LiveSettings>,
    /// Live: pause once this many frames were shown (the screenshot is of the paused buffer).
    #[cfg(feature = "live")]
    pub pause_after: Option<u64>,
}

/// A window that could not be opened, or a screenshot that could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("{0}")]
    Path(#[from] crate::formats::FileError),
    #[error("the window: {0}")]
    Window(String),
    #[error("{path}: cannot save the screenshot: {message}")]
    Screenshot { path: PathBuf, message: String },
}

/// The `sessions/` folder to open when no path is given: beside the crate the binary was
/// built from, else in the current directory.
pub fn default_sessions_folder() -> PathBuf {
    let beside_crate = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("sessions");
    if beside_crate.is_dir() {
        beside_crate
    } else {
        PathBuf::from("sessions")
    }
}

/// What the screenshot mode waits for.
struct ScreenshotPlan {
    path: PathBuf,
    /// Frames drawn since the viewer first held the data.
    frames_with_data: u32,
    requested: bool,
    started: Instant,
    result: std::sync::Arc<std::sync::Mutex<Option<Result<(), AppError>>>>,
}

/// Frames to draw with the data before the screenshot: the viewer uploads and lays out over a
/// few frames, and lavapipe renders slowly.
const FRAMES_BEFORE_SCREENSHOT: u32 = 20;
/// Give up on the screenshot after this long.
const SCREENSHOT_TIMEOUT: Duration = Duration::from_secs(240);

/// How often the window looks for live frames while a live source runs.
#[cfg(feature = "live")]
const LIVE_POLL: Duration = Duration::from_millis(10);

/// How often the shown session's labels are read again (another writer may have saved).
const LABELS_CHECK: Duration = Duration::from_secs(2);

/// How long closing the window waits for label saves before keeping them in a recovery file.
const EXIT_PATIENCE: Duration = Duration::from_secs(3);

struct PushdragApp {
    viewer: re_viewer::App,
    workbench: Workbench,
    panel: panel::PanelState,
    screenshot: Option<ScreenshotPlan>,
    labels_checked: Instant,
    /// `--plan-every N`, until the whole-bag plan has been started.
    plan_every: Option<usize>,
    /// `--set` and `--ab`, until the first entry is shown.
    start: Vec<super::action::Action>,
    /// Live: pause once this many frames were shown, then `None`.
    #[cfg(feature = "live")]
    pause_after: Option<u64>,
    /// What the keys pressed ask for, taken from the raw input before the frame.
    key_actions: Vec<Action>,
}

/// Opens the window and runs until it is closed (or the screenshot is saved).
pub fn run(options: ViewOptions) -> Result<(), AppError> {
    // A path that cannot be opened is said at once, before any window.
    #[cfg(feature = "live")]
    let is_live = options.live.is_some();
    #[cfg(not(feature = "live"))]
    let is_live = false;
    if !is_live {
        super::entries_of(&options.path)?;
    }
    let main_thread_token = re_viewer::MainThreadToken::i_promise_i_am_on_the_main_thread();
    let runtime = rerun::external::tokio::runtime::Runtime::new()
        .map_err(|e| AppError::Window(format!("cannot start the async runtime: {e}")))?;
    let mut native_options = re_viewer::native::eframe_options(None);
    native_options.viewport = native_options
        .viewport
        .with_app_id("pushdrag")
        .with_title("pushdrag")
        .with_inner_size(options.window_size);
    // A screenshot is of the window as drawn: keep the viewer's saved state out of it.
    let persist = options.screenshot.is_none();
    native_options.persist_window = persist;
    let result = std::sync::Arc::new(std::sync::Mutex::new(None));
    let screenshot_result = result.clone();
    let handle = runtime.handle().clone();
    eframe::run_native(
        "pushdrag",
        native_options,
        Box::new(move |cc| {
            if !persist {
                // Nor the panel's size or sections as an earlier session left them: eframe
                // has already loaded its saved egui state.
                cc.egui_ctx
                    .memory_mut(|memory| *memory = egui::Memory::default());
            }
            re_viewer::customize_eframe_and_setup_renderer(cc)?;
            let startup_options = re_viewer::StartupOptions {
                persist_state: persist,
                hide_welcome_screen: true,
                ..Default::default()
            };
            let mut viewer = re_viewer::App::new(
                main_thread_token,
                re_viewer::build_info(),
                re_viewer::AppEnvironment::Custom("pushdrag".to_owned()),
                startup_options,
                cc,
                None,
                re_viewer::AsyncRuntimeHandle::new_native(handle),
            );
            let (sender, receiver) = re_log_channel::log_channel(LogSource::Sdk);
            viewer.add_log_receiver(receiver);
            let repaint = cc.egui_ctx.clone();
            let feed: workbench::Feed = std::sync::Arc::new(move |messages| {
                for message in messages {
                    let _ = sender.send(message.clone().into());
                }
                repaint.request_repaint();
            });
            let mut workbench = Workbench::new(feed);
            #[cfg(feature = "live")]
            match options.live {
                Some(settings) => workbench.start_live(super::live::LiveSource::ros2(settings)),
                None => workbench.open_path(&options.path),
            }
            #[cfg(not(feature = "live"))]
            workbench.open_path(&options.path);
            let plan_every = options.plan_every;
            let start = options.start;
            let screenshot = options.screenshot.map(|path| ScreenshotPlan {
                path,
                frames_with_data: 0,
                requested: false,
                started: Instant::now(),
                result: screenshot_result,
            });
            Ok(Box::new(PushdragApp {
                viewer,
                workbench,
                panel: panel::PanelState::default(),
                screenshot,
                labels_checked: Instant::now(),
                plan_every,
                start,
                #[cfg(feature = "live")]
                pause_after: options.pause_after,
                key_actions: Vec::new(),
            }))
        }),
    )
    .map_err(|e| AppError::Window(e.to_string()))?;
    drop(runtime);
    let outcome = result.lock().ok().and_then(|mut r| r.take());
    outcome.unwrap_or(Ok(()))
}

impl PushdragApp {
    /// Live: the screenshot waits for a frame shown with the graph's status (with
    /// `--pause-after`, for the paused buffer shown).
    #[cfg(feature = "live")]
    fn live_ready_for_screenshot(&self) -> bool {
        self.pause_after.is_none()
            && self.workbench.live.as_ref().is_none_or(|live| {
                live.status.is_some()
                    && live.shown > 0
                    && live.showing != super::live::Showing::Pausing
            })
    }

    #[cfg(not(feature = "live"))]
    fn live_ready_for_screenshot(&self) -> bool {
        true
    }

    /// Live: `--pause-after N` pauses once N frames were shown.
    #[cfg(feature = "live")]
    fn pause_when_due(&mut self) {
        let Some(after) = self.pause_after else {
            return;
        };
        if self
            .workbench
            .live
            .as_ref()
            .is_none_or(|live| live.shown >= after || !live.is_running())
        {
            self.pause_after = None;
            self.workbench.apply(Action::PauseLive);
        }
    }

    fn send_viewer_commands(&mut self) {
        use rerun::external::re_log_types::{TimeReal, TimelineName};
        use rerun::external::re_sdk_types::blueprint::components::{LoopMode, PlayState};
        use rerun::external::re_viewer_context::{
            SystemCommand, SystemCommandSender as _, TimeControlCommand,
        };
        let commands = self.workbench.take_viewer_commands();
        if commands.is_empty() {
            return;
        }
        for command in commands {
            if let ViewerCommand::Close(store_id) = &command {
                self.viewer
                    .command_sender
                    .send_system(SystemCommand::CloseRecordingOrTable(
                        rerun::external::re_viewer_context::RecordingOrTable::Recording {
                            store_id: store_id.clone(),
                        },
                    ));
                continue;
            }
            let Some(store_id) = self.workbench.store_id() else {
                continue;
            };
            let seconds_to_time = |seconds: f64| TimeReal::from(seconds * 1e9);
            let pick = TimelineName::from_static_str(crate::record::PICK_TIMELINE);
            let time_commands = match command {
                ViewerCommand::Play {
                    from,
                    speed,
                    looping,
                } => vec![
                    TimeControlCommand::SetActiveTimeline(pick),
                    TimeControlCommand::SetSpeed(speed),
                    TimeControlCommand::SetLoopMode(if looping {
                        LoopMode::All
                    } else {
                        LoopMode::Off
                    }),
                    TimeControlCommand::SetTime(seconds_to_time(from)),
                    TimeControlCommand::SetPlayState(PlayState::Playing),
                ],
                ViewerCommand::Pause => vec![TimeControlCommand::Pause],
                ViewerCommand::Seek { seconds } => vec![
                    TimeControlCommand::SetActiveTimeline(pick),
                    TimeControlCommand::Pause,
                    TimeControlCommand::SetTime(seconds_to_time(seconds)),
                ],
                ViewerCommand::Close(_) => Vec::new(),
            };
            self.viewer
                .command_sender
                .send_system(SystemCommand::TimeControlCommands {
                    store_id,
                    time_commands,
                });
        }
    }

    /// Screenshot mode: once the viewer holds the data and has drawn it a few times, ask for
    /// a screenshot; save it when it arrives and close the window.
    fn screenshot_step(&mut self, ui: &mut egui::Ui) {
        let live_ready = self.live_ready_for_screenshot();
        let Some(plan) = &mut self.screenshot else {
            return;
        };
        ui.ctx().request_repaint();
        let finish = |plan: &ScreenshotPlan, result: Result<(), AppError>| {
            if let Ok(mut slot) = plan.result.lock() {
                *slot = Some(result);
            }
        };
        if plan.started.elapsed() > SCREENSHOT_TIMEOUT {
            finish(
                plan,
                Err(AppError::Screenshot {
                    path: plan.path.clone(),
                    message: format!(
                        "the data was not shown within {} s",
                        SCREENSHOT_TIMEOUT.as_secs()
                    ),
                }),
            );
            ui.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let image = ui.input(|input| {
            input.events.iter().find_map(|event| match event {
                egui::Event::Screenshot {
                    image, user_data, ..
                } if user_data
                    .data
                    .as_ref()
                    .is_some_and(|d| d.downcast_ref::<PushdragScreenshot>().is_some()) =>
                {
                    Some(image.clone())
                }
                _ => None,
            })
        });
        if let Some(image) = image {
            let saved = save_png(&plan.path, &image);
            finish(plan, saved);
            ui.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let store_id = self.workbench.store_id();
        let bag_planned = self.plan_every.is_none()
            && self
                .workbench
                .bag_plan
                .as_ref()
                .is_none_or(|plan| !plan.running);
        let has_data = self.workbench.loading().is_none()
            && bag_planned
            && live_ready
            && self.start.is_empty()
            && !self.workbench.is_retuning()
            && !self.workbench.season_busy()
            && store_id.is_some()
            && self.viewer.recording_db().is_some_and(|db| {
                Some(db.store_id()) == store_id.as_ref() && db.num_physical_chunks() > 0
            });
        if let Some(error) = self.workbench.messages.iter().find(|m| m.is_error)
            && self.workbench.view.is_none()
            && self.workbench.loading().is_none()
        {
            finish(
                plan,
                Err(AppError::Screenshot {
                    path: plan.path.clone(),
                    message: error.text.clone(),
                }),
            );
            ui.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if has_data {
            if plan.frames_with_data == 0 {
                // For measuring: how long opening took until the viewer held the frame (with
                // `--plan-every`, once the whole-bag plan is done too).
                eprintln!(
                    "pushdrag: the first frame reached the viewer {:.2} s after the window opened",
                    plan.started.elapsed().as_secs_f64()
                );
                if let Some(bag_plan) = &self.workbench.bag_plan {
                    eprintln!(
                        "pushdrag: the whole-bag plan of {} frames took {}",
                        bag_plan.frames.len(),
                        bag_plan.took.map_or_else(
                            || "(stopped)".to_owned(),
                            |took| format!("{:.2} s", took.as_secs_f64())
                        )
                    );
                }
            }
            plan.frames_with_data += 1;
        }
        if plan.frames_with_data >= FRAMES_BEFORE_SCREENSHOT && !plan.requested {
            plan.requested = true;
            ui.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::UserData::new(
                PushdragScreenshot,
            )));
        }
    }
}

/// Marks the screenshot pushdrag asked for (the viewer takes its own).
#[derive(Clone, Copy, Debug)]
struct PushdragScreenshot;

fn save_png(path: &std::path::Path, image: &egui::ColorImage) -> Result<(), AppError> {
    let failed = |message: String| AppError::Screenshot {
        path: path.to_path_buf(),
        message,
    };
    let [width, height] = image.size;
    let rgba: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|pixel| pixel.to_srgba_unmultiplied())
        .collect();
    let buffer = image::RgbaImage::from_raw(width as u32, height as u32, rgba)
        .ok_or_else(|| failed("the image has the wrong size".to_owned()))?;
    let mut png = std::io::Cursor::new(Vec::new());
    buffer
        .write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| failed(e.to_string()))?;
    crate::formats::atomic::write_atomically(path, png.get_ref()).map_err(|e| failed(e.to_string()))
}

impl eframe::App for PushdragApp {
    /// The keys pushdrag answers are taken before the viewer sees them. In screenshot mode
    /// the pointer is kept out of the window (Xvfb parks it in the middle, where it would
    /// raise a hover tooltip over the 3D view).
    fn raw_input_hook(&mut self, ctx: &egui::Context, raw_input: &mut egui::RawInput) {
        let asked = panel::take_key_actions(ctx, raw_input, &self.workbench);
        self.key_actions.extend(asked);
        if self.screenshot.is_some() {
            raw_input
                .events
                .retain(|event| !matches!(event, egui::Event::PointerMoved(_)));
            raw_input.events.push(egui::Event::PointerGone);
        }
    }

    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        if self.workbench.poll() {
            ctx.request_repaint();
        }
        // Save typed text once typing pauses, even if nothing else moves.
        if let Some(left) = self.workbench.outcome_due_in(Instant::now()) {
            ctx.request_repaint_after(left);
        }
        // Labels written meanwhile by `pushdrag label` or another window show up (read on
        // the disk worker; drafts are shown over them).
        if self.labels_checked.elapsed() >= LABELS_CHECK {
            self.labels_checked = Instant::now();
            self.workbench.apply(Action::ReloadLabels);
        }
        ctx.request_repaint_after(LABELS_CHECK);
        // Live frames are taken as they come (the job does not wake the window).
        #[cfg(feature = "live")]
        if self
            .workbench
            .live
            .as_ref()
            .is_some_and(|live| live.is_running())
        {
            ctx.request_repaint_after(LIVE_POLL);
        }
        if self.workbench.loading().is_some()
            || self.workbench.disk_busy()
            || self.workbench.season_busy()
            || self.workbench.robustness_running()
        {
            // Keep the progress indicator moving and pick up the result promptly.
            ctx.request_repaint_after(Duration::from_millis(50));
        }
        self.viewer.logic(ctx, frame);
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        // Dropped files are pushdrag's to open (the viewer would import them as data).
        let dropped = ui
            .ctx()
            .input_mut(|input| std::mem::take(&mut input.raw.dropped_files));
        for file in dropped {
            let path = file.path();
            if !path.as_os_str().is_empty() {
                self.workbench
                    .apply(Action::OpenDropped(path.to_path_buf()));
            }
        }
        // `--set` and `--ab`: applied once the first entry is shown.
        if !self.start.is_empty()
            && self.workbench.loading().is_none()
            && self.workbench.view.is_some()
        {
            let start = std::mem::take(&mut self.start);
            self.workbench.apply_all(start);
        }
        // `--plan-every N`: the whole bag planned once its first frame is shown.
        if let Some(every) = self.plan_every
            && self.workbench.loading().is_none()
            && self.workbench.view.is_some()
        {
            self.plan_every = None;
            self.workbench.apply(Action::PlanBag { every });
        }
        #[cfg(feature = "live")]
        self.pause_when_due();
        let key_actions = std::mem::take(&mut self.key_actions);
        self.workbench.apply_all(key_actions);
        self.screenshot_step(ui);
        egui::Panel::left("pushdrag-panel")
            .resizable(true)
            .default_size(400.0)
            .min_size(300.0)
            // Long lines wrap or are cut rather than widen the panel over the viewer.
            .max_size(640.0)
            .show(ui, |ui| {
                let actions = panel::panel_ui(ui, &self.workbench, &mut self.panel);
                self.workbench.apply_all(actions);
            });
        self.send_viewer_commands();
        self.viewer.ui(ui, frame);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.screenshot.is_none() {
            self.viewer.save(storage);
        }
    }

    /// A screenshot run leaves the saved egui state (panel sizes, open sections) as it was.
    fn persist_egui_memory(&self) -> bool {
        self.screenshot.is_none()
    }

    /// Nothing typed is lost on closing the window: saved, or kept in a recovery file beside
    /// its session (said on stderr too).
    fn on_exit(&mut self) {
        let exit = self.workbench.exit(EXIT_PATIENCE);
        for (file, labels) in &exit.kept_in {
            eprintln!(
                "pushdrag: {labels} label(s) could not be saved: kept in {} (offered when the \
                 session is opened again)",
                file.display()
            );
        }
        for error in &exit.errors {
            eprintln!("{error}");
        }
    }
}
