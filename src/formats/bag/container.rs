//! Which container a bag is and how its messages are walked: a ROS 2 bag folder (its
//! `metadata.yaml` lists its `.mcap` or `.db3` files, split files in order), a lone `.mcap`,
//! a lone `.db3`, or a ROS 1 `.bag`. [`super::index`] walks them all the same way.

use super::{ros1, sqlite};
use crate::formats::{FileError, read_text, refuse_special_file};
use std::path::{Path, PathBuf};

/// A bag file's container.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    Mcap,
    Sqlite,
    Ros1,
}

impl Container {
    pub fn as_str(self) -> &'static str {
        match self {
            Container::Mcap => "mcap",
            Container::Sqlite => "sqlite3",
            Container::Ros1 => "ros1",
        }
    }

    /// The container of a file, by its first bytes, else by its extension.
    pub fn detect(path: &Path, first_bytes: &[u8]) -> Option<Container> {
        if first_bytes.starts_with(super::MCAP_MAGIC) {
            return Some(Container::Mcap);
        }
        if first_bytes.starts_with(ros1::ROS1_MAGIC) {
            return Some(Container::Ros1);
        }
        if first_bytes.starts_with(sqlite::SQLITE_MAGIC) {
            return Some(Container::Sqlite);
        }
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "mcap" => Some(Container::Mcap),
            "db3" => Some(Container::Sqlite),
            "bag" => Some(Container::Ros1),
            _ => None,
        }
    }
}

/// One file of a bag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagPart {
    pub path: PathBuf,
    pub container: Container,
}

/// The first bytes of a file (for its magic), empty when it cannot be read or is no regular
/// file (a FIFO would block the open).
fn first_bytes(path: &Path) -> Vec<u8> {
    use std::io::Read;
    let mut bytes = Vec::with_capacity(16);
    if !std::fs::metadata(path).is_ok_and(|metadata| metadata.is_file()) {
        return bytes;
    }
    if let Ok(file) = std::fs::File::open(path) {
        let _ = file.take(16).read_to_end(&mut bytes);
    }
    bytes
}

/// The files of the bag at `path`, or `None` when `path` is no bag (a PCD or PLY file, a
/// session folder).
pub fn bag_parts(path: &Path) -> Result<Option<Vec<BagPart>>, FileError> {
    if path.is_dir() {
        let metadata = path.join("metadata.yaml");
        if !metadata.is_file() {
            return Ok(None);
        }
        let text = read_text(&metadata, 4 * 1024 * 1024)?;
        let listed = relative_file_paths(&text);
        let names: Vec<String> = if listed.is_empty() {
            // A folder whose metadata lists no files: its bag files by name.
            let mut names: Vec<String> = std::fs::read_dir(path)
                .map_err(|error| FileError::io(path, "cannot list", error))?
                .filter_map(|entry| entry.ok())
                .map(|entry| entry.file_name().to_string_lossy().into_owned())
                .filter(|name| name.ends_with(".mcap") || name.ends_with(".db3"))
                .collect();
            names.sort();
            names
        } else {
            listed
        };
        if names.is_empty() {
            return Err(FileError::missing(
                &metadata,
                "lists no bag files (relative_file_paths) and the folder holds no .mcap or .db3",
            ));
        }
        let mut parts: Vec<BagPart> = Vec::with_capacity(names.len().min(1024));
        let mut seen = std::collections::BTreeSet::new();
        for name in names {
            let relative = Path::new(&name);
            if relative.is_absolute()
                || relative
                    .components()
                    .any(|c| matches!(c, std::path::Component::ParentDir))
            {
                return Err(FileError::malformed(
                    &metadata,
                    format!("`{name}` is not a file inside the bag folder"),
                ));
            }
            let part = path.join(relative);
            refuse_special_file(&part)?;
            let container = Container::detect(&part, &first_bytes(&part))
                .filter(|c| *c != Container::Ros1)
                .ok_or_else(|| {
                    FileError::unsupported(
                        &part,
                        "listed in metadata.yaml but not an MCAP or sqlite3 file",
                    )
                })?;
            // The same file twice would be walked (and its frames counted) twice.
            if !seen.insert(part.clone()) {
                return Err(FileError::malformed(
                    &metadata,
                    format!("lists `{name}` more than once"),
                ));
            }
            parts.push(BagPart {
                path: part,
                container,
            });
        }
        return Ok(Some(parts));
    }
    refuse_special_file(path)?;
    let container = Container::detect(path, &first_bytes(path));
    Ok(container.map(|container| {
        vec![BagPart {
            path: path.to_owned(),
            container,
        }]
    }))
}

/// The items of `relative_file_paths:` in a rosbag2 `metadata.yaml` (a block list).
fn relative_file_paths(text: &str) -> Vec<String> {
    let mut lines = text
        .lines()
        .skip_while(|line| line.trim() != "relative_file_paths:");
    lines.next();
    lines
        .map(str::trim)
        .take_while(|line| line.starts_with("- "))
        .map(|line| {
            line[2..]
                .trim()
                .trim_matches(|c| c == '"' || c == '\'')
                .to_owned()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_lists_split_files_in_order() {
        let text = "rosbag2_bagfile_information:\n  relative_file_paths:\n  - bag_0.mcap\n  - \
                    'bag_1.mcap'\n  starting_time:\n    nanoseconds_since_epoch: 1\n";
        assert_eq!(relative_file_paths(text), ["bag_0.mcap", "bag_1.mcap"]);
        assert!(relative_file_paths("version: 9\n").is_empty());
    }
}
