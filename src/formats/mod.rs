//! Files: the occupancy JSON of the `plan` contract (point clouds and sessions follow).
//!
//! Every reader reports a [`FileError`] naming the file and what is wrong in one line.

pub mod occupancy;

use std::fmt;
use std::path::{Path, PathBuf};

/// A file that cannot be used: which one, and what is wrong with it, in one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct FileError {
    pub path: PathBuf,
    pub message: String,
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
        }
    }
}

/// Reads a whole text file of at most `limit` bytes, refusing larger ones before reading.
pub fn read_text(path: &Path, limit: u64) -> Result<String, FileError> {
    use std::io::Read;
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
