//! A/B in the app, without a window: the saved (or a pinned) parameter set's plan beside the
//! current one, the stage decisions that differ, the ghost drawn in 3D and `B` swapping which
//! plan is drawn solid.
#![cfg(feature = "record")]

mod common;

use pushdrag::app::Action;
use pushdrag::app::ab::{Baseline, Shown, compare};
use pushdrag::app::workbench::Workbench;
use pushdrag::model::{ParamKey, ParamValue, Params};
use pushdrag::roi::{Roi, count_points};
use rerun::log::{Chunk, LogMsg};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Every plan or ghost strip's entity path and label, in the order handed to the viewer
/// (only what is on the `pick` timeline, where the view shows it).
type Logged = Arc<Mutex<Vec<(String, String)>>>;

fn workbench() -> (Workbench, Logged) {
    let logged: Logged = Arc::new(Mutex::new(Vec::new()));
    let sink = logged.clone();
    let feed: pushdrag::app::workbench::Feed = Arc::new(move |messages: &[LogMsg]| {
        let mut kept = sink.lock().expect("not poisoned");
        for message in messages {
            let LogMsg::ArrowMsg(store_id, arrow_msg) = message else {
                continue;
            };
            if !store_id.is_recording() {
                continue;
            }
            let chunk = Chunk::from_arrow_msg(arrow_msg).expect("a chunk");
            let path = chunk.entity_path().to_string();
            let on_pick = chunk
                .timelines()
                .contains_key(&rerun::TimelineName::from("pick"));
            if !(path.contains("/plan/stage") || path.contains("/ab")) || !on_pick {
                continue;
            }
            let component = rerun::LineStrips3D::descriptor_labels().component;
            let mut label = String::new();
            for texts in chunk.iter_component::<rerun::components::Text>(component) {
                for text in texts.iter() {
                    label.push_str(text.as_str());
                }
            }
            kept.push((path, label));
        }
    });
    (Workbench::new(feed), logged)
}

fn loaded(workbench: &mut Workbench) {
    assert!(workbench.wait_for_load(Duration::from_secs(120)), "loads");
    let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
    assert!(errors.is_empty(), "{errors:?}");
}

/// The last label logged at `path`.
fn last_label(workbench: &Workbench, logged: &Logged, path: &str) -> Option<String> {
    workbench.flush_viewer();
    logged
        .lock()
        .expect("not poisoned")
        .iter()
        .rev()
        .find(|(p, _)| p == path)
        .map(|(_, label)| label.clone())
}

#[test]
fn the_saved_plan_is_drawn_beside_the_tuned_one_and_b_swaps_them() {
    let session = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/fig4a-single-push");
    let (mut workbench, logged) = workbench();
    workbench.open_path(&session);
    loaded(&mut workbench);
    workbench.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(6)));
    workbench.apply(Action::SetAb(Some(Baseline::Saved)));

    // The saved t_h 4 pushes once (five free blocks); the tuned 6 zig-zags: one stage differs.
    let plans = workbench.ab_plans().cloned().expect("the baseline planned");
    assert_eq!(plans.params.t_h, 4);
    let view = workbench.view.as_ref().expect("a view");
    let differing: Vec<_> = compare(view, &plans)
        .into_iter()
        .filter(|c| c.differs())
        .collect();
    assert_eq!(differing.len(), 1, "{differing:?}");
    assert_eq!(differing[0].stage.number(), 1);
    assert_eq!(differing[0].current.as_str(), "zigzag");
    assert_eq!(differing[0].baseline.as_str(), "single");

    // The current plan solid, the baseline's the ghost.
    let solid = last_label(&workbench, &logged, "/targets/1/plan/stage1").expect("logged");
    let ghost = last_label(&workbench, &logged, "/targets/1/ab/stage1").expect("a ghost");
    assert!(solid.contains("zigzag"), "{solid}");
    assert!(
        ghost.starts_with("B (baseline)") && ghost.contains("single"),
        "{ghost}"
    );

    // B: the baseline solid (the gripper follows it), the current the ghost.
    workbench.apply(Action::SwapAbShown);
    assert_eq!(
        workbench.ab.as_ref().map(|ab| ab.shown),
        Some(Shown::Baseline)
    );
    let solid = last_label(&workbench, &logged, "/targets/1/plan/stage1").expect("logged");
    let ghost = last_label(&workbench, &logged, "/targets/1/ab/stage1").expect("a ghost");
    assert!(solid.contains("single"), "{solid}");
    assert!(
        ghost.starts_with("A (current)") && ghost.contains("zigzag"),
        "{ghost}"
    );

    // A slider moved meanwhile: the current plan is re-planned, the baseline stays solid.
    workbench.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(5)));
    let solid = last_label(&workbench, &logged, "/targets/1/plan/stage1").expect("logged");
    let ghost = last_label(&workbench, &logged, "/targets/1/ab/stage1").expect("a ghost");
    assert!(solid.contains("single"), "B stays solid: {solid}");
    assert!(
        ghost.starts_with("A (current)") && ghost.contains("single"),
        "{ghost}"
    );
    let plans = workbench.ab_plans().cloned().expect("planned");
    let view = workbench.view.as_ref().expect("a view");
    assert!(
        compare(view, &plans).iter().all(|c| !c.differs()),
        "t_h 5 <= 5: single too"
    );

    // Off: the ghost cleared, the current plan solid again.
    workbench.apply(Action::SetAb(None));
    workbench.flush_viewer();
    let after_off: Vec<(String, String)> = logged.lock().expect("not poisoned").clone();
    assert!(
        after_off
            .iter()
            .rev()
            .take(4)
            .any(|(p, l)| p == "/targets/1/ab" && l.is_empty()),
        "the ghost is cleared"
    );
    assert!(workbench.ab.is_none());
}

#[test]
fn a_pinned_set_with_other_blocks_is_counted_on_the_kept_points() {
    let session = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/fig8a-drag");
    let (mut workbench, _logged) = workbench();
    workbench.open_path(&session);
    loaded(&mut workbench);
    // Pinned with wider block margins, then back to the saved margin.
    workbench.apply(Action::SetParam(
        ParamKey::BlockMargin,
        ParamValue::Positive(0.012),
    ));
    loaded(&mut workbench);
    workbench.apply(Action::PinBaseline);
    let pinned: Params = match &workbench.ab.as_ref().expect("on").baseline {
        Baseline::Pinned(params) => params.clone(),
        other => panic!("pinned, not {other:?}"),
    };
    assert_eq!(pinned.block_margin, 0.012);
    workbench.apply(Action::SetParam(
        ParamKey::BlockMargin,
        ParamValue::Positive(0.005),
    ));
    loaded(&mut workbench);
    let plans = workbench.ab_plans().cloned().expect("planned");
    let view = workbench.view.as_ref().expect("a view");
    let (_, planned) = &view.analysis.targets[0];
    let roi = Roi::new(planned.roi.target, &pinned);
    assert_eq!(
        plans.targets[0].counts,
        count_points(&roi, view.analysis.kept_positions()),
        "counted with the pinned margins"
    );
    assert_ne!(
        plans.targets[0].counts, planned.counts,
        "the margins matter here"
    );
    assert_eq!(
        plans.targets[0].plan,
        pushdrag::planner::plan(&roi, &plans.targets[0].counts, &pinned)
    );
}
