//! How robust a decision is, where it is shown: a session's recording's decision documents
//! and the app's panel (no window), each as `plan --robustness` and the library count it.
#![cfg(feature = "record")]

mod common;

use rerun::log::{Chunk, LogMsg};

/// The text of the document at `entity` in an `.rrd` the app wrote.
fn decision_document(rrd: &std::path::Path, entity: &str) -> String {
    let bytes = std::fs::read(rrd).expect("written");
    let component = rerun::TextDocument::descriptor_text().component;
    let mut text = String::new();
    for message in rerun::external::re_log_encoding::DecoderApp::decode_eager(&bytes[..])
        .expect("an rrd stream")
    {
        let LogMsg::ArrowMsg(store_id, arrow_msg) = message.expect("decodes") else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow_msg).expect("a chunk");
        if !store_id.is_recording() || chunk.entity_path().to_string() != entity {
            continue;
        }
        for texts in chunk.iter_component::<rerun::components::Text>(component) {
            for part in texts.iter() {
                text.push_str(part.as_str());
            }
        }
    }
    text
}

/// The panel's check, without a window: worked out in the background as the library does it
/// (200 samples, seed 1, on the kept points), shown only while the target is as it was; a
/// bug report written meanwhile carries it in the target's document.
#[test]
fn the_panels_check_is_the_librarys_and_goes_stale_with_a_change() {
    use pushdrag::app::Action;
    use pushdrag::app::robustness_check::{PANEL_SAMPLES, PANEL_SEED};
    use pushdrag::app::workbench::Workbench;
    use pushdrag::model::{ParamKey, ParamValue};
    use pushdrag::perception::robustness::{ErrorModel, robustness};
    use std::time::{Duration, Instant};

    let feed: pushdrag::app::workbench::Feed = std::sync::Arc::new(|_: &[rerun::log::LogMsg]| {});
    let mut workbench = Workbench::new(feed);
    workbench.reports_folder = common::scratch("robustness-panel");
    workbench
        .open_path(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/fig8a-drag"));
    assert!(workbench.wait_for_load(Duration::from_secs(120)));
    workbench.apply(Action::CheckRobustness);
    assert!(workbench.robustness_running(), "in the background");
    let deadline = Instant::now() + Duration::from_secs(120);
    while workbench.shown_robustness().is_none() {
        assert!(Instant::now() < deadline, "arrives");
        workbench.poll();
        std::thread::sleep(Duration::from_millis(5));
    }
    let shown = workbench.shown_robustness().expect("shown").clone();
    let view = workbench.view.as_ref().expect("a view");
    let (_, planned) = view.target().expect("a target");
    let expected = robustness(
        view.analysis.kept_positions(),
        &planned.roi.target,
        &planned.counts,
        &view.params,
        &ErrorModel::default(),
        PANEL_SAMPLES,
        PANEL_SEED,
    );
    assert_eq!(*shown, expected);
    let report = workbench.write_report().expect("a report");
    let document = decision_document(&report, "/targets/1/decision");
    assert!(
        document.contains("## Robustness\n\nOver 200 samples (seed 1)"),
        "{document}"
    );
    workbench.apply(Action::SetParam(ParamKey::ThresholdH, ParamValue::Count(6)));
    assert!(workbench.shown_robustness().is_none(), "made for t_h 4");
}

/// A session's recording says how robust each decision is, as `plan --robustness` counts it
/// (same samples and seed): each stage's strategies with their shares, the nearest blocks.
#[test]
fn a_sessions_recording_holds_each_decisions_robustness() {
    let session = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/fig8a-drag");
    let rrd = common::scratch("recording-robustness").join("fig8a.rrd");
    let session_text = session.to_string_lossy();
    let rrd_text = rrd.to_string_lossy();
    let output = common::pushdrag(&[
        "record",
        &session_text,
        "--robustness",
        "100",
        "--seed",
        "3",
        "-o",
        &rrd_text,
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let document = decision_document(&rrd, "/targets/1/decision");
    assert!(
        document.contains("## Robustness\n\nOver 100 samples (seed 3)"),
        "{document}"
    );
    let planned = common::pushdrag(&[
        "plan",
        &session_text,
        "--json",
        "--robustness",
        "100",
        "--seed",
        "3",
    ]);
    let value: serde_json::Value = serde_json::from_slice(&planned.stdout).expect("JSON");
    let stages = &value["targets"][0]["robustness"]["stages"];
    for (number, stage) in ["horizontal", "vertical", "drag"].iter().enumerate() {
        let shares: Vec<String> = stages[stage]
            .as_object()
            .expect("shares")
            .iter()
            .filter(|(_, share)| share.as_f64().unwrap_or(0.0) > 0.0)
            .map(|(name, share)| format!("{name} {:.0} %", share.as_f64().unwrap_or(0.0) * 100.0))
            .collect();
        let line = format!("- stage {} {stage}: {}", number + 1, shares.join(", "));
        assert!(document.contains(&line), "{line} in {document}");
    }
    assert!(document.contains("Nearest to flipping"), "{document}");
}
