//! The desktop app: the Rerun viewer embedded in pushdrag's own eframe window, beside a side
//! panel that tunes, labels and replays the pick. The viewer is fed in-process (a
//! `CallbackSink` forwarding each message into the channel given to
//! `re_viewer::App::add_log_receiver`; no network port), so every change in the panel shows
//! at once. The state ([`workbench`]) and its [`action`]s need no window (built with the
//! `record` feature); the window ([`run`]) and the panel's widgets need the `viewer` feature.

// The files form layers (`tests/architecture.rs` fails on an import cycle among them),
// lowest first: the jobs and the types the workbench holds, none of which imports it
// (`jobs`, `entry`, `view`, `draft`, `recovery_file`, `disk`, `log_parts`, `load_job`,
// `retune_job`, `live_job`, `live_state`, `list_order`, `runtime`, `ab`, `bag_plan`, `robustness_check`,
// `season_state`, `robot_link`); the `workbench`; the files implementing its actions (`background`,
// `bug_report`, `labels`, `live`, `loader`, `navigation`, `recovery`, `retune`, `robot`,
// `season_whatif`, `sessions`, `tuning`, `viewer_log`); `action`; `keys` (what a key asks);
// the window.
pub mod ab;
pub mod action;
mod background;
pub mod bag_plan;
mod bug_report;
mod disk;
mod draft;
mod entry;
mod jobs;
pub mod keys;
mod labels;
pub mod list_order;
#[cfg(feature = "live")]
pub mod live;
#[cfg(feature = "live")]
pub mod live_job;
#[cfg(feature = "live")]
mod live_state;
mod load_job;
mod loader;
mod log_parts;
pub mod navigation;
#[cfg(feature = "viewer")]
mod panel;
mod recovery;
mod recovery_file;
mod retune;
mod retune_job;
#[cfg(feature = "live")]
pub mod robot;
#[cfg(feature = "live")]
mod robot_link;
pub mod robustness_check;
mod runtime;
mod season_state;
pub mod season_whatif;
mod sessions;
mod tuning;
mod view;
mod viewer_log;
#[cfg(feature = "viewer")]
mod window;
pub mod workbench;

pub use action::Action;
pub use draft::SAVE_PAUSE;
pub use entry::{Badge, PickSummary};
pub use jobs::Progress as Loading;
pub use recovery_file::{
    Exit, MARKER as RECOVERY_MARKER, RecoveredLabel, RecoveryOffer, recovery_path,
};
pub use sessions::{Entry, EntryKind, entries_of};
pub use tuning::TuneError;
#[cfg(feature = "viewer")]
pub use window::{AppError, ViewOptions, default_sessions_folder, run};
