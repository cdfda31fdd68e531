//! Loading, checking, editing and saving sessions.

use super::*;
use crate::formats::atomic::write_atomically_with;
use crate::test_scratch::Scratch;

const SESSION: &str = r#"# A hand-written session.
name = "demo"
description = "two berries"
owner = "kept though unknown"   # an unknown key with a comment

[tags]
cultivar = "Murano"
setting = "separation"

[cloud]
path = "cloud.pcd"

[params]
t_h = 5
a_h = 0.025

[[targets]]
id = "1"
center = [0.0, 0.0, 0.0]
size = [0.03, 0.03, 0.04]
source = "manual"

[[targets]]
id = "2"
center = [0.1, 0.0, 0.0]
size = [0.03, 0.03, 0.04]

[targets.outcome]
horizontal = "success" # labelled by hand
whole = "failure"
"#;

fn folder(name: &str) -> Scratch {
    let folder = Scratch::new(&format!("session-{name}"));
    std::fs::write(folder.join("cloud.pcd"), b"placeholder").expect("cloud");
    folder
}

#[test]
fn parameters_and_filter_are_saved_and_read_back() {
    let folder = folder("params");
    std::fs::write(
        folder.join(SESSION_FILE),
        SESSION.replace("t_h = 5", "t_h = 5 # tuned in the field"),
    )
    .expect("write");
    let mut session = Session::load(&folder).expect("loads");
    let mut params = session.params.clone();
    params.t_h = 6;
    params.a_h = Params::default().a_h;
    params.n_vp = 7;
    session.set_params(&params).expect("valid");
    let mut filter = HsiFilter::default();
    filter.rules[0].intensity = Some([0.5, 1.0]);
    session.set_hsi_filter(&filter).expect("writes");
    session.save().expect("saves");
    let text = std::fs::read_to_string(folder.join(SESSION_FILE)).expect("read");
    assert!(text.contains("t_h = 6 # tuned in the field"), "{text}");
    assert!(
        !text.contains("a_h"),
        "a key back at its default goes: {text}"
    );
    let reloaded = Session::load(&folder).expect("reloads");
    assert_eq!(reloaded.params, params);
    assert_eq!(reloaded.hsi_filter, filter);
    assert_eq!(reloaded.targets[1].outcome, session.targets[1].outcome);
    params.t_h = 9;
    assert!(session.set_params(&params).is_err(), "t_h 9 is refused");
}

#[test]
fn loads_checks_and_round_trips_with_comments() {
    let folder = folder("round-trip");
    std::fs::write(folder.join(SESSION_FILE), SESSION).expect("write");
    let mut session = Session::load(&folder).expect("loads");
    assert_eq!(session.name, "demo");
    assert_eq!((session.params.t_h, session.params.a_h), (5, 0.025));
    assert_eq!(session.targets.len(), 2);
    assert_eq!(
        session.tags[0],
        ("cultivar".to_owned(), "Murano".to_owned())
    );
    let outcome = session.targets[1].outcome.clone().expect("an outcome");
    assert_eq!(
        (outcome.horizontal, outcome.whole),
        (StageOutcome::Success, StageOutcome::Failure)
    );
    assert_eq!(
        session.to_toml_string(),
        SESSION,
        "untouched, it saves byte for byte"
    );
    let edited = Outcome {
        horizontal: StageOutcome::Failure,
        drag: StageOutcome::Success,
        cause: "stem between fingers".to_owned(),
        cause_tag: "stem".to_owned(),
        ..outcome
    };
    session.set_outcome("2", &edited).expect("sets");
    session.save().expect("saves");
    let text = std::fs::read_to_string(folder.join(SESSION_FILE)).expect("read");
    assert!(text.contains("owner = \"kept though unknown\"   # an unknown key with a comment"));
    assert!(text.contains("# A hand-written session."));
    assert!(
        text.contains("horizontal = \"failure\" # labelled by hand"),
        "{text}"
    );
    let again = Session::load(&folder).expect("reloads");
    assert_eq!(again.targets[1].outcome.as_ref(), Some(&edited));
}

#[test]
fn a_failed_save_leaves_the_old_file() {
    let folder = folder("failed-save");
    let file = folder.join(SESSION_FILE);
    std::fs::write(&file, SESSION).expect("write");
    let result = write_atomically_with(&file, b"new content", |handle, bytes| {
        use std::io::Write;
        handle.write_all(&bytes[..3])?;
        Err(std::io::Error::other("disk full"))
    });
    assert!(result.expect_err("fails").to_string().contains("disk full"));
    assert_eq!(std::fs::read_to_string(&file).expect("read"), SESSION);
    let leftovers = std::fs::read_dir(&folder).expect("list").count();
    assert_eq!(leftovers, 2, "no temporary file left behind");
}

#[test]
fn bad_sessions_name_the_file_and_the_key() {
    let folder = folder("bad");
    let file = folder.join(SESSION_FILE);
    for (text, expected) in [
        ("name = \"x\"\n[cloud\n", "line 2"),
        ("name = \"x\"\n", "[cloud]"),
        (
            "name = \"x\"\n[cloud]\npath = \"gone.pcd\"\n",
            "does not exist",
        ),
        (
            "name = \"x\"\n[cloud]\npath = \"cloud.pcd\"\n[params]\nbogus = 1\n",
            "params: unknown parameter `bogus`",
        ),
        (
            "name = \"x\"\n[cloud]\npath = \"cloud.pcd\"\n[params]\nt_h = 9\n",
            "t_h = 9 is out of range",
        ),
        (
            "name = \"x\"\n[cloud]\npath = \"cloud.pcd\"\n[[targets]]\nid = \"1\"\ncenter = [0, 0]\nsize = [1, 1, 1]\n",
            "`targets[0].center` has 2 numbers",
        ),
        (
            "name = \"x\"\n[cloud]\npath = \"cloud.pcd\"\n[[targets]]\nid = \"1\"\ncenter = [0, 0, 0]\nsize = [1, 1, 1]\n[targets.outcome]\ndrag = \"meh\"\n",
            "outcome.drag must be",
        ),
    ] {
        std::fs::write(&file, text).expect("write");
        let message = Session::load(&folder).expect_err(text).to_string();
        assert!(message.contains("session.toml"), "{message}");
        assert!(message.contains(expected), "{text}: {message}");
        assert!(!message.contains('\n'), "{message}");
    }
}

/// Defect: values were parsed from their source text, so TOML's own spellings failed.
#[test]
fn parameter_values_are_read_as_toml_values_whatever_their_spelling() {
    let folder = folder("spellings");
    std::fs::write(
        folder.join(SESSION_FILE),
        "name = \"x\"\n[cloud]\npath = \"cloud.pcd\"\n[params]\nmin_points = 1_000\nr = 5e-2\n\
         a_h = 0.0_25 # a comment\nspeed = 1\n",
    )
    .expect("write");
    let session = Session::load(&folder).expect("valid TOML values");
    assert_eq!(session.params.min_points, 1000);
    assert_eq!(session.params.r, 0.05);
    assert_eq!(session.params.a_h, 0.025);
    assert_eq!(session.params.speed, 1.0);
    std::fs::write(
        folder.join(SESSION_FILE),
        "name = \"x\"\n[cloud]\npath = \"cloud.pcd\"\n[params]\nt_h = 4.5\n",
    )
    .expect("write");
    let message = Session::load(&folder)
        .expect_err("t_h is a count")
        .to_string();
    assert!(
        message.contains("params: t_h: `4.5` is not a whole number"),
        "{message}"
    );
}

/// Defect: a filter with low above high was saved and the session no longer opened.
#[test]
fn a_filter_range_low_above_high_is_refused_before_saving() {
    let folder = folder("filter-order");
    std::fs::write(folder.join(SESSION_FILE), SESSION).expect("write");
    let mut session = Session::load(&folder).expect("loads");
    let mut filter = HsiFilter::default();
    filter.rules[0].saturation = Some([0.5, 0.2]);
    let message = session
        .set_hsi_filter(&filter)
        .expect_err("refused")
        .to_string();
    assert!(message.contains("low must not exceed high"), "{message}");
    assert_eq!(session.hsi_filter, HsiFilter::default(), "the filter stays");
    let text = std::fs::read_to_string(session.file()).expect("read");
    std::fs::write(
        session.file(),
        format!(
            "{text}\n[[hsi_filter.rule]]\nname = \"x\"\naction = \"drop\"\nintensity = [0.5, 0.2]\n"
        ),
    )
    .expect("write");
    let message = Session::load(&folder).expect_err("refused").to_string();
    assert!(message.contains("low must not exceed high"), "{message}");
}

#[test]
fn attempts_are_read_added_labelled_and_removed_keeping_the_rest_of_the_file() {
    let folder = folder("attempts");
    let text = "# my notes\nname = \"bag\"\n[cloud]\npath = \"cloud.pcd\"\n\n[[targets]]\nid = \"1\"\ncenter = [0.0, 0.0, 0.0]\nsize = [0.03, 0.03, 0.04]\n\n[[attempts]]\nframe = 4\nstamp = 1718000000123456789\ntarget = \"1\" # the first try\n";
    std::fs::write(folder.join(SESSION_FILE), text).expect("written");
    let mut session = Session::load(&folder).expect("loads");
    assert_eq!(
        session.attempts,
        vec![Attempt {
            frame: 4,
            stamp_ns: Some(1_718_000_000_123_456_789),
            target: "1".to_owned(),
            outcome: None,
        }]
    );
    assert!(
        !session.add_attempt(4, None, "1").expect("adds"),
        "already marked"
    );
    assert!(session.add_attempt(9, Some(5), "1").expect("adds"));
    let mut patch = OutcomePatch::default();
    patch.set(OutcomeField::Drag, "failure").expect("valid");
    let changes = session
        .apply_attempt_patch(9, "1", &patch)
        .expect("patched");
    assert_eq!(changes.len(), 1);
    assert!(
        session.apply_attempt_patch(3, "1", &patch).is_err(),
        "no attempt there"
    );
    session.save().expect("saved");
    let saved = std::fs::read_to_string(folder.join(SESSION_FILE)).expect("read");
    assert!(
        saved.contains("# my notes") && saved.contains("# the first try"),
        "{saved}"
    );
    let mut reread = Session::load(&folder).expect("loads");
    assert_eq!(reread.attempts.len(), 2);
    assert_eq!(
        reread
            .pick_outcome(&Pick::Attempt {
                frame: 9,
                target: "1".to_owned()
            })
            .drag,
        StageOutcome::Failure
    );
    assert_eq!(
        reread.outcome("1").drag,
        StageOutcome::Unknown,
        "the target's own label"
    );
    assert!(reread.remove_attempt(4, "1").expect("removed"));
    reread.save().expect("saved");
    assert_eq!(Session::load(&folder).expect("loads").attempts.len(), 1);
}

#[test]
fn a_malformed_attempt_names_its_key() {
    let folder = folder("bad-attempt");
    for (attempt, expected) in [
        (
            "frame = -1\ntarget = \"1\"",
            "attempts[0].frame` must be a whole number",
        ),
        ("target = \"1\"", "attempts[0].frame is missing"),
        ("frame = 2", "attempts[0].target is missing"),
        (
            "frame = 2\ntarget = \"1\"\n[[attempts]]\nframe = 2\ntarget = \"1\"",
            "listed twice",
        ),
        (
            "frame = 2\ntarget = \"1\"\n[attempts.outcome]\ndrag = \"maybe\"",
            "1 @ frame 2",
        ),
    ] {
        let text =
            format!("name = \"bag\"\n[cloud]\npath = \"cloud.pcd\"\n[[attempts]]\n{attempt}\n");
        std::fs::write(folder.join(SESSION_FILE), text).expect("written");
        let error = Session::load(&folder).expect_err("refused").to_string();
        assert!(error.contains(expected), "{error} (wanted {expected})");
    }
}
