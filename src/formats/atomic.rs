//! Replacing a file atomically: the new bytes go to a temporary file beside it (a name no other
//! thread or process uses), which is synced, given the old file's permissions and renamed over
//! it; then the folder is synced so the rename itself survives a power cut. A failure at any
//! step leaves the old file as it was. A temporary file left by a writer killed midway is never
//! read as the file; [`remove_stale_temporaries`] removes those of processes that are gone.

use super::FileError;
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Tells apart the temporary files of one process's threads.
static NEXT_TEMPORARY: AtomicU64 = AtomicU64::new(0);

/// A fresh temporary path beside `path` (same folder, so the rename stays on one file
/// system): `.NAME.PID.N.tmp`, unique per process and call.
pub fn temporary_beside(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".to_owned());
    let n = NEXT_TEMPORARY.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// Replaces `path` with `bytes` atomically.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    write_atomically_with(path, bytes, |file, bytes| {
        use std::io::Write;
        file.write_all(bytes)
    })
}

/// [`write_atomically`] with the writing step given, so tests can make it fail midway.
pub fn write_atomically_with(
    path: &Path,
    bytes: &[u8],
    write: impl FnOnce(&mut File, &[u8]) -> std::io::Result<()>,
) -> Result<(), FileError> {
    let temporary = temporary_beside(path);
    let written = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temporary)
        .and_then(|mut file| write(&mut file, bytes));
    if let Err(error) = written {
        std::fs::remove_file(&temporary).ok();
        return Err(FileError::io(path, "cannot save", error));
    }
    commit(&temporary, path)
}

/// Puts a complete temporary file (see [`temporary_beside`]) in the place of `path`: synced,
/// with `path`'s permissions when it exists, renamed, the folder synced. The temporary file
/// is removed when this fails.
pub fn commit(temporary: &Path, path: &Path) -> Result<(), FileError> {
    let result = (|| -> std::io::Result<()> {
        let file = OpenOptions::new().write(true).open(temporary)?;
        file.sync_all()?;
        if let Ok(old) = std::fs::metadata(path) {
            file.set_permissions(old.permissions())?;
        }
        drop(file);
        pause_before_rename_for_tests();
        std::fs::rename(temporary, path)?;
        sync_folder_of(path)
    })();
    result.map_err(|error| {
        std::fs::remove_file(temporary).ok();
        FileError::io(path, "cannot save", error)
    })
}

/// The environment variable that makes a debug build wait this many milliseconds between a
/// complete temporary file and its rename (so a test can kill a writer mid-write for sure).
/// Release builds ignore it.
pub const PAUSE_BEFORE_RENAME_FOR_TESTS: &str = "PUSHDRAG_TEST_PAUSE_BEFORE_RENAME_MS";

fn pause_before_rename_for_tests() {
    #[cfg(debug_assertions)]
    if let Some(millis) = std::env::var(PAUSE_BEFORE_RENAME_FOR_TESTS)
        .ok()
        .and_then(|text| text.parse::<u64>().ok())
    {
        std::thread::sleep(std::time::Duration::from_millis(millis.min(60_000)));
    }
}

/// The process id in a temporary name of `path` (`.NAME.PID.N.tmp`), when it is one.
fn writer_of_temporary(path: &Path, candidate: &str) -> Option<u32> {
    let name = path.file_name()?.to_string_lossy().into_owned();
    let middle = candidate
        .strip_prefix(&format!(".{name}."))?
        .strip_suffix(".tmp")?;
    let (pid, number) = middle.split_once('.')?;
    number.parse::<u64>().ok()?;
    pid.parse::<u32>().ok()
}

/// Whether a process may still be writing (where that cannot be told: yes).
fn may_be_running(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// Removes the temporary files beside `path` (see [`temporary_beside`]) whose writer is gone
/// (killed between writing and renaming); returns how many. Only names of that exact form
/// are touched, never another file.
pub fn remove_stale_temporaries(path: &Path) -> usize {
    let folder = match path.parent() {
        Some(folder) if !folder.as_os_str().is_empty() => folder,
        _ => Path::new("."),
    };
    let Ok(listing) = std::fs::read_dir(folder) else {
        return 0;
    };
    let mut removed = 0;
    for entry in listing.filter_map(Result::ok) {
        let candidate = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = writer_of_temporary(path, &candidate)
            && !may_be_running(pid)
            && entry.file_type().is_ok_and(|t| t.is_file())
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// Syncs the folder that holds `path` (where its name lives).
fn sync_folder_of(path: &Path) -> std::io::Result<()> {
    let folder = match path.parent() {
        Some(folder) if !folder.as_os_str().is_empty() => folder,
        _ => Path::new("."),
    };
    File::open(folder)?.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scratch::Scratch;

    fn scratch(name: &str) -> Scratch {
        Scratch::new(&format!("atomic-{name}"))
    }

    fn temporaries(folder: &Path) -> Vec<PathBuf> {
        std::fs::read_dir(folder)
            .expect("listed")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "tmp"))
            .collect()
    }

    #[test]
    fn temporary_names_differ_between_threads() {
        let path = Path::new("/nowhere/session.toml");
        let names: Vec<PathBuf> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..8)
                .map(|_| scope.spawn(|| temporary_beside(path)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("joined"))
                .collect()
        });
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "{names:?}");
    }

    #[test]
    fn threads_writing_one_file_at_once_never_collide() {
        let folder = scratch("threads");
        let path = folder.join("session.toml");
        std::thread::scope(|scope| {
            for thread in 0..8 {
                let path = &path;
                scope.spawn(move || {
                    for round in 0..20 {
                        let text = format!("thread {thread} round {round}\n").repeat(200);
                        write_atomically(path, text.as_bytes()).expect("every write succeeds");
                    }
                });
            }
        });
        let text = std::fs::read_to_string(&path).expect("readable");
        let first = text.lines().next().expect("a line").to_owned();
        assert!(text.lines().all(|line| line == first), "one whole write");
        assert!(temporaries(&folder).is_empty(), "no temporary left");
    }

    #[cfg(unix)]
    #[test]
    fn the_file_keeps_its_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let folder = scratch("permissions");
        let path = folder.join("session.toml");
        std::fs::write(&path, "old").expect("written");
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).expect("chmod");
        write_atomically(&path, b"new").expect("saved");
        let mode = std::fs::metadata(&path)
            .expect("there")
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o640);
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "new");
        std::fs::remove_dir_all(&folder).ok();
    }

    #[test]
    fn only_temporaries_of_writers_that_are_gone_are_removed() {
        let folder = scratch("stale");
        let path = folder.join("session.toml");
        std::fs::write(&path, "kept").expect("written");
        // No process has a pid past the kernel's maximum (2^22).
        let gone = folder.join(".session.toml.4194305.0.tmp");
        let ours = temporary_beside(&path);
        let other_file = folder.join(".session.toml.notes.tmp");
        let other_session = folder.join(".other.toml.4194305.0.tmp");
        for file in [&gone, &ours, &other_file, &other_session] {
            std::fs::write(file, "partial").expect("written");
        }
        assert_eq!(remove_stale_temporaries(&path), 1);
        assert!(!gone.exists());
        for file in [&ours, &other_file, &other_session, &path] {
            assert!(file.exists(), "{} kept", file.display());
        }
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let folder = scratch("failed");
        let path = folder.join("session.toml");
        std::fs::write(&path, "old").expect("written");
        let result = write_atomically_with(&path, b"new", |file, bytes| {
            use std::io::Write;
            file.write_all(&bytes[..1])?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(result.expect_err("fails").to_string().contains("disk full"));
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "old");
        assert!(temporaries(&folder).is_empty());
        // A folder holding a session.toml would show up in an app opened on the temp folder.
        std::fs::remove_dir_all(&folder).ok();
    }
}
