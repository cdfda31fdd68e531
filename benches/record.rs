//! Recording a D435-sized frame (407,040 points with rgb) with 3 targets: to an in-memory
//! sink (time), and once to a file (size, printed).

mod common;

use common::{d435_sized_coloured_cloud, target_at};
use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::model::{BlockCounts, Params};
use pushdrag::planner::{self, Plan};
use pushdrag::record::{FrameRecord, RecordContext, TargetRecord, log_frame, send_blueprint};
use pushdrag::roi::{Roi, count_points_for_targets};

fn record(c: &mut Criterion) {
    let cloud = d435_sized_coloured_cloud();
    let params = Params::default();
    let rois: Vec<Roi> = [(300.0, 200.0), (424.0, 240.0), (560.0, 300.0)]
        .into_iter()
        .map(|(u, v)| Roi::new(target_at(u, v), &params))
        .collect();
    let counts: Vec<BlockCounts> = count_points_for_targets(&rois, &cloud.positions);
    let plans: Vec<Plan> = rois
        .iter()
        .zip(&counts)
        .map(|(roi, counts)| planner::plan(roi, counts, &params))
        .collect();
    let ids = ["1", "2", "3"];
    let targets: Vec<TargetRecord<'_>> = (0..3)
        .map(|i| TargetRecord {
            id: ids[i],
            roi: &rois[i],
            counts: &counts[i],
            plan: &plans[i],
            contacts: None,
            executed: None,
            robustness: None,
        })
        .collect();
    let context = RecordContext {
        title: "benchmark",
        params: &params,
        outcomes: &[],
    };
    let frame = FrameRecord {
        camera: None,
        frame: None,
        cloud: Some(&cloud),
        targets: &targets,
        filter: None,
    };

    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-record.rrd");
    {
        let rec = rerun::RecordingStreamBuilder::new("pushdrag")
            .save(&path)
            .expect("file sink");
        send_blueprint(&rec, Some(("1", rois[0].target.center))).expect("blueprint");
        log_frame(&rec, &context, &frame).expect("records");
        rec.flush_blocking().expect("flushes");
    }
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "recording of 407,040 points and 3 targets: {:.2} MB on disk",
        size as f64 / 1e6
    );

    c.bench_function("record_407040_points_3_targets_to_memory", |b| {
        b.iter(|| {
            let (rec, storage) = rerun::RecordingStreamBuilder::new("pushdrag")
                .memory()
                .expect("memory sink");
            log_frame(&rec, &context, &frame).expect("records");
            rec.flush_blocking().expect("flushes");
            storage.take().len()
        })
    });
}

criterion_group!(benches, record);
criterion_main!(benches);
