//! Scratch folders for the unit tests: made afresh under the system's temporary folder and
//! removed when the test is done with them, so that a run leaves nothing behind.

use std::ops::Deref;
use std::path::{Path, PathBuf};

/// A folder of one test's files, removed when dropped.
pub(crate) struct Scratch(PathBuf);

impl Scratch {
    /// `pushdrag-{name}-{process}` under the temporary folder, empty.
    pub(crate) fn new(name: &str) -> Scratch {
        let folder = std::env::temp_dir().join(format!("pushdrag-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&folder);
        std::fs::create_dir_all(&folder).expect("a scratch folder");
        Scratch(folder)
    }
}

impl Deref for Scratch {
    type Target = Path;

    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

mod tests {
    use super::*;

    #[test]
    fn a_scratch_folder_is_gone_once_its_test_is_done_with_it() {
        let path = {
            let folder = Scratch::new("scratch-check");
            std::fs::create_dir_all(folder.join("inner")).expect("made");
            std::fs::write(folder.join("inner/file"), b"bytes").expect("written");
            folder.to_path_buf()
        };
        assert!(!path.exists(), "{} is left", path.display());
    }
}
