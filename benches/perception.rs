//! The perception pipeline on one D435-sized frame (407,040 points) with 5 ripe berries:
//! HSI filter, detection, occupancy counting and planning, on one core.

mod common;

use common::{d435_sized_coloured_cloud, target_at};
use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::model::{Cloud, Params};
use pushdrag::perception::detect::{DetectParams, detect_ripe};
use pushdrag::perception::hsi::HsiFilter;
use pushdrag::planner;
use pushdrag::roi::{Roi, count_points_for_targets};
use std::hint::black_box;

/// The benchmark scene with five berries painted ripe red (points within 16 mm of each
/// centre), leaves green elsewhere, and a few silver table points.
fn scene() -> Cloud {
    let mut cloud = d435_sized_coloured_cloud();
    let centres: Vec<[f32; 3]> = [
        (200.0, 150.0),
        (424.0, 240.0),
        (650.0, 200.0),
        (300.0, 380.0),
        (560.0, 350.0),
    ]
    .into_iter()
    .map(|(u, v)| {
        let c = target_at(u, v).center;
        [c.x as f32, c.y as f32, c.z as f32]
    })
    .collect();
    if let Some(colours) = cloud.colours.as_mut() {
        for (index, (p, colour)) in cloud.positions.iter().zip(colours.iter_mut()).enumerate() {
            let near_berry = centres
                .iter()
                .any(|c| (0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f32>() < 0.016 * 0.016);
            *colour = if near_berry {
                [200, 25, 35]
            } else if index % 50 == 0 {
                [205, 205, 210]
            } else {
                [60, 140, 50]
            };
        }
    }
    cloud
}

fn pipeline(c: &mut Criterion) {
    let cloud = scene();
    let params = Params::default();
    let filter = HsiFilter::default();
    let detect_params = DetectParams::default();
    let berries = detect_ripe(&cloud, &detect_params).len();
    eprintln!(
        "the scene holds {} points; the detector finds {berries} berries",
        cloud.len()
    );
    c.bench_function("hsi_detect_count_plan_407040_points_5_berries", |b| {
        b.iter(|| {
            let cloud = black_box(&cloud);
            let kept = filter.apply(cloud);
            let positions: Vec<[f32; 3]> = cloud
                .positions
                .iter()
                .zip(&kept.kept)
                .filter(|(_, keep)| **keep)
                .map(|(p, _)| *p)
                .collect();
            let berries = detect_ripe(cloud, &detect_params);
            let rois: Vec<Roi> = berries
                .iter()
                .map(|b| Roi::new(b.target, &params))
                .collect();
            let counts = count_points_for_targets(&rois, &positions);
            rois.iter()
                .zip(&counts)
                .map(|(roi, counts)| planner::plan(roi, counts, &params).waypoints.len())
                .sum::<usize>()
        })
    });
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
