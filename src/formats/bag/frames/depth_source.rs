//! A depth channel's messages made into frames: each depth image with the lens of the
//! camera_info nearest its stamp and the colour image of its stamp; counted for `info`
//! without its colour; deprojected (and coloured, aligned or registered) for a plan.

use super::{DepthSource, FrameRef, MATCH_WINDOW_NS, OpenBag, image_message, nearest};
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
    fn depth_pixels_of(&self, data: &[u8]) -> Result<(DepthPixels, Arc<DepthLens>, u64), String> {
        let image = image_message(self.kind, self.cdr, data)?;
        let stamp = image.stamp_ns();
        let info_stamps: Vec<u64> = self.infos.iter().map(|info| info.stamp_ns).collect();
        let info_number = nearest(&info_stamps, stamp, MATCH_WINDOW_NS)
            .or_else(|| nearest(&info_stamps, stamp, u64::MAX))
            .ok_or("no camera_info")?;
        let lens = self
            .lenses
            .lens(&self.infos[info_number])
            .map_err(|e| format!("{}: message {info_number}: {e}", self.info_topic))?;
        let depth = image.depth_pixels().map_err(|e| e.to_string())?;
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
    ) -> Result<CloudSummary, String> {
        let (depth, lens, stamp) = self.depth_pixels_of(data)?;
        let (width, height) = depth.size();
        let intrinsics = lens.model.pinhole;
        let counted = match (&depth, &lens.rays) {
            (_, Some(_)) => {
                let cloud =
                    deproject_lens_into(&depth.into_metres(), &lens, None, &Isometry3::identity())
                        .map_err(|e| e.to_string())?;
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
        }
        .map_err(|e| e.to_string())?;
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
    ) -> Result<RawFrame, String> {
        self.read_frame(bag, frame, data).map(|(raw, _)| raw)
    }

    /// [`Self::raw_frame`], with the depth camera's pinhole.
    fn read_frame(
        &self,
        bag: &OpenBag,
        frame: &FrameRef,
        data: &[u8],
    ) -> Result<(RawFrame, Intrinsics), String> {
        let (depth, lens, stamp) = self.depth_pixels_of(data)?;
        let depth = depth.into_metres();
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
            (Some(colour), Some((at, data))) => Some((
                *at,
                image_message(colour.kind, colour.cdr, data)
                    .and_then(|message| message.colour().map_err(|e| e.to_string()))
                    .map_err(|e| format!("{}: message {at}: {e}", colour.topic))?,
            )),
            _ => None,
        };
        let registered = colour_image
            .as_ref()
            .is_some_and(|(at, _)| self.registers(*at, &frame.frame_id));
        if lens.rays.is_some() || registered {
            let cloud = self.lens_cloud(bag, frame, stamp, &depth, &lens, colour_image)?;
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
    ) -> Result<Frame, String> {
        let (raw, intrinsics) = self.read_frame(bag, frame, data)?;
        let (width, height) = match &raw {
            RawFrame::Depth { depth, .. } => (depth.width, depth.height),
            RawFrame::Cloud(cloud) => cloud.organized.unwrap_or((cloud.len() as u32, 1)),
        };
        let target_from_sensor = placed.unwrap_or_else(Isometry3::identity);
        let cloud = raw
            .place(Some(&target_from_sensor))
            .map_err(|e| e.to_string())?;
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
