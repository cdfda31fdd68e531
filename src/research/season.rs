//! A season of sessions: every session folder under some folders, and their labelled targets
//! read in one pass (with a recount under changed geometry when asked), stoppable between
//! sessions. `report`, `whatif`, `sweep` and their benchmarks all read seasons this way.

use super::{
    Change, OrphanAttempt, StudyTarget, attempt_targets, orphan_attempts, strategies, study_targets,
};
use crate::formats::session::Session;
use crate::formats::{FileError, FileErrorKind};
use crate::input::{analyse_attempt_frames, analyse_session, occupancy_targets};
use crate::model::{BlockCounts, Params};
use crate::perception::pipeline::PlannedTarget;
use std::path::PathBuf;

/// Every `session.toml` under the folders, sorted (hidden folders skipped).
pub fn find_sessions(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, FileError> {
    let mut found = Vec::new();
    for dir in dirs {
        if !dir.is_dir() {
            return Err(FileError::unsupported(dir, "not a folder"));
        }
        let mut stack = vec![dir.clone()];
        while let Some(folder) = stack.pop() {
            if crate::input::InputKind::detect(&folder).is_ok_and(|kind| kind.is_session()) {
                found.push(folder.clone());
            }
            let listing = std::fs::read_dir(&folder)
                .map_err(|e| FileError::io(&folder, "cannot list the folder", e))?;
            for entry in listing.filter_map(Result::ok) {
                let path = entry.path();
                let hidden = entry.file_name().to_string_lossy().starts_with('.');
                if !hidden && entry.file_type().is_ok_and(|t| t.is_dir()) {
                    stack.push(path);
                }
            }
        }
    }
    found.sort();
    found.dedup();
    Ok(found)
}

/// What a pass over a season read.
pub struct Season {
    pub targets: Vec<StudyTarget>,
    /// With a recount: the targets whose decisions the changed parameters alter.
    pub changes: Vec<Change>,
    /// Pick attempts whose stamp no frame of their bag has (not counted).
    pub orphans: Vec<OrphanAttempt>,
    /// Sessions read, of those found (fewer when stopped).
    pub read: usize,
    pub total: usize,
}

/// Reads the sessions in `folders`: their study targets (a cloud session counted once) and,
/// with `recount`, the changes its parameters so altered make (each cloud recounted, not read
/// again). `stop` is asked before each session; `tick` is told after each.
pub fn read_season(
    folders: &[PathBuf],
    recount: Option<&dyn Fn(&mut Params)>,
    stop: &dyn Fn() -> bool,
    tick: &dyn Fn(),
) -> Result<Season, FileError> {
    let mut targets = Vec::new();
    let mut changes = Vec::new();
    let mut orphans = Vec::new();
    let mut read = 0;
    for folder in folders {
        if stop() {
            break;
        }
        let session = Session::load(folder)?;
        let mut analysis = match session.cloud {
            Some(_) => Some(analyse_session(&session, &session.params)?),
            None => None,
        };
        let counted =
            |_: &Session| -> Result<Vec<(String, BlockCounts)>, std::convert::Infallible> {
                Ok(analysis
                    .iter()
                    .flat_map(|a| &a.targets)
                    .map(|(id, planned)| (id.clone(), planned.counts))
                    .collect())
            };
        let Ok(study) = study_targets(&session, counted);
        targets.extend(study);
        // A bag's pick attempts: each found by its stamp, each frame with one analysed once.
        let mut attempted = analyse_attempt_frames(&session, &session.params)?;
        targets.extend(attempt_targets(&session, &attempted).map_err(|error| {
            FileError::of_error(&session.file(), FileErrorKind::Missing, error)
        })?);
        orphans.extend(orphan_attempts(&session, &attempted.places));
        if let Some(apply) = recount {
            let mut params = session.params.clone();
            apply(&mut params);
            let (old, new) = match &mut analysis {
                Some(analysis) => {
                    let old = analysis.targets.clone();
                    analysis.recount(&params);
                    (old, analysis.targets.clone())
                }
                None => (
                    occupancy_targets(&session, &session.params),
                    occupancy_targets(&session, &params),
                ),
            };
            let target_outcome = |id: &str| {
                session
                    .targets
                    .iter()
                    .find(|t| t.id == id)
                    .and_then(|t| t.outcome.clone())
            };
            changes.extend(session_changes(
                &session,
                &old,
                &new,
                |id| id.to_owned(),
                target_outcome,
            ));
            let mut frames = std::mem::take(&mut attempted.frames);
            for (frame, analysis) in &mut frames {
                let old = analysis.targets.clone();
                analysis.recount(&params);
                let frame = *frame;
                let attempts_here = |id: &str| {
                    attempted
                        .attempts_at(&session, frame)
                        .find(|(_, a)| a.target == id)
                        .map(|(_, a)| a)
                };
                // Only the attempted targets of the frame count.
                let (old, new): (Vec<_>, Vec<_>) = old
                    .into_iter()
                    .zip(analysis.targets.clone())
                    .filter(|((id, _), _)| attempts_here(id).is_some())
                    .unzip();
                changes.extend(session_changes(
                    &session,
                    &old,
                    &new,
                    |id| format!("{id} @ frame {frame}"),
                    |id| attempts_here(id).and_then(|a| a.outcome.clone()),
                ));
            }
        }
        read += 1;
        tick();
    }
    Ok(Season {
        targets,
        changes,
        orphans,
        read,
        total: folders.len(),
    })
}

/// The targets of one session whose strategies differ between two plans of it, named and
/// labelled by `name_of` and `outcome_of` (a target's, or an attempt's).
fn session_changes(
    session: &Session,
    old: &[(String, PlannedTarget)],
    new: &[(String, PlannedTarget)],
    name_of: impl Fn(&str) -> String,
    outcome_of: impl Fn(&str) -> Option<crate::formats::session::Outcome>,
) -> Vec<Change> {
    let mut changes = Vec::new();
    for ((id, old), (_, new)) in old.iter().zip(new) {
        let old = strategies(&old.plan);
        let new = strategies(&new.plan);
        if old != new {
            changes.push(Change {
                session: session.name.clone(),
                id: name_of(id),
                stages: [(old[0], new[0]), (old[1], new[1]), (old[2], new[2])],
                outcome: outcome_of(id),
            });
        }
    }
    changes
}
