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
pub mod node_msgs;
pub mod occupancy;
pub mod pcd;
pub mod ply;
mod positional;
pub mod recorded;
pub mod ros2_params;
pub mod scalar;
pub mod session;

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A file that cannot be used: which one, and what is wrong with it, in one line (`path:
/// message`). Its [`kind`](FileError::kind) is what a caller matches on; the error beneath it
/// (an I/O error, a TF lookup, a parser's), when there is one, is its
/// [`source`](std::error::Error::source).
#[derive(Debug, Clone)]
pub struct FileError {
    pub path: PathBuf,
    pub message: String,
    pub kind: FileErrorKind,
    /// The error beneath this one, shared so the error stays `Clone`.
    pub source: Option<Arc<dyn std::error::Error + Send + Sync>>,
}

/// What kind of failure a [`FileError`] is, for the callers that handle one kind apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FileErrorKind {
    /// The file (or this frame of it) cannot be used, for a reason no caller handles apart.
    #[default]
    Unusable,
    /// The file cannot be opened, read, listed, locked or written (the I/O error is the
    /// source).
    Io,
    /// The bytes are not what the format says: truncated, a bad header, a field out of range,
    /// a number that is not finite, text that does not parse.
    Malformed,
    /// A well-formed file of a kind, encoding or layout this tool does not read, or a path
    /// that is no regular file (a FIFO, a device, a folder where a file was wanted).
    Unsupported,
    /// The file needs more than its bounds allow (a size limit, the bag budget).
    OverBudget,
    /// Something the file or its input must hold is not there: a topic, a transform, a
    /// companion file, a key, a target.
    Missing,
    /// Someone else holds or changed the file (the session lock, a save made meanwhile):
    /// nothing was written.
    Conflict,
    /// One frame holds no finite point to plan on (a covered lens, a blind frame): the frame
    /// is refused, while a reader of the whole file may step over it.
    NothingToPlanOn,
}

impl FileError {
    /// The same error without its path, for a reader that names the file later (its kind
    /// and source kept).
    pub fn into_format_error(self) -> FormatError {
        FormatError {
            line: None,
            message: self.message,
            kind: self.kind,
            source: self.source,
        }
    }
}

/// Two errors are equal when they say the same of the same file, whatever lies beneath.
impl PartialEq for FileError {
    fn eq(&self, other: &FileError) -> bool {
        self.path == other.path && self.message == other.message && self.kind == other.kind
    }
}

impl Eq for FileError {}

/// The error beneath, as itself (not its `Arc`), for a caller to downcast.
impl std::error::Error for FileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|source| source as &(dyn std::error::Error + 'static))
    }
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let one_line = self.message.replace('\n', " ");
        write!(f, "{}: {one_line}", self.path.display())
    }
}

impl FileError {
    /// An error of no particular kind ([`FileErrorKind::Unusable`]).
    pub fn new(path: &Path, message: impl Into<String>) -> FileError {
        FileError {
            path: path.to_owned(),
            message: message.into(),
            kind: FileErrorKind::Unusable,
            source: None,
        }
    }

    /// The same error, of `kind`.
    pub fn of_kind(self, kind: FileErrorKind) -> FileError {
        FileError { kind, ..self }
    }

    /// The same error, with `source` beneath it.
    pub fn with_source(self, source: impl std::error::Error + Send + Sync + 'static) -> FileError {
        FileError {
            source: Some(Arc::new(source)),
            ..self
        }
    }

    /// `doing` failed with `error` (`cannot open`, `cannot read`, ...): the message is
    /// `doing: error`, the I/O error its source.
    pub fn io(path: &Path, doing: &str, error: std::io::Error) -> FileError {
        FileError::new(path, format!("{doing}: {error}"))
            .of_kind(FileErrorKind::Io)
            .with_source(error)
    }

    /// The bytes are not what the format says.
    pub fn malformed(path: &Path, message: impl Into<String>) -> FileError {
        FileError::new(path, message).of_kind(FileErrorKind::Malformed)
    }

    /// A file (or path) of a kind this tool does not read.
    pub fn unsupported(path: &Path, message: impl Into<String>) -> FileError {
        FileError::new(path, message).of_kind(FileErrorKind::Unsupported)
    }

    /// The file needs more than its bounds allow.
    pub fn over_budget(path: &Path, message: impl Into<String>) -> FileError {
        FileError::new(path, message).of_kind(FileErrorKind::OverBudget)
    }

    /// Something that must be there is not.
    pub fn missing(path: &Path, message: impl Into<String>) -> FileError {
        FileError::new(path, message).of_kind(FileErrorKind::Missing)
    }

    /// Someone else holds or changed the file.
    pub fn conflict(path: &Path, message: impl Into<String>) -> FileError {
        FileError::new(path, message).of_kind(FileErrorKind::Conflict)
    }

    /// One frame holds nothing to plan on.
    pub fn nothing_to_plan_on(path: &Path, message: impl Into<String>) -> FileError {
        FileError::new(path, message).of_kind(FileErrorKind::NothingToPlanOn)
    }

    /// `error` as the file's message, and beneath it, of `kind`.
    pub fn of_error(
        path: &Path,
        kind: FileErrorKind,
        error: impl std::error::Error + Send + Sync + 'static,
    ) -> FileError {
        FileError::new(path, error.to_string())
            .of_kind(kind)
            .with_source(error)
    }

    /// `error`, beneath a message `context: error` of its own kind (a TF lookup, a parser's
    /// error): one line for the user, the typed error for a caller.
    pub fn caused_by(
        path: &Path,
        kind: FileErrorKind,
        context: impl fmt::Display,
        error: impl std::error::Error + Send + Sync + 'static,
    ) -> FileError {
        FileError::new(path, format!("{context}: {error}"))
            .of_kind(kind)
            .with_source(error)
    }
}

/// Refuses what is neither a regular file nor missing (a FIFO, a device, a socket) before it
/// is opened: opening a FIFO waits for a writer that may never come, and a device such as
/// `/dev/zero` never ends. A folder is left to the caller (some take folders). Links are
/// followed, so a bag part linked to a device is refused too.
pub fn refuse_special_file(path: &Path) -> Result<(), FileError> {
    match std::fs::metadata(path) {
        Ok(metadata) if !metadata.is_file() && !metadata.is_dir() => Err(FileError::unsupported(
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
    let file =
        std::fs::File::open(path).map_err(|error| FileError::io(path, "cannot open", error))?;
    let mut text = String::new();
    let read = file
        .take(limit + 1)
        .read_to_string(&mut text)
        .map_err(|error| FileError::io(path, "cannot read", error))?;
    if read as u64 > limit {
        return Err(FileError::over_budget(
            path,
            format!("larger than the {limit}-byte limit for this kind of file"),
        ));
    }
    Ok(text)
}

/// What is wrong inside a file, with the header line when there is one, and the error
/// beneath it (a message's, a transform's) as its source.
#[derive(Debug, Clone)]
pub struct FormatError {
    pub line: Option<usize>,
    pub message: String,
    /// [`FileErrorKind::Malformed`] unless said otherwise; the file's error keeps it.
    pub kind: FileErrorKind,
    /// The error beneath this one; the file's error keeps it.
    pub source: Option<Arc<dyn std::error::Error + Send + Sync>>,
}

/// Two errors are equal when they say the same, whatever lies beneath.
impl PartialEq for FormatError {
    fn eq(&self, other: &FormatError) -> bool {
        self.line == other.line && self.message == other.message && self.kind == other.kind
    }
}

impl Eq for FormatError {}

/// The error beneath, as itself (not its `Arc`), for a caller to downcast.
impl std::error::Error for FormatError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|source| source as &(dyn std::error::Error + 'static))
    }
}

impl FormatError {
    pub fn new(message: impl Into<String>) -> FormatError {
        FormatError {
            line: None,
            message: message.into(),
            kind: FileErrorKind::Malformed,
            source: None,
        }
    }

    pub fn at_line(line: usize, message: impl Into<String>) -> FormatError {
        FormatError {
            line: Some(line),
            ..FormatError::new(message)
        }
    }

    /// `error` beneath the message `context: error` (the message's topic and number, the
    /// frame): one line for the user, the typed error for a caller.
    pub fn caused_by(
        context: impl fmt::Display,
        error: impl std::error::Error + Send + Sync + 'static,
    ) -> FormatError {
        let message = format!("{context}: {error}");
        FormatError {
            source: Some(Arc::new(error)),
            ..FormatError::new(message)
        }
    }

    /// The same error (its kind and source kept) inside `context`: `context: error`.
    pub fn within(self, context: impl fmt::Display) -> FormatError {
        let message = format!("{context}: {self}");
        FormatError {
            line: None,
            message,
            ..self
        }
    }

    /// The same error, of `kind`.
    pub fn of_kind(self, kind: FileErrorKind) -> FormatError {
        FormatError { kind, ..self }
    }

    /// The same error attached to a file, of the same kind and with the same source.
    pub fn in_file(self, path: &Path) -> FileError {
        let kind = self.kind;
        let source = self.source.clone();
        FileError {
            source,
            ..FileError::new(path, self.to_string()).of_kind(kind)
        }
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
    let file =
        std::fs::File::open(path).map_err(|error| FileError::io(path, "cannot open", error))?;
    let metadata = file.metadata();
    if metadata.as_ref().is_ok_and(std::fs::Metadata::is_dir) {
        return Err(FileError::unsupported(
            path,
            "is a folder, not a file (a ROS 2 bag folder holds metadata.yaml; a session \
             folder opens with `plan SESSION` or `view`)",
        ));
    }
    let length = metadata.map(|m| m.len()).unwrap_or(0);
    if length > limit {
        return Err(FileError::over_budget(
            path,
            format!("{length} bytes is larger than the {limit}-byte limit"),
        ));
    }
    let mut bytes = Vec::with_capacity(length as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|error| FileError::io(path, "cannot read", error))?;
    if bytes.len() as u64 > limit {
        return Err(FileError::over_budget(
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
            return Err(FileError::unsupported(
                path,
                "an MCAP bag holds frames, not one cloud",
            ));
        }
        None => {
            return Err(FileError::unsupported(
                path,
                "not a point cloud this tool reads (PCD, PLY or MCAP)",
            ));
        }
    }
    .map_err(|error| error.in_file(path))
}
