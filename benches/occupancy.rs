//! Occupancy counting on a D435-sized cloud (848 x 480 = 407,040 points, about 10 % NaN)
//! against a reference loop that only reads every point's x, y, z once.
//!
//! Criterion times the three one after the other. On a shared machine whose speed drifts
//! between those runs, the ratios are also printed from interleaved runs (reference, one
//! target, ten targets, again and again), each the best and the median of its runs.

mod common;

use common::{CENTER_U, CENTER_V, d435_sized_cloud, target_at};
use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::model::Params;
use pushdrag::roi::{Roi, count_points, count_points_for_targets};
use std::hint::black_box;
use std::time::{Duration, Instant};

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

    let runs = interleaved_runs(&[
        &|| {
            black_box(read_every_point(black_box(&points)));
        },
        &|| {
            black_box(count_points(black_box(&one), black_box(&points)));
        },
        &|| {
            black_box(count_points_for_targets(
                black_box(&ten),
                black_box(&points),
            ));
        },
    ]);
    let sorted = runs.map(|mut durations| {
        durations.sort();
        durations
    });
    let ratio = |of: Duration, to: Duration| of.as_secs_f64() / to.as_secs_f64();
    for (statistic, pick) in [("best", 0.0), ("median", 0.5)] {
        let [reference, one_target, ten_targets] = sorted
            .each_ref()
            .map(|durations| durations[((durations.len() - 1) as f64 * pick) as usize]);
        println!(
            "interleaved {statistic}: reference {reference:?}, one target {one_target:?} \
             ({:.2}x), ten targets {ten_targets:?} ({:.2}x)",
            ratio(one_target, reference),
            ratio(ten_targets, reference),
        );
    }
}

/// Each job's durations over 400 rounds that run every job once, in turn.
fn interleaved_runs<const JOBS: usize>(jobs: &[&dyn Fn(); JOBS]) -> [Vec<Duration>; JOBS] {
    const ROUNDS: usize = 400;
    let mut durations = std::array::from_fn(|_| Vec::with_capacity(ROUNDS));
    for _ in 0..ROUNDS {
        for (job, durations) in jobs.iter().zip(&mut durations) {
            let start = Instant::now();
            job();
            durations.push(start.elapsed());
        }
    }
    durations
}

criterion_group!(benches, occupancy);
criterion_main!(benches);
