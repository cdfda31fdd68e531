//! The cameras of a depth channel's frames: each distinct camera_info's lens worked out once
//! (its ray table, when its distortion bends rays) and reused for every frame, and how the
//! colour stream goes with the depth: laid pixel for pixel when it is of the depth image's own
//! frame (aligned), else registered through TF with the colour camera's own camera_info.

use super::MATCH_WINDOW_NS;
use crate::formats::bag::camera_info::CameraInfo;
use crate::model::Cloud;
use crate::perception::camera_model::{CameraModel, Distortion};
use crate::perception::deproject::{ColourImage, DepthImage};
use crate::perception::registration::{
    ColourCamera, ColourLens, DepthLens, deproject_lens_into, register_colours,
};
use nalgebra::Isometry3;
use std::sync::{Arc, Mutex};

/// The most lenses of each kind kept: a bag whose camera_info changes at every message must
/// not make us hold a table per message (a distorted lens's tables are about 12 MB for a
/// 1280 x 720 colour camera, 48 MB at most; a depth ray table 8 bytes a pixel). A bag that
/// cycles through more distinct camera_infos than this makes a lens per frame instead (61 ms
/// for a 1280 x 720 `Inverse Brown Conrady` colour lens): slow, never unbounded.
const MOST_LENSES: usize = 4;

/// The lenses made so far, one per distinct camera_info: the depth camera's and the colour
/// camera's, the [`MOST_LENSES`] last used of each.
#[derive(Default)]
pub(super) struct Lenses {
    made: Mutex<Vec<(CameraInfo, Arc<DepthLens>)>>,
    colour_made: Mutex<Vec<(CameraInfo, Arc<ColourLens>)>>,
}

impl Lenses {
    /// The lens of `info`: made once for each distinct camera_info, then reused.
    pub(super) fn lens(&self, info: &CameraInfo) -> Result<Arc<DepthLens>, String> {
        lens_for(&self.made, info, || lens_of(info))
    }

    /// The colour lens of `info` (a colour camera's camera_info), made once for each distinct
    /// camera_info, then reused.
    pub(super) fn colour_lens(&self, info: &CameraInfo) -> Result<Arc<ColourLens>, String> {
        lens_for(&self.colour_made, info, || {
            Ok(ColourLens::new(model_of(info)?))
        })
    }
}

/// The lens of `info` among `made` (the last used last), or `make`'s, which replaces the
/// least recently used one when [`MOST_LENSES`] are kept.
fn lens_for<Lens>(
    made: &Mutex<Vec<(CameraInfo, Arc<Lens>)>>,
    info: &CameraInfo,
    make: impl FnOnce() -> Result<Lens, String>,
) -> Result<Arc<Lens>, String> {
    let mut made = made.lock().map_err(|_| "a lens maker stopped")?;
    if let Some(at) = made.iter().position(|(known, _)| known.same_camera(info)) {
        let used = made.remove(at);
        let lens = used.1.clone();
        made.push(used);
        return Ok(lens);
    }
    let lens = Arc::new(make()?);
    if made.len() >= MOST_LENSES {
        made.remove(0);
    }
    made.push((info.clone(), lens.clone()));
    Ok(lens)
}

/// A camera_info's model: all-zero coefficients are a pinhole as they always were (whatever
/// the model's name, but for the fisheye model, whose zero coefficients still bend rays);
/// else its model, refused when it is unknown or cannot be inverted over the image.
pub(super) fn model_of(info: &CameraInfo) -> Result<CameraModel, String> {
    let fisheye = matches!(
        info.distortion_model
            .trim()
            .to_ascii_lowercase()
            .replace([' ', '-'], "_")
            .as_str(),
        "equidistant" | "fisheye" | "kannala_brandt" | "kannala_brandt4"
    );
    if info.distortion.iter().all(|&c| c == 0.0) && !fisheye {
        let pinhole = info.intrinsics().map_err(|e| e.to_string())?;
        return Ok(CameraModel {
            pinhole,
            distortion: Distortion::None,
        });
    }
    info.camera_model().map_err(|e| e.to_string())
}

fn lens_of(info: &CameraInfo) -> Result<DepthLens, String> {
    DepthLens::new(model_of(info)?).map_err(|e| e.to_string())
}

/// How the colour stream goes with the depth frames.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ColourUse {
    /// No colour: the reason.
    None { why: String },
    /// The colour image is of the depth image's own frame: laid pixel for pixel.
    Aligned { topic: String },
    /// The colour image is of another frame: each depth point projected into it.
    Registered {
        topic: String,
        info_topic: String,
        colour_frame: String,
        depth_frame: String,
    },
}

impl ColourUse {
    /// What a plan's notes say (none for an aligned stream, as before).
    pub fn note(&self) -> Option<String> {
        match self {
            ColourUse::None { why } => Some(format!("no colour: {why}")),
            ColourUse::Aligned { .. } => None,
            ColourUse::Registered {
                topic,
                info_topic,
                colour_frame,
                depth_frame,
            } => Some(format!(
                "colour from {topic} registered onto the depth image: each point moved by TF \
                 {depth_frame} -> {colour_frame} and projected with {info_topic}, nearest pixel"
            )),
        }
    }

    /// `aligned`, `registered` or `none`.
    pub fn as_str(&self) -> &'static str {
        match self {
            ColourUse::None { .. } => "none",
            ColourUse::Aligned { .. } => "aligned",
            ColourUse::Registered { .. } => "registered",
        }
    }

    /// The colour stream used, if any.
    pub fn topic(&self) -> Option<&str> {
        match self {
            ColourUse::None { .. } => None,
            ColourUse::Aligned { topic } | ColourUse::Registered { topic, .. } => Some(topic),
        }
    }
}

/// What `info` tells of a depth channel's cameras.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DepthCameras {
    /// The depth camera's distortion model (`pinhole` without one), of its first camera_info.
    pub depth_model: String,
    /// The colour camera's model, when its camera_info was read.
    pub colour_model: Option<String>,
    pub colour: ColourUse,
}

/// The name `info` gives a camera_info's model (`pinhole` when it has no distortion).
pub(super) fn model_name(info: &CameraInfo) -> String {
    match model_of(info) {
        Ok(model) if model.distortion == Distortion::None => "pinhole".to_owned(),
        Ok(model) => model.distortion.name().to_owned(),
        Err(_) => format!("{} (not usable)", info.distortion_model),
    }
}

impl super::OpenBag {
    /// Whether the depth frames are coloured (aligned or registered).
    pub(super) fn has_colour(&self) -> bool {
        self.colour_topic.is_some()
            && self
                .cameras
                .as_ref()
                .is_none_or(|c| !matches!(c.colour, ColourUse::None { .. }))
    }
}

impl super::DepthSource {
    /// Whether colour message `at` is of another frame than the depth image's `depth_frame`
    /// (an empty frame is taken as the depth's own) and so is registered.
    pub(super) fn registers(&self, at: usize, depth_frame: &str) -> bool {
        let Some(colour) = &self.colour else {
            return false;
        };
        let colour_frame = colour.frame_ids.get(at).map_or("", String::as_str);
        !colour_frame.is_empty() && !depth_frame.is_empty() && colour_frame != depth_frame
    }

    /// How colour goes with the depth frames `frames`, as their first messages show.
    pub(super) fn cameras(&self, frames: &[super::FrameRef]) -> DepthCameras {
        let depth_model = self
            .infos
            .first()
            .map_or_else(|| "unknown".to_owned(), model_name);
        let Some(colour) = &self.colour else {
            return DepthCameras {
                depth_model,
                colour_model: None,
                colour: ColourUse::None {
                    why: "the bag has no colour image topic".to_owned(),
                },
            };
        };
        let colour_model = colour.infos.first().map(model_name);
        let depth_frame = frames.first().map_or("", |f| f.frame_id.as_str());
        let colour_frame = colour.frame_ids.first().map_or("", String::as_str);
        let use_of = if !self.registers(0, depth_frame) {
            ColourUse::Aligned {
                topic: colour.topic.clone(),
            }
        } else {
            match (&colour.info_topic, colour.infos.is_empty()) {
                (Some(info_topic), false) => ColourUse::Registered {
                    topic: colour.topic.clone(),
                    info_topic: info_topic.clone(),
                    colour_frame: colour_frame.to_owned(),
                    depth_frame: depth_frame.to_owned(),
                },
                _ => ColourUse::None {
                    why: format!(
                        "{} is of frame {colour_frame}, not the depth image's {depth_frame}, and \
                         has no camera_info of its own ({}/camera_info) to register it with",
                        colour.topic,
                        super::camera_namespace(&colour.topic)
                    ),
                },
            }
        };
        DepthCameras {
            depth_model,
            colour_model,
            colour: use_of,
        }
    }

    /// A depth image's cloud in its optical frame, through `lens`, coloured by
    /// `colour_image` (message `at` of the colour topic): laid pixel for pixel when it is of
    /// the depth's own frame, else registered (moved by TF into the colour camera's optical
    /// frame at the frame's stamp and projected with the colour camera_info nearest it); no
    /// colour when the colour camera has no camera_info.
    pub(super) fn lens_cloud(
        &self,
        bag: &super::OpenBag,
        frame: &super::FrameRef,
        stamp: u64,
        depth: &DepthImage,
        lens: &DepthLens,
        colour_image: Option<(usize, ColourImage)>,
    ) -> Result<Cloud, String> {
        let (aligned, to_register) = match colour_image {
            Some((at, image)) if self.registers(at, &frame.frame_id) => (None, Some((at, image))),
            Some((_, image)) => (Some(image), None),
            None => (None, None),
        };
        let mut cloud = deproject_lens_into(depth, lens, aligned, &Isometry3::identity())
            .map_err(|e| e.to_string())?;
        cloud.frame_id = frame.frame_id.clone();
        cloud.timestamp_ns = Some(stamp);
        if let (Some((at, image)), Some(colour)) = (to_register, &self.colour) {
            let stamps = super::StampIndex::new(colour.infos.iter().map(|info| info.stamp_ns));
            let Some(info_number) = (stamps.nearest(stamp, MATCH_WINDOW_NS))
                .or_else(|| stamps.nearest(stamp, u64::MAX))
            else {
                return Ok(cloud);
            };
            let info_topic = colour.info_topic.as_deref().unwrap_or("");
            let colour_lens = (self.lenses)
                .colour_lens(&colour.infos[info_number])
                .map_err(|e| format!("{info_topic}: message {info_number}: {e}"))?;
            let colour_frame = colour.frame_ids.get(at).map_or("", String::as_str);
            let colour_from_depth = bag
                .tf
                .lookup(colour_frame, &frame.frame_id, stamp)
                .map_err(|e| {
                    format!("cannot register {} onto the depth image: {e}", colour.topic)
                })?;
            let (colours, _) = register_colours(
                &cloud,
                &ColourCamera {
                    lens: &colour_lens,
                    image: &image,
                    colour_from_depth: &colour_from_depth,
                },
            );
            cloud.colours = Some(colours);
        }
        Ok(cloud)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(fx: f64) -> CameraInfo {
        CameraInfo {
            stamp_ns: 0,
            frame_id: "camera".into(),
            width: 64,
            height: 48,
            distortion_model: "plumb_bob".into(),
            distortion: vec![0.1, -0.05, 0.001, 0.0005, 0.0],
            k: [fx, 0.0, 31.5, 0.0, fx, 23.5, 0.0, 0.0, 1.0],
        }
    }

    /// A camera_info that changes at every message keeps at most `MOST_LENSES` lenses of each
    /// kind, and a lens still in use is reused, not made again.
    #[test]
    fn the_lenses_kept_are_bounded_and_the_last_used_stay() {
        let lenses = Lenses::default();
        let first = lenses.lens(&info(50.0)).expect("a lens");
        let first_colour = lenses.colour_lens(&info(50.0)).expect("a lens");
        let second = lenses.lens(&info(51.0)).expect("a lens");
        for step in 1..40 {
            lenses.lens(&info(50.0 + f64::from(step))).expect("a lens");
            lenses
                .colour_lens(&info(50.0 + f64::from(step)))
                .expect("a lens");
            // The first one, used again at every step, is never the least recently used.
            assert!(Arc::ptr_eq(
                &first,
                &lenses.lens(&info(50.0)).expect("a lens")
            ));
            let again = lenses.colour_lens(&info(50.0)).expect("a lens");
            assert!(Arc::ptr_eq(&first_colour, &again));
        }
        assert_eq!(lenses.made.lock().expect("lock").len(), MOST_LENSES);
        assert_eq!(lenses.colour_made.lock().expect("lock").len(), MOST_LENSES);
        // The last one made is kept; one that fell out long ago is made anew.
        let last = lenses.lens(&info(89.0)).expect("a lens");
        assert!(Arc::ptr_eq(
            &last,
            &lenses.lens(&info(89.0)).expect("a lens")
        ));
        let second_again = lenses.lens(&info(51.0)).expect("a lens");
        assert!(!Arc::ptr_eq(&second, &second_again));
        assert_eq!(second_again.model.pinhole.fx, 51.0);
    }
}
