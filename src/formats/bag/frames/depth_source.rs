//! A depth channel's messages made into frames: each depth image with the lens of the
//! camera_info nearest its stamp and the colour image of its stamp; counted for `info`
//! without its colour; deprojected (and coloured, aligned or registered) for a plan.

use super::{DepthFrameError, DepthSource, FrameRef, MATCH_WINDOW_NS, OpenBag, image_message};
use crate::formats::bag::Frame;
use crate::formats::bag::frames::DetectionMatch;
use crate::formats::bag::image::DepthPixels;
use crate::formats::bag::point_cloud2::CloudSummary;
use crate::perception::deproject::Intrinsics;
use crate::perception::depth_summary::{DepthSummary, summarize, summarize_millimetres};
use crate::perception::raw_frame::RawFrame;
use crate::perception::registration::{DepthLens, deproject_lens_into};
use nalgebra::Isometry3;
use std::sync::Arc;

impl DepthSource {
    /// A depth message's image in the unit it holds, the lens of the camera_info nearest its
    /// stamp, and the stamp.
    fn depth_pixels_of(
        &self,
        data: &[u8],
    ) -> Result<(DepthPixels, Arc<DepthLens>, u64), DepthFrameError> {
        let image = image_message(self.kind, &self.wire, data)?;
        let stamp = image.stamp_ns();
        let info_number = (self.info_stamps)
            .nearest(stamp, MATCH_WINDOW_NS)
            .or_else(|| self.info_stamps.nearest(stamp, u64::MAX))
            .ok_or(DepthFrameError::NoCameraInfo)?;
        let lens = self.lenses.lens(&self.infos[info_number]).map_err(|why| {
            DepthFrameError::Lens(format!("{}: message {info_number}: {why}", self.info_topic))
        })?;
        let depth = image.depth_pixels()?;
        Ok((depth, lens, stamp))
    }

    /// A depth message's points counted and bounded in its optical frame (the colour image
    /// is not read: `colour` says whether the bag has one). Millimetres are counted as they
    /// are, never turned into metres pixel by pixel; a lens that bends rays is deprojected
    /// through its ray table.
    pub(super) fn summary(
        &self,
        frame: &FrameRef,
        data: &[u8],
        colour: bool,
    ) -> Result<CloudSummary, DepthFrameError> {
        let (depth, lens, stamp) = self.depth_pixels_of(data)?;
        let (width, height) = depth.size();
        let intrinsics = lens.model.pinhole;
        let counted = match (&depth, &lens.rays) {
            (_, Some(_)) => {
                let cloud =
                    deproject_lens_into(&depth.into_metres(), &lens, None, &Isometry3::identity())?;
                Ok(DepthSummary {
                    finite: cloud.finite_count(),
                    bounds: cloud.bounds(),
                })
            }
            (
                DepthPixels::Millimetres {
                    width,
                    height,
                    depth_mm,
                },
                None,
            ) => summarize_millimetres((*width, *height), depth_mm, &intrinsics),
            (DepthPixels::Metres(depth), None) => summarize(depth, &intrinsics),
        }?;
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

    /// One depth message (`data`) as read: its image with the camera_info nearest its stamp
    /// and the colour image of its stamp; or, for a lens that bends rays or a colour image
    /// of another frame, its cloud in its optical frame, deprojected and coloured (see
    /// [`Self::lens_cloud`]).
    pub(super) fn raw_frame(
        &self,
        bag: &OpenBag,
        frame: &FrameRef,
        data: &[u8],
    ) -> Result<RawFrame, DepthFrameError> {
        self.read_frame(bag, frame, data).map(|(raw, _)| raw)
    }

    /// [`Self::raw_frame`], with the depth camera's pinhole.
    fn read_frame(
        &self,
        bag: &OpenBag,
        frame: &FrameRef,
        data: &[u8],
    ) -> Result<(RawFrame, Intrinsics), DepthFrameError> {
        let (depth, lens, stamp) = self.depth_pixels_of(data)?;
        let depth = depth.into_metres();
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
            (Some(colour), Some((at, data))) => Some((
                *at,
                image_message(colour.kind, &colour.wire, data)
                    .and_then(|message| message.colour())
                    .map_err(|source| DepthFrameError::Colour {
                        topic: colour.topic.clone(),
                        number: *at,
                        source,
                    })?,
            )),
            _ => None,
        };
        let registered = colour_image
            .as_ref()
            .is_some_and(|(at, _)| self.registers(*at, &frame.frame_id));
        if lens.rays.is_some() || registered {
            let cloud = self
                .lens_cloud(bag, frame, stamp, &depth, &lens, colour_image)
                .map_err(DepthFrameError::Lens)?;
            return Ok((RawFrame::Cloud(cloud), lens.model.pinhole));
        }
        let raw = RawFrame::Depth {
            depth,
            intrinsics: lens.model.pinhole,
            colour: colour_image.map(|(_, image)| image),
            frame_id: frame.frame_id.clone(),
            stamp_ns: stamp,
        };
        Ok((raw, lens.model.pinhole))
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
        let (raw, intrinsics) = self.read_frame(bag, frame, data)?;
        let (width, height) = match &raw {
            RawFrame::Depth { depth, .. } => (depth.width, depth.height),
            RawFrame::Cloud(cloud) => cloud.organized.unwrap_or((cloud.len() as u32, 1)),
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
