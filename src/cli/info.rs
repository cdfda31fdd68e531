//! `pushdrag info`: what a point cloud file holds (docs/method.md section 11).

use pushdrag::formats::bag::Channels;
use pushdrag::formats::bag::OpenBag;
use pushdrag::formats::{FileError, Format};
use pushdrag::model::Cloud;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Serialize)]
struct Bounds {
    min: [f32; 3],
    max: [f32; 3],
}

#[derive(Serialize)]
struct CloudInfo {
    format: &'static str,
    encoding: String,
    fields: Vec<String>,
    width: u64,
    height: u64,
    points: usize,
    finite: usize,
    colour: bool,
    bounds: Option<Bounds>,
    #[serde(skip_serializing_if = "Option::is_none")]
    topic: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    topics: Option<Vec<TopicJson>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    frames: Option<Vec<FrameJson>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    images: Option<Vec<ImageJson>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tf: Option<TfJson>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cameras: Option<CamerasJson>,
}

/// A depth bag's cameras: each one's distortion model, and how colour goes with depth.
#[derive(Serialize)]
struct CamerasJson {
    depth_model: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    colour_model: Option<String>,
    /// `aligned`, `registered` or `none`.
    colour: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    colour_topic: Option<String>,
}

#[derive(Serialize)]
struct ImageJson {
    topic: String,
    encoding: String,
    width: u32,
    height: u32,
    depth: bool,
}

#[derive(Serialize)]
struct TfJson {
    /// Chains from each root, `base_link -> camera_link -> camera_color_optical_frame`.
    tree: String,
    links: Vec<TfLinkJson>,
}

#[derive(Serialize)]
struct TfLinkJson {
    parent: String,
    child: String,
    #[serde(rename = "static")]
    is_static: bool,
}

#[derive(Serialize)]
struct TopicJson {
    topic: String,
    schema: String,
    encoding: String,
    messages: u64,
}

#[derive(Serialize)]
struct FrameJson {
    points: usize,
    finite: usize,
    width: u32,
    height: u32,
    frame_id: String,
    log_time_ns: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    stamp_ns: Option<u64>,
    detections: usize,
}

fn bounds_of(cloud: &Cloud) -> Option<Bounds> {
    cloud.bounds().map(|(min, max)| Bounds { min, max })
}

fn describe(path: &Path, chosen: &Channels) -> Result<CloudInfo, FileError> {
    let file = match pushdrag::input::read_cloud_file_with(path, chosen)? {
        pushdrag::input::CloudContents::Bag(bag) => return describe_bag(*bag),
        pushdrag::input::CloudContents::Cloud(file) => file,
    };
    let (width, height) = file.cloud.dimensions();
    Ok(CloudInfo {
        format: file.format.as_str(),
        encoding: file.encoding,
        fields: file.fields,
        width,
        height,
        points: file.cloud.len(),
        finite: file.cloud.finite_count(),
        colour: file.cloud.colours.is_some(),
        bounds: bounds_of(&file.cloud),
        topic: None,
        topics: None,
        frames: None,
        images: None,
        tf: None,
        cameras: None,
    })
}

/// What `info` keeps of one decoded frame.
struct FrameFacts {
    json: FrameJson,
    bounds: Option<([f32; 3], [f32; 3])>,
    fields: Vec<String>,
    colour: bool,
}

impl FrameFacts {
    fn of(frame: &pushdrag::formats::bag::FrameSummary) -> FrameFacts {
        let cloud = &frame.cloud;
        FrameFacts {
            json: FrameJson {
                points: cloud.points,
                finite: cloud.finite,
                width: cloud.width,
                height: cloud.height,
                frame_id: cloud.frame_id.clone(),
                log_time_ns: frame.log_time_ns,
                stamp_ns: Some(cloud.stamp_ns),
                detections: frame.detections,
            },
            bounds: cloud.bounds,
            fields: cloud.fields.clone(),
            colour: cloud.colour,
        }
    }
}

/// A bag's table and every frame's size and bounds.
fn describe_bag(bag: OpenBag) -> Result<CloudInfo, FileError> {
    use pushdrag::formats::bag::container::Container;
    let encoding = bag
        .topics
        .iter()
        .find(|t| t.topic == bag.cloud_topic)
        .map_or_else(String::new, |t| t.encoding.clone());
    // Each frame counted in turn (its points not kept), the frames shared out between the
    // cores: each worker takes the next frame not yet taken, so that a worker the machine
    // slows down takes fewer.
    let count = bag.frames().len();
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 4)
        .min(count.max(1));
    let next_frame = AtomicUsize::new(0);
    type Described = Result<Vec<(usize, FrameFacts)>, (usize, FileError)>;
    let described: Vec<Described> = std::thread::scope(|scope| {
        let (bag, next_frame) = (&bag, &next_frame);
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(move || {
                    let mut buffer = Vec::new();
                    let mut facts = Vec::new();
                    loop {
                        let number = next_frame.fetch_add(1, Ordering::Relaxed);
                        if number >= count {
                            return Ok(facts);
                        }
                        match bag.frame_summary(number, &mut buffer) {
                            Ok(summary) => facts.push((number, FrameFacts::of(&summary))),
                            Err(error) => {
                                // The others stop at their next frame.
                                next_frame.store(count, Ordering::Relaxed);
                                return Err((number, error));
                            }
                        }
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|handle| {
                handle.join().unwrap_or_else(|_| {
                    Err((
                        0,
                        FileError::new(bag.path(), "a frame reader stopped unexpectedly"),
                    ))
                })
            })
            .collect()
    });
    // The first bad frame is named, whichever worker found it: every frame before it was
    // taken before it, and counted whole.
    let mut facts: Vec<(usize, FrameFacts)> = Vec::with_capacity(count);
    let mut first_error: Option<(usize, FileError)> = None;
    for worker in described {
        match worker {
            Ok(found) => facts.extend(found),
            Err((number, error)) => {
                if first_error
                    .as_ref()
                    .is_none_or(|(first, _)| number < *first)
                {
                    first_error = Some((number, error));
                }
            }
        }
    }
    if let Some((_, error)) = first_error {
        return Err(error);
    }
    facts.sort_by_key(|(number, _)| *number);
    let mut all_min = [f32::INFINITY; 3];
    let mut all_max = [f32::NEG_INFINITY; 3];
    for (min, max) in facts.iter().filter_map(|(_, f)| f.bounds) {
        for axis in 0..3 {
            all_min[axis] = all_min[axis].min(min[axis]);
            all_max[axis] = all_max[axis].max(max[axis]);
        }
    }
    let first = facts.first().map(|(_, f)| (f.fields.clone(), f.colour));
    let frames: Vec<FrameJson> = facts.into_iter().map(|(_, f)| f.json).collect();
    let images = bag
        .images
        .iter()
        .map(|image| ImageJson {
            topic: image.topic.clone(),
            encoding: image.encoding.clone(),
            width: image.width,
            height: image.height,
            depth: image.depth,
        })
        .collect();
    let tf = (!bag.tf.is_empty()).then(|| TfJson {
        tree: bag.tf.tree_text(),
        links: bag
            .tf
            .links()
            .into_iter()
            .map(|(parent, child, is_static)| TfLinkJson {
                parent,
                child,
                is_static,
            })
            .collect(),
    });
    let cameras = bag.cameras.as_ref().map(|cameras| CamerasJson {
        depth_model: cameras.depth_model.clone(),
        colour_model: cameras.colour_model.clone(),
        colour: cameras.colour.as_str(),
        colour_topic: cameras.colour.topic().map(str::to_owned),
    });
    Ok(CloudInfo {
        cameras,
        format: match bag.container() {
            Container::Mcap => Format::Mcap.as_str(),
            other => other.as_str(),
        },
        encoding,
        fields: first
            .as_ref()
            .map(|(fields, _)| fields.clone())
            .unwrap_or_default(),
        width: frames.first().map_or(0, |f| u64::from(f.width)),
        height: frames.first().map_or(0, |f| u64::from(f.height)),
        points: frames.iter().map(|f| f.points).sum(),
        finite: frames.iter().map(|f| f.finite).sum(),
        colour: first.is_some_and(|(_, colour)| colour),
        bounds: (all_min[0] <= all_max[0]).then_some(Bounds {
            min: all_min,
            max: all_max,
        }),
        topic: Some(bag.cloud_topic.clone()),
        topics: Some(
            bag.topics
                .iter()
                .map(|t| TopicJson {
                    topic: t.topic.clone(),
                    schema: t.schema.clone(),
                    encoding: t.encoding.clone(),
                    messages: t.messages,
                })
                .collect(),
        ),
        frames: Some(frames),
        images: Some(images),
        tf,
    })
}

/// The `info` output for `path`: JSON, or a readable summary.
pub fn info(path: &Path, chosen: &Channels, json: bool) -> Result<String, FileError> {
    let info = describe(path, chosen)?;
    if json {
        let mut text = serde_json::to_string_pretty(&info)
            .map_err(|error| FileError::new(path, error.to_string()))?;
        text.push('\n');
        return Ok(text);
    }
    let mut text = String::new();
    let _ = writeln!(text, "{}", path.display());
    let _ = writeln!(text, "  format:   {} ({})", info.format, info.encoding);
    let _ = writeln!(text, "  fields:   {}", info.fields.join(", "));
    let _ = writeln!(
        text,
        "  points:   {} ({} finite), {} x {}{}",
        info.points,
        info.finite,
        info.width,
        info.height,
        if info.height > 1 { ", organized" } else { "" }
    );
    let _ = writeln!(
        text,
        "  colour:   {}",
        if info.colour { "yes" } else { "no" }
    );
    match &info.bounds {
        Some(bounds) => {
            let _ = writeln!(
                text,
                "  bounds:   x {:.3}..{:.3}  y {:.3}..{:.3}  z {:.3}..{:.3}",
                bounds.min[0],
                bounds.max[0],
                bounds.min[1],
                bounds.max[1],
                bounds.min[2],
                bounds.max[2]
            );
        }
        None => {
            let _ = writeln!(text, "  bounds:   none (no finite point)");
        }
    }
    if let Some(topics) = &info.topics {
        let _ = writeln!(text, "  topics:");
        for topic in topics {
            let chosen = if info.topic.as_deref() == Some(&topic.topic) {
                "  <- frames"
            } else {
                ""
            };
            let _ = writeln!(
                text,
                "    {:<32} {:<36} {:<6} {:>6} messages{chosen}",
                topic.topic, topic.schema, topic.encoding, topic.messages
            );
        }
    }
    if let Some(images) = info.images.as_ref().filter(|images| !images.is_empty()) {
        let _ = writeln!(text, "  images:");
        for image in images {
            let _ = writeln!(
                text,
                "    {:<56} {:<28} {} x {}{}",
                image.topic,
                image.encoding,
                image.width,
                image.height,
                if image.depth { "  depth" } else { "" }
            );
        }
    }
    if let Some(tf) = &info.tf {
        let dynamic: Vec<String> = tf
            .links
            .iter()
            .filter(|link| !link.is_static)
            .map(|link| format!("{} -> {}", link.parent, link.child))
            .collect();
        let _ = writeln!(text, "  tf:       {}", tf.tree);
        if !dynamic.is_empty() {
            let _ = writeln!(text, "            moving on /tf: {}", dynamic.join(", "));
        }
    }
    if let Some(cameras) = &info.cameras {
        let _ = writeln!(text, "  cameras:  depth {}", cameras.depth_model);
        let colour_model = cameras
            .colour_model
            .as_ref()
            .map_or_else(String::new, |model| format!(", colour camera {model}"));
        let _ = match &cameras.colour_topic {
            Some(topic) => writeln!(
                text,
                "            colour {} from {topic}{colour_model}",
                cameras.colour
            ),
            None => writeln!(text, "            colour none"),
        };
    }
    if let Some(frames) = &info.frames {
        let _ = writeln!(text, "  frames:   {}", frames.len());
        for (index, frame) in frames.iter().enumerate() {
            let _ = writeln!(
                text,
                "    {index:>4}: stamp {} ns, {} points ({} finite), {} x {}, frame_id {}, log \
                 time {} ns, {} detections",
                frame
                    .stamp_ns
                    .map_or_else(|| "-".to_owned(), |s| s.to_string()),
                frame.points,
                frame.finite,
                frame.width,
                frame.height,
                frame.frame_id,
                frame.log_time_ns,
                frame.detections
            );
        }
    }
    Ok(text)
}
