//! Writing sessions safely, for the app and the `label` command alike: one writer at a time
//! (an advisory lock on a file beside `session.toml`), each write re-reads the file under the
//! lock and edits only what it changes (one target's outcome fields, the parameters, the
//! filter), keeping comments, unknown keys and other targets' labels; then the file is
//! replaced atomically. The lock is the operating system's (`File::try_lock`: `flock` on
//! Unix): a writer that is killed lets go of it at once, so a stale lock never blocks.

pub mod labels;
pub mod owned_folder;

use crate::formats::FileError;
use crate::formats::session::{SESSION_FILE, Session};
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long a writer waits for another to finish before giving up.
const LOCK_PATIENCE: Duration = Duration::from_secs(20);

/// The session file of a session folder, or the path itself when it names a
/// `session.toml`. Anything else is refused: a writer that read `other.toml` would save the
/// folder's `session.toml`, replacing a file it never read.
pub fn session_file_of(folder_or_file: &Path) -> Result<PathBuf, FileError> {
    if folder_or_file.is_dir() {
        return Ok(folder_or_file.join(SESSION_FILE));
    }
    if folder_or_file.file_name() == Some(std::ffi::OsStr::new(SESSION_FILE)) {
        return Ok(folder_or_file.to_owned());
    }
    Err(FileError::unsupported(
        folder_or_file,
        format!(
            "is not a session: give the session folder or its {SESSION_FILE}; nothing was \
             written"
        ),
    ))
}

/// The lock file beside a session file.
fn lock_path(session_file: &Path) -> PathBuf {
    let name = session_file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| SESSION_FILE.to_owned());
    session_file.with_file_name(format!(".{name}.lock"))
}

/// An exclusive hold on a session's lock file, released when dropped (or when the process
/// ends, however it ends).
pub struct SessionLock {
    _file: File,
}

impl SessionLock {
    /// Waits (at most [`LOCK_PATIENCE`]) until no other writer holds the session.
    pub fn acquire(session_file: &Path) -> Result<SessionLock, FileError> {
        SessionLock::acquire_unless(&AtomicBool::new(false), session_file)
    }

    /// [`SessionLock::acquire`], giving up as soon as `stop` is set (the app closing).
    pub fn acquire_unless(
        stop: &AtomicBool,
        session_file: &Path,
    ) -> Result<SessionLock, FileError> {
        let path = lock_path(session_file);
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(|e| FileError::io(session_file, "cannot lock for writing", e))?;
        let started = Instant::now();
        loop {
            // Looked at before each try, not only when the lock is taken: a writer that lets go
            // just after `stop` was set must not be followed by a save nobody waits for.
            if stop.load(Ordering::Relaxed) {
                return Err(FileError::conflict(
                    session_file,
                    "another writer holds the session: not saved",
                ));
            }
            match file.try_lock() {
                Ok(()) => return Ok(SessionLock { _file: file }),
                Err(TryLockError::WouldBlock) if started.elapsed() < LOCK_PATIENCE => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(TryLockError::WouldBlock) => {
                    return Err(FileError::conflict(
                        session_file,
                        format!(
                            "another writer has held the session for {} s; try again",
                            LOCK_PATIENCE.as_secs()
                        ),
                    ));
                }
                Err(TryLockError::Error(e)) => {
                    return Err(FileError::io(session_file, "cannot lock for writing", e));
                }
            }
        }
    }
}

/// Refuses a session file that is marked read-only (before anything is written).
fn check_writable(session_file: &Path) -> Result<(), FileError> {
    let metadata = std::fs::metadata(session_file)
        .map_err(|e| FileError::io(session_file, "cannot open", e))?;
    if metadata.permissions().readonly() {
        return Err(FileError::new(
            session_file,
            "is read-only: nothing was written",
        ));
    }
    Ok(())
}

/// Edits a session under its lock: the file is read as it is now, `edit` changes the
/// document, and the result replaces the file atomically (not at all when `edit` fails or
/// changes nothing). Returns the session as saved and what `edit` returned.
pub fn edit_session<T>(
    folder_or_file: &Path,
    edit: impl FnOnce(&mut Session) -> Result<T, FileError>,
) -> Result<(Session, T), FileError> {
    edit_session_unless(&AtomicBool::new(false), folder_or_file, edit)
}

/// [`edit_session`], giving up the wait for the lock as soon as `stop` is set. Under the
/// lock, temporary files left beside the session by writers that died midway are removed.
pub fn edit_session_unless<T>(
    stop: &AtomicBool,
    folder_or_file: &Path,
    edit: impl FnOnce(&mut Session) -> Result<T, FileError>,
) -> Result<(Session, T), FileError> {
    let session_file = session_file_of(folder_or_file)?;
    check_writable(&session_file)?;
    let _lock = SessionLock::acquire_unless(stop, &session_file)?;
    crate::formats::atomic::remove_stale_temporaries(&session_file);
    let mut session = Session::load(&session_file)?;
    let before = session.to_toml_string();
    let result = edit(&mut session)?;
    if session.to_toml_string() != before {
        session.save()?;
    }
    Ok((session, result))
}

/// The time now in UTC, RFC 3339 to the second (`2026-12-16T06:07:48Z`), as labels carry it.
pub fn now_rfc3339() -> String {
    jiff::Timestamp::now()
        .strftime("%Y-%m-%dT%H:%M:%SZ")
        .to_string()
}

/// Who is labelling: `$USER` (or `$LOGNAME`), else `pushdrag`.
pub fn current_user() -> String {
    ["USER", "LOGNAME"]
        .iter()
        .find_map(|key| std::env::var(key).ok().filter(|v| !v.is_empty()))
        .unwrap_or_else(|| "pushdrag".to_owned())
}
