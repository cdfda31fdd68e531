//! The desktop app: the Rerun viewer embedded in pushdrag's own eframe window, beside a side
//! panel that tunes, labels and replays the pick. The viewer is fed in-process (a
//! `CallbackSink` forwarding each message into the channel given to
//! `re_viewer::App::add_log_receiver`; no network port), so every change in the panel shows
//! at once. The state and its actions are [`workbench`] (no window needed: built with the
//! `record` feature); the window ([`run`]) and the panel's widgets need the `viewer` feature.

#[cfg(feature = "viewer")]
mod panel;
#[cfg(feature = "viewer")]
mod window;
pub mod workbench;

#[cfg(feature = "viewer")]
pub use window::{AppError, ViewOptions, default_sessions_folder, run};
