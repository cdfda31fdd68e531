//! What kind of input a path names, decided in this one place for the command line, the
//! recorder, the app and the research tools: a session (its folder or its `session.toml`), a
//! pushdrag recording (`.rrd`), a robot's bag (a rosbag2 folder with `metadata.yaml`, or a
//! lone MCAP, sqlite3 or ROS 1 file, by its first bytes, else its extension), another folder
//! (maybe one of sessions) or else a cloud file (PCD or PLY, read by its content).

use crate::formats::FileError;
use crate::formats::bag::container::{BagPart, bag_parts};
use crate::formats::session::SESSION_FILE;
use std::path::{Path, PathBuf};

/// What a path holds, as far as opening it goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// A session: `folder` holds its `session.toml` (the path named the folder or the file).
    Session { folder: PathBuf },
    /// A Rerun recording made by `pushdrag record` (`.rrd`), reopened as its session.
    Recording,
    /// A robot's bag and the files it is stored in, in order.
    Bag(Vec<BagPart>),
    /// A folder that is neither a session nor a bag (a folder of sessions, maybe).
    Folder,
    /// Anything else: a cloud file, PCD or PLY, whose reader says what is wrong with it.
    CloudFile,
}

impl InputKind {
    /// The kind of input at `path`. Only a bag is looked into (its `metadata.yaml`, its
    /// files' first bytes); the error says what is wrong with a bag that is broken.
    pub fn detect(path: &Path) -> Result<InputKind, FileError> {
        if let Some(folder) = session_folder(path) {
            return Ok(InputKind::Session { folder });
        }
        if is_recording(path) {
            return Ok(InputKind::Recording);
        }
        Self::detect_cloud(path)
    }

    /// The kind of a session's cloud (the path its `[cloud]` names): a bag, a recording (the
    /// labels folder of a reopened recording), else a cloud file. A session never holds a
    /// session: a folder without `metadata.yaml` is a [`InputKind::Folder`] there too.
    pub fn detect_cloud(path: &Path) -> Result<InputKind, FileError> {
        if let Some(parts) = bag_parts(path)? {
            return Ok(InputKind::Bag(parts));
        }
        if is_recording(path) {
            return Ok(InputKind::Recording);
        }
        if path.is_dir() {
            return Ok(InputKind::Folder);
        }
        Ok(InputKind::CloudFile)
    }

    /// Whether the input is a session folder (or its file).
    pub fn is_session(&self) -> bool {
        matches!(self, InputKind::Session { .. })
    }
}

/// The folder of the session `path` names (the folder holding `session.toml`, or that file).
fn session_folder(path: &Path) -> Option<PathBuf> {
    if path.is_dir() && path.join(SESSION_FILE).is_file() {
        return Some(path.to_owned());
    }
    if path.file_name().is_some_and(|name| name == SESSION_FILE) {
        let folder = path.parent().filter(|p| !p.as_os_str().is_empty());
        return Some(folder.unwrap_or(Path::new(".")).to_owned());
    }
    None
}

/// Whether `path` names a Rerun recording (`.rrd`).
pub fn is_recording(path: &Path) -> bool {
    path.extension()
        .is_some_and(|extension| extension.eq_ignore_ascii_case("rrd"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::bag::container::Container;

    #[test]
    fn each_kind_is_told_apart() {
        let scratch = crate::test_scratch::Scratch::new("input-kind");
        let session = scratch.join("session");
        std::fs::create_dir_all(&session).expect("folder");
        std::fs::write(session.join(SESSION_FILE), "name = \"s\"\n").expect("written");
        let folder = InputKind::Session {
            folder: session.clone(),
        };
        assert_eq!(InputKind::detect(&session).expect("detected"), folder);
        let file = session.join(SESSION_FILE);
        assert_eq!(InputKind::detect(&file).expect("detected"), folder);
        assert_eq!(
            InputKind::detect(&scratch).expect("detected"),
            InputKind::Folder
        );
        let recording = scratch.join("bug.RRD");
        assert_eq!(
            InputKind::detect(&recording).expect("detected"),
            InputKind::Recording
        );
        let mcap = scratch.join("frames.bin");
        std::fs::write(&mcap, b"\x89MCAP0\r\n").expect("written");
        let InputKind::Bag(parts) = InputKind::detect(&mcap).expect("detected") else {
            panic!("an MCAP by its magic");
        };
        assert_eq!(parts[0].container, Container::Mcap);
        let cloud = scratch.join("cloud.pcd");
        std::fs::write(&cloud, b"# .PCD v0.7\n").expect("written");
        assert_eq!(
            InputKind::detect(&cloud).expect("detected"),
            InputKind::CloudFile
        );
        // A session's cloud that names a session folder is a folder (refused as no cloud).
        assert_eq!(
            InputKind::detect_cloud(&session).expect("detected"),
            InputKind::Folder
        );
    }
}
