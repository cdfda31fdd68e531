//! A bag's frames, from any container: each PointCloud2 message of the chosen topic, or each
//! depth image (raw or compressed) deprojected with the camera_info of its stamp (of its own
//! namespace and frame, unless one is forced) and coloured by the colour image of its stamp
//! (nearest within 20 ms); the detections nearest its stamp within a tolerance (default
//! 50 ms); `/tf_static` and `/tf` in a TF buffer. Opening reads the bag's index, the transforms,
//! camera_info and detections, and each frame's header; a frame's points are decoded when
//! the frame is asked for.

mod cameras;
mod companions;
mod depth;
mod depth_error;
mod depth_source;
mod matching;
mod opening;

pub use cameras::{ColourUse, DepthCameras};
pub(crate) use depth::camera_namespace;
use depth::image_message;
pub use depth_error::DepthFrameError;
use matching::StampIndex;
pub use matching::{DETECTION_TOLERANCE_NS, DetectionMatch, MATCH_WINDOW_NS};

use super::camera_info::CameraInfo;
use super::container::{Container, bag_parts};
use super::foxglove::{FoxgloveSchema, Wire, is_foxglove};
use super::image::ImageMessage;
use super::index::{BagIndex, MessageRef};
use super::point_cloud2::{CloudSummary, summarize_point_cloud2_read};
use super::records::ChannelInfo;
use super::serialization::MessageError;
use super::{Bag, Detection, Frame, ImageTopic, TopicInfo};
use crate::formats::{FileError, FileErrorKind, FormatError};
use crate::perception::extrinsics::transform_cloud_in_place;
use crate::perception::raw_frame::RawFrame;
use crate::perception::tf::{TfBuffer, TfError};
use nalgebra::Isometry3;
use std::path::Path;

/// Where a frame's points go: `target_from_sensor` for data in the sensor frame `frame_id`
/// at `stamp_ns`, given the bag's TF buffer (complete by the time frames are made).
pub type Placer<'p> = dyn Fn(&TfBuffer, &str, u64) -> Result<Isometry3<f64>, TfError> + 'p;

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
    // Foxglove's schemas are read as the ROS messages they stand for.
    let schema: &str = match FoxgloveSchema::of_name(schema) {
        Some(foxglove) => foxglove.ros_type(),
        None => schema,
    };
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

/// Whether opening reads a channel's messages (else the index only counts them).
fn is_read(channel: &ChannelInfo) -> bool {
    kind_of(&channel.schema) != Kind::Other
}

/// A depth topic, by its name (`.../depth/...`, `.../aligned_depth_to_color/...`).
fn is_depth_topic(topic: &str) -> bool {
    topic.to_ascii_lowercase().contains("depth")
}

/// A frame id as TF keys it: without a leading `/` (ROS 1 bags often have one).
pub fn tf_frame(frame_id: &str) -> &str {
    frame_id.trim_start_matches('/')
}

/// What is held for each frame beyond its message's index entry, charged to the bag's
/// budget when the frames are listed: its stamp and frame id as opening reads them, and what
/// `info` and `plan` make of it (a summary, a line or a JSON object).
pub(crate) const FRAME_BYTES: u64 = 768;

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
    wire: Wire,
    info_topic: String,
    infos: Vec<CameraInfo>,
    info_stamps: StampIndex,
    colour: Option<ColourSource>,
    /// Each distinct camera_info's lens, made once.
    lenses: cameras::Lenses,
}

/// The colour images that colour depth frames: each message with its header stamp.
struct ColourSource {
    kind: Kind,
    wire: Wire,
    topic: String,
    messages: Vec<(u64, MessageRef)>,
    stamps: StampIndex,
    /// Each message's header frame (as TF keys it).
    frame_ids: Vec<String>,
    /// The colour camera's own camera_info topic and messages.
    info_topic: Option<String>,
    infos: Vec<CameraInfo>,
}

/// What `info` tells of one frame: its points counted, its log time and its detections.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSummary {
    pub cloud: CloudSummary,
    pub log_time_ns: u64,
    pub detections: usize,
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
    frame_wire: Wire,
    depth: Option<DepthSource>,
    /// Each Detection3DArray message: header stamp, receive time, detections.
    detections: Vec<(u64, u64, Vec<Detection>)>,
    detection_stamps: StampIndex,
    /// What a reader of a plan should know about how the bag was read (a forced camera_info,
    /// how the colour was laid on the depth).
    pub notes: Vec<String>,
    /// A depth channel's cameras: their models and how colour goes with depth.
    pub cameras: Option<DepthCameras>,
    /// How far a detection's stamp may be from its frame's.
    detection_tolerance_ns: u64,
}

/// The channels a bag's frames are read from, where the bag's own choice is not wanted.
#[derive(Clone, Copy, Debug, Default)]
pub struct Channels<'a> {
    /// The PointCloud2 or depth image topic (default: the only PointCloud2 topic, else the
    /// depth image topic).
    pub topic: Option<&'a str>,
    /// The camera_info topic a depth image is deprojected with (default: the one of its own
    /// namespace and frame, and nothing else).
    pub camera_info: Option<&'a str>,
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
        OpenBag::open_with(
            path,
            &Channels {
                topic,
                camera_info: None,
            },
            progress,
        )
    }

    /// [`OpenBag::open`] with the channels `chosen` names.
    pub fn open_with(
        path: &Path,
        chosen: &Channels,
        progress: &mut dyn FnMut(f32),
    ) -> Result<OpenBag, FileError> {
        let parts = bag_parts(path)?
            .ok_or_else(|| FileError::unsupported(path, "not a bag (MCAP, sqlite3 or ROS 1)"))?;
        OpenBag::open_parts(path, &parts, chosen, progress)
    }

    /// [`OpenBag::open_with`] of a bag whose files are known already (its `parts`, as
    /// [`bag_parts`] found them), so that they are not looked for again.
    pub fn open_parts(
        path: &Path,
        parts: &[super::container::BagPart],
        chosen: &Channels,
        progress: &mut dyn FnMut(f32),
    ) -> Result<OpenBag, FileError> {
        let index = BagIndex::open(path, parts, is_read, progress)?;
        OpenBag::from_index(index, chosen).map_err(|error| error.in_file(path))
    }

    /// Opens a bag held in memory (an MCAP or ROS 1 file's bytes). Given a `Vec`, the bag
    /// keeps it without a copy (a live frame's 2 MB were copied once more per frame).
    pub fn from_bytes(
        bytes: impl Into<Vec<u8>>,
        topic: Option<&str>,
    ) -> Result<OpenBag, FormatError> {
        let bytes = bytes.into();
        let container = Container::detect(Path::new(""), &bytes)
            .filter(|c| *c != Container::Sqlite)
            .ok_or_else(|| FormatError::new("not an MCAP file: no MCAP magic at the start"))?;
        let index = BagIndex::from_bytes(Path::new(""), container, bytes, is_read)?;
        OpenBag::from_index(
            index,
            &Channels {
                topic,
                camera_info: None,
            },
        )
    }

    /// The bag's path.
    pub fn path(&self) -> &Path {
        self.index.path()
    }

    /// The bag's container (of its first file).
    pub fn container(&self) -> Container {
        self.index.container()
    }

    /// Detections go with a frame when their stamp is within `tolerance_ns` of the frame's
    /// (default [`DETECTION_TOLERANCE_NS`]).
    pub fn set_detection_tolerance(&mut self, tolerance_ns: u64) {
        self.detection_tolerance_ns = tolerance_ns;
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

    /// Frame `number`'s reference, or the error that names the topic and the bag's length.
    fn frame_ref(&self, number: usize) -> Result<&FrameRef, FormatError> {
        self.frames.get(number).ok_or_else(|| {
            FormatError::new(format!(
                "topic {}: no frame {number} (the bag has {})",
                self.cloud_topic,
                self.frames.len()
            ))
        })
    }

    /// Frame `number` as the bag holds it, before any placing: a PointCloud2's cloud in its
    /// sensor frame, or a depth image with its camera_info and colour image.
    pub fn raw_frame(&self, number: usize) -> Result<RawFrame, FileError> {
        let fail = |error: FormatError| error.in_file(self.index.path());
        let frame = self.frame_ref(number).map_err(fail)?;
        match &self.depth {
            None => Ok(RawFrame::Cloud(self.frame(number, None)?.cloud)),
            Some(depth) => {
                let data = self.index.read(&frame.message)?;
                depth.raw_frame(self, frame, &data).map_err(|e| {
                    fail(FormatError::caused_by(
                        format_args!("{}: message {}", self.cloud_topic, frame.message_number),
                        e,
                    ))
                })
            }
        }
    }

    /// What frame `number` holds (its points counted and bounded, its stamp and detections),
    /// without keeping its points: a PointCloud2 is read in one pass over its bytes, a depth
    /// image deprojected without its colour image.
    /// `buffer` holds the message meanwhile (kept by a caller that reads frame after frame).
    pub fn frame_summary(
        &self,
        number: usize,
        buffer: &mut Vec<u8>,
    ) -> Result<FrameSummary, FileError> {
        let fail = |error: FormatError| error.in_file(self.index.path());
        let frame = self.frame_ref(number).map_err(fail)?;
        let detections = self.detections_of(frame).0.len();
        let cloud = match &self.depth {
            None => {
                // A message in place in the file is counted piece by piece as it is read;
                // any other (or one that reader declines) is read whole first.
                let in_pieces = match (
                    self.index.file_span(&frame.message),
                    self.frame_wire.ros_cdr(),
                ) {
                    (Some(span), Some(cdr)) => {
                        let length = span.length()?;
                        summarize_point_cloud2_read(length, cdr, buffer, |at, bytes| {
                            span.read_at(at, bytes)
                        })?
                    }
                    _ => None,
                };
                match in_pieces {
                    Some(summary) => summary,
                    None => {
                        self.index.read_into(&frame.message, buffer)?;
                        self.frame_wire.cloud_summary(buffer).map_err(|e| {
                            fail(FormatError::new(format!(
                                "topic {}: message {}: {e}",
                                self.cloud_topic, frame.message_number
                            )))
                        })?
                    }
                }
            }
            Some(depth) => {
                self.index.read_into(&frame.message, buffer)?;
                depth
                    .summary(frame, buffer, self.has_colour())
                    .map_err(|e| {
                        fail(FormatError::caused_by(
                            format_args!("{}: message {}", self.cloud_topic, frame.message_number),
                            e,
                        ))
                    })?
            }
        };
        Ok(FrameSummary {
            cloud,
            log_time_ns: frame.log_time_ns,
            detections,
        })
    }

    fn decode_frame(
        &self,
        number: usize,
        place: Option<&Placer<'_>>,
    ) -> Result<Frame, FormatError> {
        let frame = self.frame_ref(number)?;
        // Errors name the message, as the bag numbers it on its topic.
        let message_number = frame.message_number;
        let topic = &self.cloud_topic;
        let data = self
            .index
            .read(&frame.message)
            .map_err(FileError::into_format_error)?;
        let placed = match place {
            Some(place) => Some(place(&self.tf, &frame.frame_id, frame.stamp_ns).map_err(
                |error| {
                    FormatError::caused_by(format_args!("frame {number}"), error)
                        .of_kind(FileErrorKind::Missing)
                },
            )?),
            None => None,
        };
        let mut decoded = match &self.depth {
            None => {
                let decoded = self.frame_wire.point_cloud(&data).map_err(|e| {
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
                    detection_match: DetectionMatch::NoDetections,
                    intrinsics: None,
                    placed,
                }
            }
            Some(depth) => depth.frame(self, frame, &data, placed).map_err(|e| {
                FormatError::caused_by(format_args!("{topic}: message {message_number}"), e)
            })?,
        };
        (decoded.detections, decoded.detection_match) = self.detections_of(frame);
        Ok(decoded)
    }

    /// A frame's detections: the array whose header stamp is nearest the frame's, when it is
    /// within the tolerance (an older or later one belongs to another view of the plants).
    fn detections_of(&self, frame: &FrameRef) -> (Vec<Detection>, DetectionMatch) {
        let nearest_array = self
            .detection_stamps
            .nearest_with_distance(frame.stamp_ns)
            .and_then(|(number, _)| self.detections.get(number));
        match nearest_array {
            None => (Vec::new(), DetectionMatch::NoDetections),
            Some((stamp, _, found))
                if stamp.abs_diff(frame.stamp_ns) <= self.detection_tolerance_ns =>
            {
                (found.clone(), DetectionMatch::Matched { stamp_ns: *stamp })
            }
            Some((stamp, _, _)) => (
                Vec::new(),
                DetectionMatch::TooFar {
                    nearest_ns: stamp.abs_diff(frame.stamp_ns),
                    tolerance_ns: self.detection_tolerance_ns,
                },
            ),
        }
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
    is_cdr(channel) || channel.encoding == "ros1" || is_foxglove(channel)
}

/// Reads a bag held in memory (an MCAP or ROS 1 file's bytes): every frame of `topic`
/// (default: the only PointCloud2 topic, else the depth image topic).
pub fn read_bag(bytes: &[u8], topic: Option<&str>) -> Result<Bag, FormatError> {
    OpenBag::from_bytes(bytes, topic)?
        .into_bag(None)
        .map_err(FileError::into_format_error)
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
