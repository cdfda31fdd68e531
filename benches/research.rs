//! The research tools at season scale: `report` over 10,000 generated sessions of
//! occupancy-only labelled targets, and a sweep of 9 values of `t_h` over them, each reading
//! every session file (goals: 5 s and 10 s on one core; the tools are single-threaded).

use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::model::{ParamKey, Params};
use pushdrag::research::season::{find_sessions, read_season};
use pushdrag::research::{GroupBy, success_table, sweep, sweep_values};
use std::path::{Path, PathBuf};
use std::time::Duration;

const SESSIONS: usize = 10_000;

#[path = "../tests/common/season.rs"]
mod generated;

/// Writes the sessions once.
fn season() -> PathBuf {
    generated::write_season(
        &Path::new(env!("CARGO_TARGET_TMPDIR")).join("season-10000"),
        SESSIONS,
    )
}

fn research(c: &mut Criterion) {
    let folder = season();
    let mut group = c.benchmark_group("research over 10,000 sessions");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    // As `report` and `sweep` do: find the sessions, read every file, then tally.
    let read = || {
        let folders = find_sessions(std::slice::from_ref(&folder)).expect("the season");
        read_season(&folders, None, &|| false, &|| {})
            .expect("read")
            .targets
    };
    group.bench_function("report --by cultivar", |b| {
        b.iter(|| success_table(&read(), &[GroupBy::Tag("cultivar".to_owned())]));
    });
    group.bench_function("sweep t_h=0..8", |b| {
        b.iter(|| {
            let (key, values) = sweep_values("t_h=0..8").expect("a sweep");
            assert_eq!(key, ParamKey::ThresholdH);
            sweep(&read(), &values, |params: &mut Params, value| {
                params.set_from_text(key, value).map_err(|e| e.to_string())
            })
            .expect("a sweep")
        });
    });
    group.finish();
}

criterion_group!(benches, research);
criterion_main!(benches);
