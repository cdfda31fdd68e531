//! The session list: which entries a path opens (a session, every session under a folder, a
//! cloud file), their outcome badges, and moving through them.

pub use super::entry::{Entry, EntryKind};
use super::workbench::Workbench;
use crate::formats::FileError;
use crate::formats::session::Session;
use crate::input::InputKind;
use std::path::{Path, PathBuf};

/// Whether a folder holds a session.
pub(super) fn is_session_folder(path: &Path) -> bool {
    path.is_dir() && InputKind::detect(path).is_ok_and(|kind| kind.is_session())
}

/// Whether a folder is a ROS 2 bag (its `metadata.yaml`) rather than a folder of sessions.
pub(super) fn is_bag_folder(path: &Path) -> bool {
    path.is_dir()
        && !matches!(
            InputKind::detect(path),
            Ok(InputKind::Session { .. } | InputKind::Folder)
        )
}

/// The entries a path opens: a session, every session under a folder, or a cloud file or
/// bag (a ROS 2 bag folder is one entry, not a folder of sessions).
pub fn entries_of(path: &Path) -> Result<Vec<Entry>, FileError> {
    if path.is_file()
        && let Ok(InputKind::Session { folder }) = InputKind::detect(path)
    {
        return entries_of(&folder);
    }
    if path.is_dir() && !is_bag_folder(path) {
        if is_session_folder(path) {
            let session = Session::load(path)?;
            return Ok(vec![Entry::new(
                path.to_path_buf(),
                session.name.clone(),
                EntryKind::Session,
                Some(&session),
            )]);
        }
        let listing = std::fs::read_dir(path)
            .map_err(|e| FileError::new(path, format!("cannot list the folder: {e}")))?;
        let mut folders: Vec<PathBuf> = listing
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.is_dir() && is_session_folder(p))
            .collect();
        folders.sort();
        let mut entries = Vec::new();
        for folder in folders {
            // A broken session is listed with its name only; opening it says what is wrong.
            let entry = match Session::load(&folder) {
                Ok(session) => Entry::new(
                    folder,
                    session.name.clone(),
                    EntryKind::Session,
                    Some(&session),
                ),
                Err(error) => Entry {
                    problem: Some(error.to_string()),
                    ..Entry::new(
                        folder.clone(),
                        folder_name(&folder),
                        EntryKind::Session,
                        None,
                    )
                },
            };
            entries.push(entry);
        }
        if entries.is_empty() {
            return Err(FileError::new(
                path,
                "no session.toml in this folder or the folders in it",
            ));
        }
        return Ok(entries);
    }
    if path.is_file() || is_bag_folder(path) {
        // A recording reopens as its session (its labels kept in a folder beside it).
        let recording = crate::input::kind::is_recording(path);
        return Ok(vec![Entry::new(
            path.to_path_buf(),
            folder_name(path),
            if recording {
                EntryKind::Session
            } else {
                EntryKind::Cloud
            },
            None,
        )]);
    }
    Err(FileError::new(path, "no such file or folder"))
}

pub(super) fn folder_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

impl Workbench {
    /// Opens a session, a folder of sessions or a cloud file (dropped, chosen in the dialog,
    /// or given on the command line) and starts loading its first entry. A path that cannot
    /// be opened leaves everything as it was and says why.
    /// A session folder among others is opened with its siblings listed (next and previous
    /// walk through them).
    pub fn open_path(&mut self, path: &Path) {
        let folder = match InputKind::detect(path) {
            Ok(InputKind::Session { folder }) => folder,
            _ => path.to_owned(),
        };
        let folder = folder.as_path();
        let siblings = is_session_folder(folder)
            .then(|| folder.canonicalize().ok())
            .flatten()
            .and_then(|folder| {
                let entries = entries_of(folder.parent()?).ok()?;
                let index = entries
                    .iter()
                    .position(|e| e.path.canonicalize().ok().as_ref() == Some(&folder))?;
                Some((entries, index))
            });
        let opened = match siblings {
            Some(found) => Ok(found),
            None => entries_of(path).map(|entries| (entries, 0)),
        };
        match opened {
            Ok((entries, index)) => {
                self.entries = entries;
                self.current = None;
                self.select(index);
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Opens what was dropped on the window (or chosen in a dialog): a folder replaces the
    /// session list; a file joins it and is selected. The current view stays until the new
    /// one is ready, and stays for good when it cannot be opened.
    pub fn open_dropped(&mut self, path: &Path) {
        let is_session_file = InputKind::detect(path).is_ok_and(|kind| kind.is_session());
        let is_folder_of_sessions = path.is_dir() && !is_bag_folder(path);
        if is_folder_of_sessions || is_session_file && self.entries.is_empty() {
            self.open_path(path);
            return;
        }
        match entries_of(path) {
            Ok(entries) => {
                for entry in entries {
                    let index = match self.entries.iter().position(|e| e.path == entry.path) {
                        Some(index) => index,
                        None => {
                            self.entries.push(entry);
                            self.entries.len() - 1
                        }
                    };
                    self.select(index);
                }
            }
            Err(error) => self.error(format!("error: {error}")),
        }
    }

    /// Starts loading entry `index` on a background thread (the current view stays until the
    /// new one is ready).
    pub fn select(&mut self, index: usize) {
        let Some(entry) = self.entries.get(index).cloned() else {
            return;
        };
        self.flush_outcome();
        self.current = Some(index);
        self.pending_target = None;
        self.start_load(index, entry, None);
    }

    /// The next entry of the list as shown (sorted and filtered), from the current one.
    pub fn next(&mut self) {
        if let Some(index) = self.neighbour_entry(true) {
            self.select(index);
        }
    }

    /// The previous entry of the list as shown.
    pub fn previous(&mut self) {
        if let Some(index) = self.neighbour_entry(false) {
            self.select(index);
        }
    }
}
