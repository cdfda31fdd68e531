//! The desktop app: the Rerun viewer embedded in pushdrag's own eframe window, beside a side
//! panel that tunes, labels and replays the pick. The viewer is fed in-process (a
//! `CallbackSink` forwarding each message into the channel given to
//! `re_viewer::App::add_log_receiver`; no network port), so every change in the panel shows
//! at once. The state ([`workbench`]) and its [`action`]s need no window (built with the
//! `record` feature); the window ([`run`]) and the panel's widgets need the `viewer` feature.

pub mod ab;
pub mod action;
pub mod bag_plan;
mod bug_report;
mod disk;
mod jobs;
mod labels;
mod loader;
#[cfg(feature = "viewer")]
mod panel;
mod recovery;
mod retune;
pub mod robustness_check;
pub mod season_whatif;
mod sessions;
mod tuning;
mod viewer_log;
#[cfg(feature = "viewer")]
mod window;
pub mod workbench;

pub use action::Action;
pub use jobs::Progress as Loading;
pub use labels::SAVE_PAUSE;
pub use recovery::{Exit, MARKER as RECOVERY_MARKER, RecoveredLabel, RecoveryOffer, recovery_path};
pub use sessions::{Entry, EntryKind, entries_of};
pub use tuning::TuneError;
#[cfg(feature = "viewer")]
pub use window::{AppError, ViewOptions, default_sessions_folder, run};
