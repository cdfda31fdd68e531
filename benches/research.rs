//! The research tools at season scale: `report` over 10,000 generated sessions of
//! occupancy-only labelled targets, and a sweep of 9 values of `t_h` over them, each reading
//! every session file (goals: 5 s and 10 s on one core; the tools are single-threaded).

use criterion::{Criterion, criterion_group, criterion_main};
use pushdrag::model::{ParamKey, Params};
use pushdrag::research::season::{find_sessions, read_season};
use pushdrag::research::{GroupBy, success_table, sweep, sweep_values};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

const SESSIONS: usize = 10_000;
const BLOCKS: [&str; 9] = [
    "L_F", "C_F", "R_F", "L_C", "C_C", "R_C", "L_R", "C_R", "R_R",
];
const LABELS: [&str; 3] = ["success", "failure", "unknown"];

/// Writes the sessions once (a season's summary: boxes, occupied blocks, labels, tags).
fn season() -> PathBuf {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR")).join("season-10000");
    if folder
        .join(format!("s{:05}", SESSIONS - 1))
        .join("session.toml")
        .is_file()
    {
        return folder;
    }
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut below = |n: u64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state % n
    };
    for index in 0..SESSIONS {
        let dir = folder.join(format!("s{index:05}"));
        std::fs::create_dir_all(&dir).expect("folder");
        let mut text = format!(
            "name = \"s{index:05}\"\n[tags]\ncultivar = \"{}\"\nsetting = \"{}\"\n\n[[targets]]\n\
             id = \"1\"\ncenter = [0.0, 0.0, 0.0]\nsize = [0.03, 0.03, 0.04]\n\n\
             [targets.occupied]\n",
            ["Murano", "Malling Centenary"][below(2) as usize],
            ["separation", "none"][below(2) as usize],
        );
        for layer in 1..=4 {
            let names: Vec<String> = BLOCKS
                .iter()
                .filter(|_| below(4) == 0)
                .map(|b| format!("\"{b}\""))
                .collect();
            let _ = writeln!(text, "{layer} = [{}]", names.join(", "));
        }
        let _ = writeln!(
            text,
            "\n[targets.outcome]\nhorizontal = \"{}\"\nvertical = \"{}\"\ndrag = \"{}\"",
            LABELS[below(3) as usize],
            LABELS[below(3) as usize],
            LABELS[below(3) as usize]
        );
        std::fs::write(dir.join("session.toml"), text).expect("written");
    }
    folder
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
