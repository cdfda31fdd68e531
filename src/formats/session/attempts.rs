//! Pick attempts inside a bag: `[[attempts]]`, each a target at one of the bag's frames (its
//! index, and its header stamp so the attempt can be found by time), with its own outcome.
//!
//! ```toml
//! [[attempts]]
//! frame = 42                      # the bag frame's index
//! stamp = 1718000000123456789     # its header stamp, nanoseconds since the epoch
//! target = "1"                    # the target's id in that frame
//! [attempts.outcome]              # as [targets.outcome]
//! drag = "failure"
//! ```

use super::outcome::{FieldChange, Outcome, OutcomePatch, parse_outcome, patched, write_outcome};
use super::{FileError, Session, error, string_of};
use std::path::Path;

/// A pick attempt: target `target` at frame `frame` of the session's bag.
#[derive(Clone, Debug, PartialEq)]
pub struct Attempt {
    pub frame: usize,
    /// The frame's header stamp (nanoseconds since the epoch), when the bag has one.
    pub stamp_ns: Option<u64>,
    pub target: String,
    pub outcome: Option<Outcome>,
}

impl Attempt {
    /// `1 @ frame 42`, as tables and errors name an attempt.
    pub fn name(&self) -> String {
        format!("{} @ frame {}", self.target, self.frame)
    }
}

fn non_negative(
    item: Option<&toml_edit::Item>,
    key: &str,
    file: &Path,
) -> Result<Option<u64>, FileError> {
    match item {
        None => Ok(None),
        Some(item) => item
            .as_integer()
            .and_then(|value| u64::try_from(value).ok())
            .map(Some)
            .ok_or_else(|| error(file, format!("`{key}` must be a whole number, 0 or more"))),
    }
}

/// Reads `[[attempts]]`: `frame` and `target` required, one attempt per frame and target.
pub(super) fn parse_attempts(
    root: &toml_edit::Table,
    file: &Path,
) -> Result<Vec<Attempt>, FileError> {
    let Some(item) = root.get("attempts") else {
        return Ok(Vec::new());
    };
    let tables = item
        .as_array_of_tables()
        .ok_or_else(|| error(file, "`attempts` must be [[attempts]] tables"))?;
    let mut attempts: Vec<Attempt> = Vec::new();
    for (index, table) in tables.iter().enumerate() {
        let key = |name: &str| format!("attempts[{index}].{name}");
        let frame = non_negative(table.get("frame"), &key("frame"), file)?
            .ok_or_else(|| error(file, format!("{} is missing", key("frame"))))?;
        let frame = usize::try_from(frame)
            .map_err(|_| error(file, format!("{} is too large", key("frame"))))?;
        let stamp_ns = non_negative(table.get("stamp"), &key("stamp"), file)?;
        let target = string_of(table.get("target"), &key("target"), file)?;
        if target.is_empty() {
            return Err(error(file, format!("{} is missing", key("target"))));
        }
        let mut attempt = Attempt {
            frame,
            stamp_ns,
            target,
            outcome: None,
        };
        if attempts
            .iter()
            .any(|a| a.frame == frame && a.target == attempt.target)
        {
            return Err(error(
                file,
                format!("attempt {} is listed twice", attempt.name()),
            ));
        }
        attempt.outcome = match table.get("outcome") {
            None => None,
            Some(item) => Some(parse_outcome(item, &attempt.name(), file)?),
        };
        attempts.push(attempt);
    }
    Ok(attempts)
}

impl Session {
    /// The attempt on target `target` at frame `frame`, when one is marked.
    pub fn attempt(&self, frame: usize, target: &str) -> Option<&Attempt> {
        self.attempts
            .iter()
            .find(|a| a.frame == frame && a.target == target)
    }

    fn attempt_index(&self, frame: usize, target: &str) -> Option<usize> {
        self.attempts
            .iter()
            .position(|a| a.frame == frame && a.target == target)
    }

    fn attempt_tables(&mut self) -> Result<&mut toml_edit::ArrayOfTables, FileError> {
        let file = self.file();
        self.document
            .entry("attempts")
            .or_insert(toml_edit::Item::ArrayOfTables(
                toml_edit::ArrayOfTables::new(),
            ))
            .as_array_of_tables_mut()
            .ok_or_else(|| error(&file, "`attempts` must be [[attempts]] tables"))
    }

    /// Marks target `target` at frame `frame` (stamped `stamp_ns`) as a pick attempt, in the
    /// document (saved by [`Session::save`]); `false` when it is marked already.
    pub fn add_attempt(
        &mut self,
        frame: usize,
        stamp_ns: Option<u64>,
        target: &str,
    ) -> Result<bool, FileError> {
        let file = self.file();
        if target.is_empty() {
            return Err(error(&file, "an attempt needs a target"));
        }
        if self.attempt_index(frame, target).is_some() {
            return Ok(false);
        }
        let whole = |value: u64, what: &str| {
            i64::try_from(value).map_err(|_| error(&file, format!("{what} {value} is too large")))
        };
        let mut table = toml_edit::Table::new();
        table.insert("frame", toml_edit::value(whole(frame as u64, "frame")?));
        if let Some(stamp_ns) = stamp_ns {
            table.insert("stamp", toml_edit::value(whole(stamp_ns, "stamp")?));
        }
        table.insert("target", toml_edit::value(target));
        self.attempt_tables()?.push(table);
        self.attempts.push(Attempt {
            frame,
            stamp_ns,
            target: target.to_owned(),
            outcome: None,
        });
        Ok(true)
    }

    /// Unmarks an attempt, its outcome with it; `false` when none was marked.
    pub fn remove_attempt(&mut self, frame: usize, target: &str) -> Result<bool, FileError> {
        let Some(index) = self.attempt_index(frame, target) else {
            return Ok(false);
        };
        self.attempt_tables()?.remove(index);
        self.attempts.remove(index);
        if self.attempts.is_empty() {
            self.document.remove("attempts");
        }
        Ok(true)
    }

    /// Changes the given fields of an attempt's outcome in the document, as
    /// [`Session::apply_outcome_patch`] does a target's.
    pub fn apply_attempt_patch(
        &mut self,
        frame: usize,
        target: &str,
        patch: &OutcomePatch,
    ) -> Result<Vec<FieldChange>, FileError> {
        let file = self.file();
        let index = self.attempt_index(frame, target).ok_or_else(|| {
            error(
                &file,
                format!("no attempt on target `{target}` at frame {frame}"),
            )
        })?;
        let what = self.attempts[index].name();
        let mut outcome = self.attempts[index].outcome.clone().unwrap_or_default();
        let changes = patched(&mut outcome, patch, &what, &file)?;
        let table = self
            .attempt_tables()?
            .get_mut(index)
            .ok_or_else(|| error(&file, format!("no attempt {what}")))?;
        write_outcome(table, &outcome, patch, &what, &file)?;
        self.attempts[index].outcome = Some(outcome);
        Ok(changes)
    }
}

/// What an outcome labels: a target of the session, or a pick attempt in its bag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Pick {
    Target(String),
    Attempt { frame: usize, target: String },
}

impl Pick {
    /// The target's id (in the session, or in the attempt's frame).
    pub fn target(&self) -> &str {
        match self {
            Pick::Target(target) | Pick::Attempt { target, .. } => target,
        }
    }
}

impl Session {
    /// The outcome recorded for a pick (the default when none is).
    pub fn pick_outcome(&self, pick: &Pick) -> Outcome {
        match pick {
            Pick::Target(target) => self.outcome(target),
            Pick::Attempt { frame, target } => self
                .attempt(*frame, target)
                .and_then(|a| a.outcome.clone())
                .unwrap_or_default(),
        }
    }

    /// Changes the given fields of a pick's outcome in the document.
    pub fn apply_pick_patch(
        &mut self,
        pick: &Pick,
        patch: &OutcomePatch,
    ) -> Result<Vec<FieldChange>, FileError> {
        match pick {
            Pick::Target(target) => self.apply_outcome_patch(target, patch),
            Pick::Attempt { frame, target } => self.apply_attempt_patch(*frame, target, patch),
        }
    }
}
