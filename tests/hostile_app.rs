//! The app's labels when saving goes wrong, driven through its state (no window): a save that
//! fails keeps every target's draft, says so once and retries; a save answered after a newer
//! edit keeps the newer one; closing with unsaved labels keeps them in a recovery file that
//! the next run offers; and no save, reload or bug report waits on the disk on the UI thread
//! (another writer holding the session's lock, a session file that never answers).
#![cfg(all(feature = "record", unix))]

mod common;

use pushdrag::app::Action;
use pushdrag::app::workbench::Workbench;
use pushdrag::formats::session::{Outcome, Session, StageOutcome};
use pushdrag::store::SessionLock;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A copy of the shipped two-target session, opened in a fresh workbench.
fn opened(test: &str) -> (Workbench, PathBuf) {
    let folder = common::scratch(test).join("two-targets");
    std::fs::create_dir_all(&folder).expect("folder");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/two-targets");
    for file in std::fs::read_dir(&shipped).expect("shipped") {
        let file = file.expect("an entry").path();
        std::fs::copy(&file, folder.join(file.file_name().expect("a name"))).expect("copied");
    }
    (open(&folder), folder)
}

fn open(folder: &Path) -> Workbench {
    let mut workbench = Workbench::new(Arc::new(|_: &[rerun::log::LogMsg]| {}));
    workbench.apply(Action::OpenPath(folder.to_path_buf()));
    assert!(workbench.wait_for_load(Duration::from_secs(120)), "loads");
    let errors: Vec<_> = workbench.messages.iter().filter(|m| m.is_error).collect();
    assert!(errors.is_empty(), "{errors:?}");
    workbench
}

fn errors(workbench: &Workbench) -> Vec<String> {
    workbench
        .messages
        .iter()
        .filter(|m| m.is_error)
        .map(|m| m.text.clone())
        .collect()
}

fn note(text: &str) -> Outcome {
    Outcome {
        note: text.to_owned(),
        ..Outcome::default()
    }
}

fn whole(outcome: StageOutcome) -> Outcome {
    Outcome {
        whole: outcome,
        ..Outcome::default()
    }
}

/// Polls as a window repainting would, until `done` or `within` has passed.
fn poll_until(workbench: &mut Workbench, within: Duration, done: impl Fn(&Workbench) -> bool) {
    let deadline = Instant::now() + within;
    while !done(workbench) {
        assert!(Instant::now() < deadline, "not done within {within:?}");
        workbench.poll();
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Defect: while saving failed, clicking an outcome on target 2 dropped the note typed on
/// target 1 (one draft for the whole app). Here every draft stays until saved, the failure is
/// said once however often it is retried, and both labels land once the file is back.
#[test]
fn a_failing_save_keeps_every_targets_draft_says_so_once_and_saves_them_later() {
    let (mut workbench, folder) = opened("hostile-app-two-drafts");
    let file = folder.join("session.toml");
    let aside = folder.join("session.toml.aside");
    // The session file replaced by a folder: every save fails (as root, chmod would not).
    std::fs::rename(&file, &aside).expect("moved aside");
    std::fs::create_dir(&file).expect("a folder in its place");

    workbench.apply(Action::EditOutcome {
        target: "1".to_owned(),
        outcome: note("typed on 1 while saving fails"),
        typing: true,
    });
    workbench.apply(Action::FlushOutcome);
    assert!(workbench.wait_for_saves(Duration::from_secs(30)));
    workbench.apply(Action::EditOutcome {
        target: "2".to_owned(),
        outcome: whole(StageOutcome::Failure),
        typing: false,
    });
    assert!(workbench.wait_for_saves(Duration::from_secs(30)));
    assert_eq!(
        workbench.shown_outcome("1").note,
        "typed on 1 while saving fails"
    );
    assert_eq!(workbench.shown_outcome("2").whole, StageOutcome::Failure);
    assert_eq!(workbench.unsaved_outcomes(), 2, "both drafts kept");
    // Retried (backing off) while it keeps failing: still said once.
    let retrying = Instant::now();
    while retrying.elapsed() < Duration::from_millis(2_500) {
        workbench.poll();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(workbench.wait_for_saves(Duration::from_secs(30)));
    let said = errors(&workbench);
    assert_eq!(said.len(), 1, "said once: {said:?}");
    assert!(said[0].contains("not saved"), "{}", said[0]);
    assert_eq!(workbench.unsaved_outcomes(), 2);

    std::fs::remove_dir(&file).expect("the folder removed");
    std::fs::rename(&aside, &file).expect("the file back");
    poll_until(&mut workbench, Duration::from_secs(60), |w| {
        !w.has_unsaved_outcome()
    });
    let on_disk = Session::load(&folder).expect("loads");
    assert_eq!(on_disk.outcome("1").note, "typed on 1 while saving fails");
    assert_eq!(on_disk.outcome("2").whole, StageOutcome::Failure);
    assert!(
        workbench
            .messages
            .iter()
            .any(|m| !m.is_error && m.text.contains("saved now")),
        "the recovery is said"
    );
}

/// A save answered after the draft was edited again saved the older text: the newer one
/// stays a draft (shown, saved once typing pauses), not cleared by the older save's answer.
#[test]
fn a_save_answered_after_a_newer_edit_keeps_the_newer_draft() {
    let (mut workbench, folder) = opened("hostile-app-newer-edit");
    let lock = SessionLock::acquire(&folder.join("session.toml")).expect("locked");
    workbench.apply(Action::EditOutcome {
        target: "1".to_owned(),
        outcome: note("first"),
        typing: true,
    });
    workbench.apply(Action::FlushOutcome);
    assert!(
        workbench.disk_busy(),
        "the save waits for the lock off the UI thread"
    );
    // Typed again while that save waits (still typing: due long after the save's answer).
    workbench.edit_outcome_at(
        "1",
        note("first, then more"),
        true,
        Instant::now() + Duration::from_secs(30),
    );
    drop(lock);
    poll_until(&mut workbench, Duration::from_secs(30), |w| !w.disk_busy());
    assert_eq!(
        Session::load(&folder).expect("loads").outcome("1").note,
        "first"
    );
    assert!(workbench.has_unsaved_outcome(), "the newer edit is kept");
    assert_eq!(workbench.shown_outcome("1").note, "first, then more");
    workbench.apply(Action::FlushOutcome);
    poll_until(&mut workbench, Duration::from_secs(30), |w| {
        !w.has_unsaved_outcome() && !w.disk_busy()
    });
    assert_eq!(
        Session::load(&folder).expect("loads").outcome("1").note,
        "first, then more"
    );
    assert!(errors(&workbench).is_empty(), "{:?}", errors(&workbench));
}

/// Defect: closing the app with labels it could not save said nothing and kept nothing.
/// They go to a recovery file beside the session (never over a file pushdrag did not write),
/// and the next run offers them: applied, they are saved and the file goes; discarded, the
/// file goes and the session is untouched.
#[test]
fn closing_with_unsaved_labels_keeps_them_for_the_next_run_to_offer() {
    let (mut workbench, folder) = opened("hostile-app-recovery");
    let file = folder.join("session.toml");
    let before = std::fs::read_to_string(&file).expect("read");
    // Someone's own file under the first recovery name: kept as it is.
    let theirs = pushdrag::app::recovery_path(&file, 1);
    std::fs::write(&theirs, "my own notes\n").expect("written");
    let lock = SessionLock::acquire(&file).expect("locked");
    workbench.apply(Action::EditOutcome {
        target: "1".to_owned(),
        outcome: note("typed, never saved"),
        typing: true,
    });
    workbench.apply(Action::EditOutcome {
        target: "2".to_owned(),
        outcome: whole(StageOutcome::Success),
        typing: false,
    });
    let exit = workbench.exit(Duration::from_millis(300));
    drop(lock);
    let kept = pushdrag::app::recovery_path(&file, 2);
    assert_eq!(exit.kept_in, vec![(kept.clone(), 2)], "{exit:?}");
    assert!(exit.errors.is_empty(), "{exit:?}");
    assert!(
        errors(&workbench)
            .iter()
            .any(|e| e.contains(&kept.display().to_string())),
        "said: {:?}",
        errors(&workbench)
    );
    assert_eq!(
        std::fs::read_to_string(&theirs).expect("read"),
        "my own notes\n"
    );
    let text = std::fs::read_to_string(&kept).expect("written");
    assert!(text.starts_with(pushdrag::app::RECOVERY_MARKER), "{text}");
    // The closed app's worker starts nothing more: the session stays as it was.
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(std::fs::read_to_string(&file).expect("read"), before);
    drop(workbench);

    // The next run offers them; discarded, the file goes and nothing is saved.
    let mut next = open(&folder);
    let offer = next.recovery_offer().expect("offered").clone();
    assert_eq!(offer.file, kept);
    assert_eq!(offer.labels.len(), 2, "{offer:?}");
    next.apply(Action::DiscardRecovery);
    assert!(next.wait_for_saves(Duration::from_secs(30)));
    assert!(!kept.exists(), "discarded");
    assert_eq!(std::fs::read_to_string(&file).expect("read"), before);
    // Kept again (a second close that could not save), applied on the next open.
    let lock = SessionLock::acquire(&file).expect("locked");
    next.apply(Action::EditOutcome {
        target: "1".to_owned(),
        outcome: note("typed, never saved"),
        typing: true,
    });
    next.apply(Action::EditOutcome {
        target: "2".to_owned(),
        outcome: whole(StageOutcome::Success),
        typing: false,
    });
    assert_eq!(next.exit(Duration::from_millis(300)).kept_in.len(), 1);
    drop(lock);
    drop(next);
    let mut last = open(&folder);
    assert!(last.recovery_offer().is_some(), "offered again");
    last.apply(Action::ApplyRecovery);
    assert!(last.wait_for_saves(Duration::from_secs(30)));
    let on_disk = Session::load(&folder).expect("loads");
    assert_eq!(on_disk.outcome("1").note, "typed, never saved");
    assert_eq!(on_disk.outcome("2").whole, StageOutcome::Success);
    assert!(!kept.exists(), "applied: the recovery file goes");
    assert_eq!(
        std::fs::read_to_string(&theirs).expect("read"),
        "my own notes\n"
    );
    assert!(errors(&last).is_empty(), "{:?}", errors(&last));
}

/// Defect: the UI thread read the labels again, and saved them, itself: another writer holding
/// the lock froze the window for up to 20 s, and a session file that does not answer (a FIFO
/// nobody writes) froze it for good. Now every action returns at once; the answers come in
/// through `poll`, and a FIFO is refused without being opened.
#[test]
fn reloads_saves_and_reports_never_wait_on_the_disk_on_the_ui_thread() {
    let (mut workbench, folder) = opened("hostile-app-off-thread");
    let file = folder.join("session.toml");
    let text = std::fs::read_to_string(&file).expect("read");

    // Another writer holds the lock: a choice is saved once it lets go, not before.
    let lock = SessionLock::acquire(&file).expect("locked");
    workbench.apply(Action::EditOutcome {
        target: "2".to_owned(),
        outcome: whole(StageOutcome::Success),
        typing: false,
    });
    workbench.poll();
    assert_eq!(
        std::fs::read_to_string(&file).expect("read"),
        text,
        "returned while the lock is held"
    );
    assert_eq!(workbench.shown_outcome("2").whole, StageOutcome::Success);
    drop(lock);
    assert!(workbench.wait_for_saves(Duration::from_secs(30)));
    assert_eq!(
        Session::load(&folder).expect("loads").outcome("2").whole,
        StageOutcome::Success
    );

    // A reload queued behind a save that waits for another writer's lock: both wait on the
    // worker, none on the UI thread.
    let lock = SessionLock::acquire(&file).expect("locked");
    let answered = Arc::new(AtomicBool::new(false));
    let releaser = {
        let answered = answered.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs(3));
            answered.store(true, Ordering::SeqCst);
            drop(lock);
        })
    };
    workbench.apply(Action::EditOutcome {
        target: "1".to_owned(),
        outcome: whole(StageOutcome::Failure),
        typing: false,
    });
    workbench.apply(Action::ReloadLabels);
    workbench.poll();
    assert!(
        !answered.load(Ordering::SeqCst),
        "the reload returned before the lock was let go"
    );
    assert!(workbench.disk_busy());
    poll_until(&mut workbench, Duration::from_secs(30), |w| !w.disk_busy());
    releaser.join().expect("the lock was let go");
    assert!(errors(&workbench).is_empty(), "{:?}", errors(&workbench));
    assert_eq!(
        Session::load(&folder).expect("loads").outcome("1").whole,
        StageOutcome::Failure
    );
    let text = std::fs::read_to_string(&file).expect("read");

    // A session file that would never answer a read (a FIFO nobody writes, as a stalled
    // share would be) is refused without being opened: said once, the view kept.
    std::fs::remove_file(&file).expect("removed");
    let made = std::process::Command::new("mkfifo")
        .arg(&file)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    workbench.apply(Action::ReloadLabels);
    poll_until(&mut workbench, Duration::from_secs(30), |w| !w.disk_busy());
    assert!(
        errors(&workbench)
            .iter()
            .any(|e| e.contains("not a regular file")),
        "{:?}",
        errors(&workbench)
    );
    assert_eq!(workbench.shown_outcome("1").whole, StageOutcome::Failure);
    std::fs::remove_file(&file).expect("the FIFO removed");
    std::fs::write(&file, &text).expect("a file again");

    // A bug report is written on its own thread; the panel hears when it is done.
    workbench.reports_folder = folder.join("reports");
    workbench.apply(Action::WriteReport);
    assert!(
        workbench.last_report.is_none(),
        "not written on the UI thread"
    );
    assert!(workbench.disk_busy());
    assert!(workbench.wait_for_saves(Duration::from_secs(120)));
    let report = workbench.last_report.clone().expect("written");
    assert!(
        report.starts_with(folder.join("reports")),
        "{}",
        report.display()
    );
    assert!(std::fs::metadata(&report).expect("there").len() > 0);
}
