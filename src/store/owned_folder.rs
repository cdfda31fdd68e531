//! A folder that a generating command (`synth --out`) writes, and may write again: a manifest
//! beside its files notes each one it wrote (relative name, length, CRC-32), so a later run
//! tells its own untouched files from anything someone else wrote or changed since. It never
//! deletes or replaces a file it did not write; without `force` it refuses a folder that holds
//! anything but its own unchanged files; with `force` it replaces its own files (changed or
//! not) and keeps everything else, refusing still when one of its names is taken by another's
//! file.

use crate::formats::FileError;
use crate::formats::atomic::write_atomically;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The manifest's name in the folder.
pub const MANIFEST: &str = ".pushdrag-written.json";
/// How many entries a folder may hold for the walk that looks for other people's files.
const MOST_ENTRIES: usize = 100_000;
/// How deep that walk goes.
const MOST_DEPTH: usize = 8;
/// The largest manifest read.
const MANIFEST_LIMIT: u64 = 4 * 1024 * 1024;

/// What the manifest says of one file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Written {
    bytes: u64,
    crc32: u32,
}

#[derive(Debug, Default, Serialize, Deserialize)]
struct Manifest {
    written_by: String,
    files: BTreeMap<String, Written>,
}

/// A folder claimed for writing: what was there has been checked, and this run's own earlier
/// files cleared away.
#[derive(Debug)]
pub struct OwnedFolder {
    folder: PathBuf,
    command: String,
    written: BTreeMap<String, Written>,
}

/// Who wrote a file that is in the folder now.
#[derive(Debug, PartialEq, Eq)]
enum Ownership {
    /// Written by the command and unchanged since.
    OwnUnchanged,
    /// Written by the command, changed since (labelled, edited).
    OwnChanged,
    /// Not in the manifest: someone else's.
    Foreign,
}

impl OwnedFolder {
    /// Claims `folder` for `command` (named in errors and the manifest), which will write
    /// the files named `to_write` (relative, `/`-separated). Creates the folder when it is
    /// missing. Refuses, writing and deleting nothing, when the folder holds a file the
    /// command did not write (or changed since, unless `force`), or when `force` is given
    /// and one of `to_write` is another's file. Then removes the command's own earlier files,
    /// and the folders they leave empty.
    pub fn claim(
        folder: &Path,
        command: &str,
        to_write: &[&str],
        force: bool,
    ) -> Result<OwnedFolder, FileError> {
        let claimed = OwnedFolder {
            folder: folder.to_owned(),
            command: command.to_owned(),
            written: BTreeMap::new(),
        };
        match std::fs::symlink_metadata(folder) {
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
                std::fs::create_dir_all(folder)
                    .map_err(|error| FileError::io(folder, "cannot create the folder", error))?;
                return Ok(claimed);
            }
            Err(error) => return Err(FileError::io(folder, "cannot open", error)),
            Ok(metadata) if !metadata.is_dir() => {
                return Err(FileError::unsupported(folder, "is not a folder"));
            }
            Ok(_) => {}
        }
        let manifest = read_manifest(folder);
        let present = entries_of(folder)?;
        let mut foreign = Vec::new();
        let mut changed = Vec::new();
        for name in &present {
            match ownership(folder, name, &manifest) {
                Ownership::OwnUnchanged => {}
                Ownership::OwnChanged => changed.push(name.as_str()),
                Ownership::Foreign => foreign.push(name.as_str()),
            }
        }
        if force {
            let taken: Vec<&str> = foreign
                .iter()
                .copied()
                .filter(|name| to_write.contains(name))
                .collect();
            if !taken.is_empty() {
                return Err(FileError::conflict(
                    folder,
                    format!(
                        "{} not written by `{command}`: --force replaces only its own files, \
                         so nothing was written",
                        named(&taken)
                    ),
                ));
            }
        } else if !foreign.is_empty() || !changed.is_empty() {
            let mut reasons = Vec::new();
            if !foreign.is_empty() {
                reasons.push(format!("{} not written by `{command}`", named(&foreign)));
            }
            if !changed.is_empty() {
                reasons.push(format!(
                    "{} changed since `{command}` wrote it",
                    named(&changed)
                ));
            }
            return Err(FileError::conflict(
                folder,
                format!(
                    "holds {}: nothing was written (give a new or empty folder, or --force to \
                     replace only `{command}`'s own files)",
                    reasons.join(" and ")
                ),
            ));
        }
        for name in present
            .iter()
            .filter(|name| manifest.files.contains_key(name.as_str()))
        {
            let path = folder.join(name);
            std::fs::remove_file(&path)
                .map_err(|error| FileError::io(&path, "cannot replace", error))?;
            remove_empty_parents(folder, name);
        }
        Ok(claimed)
    }

    /// The folder.
    pub fn folder(&self) -> &Path {
        &self.folder
    }

    /// The path of `name` in the folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.folder.join(name)
    }

    /// Notes that the command wrote `name` (now complete on disk).
    pub fn wrote(&mut self, name: &str) -> Result<(), FileError> {
        let path = self.folder.join(name);
        let written =
            stamp_of(&path).map_err(|error| FileError::io(&path, "cannot read back", error))?;
        self.written.insert(name.to_owned(), written);
        Ok(())
    }

    /// Writes the manifest of what this run wrote.
    pub fn finish(self) -> Result<(), FileError> {
        let manifest = Manifest {
            written_by: self.command,
            files: self.written,
        };
        let mut text = serde_json::to_string_pretty(&manifest).unwrap_or_default();
        text.push('\n');
        write_atomically(&self.folder.join(MANIFEST), text.as_bytes())
    }
}

/// `a, b and 3 more`, in backticks, for an error line.
fn named(names: &[&str]) -> String {
    let shown: Vec<String> = names.iter().take(3).map(|n| format!("`{n}`")).collect();
    match names.len() {
        0 => String::new(),
        1 => shown.join(""),
        2 | 3 => shown.join(", "),
        more => format!("{} and {} more", shown.join(", "), more - 3),
    }
}

/// The manifest of the folder; an unreadable or damaged one owns nothing.
fn read_manifest(folder: &Path) -> Manifest {
    let path = folder.join(MANIFEST);
    crate::formats::read_text(&path, MANIFEST_LIMIT)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok())
        .unwrap_or_default()
}

fn ownership(folder: &Path, name: &str, manifest: &Manifest) -> Ownership {
    let Some(recorded) = manifest.files.get(name) else {
        return Ownership::Foreign;
    };
    match stamp_of(&folder.join(name)) {
        Ok(now) if now == *recorded => Ownership::OwnUnchanged,
        _ => Ownership::OwnChanged,
    }
}

/// The length and CRC-32 of a file.
fn stamp_of(path: &Path) -> std::io::Result<Written> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = crc32fast::Hasher::new();
    let mut buffer = vec![0_u8; 256 * 1024];
    let mut bytes = 0_u64;
    loop {
        let read = file.read(&mut buffer)?;
        if read == 0 {
            break;
        }
        bytes += read as u64;
        hasher.update(buffer.get(..read).unwrap_or_default());
    }
    Ok(Written {
        bytes,
        crc32: hasher.finalize(),
    })
}

/// Every entry under `folder` but the manifest, relative and `/`-separated: files, links and
/// anything else that is not a folder (an empty folder counts as an entry of its own, so a
/// folder someone made is not taken for nothing).
fn entries_of(folder: &Path) -> Result<Vec<String>, FileError> {
    let mut entries = Vec::new();
    let mut pending = vec![(folder.to_owned(), String::new(), 0_usize)];
    while let Some((path, prefix, depth)) = pending.pop() {
        let listing =
            std::fs::read_dir(&path).map_err(|error| FileError::io(&path, "cannot list", error))?;
        let mut empty = true;
        for entry in listing {
            empty = false;
            let entry = entry.map_err(|error| FileError::io(&path, "cannot list", error))?;
            let name = format!("{prefix}{}", entry.file_name().to_string_lossy());
            if name == MANIFEST {
                continue;
            }
            let is_folder = entry.file_type().is_ok_and(|kind| kind.is_dir());
            if is_folder && depth < MOST_DEPTH {
                pending.push((entry.path(), format!("{name}/"), depth + 1));
            } else {
                entries.push(name);
            }
            if entries.len() + pending.len() > MOST_ENTRIES {
                return Err(FileError::over_budget(
                    folder,
                    format!("holds more than {MOST_ENTRIES} entries: nothing was written"),
                ));
            }
        }
        if empty && !prefix.is_empty() {
            entries.push(prefix);
        }
    }
    entries.sort();
    Ok(entries)
}

/// Removes the folders between `folder` and `name` that removing `name` left empty.
fn remove_empty_parents(folder: &Path, name: &str) {
    let mut parent = Path::new(name).parent();
    while let Some(relative) = parent.filter(|p| !p.as_os_str().is_empty()) {
        if std::fs::remove_dir(folder.join(relative)).is_err() {
            break;
        }
        parent = relative.parent();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scratch::Scratch;

    fn write(folder: &Path, name: &str, text: &str) {
        let path = folder.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("folder");
        }
        std::fs::write(path, text).expect("write");
    }

    fn run(folder: &Path, names: &[&str], force: bool) -> Result<(), FileError> {
        let mut claimed = OwnedFolder::claim(folder, "synth", names, force)?;
        for name in names {
            write(folder, name, &format!("new {name}"));
            claimed.wrote(name)?;
        }
        claimed.finish()
    }

    #[test]
    fn a_rerun_replaces_its_own_unchanged_files_and_drops_those_it_no_longer_writes() {
        let scratch = Scratch::new("owned-rerun");
        let folder = scratch.join("s");
        run(&folder, &["session.toml", "bag/bag_0.mcap"], false).expect("first");
        run(&folder, &["session.toml", "bag/bag_0.db3"], false).expect("second");
        assert!(folder.join("bag/bag_0.db3").exists());
        assert!(!folder.join("bag/bag_0.mcap").exists());
    }

    #[test]
    fn a_changed_or_foreign_file_is_refused_and_force_keeps_foreign_files() {
        let scratch = Scratch::new("owned-foreign");
        let folder = scratch.join("s");
        run(&folder, &["session.toml", "bag/x"], false).expect("first");
        write(&folder, "session.toml", "labelled");
        write(&folder, "notes.txt", "mine");
        let error = run(&folder, &["session.toml"], false).expect_err("refused");
        assert!(error.message.contains("`notes.txt` not written"), "{error}");
        assert!(error.message.contains("`session.toml` changed"), "{error}");
        assert_eq!(
            std::fs::read_to_string(folder.join("session.toml")).expect("kept"),
            "labelled"
        );
        assert!(folder.join("bag/x").exists(), "nothing removed on refusal");
        run(&folder, &["session.toml"], true).expect("forced");
        assert_eq!(
            std::fs::read_to_string(folder.join("notes.txt")).expect("kept"),
            "mine"
        );
        assert!(!folder.join("bag").exists(), "its own bag folder is gone");
    }

    #[test]
    fn force_never_replaces_a_file_it_did_not_write() {
        let scratch = Scratch::new("owned-force");
        let folder = scratch.join("s");
        write(&folder, "session.toml", "someone's");
        let error = run(&folder, &["session.toml"], true).expect_err("refused");
        assert!(error.message.contains("--force replaces only"), "{error}");
        assert_eq!(
            std::fs::read_to_string(folder.join("session.toml")).expect("kept"),
            "someone's"
        );
    }

    #[test]
    fn an_empty_folder_someone_made_counts_as_theirs() {
        let scratch = Scratch::new("owned-empty-sub");
        let folder = scratch.join("s");
        std::fs::create_dir_all(folder.join("keep")).expect("folder");
        let error = run(&folder, &["a"], false).expect_err("refused");
        assert!(error.message.contains("`keep/`"), "{error}");
    }
}
