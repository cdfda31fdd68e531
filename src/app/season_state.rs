//! The season's what-if as the workbench holds it: the season read once, the table of the
//! tuning last answered, and the two jobs (reading the season, making a table).

use super::jobs::JobRunner;
use crate::formats::FileError;
use crate::model::{ParamGroup, ParamKey, ParamValue, Params};
use crate::planner::Strategy;
use crate::research::StudyTarget;
use crate::research::whatif_table::WhatIfTable;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicU64;
use std::time::{Duration, Instant};

/// A tuning: the keys set on top of each session's own parameters.
pub type Tuning = Vec<(ParamKey, ParamValue)>;

/// A season read for the what-if.
pub struct LoadedSeason {
    pub folders: Vec<PathBuf>,
    pub targets: Vec<StudyTarget>,
    pub(super) own: Vec<[Strategy; 3]>,
    pub took: Duration,
}

/// A table as it arrived.
#[derive(Clone, Debug, PartialEq)]
pub struct SeasonTable {
    pub tuning: Tuning,
    pub table: WhatIfTable,
    /// From the request to the answer.
    pub took: Duration,
}

/// The season's what-if state of the workbench.
pub struct SeasonWhatIf {
    pub season: Option<Arc<LoadedSeason>>,
    /// A season being read: when it started and how many sessions it has read.
    pub loading: Option<(Instant, Arc<AtomicU64>, usize)>,
    /// The table of the last tuning answered.
    pub table: Option<SeasonTable>,
    /// The tuning last asked for (a table is pending while it differs from the table's).
    pub asked: Option<Tuning>,
    pub error: Option<String>,
    pub(super) reader: JobRunner<Result<LoadedSeason, FileError>>,
    /// The table of the tuning last asked for; `None` when it was superseded.
    pub(super) tables: JobRunner<Option<SeasonTable>>,
}

impl Default for SeasonWhatIf {
    fn default() -> SeasonWhatIf {
        SeasonWhatIf {
            season: None,
            loading: None,
            table: None,
            asked: None,
            error: None,
            reader: JobRunner::new("pushdrag-season-read"),
            tables: JobRunner::new("pushdrag-season"),
        }
    }
}

/// The keys tuned away from `saved` that the live table can apply (geometry left out).
pub fn live_tuning(params: &Params, saved: &Params) -> Tuning {
    params
        .changed_from(saved)
        .into_iter()
        .filter(|key| key.spec().group != ParamGroup::Geometry)
        .map(|key| (key, params.value(key)))
        .collect()
}
