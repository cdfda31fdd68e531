//! The desktop app's behaviour, driven through its state (no window): what a change re-plans
//! and re-logs, labels kept on disk across a session switch, bad files dropped on the
//! window, playback commands and bug reports.
#![cfg(feature = "record")]

mod common;

use pushdrag::app::Action;
use pushdrag::app::workbench::{EntryKind, ViewerCommand, Workbench};
use pushdrag::formats::session::{Outcome, Session, StageOutcome};
use pushdrag::model::{ParamKey, ParamValue};
use pushdrag::planner::Stage;
use rerun::log::{Chunk, LogMsg};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A viewer feed that keeps what `keep` makes of every recording chunk it is handed.
fn feed_keeping<T: Send + 'static>(
    keep: impl Fn(&Chunk) -> T + Send + Sync + 'static,
) -> (pushdrag::app::workbench::Feed, Arc<Mutex<Vec<T>>>) {
    let logged = Arc::new(Mutex::new(Vec::new()));
    let sink = logged.clone();
    let feed: pushdrag::app::workbench::Feed = Arc::new(move |messages: &[LogMsg]| {
        let mut kept = sink.lock().expect("not poisoned");
        for message in messages {
            if let LogMsg::ArrowMsg(store_id, arrow_msg) = message
                && store_id.is_recording()
            {
                kept.push(keep(&Chunk::from_arrow_msg(arrow_msg).expect("a chunk")));
            }
        }
    });
    (feed, logged)
}

/// A workbench whose viewer feed records the entity paths of every chunk it is handed.
fn workbench() -> (Workbench, Arc<Mutex<Vec<String>>>) {
    let (feed, logged) = feed_keeping(|chunk| chunk.entity_path().to_string());
    (Workbench::new(feed), logged)
}

/// The text components of `chunk` (a decision document's markdown), joined.
fn texts_of(chunk: &Chunk) -> String {
    let component = rerun::TextDocument::descriptor_text().component;
    let mut text = String::new();
    for texts in chunk.iter_component::<rerun::components::Text>(component) {
        for part in texts.iter() {
            text.push_str(part.as_str());
        }
    }
    text
}

/// The recording chunks of an `.rrd` the app wrote.
fn chunks_in(rrd: &Path) -> Vec<Chunk> {
    let bytes = std::fs::read(rrd).expect("written");
    rerun::external::re_log_encoding::DecoderApp::decode_eager(&bytes[..])
        .expect("an rrd stream")
        .collect::<Result<Vec<LogMsg>, _>>()
        .expect("decodes")
        .iter()
        .filter_map(|message| match message {
            LogMsg::ArrowMsg(store_id, arrow_msg) if store_id.is_recording() => {
                Some(Chunk::from_arrow_msg(arrow_msg).expect("a chunk"))
            }
            _ => None,
        })
        .collect()
}

/// The entity paths handed to the feed since the last call (the workbench hands its log to
/// the viewer without waiting: this waits for what it handed over).
fn take(workbench: &Workbench, logged: &Arc<Mutex<Vec<String>>>) -> Vec<String> {
    workbench.flush_viewer();
    std::mem::take(&mut *logged.lock().expect("not poisoned"))
}

/// Copies shipped sessions into a scratch folder, so tests may label them.
fn copy_sessions(test: &str, names: &[&str]) -> PathBuf {
    let folder = common::scratch(test);
    for name in names {
        common::copy_session(name, &folder);
    }
    folder
}

/// Waits for the label saves handed to the disk worker (they run off the UI thread).
fn saved(workbench: &mut Workbench) {
    assert!(
        workbench.wait_for_saves(Duration::from_secs(60)),
        "saved in time"
    );
}

fn loaded(workbench: &mut Workbench) {
    assert!(
        workbench.wait_for_load(Duration::from_secs(120)),
        "loads in time"
    );
    let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
    assert!(errors.is_empty(), "{errors:?}");
}

/// The ids of the shown frame's targets.
fn target_ids(workbench: &Workbench) -> Vec<String> {
    let view = workbench.view.as_ref().expect("a view");
    view.analysis
        .target_ids()
        .into_iter()
        .map(str::to_owned)
        .collect()
}

fn stage1(workbench: &Workbench) -> &'static str {
    let view = workbench.view.as_ref().expect("a view");
    view.target()
        .expect("a target")
        .1
        .plan
        .horizontal
        .strategy
        .as_str()
}

#[test]
fn a_threshold_change_replans_and_relogs_the_plan_but_not_the_cloud() {
    let folder = copy_sessions("app-threshold", &["fig4a-single-push"]);
    let (mut workbench, logged) = workbench();
    workbench.open_path(&folder.join("fig4a-single-push"));
    loaded(&mut workbench);
    let first = take(&workbench, &logged);
    assert!(
        first.iter().any(|p| p == "/cloud"),
        "the cloud is logged on open"
    );
    assert_eq!(stage1(&workbench), "single");
    let counts_before = workbench.view.as_ref().expect("a view").analysis.targets[0]
        .1
        .counts;

    workbench
        .set_param(ParamKey::ThresholdH, ParamValue::Count(6))
        .expect("t_h 6 is valid");
    assert_eq!(stage1(&workbench), "zigzag", "five free blocks < t_h 6");
    let relogged = take(&workbench, &logged);
    assert!(
        relogged.iter().any(|p| p == "/targets/1/plan/stage1"),
        "the plan is re-logged: {relogged:?}"
    );
    assert!(relogged.iter().any(|p| p == "/targets/1/decision"));
    assert!(
        !relogged.iter().any(|p| p.starts_with("/cloud")),
        "the cloud is not re-sent: {relogged:?}"
    );
    assert!(
        !relogged.iter().any(|p| p.contains("/roi/")),
        "the blocks did not change"
    );
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(
        view.analysis.targets[0].1.counts, counts_before,
        "no recount"
    );
    assert_eq!(workbench.changed_keys(), vec![ParamKey::ThresholdH]);
    assert_eq!(
        workbench.last_update.as_ref().map(|u| u.what),
        Some("re-planned")
    );

    // A geometry change recounts, in the background: the blocks and the obstacle points,
    // still not the cloud.
    workbench
        .set_param(ParamKey::BlockMargin, ParamValue::Positive(0.012))
        .expect("valid");
    assert!(workbench.is_retuning(), "recounted off the UI thread");
    loaded(&mut workbench);
    let relogged = take(&workbench, &logged);
    assert!(relogged.iter().any(|p| p == "/targets/1/roi/layer4/R_C"));
    assert!(relogged.iter().any(|p| p == "/cloud/obstacles"));
    assert!(!relogged.iter().any(|p| p == "/cloud"));
    assert_ne!(
        workbench.view.as_ref().expect("a view").analysis.targets[0]
            .1
            .counts,
        counts_before,
        "recounted"
    );

    // Out of range: refused, nothing changes.
    assert!(
        workbench
            .set_param(ParamKey::ThresholdH, ParamValue::Count(9))
            .is_err()
    );
    assert_eq!(stage1(&workbench), "zigzag");

    // Revert: back to the saved values, the saved decision.
    workbench.reset_all(false);
    loaded(&mut workbench);
    assert_eq!(stage1(&workbench), "single");
    assert!(workbench.changed_keys().is_empty());
}

#[test]
fn saved_parameters_reach_the_session_file() {
    let folder = copy_sessions("app-save-params", &["fig4a-single-push"]);
    let (mut workbench, _logged) = workbench();
    workbench.open_path(&folder.join("fig4a-single-push"));
    loaded(&mut workbench);
    workbench
        .set_param(ParamKey::AmplitudeH, ParamValue::Positive(0.025))
        .expect("valid");
    workbench.save_params();
    assert!(workbench.wait_for_saves(Duration::from_secs(20)), "saved");
    assert!(workbench.changed_keys().is_empty());
    let session = Session::load(&folder.join("fig4a-single-push")).expect("loads");
    assert_eq!(session.params.a_h, 0.025);
}

#[test]
fn unsaved_parameters_stay_with_their_session_across_a_switch() {
    let folder = copy_sessions("app-unsaved", &["fig4a-single-push", "fig8a-drag"]);
    let (mut workbench, _logged) = workbench();
    workbench.open_path(&folder);
    loaded(&mut workbench);
    assert_eq!(stage1(&workbench), "single");
    workbench
        .set_param(ParamKey::ThresholdH, ParamValue::Count(6))
        .expect("valid");
    assert_eq!(stage1(&workbench), "zigzag");
    assert!(workbench.has_unsaved_tuning(0));
    assert!(!workbench.has_unsaved_tuning(1));

    // The other session opens with its own saved parameters; the tuning is remembered.
    workbench.next();
    loaded(&mut workbench);
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.title, "fig8a-drag");
    assert_eq!(view.params.t_h, view.saved_params.t_h);
    assert!(workbench.changed_keys().is_empty());
    assert!(workbench.has_unsaved_tuning(0), "marked in the list");
    assert!(!workbench.has_unsaved_tuning(1));

    // Back again: the tuning is in force, still unsaved, and the plan follows it.
    workbench.previous();
    loaded(&mut workbench);
    assert_eq!(workbench.view.as_ref().expect("a view").params.t_h, 6);
    assert_eq!(workbench.changed_keys(), vec![ParamKey::ThresholdH]);
    assert_eq!(stage1(&workbench), "zigzag");
    let on_disk = Session::load(&folder.join("fig4a-single-push")).expect("loads");
    assert_ne!(on_disk.params.t_h, 6, "nothing was written");

    // Reverted, then switched away and back: the saved parameters again, nothing marked.
    workbench.reset_all(false);
    workbench.next();
    loaded(&mut workbench);
    assert!(!workbench.has_unsaved_tuning(0));
    workbench.previous();
    loaded(&mut workbench);
    assert!(workbench.changed_keys().is_empty());
    assert_eq!(stage1(&workbench), "single");
}

#[test]
fn an_outcome_edit_is_on_disk_after_switching_session() {
    let folder = copy_sessions("app-outcome", &["fig4a-single-push", "fig8a-drag"]);
    let (mut workbench, _logged) = workbench();
    workbench.open_path(&folder);
    loaded(&mut workbench);
    assert_eq!(workbench.entries.len(), 2);
    assert_eq!(workbench.entries[0].name, "fig4a-single-push");
    let outcome = Outcome {
        horizontal: StageOutcome::Success,
        vertical: StageOutcome::Failure,
        whole: StageOutcome::Failure,
        cause_tag: "leaf-captured".to_owned(),
        note: "a leaf went up with the berry".to_owned(),
        ..Outcome::default()
    };
    workbench.set_outcome("1", outcome.clone());
    saved(&mut workbench);
    assert_eq!(
        workbench.entries[0].badges[0].1,
        [
            StageOutcome::Success,
            StageOutcome::Failure,
            StageOutcome::Unknown,
            StageOutcome::Failure
        ],
        "the list's badge follows"
    );
    workbench.next();
    loaded(&mut workbench);
    assert_eq!(workbench.view.as_ref().expect("a view").title, "fig8a-drag");
    // A session opened alone lists its siblings, itself selected.
    let (mut alone, _) = self::workbench();
    alone.open_path(&folder.join("fig8a-drag"));
    assert_eq!(alone.entries.len(), 2);
    assert_eq!(alone.current, Some(1));

    let on_disk = Session::load(&folder.join("fig4a-single-push")).expect("loads");
    let saved = on_disk.targets[0].outcome.clone().expect("an outcome");
    assert_eq!(
        (saved.horizontal, saved.vertical, saved.whole),
        (outcome.horizontal, outcome.vertical, outcome.whole)
    );
    assert_eq!(saved.note, outcome.note);
    assert_eq!(saved.cause_tag, "leaf-captured");
    assert!(
        saved.at.ends_with('Z') && saved.at.len() == 20,
        "{}",
        saved.at
    );

    // Back again: the label is shown as saved.
    workbench.previous();
    loaded(&mut workbench);
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.outcome("1").note, outcome.note);
}

#[test]
fn a_malformed_dropped_file_shows_an_error_and_keeps_the_view() {
    let folder = copy_sessions("app-dropped", &["fig8a-drag"]);
    let (mut workbench, _logged) = workbench();
    workbench.open_path(&folder.join("fig8a-drag"));
    loaded(&mut workbench);

    let broken = folder.join("broken.pcd");
    std::fs::write(&broken, b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4\n").expect("written");
    workbench.open_dropped(&broken);
    assert!(workbench.wait_for_load(Duration::from_secs(30)));
    let error = workbench
        .messages
        .iter()
        .find(|m| m.is_error)
        .expect("an error in the panel");
    assert!(error.text.starts_with("error: "), "{}", error.text);
    assert!(error.text.contains("broken.pcd"), "{}", error.text);
    let view = workbench.view.as_ref().expect("the view stays");
    assert_eq!(view.title, "fig8a-drag");
    let entry = workbench
        .entries
        .iter()
        .find(|e| e.path == broken)
        .expect("listed");
    assert_eq!(entry.kind, EntryKind::Cloud);
    assert!(entry.problem.is_some(), "marked in the list");
    assert_eq!(
        workbench.current,
        Some(0),
        "the list points at what is shown"
    );

    // A path that is nothing at all.
    workbench.open_dropped(&folder.join("no-such-file.ply"));
    assert!(
        workbench
            .messages
            .last()
            .is_some_and(|m| m.is_error && m.text.contains("no-such-file.ply"))
    );
    // And the app still works.
    workbench
        .set_param(ParamKey::ThresholdH, ParamValue::Count(2))
        .expect("valid");
}

#[test]
fn playback_and_hover_and_report() {
    let folder = copy_sessions("app-playback", &["fig8a-drag"]);
    let (mut workbench, logged) = workbench();
    workbench.reports_folder = folder.join("reports");
    workbench.open_path(&folder.join("fig8a-drag"));
    loaded(&mut workbench);
    take(&workbench, &logged);

    workbench.play();
    workbench.seek_stage(Stage::Drag);
    let commands = workbench.take_viewer_commands();
    assert!(matches!(
        commands[0],
        ViewerCommand::Play { from, .. } if from == 0.0
    ));
    let view = workbench.view.as_ref().expect("a view");
    let drag_start = view
        .stage_starts()
        .iter()
        .find(|(stage, _)| *stage == Stage::Drag)
        .map(|&(_, t)| t)
        .expect("fig8a drags");
    assert_eq!(
        commands[1],
        ViewerCommand::Seek {
            seconds: drag_start
        }
    );
    assert!(drag_start > 0.0);

    workbench.hover(Some((
        pushdrag::model::Layer::Above,
        pushdrag::model::BlockName::L_F,
    )));
    assert_eq!(
        take(&workbench, &logged),
        vec!["/targets/1/highlight".to_owned()]
    );
    workbench.hover(Some((
        pushdrag::model::Layer::Above,
        pushdrag::model::BlockName::L_F,
    )));
    assert!(
        take(&workbench, &logged).is_empty(),
        "the same block is not re-logged"
    );
    workbench.hover(None);
    assert_eq!(
        take(&workbench, &logged),
        vec!["/targets/1/highlight".to_owned()]
    );

    let report = workbench.write_report().expect("a report");
    assert!(report.starts_with(folder.join("reports")));
    let name = report.file_name().expect("a name").to_string_lossy();
    assert!(
        name.starts_with("fig8a-drag-") && name.ends_with("Z.rrd"),
        "{name}"
    );
    if let Some(keep) = std::env::var_os("PUSHDRAG_KEEP_REPORT") {
        // For `.ci/run`, which has the official rerun CLI verify it.
        std::fs::copy(&report, keep).expect("kept");
    }
    let chunks = chunks_in(&report);
    let paths: Vec<String> = chunks.iter().map(|c| c.entity_path().to_string()).collect();
    let report_text: String = chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == "/report")
        .map(texts_of)
        .collect();
    for expected in [
        "/cloud",
        "/targets/1/plan/stage3",
        "/targets/1/decision",
        "/report",
    ] {
        assert!(
            paths.iter().any(|p| p == expected),
            "{expected} in {paths:?}"
        );
    }
    assert!(
        report_text.contains(&format!("pushdrag {}", env!("CARGO_PKG_VERSION"))),
        "{report_text}"
    );
    assert!(
        report_text.contains("t_h = 4"),
        "the parameters: {report_text}"
    );
    assert!(
        report_text.contains("**drag**"),
        "the decisions: {report_text}"
    );
    assert!(
        report_text.contains("As saved (none tuned away"),
        "{report_text}"
    );
    // A parameter tuned away from the session's value is marked, with the saved one.
    workbench
        .set_param(ParamKey::ThresholdH, ParamValue::Count(6))
        .expect("t_h 6 is valid");
    let tuned = workbench.write_report().expect("a report");
    assert_ne!(tuned, report, "a second report does not replace the first");
    assert!(report.exists());
    let tuned_text: String = chunks_in(&tuned)
        .iter()
        .filter(|c| c.entity_path().to_string() == "/report")
        .map(texts_of)
        .collect();
    assert!(
        tuned_text.contains("- **`t_h`**: 6 (saved 4)"),
        "{tuned_text}"
    );
}

#[test]
fn the_frame_slider_analyses_another_frame_of_a_bag() {
    let folder = copy_sessions("app-frames", &["mcap-fig8a-drag"]);
    let (mut workbench, logged) = workbench();
    workbench.open_path(&folder.join("mcap-fig8a-drag"));
    loaded(&mut workbench);
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!((view.frame, view.frames.len()), (0, 3));
    let first_cloud = view.analysis.cloud_in_roi.positions.clone();
    take(&workbench, &logged);
    workbench.set_frame(2);
    loaded(&mut workbench);
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.frame, 2);
    assert_ne!(
        view.analysis.cloud_in_roi.positions, first_cloud,
        "another frame's points"
    );
    assert_eq!(
        view.target()
            .expect("the session's target")
            .1
            .plan
            .drag
            .strategy
            .as_str(),
        "drag"
    );
    let relogged = take(&workbench, &logged);
    assert!(
        relogged.iter().any(|p| p == "/cloud"),
        "the new frame's cloud is shown"
    );
    assert!(
        workbench
            .take_viewer_commands()
            .iter()
            .any(|c| matches!(c, ViewerCommand::Close(_))),
        "the previous frame's recording is closed"
    );
}

/// Defect: a frame analysed in the background used to put back the parameters and the
/// session it was started with, so a slider moved and an outcome typed while it ran were lost
/// (and the next save rewrote the file without that outcome).
#[test]
fn a_frame_loading_keeps_what_the_user_changed_meanwhile() {
    let folder = copy_sessions("app-frame-meanwhile", &["mcap-fig8a-drag"]);
    let (mut workbench, _logged) = workbench();
    workbench.apply(Action::OpenPath(folder.join("mcap-fig8a-drag")));
    loaded(&mut workbench);
    let typed = Outcome {
        drag: StageOutcome::Failure,
        note: "typed while frame 2 loaded".to_owned(),
        ..Outcome::default()
    };
    workbench.apply_all([
        Action::SetFrame(2),
        Action::SetParam(ParamKey::MinPoints, ParamValue::Count(100_000)),
        Action::EditOutcome {
            target: "1".to_owned(),
            outcome: typed.clone(),
            typing: false,
        },
    ]);
    loaded(&mut workbench);
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.frame, 2);
    assert_eq!(
        view.params.min_points, 100_000,
        "the slider stays where it was moved"
    );
    assert_eq!(
        view.target()
            .expect("a target")
            .1
            .plan
            .drag
            .strategy
            .as_str(),
        "none",
        "frame 2 is planned under the new min_points: no block is occupied"
    );
    assert_eq!(
        view.outcome("1").note,
        typed.note,
        "the outcome stays in the view"
    );
    workbench.apply(Action::SaveParams);
    assert!(workbench.wait_for_saves(Duration::from_secs(20)), "saved");
    let on_disk = Session::load(&folder.join("mcap-fig8a-drag")).expect("loads");
    assert_eq!(
        on_disk.outcome("1").note,
        typed.note,
        "and on disk after the next save"
    );
    assert_eq!(on_disk.params.min_points, 100_000);
}

/// Defect: two writers on one session each saved their in-memory document over the file.
#[test]
fn two_windows_on_one_session_keep_each_others_labels_and_hand_edits() {
    let folder = copy_sessions("app-two-windows", &["two-targets"]);
    let session = folder.join("two-targets");
    let (mut first, _) = workbench();
    let (mut second, _) = workbench();
    first.apply(Action::OpenPath(session.clone()));
    second.apply(Action::OpenPath(session.clone()));
    loaded(&mut first);
    loaded(&mut second);
    let ids = target_ids(&first);
    assert!(ids.len() >= 2, "{ids:?}");
    // Someone edits the file by hand while both windows are open.
    let file = session.join("session.toml");
    let text = std::fs::read_to_string(&file).expect("read");
    std::fs::write(&file, format!("# checked by hand\n{text}")).expect("written");
    first.set_outcome(
        &ids[0],
        Outcome {
            whole: StageOutcome::Success,
            note: "first window".to_owned(),
            ..Outcome::default()
        },
    );
    saved(&mut first);
    second.set_outcome(
        &ids[1],
        Outcome {
            whole: StageOutcome::Failure,
            note: "second window".to_owned(),
            ..Outcome::default()
        },
    );
    saved(&mut second);
    let errors: Vec<_> = first
        .messages
        .iter()
        .chain(&second.messages)
        .filter(|m| m.is_error)
        .collect();
    assert!(errors.is_empty(), "{errors:?}");
    let on_disk = Session::load(&session).expect("loads");
    assert_eq!(on_disk.outcome(&ids[0]).note, "first window");
    assert_eq!(on_disk.outcome(&ids[1]).note, "second window");
    let text = std::fs::read_to_string(&file).expect("read");
    assert!(
        text.starts_with("# checked by hand\n"),
        "the hand edit is kept"
    );
    // The second window's list shows the first window's label (it saved into the file as is).
    let view = second.view.as_ref().expect("a view");
    assert_eq!(view.outcome(&ids[0]).note, "first window");
    assert_eq!(
        second.entries[second.current.expect("one")].badges[0].1[3],
        StageOutcome::Success
    );
}

/// Defect: every keystroke in the cause or note field saved and fsynced the file and
/// re-logged the decision. Typed text is saved once typing pauses.
#[test]
fn typing_is_saved_once_it_pauses_not_on_every_keystroke() {
    let folder = copy_sessions("app-typing", &["fig8a-drag", "fig4a-single-push"]);
    let (mut workbench, logged) = workbench();
    workbench.apply(Action::OpenPath(folder.join("fig8a-drag")));
    loaded(&mut workbench);
    let file = folder.join("fig8a-drag").join("session.toml");
    let before = std::fs::read_to_string(&file).expect("read");
    take(&workbench, &logged);
    let start = std::time::Instant::now();
    let mut typed = Outcome::default();
    for (step, text) in ["a", "a le", "a leaf"].into_iter().enumerate() {
        typed.note = text.to_owned();
        workbench.edit_outcome_at(
            "1",
            typed.clone(),
            true,
            start + Duration::from_millis(100 * step as u64),
        );
        assert_eq!(
            std::fs::read_to_string(&file).expect("read"),
            before,
            "not saved while typing"
        );
    }
    assert!(
        take(&workbench, &logged).is_empty(),
        "nothing re-logged while typing"
    );
    assert_eq!(
        workbench.shown_outcome("1").note,
        "a leaf",
        "the panel shows what is typed"
    );
    assert!(
        !workbench.flush_outcome_if_due(start + Duration::from_millis(400)),
        "too soon"
    );
    assert!(
        workbench
            .flush_outcome_if_due(start + Duration::from_millis(200) + pushdrag::app::SAVE_PAUSE)
    );
    saved(&mut workbench);
    assert_eq!(
        Session::load(&folder.join("fig8a-drag"))
            .expect("loads")
            .outcome("1")
            .note,
        "a leaf"
    );
    assert!(
        take(&workbench, &logged)
            .iter()
            .any(|p| p == "/targets/1/decision"),
        "re-logged once saved"
    );

    // Typing, then switching session before the pause: saved on the switch.
    typed.note = "a leaf and a stem".to_owned();
    workbench.apply(Action::EditOutcome {
        target: "1".to_owned(),
        outcome: typed.clone(),
        typing: true,
    });
    workbench.apply(Action::Previous);
    loaded(&mut workbench);
    assert_eq!(
        Session::load(&folder.join("fig8a-drag"))
            .expect("loads")
            .outcome("1")
            .note,
        typed.note
    );
}

/// `pushdrag label` while the app has the session open: the app's next save keeps the
/// command's label, and the app's list shows it.
#[test]
fn a_label_written_by_the_command_while_the_app_is_open_is_kept_and_shown() {
    let folder = copy_sessions("app-and-label", &["two-targets"]);
    let session = folder.join("two-targets");
    let (mut workbench, _) = workbench();
    workbench.apply(Action::OpenPath(session.clone()));
    loaded(&mut workbench);
    let ids = target_ids(&workbench);
    let label = |args: &[&str]| {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_pushdrag"))
            .arg("label")
            .arg(&session)
            .args(args)
            .output()
            .expect("runs");
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
    };
    label(&[
        "--target",
        &ids[1],
        "--whole",
        "failure",
        "--note",
        "from the robot",
    ]);
    workbench.set_outcome(
        &ids[0],
        Outcome {
            whole: StageOutcome::Success,
            ..Outcome::default()
        },
    );
    saved(&mut workbench);
    let on_disk = Session::load(&session).expect("loads");
    assert_eq!(
        on_disk.outcome(&ids[1]).note,
        "from the robot",
        "not overwritten by the app"
    );
    assert_eq!(on_disk.outcome(&ids[0]).whole, StageOutcome::Success);
    assert_eq!(
        workbench
            .view
            .as_ref()
            .expect("a view")
            .outcome(&ids[1])
            .note,
        "from the robot"
    );

    // Labelled again while the app only shows it: reading the labels again shows it.
    label(&["--target", &ids[1], "--drag", "success"]);
    workbench.apply(Action::ReloadLabels);
    saved(&mut workbench);
    let entry = &workbench.entries[workbench.current.expect("one")];
    let badge = entry
        .badges
        .iter()
        .find(|(id, _)| *id == ids[1])
        .expect("a badge");
    assert_eq!(
        badge.1[2],
        StageOutcome::Success,
        "the list shows the command's label"
    );
}

/// A label that cannot be saved (a read-only session) keeps what was typed, says so once, and
/// is not retried on every frame.
#[cfg(unix)]
#[test]
fn a_label_that_cannot_be_saved_keeps_the_typed_text() {
    use std::os::unix::fs::PermissionsExt;
    let folder = copy_sessions("app-read-only", &["fig8a-drag"]);
    let (mut workbench, _) = workbench();
    workbench.apply(Action::OpenPath(folder.join("fig8a-drag")));
    loaded(&mut workbench);
    let file = folder.join("fig8a-drag").join("session.toml");
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).expect("chmod");
    let typed = Outcome {
        note: "kept though not saved".to_owned(),
        ..Outcome::default()
    };
    workbench.set_outcome("1", typed.clone());
    saved(&mut workbench);
    assert!(
        workbench
            .outcome_due_in(std::time::Instant::now())
            .is_some_and(|left| left > pushdrag::app::SAVE_PAUSE),
        "not tried again at once"
    );
    for _ in 0..5 {
        workbench.poll();
    }
    let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
    assert_eq!(errors.len(), 1, "said once: {errors:?}");
    assert!(errors[0].text.contains("read-only"), "{}", errors[0].text);
    assert_eq!(
        workbench.shown_outcome("1").note,
        typed.note,
        "the typed text stays"
    );
    assert!(workbench.has_unsaved_outcome());
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o644)).expect("chmod");
    workbench.flush_outcome();
    saved(&mut workbench);
    assert!(!workbench.has_unsaved_outcome());
    assert_eq!(
        Session::load(&folder.join("fig8a-drag"))
            .expect("loads")
            .outcome("1")
            .note,
        typed.note
    );
}

/// A robot's bag folder opened alone (dropped, or on the command line) is one entry, not a
/// folder of sessions: its frames load in the RoI frame through TF, its detections are the
/// targets, and the camera is logged at its pose.
#[test]
fn a_robot_bag_folder_opens_with_its_camera() {
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/robot-fig4a-single-push/bag");
    let (mut workbench, logged) = workbench();
    workbench.open_dropped(&bag);
    loaded(&mut workbench);
    assert_eq!(workbench.entries.len(), 1);
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.frames.len(), 3);
    assert!(view.camera.is_some(), "the shown frame's camera pose");
    assert_eq!(target_ids(&workbench), ["1"], "the detection is the target");
    let paths = take(&workbench, &logged);
    assert!(paths.iter().any(|p| p == "/camera"), "{paths:?}");
    assert!(paths.iter().any(|p| p == "/camera/image"), "{paths:?}");
}

/// Waits until the whole-bag plan has stopped (done, failed or cancelled).
fn bag_plan_finished(workbench: &mut Workbench) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while workbench.bag_plan.as_ref().is_some_and(|plan| plan.running) {
        assert!(
            std::time::Instant::now() < deadline,
            "the whole-bag plan finishes"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
        workbench.poll();
    }
}

/// Every frame of a bag planned in the background: each frame's decisions as the frame
/// itself plans them; a threshold change re-plans them from their counts at once, a
/// geometry change marks them stale; cancelling stops the job; jumping to a frame from the
/// list does not stop it.
#[test]
fn every_frame_of_a_bag_is_planned_in_the_background() {
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/robot-fig4a-single-push/bag");
    let (mut workbench, _logged) = workbench();
    workbench.open_dropped(&bag);
    loaded(&mut workbench);
    workbench.apply(Action::PlanBag { every: 1 });
    // Jumping to a frame while it runs: both finish.
    workbench.apply(Action::SetFrame(2));
    loaded(&mut workbench);
    bag_plan_finished(&mut workbench);
    let plan = workbench.bag_plan.as_ref().expect("a whole-bag plan");
    assert_eq!(plan.total, 3);
    let frames: Vec<usize> = plan.frames.iter().map(|f| f.frame).collect();
    assert_eq!(frames, [0, 1, 2]);
    assert!(plan.error.is_none(), "{:?}", plan.error);
    // Frame 2 as the view analysed it, and as the whole-bag plan did.
    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.frame, 2);
    let shown: Vec<String> = view
        .analysis
        .targets
        .iter()
        .map(|(_, t)| t.plan.horizontal.strategy.as_str().to_owned())
        .collect();
    let planned: Vec<String> = plan.frames[2]
        .targets
        .iter()
        .map(|t| t.plan.horizontal.strategy.as_str().to_owned())
        .collect();
    assert_eq!(shown, planned);
    assert_eq!(planned, ["single"], "five free ring blocks >= t_h 4");
    assert!(plan.frames[0].stamp_ns < plan.frames[2].stamp_ns);
    // t_h 6 > n_h 5: every frame's stage 1 turns to a zig-zag, from the kept counts.
    workbench.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(6)));
    let plan = workbench.bag_plan.as_ref().expect("a whole-bag plan");
    assert!(!plan.stale);
    assert!(
        plan.frames
            .iter()
            .all(|f| f.targets[0].plan.horizontal.strategy.as_str() == "zigzag"),
        "re-planned at once"
    );
    // A geometry change needs counting again.
    workbench.apply(Action::SetParam(
        ParamKey::BlockMargin,
        ParamValue::Positive(0.012),
    ));
    assert!(workbench.bag_plan.as_ref().expect("a plan").stale);
    // Cancelled at once: it stops, keeping what it planned.
    workbench.apply(Action::PlanBag { every: 2 });
    workbench.apply(Action::CancelBagPlan);
    bag_plan_finished(&mut workbench);
    let plan = workbench.bag_plan.as_ref().expect("a whole-bag plan");
    assert_eq!(plan.total, 2, "frames 0 and 2");
    assert!(plan.frames.len() <= 2);
}

/// A filter that drops the points darker than `intensity`.
fn dark_points_dropped(intensity: f32) -> pushdrag::perception::hsi::HsiFilter {
    use pushdrag::perception::hsi::{Action as RuleAction, HsiFilter, HsiRule};
    HsiFilter {
        rules: vec![HsiRule {
            name: "dark".to_owned(),
            action: RuleAction::Drop,
            hue: None,
            saturation: None,
            intensity: Some([0.0, intensity]),
        }],
    }
}

fn kept_points(workbench: &Workbench) -> usize {
    let view = workbench.view.as_ref().expect("a view");
    view.analysis.filter.kept.iter().filter(|k| **k).count()
}

/// A filter change is a pass over every point: it runs in the background, the call returns
/// with the view as it was, and what the user changes meanwhile (a threshold, the filter
/// again) is in what is installed.
#[test]
fn a_filter_change_is_redone_in_the_background_with_the_changes_made_meanwhile() {
    let folder = copy_sessions("app-retune", &["fig4a-single-push"]);
    let (mut workbench, logged) = workbench();
    workbench.apply(Action::OpenPath(folder.join("fig4a-single-push")));
    loaded(&mut workbench);
    take(&workbench, &logged);
    let kept_before = kept_points(&workbench);

    workbench.apply(Action::SetFilter(dark_points_dropped(0.3)));
    assert!(workbench.is_retuning());
    assert_eq!(
        kept_points(&workbench),
        kept_before,
        "the view is unchanged"
    );
    assert!(take(&workbench, &logged).is_empty(), "nothing logged yet");
    // Meanwhile: a threshold (re-planned at once) and the filter again (gathered).
    workbench.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(6)));
    workbench.apply(Action::SetFilter(dark_points_dropped(0.6)));
    loaded(&mut workbench);

    let view = workbench.view.as_ref().expect("a view");
    assert_eq!(view.hsi_filter, dark_points_dropped(0.6));
    let expected = dark_points_dropped(0.6).apply(&view.analysis.cloud_in_roi);
    assert_eq!(
        view.analysis.filter.kept, expected.kept,
        "the last filter's"
    );
    assert_ne!(kept_points(&workbench), kept_before);
    let (_, target) = view.target().expect("a target");
    assert_eq!(view.params.t_h, 6);
    assert_eq!(
        target.plan,
        pushdrag::planner::plan(&target.roi, &target.counts, &view.params),
        "planned under the threshold moved meanwhile"
    );
    assert_eq!(
        workbench.last_update.as_ref().map(|u| u.what),
        Some("refiltered and recounted")
    );
    assert!(
        take(&workbench, &logged).iter().any(|p| p == "/cloud"),
        "the cloud re-sent"
    );
}

/// Pick attempts in a bag: marked at a frame with its stamp, labelled there (not on the
/// target across the bag), and kept across a session switch, a restart and a kill (nothing
/// runs at exit); `report`'s season reads them as attempts.
#[test]
fn attempt_labels_survive_a_switch_a_restart_and_a_kill() {
    let folder = copy_sessions("app-attempts", &["mcap-fig8a-drag", "fig4a-single-push"]);
    let bag = folder.join("mcap-fig8a-drag");
    let open_bag_at_frame_2 = |workbench: &mut Workbench| {
        let index = workbench
            .entries
            .iter()
            .position(|e| e.name == "mcap-fig8a-drag")
            .expect("listed");
        workbench.apply(Action::Select(index));
        loaded(workbench);
        workbench.apply(Action::SetFrame(2));
        loaded(workbench);
    };
    let (mut workbench, _logged) = workbench();
    workbench.apply(Action::OpenPath(folder.clone()));
    loaded(&mut workbench);
    open_bag_at_frame_2(&mut workbench);
    let stamp = workbench.view.as_ref().expect("a view").frames.stamp_ns(2);
    workbench.apply(Action::MarkAttempt {
        target: "1".to_owned(),
        marked: true,
    });
    saved(&mut workbench);
    let on_disk = Session::load(&bag).expect("loads");
    assert_eq!(on_disk.attempts.len(), 1);
    assert_eq!(
        (on_disk.attempts[0].frame, on_disk.attempts[0].stamp_ns),
        (2, stamp)
    );
    assert!(stamp.is_some(), "a bag frame has its header stamp");

    // Typed, saved once typing pauses: into the attempt, not the target.
    let typed = Outcome {
        drag: StageOutcome::Failure,
        note: "a leaf slid back over the fruit".to_owned(),
        ..Outcome::default()
    };
    let start = std::time::Instant::now();
    workbench.edit_outcome_at("1", typed.clone(), true, start);
    assert!(workbench.flush_outcome_if_due(start + pushdrag::app::SAVE_PAUSE));
    saved(&mut workbench);
    let on_disk = Session::load(&bag).expect("loads");
    let attempt = on_disk.attempt(2, "1").expect("the attempt");
    assert_eq!(
        attempt.outcome.as_ref().map(|o| o.note.as_str()),
        Some(typed.note.as_str())
    );
    assert_ne!(
        on_disk.outcome("1").note,
        typed.note,
        "the target's own label is untouched"
    );

    // Another frame shows the target's label; a switch and back shows the attempt's.
    workbench.apply(Action::SetFrame(0));
    loaded(&mut workbench);
    assert_ne!(workbench.shown_outcome("1").note, typed.note);
    let other = workbench
        .entries
        .iter()
        .position(|e| e.name == "fig4a-single-push")
        .expect("listed");
    workbench.apply(Action::Select(other));
    loaded(&mut workbench);
    open_bag_at_frame_2(&mut workbench);
    assert_eq!(workbench.shown_outcome("1").note, typed.note);
    assert_eq!(workbench.shown_outcome("1").drag, StageOutcome::Failure);

    // A labelled attempt is not unmarked (its label would be lost).
    workbench.apply(Action::MarkAttempt {
        target: "1".to_owned(),
        marked: false,
    });
    saved(&mut workbench);
    assert!(
        workbench
            .messages
            .iter()
            .any(|m| m.is_error && m.text.contains("clear its outcome"))
    );
    assert!(
        Session::load(&bag)
            .expect("loads")
            .attempt(2, "1")
            .is_some()
    );

    // Killed: nothing runs at exit. A new app shows the attempt's label at its frame.
    std::mem::forget(workbench);
    let (mut restarted, _logged) = self::workbench();
    restarted.apply(Action::OpenPath(folder.clone()));
    loaded(&mut restarted);
    open_bag_at_frame_2(&mut restarted);
    assert_eq!(restarted.shown_outcome("1").note, typed.note);

    // The season counts it as an attempt, with its own outcome.
    let season = pushdrag::research::season::read_season(
        std::slice::from_ref(&bag),
        None,
        &|| false,
        &|| {},
    )
    .expect("read");
    let attempts: Vec<_> = season
        .targets
        .iter()
        .filter(|t| t.attempt_frame == Some(2))
        .collect();
    assert_eq!(attempts.len(), 1);
    assert_eq!(attempts[0].id, "1 @ frame 2");
    assert_eq!(
        attempts[0].outcome.as_ref().map(|o| o.drag),
        Some(StageOutcome::Failure)
    );
}

/// A session naming its `gripper_frame`: the app draws the arm's executed path beside the
/// plan and gives each stage's largest deviation in the decision document, and a threshold
/// change keeps them (the path is the bag's, not the plan's).
#[test]
fn a_sessions_gripper_frame_shows_the_arms_path_and_its_deviation() {
    let folder = common::scratch("app-gripper-frame");
    let session = folder.join("with-arm");
    common::synth_session_with_arm(&session);
    let (feed, documents) =
        feed_keeping(|chunk| (chunk.entity_path().to_string(), texts_of(chunk)));
    let mut workbench = Workbench::new(feed);
    workbench.open_dropped(&session);
    loaded(&mut workbench);
    let take_logged = |workbench: &Workbench| {
        workbench.flush_viewer();
        std::mem::take(&mut *documents.lock().expect("not poisoned"))
    };
    let logged = take_logged(&workbench);
    assert!(
        logged.iter().any(|(path, _)| path == "/arm/executed"),
        "{:?}",
        logged.iter().map(|(p, _)| p).collect::<Vec<_>>()
    );
    let decision = |logged: &[(String, String)]| -> String {
        logged
            .iter()
            .rev()
            .find(|(path, text)| path.ends_with("/decision") && !text.is_empty())
            .map(|(_, text)| text.clone())
            .expect("a decision document")
    };
    let document = decision(&logged);
    assert!(
        document.contains("## Executed path") && document.contains("gripper_link"),
        "{document}"
    );
    let stage_2 = document
        .lines()
        .find(|line| line.starts_with("- stage 2 vertical:"))
        .unwrap_or_else(|| panic!("stage 2 in {document}"));
    assert!(stage_2.ends_with(" mm"), "{stage_2}");
    workbench
        .set_param(ParamKey::ThresholdH, ParamValue::Count(6))
        .expect("a valid value");
    let document = decision(&take_logged(&workbench));
    assert!(document.contains("## Executed path"), "{document}");
}

/// The bug report of a bag planned frame by frame carries the series over time, on
/// `ros_time` at the frames' header stamps, as `record` logs them.
#[test]
fn a_bug_report_of_a_planned_bag_holds_its_series_on_ros_time() {
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/robot-fig4a-single-push/bag");
    let (mut workbench, _logged) = workbench();
    workbench.reports_folder = common::scratch("app-report-series");
    workbench.open_dropped(&bag);
    loaded(&mut workbench);
    workbench.apply(Action::PlanBag { every: 1 });
    bag_plan_finished(&mut workbench);
    let stamps: Vec<i64> = workbench
        .bag_plan
        .as_ref()
        .expect("a whole-bag plan")
        .frames
        .iter()
        .map(|f| i64::try_from(f.stamp_ns.expect("a stamp")).expect("fits"))
        .collect();
    assert_eq!(stamps.len(), 3);
    let report = workbench.write_report().expect("a report");
    let chunks = chunks_in(&report);
    let mut series_stamps: Vec<i64> = chunks
        .iter()
        .filter(|chunk| chunk.entity_path().to_string() == "/series/1/horizontal")
        .filter_map(|chunk| {
            chunk
                .timelines()
                .get(&rerun::TimelineName::from("ros_time"))
                .map(|column| column.times_raw().to_vec())
        })
        .flatten()
        .collect();
    let report_text: String = chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == "/report")
        .map(texts_of)
        .collect();
    series_stamps.sort_unstable();
    assert_eq!(series_stamps, stamps, "one point a frame at its stamp");
    assert!(report_text.contains("3 of 3 frames"), "{report_text}");
    // A geometry change leaves the counts behind: the next report has no series.
    workbench.apply(Action::SetParam(
        ParamKey::BlockMargin,
        ParamValue::Positive(0.012),
    ));
    loaded(&mut workbench);
    let report = workbench.write_report().expect("a report");
    let has_series = chunks_in(&report)
        .iter()
        .any(|chunk| chunk.entity_path().to_string().starts_with("/series"));
    assert!(!has_series, "stale series are not reported");
}
