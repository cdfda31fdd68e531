//! Opening a bag for its frames: which channel the frames come from (the only PointCloud2
//! topic, else the depth image topic, aligned depth first) and which camera_info and colour
//! channels go with a depth channel; then one pass in file order over what opening needs:
//! every transform, camera_info and detection whole, each frame's and colour image's header,
//! and each image topic's first message.

use super::companions::DepthCompanions;
use super::matching::StampIndex;
use super::{
    Channels, FRAME_BYTES, FrameRef, HEADER_PREFIX, Kind, OpenBag, image_message, is_depth_topic,
    is_readable, kind_of, tf_frame,
};
use crate::formats::bag::camera_info::CameraInfo;
use crate::formats::bag::foxglove::Wire;
use crate::formats::bag::image::ImageMessage;
use crate::formats::bag::index::{BagIndex, MessageRef};
use crate::formats::bag::records::ChannelInfo;
use crate::formats::bag::{
    Detection, ImageTopic, TopicInfo, decode_detection3d_array, topics_text,
};
use crate::formats::{FileError, FormatError};
use crate::perception::tf::TfBuffer;
use std::collections::BTreeMap;

/// Why opening reads a message.
#[derive(Clone, Copy)]
enum Purpose {
    Transforms(u32),
    FrameHeader,
    ColourHeader,
    CameraInfo,
    ColourCameraInfo,
    Detections,
    /// The first message of an image channel, for its encoding and size.
    FirstImage(u32),
}

/// What opening decodes of the messages it reads, with each one's number on its topic.
#[derive(Default)]
struct Read {
    infos: Vec<(usize, CameraInfo)>,
    colour_infos: Vec<(usize, CameraInfo)>,
    detections: Vec<(usize, u64, Vec<Detection>)>,
    first_images: BTreeMap<u32, ImageTopic>,
}

impl OpenBag {
    pub(super) fn from_index(
        mut index: BagIndex,
        chosen: &Channels,
    ) -> Result<OpenBag, FormatError> {
        let topic = chosen.topic;
        let channels = index.channels.clone();
        let topics: Vec<TopicInfo> = channels
            .iter()
            .map(|(key, channel)| TopicInfo {
                topic: channel.topic.clone(),
                schema: channel.schema.clone(),
                encoding: channel.encoding.clone(),
                messages: index.message_count(*key),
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
        let frame_wire = Wire::of(&frame_channel_info)?;
        let frame_count = index.messages_of(frame_key).len();
        index.charge(
            frame_count as u64 * FRAME_BYTES,
            &format!("listing {frame_count} frames"),
        )?;
        let companions = if from_depth {
            Some(DepthCompanions::of(
                &index,
                &channels,
                frame_key,
                chosen.camera_info,
            )?)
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
        // How each channel read is serialized (a Foxglove protobuf channel's descriptors
        // read once); an image channel read only for `info` may have none.
        let mut wires: BTreeMap<u32, Wire> = BTreeMap::new();
        for (key, channel) in &channels {
            let needed = kind_of(&channel.schema) == Kind::Tf && is_readable(channel)
                || *key == frame_key
                || companions
                    .as_ref()
                    .is_some_and(|c| c.info == *key || c.colour == Some(*key));
            match Wire::of(channel) {
                Ok(wire) => {
                    wires.insert(*key, wire);
                }
                Err(error) if needed => return Err(error),
                Err(_) => {}
            }
        }
        // A Foxglove image's frame_id comes after its data: its header needs it whole.
        let header_bytes = |key: u32| {
            let whole = wires
                .get(&key)
                .is_some_and(Wire::header_needs_whole_message);
            (!whole).then_some(HEADER_PREFIX)
        };
        for (key, channel) in &channels {
            if kind_of(&channel.schema) == Kind::Tf && is_readable(channel) {
                want(*key, Purpose::Transforms(*key), None, false);
            }
        }
        want(
            frame_key,
            Purpose::FrameHeader,
            header_bytes(frame_key),
            false,
        );
        if let Some(companions) = &companions {
            want(companions.info, Purpose::CameraInfo, None, false);
            if let Some(colour) = companions.colour {
                want(colour, Purpose::ColourHeader, header_bytes(colour), false);
            }
            if let Some(colour_info) = companions.colour_info {
                want(colour_info, Purpose::ColourCameraInfo, None, false);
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
        let mut frame_headers: Vec<Option<(u64, String)>> = vec![None; frame_count];
        let colour_count = companions
            .as_ref()
            .and_then(|c| c.colour)
            .map_or(0, |key| index.messages_of(key).len());
        let mut colour_headers: Vec<(u64, String)> = vec![(0, String::new()); colour_count];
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
                    Purpose::ColourCameraInfo => companions
                        .as_ref()
                        .and_then(|c| c.colour_info)
                        .unwrap_or(frame_key),
                    Purpose::Detections => detection_key.unwrap_or(frame_key),
                };
                let channel = channel_of(channel_key)?;
                let wire = wires.get(&channel_key);
                let wire_of = || {
                    wire.ok_or_else(|| {
                        FormatError::new(format!("topic {}: no decoder", channel.topic))
                    })
                };
                let fail = |error: &dyn std::fmt::Display| {
                    FormatError::new(format!(
                        "topic {}: message {number}: {error}",
                        channel.topic
                    ))
                };
                match purpose {
                    Purpose::Transforms(_) => {
                        let is_static = channel.topic.ends_with("tf_static");
                        for transform in wire_of()?.transforms(bytes).map_err(|e| fail(&e))? {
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
                            Some(wire_of()?.header(bytes).map_err(|e| fail(&e))?);
                    }
                    Purpose::ColourHeader => {
                        colour_headers[number] = wire_of()?.header(bytes).map_err(|e| fail(&e))?;
                    }
                    Purpose::CameraInfo => {
                        let info = wire_of()?.camera_info(bytes).map_err(|e| {
                            FormatError::new(format!("{}: message {number}: {e}", channel.topic))
                        })?;
                        read.infos.push((number, info));
                    }
                    Purpose::ColourCameraInfo => {
                        let info = wire_of()?.camera_info(bytes).map_err(|e| {
                            FormatError::new(format!("{}: message {number}: {e}", channel.topic))
                        })?;
                        read.colour_infos.push((number, info));
                    }
                    Purpose::Detections => {
                        let (stamp, found) =
                            decode_detection3d_array(bytes).map_err(|e| fail(&e))?;
                        read.detections.push((number, stamp, found));
                    }
                    Purpose::FirstImage(key) => {
                        read.first_images
                            .insert(key, image_topic(channel, wire, bytes));
                    }
                }
                Ok(())
            })
            .map_err(FileError::into_format_error)?;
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
        read.colour_infos.sort_by_key(|(number, _)| *number);
        read.detections.sort_by_key(|(number, _, _)| *number);
        let mut notes = Vec::new();
        let depth = match companions {
            Some(companions) => {
                frames.sort_by_key(|frame| frame.stamp_ns);
                let infos: Vec<&CameraInfo> = read.infos.iter().map(|(_, info)| info).collect();
                if let Some(note) =
                    companions.check_frames(&channels, frame_key, &frames, &infos)?
                {
                    notes.push(note);
                }
                Some(
                    companions.source(
                        &index,
                        &channels,
                        frame_key,
                        read.infos.into_iter().map(|(_, info)| info).collect(),
                        colour_headers,
                        read.colour_infos
                            .into_iter()
                            .map(|(_, info)| info)
                            .collect(),
                    )?,
                )
            }
            None => None,
        };
        let cameras = depth.as_ref().map(|source| source.cameras(&frames));
        notes.extend(cameras.as_ref().and_then(|c| c.colour.note()));
        let detection_messages = detection_key.map_or(&[][..], |key| index.messages_of(key));
        let detections: Vec<(u64, u64, Vec<Detection>)> = read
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
            frame_wire,
            depth,
            detection_stamps: StampIndex::new(detections.iter().map(|(stamp, _, _)| *stamp)),
            detections,
            notes,
            cameras,
            detection_tolerance_ns: super::DETECTION_TOLERANCE_NS,
            index,
        })
    }
}

/// The channel the frames come from, and whether it holds depth images.
pub(super) fn frame_channel(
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

/// An image topic as its first message (`data`) describes it.
fn image_topic(channel: &ChannelInfo, wire: Option<&Wire>, data: &[u8]) -> ImageTopic {
    let first = wire.and_then(|wire| image_message(kind_of(&channel.schema), wire, data).ok());
    let (encoding, width, height) = match &first {
        Some(ImageMessage::Raw(image)) => (image.encoding.clone(), image.width, image.height),
        Some(ImageMessage::Compressed(image)) => {
            let (width, height) =
                crate::formats::bag::image::compressed_dimensions(&image.data).unwrap_or((0, 0));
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
