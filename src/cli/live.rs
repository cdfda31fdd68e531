//! `pushdrag live`: a running ROS 2 robot's frames planned as they arrive. With
//! `--json-lines`, no window: one line per planned frame, the document `plan --cloud BAG
//! --frame N --json` prints for the same messages, flushed per line; SIGINT or SIGTERM ends it
//! (exit 0). What went wrong with a message or a frame is a `live:` note on stderr.

use super::input_args::InputArgs;
use super::{CliError, ParamArgs, PlanArgs, effective_params};
use clap::Args;
use pushdrag::input::plan::{PlanRequest, TargetChoice, plan_frame};
use pushdrag::input::{OpenOptions, bag_input};
use pushdrag::live::dds::{Graph, domain_id};
use pushdrag::live::{LiveFrames, LiveMessage};
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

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
    /// No window: print each planned frame as one line of JSON (the `plan --json` document).
    #[arg(long)]
    pub json_lines: bool,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// How often discovery is asked for new topics.
const DISCOVERY_EVERY: Duration = Duration::from_millis(100);

/// How long the loop sleeps when nothing arrived.
const IDLE: Duration = Duration::from_millis(2);

/// The most messages taken from one topic per turn.
const TAKE_PER_TOPIC: usize = 16;

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |since| {
            u64::try_from(since.as_nanos()).unwrap_or(u64::MAX)
        })
}

fn note(text: &str) {
    eprintln!("live: {text}");
}

/// Runs `pushdrag live` until SIGINT or SIGTERM.
pub fn live_command(args: &LiveArgs) -> Result<String, CliError> {
    if !args.json_lines {
        return Err(CliError::Text(
            "live: the window is not there yet; give --json-lines".to_owned(),
        ));
    }
    let params = effective_params(&args.params)?;
    let domain = domain_id(args.domain).map_err(|e| CliError::Text(e.to_string()))?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .map_err(|e| CliError::Text(format!("live: cannot catch SIGINT/SIGTERM: {e}")))?;
    let mut graph = Graph::join(domain, args.namespace.as_deref())
        .map_err(|e| CliError::Text(e.to_string()))?;
    let label = PathBuf::from(format!("ros2:{domain}"));
    let options = OpenOptions {
        roi_frame: args.roi_frame.clone(),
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
            roi_frame: args.roi_frame.clone(),
            camera_info: None,
            detection_tolerance_ms: 50,
        },
        frame: 0,
        robustness: None,
        seed: 1,
        frame_out: None,
        path_mcap: None,
        params: ParamArgs {
            params: None,
            overrides: Vec::new(),
        },
        json: true,
    };
    let mut frames = LiveFrames::new();
    let mut arrived: Vec<LiveMessage> = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    let mut planned = 0u64;
    let mut last_discovery: Option<Instant> = None;
    let mut stdout = std::io::stdout().lock();
    while !stop.load(Ordering::SeqCst) {
        if last_discovery.is_none_or(|at| at.elapsed() >= DISCOVERY_EVERY) {
            last_discovery = Some(Instant::now());
            match graph.discover() {
                Ok(found) => {
                    for topic in found {
                        frames.found_topic(&topic.topic, &topic.schema, now_ns());
                    }
                }
                Err(error) => note(&error.to_string()),
            }
        }
        graph.take(TAKE_PER_TOPIC, now_ns(), &mut arrived, &mut notes);
        let idle = arrived.is_empty();
        for message in arrived.drain(..) {
            frames.push(message);
        }
        let ready = frames.next_ready(now_ns());
        notes.extend(frames.take_notes());
        for text in notes.drain(..) {
            note(&text);
        }
        let Some(ready) = ready else {
            if idle {
                std::thread::sleep(IDLE);
            }
            continue;
        };
        let topic = ready.bag.cloud_topic.clone();
        let input = bag_input(ready.bag, &label, &options);
        plan_args.frame = ready.number;
        let line = plan_frame(&PlanRequest {
            input: &input,
            frame: 0,
            targets: TargetChoice::Given(Vec::new()),
            hsi_filter: None,
            params: &params,
            keep: &[],
            check_targets: true,
            require_kept: false,
            robustness: None,
        })
        .map_err(CliError::from)
        .and_then(|planned| super::plan_bag::plan_bag(&plan_args, &input, planned, &params, true));
        match line {
            Ok(line) => {
                planned += 1;
                let written = write!(stdout, "{line}").and_then(|()| stdout.flush());
                match written {
                    Ok(()) => {}
                    // A reader that stopped (`| head`) ends live, as it ends any command.
                    Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => break,
                    Err(error) => return Err(CliError::Output(error)),
                }
            }
            Err(error) => {
                // A frame's bag is in memory: its errors name no file.
                let why = match error {
                    CliError::File(error) => error.message,
                    other => other.to_string(),
                };
                note(&format!(
                    "{}: frame {} (stamp {} ns): {why}",
                    topic, ready.number, ready.stamp_ns
                ))
            }
        }
    }
    let counts = frames.counts;
    note(&format!(
        "{planned} frames planned, {} dropped (planning behind), {} messages received, {} refused",
        counts.dropped, counts.messages, counts.refused
    ));
    Ok(String::new())
}
