//! Labels that could not be saved when the app closed: written to a recovery file beside the
//! session (`session.toml.recovery`, or `session.toml.recovery-2`... when that name holds a
//! file pushdrag did not write), offered when the session is opened again (apply or discard),
//! and removed once its labels are in the session file. A recovery file is pushdrag's when it
//! opens with [`MARKER`]; no other file is ever replaced or removed.

use crate::formats::FileError;
use crate::formats::session::{OutcomeField, OutcomePatch, Pick, Session};
use std::path::{Path, PathBuf};

/// The first line of every recovery file pushdrag writes.
pub const MARKER: &str =
    "# pushdrag recovery: labels typed in the app and not saved when it closed";

/// How many recovery names beside one session are tried.
const RECOVERY_NAMES: usize = 20;

/// A label kept in a recovery file: the pick and the fields typed.
#[derive(Clone, Debug, PartialEq)]
pub struct RecoveredLabel {
    pub pick: Pick,
    pub patch: OutcomePatch,
}

/// A recovery file found beside the session opened, for the panel to offer.
#[derive(Clone, Debug, PartialEq)]
pub struct RecoveryOffer {
    pub session_file: PathBuf,
    pub file: PathBuf,
    /// The labels the session file does not hold yet.
    pub labels: Vec<RecoveredLabel>,
    /// The file's text as read: it is removed only while it still holds that.
    pub(super) text: String,
}

/// What closing the app did with the labels not saved yet.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Exit {
    /// Each recovery file written, with how many labels it keeps.
    pub kept_in: Vec<(PathBuf, usize)>,
    /// Labels that could be neither saved nor kept (each with why).
    pub errors: Vec<String>,
}

/// The `number`th recovery name beside a session file.
pub fn recovery_path(session_file: &Path, number: usize) -> PathBuf {
    let name = session_file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| crate::formats::session::SESSION_FILE.to_owned());
    let suffix = if number <= 1 {
        String::new()
    } else {
        format!("-{number}")
    };
    session_file.with_file_name(format!("{name}.recovery{suffix}"))
}

/// The text of a recovery file holding `labels`.
fn to_text(session_file: &Path, labels: &[RecoveredLabel]) -> String {
    let mut document = toml_edit::DocumentMut::new();
    let name = session_file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    document.insert("session", toml_edit::value(name));
    document.insert("written", toml_edit::value(crate::store::now_rfc3339()));
    let mut tables = toml_edit::ArrayOfTables::new();
    for label in labels {
        let mut table = toml_edit::Table::new();
        table.insert("target", toml_edit::value(label.pick.target()));
        if let Pick::Attempt { frame, .. } = &label.pick {
            table.insert(
                "frame",
                toml_edit::value(i64::try_from(*frame).unwrap_or(i64::MAX)),
            );
        }
        for (field, value) in &label.patch.fields {
            table.insert(field.key(), toml_edit::value(value.as_str()));
        }
        tables.push(table);
    }
    document.insert("labels", toml_edit::Item::ArrayOfTables(tables));
    format!("{MARKER}\n# Open the session in pushdrag to apply or discard them.\n{document}")
}

/// The labels of a recovery file pushdrag wrote; `None` for a file that is not pushdrag's.
fn parse(text: &str) -> Option<Result<Vec<RecoveredLabel>, String>> {
    if text.lines().next() != Some(MARKER) {
        return None;
    }
    let table: toml::Table = match toml::from_str(text) {
        Ok(table) => table,
        Err(error) => return Some(Err(format!("not a recovery file: {error}"))),
    };
    let mut labels = Vec::new();
    let rows = table
        .get("labels")
        .and_then(toml::Value::as_array)
        .cloned()
        .unwrap_or_default();
    for (index, row) in rows.iter().enumerate() {
        let bad = |what: &str| Some(Err(format!("label {}: {what}", index + 1)));
        let Some(row) = row.as_table() else {
            return bad("not a table");
        };
        let Some(target) = row.get("target").and_then(toml::Value::as_str) else {
            return bad("no target");
        };
        let pick = match row.get("frame").map(toml::Value::as_integer) {
            None => Pick::Target(target.to_owned()),
            Some(Some(frame)) if frame >= 0 => Pick::Attempt {
                frame: usize::try_from(frame).unwrap_or(usize::MAX),
                target: target.to_owned(),
            },
            Some(_) => return bad("frame is not a frame number"),
        };
        let mut patch = OutcomePatch::default();
        for (key, value) in row
            .iter()
            .filter(|(k, _)| !matches!(k.as_str(), "target" | "frame"))
        {
            let (Some(field), Some(text)) = (OutcomeField::from_key(key), value.as_str()) else {
                return bad(&format!("`{key}` is not an outcome field of text"));
            };
            if let Err(error) = patch.set(field, text) {
                return bad(&error.to_string());
            }
        }
        // In the order the fields are written (the table's own order is by key).
        patch
            .fields
            .sort_by_key(|(field, _)| OutcomeField::ALL.iter().position(|f| f == field));
        labels.push(RecoveredLabel { pick, patch });
    }
    Some(Ok(labels))
}

/// Whether the session file holds every field of a label already.
fn is_held(session: &Session, label: &RecoveredLabel) -> bool {
    let outcome = session.pick_outcome(&label.pick);
    label
        .patch
        .fields
        .iter()
        .all(|(field, value)| outcome.get(*field) == value)
}

/// The recovery file beside a session (read off the UI thread, when the session is opened):
/// the first of pushdrag's that holds a label the session does not. One whose labels are all
/// in the session already is removed.
pub(super) fn find_offer(session: &Session) -> Option<Result<RecoveryOffer, FileError>> {
    let session_file = session.file();
    for number in 1..=RECOVERY_NAMES {
        let file = recovery_path(&session_file, number);
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        // A file pushdrag did not write is left alone.
        let Some(parsed) = parse(&text) else {
            continue;
        };
        let labels = match parsed {
            Ok(labels) => labels,
            Err(error) => return Some(Err(FileError::new(&file, error))),
        };
        let labels: Vec<RecoveredLabel> = labels
            .into_iter()
            .filter(|label| !is_held(session, label))
            .collect();
        if labels.is_empty() {
            std::fs::remove_file(&file).ok();
            continue;
        }
        return Some(Ok(RecoveryOffer {
            session_file,
            file,
            labels,
            text,
        }));
    }
    None
}

/// Keeps `labels` in a recovery file beside the session: pushdrag's own one merged (a pick
/// kept there and typed again takes the newer fields), else a fresh name; never a file
/// pushdrag did not write.
pub fn write_recovery(
    session_file: &Path,
    labels: &[RecoveredLabel],
) -> Result<PathBuf, FileError> {
    for number in 1..=RECOVERY_NAMES {
        let file = recovery_path(session_file, number);
        let mut merged: Vec<RecoveredLabel> = match std::fs::read_to_string(&file) {
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(_) => continue,
            Ok(text) => match parse(&text) {
                Some(Ok(kept)) => kept,
                _ => continue,
            },
        };
        for label in labels {
            match merged.iter_mut().find(|kept| kept.pick == label.pick) {
                Some(kept) => {
                    for (field, value) in &label.patch.fields {
                        kept.patch.set(*field, value).ok();
                    }
                }
                None => merged.push(label.clone()),
            }
        }
        crate::formats::atomic::write_atomically(&file, to_text(session_file, &merged).as_bytes())?;
        return Ok(file);
    }
    Err(FileError::new(
        session_file,
        format!("{RECOVERY_NAMES} recovery names beside it hold other files"),
    ))
}

/// Removes a recovery file while it holds `text` (and, with `once_held`, only when the
/// session file holds every one of those labels); returns whether it did.
pub(super) fn remove_recovery(
    file: &Path,
    text: &str,
    once_held: Option<(&Path, &[RecoveredLabel])>,
) -> Result<bool, FileError> {
    if let Some((session_file, labels)) = once_held {
        let session = Session::load(session_file)?;
        if !labels.iter().all(|label| is_held(&session, label)) {
            return Ok(false);
        }
    }
    match std::fs::read_to_string(file) {
        Ok(now) if now == text => std::fs::remove_file(file)
            .map(|()| true)
            .map_err(|e| FileError::new(file, format!("cannot remove: {e}"))),
        _ => Ok(false),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels() -> Vec<RecoveredLabel> {
        let mut note = OutcomePatch::default();
        note.set(OutcomeField::Note, "a \"quoted\"\nnote")
            .expect("a note");
        let mut whole = OutcomePatch::default();
        whole.set(OutcomeField::Whole, "failure").expect("a stage");
        whole
            .set(OutcomeField::CauseTag, "leaf-captured")
            .expect("a tag");
        vec![
            RecoveredLabel {
                pick: Pick::Target("1".to_owned()),
                patch: note,
            },
            RecoveredLabel {
                pick: Pick::Attempt {
                    frame: 7,
                    target: "2".to_owned(),
                },
                patch: whole,
            },
        ]
    }

    #[test]
    fn app_recovery_text_reads_back_as_written() {
        let text = to_text(Path::new("/s/session.toml"), &labels());
        assert!(text.starts_with(MARKER), "{text}");
        assert_eq!(parse(&text), Some(Ok(labels())));
    }

    #[test]
    fn app_recovery_ignores_files_it_did_not_write_and_refuses_bad_ones() {
        assert_eq!(parse("my own notes\n"), None);
        assert_eq!(parse(&format!("# {MARKER}\nlabels = []\n")), None);
        let bad_stage = format!("{MARKER}\n[[labels]]\ntarget = \"1\"\nwhole = \"maybe\"\n");
        assert!(matches!(parse(&bad_stage), Some(Err(_))));
        let unknown = format!("{MARKER}\n[[labels]]\ntarget = \"1\"\nrm = \"-rf\"\n");
        assert!(matches!(parse(&unknown), Some(Err(_))));
        let negative = format!("{MARKER}\n[[labels]]\ntarget = \"1\"\nframe = -1\n");
        assert!(matches!(parse(&negative), Some(Err(_))));
    }

    #[test]
    fn app_recovery_names_are_beside_the_session() {
        let file = Path::new("/s/session.toml");
        assert_eq!(
            recovery_path(file, 1),
            Path::new("/s/session.toml.recovery")
        );
        assert_eq!(
            recovery_path(file, 3),
            Path::new("/s/session.toml.recovery-3")
        );
    }
}
