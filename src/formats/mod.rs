//! Files, read and written: point clouds ([`pcd`], [`ply`]), bags ([`bag`]: ROS 2 folders,
//! MCAP, sqlite3, ROS 1; point clouds or depth images, TF, camera_info, detections), sessions
//! ([`session`]), what a recording carries to be reopened ([`recorded`]) and the occupancy
//! JSON of the `plan` contract ([`occupancy`]). A cloud file is read whole (within a limit);
//! a bag is opened by an index of where its messages are, its frames read from the file by
//! position when asked for, within a [`budget`] per file. No reader allocates more than the
//! bytes present can justify; every failure is one line naming the file and the place.
//! Files are replaced atomically ([`atomic`]).

pub mod atomic;
pub mod bag;
pub mod budget;
pub mod lzf;
pub mod occupancy;
pub mod pcd;
pub mod ply;
mod positional;
pub mod recorded;
pub mod scalar;
pub mod session;

use std::fmt;
use std::path::{Path, PathBuf};

/// A file that cannot be used: which one, and what is wrong with it, in one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct FileError {
    pub path: PathBuf,
    pub message: String,
    pub kind: FileErrorKind,
}

/// What kind of failure a [`FileError`] is, for the callers that handle one kind apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FileErrorKind {
    /// The file (or this frame of it) cannot be used.
    #[default]
    Unusable,
    /// One frame holds no finite point to plan on (a covered lens, a blind frame): the frame
    /// is refused, while a reader of the whole file may step over it.
    NothingToPlanOn,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let one_line = self.message.replace('\n', " ");
        write!(f, "{}: {one_line}", self.path.display())
    }
}

impl FileError {
    pub fn new(path: &Path, message: impl Into<String>) -> FileError {
        FileError {
            path: path.to_owned(),
            message: message.into(),
            kind: FileErrorKind::Unusable,
        }
    }

    /// The same error, of `kind`.
    pub fn of_kind(self, kind: FileErrorKind) -> FileError {
        FileError { kind, ..self }
    }
}

/// Refuses what is neither a regular file nor missing (a FIFO, a device, a socket) before it
/// is opened: opening a FIFO waits for a writer that may never come, and a device such as
/// `/dev/zero` never ends. A folder is left to the caller (some take folders). Links are
/// followed, so a bag part linked to a device is refused too.
pub fn refuse_special_file(path: &Path) -> Result<(), FileError> {
    match std::fs::metadata(path) {
        Ok(metadata) if !metadata.is_file() && !metadata.is_dir() => Err(FileError::new(
            path,
            "is not a regular file (a FIFO, a device or a socket): nothing was read",
        )),
        _ => Ok(()),
    }
}

/// Reads a whole text file of at most `limit` bytes, refusing larger ones before reading.
pub fn read_text(path: &Path, limit: u64) -> Result<String, FileError> {
    use std::io::Read;
    refuse_special_file(path)?;
    let file = std::fs::File::open(path)
        .map_err(|error| FileError::new(path, format!("cannot open: {error}")))?;
    let mut text = String::new();
    let read = file
        .take(limit + 1)
        .read_to_string(&mut text)
        .map_err(|error| FileError::new(path, format!("cannot read: {error}")))?;
    if read as u64 > limit {
        return Err(FileError::new(
            path,
            format!("larger than the {limit}-byte limit for this kind of file"),
        ));
    }
    Ok(text)
}

/// What is wrong inside a file, with the header line when there is one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct FormatError {
    pub line: Option<usize>,
    pub message: String,
}

impl FormatError {
    pub fn new(message: impl Into<String>) -> FormatError {
        FormatError {
            line: None,
            message: message.into(),
        }
    }

    pub fn at_line(line: usize, message: impl Into<String>) -> FormatError {
        FormatError {
            line: Some(line),
            message: message.into(),
        }
    }

    /// The same error attached to a file.
    pub fn in_file(self, path: &Path) -> FileError {
        FileError::new(path, self.to_string())
    }
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

/// Text headers (PCD, PLY) must end within this many bytes.
const HEADER_LIMIT: usize = 64 * 1024;

/// One line of a text header that precedes binary data, trimmed.
pub(crate) struct HeaderLine {
    pub number: usize,
    pub text: String,
    /// Offset just past the line's newline.
    pub end: usize,
}

/// The header line that starts at `position` (the previous one was number `previous`), or
/// an error saying the header lacks `terminator` when the bytes run out or pass 64 KiB.
pub(crate) fn next_header_line(
    bytes: &[u8],
    position: usize,
    previous: usize,
    terminator: &str,
) -> Result<HeaderLine, FormatError> {
    if position >= bytes.len() {
        return Err(FormatError::new(if bytes.is_empty() {
            "empty file".to_owned()
        } else {
            format!("the header ends after line {previous} without {terminator}")
        }));
    }
    if position > HEADER_LIMIT {
        return Err(FormatError::new(format!(
            "no {terminator} in the first {HEADER_LIMIT} bytes: not a header this tool reads"
        )));
    }
    let end = bytes[position..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |offset| position + offset);
    Ok(HeaderLine {
        number: previous + 1,
        text: String::from_utf8_lossy(&bytes[position..end])
            .trim()
            .to_owned(),
        end: (end + 1).min(bytes.len()),
    })
}

/// The point cloud formats pushdrag reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Pcd,
    Ply,
    Mcap,
}

impl Format {
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Pcd => "pcd",
            Format::Ply => "ply",
            Format::Mcap => "mcap",
        }
    }

    /// The format of a file, by its first bytes, else by its extension.
    pub fn detect(path: &Path, bytes: &[u8]) -> Option<Format> {
        if bytes.starts_with(bag::MCAP_MAGIC) {
            return Some(Format::Mcap);
        }
        if bytes.starts_with(b"ply") {
            return Some(Format::Ply);
        }
        let extension = path.extension()?.to_str()?.to_ascii_lowercase();
        match extension.as_str() {
            "pcd" => Some(Format::Pcd),
            "ply" => Some(Format::Ply),
            "mcap" => Some(Format::Mcap),
            _ => None,
        }
    }
}

/// A point cloud as read from a PCD or PLY file, with what the file said about it.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudFile {
    pub cloud: crate::model::Cloud,
    pub format: Format,
    /// `ascii`, `binary`, `binary_compressed`, `binary_little_endian`, ...
    pub encoding: String,
    /// Field (PCD) or vertex property (PLY) names in file order.
    pub fields: Vec<String>,
}

/// Point clouds files are read whole; larger ones are refused before reading.
pub const CLOUD_FILE_LIMIT: u64 = 4 * 1024 * 1024 * 1024;

/// Reads a whole binary file of at most `limit` bytes.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>, FileError> {
    use std::io::Read;
    refuse_special_file(path)?;
    let file = std::fs::File::open(path)
        .map_err(|error| FileError::new(path, format!("cannot open: {error}")))?;
    let metadata = file.metadata();
    if metadata.as_ref().is_ok_and(std::fs::Metadata::is_dir) {
        return Err(FileError::new(
            path,
            "is a folder, not a file (a ROS 2 bag folder holds metadata.yaml; a session \
             folder opens with `plan SESSION` or `view`)",
        ));
    }
    let length = metadata.map(|m| m.len()).unwrap_or(0);
    if length > limit {
        return Err(FileError::new(
            path,
            format!("{length} bytes is larger than the {limit}-byte limit"),
        ));
    }
    let mut bytes = Vec::with_capacity(length as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|error| FileError::new(path, format!("cannot read: {error}")))?;
    if bytes.len() as u64 > limit {
        return Err(FileError::new(
            path,
            format!("larger than the {limit}-byte limit"),
        ));
    }
    Ok(bytes)
}

/// Reads a PCD or PLY point cloud from memory (MCAP bags have several frames: see
/// [`bag`]).
pub fn read_cloud_bytes(path: &Path, bytes: &[u8]) -> Result<CloudFile, FileError> {
    match Format::detect(path, bytes) {
        Some(Format::Pcd) => pcd::read_pcd(bytes),
        Some(Format::Ply) => ply::read_ply(bytes),
        Some(Format::Mcap) => {
            return Err(FileError::new(
                path,
                "an MCAP bag holds frames, not one cloud",
            ));
        }
        None => {
            return Err(FileError::new(
                path,
                "not a point cloud this tool reads (PCD, PLY or MCAP)",
            ));
        }
    }
    .map_err(|error| error.in_file(path))
}
