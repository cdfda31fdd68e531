//! The companions of a depth channel: the camera_info it is deprojected with (its own
//! namespace's, of its own frame, or the one `--camera-info` forces; another camera's is
//! never used silently) and the colour channel that colours it.

use super::matching::StampIndex;
use super::{
    ColourSource, DepthSource, FrameRef, Kind, camera_namespace, is_depth_topic, kind_of, tf_frame,
};
use crate::formats::FormatError;
use crate::formats::bag::camera_info::CameraInfo;
use crate::formats::bag::foxglove::Wire;
use crate::formats::bag::index::BagIndex;
use crate::formats::bag::records::ChannelInfo;
use std::collections::BTreeMap;

/// The camera_info and colour channels that go with a depth channel.
pub(super) struct DepthCompanions {
    pub(super) info: u32,
    /// How the camera_info was chosen.
    info_choice: InfoChoice,
    pub(super) colour: Option<u32>,
    /// The colour image's own camera_info (of its namespace), when the bag has one.
    pub(super) colour_info: Option<u32>,
}

/// Why a camera_info goes with a depth channel.
#[derive(Clone, Copy, PartialEq, Eq)]
enum InfoChoice {
    /// The camera_info of the depth image's own namespace.
    Own,
    /// `--camera-info` named it.
    Forced,
    /// Another camera's, found only to name it in the error (never deprojected with).
    Other,
}

impl DepthCompanions {
    /// For depth channel `depth`: the camera_info `forced` names, else the one of its
    /// namespace (another camera's is found only to be named in the refusal), and the colour
    /// image (not a depth topic, `color` in its name first, raw before compressed).
    pub(super) fn of(
        index: &BagIndex,
        channels: &BTreeMap<u32, ChannelInfo>,
        depth: u32,
        forced: Option<&str>,
    ) -> Result<DepthCompanions, FormatError> {
        let depth_topic = channels.get(&depth).map_or("", |c| c.topic.as_str());
        let namespace = camera_namespace(depth_topic);
        let expected_info = format!("{namespace}/camera_info");
        let infos: Vec<(u32, &ChannelInfo)> = channels
            .iter()
            .filter(|(_, c)| kind_of(&c.schema) == Kind::CameraInfo)
            .map(|(&key, c)| (key, c))
            .collect();
        let has_messages = |key: u32| !index.messages_of(key).is_empty();
        let (info, info_choice) = match forced {
            Some(wanted) => {
                let (key, _) = infos
                    .iter()
                    .find(|(_, c)| c.topic == wanted)
                    .ok_or_else(|| {
                        let names: Vec<&str> =
                            infos.iter().map(|(_, c)| c.topic.as_str()).collect();
                        FormatError::new(format!(
                            "--camera-info {wanted}: no such sensor_msgs/CameraInfo topic; the \
                             bag has {}",
                            if names.is_empty() {
                                "none".to_owned()
                            } else {
                                names.join(", ")
                            }
                        ))
                    })?;
                if !has_messages(*key) {
                    return Err(FormatError::new(format!(
                        "--camera-info {wanted}: the topic has no message"
                    )));
                }
                (*key, InfoChoice::Forced)
            }
            None => infos
                .iter()
                .find(|(_, c)| c.topic == expected_info)
                .map(|(key, _)| (*key, InfoChoice::Own))
                .or_else(|| {
                    // Another camera's, only to say which one the bag has.
                    let others: Vec<&(u32, &ChannelInfo)> =
                        infos.iter().filter(|(key, _)| has_messages(*key)).collect();
                    others
                        .iter()
                        .copied()
                        .find(|(_, c)| is_depth_topic(&c.topic))
                        .or_else(|| others.first().copied())
                        .map(|(key, _)| (*key, InfoChoice::Other))
                })
                .filter(|(key, _)| has_messages(*key))
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "{depth_topic}: no camera_info to deproject it with (looked for \
                         {expected_info})"
                    ))
                })?,
        };
        let mut colours: Vec<(u32, &ChannelInfo)> = channels
            .iter()
            .filter(|(key, c)| {
                **key != depth
                    && matches!(kind_of(&c.schema), Kind::Image | Kind::CompressedImage)
                    && !is_depth_topic(&c.topic)
            })
            .map(|(&key, c)| (key, c))
            .collect();
        // A colour image's camera_info is the one of its own namespace.
        let own_info = |topic: &str| {
            let wanted = format!("{}/camera_info", camera_namespace(topic));
            infos
                .iter()
                .find(|(key, c)| c.topic == wanted && has_messages(*key))
                .map(|(key, _)| *key)
        };
        colours.sort_by_key(|(_, c)| {
            (
                !c.topic.to_ascii_lowercase().contains("color"),
                own_info(&c.topic).is_none(),
                kind_of(&c.schema) != Kind::Image,
            )
        });
        let colour = colours.first();
        Ok(DepthCompanions {
            info,
            info_choice,
            colour: colour.map(|(key, _)| *key),
            colour_info: colour.and_then(|(_, c)| own_info(&c.topic)),
        })
    }

    /// Refuses a camera_info that is not the depth image's own: of another namespace, or of
    /// another frame than the depth images' (`frames`, decoded `infos`). A forced one is
    /// kept, and the note returned says so.
    pub(super) fn check_frames(
        &self,
        channels: &BTreeMap<u32, ChannelInfo>,
        depth: u32,
        frames: &[FrameRef],
        infos: &[&CameraInfo],
    ) -> Result<Option<String>, FormatError> {
        let topic_of = |key: u32| channels.get(&key).map_or("", |c| c.topic.as_str());
        let (depth_topic, info_topic) = (topic_of(depth), topic_of(self.info));
        let frames_text = |ids: Vec<&str>| {
            let mut ids = ids;
            ids.sort_unstable();
            ids.dedup();
            match &ids[..] {
                [] => "none".to_owned(),
                [""] => "none (empty frame_id)".to_owned(),
                _ => ids.join(", "),
            }
        };
        let depth_frames: Vec<&str> = frames.iter().map(|f| f.frame_id.as_str()).collect();
        let info_frames: Vec<&str> = infos.iter().map(|i| tf_frame(&i.frame_id)).collect();
        let (depth_text, info_text) = (
            frames_text(depth_frames.clone()),
            frames_text(info_frames.clone()),
        );
        let same_frame = {
            let mut all = depth_frames;
            all.extend(info_frames);
            all.windows(2).all(|pair| pair[0] == pair[1])
        };
        let what = format!(
            "depth {depth_topic} (frame {depth_text}) with camera_info {info_topic} (frame {info_text})"
        );
        match self.info_choice {
            InfoChoice::Forced => Ok(Some(format!("camera_info forced by --camera-info: {what}"))),
            InfoChoice::Own if same_frame => Ok(None),
            InfoChoice::Own => Err(FormatError::new(format!(
                "{what}: the frames differ, and a camera_info belongs to the image of its own \
                 frame; give --camera-info {info_topic} to use it anyway"
            ))),
            InfoChoice::Other => Err(FormatError::new(format!(
                "{what}: {depth_topic} has no camera_info of its own ({}/camera_info), and \
                 another camera's is never used silently; give --camera-info {info_topic} to \
                 use it anyway",
                camera_namespace(depth_topic)
            ))),
        }
    }

    /// The depth source, given the decoded camera_info messages (the depth camera's and the
    /// colour camera's) and the colour images' header stamps and frames.
    pub(super) fn source(
        &self,
        index: &BagIndex,
        channels: &BTreeMap<u32, ChannelInfo>,
        depth: u32,
        infos: Vec<CameraInfo>,
        colour_headers: Vec<(u64, String)>,
        colour_infos: Vec<CameraInfo>,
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
                let (colour_stamps, frame_ids): (Vec<u64>, Vec<String>) = colour_headers
                    .into_iter()
                    .map(|(stamp, frame_id)| (stamp, tf_frame(&frame_id).to_owned()))
                    .unzip();
                Some(ColourSource {
                    kind: kind_of(&colour_channel.schema),
                    wire: Wire::of(colour_channel)?,
                    topic: colour_channel.topic.clone(),
                    stamps: StampIndex::new(colour_stamps.iter().copied()),
                    messages: colour_stamps
                        .into_iter()
                        .zip(index.messages_of(key).iter().copied())
                        .collect(),
                    frame_ids,
                    info_topic: match self.colour_info {
                        Some(info) => Some(channel(info)?.topic.clone()),
                        None => None,
                    },
                    infos: colour_infos,
                })
            }
            None => None,
        };
        Ok(DepthSource {
            kind: kind_of(&depth_channel.schema),
            wire: Wire::of(depth_channel)?,
            info_topic: channel(self.info)?.topic.clone(),
            info_stamps: StampIndex::new(infos.iter().map(|info| info.stamp_ns)),
            infos,
            colour,
            lenses: Default::default(),
        })
    }
}
