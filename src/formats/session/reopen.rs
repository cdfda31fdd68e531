//! A session carried by a recording, opened again: its file rewritten so that its cloud is
//! the recording's one frame, already placed (the TF frames, extrinsics and gripper frame that
//! placed it have done their work), with the pick attempts of that frame kept.

use super::{FileError, Session, error};
use std::path::Path;

/// Keys that placed or followed the recorded frame in its bag: the recording has it placed.
const PLACING_KEYS: [&str; 4] = [
    "roi_from_camera",
    "roi_frame",
    "roi_from_frame",
    "gripper_frame",
];

impl Session {
    /// The session in `text` (as a recording at `recording` carries it, recorded at frame
    /// `frame_number` of its input), homed in `folder`: its `[cloud]` is the recording
    /// (`../NAME.rrd` in the saved file), and its attempts at that frame are at frame 0.
    pub fn from_recording(
        recording: &Path,
        folder: &Path,
        text: &str,
        frame_number: usize,
    ) -> Result<Session, FileError> {
        let fail = |message: String| error(recording, format!("its session.toml: {message}"));
        let mut document: toml_edit::DocumentMut = text
            .parse()
            .map_err(|e: toml_edit::TomlError| fail(e.message().trim().to_owned()))?;
        for key in PLACING_KEYS {
            document.remove(key);
        }
        let absolute = std::path::absolute(recording)
            .map_err(|e| error(recording, format!("cannot resolve the path: {e}")))?;
        let mut cloud = toml_edit::Table::new();
        cloud.insert(
            "path",
            toml_edit::value(absolute.to_string_lossy().into_owned()),
        );
        document.insert("cloud", toml_edit::Item::Table(cloud));
        if let Some(attempts) = document
            .get_mut("attempts")
            .and_then(toml_edit::Item::as_array_of_tables_mut)
        {
            attempts.retain(|attempt| {
                attempt.get("frame").and_then(toml_edit::Item::as_integer)
                    == i64::try_from(frame_number).ok()
            });
            for attempt in attempts.iter_mut() {
                attempt.insert("frame", toml_edit::value(0));
            }
        }
        document.decor_mut().set_prefix(format!(
            "# Reopened from the recording {}: its one frame is the session's cloud.\n",
            recording
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        ));
        let mut session = Session::parse(recording, folder, &document.to_string())
            .map_err(|e| fail(e.message))?;
        let relative = Path::new("..").join(recording.file_name().unwrap_or_default());
        if let Some(cloud) = session
            .document
            .get_mut("cloud")
            .and_then(|c| c.as_table_mut())
        {
            cloud.insert(
                "path",
                toml_edit::value(relative.to_string_lossy().into_owned()),
            );
        }
        session.folder = folder.to_owned();
        Ok(session)
    }
}
