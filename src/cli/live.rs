//! `pushdrag live`: a running ROS 2 robot's frames planned as they arrive, through the
//! library's [`LiveSession`]. With `--json-lines`, no window: one line per planned frame, the
//! document `plan --cloud BAG --frame N --json` prints for the same messages, flushed per
//! line; SIGINT or SIGTERM ends it (exit 0), after saving the last `--buffer` seconds as a
//! ROS 2 bag when `--save-on-exit DIR` was given. What went wrong with a message or a frame is
//! a `live:` note on stderr; `--status-every S` adds a `live: status {json}` line every S s.

use super::input_args::InputArgs;
use super::plan_bag::FrameMessages;
use super::{CliError, ParamArgs, PlanArgs, effective_params};
use clap::Args;
use pushdrag::input::plan::{PlanRequest, TargetChoice, plan_frame};
use pushdrag::input::{OpenOptions, bag_input};
use pushdrag::live::dds::domain_id;
use pushdrag::live::{LiveSession, LiveSettings};
use pushdrag::model::Params;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// `pushdrag live`: where the robot is and how to show its frames.
#[derive(Debug, Args)]
pub struct LiveArgs {
    /// The ROS 2 domain (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, value_name = "N")]
    pub domain: Option<u16>,
    /// Read only the topics under this namespace (and /tf, /tf_static).
    #[arg(long, value_name = "NS")]
    pub namespace: Option<String>,
    /// The TF frame the RoI frame is fixed to, read as REP 103 (default base_link).
    #[arg(long, value_name = "FRAME")]
    pub roi_frame: Option<String>,
    /// How many seconds of messages the buffer keeps (saved by --save-on-exit).
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub buffer: f64,
    /// The most the buffer holds, in MiB.
    #[arg(long, value_name = "MB", default_value_t = 1024)]
    pub buffer_budget: usize,
    /// At SIGINT or SIGTERM, save the buffer as a ROS 2 bag folder DIR (which must not exist).
    #[arg(long, value_name = "DIR")]
    pub save_on_exit: Option<PathBuf>,
    /// Print the status (topics, rates, latency, buffer) as one `live: status {json}` line on
    /// stderr every SECONDS.
    #[arg(long, value_name = "SECONDS")]
    pub status_every: Option<f64>,
    /// No window: print each planned frame as one line of JSON (the `plan --json` document).
    #[arg(long)]
    pub json_lines: bool,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// How long the loop sleeps when nothing arrived.
const IDLE: Duration = Duration::from_millis(2);

/// The longest buffer: a day.
const MOST_BUFFER_SECONDS: f64 = 86_400.0;

pub(super) fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |since| {
            u64::try_from(since.as_nanos()).unwrap_or(u64::MAX)
        })
}

pub(super) fn note(text: &str) {
    eprintln!("live: {text}");
}

/// A number of seconds given for `flag`, within (0, most].
fn seconds(flag: &str, value: f64, most: f64) -> Result<Duration, CliError> {
    if value.is_finite() && value > 0.0 && value <= most {
        Ok(Duration::from_secs_f64(value))
    } else {
        Err(CliError::Text(format!(
            "{flag} {value}: give a number of seconds above 0, at most {most}"
        )))
    }
}

/// The settings the arguments give.
fn settings_of(args: &LiveArgs) -> Result<LiveSettings, CliError> {
    let buffer = seconds("--buffer", args.buffer, MOST_BUFFER_SECONDS)?;
    let budget = args
        .buffer_budget
        .checked_mul(1024 * 1024)
        .filter(|bytes| *bytes > 0)
        .ok_or_else(|| {
            CliError::Text(format!(
                "--buffer-budget {}: give a number of MiB above 0 that fits in memory",
                args.buffer_budget
            ))
        })?;
    Ok(LiveSettings {
        domain: domain_id(args.domain).map_err(|e| CliError::Text(e.to_string()))?,
        namespace: args.namespace.clone(),
        roi_frame: args.roi_frame.clone(),
        buffer,
        buffer_budget_bytes: budget,
    })
}

/// Where each planned frame goes: `live`'s standard output, or `node`'s topics.
pub(super) trait FrameSink {
    /// Frame `line` (the `plan --json` document on one line) and, when a `--frame-out` was
    /// given, its paths and markers; false ends the loop.
    fn planned(&mut self, line: &str, messages: &FrameMessages) -> Result<bool, CliError>;

    /// Called at every turn of the loop, between frames: the node answers its parameter
    /// services here (a change applies from the next frame on) and publishes its status.
    fn between_frames(&mut self, _params: &mut Params, _session: &LiveSession) {}

    /// What went wrong with a message or a frame: on stderr (`live: ...`); the node also
    /// logs it on `/rosout`.
    fn warn(&mut self, text: &str) {
        note(text);
    }
}

/// Plans the session's frames until `stop` is set (SIGINT, SIGTERM) or the sink says so;
/// returns how many were planned. `frame_out`: the TF frame the plan is also given in.
pub(super) fn plan_live_frames(
    session: &mut LiveSession,
    settings: &LiveSettings,
    mut params: Params,
    frame_out: Option<String>,
    status_every: Option<Duration>,
    stop: &AtomicBool,
    sink: &mut dyn FrameSink,
) -> Result<u64, CliError> {
    let label = PathBuf::from(format!("ros2:{}", settings.domain));
    let options = OpenOptions {
        roi_frame: settings.roi_frame.clone(),
        detection_tolerance: Some(Duration::from_millis(50)),
        ..OpenOptions::default()
    };
    let mut plan_args = PlanArgs {
        input: InputArgs {
            session: None,
            occupancy: None,
            cloud: Some(label.clone()),
            targets: Vec::new(),
            topic: None,
            roi_frame: settings.roi_frame.clone(),
            camera_info: None,
            detection_tolerance_ms: 50,
        },
        frame: 0,
        robustness: None,
        seed: 1,
        frame_out,
        path_mcap: None,
        params: ParamArgs {
            params: None,
            overrides: Vec::new(),
        },
        json: true,
    };
    let mut planned = 0u64;
    let mut next_status_ns = status_every.map(|_| now_ns());
    let mut messages = FrameMessages::default();
    while !stop.load(Ordering::SeqCst) {
        sink.between_frames(&mut params, session);
        let turn = session.turn(now_ns());
        for text in &turn.notes {
            sink.warn(text);
        }
        if let (Some(every), Some(due)) = (status_every, next_status_ns)
            && now_ns() >= due
        {
            print_status(session);
            next_status_ns = Some(due + u64::try_from(every.as_nanos()).unwrap_or(u64::MAX));
        }
        let Some(ready) = turn.ready else {
            if turn.idle {
                std::thread::sleep(IDLE);
            }
            continue;
        };
        let topic = ready.bag.cloud_topic.clone();
        let input = bag_input(ready.bag, &label, &options);
        plan_args.frame = ready.number;
        messages.paths.clear();
        messages.markers = None;
        let params = &params;
        let line = plan_frame(&PlanRequest {
            input: &input,
            frame: 0,
            targets: TargetChoice::Given(Vec::new()),
            hsi_filter: None,
            params,
            keep: &[],
            check_targets: true,
            require_kept: false,
            robustness: None,
        })
        .map_err(CliError::from)
        .and_then(|planned| {
            super::plan_bag::plan_bag(
                &plan_args,
                &input,
                planned,
                params,
                true,
                Some(&mut messages),
            )
        });
        match line {
            Ok(line) => {
                planned += 1;
                let go_on = sink.planned(&line, &messages);
                session.mark_planned(ready.received_ns, now_ns());
                if !go_on? {
                    break;
                }
            }
            Err(error) => {
                // A frame's bag is in memory: its errors name no file.
                let why = match error {
                    CliError::File(error) => error.message,
                    other => other.to_string(),
                };
                sink.warn(&format!(
                    "{}: frame {} (stamp {} ns): {why}",
                    topic, ready.number, ready.stamp_ns
                ))
            }
        }
    }
    if status_every.is_some() {
        print_status(session);
    }
    let status = session.status(now_ns());
    note(&format!(
        "{planned} frames planned, {} dropped (planning behind), {} messages received, {} refused",
        status.dropped, status.received, status.refused
    ));
    Ok(planned)
}

/// `live --json-lines`: each frame's line on standard output, flushed.
struct JsonLines<W: Write>(W);

impl<W: Write> FrameSink for JsonLines<W> {
    fn planned(&mut self, line: &str, _messages: &FrameMessages) -> Result<bool, CliError> {
        match write!(self.0, "{line}").and_then(|()| self.0.flush()) {
            Ok(()) => Ok(true),
            // A reader that stopped (`| head`) ends live, as it ends any command.
            Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
            Err(error) => Err(CliError::Output(error)),
        }
    }
}

/// SIGINT and SIGTERM set the flag returned.
pub(super) fn stop_on_signal(command: &str) -> Result<Arc<AtomicBool>, CliError> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .map_err(|e| CliError::Text(format!("{command}: cannot catch SIGINT/SIGTERM: {e}")))?;
    Ok(stop)
}

/// A `--status-every` given in seconds.
pub(super) fn status_period(every: Option<f64>) -> Result<Option<Duration>, CliError> {
    every
        .map(|every| seconds("--status-every", every, MOST_BUFFER_SECONDS))
        .transpose()
}

/// Runs `pushdrag live` until SIGINT or SIGTERM.
pub fn live_command(args: &LiveArgs) -> Result<String, CliError> {
    if !args.json_lines {
        return Err(CliError::Text(
            "live: the window is not there yet; give --json-lines".to_owned(),
        ));
    }
    let params = effective_params(&args.params)?;
    let settings = settings_of(args)?;
    let status_every = status_period(args.status_every)?;
    if let Some(dir) = &args.save_on_exit
        && dir.exists()
    {
        return Err(CliError::Text(format!(
            "--save-on-exit {}: already exists; a bag is saved only into a new folder",
            dir.display()
        )));
    }
    let stop = stop_on_signal("live")?;
    // Before RustDDS's threads start: a frame's buffers kept for the next.
    super::memory::keep_frame_buffers();
    let mut session = LiveSession::join(&settings).map_err(|e| CliError::Text(e.to_string()))?;
    let mut sink = JsonLines(std::io::stdout().lock());
    plan_live_frames(
        &mut session,
        &settings,
        params,
        None,
        status_every,
        &stop,
        &mut sink,
    )?;
    if let Some(dir) = &args.save_on_exit {
        let saved = session
            .ring()
            .save_rosbag2(0, dir)
            .map_err(|e| CliError::Text(e.to_string()))?;
        note(&format!(
            "saved the last {:.1} s ({} messages on {} topics, {} bytes) as a ROS 2 bag at {}",
            saved
                .span
                .map_or(0.0, |(first, last)| (last - first) as f64 / 1e9),
            saved.messages,
            saved.topics,
            saved.bytes,
            dir.display()
        ));
    }
    Ok(String::new())
}

/// One `live: status {json}` line on stderr.
fn print_status(session: &LiveSession) {
    match serde_json::to_string(&session.status(now_ns())) {
        Ok(json) => note(&format!("status {json}")),
        Err(error) => note(&format!("status cannot be written: {error}")),
    }
}
