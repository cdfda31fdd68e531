//! Errors matched by their kind and the typed error beneath them, not by their text: what a
//! caller (the recorder stepping over a blind frame, the app telling a busy session from a
//! broken one) needs. The one line the user reads stays `path: message`.

mod common;

use pushdrag::formats::occupancy::{OccupancyError, read_occupancy};
use pushdrag::formats::session::Session;
use pushdrag::formats::{FileError, FileErrorKind, read_bytes, read_text, refuse_special_file};
use pushdrag::model::Cloud;
use pushdrag::perception::hsi::HsiError;
use pushdrag::store::SessionLock;
use std::error::Error;
use std::sync::atomic::AtomicBool;

/// The typed error beneath `error`, when it is a `T`.
fn source_of<T: Error + 'static>(error: &FileError) -> Option<&T> {
    error.source()?.downcast_ref::<T>()
}

#[test]
fn a_missing_file_is_an_io_error_with_the_io_error_beneath() {
    let folder = common::scratch("error_kinds_missing");
    let path = folder.join("absent.json");
    let error = read_text(&path, 1024).expect_err("no such file");
    assert_eq!(error.kind, FileErrorKind::Io);
    let io = source_of::<std::io::Error>(&error).expect("the io error is the source");
    assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    assert!(
        error
            .to_string()
            .starts_with(&format!("{}: cannot open: ", path.display())),
        "{error}"
    );
}

#[test]
fn a_file_past_its_limit_is_over_budget() {
    let folder = common::scratch("error_kinds_limit");
    let path = folder.join("big.pcd");
    std::fs::write(&path, vec![b'#'; 4096]).expect("written");
    let error = read_bytes(&path, 1000).expect_err("past the limit");
    assert_eq!(error.kind, FileErrorKind::OverBudget);
    let error = read_text(&path, 1000).expect_err("past the limit");
    assert_eq!(error.kind, FileErrorKind::OverBudget);
}

#[test]
fn a_fifo_is_unsupported() {
    let folder = common::scratch("error_kinds_fifo");
    let fifo = folder.join("cloud.pcd");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let error = refuse_special_file(&fifo).expect_err("a FIFO");
    assert_eq!(error.kind, FileErrorKind::Unsupported);
}

#[test]
fn a_bad_occupancy_file_is_malformed_with_the_parser_error_beneath() {
    let folder = common::scratch("error_kinds_occupancy");
    let path = folder.join("occupancy.json");
    std::fs::write(
        &path,
        r#"{ "target": { "center": [0, 0, 0], "size": [0.03, 0.03, 0.04] },
             "occupied": { "7": [] } }"#,
    )
    .expect("written");
    let error = read_occupancy(&path).expect_err("layer 7");
    assert_eq!(error.kind, FileErrorKind::Malformed);
    assert!(matches!(
        source_of::<OccupancyError>(&error),
        Some(OccupancyError::UnknownLayer(layer)) if layer == "7"
    ));
    assert_eq!(
        error.to_string(),
        format!(
            "{}: occupied: layer \"7\" is not one of 1, 2, 3, 4",
            path.display()
        )
    );
    std::fs::write(&path, "{ not json").expect("written");
    let error = read_occupancy(&path).expect_err("not JSON");
    assert!(matches!(
        source_of::<OccupancyError>(&error),
        Some(OccupancyError::Json(_))
    ));
}

#[test]
fn a_bad_hsi_filter_names_its_rule_beneath_the_session_error() {
    let folder = common::scratch("error_kinds_hsi");
    std::fs::write(
        folder.join("session.toml"),
        "name = \"hsi\"\n\n[[hsi_filter.rule]]\nname = \"glare\"\naction = \"drop\"\n\
         intensity = [0.9, 1.5]\n",
    )
    .expect("written");
    let error = Session::load(&folder).expect_err("intensity past 1");
    assert_eq!(error.kind, FileErrorKind::Malformed);
    let Some(HsiError::OutOfRange { rule, what, .. }) = source_of::<HsiError>(&error) else {
        panic!("the HSI error is the source: {error:?}");
    };
    assert_eq!((rule.as_str(), *what), ("glare", "intensity"));
    assert!(
        error
            .message
            .starts_with("hsi_filter: rule `glare`: intensity [0.9, 1.5] is not within 0..1"),
        "{error}"
    );
}

#[test]
fn a_session_someone_else_holds_is_a_conflict() {
    let folder = common::scratch("error_kinds_lock");
    let session_file = folder.join("session.toml");
    std::fs::write(&session_file, "name = \"held\"\n").expect("written");
    let _held = SessionLock::acquire(&session_file).expect("the first writer");
    let closing = AtomicBool::new(true);
    let error = SessionLock::acquire_unless(&closing, &session_file)
        .err()
        .expect("the second writer gives up");
    assert_eq!(error.kind, FileErrorKind::Conflict);
}

#[test]
fn a_frame_with_no_finite_point_is_nothing_to_plan_on() {
    let blind = Cloud {
        positions: vec![[f32::NAN; 3]; 4],
        ..Cloud::default()
    };
    let error = pushdrag::input::check_finite_points(
        std::path::Path::new("blind.pcd"),
        "frame 3: ",
        &blind,
    )
    .expect_err("all NaN");
    assert_eq!(error.kind, FileErrorKind::NothingToPlanOn);
}
