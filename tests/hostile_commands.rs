//! Careless commands that must not destroy: `label` given another file than a session's, and
//! `synth --out` aimed at a folder it did not write (a labelled session among them).

mod common;

use common::bounded::run_bounded;
use std::path::Path;

fn synth(folder: &Path, extra: &[&str]) -> common::bounded::Bounded {
    let folder_text = folder.to_string_lossy();
    let mut args = vec![
        "synth",
        "--scenario",
        "fig4a-single-push",
        "--out",
        &folder_text,
    ];
    args.extend_from_slice(extra);
    run_bounded(&args, &[])
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|error| panic!("{}: {error}", path.display()))
}

/// Defect: `label DIR/other.toml` read `other.toml` and saved `DIR/session.toml`.
#[test]
fn label_takes_a_session_folder_or_its_session_toml_and_nothing_else() {
    let folder = common::scratch("hostile-label-other").join("s");
    synth(&folder, &[]).assert_success();
    let other = folder.join("other.toml");
    std::fs::copy(folder.join("session.toml"), &other).expect("copy");
    let session_before = read(&folder.join("session.toml"));
    let other_before = read(&other);
    let other_text = other.to_string_lossy();
    let labelled = run_bounded(
        &["label", &other_text, "--target", "1", "--whole", "failure"],
        &[],
    );
    labelled.assert_refused(&["other.toml", "is not a session", "nothing was written"]);
    assert_eq!(read(&folder.join("session.toml")), session_before);
    assert_eq!(read(&other), other_before);
    // The session's own file is still taken, as is its folder.
    let session_file = folder.join("session.toml");
    for path in [session_file.as_path(), folder.as_path()] {
        run_bounded(
            &[
                "label",
                &path.to_string_lossy(),
                "--target",
                "1",
                "--whole",
                "failure",
            ],
            &[],
        )
        .assert_success();
    }
}

/// Defect: `synth --out` over a labelled session replaced `session.toml` (the labels gone)
/// and deleted `bag/`, exit 0.
#[test]
fn synth_refuses_a_labelled_session_and_force_replaces_only_its_own_files() {
    let folder = common::scratch("hostile-synth-labelled").join("s");
    synth(&folder, &["--image-bag", "mcap", "--frames", "1"]).assert_success();
    run_bounded(
        &[
            "label",
            &folder.to_string_lossy(),
            "--target",
            "1",
            "--whole",
            "failure",
            "--note",
            "stem in the way",
        ],
        &[],
    )
    .assert_success();
    std::fs::write(folder.join("bag/operator-notes.txt"), "keep me").expect("write");
    let labelled = read(&folder.join("session.toml"));
    let bag = read(&folder.join("bag/bag_0.mcap"));

    let refused = synth(&folder, &["--image-bag", "mcap", "--frames", "1"]);
    refused.assert_refused(&[
        "session.toml` changed",
        "operator-notes.txt` not written",
        "--force",
    ]);
    assert_eq!(read(&folder.join("session.toml")), labelled, "labels kept");
    assert_eq!(read(&folder.join("bag/bag_0.mcap")), bag, "bag kept");

    // --force replaces synth's own files (the labelled one too) and keeps the rest.
    synth(
        &folder,
        &["--image-bag", "sqlite3", "--frames", "1", "--force"],
    )
    .assert_success();
    assert_eq!(read(&folder.join("bag/operator-notes.txt")), b"keep me");
    assert!(folder.join("bag/bag_0.db3").is_file());
    assert!(
        !folder.join("bag/bag_0.mcap").exists(),
        "its own old bag file"
    );
    let session = String::from_utf8(read(&folder.join("session.toml"))).expect("text");
    assert!(!session.contains("stem in the way"), "{session}");
}

/// A session someone else wrote (no record of synth's) is refused, even with --force, when
/// synth would replace one of its files; a rerun over synth's own untouched output is fine.
#[test]
fn synth_never_replaces_a_file_it_did_not_write() {
    let folder = common::scratch("hostile-synth-foreign").join("s");
    std::fs::create_dir_all(&folder).expect("folder");
    std::fs::write(folder.join("session.toml"), "name = \"field day\"\n").expect("write");
    for extra in [&[][..], &["--force"][..]] {
        synth(&folder, extra).assert_refused(&["`session.toml`", "not written by"]);
        assert_eq!(
            read(&folder.join("session.toml")),
            b"name = \"field day\"\n"
        );
        assert!(!folder.join("cloud.pcd").exists(), "nothing written");
    }

    let own = common::scratch("hostile-synth-rerun").join("s");
    synth(&own, &[]).assert_success();
    synth(&own, &["--seed", "2"]).assert_success();
    let session = String::from_utf8(read(&own.join("session.toml"))).expect("text");
    assert!(session.contains("seed = \"2\""), "{session}");
}
