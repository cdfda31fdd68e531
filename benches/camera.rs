//! Camera geometry on one 848 x 480 depth frame (407,040 pixels), on one core: deprojection
//! through today's pinhole path, through a pinhole lens (the same path), and through a
//! distorted lens's ray table (goal: within 1.2x of the pinhole); and registration of the
//! frame's points to a colour camera of its own pose, size and lens (goal: under 5 ms), one
//! narrower than the depth camera as a D435's is and one that sees every point.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use pushdrag::perception::camera_model::CameraModel;
use pushdrag::perception::deproject::{ColourImage, DepthImage, deproject_into};
use pushdrag::perception::registration::{
    ColourCamera, ColourLens, DepthLens, deproject_lens_into, register_colours,
};
use std::hint::black_box;

const WIDTH: u32 = 848;
const HEIGHT: u32 = 480;

fn model(name: &str, d: &[f64], width: u32, height: u32, focal: f64) -> CameraModel {
    let k = [
        focal,
        0.0,
        f64::from(width) / 2.0 - 0.3,
        0.0,
        focal,
        f64::from(height) / 2.0 + 0.2,
        0.0,
        0.0,
        1.0,
    ];
    CameraModel::from_camera_info(name, d, &k, width, height).expect("a usable model")
}

/// A depth frame like the synthetic scenes': a slope from 0.25 m to 0.6 m, a return missing
/// every 9th pixel.
fn depth_frame() -> DepthImage {
    DepthImage {
        width: WIDTH,
        height: HEIGHT,
        depth_m: (0..WIDTH * HEIGHT)
            .map(|i| {
                if i % 9 == 0 {
                    f32::NAN
                } else {
                    0.25 + 0.35 * (i % WIDTH) as f32 / WIDTH as f32
                }
            })
            .collect(),
    }
}

fn roi_from_camera() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.1, -0.25, -0.1),
        UnitQuaternion::from_euler_angles(-1.19, 0.2, 0.3),
    )
}

fn deprojection(c: &mut Criterion) {
    let depth = depth_frame();
    let pose = roi_from_camera();
    let pinhole =
        DepthLens::new(model("plumb_bob", &[0.0; 5], WIDTH, HEIGHT, 425.0)).expect("pinhole lens");
    let distorted = DepthLens::new(model(
        "plumb_bob",
        &[-0.04, 0.02, 0.0005, -0.0004, 0.0],
        WIDTH,
        HEIGHT,
        425.0,
    ))
    .expect("distorted lens");
    c.bench_function("deproject 848x480 pinhole (today's path)", |b| {
        b.iter(|| deproject_into(black_box(&depth), &pinhole.model.pinhole, None, &pose))
    });
    c.bench_function("deproject 848x480 through a pinhole lens", |b| {
        b.iter(|| deproject_lens_into(black_box(&depth), &pinhole, None, &pose))
    });
    c.bench_function("deproject 848x480 through a plumb_bob ray table", |b| {
        b.iter(|| deproject_lens_into(black_box(&depth), &distorted, None, &pose))
    });
}

fn registration(c: &mut Criterion) {
    let depth = depth_frame();
    let lens = DepthLens::new(model("plumb_bob", &[0.0; 5], WIDTH, HEIGHT, 425.0)).expect("lens");
    let cloud = deproject_lens_into(&depth, &lens, None, &Isometry3::identity()).expect("cloud");
    let (width, height) = (1280, 720);
    let image = ColourImage {
        width,
        height,
        rgb: (0..width * height)
            .map(|i| [(i % 251) as u8, (i % 241) as u8, (i % 239) as u8])
            .collect(),
    };
    let colour_from_depth = Isometry3::from_parts(
        Translation3::new(-0.015, 0.0002, 0.0001),
        UnitQuaternion::from_euler_angles(0.002, -0.003, 0.001),
    );
    for (name, d) in [
        ("pinhole", vec![0.0; 5]),
        ("plumb_bob", vec![0.11, -0.22, 0.0012, -0.0009, 0.09]),
        (
            "Inverse Brown Conrady",
            vec![-0.055, 0.065, -0.0009, 0.0004, -0.021],
        ),
    ] {
        let model_name = if name == "pinhole" { "plumb_bob" } else { name };
        // Made once per camera_info, as a bag's reader does.
        let colour_lens = ColourLens::new(model(model_name, &d, width, height, 910.0));
        let camera = ColourCamera {
            lens: &colour_lens,
            image: &image,
            colour_from_depth: &colour_from_depth,
        };
        c.bench_function(
            &format!("register 848x480 to a 1280x720 {name} colour camera"),
            |b| b.iter(|| register_colours(black_box(&cloud), &camera)),
        );
    }
    // The same lens seeing wider than the depth camera, so that every point with depth lands
    // in the colour image (above, as with a D435's colour camera, about half do not).
    let wide_lens = ColourLens::new(model(
        "Inverse Brown Conrady",
        &[-0.055, 0.065, -0.0009, 0.0004, -0.021],
        width,
        height,
        560.0,
    ));
    let camera = ColourCamera {
        lens: &wide_lens,
        image: &image,
        colour_from_depth: &colour_from_depth,
    };
    c.bench_function(
        "register 848x480 to a wider 1280x720 Inverse Brown Conrady colour camera",
        |b| b.iter(|| register_colours(black_box(&cloud), &camera)),
    );
    // Made once per camera_info: its tables of seeds.
    c.bench_function("make a 1280x720 Inverse Brown Conrady colour lens", |b| {
        b.iter(|| ColourLens::new(black_box(wide_lens.model)))
    });
}

criterion_group!(benches, deprojection, registration);
criterion_main!(benches);
