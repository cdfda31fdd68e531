//! A bag's frames, from any container: each PointCloud2 message of the chosen topic, or each
//! depth image (raw or compressed) deprojected with the camera_info of its stamp and coloured
//! by the colour image of its stamp (nearest within 20 ms); the detections of the same stamp;
//! `/tf_static` and `/tf` in a TF buffer. Opening reads the bag's index, the transforms,
//! camera_info and detections, and each frame's header; a frame's points are decoded when
//! the frame is asked for.

use super::camera_info::{CameraInfo, decode_camera_info};
use super::container::{Container, bag_parts};
use super::image::{ImageMessage, decode_compressed_image, decode_image};
use super::index::{BagIndex, MessageRef};
use super::records::ChannelInfo;
use super::serialization::decode_header;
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

/// How many bytes of a message are read for its header (stamp and frame id).
const HEADER_PREFIX: u64 = 4096;

/// A frame of a bag before it is decoded: its message, header stamp and sensor frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameRef {
    pub stamp_ns: u64,
    pub log_time_ns: u64,
    pub frame_id: String,
    message: MessageRef,
    /// The message's number on its topic (errors name it).
    message_number: usize,
}

/// The depth channel's companions: its camera_info messages and the colour channel.
struct DepthSource {
    kind: Kind,
    cdr: bool,
    info_topic: String,
    infos: Vec<CameraInfo>,
    colour: Option<ColourSource>,
}

/// The colour images that colour depth frames: each message with its header stamp.
struct ColourSource {
    kind: Kind,
    cdr: bool,
    topic: String,
    messages: Vec<(u64, MessageRef)>,
}

/// Why opening reads a message.
#[derive(Clone, Copy)]
enum Purpose {
    Transforms(u32),
    FrameHeader,
    ColourHeader,
    CameraInfo,
    Detections,
    /// The first message of an image channel, for its encoding and size.
    FirstImage(u32),
}

/// What opening decodes of the messages it reads, with each one's number on its topic.
#[derive(Default)]
struct Read {
    infos: Vec<(usize, CameraInfo)>,
    detections: Vec<(usize, u64, Vec<Detection>)>,
    first_images: BTreeMap<u32, ImageTopic>,
}

/// A bag opened for its frames: its channels, TF, camera_info and detections read, every
/// frame's message found with its stamp, and a frame decoded only when it is asked for.
pub struct OpenBag {
    index: BagIndex,
    pub topics: Vec<TopicInfo>,
    /// The PointCloud2 or depth image topic the frames come from.
    pub cloud_topic: String,
    /// The colour image topic that colours depth frames, if any.
    pub colour_topic: Option<String>,
    pub detection_topic: Option<String>,
    pub images: Vec<ImageTopic>,
    /// `/tf_static` and `/tf` (empty when the bag has no TF).
    pub tf: TfBuffer,
    frames: Vec<FrameRef>,
    frame_cdr: bool,
    depth: Option<DepthSource>,
    /// Each Detection3DArray message: header stamp, receive time, detections.
    detections: Vec<(u64, u64, Vec<Detection>)>,
}

impl OpenBag {
    /// Opens the bag at `path` (a ROS 2 bag folder, an `.mcap`, a `.db3` or a ROS 1 `.bag`)
    /// by walking its record headers once; `topic` chooses the frames' channel (default:
    /// the only PointCloud2 topic, else the depth image topic). `progress` hears the
    /// fraction walked.
    pub fn open(
        path: &Path,
        topic: Option<&str>,
        progress: &mut dyn FnMut(f32),
    ) -> Result<OpenBag, FileError> {
        let parts = bag_parts(path)?
            .ok_or_else(|| FileError::new(path, "not a bag (MCAP, sqlite3 or ROS 1)"))?;
        let index = BagIndex::open(path, &parts, progress)?;
        OpenBag::from_index(index, topic).map_err(|error| error.in_file(path))
    }

    /// Opens a bag held in memory (an MCAP or ROS 1 file's bytes).
    pub fn from_bytes(bytes: &[u8], topic: Option<&str>) -> Result<OpenBag, FormatError> {
        let container = Container::detect(Path::new(""), bytes)
            .filter(|c| *c != Container::Sqlite)
            .ok_or_else(|| FormatError::new("not an MCAP file: no MCAP magic at the start"))?;
        let index = BagIndex::from_bytes(Path::new(""), container, bytes.to_vec())?;
        OpenBag::from_index(index, topic)
    }

    fn from_index(index: BagIndex, topic: Option<&str>) -> Result<OpenBag, FormatError> {
        let channels = index.channels.clone();
        let topics: Vec<TopicInfo> = channels
            .iter()
            .map(|(key, channel)| TopicInfo {
                topic: channel.topic.clone(),
                schema: channel.schema.clone(),
                encoding: channel.encoding.clone(),
                messages: index.messages_of(*key).len() as u64,
            })
            .collect();
        let (frame_key, from_depth) = frame_channel(&channels, &topics, topic)?;
        let channel_of = |key: u32| {
            channels
                .get(&key)
                .ok_or_else(|| FormatError::new("a chosen channel is gone"))
        };
        let frame_channel_info = channel_of(frame_key)?.clone();
        if !is_readable(&frame_channel_info) {
            return Err(FormatError::new(format!(
                "topic {}: message encoding `{}` is neither cdr nor ros1",
                frame_channel_info.topic, frame_channel_info.encoding
            )));
        }
        let companions = if from_depth {
            Some(DepthCompanions::of(&index, &channels, frame_key)?)
        } else {
            None
        };
        // The first Detection3DArray channel is the detector's.
        let detection_key = channels
            .iter()
            .find(|(_, c)| kind_of(&c.schema) == Kind::Detections && c.encoding == "cdr")
            .map(|(&key, _)| key);
        let image_keys: Vec<u32> = channels
            .iter()
            .filter(|(_, c)| matches!(kind_of(&c.schema), Kind::Image | Kind::CompressedImage))
            .map(|(&key, _)| key)
            .collect();
        // Everything opening needs, read in one pass in the order it sits in the bag: every
        // transform, camera_info and detection whole; each frame's and colour image's header.
        let mut wanted: Vec<(MessageRef, Option<u64>)> = Vec::new();
        let mut purposes: Vec<(Purpose, usize)> = Vec::new();
        let mut want = |key: u32, purpose: Purpose, most: Option<u64>, only_first: bool| {
            let messages = index.messages_of(key);
            let messages = if only_first {
                &messages[..messages.len().min(1)]
            } else {
                messages
            };
            for (number, message) in messages.iter().enumerate() {
                wanted.push((*message, most));
                purposes.push((purpose, number));
            }
        };
        for (key, channel) in &channels {
            if kind_of(&channel.schema) == Kind::Tf && is_readable(channel) {
                want(*key, Purpose::Transforms(*key), None, false);
            }
        }
        want(frame_key, Purpose::FrameHeader, Some(HEADER_PREFIX), false);
        if let Some(companions) = &companions {
            want(companions.info, Purpose::CameraInfo, None, false);
            if let Some(colour) = companions.colour {
                want(colour, Purpose::ColourHeader, Some(HEADER_PREFIX), false);
            }
        }
        if let Some(key) = detection_key {
            want(key, Purpose::Detections, None, false);
        }
        for key in &image_keys {
            want(*key, Purpose::FirstImage(*key), None, true);
        }
        let mut read = Read::default();
        let mut tf = TfBuffer::default();
        let frame_count = index.messages_of(frame_key).len();
        let mut frame_headers: Vec<Option<(u64, String)>> = vec![None; frame_count];
        let colour_count = companions
            .as_ref()
            .and_then(|c| c.colour)
            .map_or(0, |key| index.messages_of(key).len());
        let mut colour_stamps: Vec<u64> = vec![0; colour_count];
        index
            .visit_in_place_order(&wanted, &mut |at, bytes| {
                let (purpose, number) = purposes[at];
                let channel_key = match purpose {
                    Purpose::Transforms(key) | Purpose::FirstImage(key) => key,
                    Purpose::FrameHeader => frame_key,
                    Purpose::ColourHeader => companions
                        .as_ref()
                        .and_then(|c| c.colour)
                        .unwrap_or(frame_key),
                    Purpose::CameraInfo => companions.as_ref().map_or(frame_key, |c| c.info),
                    Purpose::Detections => detection_key.unwrap_or(frame_key),
                };
                let channel = channel_of(channel_key)?;
                let cdr = is_cdr(channel);
                let fail = |error: &dyn std::fmt::Display| {
                    FormatError::new(format!(
                        "topic {}: message {number}: {error}",
                        channel.topic
                    ))
                };
                match purpose {
                    Purpose::Transforms(_) => {
                        let is_static = channel.topic.ends_with("tf_static");
                        for transform in decode_tf_message(bytes, cdr).map_err(|e| fail(&e))? {
                            let parent = tf_frame(&transform.parent);
                            let child = tf_frame(&transform.child);
                            if is_static {
                                tf.add_static(parent, child, transform.parent_from_child);
                            } else {
                                tf.add_sample(
                                    parent,
                                    child,
                                    transform.stamp_ns,
                                    transform.parent_from_child,
                                );
                            }
                        }
                    }
                    Purpose::FrameHeader => {
                        frame_headers[number] =
                            Some(decode_header(bytes, cdr).map_err(|e| fail(&e))?);
                    }
                    Purpose::ColourHeader => {
                        colour_stamps[number] = decode_header(bytes, cdr).map_err(|e| fail(&e))?.0;
                    }
                    Purpose::CameraInfo => {
                        let info = decode_camera_info(bytes, cdr).map_err(|e| {
                            FormatError::new(format!("{}: message {number}: {e}", channel.topic))
                        })?;
                        read.infos.push((number, info));
                    }
                    Purpose::Detections => {
                        let (stamp, found) =
                            decode_detection3d_array(bytes).map_err(|e| fail(&e))?;
                        read.detections.push((number, stamp, found));
                    }
                    Purpose::FirstImage(key) => {
                        read.first_images.insert(key, image_topic(channel, bytes));
                    }
                }
                Ok(())
            })
            .map_err(|error| FormatError::new(error.message))?;
        let frame_messages = index.messages_of(frame_key);
        let mut frames = frame_headers
            .into_iter()
            .zip(frame_messages)
            .enumerate()
            .map(|(number, (header, message))| {
                let (stamp_ns, frame_id) = header.unwrap_or_default();
                FrameRef {
                    stamp_ns,
                    log_time_ns: message.log_time,
                    frame_id: tf_frame(&frame_id).to_owned(),
                    message: *message,
                    message_number: number,
                }
            })
            .collect::<Vec<_>>();
        let images: Vec<ImageTopic> = image_keys
            .iter()
            .filter_map(|key| {
                let channel = channels.get(key)?;
                Some(read.first_images.remove(key).unwrap_or_else(|| ImageTopic {
                    topic: channel.topic.clone(),
                    encoding: String::new(),
                    width: 0,
                    height: 0,
                    depth: is_depth_topic(&channel.topic),
                }))
            })
            .collect();
        read.infos.sort_by_key(|(number, _)| *number);
        read.detections.sort_by_key(|(number, _, _)| *number);
        let depth = match companions {
            Some(companions) => {
                frames.sort_by_key(|frame| frame.stamp_ns);
                Some(companions.source(
                    &index,
                    &channels,
                    frame_key,
                    read.infos.into_iter().map(|(_, info)| info).collect(),
                    colour_stamps,
                )?)
            }
            None => None,
        };
        let detection_messages = detection_key.map_or(&[][..], |key| index.messages_of(key));
        let detections = read
            .detections
            .into_iter()
            .map(|(number, stamp, found)| {
                let log_time = detection_messages.get(number).map_or(0, |m| m.log_time);
                (stamp, log_time, found)
            })
            .collect();
        Ok(OpenBag {
            topics,
            cloud_topic: frame_channel_info.topic.clone(),
            colour_topic: depth
                .as_ref()
                .and_then(|d| d.colour.as_ref())
                .map(|c| c.topic.clone()),
            detection_topic: detection_key
                .and_then(|key| channels.get(&key))
                .map(|c| c.topic.clone()),
            images,
            tf,
            frames,
            frame_cdr: is_cdr(&frame_channel_info),
            depth,
            detections,
            index,
        })
    }

    /// The bag's path.
    pub fn path(&self) -> &Path {
        self.index.path()
    }

    /// The bag's container (of its first file).
    pub fn container(&self) -> Container {
        self.index.container()
    }

    /// The frames, in order, not yet decoded.
    pub fn frames(&self) -> &[FrameRef] {
        &self.frames
    }

    /// Decodes frame `number`: its cloud in its sensor frame, or moved by what `place` says
    /// (a depth image is deprojected straight into the target frame), with its detections.
    pub fn frame(&self, number: usize, place: Option<&Placer<'_>>) -> Result<Frame, FileError> {
        self.decode_frame(number, place)
            .map_err(|error| error.in_file(self.index.path()))
    }

    fn decode_frame(
        &self,
        number: usize,
        place: Option<&Placer<'_>>,
    ) -> Result<Frame, FormatError> {
        let frame = self.frames.get(number).ok_or_else(|| {
            FormatError::new(format!(
                "topic {}: no frame {number} (the bag has {})",
                self.cloud_topic,
                self.frames.len()
            ))
        })?;
        // Errors name the message, as the bag numbers it on its topic.
        let message_number = frame.message_number;
        let topic = &self.cloud_topic;
        let data = self
            .index
            .read(&frame.message)
            .map_err(|error| FormatError::new(error.message))?;
        let placed = match place {
            Some(place) => Some(
                place(&self.tf, &frame.frame_id, frame.stamp_ns)
                    .map_err(|error| FormatError::new(format!("frame {number}: {error}")))?,
            ),
            None => None,
        };
        let mut decoded = match &self.depth {
            None => {
                let decoded = decode_point_cloud2(&data, self.frame_cdr).map_err(|e| {
                    FormatError::new(format!("topic {topic}: message {message_number}: {e}"))
                })?;
                let mut cloud = decoded.cloud;
                if let Some(target_from_sensor) = &placed {
                    transform_cloud_in_place(target_from_sensor, &mut cloud);
                }
                Frame {
                    cloud,
                    width: decoded.width,
                    height: decoded.height,
                    fields: decoded.fields,
                    log_time_ns: frame.log_time_ns,
                    detections: Vec::new(),
                    intrinsics: None,
                    placed,
                }
            }
            Some(depth) => depth
                .frame(self, frame, &data, placed)
                .map_err(|e| FormatError::new(format!("{topic}: message {message_number}: {e}")))?,
        };
        decoded.detections = self.detections_of(frame);
        Ok(decoded)
    }

    /// A frame's detections: the message of its stamp (nearest within 20 ms), else the
    /// latest received before it.
    fn detections_of(&self, frame: &FrameRef) -> Vec<Detection> {
        let stamps: Vec<u64> = self.detections.iter().map(|(stamp, _, _)| *stamp).collect();
        let by_time = || {
            self.detections
                .iter()
                .rposition(|(_, log_time, _)| *log_time <= frame.log_time_ns)
        };
        nearest(&stamps, frame.stamp_ns, MATCH_WINDOW_NS)
            .or_else(by_time)
            .map(|at| self.detections[at].2.clone())
            .unwrap_or_default()
    }

    /// Every frame decoded, as a [`Bag`].
    pub fn into_bag(self, place: Option<&Placer<'_>>) -> Result<Bag, FileError> {
        let frames = (0..self.frames.len())
            .map(|number| self.frame(number, place))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Bag {
            container: self.index.container(),
            topics: self.topics,
            cloud_topic: self.cloud_topic,
            colour_topic: self.colour_topic,
            detection_topic: self.detection_topic,
            frames,
            images: self.images,
            tf: self.tf,
        })
    }
}

fn is_cdr(channel: &ChannelInfo) -> bool {
    channel.encoding == "cdr"
}

fn is_readable(channel: &ChannelInfo) -> bool {
    is_cdr(channel) || channel.encoding == "ros1"
}

/// Reads a bag held in memory (an MCAP or ROS 1 file's bytes): every frame of `topic`
/// (default: the only PointCloud2 topic, else the depth image topic).
pub fn read_bag(bytes: &[u8], topic: Option<&str>) -> Result<Bag, FormatError> {
    OpenBag::from_bytes(bytes, topic)?
        .into_bag(None)
        .map_err(|error| FormatError::new(error.message))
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
    OpenBag::open(path, topic, &mut |_| {})?.into_bag(place)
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

/// An image topic as its first message (`data`) describes it.
fn image_topic(channel: &ChannelInfo, data: &[u8]) -> ImageTopic {
    let first = image_message(kind_of(&channel.schema), is_cdr(channel), data).ok();
    let (encoding, width, height) = match &first {
        Some(ImageMessage::Raw(image)) => (image.encoding.clone(), image.width, image.height),
        Some(ImageMessage::Compressed(image)) => {
            let (width, height) = super::image::compressed_dimensions(image.data).unwrap_or((0, 0));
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
}

/// The camera_info and colour channels that go with a depth channel.
struct DepthCompanions {
    info: u32,
    colour: Option<u32>,
}

impl DepthCompanions {
    /// For depth channel `depth`: the camera_info of its namespace (else the only one, else
    /// a depth one), and the colour image (not a depth topic, `color` in its name first, raw
    /// before compressed).
    fn of(
        index: &BagIndex,
        channels: &BTreeMap<u32, ChannelInfo>,
        depth: u32,
    ) -> Result<DepthCompanions, FormatError> {
        let depth_topic = channels.get(&depth).map_or("", |c| c.topic.as_str());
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
            .filter(|key| !index.messages_of(*key).is_empty())
            .ok_or_else(|| {
                FormatError::new(format!(
                    "{depth_topic}: no camera_info to deproject it with (looked for \
                     {expected_info})"
                ))
            })?;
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
        Ok(DepthCompanions {
            info,
            colour: colours.first().map(|(key, _)| *key),
        })
    }

    /// The depth source, given the decoded camera_info messages and the colour images'
    /// header stamps.
    fn source(
        &self,
        index: &BagIndex,
        channels: &BTreeMap<u32, ChannelInfo>,
        depth: u32,
        infos: Vec<CameraInfo>,
        colour_stamps: Vec<u64>,
    ) -> Result<DepthSource, FormatError> {
        let channel = |key: u32| {
            channels
                .get(&key)
                .ok_or_else(|| FormatError::new("a chosen channel is gone"))
        };
        let depth_channel = channel(depth)?;
        let colour = match self.colour {
            Some(key) => {
                let colour_channel = channel(key)?;
                Some(ColourSource {
                    kind: kind_of(&colour_channel.schema),
                    cdr: is_cdr(colour_channel),
                    topic: colour_channel.topic.clone(),
                    messages: colour_stamps
                        .into_iter()
                        .zip(index.messages_of(key).iter().copied())
                        .collect(),
                })
            }
            None => None,
        };
        Ok(DepthSource {
            kind: kind_of(&depth_channel.schema),
            cdr: is_cdr(depth_channel),
            info_topic: channel(self.info)?.topic.clone(),
            infos,
            colour,
        })
    }
}

impl DepthSource {
    /// Deprojects one depth message (`data`) with the camera_info nearest its stamp,
    /// coloured by the colour image of its stamp, into the frame `placed` moves it to.
    fn frame(
        &self,
        bag: &OpenBag,
        frame: &FrameRef,
        data: &[u8],
        placed: Option<Isometry3<f64>>,
    ) -> Result<Frame, String> {
        let image = image_message(self.kind, self.cdr, data)?;
        let stamp = image.stamp_ns();
        let info_stamps: Vec<u64> = self.infos.iter().map(|info| info.stamp_ns).collect();
        let info_number = nearest(&info_stamps, stamp, MATCH_WINDOW_NS)
            .or_else(|| nearest(&info_stamps, stamp, u64::MAX))
            .ok_or("no camera_info")?;
        let intrinsics = self.infos[info_number]
            .intrinsics()
            .map_err(|e| format!("{}: message {info_number}: {e}", self.info_topic))?;
        let depth = image.depth().map_err(|e| e.to_string())?;
        let colour_data = match &self.colour {
            Some(colour) => {
                let stamps: Vec<u64> = colour.messages.iter().map(|(stamp, _)| *stamp).collect();
                match nearest(&stamps, stamp, MATCH_WINDOW_NS) {
                    Some(at) => Some((
                        at,
                        bag.index
                            .read(&colour.messages[at].1)
                            .map_err(|error| error.message)?,
                    )),
                    None => None,
                }
            }
            None => None,
        };
        let colour_image = match (&self.colour, &colour_data) {
            (Some(colour), Some((at, data))) => Some(
                image_message(colour.kind, colour.cdr, data)
                    .and_then(|message| message.colour().map_err(|e| e.to_string()))
                    .map_err(|e| format!("{}: message {at}: {e}", colour.topic))?,
            ),
            _ => None,
        };
        let target_from_sensor = placed.unwrap_or_else(Isometry3::identity);
        let mut cloud = deproject_into(&depth, &intrinsics, colour_image, &target_from_sensor)
            .map_err(|e| e.to_string())?;
        cloud.frame_id = frame.frame_id.clone();
        cloud.timestamp_ns = Some(stamp);
        let mut fields: Vec<String> = ["x", "y", "z"].map(str::to_owned).to_vec();
        if cloud.colours.is_some() {
            fields.push("rgb".to_owned());
        }
        Ok(Frame {
            width: depth.width,
            height: depth.height,
            cloud,
            fields,
            log_time_ns: frame.log_time_ns,
            detections: Vec::new(),
            intrinsics: Some(intrinsics),
            placed,
        })
    }
}
