//! What an operator reads and does at a glance, driven through the app's state (no window):
//! the list sorted and filtered by outcome and cause tag, going from failure to failure over
//! the list's sessions and a bag's attempts (order, wrapping), the keys' actions, the
//! badges' "no obstacle", and the 3D view's labels as logged (near-white, occupied blocks
//! only, the free ones hidden until asked for).
#![cfg(feature = "record")]

mod common;

use pushdrag::app::Action;
use pushdrag::app::Badge;
use pushdrag::app::keys::{Key, KeyPress, actions_for};
use pushdrag::app::list_order::{ListFilter, ListOrder, ListSort};
use pushdrag::app::workbench::Workbench;
use pushdrag::formats::session::{Pick, StageOutcome};
use pushdrag::planner::Stage;
use rerun::log::{Chunk, LogMsg};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Copies shipped sessions into a scratch folder and appends `extra` TOML to each named
/// session's file (labels written as a person would, after the last table).
fn sessions_with(test: &str, sessions: &[(&str, &str)]) -> PathBuf {
    let folder = common::scratch(test);
    for (name, extra) in sessions {
        let to = common::copy_session(name, &folder);
        let toml = to.join("session.toml");
        let mut text = std::fs::read_to_string(&toml).expect("a session file");
        text.push('\n');
        text.push_str(extra);
        std::fs::write(&toml, text).expect("written");
    }
    folder
}

/// Five sessions as listed (by folder name): an unlabelled one, a failed target (stem), a
/// success, a bag with three attempts (frame 1 failed with `leaf-captured`, frame 2 failed
/// as a whole, frame 0 a success), and two targets of which the second failed (the label
/// follows the file's last table, the second `[[targets]]`).
fn labelled_season(test: &str) -> PathBuf {
    sessions_with(
        test,
        &[
            ("dense-cluster", ""),
            (
                "fig4a-single-push",
                "[targets.outcome]\nwhole = \"failure\"\ncause_tag = \"stem\"\n",
            ),
            (
                "fig8a-drag",
                "[targets.outcome]\nhorizontal = \"success\"\nwhole = \"success\"\n",
            ),
            (
                "mcap-fig8a-drag",
                "[[attempts]]\nframe = 2\ntarget = \"1\"\n[attempts.outcome]\nwhole = \"failure\"\n\n\
                 [[attempts]]\nframe = 1\ntarget = \"1\"\n[attempts.outcome]\ndrag = \"failure\"\n\
                 cause_tag = \"leaf-captured\"\n\n\
                 [[attempts]]\nframe = 0\ntarget = \"1\"\n[attempts.outcome]\nwhole = \"success\"\n",
            ),
            (
                "two-targets",
                "[targets.outcome]\nvertical = \"failure\"\nwhole = \"failure\"\n",
            ),
        ],
    )
}

fn quiet_workbench() -> Workbench {
    Workbench::new(Arc::new(|_: &[LogMsg]| {}))
}

fn loaded(workbench: &mut Workbench) {
    assert!(
        workbench.wait_for_load(Duration::from_secs(120)),
        "loads in time"
    );
    let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
    assert!(errors.is_empty(), "{errors:?}");
}

fn names(workbench: &Workbench, indices: &[usize]) -> Vec<String> {
    indices
        .iter()
        .map(|&i| workbench.entries[i].name.clone())
        .collect()
}

/// What is shown: the entry's name, the frame, the selected target's id.
fn shown(workbench: &Workbench) -> (String, usize, String) {
    let view = workbench.view.as_ref().expect("a view");
    let (id, _) = view.target().expect("a target");
    (
        workbench.entries[view.entry].name.clone(),
        view.frame,
        id.clone(),
    )
}

fn step(workbench: &mut Workbench, forward: bool) -> (String, usize, String) {
    workbench.apply(Action::StepFailure(forward));
    loaded(workbench);
    shown(workbench)
}

fn at(name: &str, frame: usize, target: &str) -> (String, usize, String) {
    (name.to_owned(), frame, target.to_owned())
}

#[test]
fn failures_are_visited_in_list_order_across_sessions_and_attempts_and_wrap() {
    let folder = labelled_season("operator-failures");
    let mut workbench = quiet_workbench();
    workbench.apply(Action::OpenPath(folder));
    loaded(&mut workbench);
    assert_eq!(shown(&workbench), at("dense-cluster", 0, "1"));

    // Forward: the failed target, the bag's failed attempts by frame (the frame analysed
    // in the background, the same entry kept), the second target of two-targets; then round.
    assert_eq!(step(&mut workbench, true), at("fig4a-single-push", 0, "1"));
    assert_eq!(step(&mut workbench, true), at("mcap-fig8a-drag", 1, "1"));
    assert_eq!(step(&mut workbench, true), at("mcap-fig8a-drag", 2, "1"));
    assert_eq!(step(&mut workbench, true), at("two-targets", 0, "2"));
    assert_eq!(
        step(&mut workbench, true),
        at("fig4a-single-push", 0, "1"),
        "wraps round to the first failure"
    );
    // Backward from the first: round to the last, then back along the attempts.
    assert_eq!(step(&mut workbench, false), at("two-targets", 0, "2"));
    assert_eq!(step(&mut workbench, false), at("mcap-fig8a-drag", 2, "1"));
    assert_eq!(step(&mut workbench, false), at("mcap-fig8a-drag", 1, "1"));

    // Only one cause tag: the one attempt that carries it, whatever is shown.
    workbench.apply(Action::SetListOrder(ListOrder {
        sort: ListSort::AsListed,
        filter: ListFilter {
            outcome: None,
            cause_tag: Some("leaf-captured".to_owned()),
        },
    }));
    assert_eq!(
        names(&workbench, &workbench.shown_entries()),
        ["mcap-fig8a-drag"]
    );
    assert_eq!(step(&mut workbench, true), at("mcap-fig8a-drag", 1, "1"));
    assert_eq!(
        step(&mut workbench, true),
        at("mcap-fig8a-drag", 1, "1"),
        "the only one: wrapping comes back to it"
    );
}

#[test]
fn a_failed_second_target_is_selected_when_jumped_to() {
    let folder = sessions_with(
        "operator-second-target",
        &[
            ("fig8a-drag", ""),
            (
                "two-targets",
                // The second [[targets]] is the file's last table: the label is target 2's.
                "[targets.outcome]\ndrag = \"failure\"\ncause_tag = \"blocked\"\n",
            ),
        ],
    );
    let mut workbench = quiet_workbench();
    workbench.apply(Action::OpenPath(folder));
    loaded(&mut workbench);
    assert_eq!(step(&mut workbench, true), at("two-targets", 0, "2"));
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.selected_target, 1, "the second target is selected");
}

#[test]
fn the_list_sorts_and_filters_by_outcome_and_cause_and_next_follows_it() {
    let folder = labelled_season("operator-list");
    let mut workbench = quiet_workbench();
    workbench.apply(Action::OpenPath(folder));
    loaded(&mut workbench);
    let all = workbench.shown_entries();
    assert_eq!(
        names(&workbench, &all),
        [
            "dense-cluster",
            "fig4a-single-push",
            "fig8a-drag",
            "mcap-fig8a-drag",
            "two-targets"
        ]
    );
    let bag = &workbench.entries[3];
    assert_eq!(
        bag.picks.iter().map(|p| p.pick.clone()).collect::<Vec<_>>(),
        [
            Pick::Target("1".to_owned()),
            Pick::Attempt {
                frame: 0,
                target: "1".to_owned()
            },
            Pick::Attempt {
                frame: 1,
                target: "1".to_owned()
            },
            Pick::Attempt {
                frame: 2,
                target: "1".to_owned()
            },
        ],
        "targets, then attempts by frame"
    );

    let order = |sort, outcome, cause_tag: Option<&str>| ListOrder {
        sort,
        filter: ListFilter {
            outcome,
            cause_tag: cause_tag.map(str::to_owned),
        },
    };
    workbench.apply(Action::SetListOrder(order(ListSort::Outcome, None, None)));
    assert_eq!(
        names(&workbench, &workbench.shown_entries()),
        [
            "fig4a-single-push",
            "mcap-fig8a-drag",
            "two-targets",
            "dense-cluster",
            "fig8a-drag"
        ],
        "failures first, then unlabelled, then successes; ties as listed"
    );
    workbench.apply(Action::SetListOrder(order(ListSort::CauseTag, None, None)));
    assert_eq!(
        names(&workbench, &workbench.shown_entries())[..2],
        ["mcap-fig8a-drag", "fig4a-single-push"],
        "leaf-captured before stem, the untagged after"
    );
    workbench.apply(Action::SetListOrder(order(
        ListSort::AsListed,
        Some(StageOutcome::Failure),
        None,
    )));
    assert_eq!(
        names(&workbench, &workbench.shown_entries()),
        ["fig4a-single-push", "mcap-fig8a-drag", "two-targets"]
    );
    workbench.apply(Action::SetListOrder(order(
        ListSort::AsListed,
        Some(StageOutcome::Success),
        None,
    )));
    assert_eq!(
        names(&workbench, &workbench.shown_entries()),
        ["fig8a-drag", "mcap-fig8a-drag"],
        "a labelled success, and the bag's successful attempt"
    );
    workbench.apply(Action::SetListOrder(order(
        ListSort::AsListed,
        Some(StageOutcome::Failure),
        Some("stem"),
    )));
    assert_eq!(
        names(&workbench, &workbench.shown_entries()),
        ["fig4a-single-push"]
    );

    // Next and previous walk the list as shown: from an entry it hides, its first.
    workbench.apply(Action::SetListOrder(order(
        ListSort::AsListed,
        Some(StageOutcome::Failure),
        None,
    )));
    workbench.apply(Action::Next);
    loaded(&mut workbench);
    assert_eq!(shown(&workbench).0, "fig4a-single-push");
    workbench.apply(Action::Next);
    loaded(&mut workbench);
    assert_eq!(shown(&workbench).0, "mcap-fig8a-drag");
    workbench.apply(Action::Previous);
    loaded(&mut workbench);
    assert_eq!(shown(&workbench).0, "fig4a-single-push");
    workbench.apply(Action::Previous);
    loaded(&mut workbench);
    assert_eq!(
        shown(&workbench).0,
        "fig4a-single-push",
        "no wrapping past the first"
    );
}

#[test]
fn keys_ask_for_the_actions_the_help_lists() {
    let folder = labelled_season("operator-keys");
    let mut workbench = quiet_workbench();
    workbench.apply(Action::OpenPath(folder.join("mcap-fig8a-drag")));
    loaded(&mut workbench);
    workbench.apply(Action::SetFrame(1));
    loaded(&mut workbench);
    let frames = workbench.view.as_ref().expect("a view").frames.len();
    assert!(frames >= 3, "the bag has {frames} frames");
    let press = |workbench: &Workbench, press: KeyPress| actions_for(press, workbench);
    let plain = KeyPress::plain;

    assert_eq!(press(&workbench, plain(Key::Space)), [Action::Play]);
    workbench.apply(Action::Play);
    assert_eq!(press(&workbench, plain(Key::Space)), [Action::Pause]);
    assert_eq!(
        press(&workbench, plain(Key::ArrowRight)),
        [Action::SetFrame(2)]
    );
    assert_eq!(
        press(&workbench, plain(Key::ArrowLeft)),
        [Action::SetFrame(0)]
    );
    assert_eq!(press(&workbench, plain(Key::N)), [Action::Next]);
    assert_eq!(press(&workbench, plain(Key::PageDown)), [Action::Next]);
    assert_eq!(press(&workbench, plain(Key::P)), [Action::Previous]);
    assert_eq!(
        press(&workbench, plain(Key::F)),
        [Action::StepFailure(true)]
    );
    assert_eq!(
        press(&workbench, KeyPress::with_shift(Key::F)),
        [Action::StepFailure(false)]
    );
    assert_eq!(
        press(&workbench, plain(Key::Num1)),
        [Action::SeekStage(Stage::Horizontal)]
    );
    assert_eq!(
        press(&workbench, plain(Key::Num2)),
        [Action::SeekStage(Stage::Vertical)]
    );
    assert_eq!(
        press(&workbench, plain(Key::Num3)),
        [Action::SeekStage(Stage::Drag)]
    );
    assert_eq!(
        press(&workbench, KeyPress::with_command(Key::S)),
        [Action::WriteReport]
    );
    assert!(
        press(&workbench, plain(Key::S)).is_empty(),
        "S alone saves nothing"
    );
    assert_eq!(
        press(&workbench, KeyPress::with_shift(Key::Questionmark)),
        [Action::ToggleHelp]
    );
    assert!(
        press(&workbench, plain(Key::Escape)).is_empty(),
        "no help to close"
    );
    workbench.apply(Action::ToggleHelp);
    assert!(workbench.help_shown);
    assert_eq!(press(&workbench, plain(Key::Escape)), [Action::ToggleHelp]);
    assert_eq!(
        press(&workbench, plain(Key::L)),
        [Action::ShowAllBlockLabels(true)]
    );
    // One target: up and down have nowhere to go.
    assert!(press(&workbench, plain(Key::ArrowUp)).is_empty());
    assert!(press(&workbench, plain(Key::ArrowDown)).is_empty());

    // At the first frame, left stops; the keys' actions, applied, do what they say.
    workbench.apply_all(press(&workbench, plain(Key::ArrowLeft)));
    loaded(&mut workbench);
    assert_eq!(workbench.view.as_ref().expect("a view").frame, 0);
    assert!(press(&workbench, plain(Key::ArrowLeft)).is_empty());
    workbench.apply_all(press(&workbench, plain(Key::F)));
    loaded(&mut workbench);
    assert_eq!(shown(&workbench), at("mcap-fig8a-drag", 1, "1"));

    // Two targets: down selects the second, up the first.
    workbench.apply(Action::OpenPath(folder.join("two-targets")));
    loaded(&mut workbench);
    assert_eq!(
        press(&workbench, plain(Key::ArrowDown)),
        [Action::SelectTarget(1)]
    );
    workbench.apply_all(press(&workbench, plain(Key::ArrowDown)));
    assert_eq!(
        press(&workbench, plain(Key::ArrowUp)),
        [Action::SelectTarget(0)]
    );
    assert!(press(&workbench, plain(Key::ArrowDown)).is_empty());
    // A single frame: left and right ask for nothing.
    assert!(press(&workbench, plain(Key::ArrowRight)).is_empty());
}

#[test]
fn an_unlabelled_stage_with_nothing_to_move_shows_no_obstacle_once_shown() {
    let folder = labelled_season("operator-badges");
    let mut workbench = quiet_workbench();
    workbench.apply(Action::OpenPath(folder));
    loaded(&mut workbench);
    // fig8a-drag: stage 1 none, stage 2 straight, stage 3 drag; stage 1 labelled success.
    let index = workbench
        .entries
        .iter()
        .position(|e| e.name == "fig8a-drag")
        .expect("listed");
    let badges = |workbench: &Workbench| {
        let entry = &workbench.entries[index];
        let (id, outcomes) = &entry.badges[0];
        entry.target_badges(id, outcomes)
    };
    assert_eq!(
        badges(&workbench),
        [
            Badge::Success,
            Badge::Unknown,
            Badge::Unknown,
            Badge::Success
        ],
        "not shown yet: nothing known of its plan"
    );
    workbench.apply(Action::Select(index));
    loaded(&mut workbench);
    assert_eq!(
        badges(&workbench),
        [
            Badge::Success,
            Badge::NoObstacle,
            Badge::Unknown,
            Badge::Success
        ],
        "the label wins over no obstacle; the drag had an obstacle"
    );
}

/// The labels logged for `entity`, their text colours and whether they are shown.
#[derive(Debug, Default)]
struct Labels {
    texts: Vec<String>,
    colours: Vec<u32>,
    shown: Option<bool>,
}

#[test]
fn occupied_blocks_are_labelled_near_white_and_free_ones_on_request() {
    let logged: Arc<Mutex<Vec<Chunk>>> = Arc::new(Mutex::new(Vec::new()));
    let sink = logged.clone();
    let mut workbench = Workbench::new(Arc::new(move |messages: &[LogMsg]| {
        let mut kept = sink.lock().expect("not poisoned");
        for message in messages {
            if let LogMsg::ArrowMsg(store_id, arrow_msg) = message
                && store_id.is_recording()
            {
                kept.push(Chunk::from_arrow_msg(arrow_msg).expect("a chunk"));
            }
        }
    }));
    workbench.apply(Action::OpenPath(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/dense-cluster"),
    ));
    loaded(&mut workbench);
    workbench.flush_viewer();
    let labels_of = |chunks: &[Chunk], entity: &str| -> Labels {
        let mut found = Labels::default();
        for chunk in chunks
            .iter()
            .filter(|c| c.entity_path().to_string() == entity)
        {
            let text = rerun::Points3D::descriptor_labels().component;
            for batch in chunk.iter_component::<rerun::components::Text>(text) {
                found.texts = batch.iter().map(|t| t.as_str().to_owned()).collect();
            }
            let colour = rerun::Points3D::descriptor_colors().component;
            for batch in chunk.iter_component::<rerun::components::Color>(colour) {
                found.colours = batch.iter().map(|c| c.0.0).collect();
            }
            let show = rerun::Points3D::descriptor_show_labels().component;
            for batch in chunk.iter_component::<rerun::components::ShowLabels>(show) {
                if let Some(value) = batch.first() {
                    found.shown = Some(value.0.0);
                }
            }
        }
        found
    };
    let view = workbench.view.as_ref().expect("a view");
    let (_, target) = &view.analysis.targets[0];
    let min_points = view.params.min_points;
    let expected: Vec<String> = pushdrag::model::Layer::ALL
        .into_iter()
        .flat_map(|layer| {
            pushdrag::model::BlockName::ALL
                .into_iter()
                .map(move |name| (layer, name))
        })
        .filter(|&(layer, name)| target.counts.get(layer, name) >= min_points)
        .map(|(layer, name)| format!("{name} {}", target.counts.get(layer, name)))
        .collect();
    assert!(
        expected.len() >= 8,
        "dense-cluster is crowded: {expected:?}"
    );
    let chunks = logged.lock().expect("not poisoned").clone();
    let occupied = labels_of(&chunks, "/targets/1/labels/occupied");
    assert_eq!(
        occupied.texts, expected,
        "every occupied block, with its count"
    );
    assert_eq!(occupied.shown, Some(true));
    let near_white = rerun::Color::from_rgb(240, 240, 240).0.0;
    assert_eq!(occupied.colours, [near_white], "near-white text");
    let free = labels_of(&chunks, "/targets/1/labels/free");
    assert_eq!(free.texts.len(), 36 - expected.len());
    assert_eq!(
        free.shown,
        Some(false),
        "the free blocks' labels start hidden"
    );
    let fruit = labels_of(&chunks, "/targets/1/labels/fruit");
    assert_eq!(fruit.texts, ["target 1"]);
    assert_eq!(fruit.colours, [near_white], "not red on red");

    logged.lock().expect("not poisoned").clear();
    workbench.apply(Action::ShowAllBlockLabels(true));
    workbench.flush_viewer();
    let chunks = logged.lock().expect("not poisoned").clone();
    assert_eq!(
        labels_of(&chunks, "/targets/1/labels/free").shown,
        Some(true)
    );
    assert!(
        labels_of(&chunks, "/targets/1/labels/occupied")
            .texts
            .is_empty(),
        "only the switch is logged, not the blocks"
    );
}

/// `view --failures` starts at the list's first failure, also when the session opened
/// first is itself that failure (stepping to the "next" one would skip it).
#[test]
fn the_first_failure_is_the_first_in_the_list_even_when_it_is_shown() {
    let folder = sessions_with(
        "operator-first-failure",
        &[
            (
                "dense-cluster",
                "[targets.outcome]\nwhole = \"failure\"\ncause_tag = \"blocked\"\n",
            ),
            ("fig4a-single-push", ""),
            (
                "fig8a-drag",
                "[targets.outcome]\ndrag = \"failure\"\nwhole = \"failure\"\n",
            ),
        ],
    );
    let mut workbench = quiet_workbench();
    workbench.apply(Action::OpenPath(folder));
    loaded(&mut workbench);
    assert_eq!(shown(&workbench), at("dense-cluster", 0, "1"));
    workbench.apply(Action::StepFailure(true));
    loaded(&mut workbench);
    assert_eq!(shown(&workbench), at("fig8a-drag", 0, "1"));
    workbench.apply(Action::FirstFailure);
    loaded(&mut workbench);
    assert_eq!(shown(&workbench), at("dense-cluster", 0, "1"));
}
