//! The season under the slider: for every session in the list, what the tuning shown (the
//! parameters that differ from the session's saved ones) would change if applied on top of
//! each session's own parameters, as [`what_if_table`] counts it.
//!
//! The season is read once in the background (*load*: each session's counts, its targets'
//! own decisions). Then every parameter change hands the tuning to one worker thread through
//! a one-slot mailbox: a newer tuning replaces one not yet started and stops one under way,
//! so a drag costs the UI thread a lock and a copy of the few changed keys, never a wait; the
//! panel shows the table of the last tuning once it arrives. Geometry keys would need the
//! clouds counted again: they are left out of the live table (`pushdrag whatif` recounts).

use super::workbench::Workbench;
use crate::model::{ParamGroup, ParamKey, ParamValue, Params};
use crate::planner::Strategy;
use crate::research::StudyTarget;
use crate::research::whatif_table::{WhatIfTable, own_strategies, what_if_table};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// A tuning: the keys set on top of each session's own parameters.
pub type Tuning = Vec<(ParamKey, ParamValue)>;

/// A season read for the what-if.
pub struct LoadedSeason {
    pub folders: Vec<PathBuf>,
    pub targets: Vec<StudyTarget>,
    own: Vec<[Strategy; 3]>,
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

struct Request {
    generation: u64,
    season: Arc<LoadedSeason>,
    tuning: Tuning,
    asked: Instant,
}

struct Answer {
    generation: u64,
    table: SeasonTable,
}

/// The worker's mailbox: the latest request not yet taken.
type Mailbox = Arc<(Mutex<Option<Request>>, Condvar)>;

/// The season's what-if state of the workbench.
#[derive(Default)]
pub struct SeasonWhatIf {
    pub season: Option<Arc<LoadedSeason>>,
    /// A season being read: when it started and how many sessions it has read.
    pub loading: Option<(Instant, Arc<AtomicU64>, usize)>,
    /// The table of the last tuning answered.
    pub table: Option<SeasonTable>,
    /// The tuning last asked for (a table is pending while it differs from the table's).
    pub asked: Option<Tuning>,
    pub error: Option<String>,
    loaded: Option<Receiver<Result<LoadedSeason, String>>>,
    worker: Option<Worker>,
}

struct Worker {
    mailbox: Mailbox,
    latest: Arc<AtomicU64>,
    answers: Receiver<Answer>,
    generation: u64,
    stopped: Arc<AtomicBool>,
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.stopped.store(true, Ordering::SeqCst);
        self.mailbox.1.notify_all();
    }
}

fn spawn_worker() -> Worker {
    let mailbox: Mailbox = Arc::new((Mutex::new(None), Condvar::new()));
    let latest = Arc::new(AtomicU64::new(0));
    let stopped = Arc::new(AtomicBool::new(false));
    let (sender, answers): (Sender<Answer>, Receiver<Answer>) = channel();
    let (job_mailbox, job_latest, job_stopped) = (mailbox.clone(), latest.clone(), stopped.clone());
    let spawned = std::thread::Builder::new()
        .name("pushdrag-season".to_owned())
        .spawn(move || {
            loop {
                let request = {
                    let (slot, ready) = &*job_mailbox;
                    let Ok(mut slot) = slot.lock() else { return };
                    loop {
                        if job_stopped.load(Ordering::SeqCst) {
                            return;
                        }
                        if let Some(request) = slot.take() {
                            break request;
                        }
                        slot = match ready.wait(slot) {
                            Ok(slot) => slot,
                            Err(_) => return,
                        };
                    }
                };
                let superseded = || job_latest.load(Ordering::SeqCst) != request.generation;
                let season = &request.season;
                if let Some(table) =
                    what_if_table(&season.targets, &season.own, &request.tuning, &superseded)
                {
                    let answer = Answer {
                        generation: request.generation,
                        table: SeasonTable {
                            tuning: request.tuning,
                            table,
                            took: request.asked.elapsed(),
                        },
                    };
                    if sender.send(answer).is_err() {
                        return;
                    }
                }
            }
        });
    if spawned.is_err() {
        stopped.store(true, Ordering::SeqCst);
    }
    Worker {
        mailbox,
        latest,
        answers,
        generation: 0,
        stopped,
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
        let (sender, receiver) = channel();
        let job_read = read.clone();
        let job_folders = folders.clone();
        let spawned = std::thread::Builder::new()
            .name("pushdrag-season-read".to_owned())
            .spawn(move || {
                let started = Instant::now();
                let season =
                    crate::research::season::read_season(&job_folders, None, &|| false, &|| {
                        job_read.fetch_add(1, Ordering::Relaxed);
                    })
                    .map(|season| LoadedSeason {
                        own: own_strategies(&season.targets),
                        targets: season.targets,
                        folders: job_folders,
                        took: started.elapsed(),
                    })
                    .map_err(|error| error.to_string());
                let _ = sender.send(season);
            });
        match spawned {
            Ok(_) => {
                self.season.loading = Some((Instant::now(), read, folders.len()));
                self.season.loaded = Some(receiver);
                self.season.error = None;
            }
            Err(error) => self.season.error = Some(format!("cannot start: {error}")),
        }
    }

    /// Asks for the table of the tuning shown, when the season is read and the tuning is not
    /// the one last asked for. Never waits.
    pub(super) fn ask_season_table(&mut self) {
        let (Some(season), Some(view)) = (&self.season.season, &self.view) else {
            return;
        };
        let tuning = live_tuning(&view.params, &view.saved_params);
        if self.season.asked.as_ref() == Some(&tuning) {
            return;
        }
        let season = season.clone();
        let worker = self.season.worker.get_or_insert_with(spawn_worker);
        worker.generation += 1;
        worker.latest.store(worker.generation, Ordering::SeqCst);
        let request = Request {
            generation: worker.generation,
            season,
            tuning: tuning.clone(),
            asked: Instant::now(),
        };
        if let Ok(mut slot) = worker.mailbox.0.lock() {
            *slot = Some(request);
            worker.mailbox.1.notify_one();
        }
        self.season.asked = Some(tuning);
    }

    /// Takes a read season and the tables answered; returns whether anything changed.
    pub(super) fn poll_season(&mut self) -> bool {
        let mut changed = false;
        if let Some(receiver) = &self.season.loaded
            && let Ok(loaded) = receiver.try_recv()
        {
            self.season.loaded = None;
            self.season.loading = None;
            match loaded {
                Ok(season) => {
                    self.season.season = Some(Arc::new(season));
                    self.season.asked = None;
                    self.season.table = None;
                }
                Err(error) => self.season.error = Some(error),
            }
            changed = true;
            self.ask_season_table();
        }
        if let Some(worker) = &self.season.worker {
            while let Ok(answer) = worker.answers.try_recv() {
                if answer.generation == worker.generation {
                    self.season.table = Some(answer.table);
                    changed = true;
                }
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
