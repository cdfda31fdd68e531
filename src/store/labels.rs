//! Outcome labels from outside the app: one target's fields from the command line, or many
//! targets from a CSV file (a header row naming the columns, RFC 4180 quoting). All of a
//! command's labels go into one locked, atomic save, or none do.

use super::edit_session;
use crate::formats::FileError;
use crate::formats::session::{FieldChange, OutcomeField, OutcomePatch, Session};
use std::path::Path;

/// The label of one target: the fields to set (the others stay as they are).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LabelRequest {
    pub target: String,
    pub patch: OutcomePatch,
    /// Where the request came from, for errors (`row 3`), when not the command line.
    pub origin: Option<String>,
}

/// What one request changed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Labelled {
    pub target: String,
    pub changes: Vec<FieldChange>,
}

/// The columns a label CSV may have besides `target`.
pub const CSV_FIELDS: [OutcomeField; 7] = [
    OutcomeField::Horizontal,
    OutcomeField::Vertical,
    OutcomeField::Drag,
    OutcomeField::Whole,
    OutcomeField::CauseTag,
    OutcomeField::Cause,
    OutcomeField::Note,
];

/// Applies every request to the session under its lock, stamping `by` and `at` on each
/// target that changed, in one atomic save; on any error nothing is written.
pub fn label_session(
    session_path: &Path,
    requests: &[LabelRequest],
    by: &str,
    at: &str,
) -> Result<(Session, Vec<Labelled>), FileError> {
    edit_session(session_path, |session| {
        let mut done = Vec::new();
        for request in requests {
            let with_origin = |error: FileError| match &request.origin {
                Some(origin) => FileError::new(&error.path, format!("{origin}: {}", error.message)),
                None => error,
            };
            let changes = session
                .apply_outcome_patch(&request.target, &request.patch)
                .map_err(with_origin)?;
            if !changes.is_empty() {
                let mut stamp = OutcomePatch::default();
                for (field, value) in [(OutcomeField::By, by), (OutcomeField::At, at)] {
                    stamp.fields.push((field, value.to_owned()));
                }
                session
                    .apply_outcome_patch(&request.target, &stamp)
                    .map_err(with_origin)?;
            }
            done.push(Labelled {
                target: request.target.clone(),
                changes,
            });
        }
        Ok(done)
    })
}

/// The requests of a label CSV: a header with `target` and any of [`CSV_FIELDS`] in any
/// order; an empty cell leaves that field as it is. Errors name the row (the header is row 1)
/// and the column.
pub fn parse_label_csv(path: &Path, text: &str) -> Result<Vec<LabelRequest>, FileError> {
    let fail = |message: String| FileError::new(path, message);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .trim(csv::Trim::Headers)
        .from_reader(text.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| fail(format!("row 1: {e}")))?
        .clone();
    let mut target_column = None;
    let mut columns: Vec<Option<OutcomeField>> = Vec::new();
    for (index, name) in header.iter().enumerate() {
        if name == "target" {
            if target_column.replace(index).is_some() {
                return Err(fail("row 1: column `target` is given twice".to_owned()));
            }
            columns.push(None);
            continue;
        }
        let field = OutcomeField::from_key(name)
            .filter(|f| CSV_FIELDS.contains(f))
            .ok_or_else(|| {
                fail(format!(
                    "row 1: unknown column `{name}` (known: target, {})",
                    CSV_FIELDS.map(OutcomeField::key).join(", ")
                ))
            })?;
        if columns.contains(&Some(field)) {
            return Err(fail(format!("row 1: column `{name}` is given twice")));
        }
        columns.push(Some(field));
    }
    let target_column =
        target_column.ok_or_else(|| fail("row 1: the header has no `target` column".to_owned()))?;
    let mut requests = Vec::new();
    for (index, record) in reader.records().enumerate() {
        let row = index + 2;
        let record = record.map_err(|e| match e.kind() {
            csv::ErrorKind::UnequalLengths {
                expected_len, len, ..
            } => fail(format!(
                "row {row}: {len} cells, but the header has {expected_len}"
            )),
            _ => fail(format!("row {row}: {e}")),
        })?;
        let target = record.get(target_column).unwrap_or_default().trim();
        if target.is_empty() {
            return Err(fail(format!("row {row}, column target: empty")));
        }
        let mut patch = OutcomePatch::default();
        for (cell, column) in record.iter().zip(&columns) {
            let Some(field) = column else { continue };
            if cell.is_empty() {
                continue;
            }
            let value = if field.is_stage() { cell.trim() } else { cell };
            patch
                .set(*field, value)
                .map_err(|message| fail(format!("row {row}, column {field}: {message}")))?;
        }
        requests.push(LabelRequest {
            target: target.to_owned(),
            patch,
            origin: Some(format!("row {row}, column target")),
        });
    }
    Ok(requests)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<LabelRequest>, String> {
        parse_label_csv(Path::new("labels.csv"), text).map_err(|e| e.to_string())
    }

    #[test]
    fn columns_in_any_order_quoted_cells_and_empty_cells() {
        let requests =
            parse("note,target,whole\n\"a leaf, then \"\"the stem\"\"\",3,failure\n,4,\n")
                .expect("valid");
        assert_eq!(requests.len(), 2);
        assert_eq!(requests[0].target, "3");
        assert_eq!(
            requests[0].patch.fields,
            vec![
                (OutcomeField::Note, "a leaf, then \"the stem\"".to_owned()),
                (OutcomeField::Whole, "failure".to_owned())
            ]
        );
        assert!(requests[1].patch.is_empty(), "empty cells change nothing");
    }

    #[test]
    fn bad_files_name_the_row_and_column() {
        for (text, expected) in [
            (
                "note,whole\nx,success\n",
                "row 1: the header has no `target` column",
            ),
            ("target,colour\n1,red\n", "row 1: unknown column `colour`"),
            (
                "target,whole\n1,maybe\n",
                "row 2, column whole: whole: `maybe` is not",
            ),
            (
                "target,whole\n1,success\n2,failure,extra\n",
                "row 3: 3 cells, but the header has 2",
            ),
            ("target,whole\n,success\n", "row 2, column target: empty"),
        ] {
            let error = parse(text).expect_err(text);
            assert!(error.contains(expected), "{text:?}: {error}");
            assert!(error.starts_with("labels.csv: "), "{error}");
        }
    }
}
