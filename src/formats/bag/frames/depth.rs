//! A depth message made a frame: its image, the camera_info nearest its stamp and the colour
//! image of its stamp, deprojected (or only counted) in the frame it is placed in.

use super::*;

/// A kept image message decoded (a ROS message's pixels still borrowed).
pub(super) fn image_message<'a>(
    kind: Kind,
    wire: &Wire,
    data: &'a [u8],
) -> Result<ImageMessage<'a>, MessageError> {
    wire.image(kind == Kind::Image, data)
}

/// The parent namespace of an image topic: `/a/b/image_raw/compressedDepth` -> `/a/b`.
pub(super) fn camera_namespace(topic: &str) -> &str {
    let topic = topic
        .strip_suffix("/compressedDepth")
        .or_else(|| topic.strip_suffix("/compressed"))
        .unwrap_or(topic);
    topic
        .rsplit_once('/')
        .map_or("", |(namespace, _)| namespace)
}

impl DepthSource {
    /// A depth message's image, the pinhole of the camera_info nearest its stamp, and the
    /// stamp.
    pub(super) fn depth_of(
        &self,
        data: &[u8],
    ) -> Result<(DepthImage, Intrinsics, u64), DepthFrameError> {
        let (depth, intrinsics, stamp) = self.depth_pixels_of(data)?;
        Ok((depth.into_metres(), intrinsics, stamp))
    }

    /// [`Self::depth_of`] in the unit the image holds.
    pub(super) fn depth_pixels_of(
        &self,
        data: &[u8],
    ) -> Result<(DepthPixels, Intrinsics, u64), DepthFrameError> {
        let image = image_message(self.kind, &self.wire, data)?;
        let stamp = image.stamp_ns();
        let info_number = (self.info_stamps)
            .nearest(stamp, MATCH_WINDOW_NS)
            .or_else(|| self.info_stamps.nearest(stamp, u64::MAX))
            .ok_or(DepthFrameError::NoCameraInfo)?;
        let intrinsics =
            self.infos[info_number]
                .intrinsics()
                .map_err(|source| DepthFrameError::CameraInfo {
                    topic: self.info_topic.clone(),
                    number: info_number,
                    source,
                })?;
        let depth = image.depth_pixels()?;
        Ok((depth, intrinsics, stamp))
    }

    /// A depth message's points counted and bounded in its optical frame (the colour image
    /// is not read: `colour` says whether the bag has one). Millimetres are counted as they
    /// are, never turned into metres pixel by pixel.
    pub(super) fn summary(
        &self,
        frame: &FrameRef,
        data: &[u8],
        colour: bool,
    ) -> Result<CloudSummary, DepthFrameError> {
        let (depth, intrinsics, stamp) = self.depth_pixels_of(data)?;
        let counted = match &depth {
            DepthPixels::Millimetres {
                width,
                height,
                depth_mm,
            } => summarize_millimetres((*width, *height), depth_mm, &intrinsics),
            DepthPixels::Metres(depth) => summarize(depth, &intrinsics),
        }?;
        let (width, height) = depth.size();
        let mut fields: Vec<String> = ["x", "y", "z"].map(str::to_owned).to_vec();
        if colour {
            fields.push("rgb".to_owned());
        }
        Ok(CloudSummary {
            width,
            height,
            fields,
            points: width as usize * height as usize,
            finite: counted.finite,
            bounds: counted.bounds,
            colour,
            frame_id: frame.frame_id.clone(),
            stamp_ns: stamp,
        })
    }

    /// One depth message (`data`) as read: its image, the camera_info nearest its stamp and
    /// the colour image of its stamp.
    pub(super) fn raw_frame(
        &self,
        bag: &OpenBag,
        frame: &FrameRef,
        data: &[u8],
    ) -> Result<RawFrame, DepthFrameError> {
        let (depth, intrinsics, stamp) = self.depth_of(data)?;
        let colour_data = match &self.colour {
            Some(colour) => match colour.stamps.nearest(stamp, MATCH_WINDOW_NS) {
                Some(at) => Some((
                    at,
                    bag.index
                        .read(&colour.messages[at].1)
                        .map_err(DepthFrameError::ColourRead)?,
                )),
                None => None,
            },
            None => None,
        };
        let colour_image = match (&self.colour, &colour_data) {
            (Some(colour), Some((at, data))) => Some(
                image_message(colour.kind, &colour.wire, data)
                    .and_then(|message| message.colour())
                    .map_err(|source| DepthFrameError::Colour {
                        topic: colour.topic.clone(),
                        number: *at,
                        source,
                    })?,
            ),
            _ => None,
        };
        Ok(RawFrame::Depth {
            depth,
            intrinsics,
            colour: colour_image,
            frame_id: frame.frame_id.clone(),
            stamp_ns: stamp,
        })
    }

    /// Deprojects one depth message (`data`) with the camera_info nearest its stamp,
    /// coloured by the colour image of its stamp, into the frame `placed` moves it to.
    pub(super) fn frame(
        &self,
        bag: &OpenBag,
        frame: &FrameRef,
        data: &[u8],
        placed: Option<Isometry3<f64>>,
    ) -> Result<Frame, DepthFrameError> {
        let raw = self.raw_frame(bag, frame, data)?;
        let (width, height, intrinsics) = match &raw {
            RawFrame::Depth {
                depth, intrinsics, ..
            } => (depth.width, depth.height, *intrinsics),
            RawFrame::Cloud(_) => return Err(DepthFrameError::NotDepth),
        };
        let target_from_sensor = placed.unwrap_or_else(Isometry3::identity);
        let cloud = raw.place(Some(&target_from_sensor))?;
        let mut fields: Vec<String> = ["x", "y", "z"].map(str::to_owned).to_vec();
        if cloud.colours.is_some() {
            fields.push("rgb".to_owned());
        }
        Ok(Frame {
            width,
            height,
            cloud,
            fields,
            log_time_ns: frame.log_time_ns,
            detections: Vec::new(),
            detection_match: DetectionMatch::NoDetections,
            intrinsics: Some(intrinsics),
            placed,
        })
    }
}
