//! Recordings that reopen: every shipped session recorded by the real `pushdrag record`, then
//! planned from the recording alone, must give the session's plan to the byte (with and
//! without a tuned parameter); the app reopens a bug report as the session it came from,
//! with its tuning, and keeps its labels beside it; bad recordings get one `error:` line.
#![cfg(feature = "record")]

mod common;

use common::{pushdrag, scratch, shipped_sessions};
use pushdrag::app::Action;
use pushdrag::app::workbench::Workbench;
use pushdrag::formats::session::{Outcome, Session, StageOutcome};
use pushdrag::model::{ParamKey, ParamValue};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

fn stdout_of(args: &[&str]) -> String {
    String::from_utf8(common::pushdrag_stdout(args)).expect("UTF-8")
}

fn path_text(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

#[test]
fn every_shipped_session_plans_the_same_from_its_recording() {
    let folder = scratch("reopen-shipped");
    let sessions = shipped_sessions();
    assert!(sessions.len() >= 9, "the shipped sessions are there");
    for session in sessions {
        let name = session.file_name().expect("a name").to_string_lossy();
        let rrd = folder.join(format!("{name}.rrd"));
        stdout_of(&["record", path_text(&session), "-o", path_text(&rrd)]);
        for extra in [&[][..], &["--set", "t_h=6"][..]] {
            let mut from_session = vec!["plan", path_text(&session), "--json"];
            from_session.extend_from_slice(extra);
            let mut from_recording = vec!["plan", path_text(&rrd), "--json"];
            from_recording.extend_from_slice(extra);
            let expected = stdout_of(&from_session);
            assert!(expected.contains("\"session\""), "{expected}");
            assert_eq!(
                stdout_of(&from_recording),
                expected,
                "{name} {extra:?}: the recording plans as its session"
            );
        }
        // Planning does not write: no labels folder appears.
        assert!(!folder.join(format!("{name}.session")).exists());
    }
}

#[test]
fn a_cut_or_foreign_recording_is_one_error_line() {
    let folder = scratch("reopen-bad");
    let session = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/fig8a-drag");
    let rrd = folder.join("whole.rrd");
    stdout_of(&["record", path_text(&session), "-o", path_text(&rrd)]);
    let bytes = std::fs::read(&rrd).expect("written");
    let cut = folder.join("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("written");
    // An occupancy file's recording has no session to reopen.
    let foreign = folder.join("occupancy.rrd");
    stdout_of(&[
        "record",
        "--occupancy",
        &common::asset("fig8a-drag.json"),
        "-o",
        path_text(&foreign),
    ]);
    let empty = folder.join("empty.rrd");
    std::fs::write(&empty, b"").expect("written");
    for (path, says) in [
        (&cut, "but"),
        (&foreign, "no pushdrag/source"),
        (&empty, "not a Rerun recording"),
    ] {
        let output = pushdrag(&["plan", path_text(path), "--json"]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.starts_with(&format!("error: {}: ", path.display())) && stderr.contains(says),
            "{stderr}"
        );
    }
}

fn workbench() -> Workbench {
    let feed: pushdrag::app::workbench::Feed = Arc::new(|_: &[rerun::log::LogMsg]| {});
    Workbench::new(feed)
}

fn loaded(workbench: &mut Workbench) {
    assert!(workbench.wait_for_load(Duration::from_secs(120)), "loads");
    let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
    assert!(errors.is_empty(), "{errors:?}");
}

/// Per target: its id, the three strategies and the 36 counts.
fn decisions(workbench: &Workbench) -> Vec<(String, [String; 3], Vec<u32>)> {
    let view = workbench.view.as_ref().expect("a view");
    view.analysis
        .targets
        .iter()
        .map(|(id, planned)| {
            let plan = &planned.plan;
            (
                id.clone(),
                [
                    plan.horizontal.strategy.as_str().to_owned(),
                    plan.vertical.strategy.as_str().to_owned(),
                    plan.drag.strategy.as_str().to_owned(),
                ],
                planned.counts.counts.iter().flatten().copied().collect(),
            )
        })
        .collect()
}

fn copy_session(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("folder");
    for file in std::fs::read_dir(from).expect("a session") {
        let file = file.expect("an entry").path();
        let target = to.join(file.file_name().expect("a name"));
        if file.is_dir() {
            copy_session(&file, &target);
        } else {
            std::fs::copy(&file, target).expect("copied");
        }
    }
}

/// A bug report of a robot's bag session with a tuned threshold, reopened without a window:
/// the same session, frame and decisions, the tuned value current and the saved one beside
/// it; a label typed there is kept in `NAME.session/` and is back on the next opening.
#[test]
fn the_app_reopens_a_bug_report_to_retune_and_label() {
    let folder = scratch("reopen-app");
    let session = folder.join("robot-fig4a-single-push");
    copy_session(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/robot-fig4a-single-push"),
        &session,
    );
    let mut first = workbench();
    first.reports_folder = folder.join("reports");
    first.open_path(&session);
    loaded(&mut first);
    first.apply(Action::SetFrame(1));
    loaded(&mut first);
    first.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(6)));
    let expected = decisions(&first);
    assert_eq!(expected[0].1[0], "zigzag", "t_h 6 > the five free blocks");
    let report: PathBuf = first.write_report().expect("a report");

    let mut second = workbench();
    second.open_dropped(&report);
    loaded(&mut second);
    let view = second.view.as_ref().expect("a view");
    assert_eq!(view.title, "robot-fig4a-single-push");
    assert_eq!(view.params.t_h, 6, "opened as it was reported");
    assert_eq!(
        view.saved_params.t_h, 4,
        "the session's saved value beside it"
    );
    assert_eq!(decisions(&second), expected);
    // Back to the saved value: the session's own decision.
    second.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(4)));
    assert_eq!(decisions(&second)[0].1[0], "single");

    let labels = report.with_extension("session");
    let typed = Outcome {
        horizontal: StageOutcome::Failure,
        note: "a leaf slipped under the finger".to_owned(),
        ..Outcome::default()
    };
    second.apply(Action::EditOutcome {
        target: "1".to_owned(),
        outcome: typed.clone(),
        typing: false,
    });
    assert!(
        second.wait_for_saves(std::time::Duration::from_secs(60)),
        "saved off the UI thread, in time"
    );
    let kept = Session::load(&labels).expect("the labels folder is a session");
    assert_eq!(kept.outcome("1").note, typed.note);
    assert_eq!(kept.name, "robot-fig4a-single-push");

    let mut third = workbench();
    third.open_dropped(&report);
    loaded(&mut third);
    let view = third.view.as_ref().expect("a view");
    let session = view.session.as_ref().expect("a session");
    assert_eq!(session.outcome("1").horizontal, StageOutcome::Failure);
    // The recording plans on the command line as the session at its saved values, and as
    // the session at frame 1 does.
    let planned = stdout_of(&["plan", path_text(&report), "--json", "--set", "t_h=6"]);
    let value: serde_json::Value = serde_json::from_str(&planned).expect("JSON");
    assert_eq!(value["session"], "robot-fig4a-single-push");
    assert_eq!(
        value["targets"][0]["stages"]["horizontal"]["strategy"],
        "zigzag"
    );
}
