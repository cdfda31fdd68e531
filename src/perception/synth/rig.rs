//! The synthetic camera rig: the depth camera and the colour camera, each with its pinhole
//! and lens, and where the colour camera sits. By default both are the virtual D435's
//! pinhole and the depth is aligned to the colour (one optical frame); a rig may give the
//! colour camera its own pose and size, and both lenses a distortion model, as an unaligned
//! recording (`realsense2_camera`'s default) has them. The colour image is rendered through
//! the colour camera's own lens, so the colour each depth point must take is exact.

use super::{CENTER_U, CENTER_V, FOCAL_PX, HEIGHT, Random, Scene, WIDTH, intersect};
use crate::perception::camera_model::{CameraModel, RayTable};
use crate::perception::deproject::{ColourImage, Intrinsics};
use nalgebra::{Isometry3, Point3};

/// One camera of the rig: its model and what its camera_info says of the lens.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthCamera {
    pub model: CameraModel,
    /// The camera_info's `distortion_model` and `d`.
    pub distortion_model: String,
    pub coefficients: Vec<f64>,
}

/// Why a rig cannot be made or written: a distortion it has no coefficients for, or a lens
/// the reader would refuse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    #[error("unknown distortion `{name}` (known: {known})")]
    UnknownDistortion { name: String, known: String },
    #[error(transparent)]
    Lens(#[from] crate::perception::camera_model::CameraModelError),
}

impl SynthCamera {
    fn new(pinhole: Intrinsics, name: &str, coefficients: &[f64]) -> Result<SynthCamera, RigError> {
        let k = [
            pinhole.fx, 0.0, pinhole.cx, 0.0, pinhole.fy, pinhole.cy, 0.0, 0.0, 1.0,
        ];
        let model =
            CameraModel::from_camera_info(name, coefficients, &k, pinhole.width, pinhole.height)?;
        Ok(SynthCamera {
            model,
            distortion_model: name.to_owned(),
            coefficients: coefficients.to_vec(),
        })
    }

    /// Every pixel's ray `(x, y)`, row-major (NaN where the lens sees nothing); `None` for a
    /// pinhole, whose rays follow from `K`.
    pub fn rays(&self) -> Result<Option<Vec<[f64; 2]>>, RigError> {
        if self.model.distortion == crate::perception::camera_model::Distortion::None {
            return Ok(None);
        }
        // Checked like any camera_info's: a rig the reader would refuse is not written.
        RayTable::new(&self.model)?;
        let Intrinsics { width, height, .. } = self.model.pinhole;
        Ok(Some(
            (0..height)
                .flat_map(|v| (0..width).map(move |u| (u, v)))
                .map(|(u, v)| {
                    let pixel = [f64::from(u), f64::from(v)];
                    if self.model.beyond_view(pixel) {
                        return [f64::NAN; 2];
                    }
                    self.model.ray(pixel).unwrap_or([f64::NAN; 2])
                })
                .collect(),
        ))
    }
}

/// The depth and colour cameras of a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub depth: SynthCamera,
    pub colour: SynthCamera,
    /// The colour optical frame in the depth optical frame; `None`: aligned, the colour
    /// image is the depth camera's own.
    pub depth_from_colour: Option<Isometry3<f64>>,
}

/// The distortion models a rig can give its lenses, with the depth and the colour camera's
/// coefficients (of the size real cameras have).
pub const RIG_DISTORTIONS: [(&str, [f64; 8], [f64; 8]); 5] = [
    (
        "plumb_bob",
        [-0.04, 0.02, 0.0005, -0.0004, 0.0, 0.0, 0.0, 0.0],
        [0.11, -0.22, 0.0012, -0.0009, 0.09, 0.0, 0.0, 0.0],
    ),
    (
        "rational_polynomial",
        [0.2, -0.05, 0.0005, -0.0003, 0.005, 0.22, -0.03, 0.01],
        [0.25, -0.06, -0.0004, 0.0006, 0.008, 0.27, -0.04, 0.012],
    ),
    (
        "equidistant",
        [-0.01, 0.02, -0.01, 0.002, 0.0, 0.0, 0.0, 0.0],
        [0.03, -0.01, 0.005, -0.001, 0.0, 0.0, 0.0, 0.0],
    ),
    (
        "Brown Conrady",
        [-0.05, 0.03, 0.0008, 0.0002, -0.01, 0.0, 0.0, 0.0],
        [0.09, -0.18, 0.0007, -0.0011, 0.07, 0.0, 0.0, 0.0],
    ),
    (
        "Inverse Brown Conrady",
        [-0.05, 0.06, 0.0005, -0.0007, -0.02, 0.0, 0.0, 0.0],
        [-0.055, 0.065, -0.0009, 0.0004, -0.021, 0.0, 0.0, 0.0],
    ),
];

/// How many coefficients a model's camera_info carries.
fn coefficient_count(name: &str) -> usize {
    match name {
        "rational_polynomial" => 8,
        "equidistant" => 4,
        _ => 5,
    }
}

impl Rig {
    /// The virtual D435 as the aligned recordings have it: one pinhole, one frame.
    pub fn aligned() -> Rig {
        let pinhole = super::intrinsics();
        let camera = SynthCamera {
            model: CameraModel {
                pinhole,
                distortion: crate::perception::camera_model::Distortion::None,
            },
            distortion_model: "plumb_bob".to_owned(),
            coefficients: vec![0.0; 5],
        };
        Rig {
            depth: camera.clone(),
            colour: camera,
            depth_from_colour: None,
        }
    }

    /// A rig with `distortion` (one of [`RIG_DISTORTIONS`]) on both lenses, and a colour
    /// camera of its own at `depth_from_colour` and of `colour_size` (its pinhole scaled
    /// from the depth's, its centre off by a fraction of a pixel). Without a pose or a size
    /// the colour is aligned to the depth (one camera, one lens).
    pub fn new(
        distortion: Option<&str>,
        colour_size: Option<(u32, u32)>,
        depth_from_colour: Option<Isometry3<f64>>,
    ) -> Result<Rig, RigError> {
        let coefficients = match distortion {
            None => None,
            Some(name) => Some(
                RIG_DISTORTIONS
                    .iter()
                    .find(|(known, _, _)| *known == name)
                    .map(|(known, depth, colour)| {
                        let count = coefficient_count(known);
                        (*known, depth[..count].to_vec(), colour[..count].to_vec())
                    })
                    .ok_or_else(|| {
                        let names: Vec<&str> = RIG_DISTORTIONS.iter().map(|(n, _, _)| *n).collect();
                        RigError::UnknownDistortion {
                            name: name.to_owned(),
                            known: names.join(", "),
                        }
                    })?,
            ),
        };
        let depth_pinhole = super::intrinsics();
        let (name, depth_d, colour_d) =
            coefficients.unwrap_or(("plumb_bob", vec![0.0; 5], vec![0.0; 5]));
        let depth = SynthCamera::new(depth_pinhole, name, &depth_d)?;
        if colour_size.is_none() && depth_from_colour.is_none() {
            return Ok(Rig {
                colour: depth.clone(),
                depth,
                depth_from_colour: None,
            });
        }
        let (width, height) = colour_size.unwrap_or((depth_pinhole.width, depth_pinhole.height));
        let scale = f64::from(width) / f64::from(depth_pinhole.width);
        let colour_pinhole = Intrinsics {
            fx: FOCAL_PX * 1.04 * scale,
            fy: FOCAL_PX * 1.045 * scale,
            cx: f64::from(width) / 2.0 - 0.5 + 0.37,
            cy: f64::from(height) / 2.0 - 0.5 - 0.21,
            width,
            height,
        };
        Ok(Rig {
            depth,
            colour: SynthCamera::new(colour_pinhole, name, &colour_d)?,
            depth_from_colour: Some(depth_from_colour.unwrap_or_else(Isometry3::identity)),
        })
    }

    /// Whether the colour is of another camera than the depth.
    pub fn is_aligned(&self) -> bool {
        self.depth_from_colour.is_none()
    }
}

/// The depth pinhole's ray of pixel `(u, v)` (what [`super::render`] casts).
pub(super) fn pinhole_ray(u: usize, v: usize) -> [f64; 2] {
    [
        (u as f64 - CENTER_U) / FOCAL_PX,
        (v as f64 - CENTER_V) / FOCAL_PX,
    ]
}

/// The colour image the colour camera sees of `scene` from `roi_from_colour`: each pixel
/// the colour of the nearest surface along its ray (the texture's shade seeded by `seed`),
/// a dark grey background where nothing is hit (no range limit: colour sees far).
/// `rays` are the camera's [`SynthCamera::rays`].
pub fn render_colour(
    scene: &Scene,
    camera: &SynthCamera,
    rays: Option<&[[f64; 2]]>,
    roi_from_colour: &Isometry3<f64>,
    seed: u64,
) -> ColourImage {
    const BACKGROUND: [u8; 3] = [40, 40, 40];
    let mut random = Random::new(seed ^ 0xC010_0C01);
    let Intrinsics { width, height, .. } = camera.model.pinhole;
    let origin = Point3::from(roi_from_colour.translation.vector);
    let mut rgb = Vec::with_capacity(width as usize * height as usize);
    for v in 0..height {
        for u in 0..width {
            let [x, y] = match rays {
                Some(rays) => rays
                    .get(v as usize * width as usize + u as usize)
                    .copied()
                    .unwrap_or([f64::NAN; 2]),
                None => {
                    let pinhole = camera.model.pinhole;
                    [
                        (f64::from(u) - pinhole.cx) / pinhole.fx,
                        (f64::from(v) - pinhole.cy) / pinhole.fy,
                    ]
                }
            };
            if !(x.is_finite() && y.is_finite()) {
                rgb.push(BACKGROUND);
                continue;
            }
            let direction =
                (roi_from_colour.rotation * nalgebra::Vector3::new(x, y, 1.0)).normalize();
            let hit = scene
                .objects
                .iter()
                .filter_map(|object| {
                    intersect(&object.shape, &origin, &direction).map(|t| (t, object))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            rgb.push(match hit {
                Some((_, object)) => {
                    let shade = 1.0 + object.texture * (2.0 * random.unit() - 1.0);
                    object
                        .colour
                        .map(|c| (f64::from(c) * shade).round().clamp(0.0, 255.0) as u8)
                }
                None => BACKGROUND,
            });
        }
    }
    ColourImage { width, height, rgb }
}

/// Every depth pixel's ray through `rig`'s depth lens (the pinhole's when it has none).
pub fn depth_rays(rig: &Rig) -> Result<Vec<[f64; 2]>, RigError> {
    Ok(match rig.depth.rays()? {
        Some(rays) => rays,
        None => (0..HEIGHT)
            .flat_map(|v| (0..WIDTH).map(move |u| pinhole_ray(u, v)))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_distortion_makes_a_rig_whose_lenses_invert() {
        for (name, _, _) in RIG_DISTORTIONS {
            let rig = Rig::new(
                Some(name),
                Some((640, 480)),
                Some(Isometry3::translation(0.015, 0.0, 0.0)),
            )
            .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(rig.depth.rays().expect("depth").is_some(), "{name}");
            assert!(rig.colour.rays().expect("colour").is_some(), "{name}");
        }
    }
}
