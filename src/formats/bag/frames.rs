//! A bag's frames, from any container: each PointCloud2 message of the chosen topic, or each
//! depth image (raw or compressed) deprojected with the camera_info of its stamp and coloured
//! by the colour image of its stamp (nearest within 20 ms); the detections of the same stamp;
//! `/tf_static` and `/tf` in a TF buffer. One pass over the messages: clouds and transforms
//! are decoded as they come, image messages are kept and decoded once their topic is chosen.

use super::camera_info::{CameraInfo, decode_camera_info};
use super::container::{self, Container, bag_parts, for_each_message_in_bytes};
use super::image::{ImageMessage, decode_compressed_image, decode_image};
use super::records::ChannelInfo;
use super::tf_message::decode_tf_message;
use super::{
    Bag, Detection, Frame, ImageTopic, TopicInfo, decode_detection3d_array, decode_point_cloud2,
    topics_text,
};
use crate::formats::{FileError, FormatError};
use crate::perception::deproject::deproject_into;
use crate::perception::extrinsics::transform_cloud_in_place;
use crate::perception::tf::TfBuffer;
use nalgebra::Isometry3;
use std::collections::BTreeMap;
use std::path::Path;

/// Where a frame's points go: `target_from_sensor` for data in the sensor frame `frame_id`
/// at `stamp_ns`, given the bag's TF buffer (complete by the time frames are made).
pub type Placer<'p> = dyn Fn(&TfBuffer, &str, u64) -> Result<Isometry3<f64>, String> + 'p;

/// Messages of another topic go with a frame when their stamps are this close.
pub const MATCH_WINDOW_NS: u64 = 20_000_000;

/// What a channel carries, by its type (ROS 1 `pkg/Type` or ROS 2 `pkg/msg/Type`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    PointCloud2,
    Image,
    CompressedImage,
    CameraInfo,
    Tf,
    Detections,
    Other,
}

fn kind_of(schema: &str) -> Kind {
    match schema.replacen("/msg/", "/", 1).as_str() {
        "sensor_msgs/PointCloud2" => Kind::PointCloud2,
        "sensor_msgs/Image" => Kind::Image,
        "sensor_msgs/CompressedImage" => Kind::CompressedImage,
        "sensor_msgs/CameraInfo" => Kind::CameraInfo,
        "tf2_msgs/TFMessage" => Kind::Tf,
        "vision_msgs/Detection3DArray" => Kind::Detections,
        _ => Kind::Other,
    }
}

/// A depth topic, by its name (`.../depth/...`, `.../aligned_depth_to_color/...`).
fn is_depth_topic(topic: &str) -> bool {
    topic.to_ascii_lowercase().contains("depth")
}

/// A frame id as TF keys it: without a leading `/` (ROS 1 bags often have one).
pub fn tf_frame(frame_id: &str) -> &str {
    frame_id.trim_start_matches('/')
}

/// A message kept for after the pass.
struct Kept {
    log_time: u64,
    data: Vec<u8>,
}

/// What the pass over the messages gathers.
#[derive(Default)]
struct Gathered {
    counts: BTreeMap<u32, u64>,
    clouds: BTreeMap<u32, Vec<Frame>>,
    kept: BTreeMap<u32, Vec<Kept>>,
    tf: TfBuffer,
}

impl Gathered {
    fn visit(
        &mut self,
        key: u32,
        channel: &ChannelInfo,
        log_time: u64,
        data: &[u8],
        wanted: Option<&str>,
    ) -> Result<(), FormatError> {
        let index = *self.counts.get(&key).unwrap_or(&0);
        *self.counts.entry(key).or_default() += 1;
        let kind = kind_of(&channel.schema);
        let cdr = channel.encoding == "cdr";
        let readable = cdr || channel.encoding == "ros1";
        let fail = |error: &dyn std::fmt::Display| {
            FormatError::new(format!("topic {}: message {index}: {error}", channel.topic))
        };
        match kind {
            Kind::PointCloud2 if wanted.is_none_or(|w| w == channel.topic) => {
                if !readable {
                    return Err(FormatError::new(format!(
                        "topic {}: message encoding `{}` is neither cdr nor ros1",
                        channel.topic, channel.encoding
                    )));
                }
                let decoded = decode_point_cloud2(data, cdr).map_err(|e| fail(&e))?;
                self.clouds.entry(key).or_default().push(Frame {
                    cloud: decoded.cloud,
                    width: decoded.width,
                    height: decoded.height,
                    fields: decoded.fields,
                    log_time_ns: log_time,
                    detections: Vec::new(),
                    intrinsics: None,
                    placed: None,
                });
            }
            Kind::Tf if readable => {
                let is_static = channel.topic.ends_with("tf_static");
                for transform in decode_tf_message(data, cdr).map_err(|e| fail(&e))? {
                    let parent = tf_frame(&transform.parent);
                    let child = tf_frame(&transform.child);
                    if is_static {
                        self.tf
                            .add_static(parent, child, transform.parent_from_child);
                    } else {
                        self.tf.add_sample(
                            parent,
                            child,
                            transform.stamp_ns,
                            transform.parent_from_child,
                        );
                    }
                }
            }
            Kind::Image | Kind::CompressedImage | Kind::CameraInfo if readable => {
                self.kept.entry(key).or_default().push(Kept {
                    log_time,
                    data: data.to_vec(),
                });
            }
            Kind::Detections if cdr => {
                self.kept.entry(key).or_default().push(Kept {
                    log_time,
                    data: data.to_vec(),
                });
            }
            _ => {}
        }
        Ok(())
    }
}

/// Reads a bag held in memory (an MCAP or ROS 1 file's bytes): every frame of `topic`
/// (default: the only PointCloud2 topic, else the depth image topic).
pub fn read_bag(bytes: &[u8], topic: Option<&str>) -> Result<Bag, FormatError> {
    let container = Container::detect(Path::new(""), bytes)
        .filter(|c| *c != Container::Sqlite)
        .ok_or_else(|| FormatError::new("not an MCAP file: no MCAP magic at the start"))?;
    let mut gathered = Gathered::default();
    let channels =
        for_each_message_in_bytes(container, bytes, &mut |key, channel, log_time, data| {
            gathered.visit(key, channel, log_time, data, topic)
        })?;
    finish(container, gathered, &channels, topic, None)
}

/// Reads the bag at `path` (a ROS 2 bag folder, an `.mcap`, a `.db3` or a ROS 1 `.bag`),
/// its frames in their sensor frames.
pub fn read_bag_at(path: &Path, topic: Option<&str>) -> Result<Bag, FileError> {
    read_bag_placed(path, topic, None)
}

/// [`read_bag_at`], each frame's points moved by what `place` says as they are made (a depth
/// image is deprojected straight into the target frame).
pub fn read_bag_placed(
    path: &Path,
    topic: Option<&str>,
    place: Option<&Placer<'_>>,
) -> Result<Bag, FileError> {
    let parts = bag_parts(path)?
        .ok_or_else(|| FileError::new(path, "not a bag (MCAP, sqlite3 or ROS 1)"))?;
    let container = parts.first().map_or(Container::Mcap, |part| part.container);
    let mut gathered = Gathered::default();
    let channels = container::for_each_message(&parts, &mut |key, channel, log_time, data| {
        gathered
            .visit(key, channel, log_time, data, topic)
            .map_err(|error| error.in_file(path))
    })?;
    finish(container, gathered, &channels, topic, place).map_err(|error| error.in_file(path))
}

/// The channel the frames come from, and whether it holds depth images.
fn frame_channel(
    channels: &BTreeMap<u32, ChannelInfo>,
    topics: &[TopicInfo],
    topic: Option<&str>,
) -> Result<(u32, bool), FormatError> {
    let is_image =
        |c: &ChannelInfo| matches!(kind_of(&c.schema), Kind::Image | Kind::CompressedImage);
    if let Some(wanted) = topic {
        let (&key, found) = channels
            .iter()
            .find(|(_, c)| c.topic == wanted)
            .ok_or_else(|| {
                FormatError::new(format!(
                    "no topic {wanted}; the bag has {}",
                    topics_text(topics)
                ))
            })?;
        return match kind_of(&found.schema) {
            Kind::PointCloud2 => Ok((key, false)),
            Kind::Image | Kind::CompressedImage => Ok((key, true)),
            _ => Err(FormatError::new(format!(
                "topic {wanted} is {}, not sensor_msgs/PointCloud2 or a depth image",
                found.schema
            ))),
        };
    }
    let of_kind = |wanted: &dyn Fn(&ChannelInfo) -> bool| -> Vec<u32> {
        channels
            .iter()
            .filter(|(_, c)| wanted(c))
            .map(|(&key, _)| key)
            .collect()
    };
    let names = |keys: &[u32]| {
        keys.iter()
            .filter_map(|key| channels.get(key))
            .map(|c| c.topic.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let clouds = of_kind(&|c| kind_of(&c.schema) == Kind::PointCloud2);
    match clouds[..] {
        [only] => return Ok((only, false)),
        [] => {}
        _ => {
            return Err(FormatError::new(format!(
                "several PointCloud2 topics ({}): choose one with --topic",
                names(&clouds)
            )));
        }
    }
    let depths = of_kind(&|c| is_image(c) && is_depth_topic(&c.topic));
    let aligned: Vec<u32> = depths
        .iter()
        .copied()
        .filter(|key| {
            channels
                .get(key)
                .is_some_and(|c| c.topic.contains("aligned_depth"))
        })
        .collect();
    match (&depths[..], &aligned[..]) {
        ([only], _) | (_, [only]) => Ok((*only, true)),
        ([], _) => Err(FormatError::new(format!(
            "no sensor_msgs/PointCloud2 topic and no depth image topic; the bag has {}",
            topics_text(topics)
        ))),
        _ => Err(FormatError::new(format!(
            "several depth image topics ({}): choose one with --topic",
            names(&depths)
        ))),
    }
}

/// A kept image message decoded (its pixels still borrowed).
fn image_message<'a>(kind: Kind, cdr: bool, data: &'a [u8]) -> Result<ImageMessage<'a>, String> {
    match kind {
        Kind::Image => decode_image(data, cdr).map(ImageMessage::Raw),
        _ => decode_compressed_image(data, cdr).map(ImageMessage::Compressed),
    }
    .map_err(|error| error.to_string())
}

/// The index of the stamp in `stamps` nearest `stamp`, within `window` ns.
fn nearest(stamps: &[u64], stamp: u64, window: u64) -> Option<usize> {
    stamps
        .iter()
        .enumerate()
        .map(|(index, &other)| (index, other.abs_diff(stamp)))
        .filter(|(_, distance)| *distance <= window)
        .min_by_key(|(_, distance)| *distance)
        .map(|(index, _)| index)
}

/// The parent namespace of an image topic: `/a/b/image_raw/compressedDepth` -> `/a/b`.
fn camera_namespace(topic: &str) -> &str {
    let topic = topic
        .strip_suffix("/compressedDepth")
        .or_else(|| topic.strip_suffix("/compressed"))
        .unwrap_or(topic);
    topic
        .rsplit_once('/')
        .map_or("", |(namespace, _)| namespace)
}

fn finish(
    container: Container,
    mut gathered: Gathered,
    channels: &BTreeMap<u32, ChannelInfo>,
    topic: Option<&str>,
    place: Option<&Placer<'_>>,
) -> Result<Bag, FormatError> {
    let topics: Vec<TopicInfo> = channels
        .iter()
        .map(|(key, channel)| TopicInfo {
            topic: channel.topic.clone(),
            schema: channel.schema.clone(),
            encoding: channel.encoding.clone(),
            messages: gathered.counts.get(key).copied().unwrap_or(0),
        })
        .collect();
    let images = image_topics(channels, &gathered.kept);
    let (frame_key, from_depth) = frame_channel(channels, &topics, topic)?;
    let topic_of = |key: u32| {
        channels
            .get(&key)
            .map(|c| c.topic.clone())
            .unwrap_or_default()
    };
    let cloud_topic = topic_of(frame_key);
    let mut colour_topic = None;
    let mut frames = if from_depth {
        let depth = DepthFrames::new(channels, &gathered.kept, frame_key)?;
        colour_topic = depth.colour.map(topic_of);
        depth.frames(channels, &gathered.kept, &gathered.tf, place)?
    } else {
        let mut clouds = gathered.clouds.remove(&frame_key).unwrap_or_default();
        if let Some(place) = place {
            for (index, frame) in clouds.iter_mut().enumerate() {
                let stamp = frame.cloud.timestamp_ns.unwrap_or(0);
                let target_from_sensor = place(&gathered.tf, &frame.cloud.frame_id, stamp)
                    .map_err(|error| FormatError::new(format!("frame {index}: {error}")))?;
                transform_cloud_in_place(&target_from_sensor, &mut frame.cloud);
                frame.placed = Some(target_from_sensor);
            }
        }
        clouds
    };
    // The first Detection3DArray channel is the detector's.
    let detection_key = channels
        .iter()
        .find(|(_, c)| kind_of(&c.schema) == Kind::Detections && c.encoding == "cdr")
        .map(|(&key, _)| key);
    if let Some(key) = detection_key {
        let messages = gathered
            .kept
            .get(&key)
            .map(Vec::as_slice)
            .unwrap_or_default()
            .iter()
            .enumerate()
            .map(|(index, kept)| {
                decode_detection3d_array(&kept.data)
                    .map(|(stamp, detections)| (stamp, kept.log_time, detections))
                    .map_err(|error| {
                        FormatError::new(format!(
                            "topic {}: message {index}: {error}",
                            topic_of(key)
                        ))
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        attach_detections(&mut frames, messages);
    }
    Ok(Bag {
        container,
        topics,
        cloud_topic,
        colour_topic,
        detection_topic: detection_key.map(topic_of),
        frames,
        images,
        tf: gathered.tf,
    })
}

/// Each frame's detections: the message of its stamp (nearest within 20 ms), else the latest
/// received before it.
fn attach_detections(frames: &mut [Frame], messages: Vec<(u64, u64, Vec<Detection>)>) {
    let stamps: Vec<u64> = messages.iter().map(|(stamp, _, _)| *stamp).collect();
    for frame in frames.iter_mut() {
        let stamp = frame.cloud.timestamp_ns.unwrap_or(0);
        let by_stamp = nearest(&stamps, stamp, MATCH_WINDOW_NS);
        let by_time = || {
            messages
                .iter()
                .rposition(|(_, log_time, _)| *log_time <= frame.log_time_ns)
        };
        if let Some(index) = by_stamp.or_else(by_time) {
            frame.detections = messages[index].2.clone();
        }
    }
}

/// Every image topic with the encoding and size of its first message.
fn image_topics(
    channels: &BTreeMap<u32, ChannelInfo>,
    kept: &BTreeMap<u32, Vec<Kept>>,
) -> Vec<ImageTopic> {
    channels
        .iter()
        .filter(|(_, c)| matches!(kind_of(&c.schema), Kind::Image | Kind::CompressedImage))
        .map(|(key, channel)| {
            let first = kept
                .get(key)
                .and_then(|messages| messages.first())
                .and_then(|kept| {
                    image_message(
                        kind_of(&channel.schema),
                        channel.encoding == "cdr",
                        &kept.data,
                    )
                    .ok()
                });
            let (encoding, width, height) = match &first {
                Some(ImageMessage::Raw(image)) => {
                    (image.encoding.clone(), image.width, image.height)
                }
                Some(ImageMessage::Compressed(image)) => {
                    let (width, height) =
                        super::image::compressed_dimensions(image.data).unwrap_or((0, 0));
                    (image.format.clone(), width, height)
                }
                None => (String::new(), 0, 0),
            };
            ImageTopic {
                topic: channel.topic.clone(),
                encoding,
                width,
                height,
                depth: is_depth_topic(&channel.topic),
            }
        })
        .collect()
}

/// The depth channel of a bag with the camera_info and colour channels that go with it.
struct DepthFrames {
    depth: u32,
    info: u32,
    colour: Option<u32>,
}

impl DepthFrames {
    fn new(
        channels: &BTreeMap<u32, ChannelInfo>,
        kept: &BTreeMap<u32, Vec<Kept>>,
        depth: u32,
    ) -> Result<DepthFrames, FormatError> {
        let depth_topic = channels.get(&depth).map(|c| c.topic.as_str()).unwrap_or("");
        let namespace = camera_namespace(depth_topic);
        let expected_info = format!("{namespace}/camera_info");
        let infos: Vec<(u32, &ChannelInfo)> = channels
            .iter()
            .filter(|(_, c)| kind_of(&c.schema) == Kind::CameraInfo)
            .map(|(&key, c)| (key, c))
            .collect();
        let info = infos
            .iter()
            .find(|(_, c)| c.topic == expected_info)
            .or_else(|| match &infos[..] {
                [only] => Some(only),
                _ => infos.iter().find(|(_, c)| is_depth_topic(&c.topic)),
            })
            .map(|(key, _)| *key)
            .filter(|key| kept.get(key).is_some_and(|m| !m.is_empty()))
            .ok_or_else(|| {
                FormatError::new(format!(
                    "{depth_topic}: no camera_info to deproject it with (looked for \
                     {expected_info})"
                ))
            })?;
        // The colour image: not a depth topic, `color` in its name first, raw before
        // compressed.
        let mut colours: Vec<(u32, &ChannelInfo)> = channels
            .iter()
            .filter(|(key, c)| {
                **key != depth
                    && matches!(kind_of(&c.schema), Kind::Image | Kind::CompressedImage)
                    && !is_depth_topic(&c.topic)
            })
            .map(|(&key, c)| (key, c))
            .collect();
        colours.sort_by_key(|(_, c)| {
            (
                !c.topic.to_ascii_lowercase().contains("color"),
                kind_of(&c.schema) != Kind::Image,
            )
        });
        Ok(DepthFrames {
            depth,
            info,
            colour: colours.first().map(|(key, _)| *key),
        })
    }

    fn frames(
        &self,
        channels: &BTreeMap<u32, ChannelInfo>,
        kept: &BTreeMap<u32, Vec<Kept>>,
        tf: &TfBuffer,
        place: Option<&Placer<'_>>,
    ) -> Result<Vec<Frame>, FormatError> {
        let channel = |key: u32| channels.get(&key);
        let messages = |key: u32| kept.get(&key).map(Vec::as_slice).unwrap_or_default();
        let topic = |key: u32| channel(key).map(|c| c.topic.as_str()).unwrap_or("");
        let kind = |key: u32| channel(key).map_or(Kind::Other, |c| kind_of(&c.schema));
        let cdr = |key: u32| channel(key).is_some_and(|c| c.encoding == "cdr");
        let fail = |key: u32, index: usize, error: &dyn std::fmt::Display| {
            FormatError::new(format!("{}: message {index}: {error}", topic(key)))
        };
        let infos: Vec<CameraInfo> = messages(self.info)
            .iter()
            .enumerate()
            .map(|(index, m)| {
                decode_camera_info(&m.data, cdr(self.info)).map_err(|e| fail(self.info, index, &e))
            })
            .collect::<Result<_, _>>()?;
        let info_stamps: Vec<u64> = infos.iter().map(|i| i.stamp_ns).collect();
        let colour_messages: Vec<(usize, ImageMessage<'_>)> = match self.colour {
            Some(key) => messages(key)
                .iter()
                .enumerate()
                .map(|(index, m)| {
                    image_message(kind(key), cdr(key), &m.data)
                        .map(|image| (index, image))
                        .map_err(|e| fail(key, index, &e))
                })
                .collect::<Result<_, _>>()?,
            None => Vec::new(),
        };
        let colour_stamps: Vec<u64> = colour_messages.iter().map(|(_, m)| m.stamp_ns()).collect();
        let mut frames = Vec::with_capacity(messages(self.depth).len());
        for (index, kept) in messages(self.depth).iter().enumerate() {
            let fail = |error: &dyn std::fmt::Display| fail(self.depth, index, error);
            let image = image_message(kind(self.depth), cdr(self.depth), &kept.data)
                .map_err(|e| fail(&e))?;
            let stamp = image.stamp_ns();
            let info_index = nearest(&info_stamps, stamp, MATCH_WINDOW_NS)
                .or_else(|| nearest(&info_stamps, stamp, u64::MAX))
                .ok_or_else(|| fail(&"no camera_info"))?;
            let intrinsics = infos[info_index].intrinsics().map_err(|e| {
                FormatError::new(format!("{}: message {info_index}: {e}", topic(self.info)))
            })?;
            let depth = image.depth().map_err(|e| fail(&e))?;
            let colour = match nearest(&colour_stamps, stamp, MATCH_WINDOW_NS) {
                Some(at) => {
                    let (colour_index, message) = &colour_messages[at];
                    let key = self.colour.unwrap_or(self.depth);
                    Some(message.colour().map_err(|e| {
                        FormatError::new(format!("{}: message {colour_index}: {e}", topic(key)))
                    })?)
                }
                None => None,
            };
            let frame_id = tf_frame(image.frame_id());
            let placed = match place {
                Some(place) => Some(
                    place(tf, frame_id, stamp)
                        .map_err(|error| FormatError::new(format!("frame {index}: {error}")))?,
                ),
                None => None,
            };
            let target_from_sensor = placed.unwrap_or_else(Isometry3::identity);
            let mut cloud = deproject_into(&depth, &intrinsics, colour, &target_from_sensor)
                .map_err(|e| fail(&e))?;
            cloud.frame_id = frame_id.to_owned();
            cloud.timestamp_ns = Some(stamp);
            let mut fields: Vec<String> = ["x", "y", "z"].map(str::to_owned).to_vec();
            if cloud.colours.is_some() {
                fields.push("rgb".to_owned());
            }
            frames.push(Frame {
                width: depth.width,
                height: depth.height,
                cloud,
                fields,
                log_time_ns: kept.log_time,
                detections: Vec::new(),
                intrinsics: Some(intrinsics),
                placed,
            });
        }
        frames.sort_by_key(|f| f.cloud.timestamp_ns);
        Ok(frames)
    }
}
