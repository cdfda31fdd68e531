//! The season under the slider, without a window: 10,000 generated occupancy-only sessions
//! listed (after one with a cloud, to show), read once in the background, then a drag of `t_h`: every move returns at once,
//! a newer tuning supersedes the older, and the table that arrives is the last tuning's, as
//! `pushdrag whatif` (changes and failures) and the research sweep (success of the changed
//! and the unchanged) count it.
#![cfg(feature = "record")]

mod common;

use common::pushdrag;
use pushdrag::app::Action;
use pushdrag::app::workbench::Workbench;
use pushdrag::model::{ParamKey, ParamValue};
use pushdrag::planner::Stage;
use pushdrag::research::season::{find_sessions, read_season};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn workbench() -> Workbench {
    let feed: pushdrag::app::workbench::Feed = Arc::new(|_: &[rerun::log::LogMsg]| {});
    Workbench::new(feed)
}

/// Polls until nothing is pending (the season read, the last tuning's table).
fn settle(workbench: &mut Workbench) {
    let deadline = Instant::now() + Duration::from_secs(600);
    while workbench.season_busy() || workbench.loading().is_some() {
        assert!(Instant::now() < deadline, "settles");
        workbench.poll();
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        workbench.season.error.is_none(),
        "{:?}",
        workbench.season.error
    );
}

#[test]
fn a_t_h_drag_over_10000_sessions_gives_the_last_values_table() {
    let folder = common::season::write_season(
        &Path::new(env!("CARGO_TARGET_TMPDIR")).join("season-10000-app"),
        10_000,
    );
    common::season::add_shown_session(&folder);
    let mut workbench = workbench();
    workbench.open_path(&folder);
    assert_eq!(workbench.entries.len(), 10_001);
    settle(&mut workbench);
    assert!(workbench.view.is_some());

    workbench.apply(Action::LoadSeason);
    assert!(workbench.season_busy(), "read in the background");
    settle(&mut workbench);
    let season = workbench.season.season.clone().expect("read");
    assert_eq!(season.targets.len(), 10_001);
    let untuned = workbench.season.table.clone().expect("the untuned table");
    assert!(untuned.tuning.is_empty());
    assert!(untuned.table.stages.iter().all(|s| s.changed == 0));

    // The drag: each move only hands the tuning over.
    for t_h in [5, 6, 7, 8] {
        workbench.apply(Action::SetParam(
            ParamKey::ThresholdH,
            ParamValue::Count(t_h),
        ));
        assert_eq!(
            workbench.season.asked.as_deref(),
            Some(&[(ParamKey::ThresholdH, ParamValue::Count(t_h))][..])
        );
    }
    settle(&mut workbench);
    let table = workbench.season.table.clone().expect("a table");
    assert_eq!(
        table.tuning,
        vec![(ParamKey::ThresholdH, ParamValue::Count(8))],
        "the last value's"
    );
    assert_eq!(table.table.targets, 10_001);

    // Changes and the failures among them, as `pushdrag whatif` lists them.
    let whatif = pushdrag(&[
        "whatif",
        folder.to_str().expect("UTF-8"),
        "--set",
        "t_h=8",
        "--json",
    ]);
    assert!(
        whatif.status.success(),
        "{}",
        String::from_utf8_lossy(&whatif.stderr)
    );
    let value: serde_json::Value = serde_json::from_slice(&whatif.stdout).expect("JSON");
    for stage in Stage::ALL {
        let name = stage.as_str();
        let changes: Vec<&serde_json::Value> = value["changes"]
            .as_array()
            .expect("changes")
            .iter()
            .filter(|change| change["stages"][name]["changed"] == true)
            .collect();
        let failures = changes
            .iter()
            .filter(|change| change["outcome"][name] == "failure")
            .count();
        let row = &table.table.stages[stage.index()];
        assert_eq!(row.changed as usize, changes.len(), "{name}");
        assert_eq!(row.changed_failures as usize, failures, "{name}");
    }
    assert!(
        table.table.stages[0].changed > 1000,
        "t_h 8 changes many stage 1 pushes"
    );
    // Success of the changed and the unchanged, as the sweep counts them.
    let folders = find_sessions(std::slice::from_ref(&folder)).expect("found");
    let targets = read_season(&folders, None, &|| false, &|| {})
        .expect("read")
        .targets;
    let rows = pushdrag::research::sweep(&targets, &["8".to_owned()], |params, value| {
        params
            .set_from_text(ParamKey::ThresholdH, value)
            .map_err(|e| e.to_string())
    })
    .expect("swept");
    for stage in Stage::ALL {
        let row = &table.table.stages[stage.index()];
        assert_eq!(
            row.success_changed,
            rows[0].changed[stage.index()],
            "{stage:?}"
        );
        assert_eq!(
            row.success_unchanged,
            rows[0].unchanged[stage.index()],
            "{stage:?}"
        );
    }

    // Back to the saved value: nothing changes.
    workbench.apply(Action::ResetParam(ParamKey::ThresholdH));
    settle(&mut workbench);
    let table = workbench.season.table.clone().expect("a table");
    assert!(table.tuning.is_empty());
    assert!(table.table.stages.iter().all(|s| s.changed == 0));
}
