//! The season under the slider at season scale: 10,000 generated occupancy-only sessions in
//! the list (after one with a cloud, shown), read once; then drags of `t_h`, one move a
//! 16 ms frame as the window makes them. Measured: from the drag's last move to its table
//! installed (goal 300 ms), and every UI-thread call of the drag (the moves and the polls;
//! goal: none over 5 ms), printed at the end.

#[path = "../tests/common/season.rs"]
mod generated;

use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::app::Action;
use pushdrag::app::workbench::Workbench;
use pushdrag::model::{ParamKey, ParamValue};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn season_workbench() -> Workbench {
    let folder = generated::write_season(
        &Path::new(env!("CARGO_TARGET_TMPDIR")).join("season-10000-app"),
        10_000,
    );
    generated::add_shown_session(&folder);
    let feed: pushdrag::app::workbench::Feed = Arc::new(|_: &[rerun::log::LogMsg]| {});
    let mut workbench = Workbench::new(feed);
    workbench.open_path(&folder);
    assert!(workbench.wait_for_load(Duration::from_secs(300)), "opened");
    workbench.apply(Action::LoadSeason);
    let started = Instant::now();
    while workbench.season_busy() {
        workbench.poll();
        std::thread::sleep(Duration::from_millis(2));
    }
    println!(
        "season of {} targets read in {:.2} s",
        workbench
            .season
            .season
            .as_ref()
            .map_or(0, |s| s.targets.len()),
        started.elapsed().as_secs_f64()
    );
    workbench
}

fn timed(calls: &mut Vec<Duration>, call: impl FnOnce()) {
    let started = Instant::now();
    call();
    calls.push(started.elapsed());
}

fn drags(c: &mut Criterion) {
    let mut workbench = season_workbench();
    let mut ui_calls: Vec<Duration> = Vec::new();
    let mut drag = 0u32;
    let mut group = c.benchmark_group("season what-if, 10,001 targets");
    group.sample_size(10);
    group.bench_function("t_h drag: last move to its table", |b| {
        b.iter_custom(|iterations| {
            let mut total = Duration::ZERO;
            for _ in 0..iterations {
                drag += 1;
                // Ten moves, 16 ms apart (one a frame), polled between as the window does.
                let values: Vec<u32> = (0..10).map(|step| 1 + (drag + step) % 8).collect();
                let last = *values.last().expect("moves");
                for t_h in values {
                    timed(&mut ui_calls, || {
                        workbench.apply(Action::SetParam(
                            ParamKey::ThresholdH,
                            ParamValue::Count(t_h),
                        ))
                    });
                    let frame_end = Instant::now() + Duration::from_millis(16);
                    while Instant::now() < frame_end {
                        timed(&mut ui_calls, || {
                            workbench.poll();
                        });
                        std::thread::sleep(Duration::from_millis(1));
                    }
                }
                let stopped = Instant::now();
                loop {
                    timed(&mut ui_calls, || {
                        workbench.poll();
                    });
                    let arrived = workbench.season.table.as_ref().is_some_and(|table| {
                        table.tuning.first().map(|(_, value)| *value)
                            == Some(ParamValue::Count(last))
                            || (last == 4 && table.tuning.is_empty())
                    });
                    if arrived {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                total += stopped.elapsed();
            }
            total
        });
    });
    group.finish();
    ui_calls.sort_unstable();
    println!(
        "UI-thread calls during the drags: {}, median {:?}, longest {:?}, over 5 ms: {}",
        ui_calls.len(),
        ui_calls[ui_calls.len() / 2],
        ui_calls.last().copied().unwrap_or_default(),
        ui_calls
            .iter()
            .filter(|d| **d > Duration::from_millis(5))
            .count()
    );
}

criterion_group!(benches, drags);
criterion_main!(benches);
