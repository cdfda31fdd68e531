//! Depth through a lens, and colour registered onto it as `depth_image_proc`'s `register`
//! does: a depth pixel's ray comes from its camera's [`RayTable`] (or from `K` alone for a
//! pinhole), the point `(x z, y z, z)` is moved into the colour camera's optical frame,
//! projected through the colour camera's model (its distortion included) and coloured by the
//! nearest colour pixel. A point that lands outside the colour image, or behind the colour
//! camera, has no colour. The cloud keeps the depth image's grid.

use super::camera_model::{CameraModel, Distortion, ProjectionSeeds, RayTable, Seeded};
use super::colour_lanes::{PointCamera, colour_in_lanes, colour_through, tangential_f32};
use super::deproject::{
    ColourImage, DeprojectError, DepthImage, check, deproject_into, organized_cloud,
};
use crate::model::Cloud;
use nalgebra::Isometry3;
use wide::{CmpLt, f32x4};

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

/// A colour camera as depth is registered onto it: its model, and for a lens whose projection
/// has to be solved (`Inverse Brown Conrady`) the table that seeds the solution. Made once per
/// camera_info and reused for every frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourLens {
    pub model: CameraModel,
    pub seeds: Option<ProjectionSeeds>,
}

impl ColourLens {
    /// The lens of `model`, with its projection's seeds when it needs them.
    pub fn new(model: CameraModel) -> ColourLens {
        ColourLens {
            seeds: ProjectionSeeds::new(&model),
            model,
        }
    }
}

/// The colour that goes with a depth point that no colour pixel sees.
pub const NO_COLOUR: [u8; 3] = [0, 0, 0];

/// The colour camera a depth image is registered to: its lens, its image and where it is
/// (`colour_from_depth` maps points in the depth optical frame into the colour one).
#[derive(Clone, Copy, Debug)]
pub struct ColourCamera<'a> {
    pub lens: &'a ColourLens,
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
    // One pass over three contiguous arrays with no branch: the compiler vectorizes it.
    positions.extend(
        (depth.depth_m.iter().zip(&rays.x).zip(&rays.y)).map(|((&z, &x), &y)| {
            // No return (0, NaN, infinite) is a NaN depth, which makes every coordinate NaN,
            // as does a pixel without a ray (its x and y are NaN).
            let z = if z > 0.0 && z < f32::INFINITY {
                z
            } else {
                f32::NAN
            };
            // The ray (x, y, 1) turned, scaled by z, then moved.
            [
                (r[0][0] * x + r[0][1] * y + r[0][2]) * z + t[0],
                (r[1][0] * x + r[1][1] * y + r[1][2]) * z + t[1],
                (r[2][0] * x + r[2][1] * y + r[2][2]) * z + t[2],
            ]
        }),
    );
    Ok(organized_cloud(depth, positions, colour))
}

/// The colour of every point of `cloud_in_depth` (organized, in the depth optical frame) as
/// the colour camera sees it: the nearest pixel of its image to where the point projects,
/// [`NO_COLOUR`] where it falls outside the image or behind the camera (or has no depth).
/// Returns the colours and how many points had one.
///
/// A pinhole, `plumb_bob`, `rational_polynomial` and `Inverse Brown Conrady` colour lenses are
/// worked in `f32`, four points at a time in vector arithmetic; the points themselves are
/// `f32`, so this moves a pixel's position by a few 1e-4 pixel at most, as the points' own
/// rounding already does (and a point exactly half way between two pixels goes to the even
/// one, where `f64` takes the next). An `Inverse Brown Conrady` point whose solution in `f32`
/// fails its check, and every point of the other lenses, is solved alone in `f64`.
pub fn register_colours(
    cloud_in_depth: &Cloud,
    colour: &ColourCamera<'_>,
) -> (Vec<[u8; 3]>, usize) {
    let model = &colour.lens.model;
    // Each model's distortion written out for its own loop (`[NaN; 2]` where it has none).
    let exact = |ray: [f64; 2]| model.distort(ray).unwrap_or([f64::NAN; 2]);
    match (&model.distortion, &colour.lens.seeds) {
        (Distortion::None, _) => {
            colour_in_lanes(cloud_in_depth, colour, |x, y| (x, y, f32x4::ZERO), exact)
        }
        (
            Distortion::RadialTangential {
                k,
                p,
                rational: false,
            },
            _,
        ) => {
            let k = k.map(|c| f32x4::splat(c as f32));
            let p = p.map(|c| f32x4::splat(c as f32));
            colour_in_lanes(
                cloud_in_depth,
                colour,
                |x, y| {
                    let r2 = x * x + y * y;
                    let radial = f32x4::ONE + r2 * (k[0] + r2 * (k[1] + r2 * k[2]));
                    let (delta_x, delta_y) = tangential_f32(&p, x, y, r2);
                    (x * radial + delta_x, y * radial + delta_y, f32x4::ZERO)
                },
                exact,
            )
        }
        (
            Distortion::RadialTangential {
                k,
                p,
                rational: true,
            },
            _,
        ) => {
            let k = k.map(|c| f32x4::splat(c as f32));
            let p = p.map(|c| f32x4::splat(c as f32));
            colour_in_lanes(
                cloud_in_depth,
                colour,
                |x, y| {
                    let r2 = x * x + y * y;
                    let numerator = f32x4::ONE + r2 * (k[0] + r2 * (k[1] + r2 * k[2]));
                    let denominator = f32x4::ONE + r2 * (k[3] + r2 * (k[4] + r2 * k[5]));
                    // Where the denominator vanishes the point is lost (NaN), as in
                    // `radial_tangential`.
                    let vanishes = denominator.abs().cmp_lt(f32x4::splat(1e-12));
                    let radial = vanishes.blend(f32x4::splat(f32::NAN), numerator / denominator);
                    let (delta_x, delta_y) = tangential_f32(&p, x, y, r2);
                    (x * radial + delta_x, y * radial + delta_y, f32x4::ZERO)
                },
                exact,
            )
        }
        (Distortion::InverseBrownConrady { .. }, Some(seeds)) => colour_in_lanes(
            cloud_in_depth,
            colour,
            #[inline(always)]
            |x, y| seeds.lanes.distorted(x, y),
            |ray| match seeds.distorted(ray) {
                Seeded::Point(point) => point,
                Seeded::Outside => [f64::NAN; 2],
                Seeded::Unknown => exact(ray),
            },
        ),
        _ => colour_through(cloud_in_depth, &PointCamera::new(colour), exact),
    }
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
                lens: &ColourLens::new(colour_model),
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

    /// Each point's colour as the model's own projection picks it (in `f64`): the nearest
    /// pixel, none outside or behind; `None` for a point that projects within 1e-3 pixel of
    /// an edge between pixels, which rounding in `f32` may put on either side.
    fn colours_by_projecting(
        cloud: &Cloud,
        model: &CameraModel,
        image: &ColourImage,
        colour_from_depth: &Isometry3<f64>,
    ) -> Vec<Option<[u8; 3]>> {
        let near_an_edge = |u: f64| ((u + 0.5) - (u + 0.5).round()).abs() < 1e-3;
        (cloud.positions.iter())
            .map(|p| {
                let point = nalgebra::Point3::new(p[0], p[1], p[2]).cast::<f64>();
                let in_colour = colour_from_depth * point;
                let Some([u, v]) = model.project([in_colour.x, in_colour.y, in_colour.z]) else {
                    return Some(NO_COLOUR);
                };
                if near_an_edge(u) || near_an_edge(v) {
                    return None;
                }
                let (column, row) = ((u + 0.5).floor(), (v + 0.5).floor());
                if column < 0.0 || row < 0.0 || column >= 160.0 || row >= 120.0 {
                    return Some(NO_COLOUR);
                }
                Some(image.rgb[row as usize * 160 + column as usize])
            })
            .collect()
    }

    /// Every model's own loop (the Inverse Brown Conrady one seeded by its table) colours
    /// every point as the model's projection does (but those on an edge between pixels), over a cloud that reaches well past the
    /// colour image on every side, with points behind the camera and without depth.
    #[test]
    fn every_lens_registers_as_its_projection_picks() {
        let k = [150.0, 0.0, 79.3, 0.0, 151.0, 60.2, 0.0, 0.0, 1.0];
        let image = ColourImage {
            width: 160,
            height: 120,
            rgb: (0..160u32 * 120)
                .map(|i| [(i % 256) as u8, (i / 256) as u8, 7])
                .collect(),
        };
        let mut positions: Vec<[f32; 3]> = (0..200u32 * 150)
            .map(|i| {
                let (column, row) = (f64::from(i % 200), f64::from(i / 200));
                let z = 0.3 + 0.002 * f64::from(i % 37);
                // Rays from -0.9 to 0.9 across, -0.7 to 0.7 down: the image sees about +-0.53.
                let x = (column / 199.0 * 1.8 - 0.9) * z;
                let y = (row / 149.0 * 1.4 - 0.7) * z;
                [x as f32, y as f32, z as f32]
            })
            .collect();
        positions.extend([[0.0, 0.0, -0.5], [f32::NAN; 3], [0.1, 0.1, 0.0]]);
        let cloud = Cloud {
            organized: Some((positions.len() as u32, 1)),
            positions,
            colours: None,
            frame_id: String::new(),
            timestamp_ns: None,
        };
        let colour_from_depth = Isometry3::from_parts(
            nalgebra::Translation3::new(-0.015, 0.002, 0.001),
            nalgebra::UnitQuaternion::from_euler_angles(0.01, -0.02, 0.005),
        );
        for (name, d) in [
            ("plumb_bob", vec![0.0; 5]),
            ("plumb_bob", vec![0.11, -0.22, 0.0012, -0.0009, 0.09]),
            (
                "rational_polynomial",
                vec![0.4, -0.1, 0.0005, -0.0003, 0.01, 0.7, -0.05, 0.02],
            ),
            ("equidistant", vec![-0.01, 0.02, -0.01, 0.002]),
            (
                "Inverse Brown Conrady",
                vec![-0.055, 0.065, -0.0009, 0.0004, -0.021],
            ),
        ] {
            let model = CameraModel::from_camera_info(name, &d, &k, 160, 120).expect("model");
            let lens = ColourLens::new(model);
            assert_eq!(lens.seeds.is_some(), name == "Inverse Brown Conrady");
            let (colours, seen) = register_colours(
                &cloud,
                &ColourCamera {
                    lens: &lens,
                    image: &image,
                    colour_from_depth: &colour_from_depth,
                },
            );
            let expected = colours_by_projecting(&cloud, &model, &image, &colour_from_depth);
            let differing = (colours.iter().zip(&expected))
                .filter(|(ours, theirs)| theirs.is_some_and(|theirs| **ours != theirs))
                .count();
            assert_eq!(differing, 0, "{name} {d:?}");
            let on_edges = expected.iter().filter(|c| c.is_none()).count();
            // Within 1e-3 pixel of an edge on either axis: about 0.4% of the points.
            assert!(on_edges < cloud.len() / 100, "{name}: {on_edges} on edges");
            // No pixel of the image is black: every point with a pixel is counted.
            let coloured = (colours.iter().zip(&expected))
                .filter(|(ours, theirs)| theirs.unwrap_or(**ours) != NO_COLOUR)
                .count();
            assert_eq!(seen, coloured, "{name}");
            assert!(
                coloured > 5_000 && coloured < cloud.len() - 5_000,
                "{name}: {coloured} coloured"
            );
        }
    }

    #[test]
    fn no_return_and_pixels_without_a_ray_are_nan_points() {
        // A fisheye wide enough that the image's corners see nothing.
        let k = [12.0, 0.0, 19.5, 0.0, 12.0, 14.5, 0.0, 0.0, 1.0];
        let wide =
            CameraModel::from_camera_info("equidistant", &[0.0; 4], &k, 40, 30).expect("model");
        let lens = DepthLens::new(wide).expect("lens");
        let rays = lens.rays.as_ref().expect("a ray table");
        assert!(rays.ray(0, 0).expect("a pixel")[0].is_nan());
        let mut depth_m = vec![0.5f32; 1200];
        depth_m[21] = 0.0;
        depth_m[22] = f32::NAN;
        depth_m[23] = f32::INFINITY;
        depth_m[24] = -0.5;
        let depth = DepthImage {
            width: 40,
            height: 30,
            depth_m,
        };
        let pose = Isometry3::translation(0.1, 0.2, 0.3);
        let cloud = deproject_lens_into(&depth, &lens, None, &pose).expect("ok");
        for (index, p) in cloud.positions.iter().enumerate() {
            let no_ray = rays
                .ray(index as u32 % 40, index as u32 / 40)
                .expect("pixel")[0]
                .is_nan();
            let no_return = (21..=24).contains(&index);
            assert_eq!(
                p.iter().all(|c| c.is_nan()),
                no_ray || no_return,
                "{index}: {p:?}"
            );
            assert!(p.iter().all(|c| c.is_nan()) || p.iter().all(|c| c.is_finite()));
        }
    }
}
