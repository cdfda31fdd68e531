//! Live without DDS: the real D435 bags of `../shared/data/realsense_ros/` (848 x 480; raw
//! `rgb8` + `16UC1` in `d435_drag_mcap`, JPEG + compressedDepth PNG in `d435_single_db3`)
//! fed message by message into the frame source and the ring, as a live session feeds them;
//! each frame assembled (its one-frame bag) and planned as `pushdrag live` plans it; and the
//! ring's cost of holding a second of each stream; and what `pushdrag node` adds to a frame
//! (its paths and MarkerArray encoded, a parameter request answered). Needs `PUSHDRAG_INTEROP_DATA` (the shared
//! data folder); without it, says so and measures nothing.
//!
//! `cargo bench --no-default-features --features live --bench live`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pushdrag::input::plan::{PlanRequest, TargetChoice, plan_frame};
use pushdrag::input::{OpenOptions, bag_input};
use pushdrag::live::{LiveFrames, LiveMessage, MessageKind, MessageRing, TopicQos};
use pushdrag::model::Params;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// One bag's messages, in their order, as the graph would send them.
struct Stream {
    name: &'static str,
    messages: Vec<LiveMessage>,
    /// The frames (depth messages) among them.
    frames: usize,
}

fn live_message(topic: &str, schema: &str, data: Vec<u8>, received_ns: u64) -> Option<LiveMessage> {
    let kind = MessageKind::of(schema)?;
    Some(LiveMessage {
        topic: topic.to_owned(),
        schema: schema.to_owned(),
        data: data.into(),
        received_ns,
        qos: TopicQos::of(topic, kind),
    })
}

fn data_folder() -> Option<PathBuf> {
    std::env::var_os("PUSHDRAG_INTEROP_DATA").map(|data| Path::new(&data).join("realsense_ros"))
}

fn counted(name: &'static str, messages: Vec<LiveMessage>) -> Stream {
    let frames = messages
        .iter()
        .filter(|m| m.topic.contains("depth") && !m.topic.ends_with("camera_info"))
        .count();
    Stream {
        name,
        messages,
        frames,
    }
}

/// The raw-image bag (MCAP).
fn raw_stream(folder: &Path) -> Stream {
    let bytes = std::fs::read(folder.join("d435_drag_mcap/d435_drag_mcap.mcap"))
        .expect("the raw-image bag");
    let messages = mcap::MessageStream::new(&bytes)
        .expect("an MCAP")
        .map(|m| m.expect("a message"))
        .filter_map(|m| {
            let schema = m.channel.schema.as_ref().map(|s| s.name.clone())?;
            live_message(&m.channel.topic, &schema, m.data.into_owned(), m.log_time)
        })
        .collect();
    counted("raw_rgb8_16uc1", messages)
}

/// The compressed bag (sqlite3).
fn compressed_stream(folder: &Path) -> Stream {
    let db = rusqlite::Connection::open(folder.join("d435_single_db3/d435_single_db3.db3"))
        .expect("the compressed bag");
    let mut query = db
        .prepare(
            "SELECT topics.name, topics.type, messages.data, messages.timestamp FROM messages \
             JOIN topics ON topics.id = messages.topic_id ORDER BY messages.timestamp",
        )
        .expect("a query");
    let rows = query
        .query_map([], |row| {
            Ok((
                row.get::<_, String>(0)?,
                row.get::<_, String>(1)?,
                row.get::<_, Vec<u8>>(2)?,
                row.get::<_, i64>(3)?,
            ))
        })
        .expect("rows");
    let messages = rows
        .map(|row| row.expect("a row"))
        .filter_map(|(topic, schema, data, at)| {
            live_message(&topic, &schema, data, u64::try_from(at).unwrap_or(0))
        })
        .collect();
    counted("jpeg_compressed_depth", messages)
}

/// A ready frame planned as `pushdrag live` plans it (its detections as the targets).
fn plan_ready(
    ready: pushdrag::live::ReadyFrame,
    label: &Path,
    params: &Params,
    options: &OpenOptions,
) -> Result<pushdrag::input::PlannedFrame, pushdrag::formats::FileError> {
    let input = bag_input(ready.bag, label, options);
    plan_frame(&PlanRequest {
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
}

/// Every frame of the stream assembled and planned; how many were planned.
fn assemble_and_plan(stream: &Stream, params: &Params, options: &OpenOptions) -> usize {
    let mut frames = LiveFrames::new();
    let mut ring = MessageRing::new(Duration::from_secs(60), usize::MAX);
    let label = Path::new("ros2:0");
    let mut planned = 0;
    let last_ns = stream.messages.last().map_or(0, |m| m.received_ns);
    let mut try_plan = |frames: &mut LiveFrames, now_ns: u64| {
        while let Some(ready) = frames.next_ready(now_ns) {
            if plan_ready(ready, label, params, options).is_ok() {
                planned += 1;
            }
        }
    };
    for message in &stream.messages {
        ring.push(message);
        frames.push(message.clone());
        try_plan(&mut frames, message.received_ns);
    }
    try_plan(&mut frames, last_ns + 1_000_000_000);
    black_box(ring.held_bytes());
    planned
}

fn live(c: &mut Criterion) {
    let Some(folder) = data_folder() else {
        eprintln!(
            "live bench: set PUSHDRAG_INTEROP_DATA to the shared data folder; nothing measured"
        );
        return;
    };
    let params = Params::default();
    let options = OpenOptions {
        detection_tolerance: Some(Duration::from_millis(50)),
        ..OpenOptions::default()
    };
    let streams = [raw_stream(&folder), compressed_stream(&folder)];
    let mut group = c.benchmark_group("live_frame_assembled_and_planned");
    group.sample_size(10);
    for stream in &streams {
        assert_eq!(
            assemble_and_plan(stream, &params, &options),
            stream.frames,
            "{}: every frame planned",
            stream.name
        );
        group.throughput(Throughput::Elements(stream.frames as u64));
        group.bench_function(stream.name, |b| {
            b.iter(|| assemble_and_plan(black_box(stream), &params, &options))
        });
    }
    group.finish();

    // The ring: a second of each stream at 30 frames a second (its frames repeated), pushed.
    let mut group = c.benchmark_group("live_ring_one_second_at_30_hz");
    for stream in &streams {
        let per_frame: usize =
            stream.messages.iter().map(|m| m.data.len()).sum::<usize>() / stream.frames.max(1);
        let second: Vec<LiveMessage> = (0..30usize.div_ceil(stream.frames.max(1)))
            .flat_map(|lap| {
                stream.messages.iter().map(move |m| LiveMessage {
                    received_ns: m.received_ns + lap as u64 * 100_000_000,
                    ..m.clone()
                })
            })
            .collect();
        let bytes: usize = second.iter().map(|m| m.data.len()).sum();
        eprintln!(
            "live bench: {}: {} bytes a frame, {:.1} MB a second at 30 Hz, {:.1} s in the \
             default 1 GiB buffer",
            stream.name,
            per_frame,
            per_frame as f64 * 30.0 / 1e6,
            (1u64 << 30) as f64 / (per_frame as f64 * 30.0)
        );
        group.throughput(Throughput::Bytes(bytes as u64));
        group.bench_function(stream.name, |b| {
            b.iter(|| {
                let mut ring = MessageRing::new(Duration::from_secs(60), usize::MAX);
                for message in &second {
                    ring.push(message);
                }
                ring.held_bytes()
            })
        });
    }
    group.finish();
}

/// The first frame of the stream planned with a target (its detections with it).
fn first_planned(
    stream: &Stream,
    params: &Params,
    options: &OpenOptions,
) -> Option<pushdrag::input::PlannedFrame> {
    let mut frames = LiveFrames::new();
    let last_ns = stream.messages.last().map_or(0, |m| m.received_ns);
    let times = stream
        .messages
        .iter()
        .map(|m| (Some(m), m.received_ns))
        .chain([(None, last_ns + 1_000_000_000)]);
    for (message, now_ns) in times {
        if let Some(message) = message {
            frames.push(message.clone());
        }
        while let Some(ready) = frames.next_ready(now_ns) {
            if let Ok(planned) = plan_ready(ready, Path::new("ros2:0"), params, options)
                && !planned.analysis.targets.is_empty()
            {
                return Some(planned);
            }
        }
    }
    None
}

/// What `pushdrag node` does for a frame beyond what `live` does: each target's path and
/// the frame's MarkerArray encoded, and one parameter request answered between frames.
fn node_outputs(c: &mut Criterion) {
    use pushdrag::formats::bag::path_writer::{PathToWrite, encode_path};
    use pushdrag::formats::node_msgs::markers::{
        FrameMarkers, encode_marker_array, target_markers,
    };
    use pushdrag::formats::node_msgs::parameters::{Parameter, ParameterRequest, ParameterValue};
    let Some(folder) = data_folder() else {
        return;
    };
    let params = Params::default();
    let options = OpenOptions {
        detection_tolerance: Some(Duration::from_millis(50)),
        ..OpenOptions::default()
    };
    let planned =
        first_planned(&raw_stream(&folder), &params, &options).expect("a frame with a target");
    let out_from_roi = nalgebra::Isometry3::identity();
    let mut group = c.benchmark_group("node_outputs_of_a_frame");
    group.bench_function("paths_and_markers", |b| {
        b.iter(|| {
            let targets: Vec<_> = planned
                .analysis
                .targets
                .iter()
                .map(|(id, target)| target_markers(id, target, &out_from_roi, &params))
                .collect();
            let markers = encode_marker_array(&FrameMarkers {
                frame_id: "base_link",
                stamp_ns: 1,
                orientation: [0.0, 0.0, 0.0, 1.0],
                targets: &targets,
            });
            let paths: Vec<Vec<u8>> = targets
                .iter()
                .map(|target| {
                    let poses: Vec<(u64, [f64; 3])> = target.path.iter().map(|p| (1, *p)).collect();
                    encode_path(&PathToWrite {
                        topic: "",
                        frame_id: "base_link",
                        stamp_ns: 1,
                        poses: &poses,
                    })
                })
                .collect();
            black_box((markers, paths))
        })
    });
    group.bench_function("set_parameters_answered", |b| {
        let request = ParameterRequest::Set {
            parameters: vec![Parameter {
                name: "t_h".to_owned(),
                value: ParameterValue::Integer(6),
            }],
        };
        b.iter(|| {
            let mut node_params = params.clone();
            black_box(pushdrag::live::node_params::answer(&mut node_params, &request).changed)
        })
    });
    group.finish();
}

criterion_group!(benches, live, node_outputs);
criterion_main!(benches);
