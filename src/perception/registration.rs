//! Depth through a lens, and colour registered onto it as `depth_image_proc`'s `register`
//! does: a depth pixel's ray comes from its camera's [`RayTable`] (or from `K` alone for a
//! pinhole), the point `(x z, y z, z)` is moved into the colour camera's optical frame,
//! projected through the colour camera's model (its distortion included) and coloured by the
//! nearest colour pixel. A point that lands outside the colour image, or behind the colour
//! camera, has no colour. The cloud keeps the depth image's grid.

use super::camera_model::{CameraModel, Distortion, RayTable};
use super::deproject::{
    ColourImage, DeprojectError, DepthImage, check, deproject_into, organized_cloud,
};
use crate::model::Cloud;
use nalgebra::Isometry3;

/// A depth camera as its frames are deprojected: its model, and its ray table when its lens
/// bends rays (a pinhole needs none: its rays follow from `K`).
#[derive(Clone, Debug, PartialEq)]
pub struct DepthLens {
    pub model: CameraModel,
    pub rays: Option<RayTable>,
}

impl DepthLens {
    /// The lens of `model`: its ray table worked out (and checked) once, unless it is a
    /// pinhole.
    pub fn new(model: CameraModel) -> Result<DepthLens, super::camera_model::CameraModelError> {
        let rays = match model.distortion {
            Distortion::None => None,
            _ => Some(RayTable::new(&model)?),
        };
        Ok(DepthLens { model, rays })
    }
}

/// The colour that goes with a depth point that no colour pixel sees.
pub const NO_COLOUR: [u8; 3] = [0, 0, 0];

/// The colour camera a depth image is registered to: its model, its image and where it is
/// (`colour_from_depth` maps points in the depth optical frame into the colour one).
#[derive(Clone, Copy, Debug)]
pub struct ColourCamera<'a> {
    pub model: &'a CameraModel,
    pub image: &'a ColourImage,
    pub colour_from_depth: &'a Isometry3<f64>,
}

/// The organized cloud of `depth` through `lens`, in the depth camera's optical frame moved
/// by `target_from_camera`. A pinhole takes [`deproject_into`]'s path unchanged.
pub fn deproject_lens_into(
    depth: &DepthImage,
    lens: &DepthLens,
    colour: Option<ColourImage>,
    target_from_camera: &Isometry3<f64>,
) -> Result<Cloud, DeprojectError> {
    let Some(rays) = &lens.rays else {
        return deproject_into(depth, &lens.model.pinhole, colour, target_from_camera);
    };
    check((depth.width, depth.height), &lens.model.pinhole)?;
    let rotation = target_from_camera.rotation.to_rotation_matrix();
    // Plain numbers for the loop: R row-major and t.
    let m = rotation.matrix();
    let r: [[f32; 3]; 3] = [0, 1, 2].map(|row| [0, 1, 2].map(|column| m[(row, column)] as f32));
    let v = target_from_camera.translation.vector;
    let t = [v.x as f32, v.y as f32, v.z as f32];
    let mut positions = Vec::with_capacity(depth.depth_m.len());
    positions.extend(depth.depth_m.iter().zip(&rays.rays).map(|(&z, &[x, y])| {
        if z > 0.0 && z.is_finite() && x.is_finite() {
            // The ray (x, y, 1) turned, scaled by z, then moved.
            [
                (r[0][0] * x + r[0][1] * y + r[0][2]) * z + t[0],
                (r[1][0] * x + r[1][1] * y + r[1][2]) * z + t[1],
                (r[2][0] * x + r[2][1] * y + r[2][2]) * z + t[2],
            ]
        } else {
            [f32::NAN; 3]
        }
    }));
    Ok(organized_cloud(depth, positions, colour))
}

/// The colour of every point of `cloud_in_depth` (organized, in the depth optical frame) as
/// the colour camera sees it: the nearest pixel of its image to where the point projects,
/// [`NO_COLOUR`] where it falls outside the image or behind the camera (or has no depth).
/// Returns the colours and how many points had one.
pub fn register_colours(
    cloud_in_depth: &Cloud,
    colour: &ColourCamera<'_>,
) -> (Vec<[u8; 3]>, usize) {
    let image = colour.image;
    let (width, height) = (i64::from(image.width), i64::from(image.height));
    let rotation = colour.colour_from_depth.rotation.to_rotation_matrix();
    let m = rotation.matrix();
    let r: [[f64; 3]; 3] = [0, 1, 2].map(|row| [0, 1, 2].map(|column| m[(row, column)]));
    let v = colour.colour_from_depth.translation.vector;
    let t = [v.x, v.y, v.z];
    let pinhole = colour.model.pinhole;
    let plain = colour.model.distortion == Distortion::None;
    let mut seen = 0usize;
    let colours = cloud_in_depth
        .positions
        .iter()
        .map(|p| {
            if !p.iter().all(|v| v.is_finite()) {
                return NO_COLOUR;
            }
            let [x, y, z] = p.map(f64::from);
            let in_colour = [
                r[0][0] * x + r[0][1] * y + r[0][2] * z + t[0],
                r[1][0] * x + r[1][1] * y + r[1][2] * z + t[1],
                r[2][0] * x + r[2][1] * y + r[2][2] * z + t[2],
            ];
            let pixel = if plain {
                // A pinhole's projection written out: the common case, kept cheap.
                (in_colour[2] > 0.0).then(|| {
                    [
                        pinhole.fx * in_colour[0] / in_colour[2] + pinhole.cx,
                        pinhole.fy * in_colour[1] / in_colour[2] + pinhole.cy,
                    ]
                })
            } else {
                colour.model.project(in_colour)
            };
            let Some([u, v]) = pixel else {
                return NO_COLOUR;
            };
            let (column, row) = (u.round(), v.round());
            if !(column >= 0.0 && row >= 0.0 && column < width as f64 && row < height as f64) {
                return NO_COLOUR;
            }
            let at = row as usize * image.width as usize + column as usize;
            match image.rgb.get(at) {
                Some(rgb) => {
                    seen += 1;
                    *rgb
                }
                None => NO_COLOUR,
            }
        })
        .collect();
    (colours, seen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::deproject::Intrinsics;

    fn model(name: &str, d: &[f64], width: u32, height: u32) -> CameraModel {
        let k = [300.0, 0.0, 20.3, 0.0, 301.0, 15.2, 0.0, 0.0, 1.0];
        CameraModel::from_camera_info(name, d, &k, width, height).expect("model")
    }

    #[test]
    fn a_pinhole_lens_deprojects_as_today() {
        let lens = DepthLens::new(model("plumb_bob", &[0.0; 5], 40, 30)).expect("lens");
        assert!(lens.rays.is_none());
        let depth = DepthImage {
            width: 40,
            height: 30,
            depth_m: (0..1200).map(|i| 0.3 + (i % 7) as f32 * 0.01).collect(),
        };
        let pose = Isometry3::translation(0.1, 0.2, 0.3);
        let through_lens = deproject_lens_into(&depth, &lens, None, &pose).expect("ok");
        let today = deproject_into(&depth, &lens.model.pinhole, None, &pose).expect("ok");
        assert_eq!(through_lens, today);
    }

    #[test]
    fn a_distorted_lens_puts_each_point_on_its_pixels_ray() {
        let lens = DepthLens::new(model(
            "plumb_bob",
            &[-0.2, 0.05, 0.001, -0.001, 0.0],
            40,
            30,
        ))
        .expect("lens");
        let depth = DepthImage {
            width: 40,
            height: 30,
            depth_m: vec![0.5; 1200],
        };
        let cloud = deproject_lens_into(&depth, &lens, None, &Isometry3::identity()).expect("ok");
        for (index, p) in cloud.positions.iter().enumerate() {
            let pixel = [(index % 40) as f64, (index / 40) as f64];
            let back = lens
                .model
                .project([f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
                .expect("in front");
            assert!(
                (back[0] - pixel[0]).hypot(back[1] - pixel[1]) < 1e-3,
                "{index}"
            );
        }
    }

    #[test]
    fn colours_come_from_the_nearest_colour_pixel_and_none_outside() {
        let colour_model = CameraModel {
            pinhole: Intrinsics {
                fx: 100.0,
                fy: 100.0,
                cx: 1.5,
                cy: 0.5,
                width: 4,
                height: 2,
            },
            distortion: Distortion::None,
        };
        let image = ColourImage {
            width: 4,
            height: 2,
            rgb: (1..9).map(|i| [i as u8, 0, 0]).collect(),
        };
        // Points at 1 m: x = (u - 1.5) / 100 lands on column u.
        let cloud = Cloud {
            positions: vec![
                [-0.015, -0.005, 1.0],
                [0.0149, 0.0049, 1.0],
                [0.5, 0.0, 1.0],
                [0.0, 0.0, -1.0],
                [f32::NAN; 3],
            ],
            colours: None,
            organized: Some((5, 1)),
            frame_id: String::new(),
            timestamp_ns: None,
        };
        let identity = Isometry3::identity();
        let (colours, seen) = register_colours(
            &cloud,
            &ColourCamera {
                model: &colour_model,
                image: &image,
                colour_from_depth: &identity,
            },
        );
        assert_eq!(
            colours,
            vec![[1, 0, 0], [8, 0, 0], NO_COLOUR, NO_COLOUR, NO_COLOUR]
        );
        assert_eq!(seen, 2);
    }
}
