//! Helpers shared by the integration tests that run the real binary.
#![allow(dead_code)] // each test file uses its own subset

pub mod bounded;
pub mod counting;
pub mod replay;
pub mod season;
pub mod tiny_bag;
pub mod truth;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the real `pushdrag` binary.
pub fn pushdrag(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pushdrag"))
        .args(args)
        .output()
        .expect("the pushdrag binary runs")
}

/// Runs the real `pushdrag` binary; its stdout, once it succeeded (else its stderr is the
/// failure).
pub fn pushdrag_stdout(args: &[&str]) -> Vec<u8> {
    let output = pushdrag(args);
    assert!(
        output.status.success(),
        "pushdrag {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output.stdout
}

/// The path of an occupancy file of `assets/occupancy`.
pub fn asset(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/occupancy")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

/// A scratch folder for one test's files, removed and made anew.
pub fn scratch(test: &str) -> PathBuf {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).expect("scratch folder");
    folder
}

/// Copies the shipped session `name` (its files) into `folder/name`; the copy's path.
pub fn copy_session(name: &str, folder: &Path) -> PathBuf {
    let from = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sessions")
        .join(name);
    let to = folder.join(name);
    std::fs::create_dir_all(&to).expect("folder");
    for file in std::fs::read_dir(&from).expect("a shipped session") {
        let file = file.expect("an entry").path();
        std::fs::copy(&file, to.join(file.file_name().expect("a name"))).expect("copied");
    }
    to
}

/// The shipped session folders of `sessions/`, sorted.
pub fn shipped_sessions() -> Vec<PathBuf> {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let mut sessions: Vec<PathBuf> = std::fs::read_dir(&folder)
        .expect("sessions/ exists")
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|path| path.join("session.toml").is_file())
        .collect();
    sessions.sort();
    sessions
}

/// Writes a 2-frame image bag session (`synth --scenario fig4a-single-push --image-bag mcap
/// --gripper`) at `session`: the camera's images, and the arm's path on /tf as
/// `gripper_link`, named as the session's `gripper_frame`.
pub fn synth_session_with_arm(session: &Path) {
    let synth = pushdrag(&[
        "synth",
        "--scenario",
        "fig4a-single-push",
        "--image-bag",
        "mcap",
        "--gripper",
        "--frames",
        "2",
        "--out",
        &session.to_string_lossy(),
    ]);
    assert!(
        synth.status.success(),
        "{}",
        String::from_utf8_lossy(&synth.stderr)
    );
}
