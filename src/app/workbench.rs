//! The app's state and every action of its panel, without a window: the sessions, the loaded
//! frame's analysis, the parameters being tuned, outcome labels, playback and bug reports.
//! Everything it shows goes to the viewer as Rerun log messages through a [`Feed`]; the
//! window (or a test) decides where they go. A change redoes only what it must and re-logs
//! only what changed.

use crate::formats::atomic::write_atomically;
use crate::formats::session::{Outcome, SESSION_FILE, Session, StageOutcome};
use crate::formats::{CLOUD_FILE_LIMIT, FileError, Format, read_bytes, read_cloud_bytes};
use crate::model::{BlockName, Cloud, Layer, ParamGroup, ParamSpec, ParamValue, Params};
use crate::perception::hsi::HsiFilter;
use crate::perception::pipeline::{FrameAnalysis, TargetSource, target_outside_cloud};
use crate::planner::Stage;
use crate::record::{
    self, FrameRecord, RecordContext, RecordError, TargetRecord, outcome_markdown,
};
use rerun::RecordingStream;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Where the log messages go: the embedded viewer's channel, or a test's collector.
pub type Feed = Arc<dyn Fn(&[rerun::log::LogMsg]) + Send + Sync>;

/// What the viewer is asked to do besides showing data.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewerCommand {
    /// Play the pick from `from` seconds, at `speed`, looping or not.
    Play {
        from: f64,
        speed: f32,
        looping: bool,
    },
    Pause,
    /// Put the time cursor at `seconds` on the pick timeline.
    Seek {
        seconds: f64,
    },
    /// Forget a recording that is no longer shown.
    Close(rerun::StoreId),
}

/// What a session entry is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EntryKind {
    Session,
    /// A cloud file opened alone: no session to save labels or parameters into.
    Cloud,
}

/// One line of the session list.
#[derive(Clone, Debug)]
pub struct Entry {
    pub path: PathBuf,
    pub name: String,
    pub kind: EntryKind,
    /// Per target: its id and the outcome of stages 1, 2, 3 and the whole pick.
    pub badges: Vec<(String, [StageOutcome; 4])>,
    /// Why it could not be opened, once it failed to.
    pub problem: Option<String>,
}

/// A message for the panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    pub text: String,
    pub is_error: bool,
}

/// What a change redid, and how long from the change to the log messages handed to the feed.
#[derive(Clone, Debug, PartialEq)]
pub struct Update {
    pub what: &'static str,
    pub elapsed: Duration,
}

/// The gripper playback settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Playback {
    pub playing: bool,
    /// Where play starts: the start of the pick, or of the stage last jumped to.
    pub from: f64,
    pub speed: f32,
    pub looping: bool,
}

/// The loaded frame and everything tuned on it.
pub struct View {
    pub entry: usize,
    /// The entry's path (what unsaved tuning is remembered by).
    path: PathBuf,
    /// The session, when the entry is one (its outcomes and saved parameters).
    pub session: Option<Session>,
    pub title: String,
    /// Every frame of the input, in the RoI frame (one for PCD and PLY).
    pub frames: Arc<Vec<Cloud>>,
    /// Per frame, the targets given with it (a bag's detections), for inputs without a session.
    frame_targets: Arc<Vec<TargetSource>>,
    pub frame: usize,
    pub analysis: FrameAnalysis,
    pub params: Params,
    pub hsi_filter: HsiFilter,
    /// The parameters and filter as saved (a session's, else the defaults).
    pub saved_params: Params,
    pub saved_filter: HsiFilter,
    pub selected_target: usize,
    pub hovered: Option<(usize, Layer, BlockName)>,
    /// Per target, the pick timeline's sample times last logged.
    sample_times: Vec<Vec<f64>>,
    /// The frame's points and finite points, counted once (for the decision documents).
    cloud_facts: record::CloudFacts,
}

impl View {
    fn frame_time(&self) -> Option<i64> {
        None
    }

    /// The planned target shown as selected.
    pub fn target(&self) -> Option<&(String, crate::perception::pipeline::PlannedTarget)> {
        self.analysis.targets.get(self.selected_target)
    }

    /// The end of the selected target's pick, and the start time of each stage.
    pub fn stage_starts(&self) -> Vec<(Stage, f64)> {
        let Some((_, target)) = self.target() else {
            return Vec::new();
        };
        let mut starts: Vec<(Stage, f64)> = Vec::new();
        for pair in target.plan.waypoints.windows(2) {
            let stage = pair[1].stage;
            if starts.last().is_none_or(|&(last, _)| last != stage) {
                starts.push((stage, pair[0].t));
            }
        }
        starts
    }

    /// The targets as the recording takes them.
    fn target_records(&self) -> Vec<TargetRecord<'_>> {
        self.analysis
            .targets
            .iter()
            .map(|(id, target)| target_record(id, target))
            .collect()
    }

    /// What the recording's documents say of the view.
    fn record_context<'a>(&'a self, outcomes: &'a [(String, String)]) -> RecordContext<'a> {
        RecordContext {
            title: &self.title,
            params: &self.params,
            outcomes,
        }
    }

    pub fn outcome(&self, target_id: &str) -> Outcome {
        self.session
            .as_ref()
            .and_then(|s| s.targets.iter().find(|t| t.id == target_id))
            .and_then(|t| t.outcome.clone())
            .unwrap_or_default()
    }
}

/// Parameters and HSI filter, as tuned in the panel.
#[derive(Clone, Debug, PartialEq)]
struct Tuning {
    params: Params,
    hsi_filter: HsiFilter,
}

/// A finished background load.
struct Loaded {
    generation: u64,
    result: Result<Box<LoadedFrame>, String>,
}

struct LoadedFrame {
    entry: usize,
    session: Option<Session>,
    title: String,
    frames: Arc<Vec<Cloud>>,
    frame_targets: Arc<Vec<TargetSource>>,
    frame: usize,
    analysis: FrameAnalysis,
    params: Params,
    hsi_filter: HsiFilter,
    saved_params: Params,
    saved_filter: HsiFilter,
}

/// A load in progress: what it is doing now, for the progress indicator.
pub struct Loading {
    generation: u64,
    pub what: Arc<Mutex<String>>,
    pub started: Instant,
}

/// The app's state.
pub struct Workbench {
    pub entries: Vec<Entry>,
    pub current: Option<usize>,
    pub view: Option<View>,
    pub loading: Option<Loading>,
    pub messages: Vec<Message>,
    pub playback: Playback,
    pub last_update: Option<Update>,
    /// The folder bug reports go into.
    pub reports_folder: PathBuf,
    /// Parameters and filter tuned on an entry but not saved, by the entry's path: kept when
    /// another entry is opened, and in force again when this one is reopened.
    unsaved_tuning: HashMap<PathBuf, Tuning>,
    feed: Feed,
    rec: Option<RecordingStream>,
    commands: Vec<ViewerCommand>,
    generation: u64,
    sender: Sender<Loaded>,
    receiver: Receiver<Loaded>,
}

fn now_utc() -> (String, String) {
    let seconds = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = (seconds / 86_400) as i64;
    let time_of_day = seconds % 86_400;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z.rem_euclid(146_097);
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let month_index = (5 * day_of_year + 2) / 153;
    let day = day_of_year - (153 * month_index + 2) / 5 + 1;
    let month = if month_index < 10 {
        month_index + 3
    } else {
        month_index - 9
    };
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    let (h, m, s) = (time_of_day / 3600, time_of_day / 60 % 60, time_of_day % 60);
    (
        format!("{year:04}-{month:02}-{day:02}T{h:02}:{m:02}:{s:02}Z"),
        format!("{year:04}{month:02}{day:02}T{h:02}{m:02}{s:02}Z"),
    )
}

/// Whether a folder holds a session.
fn is_session_folder(path: &Path) -> bool {
    path.join(SESSION_FILE).is_file()
}

fn badges_of(session: &Session) -> Vec<(String, [StageOutcome; 4])> {
    session
        .targets
        .iter()
        .map(|target| {
            let outcome = target.outcome.clone().unwrap_or_default();
            (
                target.id.clone(),
                [
                    outcome.horizontal,
                    outcome.vertical,
                    outcome.drag,
                    outcome.whole,
                ],
            )
        })
        .collect()
}

/// The entries a path opens: a session, every session under a folder, or a cloud file.
pub fn entries_of(path: &Path) -> Result<Vec<Entry>, FileError> {
    if path.is_file() && path.file_name().is_some_and(|n| n == SESSION_FILE) {
        return entries_of(path.parent().unwrap_or(Path::new(".")));
    }
    if path.is_dir() {
        if is_session_folder(path) {
            let session = Session::load(path)?;
            return Ok(vec![Entry {
                path: path.to_path_buf(),
                name: session.name.clone(),
                kind: EntryKind::Session,
                badges: badges_of(&session),
                problem: None,
            }]);
        }
        let listing = std::fs::read_dir(path)
            .map_err(|e| FileError::new(path, format!("cannot list the folder: {e}")))?;
        let mut folders: Vec<PathBuf> = listing
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.is_dir() && is_session_folder(p))
            .collect();
        folders.sort();
        let mut entries = Vec::new();
        for folder in folders {
            // A broken session is listed with its name only; opening it says what is wrong.
            let (name, badges, problem) = match Session::load(&folder) {
                Ok(session) => (session.name.clone(), badges_of(&session), None),
                Err(error) => (folder_name(&folder), Vec::new(), Some(error.to_string())),
            };
            entries.push(Entry {
                path: folder,
                name,
                kind: EntryKind::Session,
                badges,
                problem,
            });
        }
        if entries.is_empty() {
            return Err(FileError::new(
                path,
                "no session.toml in this folder or the folders in it",
            ));
        }
        return Ok(entries);
    }
    if path.is_file() {
        return Ok(vec![Entry {
            path: path.to_path_buf(),
            name: folder_name(path),
            kind: EntryKind::Cloud,
            badges: Vec::new(),
            problem: None,
        }]);
    }
    Err(FileError::new(path, "no such file or folder"))
}

fn folder_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// Reads an entry's frames and analyses `frame` (the session's own when `None`).
fn load_entry(
    entry_index: usize,
    entry: &Entry,
    frame: Option<usize>,
    unsaved: Option<Tuning>,
    progress: &Mutex<String>,
) -> Result<Box<LoadedFrame>, FileError> {
    let say = |what: String| {
        if let Ok(mut text) = progress.lock() {
            *text = what;
        }
    };
    let session = match entry.kind {
        EntryKind::Session => Some(Session::load(&entry.path)?),
        EntryKind::Cloud => None,
    };
    let cloud_source = match &session {
        Some(session) => Some(session.cloud.clone().ok_or_else(|| {
            FileError::new(
                &session.file(),
                "no cloud to show: its targets carry their occupied blocks only (plan it with \
                 `pushdrag plan`)",
            )
        })?),
        None => None,
    };
    let cloud_path = cloud_source
        .as_ref()
        .map_or_else(|| entry.path.clone(), |c| c.path.clone());
    say(format!("reading {}", folder_name(&cloud_path)));
    let bytes = read_bytes(&cloud_path, CLOUD_FILE_LIMIT)?;
    let (clouds_in_sensor, detections): (Vec<Cloud>, Vec<TargetSource>) =
        if Format::detect(&cloud_path, &bytes) == Some(Format::Mcap) {
            let topic = cloud_source.as_ref().and_then(|c| c.topic.as_deref());
            let bag = crate::formats::mcap_bag::read_bag(&bytes, topic)
                .map_err(|error| error.in_file(&cloud_path))?;
            bag.frames
                .into_iter()
                .map(|frame| {
                    let given = frame.detected_targets();
                    let source = if given.is_empty() {
                        TargetSource::Detector
                    } else {
                        TargetSource::Given(given)
                    };
                    (frame.cloud, source)
                })
                .unzip()
        } else {
            let cloud = read_cloud_bytes(&cloud_path, &bytes)?.cloud;
            (vec![cloud], vec![TargetSource::Detector])
        };
    drop(bytes);
    if clouds_in_sensor.is_empty() {
        return Err(FileError::new(&cloud_path, "no point cloud frame"));
    }
    say("transforming into the RoI frame".to_owned());
    let frames: Vec<Cloud> = match session.as_ref().and_then(|s| s.roi_from_camera) {
        Some(roi_from_camera) => clouds_in_sensor
            .iter()
            .map(|cloud| crate::perception::extrinsics::transform_cloud(&roi_from_camera, cloud))
            .collect(),
        None => clouds_in_sensor,
    };
    let frame = frame
        .or_else(|| cloud_source.as_ref().map(|c| c.frame))
        .unwrap_or(0)
        .min(frames.len() - 1);
    let (saved_params, saved_filter) = match &session {
        Some(session) => (session.params.clone(), session.hsi_filter.clone()),
        None => (Params::default(), HsiFilter::default()),
    };
    let Tuning { params, hsi_filter } = unsaved.unwrap_or_else(|| Tuning {
        params: saved_params.clone(),
        hsi_filter: saved_filter.clone(),
    });
    let source = match &session {
        Some(session) => session.target_source(),
        None => detections[frame].clone(),
    };
    if let TargetSource::Given(targets) = &source
        && let Some(message) = target_outside_cloud(&frames[frame], targets)
    {
        let file = session
            .as_ref()
            .map_or_else(|| cloud_path.clone(), Session::file);
        return Err(FileError::new(&file, message));
    }
    say(match source {
        TargetSource::Detector => "filtering, detecting and planning".to_owned(),
        TargetSource::Given(_) => "filtering and planning".to_owned(),
    });
    let analysis = FrameAnalysis::new(frames[frame].clone(), &hsi_filter, source, &params);
    Ok(Box::new(LoadedFrame {
        entry: entry_index,
        title: session
            .as_ref()
            .map_or_else(|| entry.name.clone(), |s| s.name.clone()),
        session,
        frames: Arc::new(frames),
        frame_targets: Arc::new(detections),
        frame,
        analysis,
        saved_params,
        saved_filter,
        params,
        hsi_filter,
    }))
}

/// How a parameter's change propagates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Redo {
    /// Only the paths change.
    Plan,
    /// Blocks change colour (which are occupied), the paths may change.
    Occupancy,
    /// Blocks move: recount.
    Geometry,
}

fn redo_for(spec: &ParamSpec) -> Redo {
    match spec.group {
        ParamGroup::Occupancy => Redo::Occupancy,
        ParamGroup::Geometry => Redo::Geometry,
        ParamGroup::Horizontal
        | ParamGroup::Vertical
        | ParamGroup::Drag
        | ParamGroup::Gripper
        | ParamGroup::Timing => Redo::Plan,
    }
}

impl Workbench {
    pub fn new(feed: Feed) -> Workbench {
        let (sender, receiver) = channel();
        Workbench {
            entries: Vec::new(),
            current: None,
            view: None,
            loading: None,
            messages: Vec::new(),
            playback: Playback {
                playing: false,
                from: 0.0,
                speed: 1.0,
                looping: true,
            },
            last_update: None,
            reports_folder: PathBuf::from("reports"),
            unsaved_tuning: HashMap::new(),
            feed,
            rec: None,
            commands: Vec::new(),
            generation: 0,
            sender,
            receiver,
        }
    }

    fn error(&mut self, text: impl Into<String>) {
        self.messages.push(Message {
            text: text.into(),
            is_error: true,
        });
    }

    fn info(&mut self, text: impl Into<String>) {
        self.messages.push(Message {
            text: text.into(),
            is_error: false,
        });
    }

    /// The viewer commands queued since the last call.
    pub fn take_viewer_commands(&mut self) -> Vec<ViewerCommand> {
        std::mem::take(&mut self.commands)
    }

    /// The store id of the recording shown now.
    pub fn store_id(&self) -> Option<rerun::StoreId> {
        self.rec
            .as_ref()
            .and_then(|rec| rec.store_info())
            .map(|info| info.store_id)
    }

    /// Opens a session, a folder of sessions or a cloud file (dropped, chosen in the dialog,
    /// or given on the command line) and starts loading its first entry. A path that cannot
    /// be opened leaves everything as it was and says why.
    /// A session folder among others is opened with its siblings listed (next and previous
    /// walk through them).
    pub fn open_path(&mut self, path: &Path) {
        let folder = if path.file_name().is_some_and(|n| n == SESSION_FILE) {
            path.parent().unwrap_or(Path::new("."))
        } else {
            path
        };
        let siblings = is_session_folder(folder)
            .then(|| folder.canonicalize().ok())
            .flatten()
            .and_then(|folder| {
                let entries = entries_of(folder.parent()?).ok()?;
                let index = entries
                    .iter()
                    .position(|e| e.path.canonicalize().ok().as_ref() == Some(&folder))?;
                Some((entries, index))
            });
        let opened = match siblings {
            Some(found) => Ok(found),
            None => entries_of(path).map(|entries| (entries, 0)),
        };
        match opened {
            Ok((entries, index)) => {
                self.entries = entries;
                self.current = None;
                self.select(index);
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Opens what was dropped on the window (or chosen in a dialog): a folder replaces the
    /// session list; a file joins it and is selected. The current view stays until the new
    /// one is ready, and stays for good when it cannot be opened.
    pub fn open_dropped(&mut self, path: &Path) {
        let is_session_file = path.file_name().is_some_and(|n| n == SESSION_FILE);
        if path.is_dir() || is_session_file && self.entries.is_empty() {
            self.open_path(path);
            return;
        }
        match entries_of(path) {
            Ok(entries) => {
                for entry in entries {
                    let index = match self.entries.iter().position(|e| e.path == entry.path) {
                        Some(index) => index,
                        None => {
                            self.entries.push(entry);
                            self.entries.len() - 1
                        }
                    };
                    self.select(index);
                }
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Starts loading entry `index` on a background thread (the current view stays until the
    /// new one is ready).
    pub fn select(&mut self, index: usize) {
        let Some(entry) = self.entries.get(index).cloned() else {
            return;
        };
        self.current = Some(index);
        self.start_load(index, entry, None);
    }

    pub fn next(&mut self) {
        if let Some(current) = self.current
            && current + 1 < self.entries.len()
        {
            self.select(current + 1);
        }
    }

    pub fn previous(&mut self) {
        if let Some(current) = self.current
            && current > 0
        {
            self.select(current - 1);
        }
    }

    fn start_load(&mut self, index: usize, entry: Entry, frame: Option<usize>) {
        self.generation += 1;
        let generation = self.generation;
        let what = Arc::new(Mutex::new(format!("opening {}", entry.name)));
        self.loading = Some(Loading {
            generation,
            what: what.clone(),
            started: Instant::now(),
        });
        let sender = self.sender.clone();
        self.keep_unsaved_tuning();
        let unsaved = self.unsaved_tuning.get(&entry.path).cloned();
        let spawned = std::thread::Builder::new()
            .name("pushdrag-loader".to_owned())
            .spawn(move || {
                let result =
                    load_entry(index, &entry, frame, unsaved, &what).map_err(|e| e.to_string());
                let _ = sender.send(Loaded { generation, result });
            });
        if let Err(error) = spawned {
            self.loading = None;
            self.error(format!("error: cannot start loading: {error}"));
        }
    }

    /// Shows a frame already in memory (no file: labels and parameters cannot be saved),
    /// analysed here and now.
    pub fn open_frame(
        &mut self,
        title: &str,
        cloud_in_roi: Cloud,
        source: TargetSource,
        params: Params,
    ) {
        self.entries.push(Entry {
            path: PathBuf::from(title),
            name: title.to_owned(),
            kind: EntryKind::Cloud,
            badges: Vec::new(),
            problem: None,
        });
        let entry = self.entries.len() - 1;
        self.current = Some(entry);
        let hsi_filter = HsiFilter::default();
        let analysis =
            FrameAnalysis::new(cloud_in_roi.clone(), &hsi_filter, source.clone(), &params);
        self.generation += 1;
        self.loading = Some(Loading {
            generation: self.generation,
            what: Arc::new(Mutex::new(String::new())),
            started: Instant::now(),
        });
        self.install(Loaded {
            generation: self.generation,
            result: Ok(Box::new(LoadedFrame {
                entry,
                session: None,
                title: title.to_owned(),
                frames: Arc::new(vec![cloud_in_roi]),
                frame_targets: Arc::new(vec![source]),
                frame: 0,
                analysis,
                saved_params: params.clone(),
                saved_filter: hsi_filter.clone(),
                params,
                hsi_filter,
            })),
        });
    }

    /// Switches to another frame of a bag (analysed on the background thread).
    pub fn set_frame(&mut self, frame: usize) {
        let Some(view) = &self.view else { return };
        if frame >= view.frames.len() || frame == view.frame {
            return;
        }
        self.generation += 1;
        let generation = self.generation;
        let what = Arc::new(Mutex::new(format!("analysing frame {frame}")));
        self.loading = Some(Loading {
            generation,
            what,
            started: Instant::now(),
        });
        let frames = view.frames.clone();
        let frame_targets = view.frame_targets.clone();
        let source = match &view.session {
            Some(session) => session.target_source(),
            None => frame_targets[frame].clone(),
        };
        let job = LoadedFrame {
            entry: view.entry,
            session: view.session.clone(),
            title: view.title.clone(),
            frames: frames.clone(),
            frame_targets,
            frame,
            // Replaced on the thread.
            analysis: view.analysis.clone(),
            params: view.params.clone(),
            hsi_filter: view.hsi_filter.clone(),
            saved_params: view.saved_params.clone(),
            saved_filter: view.saved_filter.clone(),
        };
        let sender = self.sender.clone();
        let spawned = std::thread::Builder::new()
            .name("pushdrag-loader".to_owned())
            .spawn(move || {
                let mut job = job;
                job.analysis =
                    FrameAnalysis::new(frames[frame].clone(), &job.hsi_filter, source, &job.params);
                let _ = sender.send(Loaded {
                    generation,
                    result: Ok(Box::new(job)),
                });
            });
        if let Err(error) = spawned {
            self.loading = None;
            self.error(format!("error: cannot start the analysis: {error}"));
        }
    }

    /// Takes finished loads; returns whether anything changed.
    pub fn poll(&mut self) -> bool {
        let mut changed = false;
        while let Ok(loaded) = self.receiver.try_recv() {
            changed |= self.install(loaded);
        }
        changed
    }

    /// Waits (at most `timeout`) for the load in progress; returns whether none is left.
    pub fn wait_for_load(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while self.loading.is_some() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            match self.receiver.recv_timeout(left) {
                Ok(loaded) => {
                    self.install(loaded);
                }
                Err(_) => return false,
            }
        }
        true
    }

    fn install(&mut self, loaded: Loaded) -> bool {
        let is_current = self
            .loading
            .as_ref()
            .is_some_and(|l| l.generation == loaded.generation);
        if !is_current {
            return false;
        }
        self.loading = None;
        let frame = match loaded.result {
            Ok(frame) => frame,
            Err(error) => {
                if let Some(entry) = self.current.and_then(|i| self.entries.get_mut(i)) {
                    entry.problem = Some(error.clone());
                }
                // The list points at what is shown.
                self.current = self.view.as_ref().map(|v| v.entry);
                self.error(format!("error: {error}"));
                return true;
            }
        };
        if let Some(entry) = self.entries.get_mut(frame.entry) {
            entry.problem = None;
        }
        self.last_update = None;
        self.playback.from = 0.0;
        self.keep_unsaved_tuning();
        let LoadedFrame {
            entry,
            session,
            title,
            frames,
            frame_targets,
            frame,
            analysis,
            params,
            hsi_filter,
            saved_params,
            saved_filter,
        } = *frame;
        let selected_target = self
            .view
            .as_ref()
            .filter(|v| v.entry == entry)
            .map_or(0, |v| v.selected_target)
            .min(analysis.targets.len().saturating_sub(1));
        let cloud_facts = record::CloudFacts::of(&analysis.cloud_in_roi);
        let path = self
            .entries
            .get(entry)
            .map(|e| e.path.clone())
            .unwrap_or_default();
        self.view = Some(View {
            entry,
            path,
            session,
            title,
            frames,
            frame_targets,
            frame,
            analysis,
            params,
            hsi_filter,
            saved_params,
            saved_filter,
            selected_target,
            hovered: None,
            sample_times: Vec::new(),
            cloud_facts,
        });
        if let Err(error) = self.log_new_recording() {
            self.error(format!("error: the viewer: {error}"));
        }
        true
    }

    /// Remembers the shown entry's parameters and filter when they differ from the saved ones
    /// (and forgets them when they do not), for when the entry is opened again.
    fn keep_unsaved_tuning(&mut self) {
        let Some(view) = &self.view else {
            return;
        };
        let tuning = Tuning {
            params: view.params.clone(),
            hsi_filter: view.hsi_filter.clone(),
        };
        let saved = Tuning {
            params: view.saved_params.clone(),
            hsi_filter: view.saved_filter.clone(),
        };
        if tuning == saved {
            self.unsaved_tuning.remove(&view.path);
        } else {
            self.unsaved_tuning.insert(view.path.clone(), tuning);
        }
    }

    /// Whether the entry holds parameters or a filter tuned but not saved (shown or not).
    pub fn has_unsaved_tuning(&self, index: usize) -> bool {
        let Some(entry) = self.entries.get(index) else {
            return false;
        };
        match &self.view {
            Some(view) if view.path == entry.path => {
                view.params != view.saved_params || view.hsi_filter != view.saved_filter
            }
            _ => self.unsaved_tuning.contains_key(&entry.path),
        }
    }

    /// A fresh recording for the view: blueprint, cloud, and every target.
    fn log_new_recording(&mut self) -> Result<(), RecordError> {
        let Some(view) = &mut self.view else {
            return Ok(());
        };
        if let Some(old) = self.rec.take()
            && let Some(info) = old.store_info()
        {
            let _ = old.flush_blocking();
            self.commands.push(ViewerCommand::Close(info.store_id));
        }
        let feed = self.feed.clone();
        let rec = rerun::RecordingStreamBuilder::new("pushdrag")
            .recording_name(format!("{} frame {}", view.title, view.frame))
            .buffered()?;
        rec.set_sink(Box::new(rerun::sink::CallbackSink::new(move |messages| {
            feed(messages)
        })));
        let first = view
            .analysis
            .targets
            .get(view.selected_target)
            .map(|(id, t)| (id.as_str(), t.roi.target.center));
        record::send_blueprint_with_panels(&rec, first, false)?;
        rec.log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        view.sample_times = vec![Vec::new(); view.analysis.targets.len()];
        log_view(&rec, view, LogParts::ALL)?;
        rec.flush_blocking()?;
        self.rec = Some(rec);
        Ok(())
    }

    /// Sets a parameter from the panel and re-plans: the paths only, the block colours too
    /// (`min_points`), or a recount (geometry).
    pub fn set_param(&mut self, key: &str, value: ParamValue) -> Result<(), String> {
        let started = Instant::now();
        let Some(view) = &mut self.view else {
            return Err("nothing is open".to_owned());
        };
        let spec = ParamSpec::find(key).ok_or_else(|| format!("unknown parameter `{key}`"))?;
        if view.params.get(key) == Some(value) {
            return Ok(());
        }
        let mut params = view.params.clone();
        params
            .set(key, &value.to_string())
            .map_err(|e| e.to_string())?;
        view.params = params;
        let (what, parts) = match redo_for(spec) {
            Redo::Plan => {
                view.analysis.replan(&view.params);
                ("re-planned", LogParts::PLAN)
            }
            Redo::Occupancy => {
                view.analysis.replan(&view.params);
                ("re-planned, blocks recoloured", LogParts::BLOCKS)
            }
            Redo::Geometry => {
                view.analysis.recount(&view.params);
                ("recounted and re-planned", LogParts::BLOCKS)
            }
        };
        self.relog(what, parts, started);
        Ok(())
    }

    /// Changes the HSI filter: refilters, detects again when the targets are detected,
    /// recounts and re-plans.
    pub fn set_filter(&mut self, filter: HsiFilter) {
        let started = Instant::now();
        let Some(view) = &mut self.view else { return };
        if view.hsi_filter == filter {
            return;
        }
        let ids_before: Vec<String> = view
            .analysis
            .target_ids()
            .into_iter()
            .map(str::to_owned)
            .collect();
        view.hsi_filter = filter;
        view.analysis.refilter(&view.hsi_filter, &view.params);
        if view.analysis.target_ids() != ids_before {
            // Other targets: start the recording over, so no old one stays in the view.
            view.selected_target = 0;
            if let Err(error) = self.log_new_recording() {
                self.error(format!("error: the viewer: {error}"));
            }
            self.last_update = Some(Update {
                what: "refiltered, targets detected again",
                elapsed: started.elapsed(),
            });
            return;
        }
        self.relog("refiltered and recounted", LogParts::ALL, started);
    }

    fn relog(&mut self, what: &'static str, parts: LogParts, started: Instant) {
        let (Some(view), Some(rec)) = (&mut self.view, &self.rec) else {
            return;
        };
        let result = log_view(rec, view, parts).and_then(|()| Ok(rec.flush_blocking()?));
        if let Err(error) = result {
            self.error(format!("error: the viewer: {error}"));
        }
        self.last_update = Some(Update {
            what,
            elapsed: started.elapsed(),
        });
    }

    /// Puts a parameter back to its saved value.
    pub fn reset_param(&mut self, key: &str) {
        let Some(saved) = self.view.as_ref().and_then(|v| v.saved_params.get(key)) else {
            return;
        };
        if let Err(error) = self.set_param(key, saved) {
            self.error(format!("error: {error}"));
        }
    }

    /// Puts every parameter and the filter back to their saved values (`defaults`: to the
    /// built-in defaults).
    pub fn reset_all(&mut self, defaults: bool) {
        let Some(view) = &self.view else { return };
        let (target, filter) = if defaults {
            (Params::default(), HsiFilter::default())
        } else {
            (view.saved_params.clone(), view.saved_filter.clone())
        };
        let started = Instant::now();
        if let Some(view) = &mut self.view {
            view.params = target;
            view.hsi_filter = filter;
            view.analysis.refilter(&view.hsi_filter, &view.params);
        }
        self.relog("reset, recounted and re-planned", LogParts::ALL, started);
    }

    /// The keys whose value differs from the saved one.
    pub fn changed_keys(&self) -> Vec<&'static str> {
        let Some(view) = &self.view else {
            return Vec::new();
        };
        crate::model::PARAM_SPECS
            .iter()
            .filter(|spec| view.params.get(spec.key) != view.saved_params.get(spec.key))
            .map(|spec| spec.key)
            .collect()
    }

    /// Saves the parameters and filter into the session file (atomically).
    pub fn save_params(&mut self) {
        let Some(view) = &mut self.view else { return };
        let Some(session) = &mut view.session else {
            self.error("error: a cloud opened alone has no session to save parameters into");
            return;
        };
        let result = session
            .set_params(&view.params)
            .and_then(|()| session.set_hsi_filter(&view.hsi_filter))
            .and_then(|()| session.save());
        match result {
            Ok(()) => {
                view.saved_params = view.params.clone();
                view.saved_filter = view.hsi_filter.clone();
                let file = session.file();
                self.info(format!("saved the parameters to {}", file.display()));
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Records a target's outcome and saves the session file at once (atomically), so
    /// nothing is lost on a switch or a crash. `by` and `at` are filled in.
    pub fn set_outcome(&mut self, target_id: &str, mut outcome: Outcome) {
        let Some(view) = &mut self.view else { return };
        let Some(session) = &mut view.session else {
            self.error("error: a cloud opened alone has no session to label");
            return;
        };
        if outcome.by.is_empty() {
            outcome.by = std::env::var("USER").unwrap_or_else(|_| "pushdrag".to_owned());
        }
        outcome.at = now_utc().0;
        let result = session
            .set_outcome(target_id, &outcome)
            .and_then(|()| session.save());
        match result {
            Ok(()) => {
                let badges = badges_of(session);
                if let Some(entry) = self.entries.get_mut(view.entry) {
                    entry.badges = badges;
                }
                let started = Instant::now();
                self.relog("outcome saved", LogParts::DECISION, started);
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Highlights a block of the selected target in the 3D view (or none).
    pub fn hover(&mut self, block: Option<(Layer, BlockName)>) {
        let (Some(view), Some(rec)) = (&mut self.view, &self.rec) else {
            return;
        };
        let hovered = block.map(|(layer, name)| (view.selected_target, layer, name));
        if view.hovered == hovered {
            return;
        }
        // The previous highlight goes first (it may be another target's).
        let mut result = Ok(());
        if let Some((index, _, _)) = view.hovered
            && let Some((id, target)) = view.analysis.targets.get(index)
        {
            result = record::log_highlight(rec, None, &target_record(id, target), None);
        }
        if let Some((id, target)) = view.analysis.targets.get(view.selected_target)
            && block.is_some()
        {
            result = result
                .and_then(|()| record::log_highlight(rec, None, &target_record(id, target), block));
        }
        view.hovered = hovered;
        if let Err(error) = result.and_then(|()| Ok(rec.flush_blocking()?)) {
            self.error(format!("error: the viewer: {error}"));
        }
    }

    pub fn select_target(&mut self, index: usize) {
        if let Some(view) = &mut self.view
            && index < view.analysis.targets.len()
        {
            view.selected_target = index;
        }
    }

    /// Plays the pick from the stage last jumped to (else from its start).
    pub fn play(&mut self) {
        self.playback.playing = true;
        self.commands.push(ViewerCommand::Play {
            from: self.playback.from,
            speed: self.playback.speed,
            looping: self.playback.looping,
        });
    }

    pub fn pause(&mut self) {
        self.playback.playing = false;
        self.commands.push(ViewerCommand::Pause);
    }

    /// Puts the time cursor at the start of `stage` of the selected target's pick.
    pub fn seek_stage(&mut self, stage: Stage) {
        let Some(view) = &self.view else { return };
        if let Some(&(_, seconds)) = view.stage_starts().iter().find(|(s, _)| *s == stage) {
            self.playback.from = seconds;
            self.playback.playing = false;
            self.commands.push(ViewerCommand::Seek { seconds });
        }
    }

    /// Writes `reports/<session>-<time>.rrd` with everything shown now, the parameters, the
    /// outcomes and the app version; returns its path.
    pub fn write_report(&mut self) -> Option<PathBuf> {
        let Some(view) = &self.view else {
            self.error("error: nothing is open to report");
            return None;
        };
        let (at, stamp) = now_utc();
        let path = self
            .reports_folder
            .join(format!("{}-{stamp}.rrd", sanitize(&view.title)));
        match write_report_file(&path, view, &at) {
            Ok(()) => {
                self.info(format!("wrote the bug report {}", path.display()));
                Some(path)
            }
            Err(error) => {
                self.error(format!("error: {error}"));
                None
            }
        }
    }
}

fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn target_record<'a>(
    id: &'a str,
    target: &'a crate::perception::pipeline::PlannedTarget,
) -> TargetRecord<'a> {
    TargetRecord {
        id,
        roi: &target.roi,
        counts: &target.counts,
        plan: &target.plan,
        contacts: target.contacts.as_ref(),
    }
}

/// Which parts of the view to log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LogParts {
    cloud: bool,
    blocks: bool,
    plan: bool,
}

impl LogParts {
    const ALL: LogParts = LogParts {
        cloud: true,
        blocks: true,
        plan: true,
    };
    /// Blocks, the points in occupied blocks, plans and decisions.
    const BLOCKS: LogParts = LogParts {
        cloud: false,
        blocks: true,
        plan: true,
    };
    const PLAN: LogParts = LogParts {
        cloud: false,
        blocks: false,
        plan: true,
    };
    const DECISION: LogParts = LogParts {
        cloud: false,
        blocks: false,
        plan: false,
    };
}

fn outcomes_of(view: &View) -> Vec<(String, String)> {
    view.session
        .iter()
        .flat_map(|s| &s.targets)
        .filter_map(|t| {
            t.outcome
                .as_ref()
                .map(|o| (t.id.clone(), outcome_markdown(o)))
        })
        .collect()
}

/// Logs the chosen parts of the view; the decisions always.
fn log_view(rec: &RecordingStream, view: &mut View, parts: LogParts) -> Result<(), RecordError> {
    let mut sample_times = std::mem::take(&mut view.sample_times);
    let result = log_view_parts(rec, view, &mut sample_times, parts);
    view.sample_times = sample_times;
    result
}

/// [`log_view`], with each target's pick-timeline sample times (updated by its plan's).
fn log_view_parts(
    rec: &RecordingStream,
    view: &View,
    all_sample_times: &mut Vec<Vec<f64>>,
    parts: LogParts,
) -> Result<(), RecordError> {
    let frame = view.frame_time();
    let outcomes = outcomes_of(view);
    let context = view.record_context(&outcomes);
    let targets = view.target_records();
    let filter = Some((&view.hsi_filter, &view.analysis.filter));
    if parts.cloud {
        record::log_cloud(
            rec,
            frame,
            &view.analysis.cloud_in_roi,
            &targets,
            &view.params,
            Some(&view.analysis.filter.kept),
        )?;
    } else if parts.blocks {
        record::log_obstacles(
            rec,
            frame,
            &view.analysis.cloud_in_roi,
            &targets,
            &view.params,
            Some(&view.analysis.filter.kept),
        )?;
    }
    all_sample_times.resize(targets.len(), Vec::new());
    for (target, sample_times) in targets.iter().zip(all_sample_times.iter_mut()) {
        if parts.blocks {
            record::log_blocks(rec, frame, target, &view.params)?;
        }
        if parts.plan {
            *sample_times = record::log_plan_over(rec, frame, target, &view.params, sample_times)?;
            record::log_contacts(rec, frame, &view.analysis.cloud_in_roi, target)?;
        }
        record::log_decision(rec, frame, &context, target, Some(view.cloud_facts), filter)?;
    }
    rec.reset_time();
    Ok(())
}

fn write_report_file(path: &Path, view: &View, at: &str) -> Result<(), FileError> {
    let failed = |message: String| FileError::new(path, message);
    if let Some(folder) = path.parent()
        && !folder.as_os_str().is_empty()
    {
        std::fs::create_dir_all(folder)
            .map_err(|e| failed(format!("cannot create the folder: {e}")))?;
    }
    let (rec, storage) = rerun::RecordingStreamBuilder::new("pushdrag")
        .recording_name(format!("bug report {} {at}", view.title))
        .memory()
        .map_err(|e| failed(e.to_string()))?;
    let outcomes = outcomes_of(view);
    let context = view.record_context(&outcomes);
    let targets = view.target_records();
    let logged = (|| -> Result<(), RecordError> {
        let first = targets.first().map(|t| (t.id, t.roi.target.center));
        record::send_blueprint(&rec, first)?;
        record::log_frame(
            &rec,
            &context,
            &FrameRecord {
                frame: None,
                cloud: Some(&view.analysis.cloud_in_roi),
                targets: &targets,
                filter: Some((&view.hsi_filter, &view.analysis.filter)),
            },
        )?;
        rec.log_static(
            "report",
            &rerun::TextDocument::from_markdown(report_markdown(view, at)),
        )?;
        rec.flush_blocking()?;
        Ok(())
    })();
    logged.map_err(|e| failed(e.to_string()))?;
    drop(rec);
    let bytes = storage
        .drain_as_bytes()
        .map_err(|e| failed(format!("cannot encode the recording: {e}")))?;
    write_atomically(path, &bytes)
}

/// The bug report's own document: where it came from, the app version, the parameters as
/// TOML, the filter, and every target's decision and outcome.
fn report_markdown(view: &View, at: &str) -> String {
    let mut text = format!(
        "# Bug report: {}\n\nWritten {at} by pushdrag {} (rerun {}).\n\n",
        view.title,
        env!("CARGO_PKG_VERSION"),
        "0.36.3"
    );
    if let Some(session) = &view.session {
        text.push_str(&format!(
            "Session `{}`, frame {} of {}.\n\n",
            session.file().display(),
            view.frame,
            view.frames.len()
        ));
    }
    text.push_str("## Parameters\n\n```toml\n");
    text.push_str(&view.params.to_toml_string());
    text.push_str("```\n\n## HSI filter\n\n```toml\n");
    text.push_str(&toml::to_string(&view.hsi_filter).unwrap_or_default());
    text.push_str("```\n\n## Targets\n\n");
    for (id, target) in &view.analysis.targets {
        text.push_str(&format!("### target {id}\n\n"));
        for summary in target.plan.stage_summaries() {
            text.push_str(&format!(
                "- stage {} ({}): **{}**: {}\n",
                summary.stage.number(),
                summary.layers,
                summary.strategy,
                summary.reason
            ));
        }
        let outcome = view.outcome(id);
        text.push_str(&format!("\nOutcome:\n\n{}\n", outcome_markdown(&outcome)));
    }
    text
}
