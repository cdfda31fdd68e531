//! Occupancy counting on a D435-sized cloud (848 x 480 = 407,040 points, about 10 % NaN)
//! against a reference loop that only reads every point's x, y, z once.

mod common;

use common::{CENTER_U, CENTER_V, d435_sized_cloud, target_at};
use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::model::Params;
use pushdrag::roi::{Roi, count_points, count_points_for_targets};
use std::hint::black_box;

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
