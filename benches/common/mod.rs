//! A D435-sized scene shared by the benchmarks.
#![allow(dead_code)]

use pushdrag::model::{Cloud, TargetBox};

pub const WIDTH: usize = 848;
pub const HEIGHT: usize = 480;

/// Depth intrinsics of a D435 at 848 x 480.
const FOCAL_PX: f32 = 425.0;
pub const CENTER_U: f32 = 424.0;
pub const CENTER_V: f32 = 240.0;

/// Depth along the camera axis of pixel (u, v): a wavy canopy 0.32-0.48 m away.
fn depth(u: f32, v: f32) -> f32 {
    0.40 + 0.08 * (u / 37.0).sin() * (v / 23.0).cos()
}

/// The RoI-frame point seen at pixel (u, v) (camera at the origin looking along +y, z up).
fn pixel_point(u: f32, v: f32, depth: f32) -> [f32; 3] {
    [
        (u - CENTER_U) / FOCAL_PX * depth,
        depth,
        -(v - CENTER_V) / FOCAL_PX * depth,
    ]
}

/// An organized D435-sized cloud in the RoI frame, row by row, with depth noise and about
/// 10 % NaN (no depth) pixels.
pub fn d435_sized_cloud() -> Vec<[f32; 3]> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 40) as f32) / (1u64 << 24) as f32
    };
    let mut points = Vec::with_capacity(WIDTH * HEIGHT);
    for v in 0..HEIGHT {
        for u in 0..WIDTH {
            let (u, v) = (u as f32, v as f32);
            let noisy_depth = depth(u, v) + (next() - 0.5) * 0.004;
            if next() < 0.1 {
                points.push([f32::NAN; 3]);
            } else {
                points.push(pixel_point(u, v, noisy_depth));
            }
        }
    }
    points
}

/// A 30 x 30 x 40 mm target sitting on the canopy at pixel (u, v).
pub fn target_at(u: f32, v: f32) -> TargetBox {
    let p = pixel_point(u, v, depth(u, v));
    let center = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
    TargetBox::new(center, [0.030, 0.030, 0.040]).expect("target")
}

/// The same scene as a coloured organized [`Cloud`] (reddish where near, green farther).
pub fn d435_sized_coloured_cloud() -> Cloud {
    let positions = d435_sized_cloud();
    let colours = positions
        .iter()
        .map(|p| {
            let near = ((0.48 - p[1]).clamp(0.0, 0.16) / 0.16 * 255.0) as u8;
            [near, 255 - near, 40]
        })
        .collect();
    Cloud {
        positions,
        colours: Some(colours),
        organized: Some((WIDTH as u32, HEIGHT as u32)),
        ..Cloud::default()
    }
}
