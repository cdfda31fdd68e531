//! A target's outcome label: per stage and for the whole pick, with the failure cause, a note,
//! who labelled it and when. Edits are field by field ([`OutcomePatch`]), so two writers that
//! label different fields (or targets) never undo each other.

use super::{FileError, FileErrorKind, Session, error, set_keeping_decor, string_of};
use std::fmt;
use std::path::Path;

/// One stage's (or the whole pick's) recorded result.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StageOutcome {
    Success,
    Failure,
    #[default]
    Unknown,
}

impl StageOutcome {
    pub const ALL: [StageOutcome; 3] = [
        StageOutcome::Success,
        StageOutcome::Failure,
        StageOutcome::Unknown,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            StageOutcome::Success => "success",
            StageOutcome::Failure => "failure",
            StageOutcome::Unknown => "unknown",
        }
    }

    /// `success`, `failure` or `unknown`.
    pub fn parse(text: &str) -> Option<StageOutcome> {
        StageOutcome::ALL.into_iter().find(|o| o.as_str() == text)
    }
}

/// What happened when a target was picked.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Outcome {
    pub horizontal: StageOutcome,
    pub vertical: StageOutcome,
    pub drag: StageOutcome,
    pub whole: StageOutcome,
    /// Free text, and a short tag for grouping (`stem`, `leaf-captured`, ...).
    pub cause: String,
    pub cause_tag: String,
    pub note: String,
    /// Who labelled it, and when (RFC 3339).
    pub by: String,
    pub at: String,
}

/// One field of an [`Outcome`], by its key in `[targets.outcome]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutcomeField {
    Horizontal,
    Vertical,
    Drag,
    Whole,
    CauseTag,
    Cause,
    Note,
    By,
    At,
}

impl OutcomeField {
    /// Every field, in the order they are written.
    pub const ALL: [OutcomeField; 9] = [
        OutcomeField::Horizontal,
        OutcomeField::Vertical,
        OutcomeField::Drag,
        OutcomeField::Whole,
        OutcomeField::Cause,
        OutcomeField::CauseTag,
        OutcomeField::Note,
        OutcomeField::By,
        OutcomeField::At,
    ];

    pub fn key(self) -> &'static str {
        match self {
            OutcomeField::Horizontal => "horizontal",
            OutcomeField::Vertical => "vertical",
            OutcomeField::Drag => "drag",
            OutcomeField::Whole => "whole",
            OutcomeField::CauseTag => "cause_tag",
            OutcomeField::Cause => "cause",
            OutcomeField::Note => "note",
            OutcomeField::By => "by",
            OutcomeField::At => "at",
        }
    }

    pub fn from_key(key: &str) -> Option<OutcomeField> {
        OutcomeField::ALL.into_iter().find(|f| f.key() == key)
    }

    /// Whether the field holds a stage outcome (`success|failure|unknown`).
    pub fn is_stage(self) -> bool {
        matches!(
            self,
            OutcomeField::Horizontal
                | OutcomeField::Vertical
                | OutcomeField::Drag
                | OutcomeField::Whole
        )
    }
}

impl fmt::Display for OutcomeField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

impl Outcome {
    /// A field's value as written in the file.
    pub fn get(&self, field: OutcomeField) -> &str {
        match field {
            OutcomeField::Horizontal => self.horizontal.as_str(),
            OutcomeField::Vertical => self.vertical.as_str(),
            OutcomeField::Drag => self.drag.as_str(),
            OutcomeField::Whole => self.whole.as_str(),
            OutcomeField::CauseTag => &self.cause_tag,
            OutcomeField::Cause => &self.cause,
            OutcomeField::Note => &self.note,
            OutcomeField::By => &self.by,
            OutcomeField::At => &self.at,
        }
    }

    /// Sets a field from its text; a stage field takes `success|failure|unknown` only.
    pub fn set(&mut self, field: OutcomeField, text: &str) -> Result<(), OutcomeError> {
        let stage = |text: &str| {
            StageOutcome::parse(text).ok_or_else(|| OutcomeError::NotAStage {
                field,
                text: text.to_owned(),
            })
        };
        match field {
            OutcomeField::Horizontal => self.horizontal = stage(text)?,
            OutcomeField::Vertical => self.vertical = stage(text)?,
            OutcomeField::Drag => self.drag = stage(text)?,
            OutcomeField::Whole => self.whole = stage(text)?,
            OutcomeField::CauseTag => text.clone_into(&mut self.cause_tag),
            OutcomeField::Cause => text.clone_into(&mut self.cause),
            OutcomeField::Note => text.clone_into(&mut self.note),
            OutcomeField::By => text.clone_into(&mut self.by),
            OutcomeField::At => text.clone_into(&mut self.at),
        }
        Ok(())
    }
}

/// Why an outcome field cannot take a value.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OutcomeError {
    /// A stage field (or `whole`) given something other than `success|failure|unknown`.
    #[error("{field}: `{text}` is not success, failure or unknown")]
    NotAStage { field: OutcomeField, text: String },
}

/// The fields of one target's outcome to change; the others stay as they are in the file.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct OutcomePatch {
    /// Field and new value, in order; a field given twice takes the last value.
    pub fields: Vec<(OutcomeField, String)>,
}

impl OutcomePatch {
    /// The fields in which `edited` differs from `base`.
    pub fn between(base: &Outcome, edited: &Outcome) -> OutcomePatch {
        OutcomePatch {
            fields: OutcomeField::ALL
                .into_iter()
                .filter(|&f| base.get(f) != edited.get(f))
                .map(|f| (f, edited.get(f).to_owned()))
                .collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// Sets a field (checked as [`Outcome::set`] checks it).
    pub fn set(&mut self, field: OutcomeField, text: &str) -> Result<(), OutcomeError> {
        Outcome::default().set(field, text)?;
        self.fields.retain(|(f, _)| *f != field);
        self.fields.push((field, text.to_owned()));
        Ok(())
    }

    /// Whether the patch sets `field`.
    pub fn sets(&self, field: OutcomeField) -> bool {
        self.fields.iter().any(|(f, _)| *f == field)
    }
}

/// One field a patch changed: its value before and after.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldChange {
    pub field: OutcomeField,
    pub before: String,
    pub after: String,
}

impl Session {
    /// The outcome recorded for a target (the default when none is).
    pub fn outcome(&self, target_id: &str) -> Outcome {
        self.targets
            .iter()
            .find(|t| t.id == target_id)
            .and_then(|t| t.outcome.clone())
            .unwrap_or_default()
    }

    /// Records a target's whole outcome in the document (saved by [`Session::save`]).
    pub fn set_outcome(&mut self, target_id: &str, outcome: &Outcome) -> Result<(), FileError> {
        let patch = OutcomePatch {
            fields: OutcomeField::ALL
                .into_iter()
                .map(|f| (f, outcome.get(f).to_owned()))
                .collect(),
        };
        self.apply_outcome_patch(target_id, &patch).map(drop)
    }

    /// Changes the given fields of a target's outcome in the document, keeping the other
    /// fields, their comments and everything else; returns the fields whose value changed.
    pub fn apply_outcome_patch(
        &mut self,
        target_id: &str,
        patch: &OutcomePatch,
    ) -> Result<Vec<FieldChange>, FileError> {
        let file = self.file();
        let index = self
            .targets
            .iter()
            .position(|t| t.id == target_id)
            .ok_or_else(|| error(&file, format!("no target `{target_id}`")))?;
        let mut outcome = self.targets[index].outcome.clone().unwrap_or_default();
        let changes = patched(&mut outcome, patch, &format!("target {target_id}"), &file)?;
        let tables = self
            .document
            .get_mut("targets")
            .and_then(toml_edit::Item::as_array_of_tables_mut)
            .ok_or_else(|| error(&file, "`targets` must be [[targets]] tables"))?;
        let table = tables
            .get_mut(index)
            .ok_or_else(|| error(&file, format!("no target `{target_id}`")))?;
        write_outcome(
            table,
            &outcome,
            patch,
            &format!("target {target_id}"),
            &file,
        )?;
        self.targets[index].outcome = Some(outcome);
        Ok(changes)
    }
}

/// Applies `patch` to `outcome` (`what` names the pick in errors); returns the fields whose
/// value changed. On an error `outcome` may be half changed: callers patch a copy.
pub(super) fn patched(
    outcome: &mut Outcome,
    patch: &OutcomePatch,
    what: &str,
    file: &Path,
) -> Result<Vec<FieldChange>, FileError> {
    let mut changes = Vec::new();
    for (field, text) in &patch.fields {
        let before = outcome.get(*field).to_owned();
        outcome
            .set(*field, text)
            .map_err(|e| FileError::caused_by(file, FileErrorKind::Malformed, what, e))?;
        if before != *text {
            changes.retain(|c: &FieldChange| c.field != *field);
            changes.push(FieldChange {
                field: *field,
                before,
                after: text.clone(),
            });
        }
    }
    Ok(changes)
}

/// Writes the fields `patch` sets, as `outcome` has them, into `table`'s `outcome` table,
/// keeping the other fields, their comments and everything else.
pub(super) fn write_outcome(
    table: &mut toml_edit::Table,
    outcome: &Outcome,
    patch: &OutcomePatch,
    what: &str,
    file: &Path,
) -> Result<(), FileError> {
    let entry = table
        .entry("outcome")
        .or_insert(toml_edit::Item::Table(toml_edit::Table::new()));
    let outcome_table = entry
        .as_table_like_mut()
        .ok_or_else(|| error(file, format!("{what}: `outcome` must be a table")))?;
    for (field, _) in &patch.fields {
        let value = toml_edit::Value::from(outcome.get(*field));
        set_keeping_decor(outcome_table, field.key(), value);
    }
    Ok(())
}

/// Reads `[targets.outcome]`; missing fields are unknown or empty.
pub(super) fn parse_outcome(
    item: &toml_edit::Item,
    id: &str,
    file: &Path,
) -> Result<Outcome, FileError> {
    let table = item
        .as_table_like()
        .ok_or_else(|| error(file, format!("target {id}: `outcome` must be a table")))?;
    let mut outcome = Outcome::default();
    for field in OutcomeField::ALL {
        let key = format!("outcome.{}", field.key());
        if field.is_stage() {
            let Some(value) = table.get(field.key()) else {
                continue;
            };
            let stage = value
                .as_str()
                .and_then(StageOutcome::parse)
                .ok_or_else(|| {
                    error(
                        file,
                        format!("target {id}: {key} must be success, failure or unknown"),
                    )
                })?;
            outcome.set(field, stage.as_str()).ok();
        } else {
            let text = string_of(table.get(field.key()), &key, file)?;
            outcome.set(field, &text).ok();
        }
    }
    Ok(outcome)
}
