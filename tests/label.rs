//! `pushdrag label` through the real binary: one target at a time and from a CSV, many writers
//! at once, writers killed midway, and bad input that leaves the file untouched.

mod common;

use common::{pushdrag, scratch};
use pushdrag::formats::session::{Session, StageOutcome};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

const TARGETS: usize = 24;

/// A session of 24 occupancy-only targets, with comments and keys pushdrag does not know.
fn session_of_24(test: &str) -> PathBuf {
    let folder = scratch(test).join("season");
    std::fs::create_dir_all(&folder).expect("folder");
    let mut text = String::from(
        "# Labelled in the field, 2026-06-03.\nname = \"season\"\ndescription = \"24 picks\"\n\
         operator = \"kept though unknown\" # an unknown key with a comment\n\n[tags]\ncultivar = \"Murano\"\n",
    );
    for id in 1..=TARGETS {
        text.push_str(&format!(
            "\n# pick {id}\n[[targets]]\nid = \"{id}\"\ncenter = [{x}, 0.0, 0.0]\nsize = [0.03, 0.03, 0.04]\n\
             source = \"manual\"\nrow = {id} # unknown, kept\n\n[targets.occupied]\n4 = [\"L_F\"]\n",
            x = id as f64 * 0.1
        ));
    }
    std::fs::write(folder.join("session.toml"), text).expect("written");
    folder
}

fn text_of(folder: &Path) -> String {
    std::fs::read_to_string(folder.join("session.toml")).expect("readable")
}

/// The comments and unknown keys every test expects to survive.
fn assert_kept(text: &str) {
    assert!(
        text.starts_with("# Labelled in the field, 2026-06-03.\n"),
        "{text}"
    );
    assert!(
        text.contains("operator = \"kept though unknown\" # an unknown key with a comment"),
        "{text}"
    );
    for id in 1..=TARGETS {
        assert!(
            text.contains(&format!("# pick {id}\n")),
            "comment of pick {id}"
        );
        assert!(
            text.contains(&format!("row = {id} # unknown, kept")),
            "row of pick {id}"
        );
    }
}

fn run_ok(args: &[&str]) -> String {
    let output = pushdrag(args);
    assert!(
        output.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("UTF-8")
}

#[test]
fn one_target_sets_only_the_fields_given_and_says_what_changed() {
    let folder = session_of_24("label-one");
    let session = folder.to_string_lossy().into_owned();
    let printed = run_ok(&[
        "label",
        &session,
        "--target",
        "3",
        "--horizontal",
        "success",
        "--note",
        "first",
        "--by",
        "ana",
    ]);
    assert!(
        printed.contains("target 3: horizontal \"unknown\" -> \"success\", note \"\" -> \"first\""),
        "{printed}"
    );
    run_ok(&[
        "label",
        &session,
        "--target",
        "3",
        "--whole",
        "failure",
        "--cause-tag",
        "stem",
    ]);
    let loaded = Session::load(&folder).expect("loads");
    let outcome = loaded.outcome("3");
    assert_eq!(
        outcome.horizontal,
        StageOutcome::Success,
        "kept from the first label"
    );
    assert_eq!(outcome.whole, StageOutcome::Failure);
    assert_eq!(
        (outcome.note.as_str(), outcome.cause_tag.as_str()),
        ("first", "stem")
    );
    assert!(
        !outcome.by.is_empty() && outcome.at.ends_with('Z'),
        "{outcome:?}"
    );
    assert_eq!(
        loaded.outcome("4"),
        Default::default(),
        "other targets untouched"
    );
    assert_kept(&text_of(&folder));
}

#[test]
fn twenty_four_writers_at_once_keep_all_twenty_four_labels() {
    let folder = session_of_24("label-concurrent");
    let children: Vec<_> = (1..=TARGETS)
        .map(|id| {
            Command::new(env!("CARGO_BIN_EXE_pushdrag"))
                .args(["label"])
                .arg(&folder)
                .args(["--target", &id.to_string(), "--drag", "failure"])
                .args(["--note", &format!("writer {id}")])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawned")
        })
        .collect();
    for child in children {
        let output = child.wait_with_output().expect("waited");
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let loaded = Session::load(&folder).expect("loads");
    for id in 1..=TARGETS {
        let outcome = loaded.outcome(&id.to_string());
        assert_eq!(outcome.drag, StageOutcome::Failure, "target {id}");
        assert_eq!(outcome.note, format!("writer {id}"), "target {id}");
    }
    assert_kept(&text_of(&folder));
    let leftovers: Vec<_> = std::fs::read_dir(&folder)
        .expect("listed")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_csv_with_quoted_commas_labels_every_row_exactly() {
    let folder = session_of_24("label-csv");
    let mut csv = String::from("note,target,whole,cause_tag,horizontal\n");
    for id in 1..=TARGETS {
        let whole = if id % 3 == 0 { "failure" } else { "success" };
        csv.push_str(&format!(
            "\"leaf, stem and \"\"berry\"\" {id}\",{id},{whole},{},\n",
            if id % 3 == 0 { "leaf-captured" } else { "" }
        ));
    }
    let file = folder.with_file_name("labels.csv");
    std::fs::write(&file, csv).expect("written");
    let printed = run_ok(&[
        "label",
        &folder.to_string_lossy(),
        "--csv",
        &file.to_string_lossy(),
    ]);
    assert!(printed.contains("24 of 24 targets labelled"), "{printed}");
    let loaded = Session::load(&folder).expect("loads");
    for id in 1..=TARGETS {
        let outcome = loaded.outcome(&id.to_string());
        assert_eq!(outcome.note, format!("leaf, stem and \"berry\" {id}"));
        let (whole, tag) = if id % 3 == 0 {
            (StageOutcome::Failure, "leaf-captured")
        } else {
            (StageOutcome::Success, "")
        };
        assert_eq!(
            (outcome.whole, outcome.cause_tag.as_str()),
            (whole, tag),
            "target {id}"
        );
        assert_eq!(
            outcome.horizontal,
            StageOutcome::Unknown,
            "an empty cell sets nothing"
        );
    }
    assert_kept(&text_of(&folder));
}

/// The temporary files (`.session.toml.PID.N.tmp`) beside a session.
fn temporaries(folder: &Path) -> Vec<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(folder)
        .expect("listed")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                n.to_string_lossy().starts_with(".session.toml.")
                    && n.to_string_lossy().ends_with(".tmp")
            })
        })
        .collect();
    found.sort();
    found
}

/// A `label` writer of target `victim` that is killed: at a random moment, or (`mid_write`)
/// once its temporary file is complete and it waits before the rename (a debug build's
/// test-only pause), which proves the kill lands mid-write.
fn kill_a_writer(folder: &Path, victim: &str, cause: &str, moment: Option<Duration>) {
    let mut writer = Command::new(env!("CARGO_BIN_EXE_pushdrag"));
    writer
        .arg("label")
        .arg(folder)
        .args(["--target", victim, "--cause", cause])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    if moment.is_none() {
        writer.env(
            pushdrag::formats::atomic::PAUSE_BEFORE_RENAME_FOR_TESTS,
            "20000",
        );
    }
    let before = text_of(folder);
    let mut child = writer.spawn().expect("spawned");
    match moment {
        Some(moment) => std::thread::sleep(moment),
        None => {
            let started = std::time::Instant::now();
            while temporaries(folder).is_empty() {
                assert!(
                    started.elapsed() < Duration::from_secs(20),
                    "the writer never wrote its temporary file"
                );
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }
    child.kill().expect("SIGKILL sent");
    child.wait().expect("reaped");
    if moment.is_none() {
        assert!(
            !temporaries(folder).is_empty(),
            "killed between the temporary file and the rename"
        );
        assert_eq!(text_of(folder), before, "the file is as it was");
    }
}

#[test]
fn writers_killed_at_random_moments_never_break_the_file_or_lose_a_saved_label() {
    let folder = session_of_24("label-killed");
    let mut saved: Vec<(String, String)> = Vec::new();
    // A fixed pseudo-random sequence of moments (xorshift), so a failure can be replayed.
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    for round in 0..15 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let id = (round % TARGETS + 1).to_string();
        let note = format!("saved in round {round}");
        run_ok(&[
            "label",
            &folder.to_string_lossy(),
            "--target",
            &id,
            "--note",
            &note,
        ]);
        saved.push((id, note));
        // The killed writers' temporary files are gone with the next save; none is read.
        assert_eq!(temporaries(&folder), Vec::<PathBuf>::new(), "round {round}");
        let victim = ((round + 7) % TARGETS + 1).to_string();
        let cause = format!("killed in round {round}");
        kill_a_writer(
            &folder,
            &victim,
            &cause,
            Some(Duration::from_micros(state % 6_000)),
        );
        kill_a_writer(&folder, &victim, &format!("{cause}, mid-write"), None);
        let loaded = Session::load(&folder)
            .unwrap_or_else(|e| panic!("round {round}: the file no longer parses: {e}"));
        for (id, note) in &saved {
            assert_eq!(&loaded.outcome(id).note, note, "round {round}, target {id}");
        }
        assert_kept(&text_of(&folder));
    }
}

#[test]
fn bad_input_is_one_error_line_and_leaves_the_file_untouched() {
    let folder = session_of_24("label-bad");
    let session = folder.to_string_lossy().into_owned();
    let before = text_of(&folder);
    let csv = |name: &str, text: &str| -> String {
        let path = folder.with_file_name(name);
        std::fs::write(&path, text).expect("written");
        path.to_string_lossy().into_owned()
    };
    let no_target = csv("no-target.csv", "note,whole\nx,success\n");
    let too_many = csv(
        "too-many.csv",
        "target,whole\n1,success\n2,failure,surplus\n",
    );
    let unknown_in_csv = csv("unknown.csv", "target,whole\n1,success\n99,failure\n");
    let bad_value = csv("bad-value.csv", "target,drag\n1,maybe\n");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["label", &session, "--target", "99", "--whole", "success"],
            "no target `99`",
        ),
        (
            vec!["label", &session, "--target", "1", "--whole", "maybe"],
            "maybe",
        ),
        (
            vec!["label", &session, "--csv", &no_target],
            "no `target` column",
        ),
        (
            vec!["label", &session, "--csv", &too_many],
            "row 3: 3 cells, but the header has 2",
        ),
        (
            vec!["label", &session, "--csv", &unknown_in_csv],
            "row 3, column target: no target `99`",
        ),
        (
            vec!["label", &session, "--csv", &bad_value],
            "row 2, column drag",
        ),
    ];
    for (args, expected) in cases {
        let output = pushdrag(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.starts_with("error: "), "{stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert_eq!(text_of(&folder), before, "{args:?} changed the file");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let file = folder.join("session.toml");
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).expect("chmod");
        let output = pushdrag(&["label", &session, "--target", "1", "--whole", "success"]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.starts_with("error: ") && stderr.contains("read-only"),
            "{stderr}"
        );
        assert_eq!(text_of(&folder), before);
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o644)).expect("chmod");
    }
}
