//! Occupancy counting on a D435-sized cloud (848 x 480 = 407,040 points, about 10 % NaN)
//! against a reference loop that only reads every point's x, y, z once.

use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::model::{Params, TargetBox};
use pushdrag::roi::{Roi, count_points, count_points_for_targets};
use std::hint::black_box;

const WIDTH: usize = 848;
const HEIGHT: usize = 480;

/// Depth intrinsics of a D435 at 848 x 480.
const FOCAL_PX: f32 = 425.0;
const CENTER_U: f32 = 424.0;
const CENTER_V: f32 = 240.0;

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
fn d435_sized_cloud() -> Vec<[f32; 3]> {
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
fn target_at(u: f32, v: f32) -> TargetBox {
    let p = pixel_point(u, v, depth(u, v));
    let center = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
    TargetBox::new(center, [0.030, 0.030, 0.040]).expect("target")
}

/// The plain loop the counters are measured against: reads x, y and z of every point once.
fn read_every_point(points: &[[f32; 3]]) -> f32 {
    let mut sum = 0.0f32;
    for point in points {
        sum += point[0] + point[1] + point[2];
    }
    sum
}

fn occupancy(c: &mut Criterion) {
    let points = d435_sized_cloud();
    let params = Params::default();
    let one = Roi::new(target_at(CENTER_U, CENTER_V), &params);
    let ten: Vec<Roi> = (0..10)
        .map(|i| {
            let u = 100.0 + 160.0 * (i % 5) as f32;
            let v = 120.0 + 240.0 * (i / 5) as f32;
            Roi::new(target_at(u, v), &params)
        })
        .collect();

    let mut group = c.benchmark_group("occupancy_407040_points");
    group.bench_function("reference_read_xyz", |b| {
        b.iter(|| read_every_point(black_box(&points)))
    });
    group.bench_function("one_target", |b| {
        b.iter(|| count_points(black_box(&one), black_box(&points)))
    });
    group.bench_function("ten_targets", |b| {
        b.iter(|| count_points_for_targets(black_box(&ten), black_box(&points)))
    });
    group.finish();
}

criterion_group!(benches, occupancy);
criterion_main!(benches);
