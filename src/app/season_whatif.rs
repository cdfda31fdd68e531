//! The season under the slider: for every session in the list, what the tuning shown (the
//! parameters that differ from the session's saved ones) would change if applied on top of
//! each session's own parameters, as [`what_if_table`] counts it.
//!
//! The season is read once in the background (*load*: each session's counts, its targets'
//! own decisions). Then every parameter change hands the tuning to a table job of its own
//! [`JobRunner`]: a newer tuning supersedes (stops) the one under way, so a drag costs the
//! UI thread a copy of the few changed keys and a thread started, never a wait; the panel
//! shows the table of the last tuning once it arrives. Geometry keys would need the clouds
//! counted again: they are left out of the live table (`pushdrag whatif` recounts).

use super::jobs::JobContext;
pub use super::season_state::{LoadedSeason, SeasonTable, SeasonWhatIf, Tuning, live_tuning};
use super::workbench::Workbench;
use crate::research::whatif_table::{own_strategies, what_if_table};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

impl Workbench {
    /// Reads every session folder of the list in the background, for the live what-if.
    pub fn load_season(&mut self) {
        let folders: Vec<PathBuf> = self
            .entries
            .iter()
            .filter(|entry| super::sessions::is_session_folder(&entry.path))
            .map(|entry| entry.path.clone())
            .collect();
        let read = Arc::new(AtomicU64::new(0));
        let job_read = read.clone();
        let job_folders = folders.clone();
        let started = self
            .season
            .reader
            .start("reading the season", move |context| {
                let started = Instant::now();
                let stop = || context.is_cancelled();
                crate::research::season::read_season(&job_folders, None, &stop, &|| {
                    job_read.fetch_add(1, Ordering::Relaxed);
                })
                .map(|season| LoadedSeason {
                    own: own_strategies(&season.targets),
                    targets: season.targets,
                    folders: job_folders,
                    took: started.elapsed(),
                })
            });
        match started {
            Ok(()) => {
                self.season.loading = Some((Instant::now(), read, folders.len()));
                self.season.error = None;
            }
            Err(error) => self.season.error = Some(error.to_string()),
        }
    }

    /// Asks for the table of the tuning shown, when the season is read and the tuning is not
    /// the one last asked for. Never waits.
    pub(super) fn ask_season_table(&mut self) {
        let (Some(season), Some(view)) = (&self.season.season, &self.view) else {
            return;
        };
        // Against the robot's set when A/B compares with it, else the session's saved one.
        let reference = match self.ab.as_ref().map(|ab| &ab.baseline) {
            Some(super::ab::Baseline::Robot(robot)) => robot,
            _ => &view.saved_params,
        };
        let tuning = live_tuning(&view.params, reference);
        if self.season.asked.as_ref() == Some(&tuning) {
            return;
        }
        let season = season.clone();
        let asked = Instant::now();
        let job_tuning = tuning.clone();
        let job = move |context: &JobContext<Option<SeasonTable>>| {
            let superseded = || context.is_cancelled();
            what_if_table(&season.targets, &season.own, &job_tuning, &superseded).map(|table| {
                SeasonTable {
                    tuning: job_tuning,
                    table,
                    took: asked.elapsed(),
                }
            })
        };
        if let Err(error) = self.season.tables.start("the season's table", job) {
            self.season.error = Some(error.to_string());
            return;
        }
        self.season.asked = Some(tuning);
    }

    /// Takes a read season and the tables answered; returns whether anything changed.
    pub(super) fn poll_season(&mut self) -> bool {
        let mut changed = false;
        if let Some(loaded) = self.season.reader.try_take() {
            self.season.loading = None;
            match loaded {
                Ok(season) => {
                    self.season.season = Some(Arc::new(season));
                    self.season.asked = None;
                    self.season.table = None;
                }
                Err(error) => self.season.error = Some(error.to_string()),
            }
            changed = true;
            self.ask_season_table();
        }
        while let Some(answer) = self.season.tables.try_take() {
            if let Some(table) = answer {
                self.season.table = Some(table);
                changed = true;
            }
        }
        changed
    }

    /// Whether a season is being read or a table is pending.
    pub fn season_busy(&self) -> bool {
        self.season.loading.is_some()
            || self
                .season
                .asked
                .as_ref()
                .is_some_and(|asked| self.season.table.as_ref().map(|t| &t.tuning) != Some(asked))
    }
}
